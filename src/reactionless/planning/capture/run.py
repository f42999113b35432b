"""The ``capture`` strategy's run: plans tracked in full dynamics, followed up, reported.

:func:`run_capture` (registered as strategy ``capture``): the first plan tracked (in stages
where its law runs in pieces), the matching or approach stage, the re-plans from where the
tracked arm ended, the drift fallback with the feedback on every joint; then the grasp's
impact and the absorption of the target's momentum where asked (:func:`impact_metrics`,
:func:`absorption_stage`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from reactionless.control import PD
from reactionless.dynamics.impact import grasp_impact, weld_impact
from reactionless.dynamics.kinematics import end_effector_position
from reactionless.dynamics.reactionless import NO_REACH, UNEVEN_REACH, reactionless_reach
from reactionless.errors import PlanningError
from reactionless.model.robot import FloatingBaseModel, State
from reactionless.planning.absorption import (
    ABSORPTION_METRICS,
    absorb,
    absorption_metrics,
)
from reactionless.planning.base import RunContext, register
from reactionless.planning.capture.laws import (
    AnchoredLaw,
    approach_radius,
    path_law,
    profile_followed,
    profile_turn,
)
from reactionless.planning.capture.params import (
    PATH_CLEARANCE,
    CaptureParams,
)
from reactionless.planning.capture.plans import (
    INTERCEPT_PLANS,
    MATCH_STANDOFF,
    CapturePlan,
    StandoffTarget,
    intercept_aim,
    joint_bounds,
    law_name,
    plan_approach,
    plan_capture,
    plan_matching,
    plan_stops,
    run_torque_limits,
    timed_plan,
)
from reactionless.planning.capture.search import GAIT_MAX_KNOTS, replan_params
from reactionless.planning.capture.transcription import Transcription
from reactionless.planning.common import finish, independent_rows
from reactionless.planning.kinematics import ZeroMomentumKinematics
from reactionless.planning.targets import (
    Target,
    body_motion,
    capture_sample,
    check_reachable,
    moves,
    moving_target,
    target_vector,
)
from reactionless.planning.tracking import Plan, plan_and_track
from reactionless.simulation import Q_REF, SimulationResult

# m^2, a target body's squared radius of gyration when its inertia is not given: a uniform
# sphere of 0.5 m radius (I = 2/5 m r^2)
DEFAULT_TARGET_GYRATION_SQ = 0.4 * 0.5**2
# Steps of such a path per stage of its tracking (_staged): each stage is planned from the
# tracked state at rest, the rest of the path polished from there. The UR5's 768-step
# plan, tracked whole, drifted 1.27 m off; in stages of 32 steps each ended within
# 1e-8 .. 3e-6 rad of its plan, and the 24th captured (t = 165 s)
TRACK_STAGE_STEPS = 32
# share of a run's progress bar where the tracking of its plan starts (the search before)
TRACKING_PROGRESS = 0.7
# rad, any joint at any sample: a tracked run whose joints leave their reference by more
# has drifted off it (the reactionless feedback tracks to ~1e-6 rad where it holds; on
# random6-s72 seed 71 case 0 a 768-step plan's run drifted 0.26 rad past a joint limit),
# and, where the run does not capture, is tracked again with the feedback on every joint
# (run_capture)
TRACKING_DRIFT = 1e-3
# an approach planned to end within this share of the capture tolerance is tracked too
# where the tracked run ended farther off (a 4.8 m plan tracked to 10.3 mm, its approach
# planned 2.0 mm off was not run: it is tracked only where it ends within a tenth)
APPROACH_SHARE = 0.5
# Re-plans from the tracked state at most, after the first plan (and its approach) ended
# off the target; each is tracked only when it would end within REPLAN_PROGRESS of the
# distance it starts from, and the next only when the last tracked one got that much closer
# (a search that finds no path still shortens the way: on random 6-joint arms the closest
# plans ended 0.08-0.4 of the distance off)
REPLANS, REPLAN_PROGRESS = 4, 0.5
# DOP853 steps at most when tracking the closest path of a search that found none (a path
# the law cannot follow can make the closed loop take millions: 50 000 for 21 s of one);
# a capture takes about 330-4 600 (right-hand sides / 12: the paper robot's 13 s plan,
# satellite-7dof's 12 s one, a 143 s loop gait), and STALLED_STEPS_PER_KNOT more a knot of
# its reference: the integrator restarts at each (a 28 s, 192-step plan of random6-s1, 825
# knots, took more than 20 000 to t = 16 s and ended 11 cm off the target unbounded)
STALLED_TRACKING_STEPS, STALLED_STEPS_PER_KNOT = 20_000, 40


def _matching_stage(model: FloatingBaseModel, result: SimulationResult, target: Target,
                    params: CaptureParams, ctx: RunContext, info: dict) -> SimulationResult:
    """The tracked run ``result`` with the matching stage from its end (:func:`plan_matching`).

    Planned where the run ended within :data:`APPROACH_RADIUS` (times the reach) of the
    grasp point, tracked where its profile gets there (``found``). Fills ``info``'s
    ``match_*`` entries.
    """
    t1 = float(result.t[-1])
    rows = independent_rows(model)
    error = float(np.linalg.norm((result.ee_position[-1]
                                  - np.asarray(target.position(t1)))[rows]))
    info["match_start_error_m"] = error
    if error >= approach_radius(model.reach()):
        return result
    matching = plan_matching(model, result.final_state, target, params, t0=t1)
    info["match_planned_miss_m"] = matching.miss_m
    second = _tracked(model, result, matching, matching.found, target, params, ctx, info,
                      "match", f"no reactionless stage that matches the target's velocity "
                      f"from there (it would end {matching.miss_m:.3g} m away)",
                      f"matching the target's velocity over {matching.duration_s:.2f} s")
    return result if second is None else SimulationResult.concatenate([result, second])


def _approach_stage(model: FloatingBaseModel, result: SimulationResult, target: Target,
                    params: CaptureParams, ctx: RunContext, info: dict) -> SimulationResult:
    """The tracked run ``result`` with the approach from its end (:func:`plan_approach`).

    The approach is planned from the tracked state where the plan ended (the run's drift
    off its plan, and the plan's own miss, both taken out); it is tracked only when its
    profile ends on the target (``found``) or, where the run ended farther off, within
    :data:`APPROACH_SHARE` of the capture tolerance; it is planned only when the run ended within
    :data:`APPROACH_RADIUS` (times the reach) of it. A moving target is intercepted as in
    :func:`plan_capture`: the approach aims at its position at the approach's end.
    Fills ``info``'s ``approach_*`` entries.
    """
    t1 = float(result.t[-1])
    start = result.final_state
    rows = independent_rows(model)
    point = np.asarray(target.position(t1), dtype=float)
    error = float(np.linalg.norm((result.ee_position[-1] - point)[rows]))
    info["approach_start_error_m"] = error
    if error >= approach_radius(model.reach()):
        return result
    goal, aim, tol = point, 0.0, params.capture_tolerance / 10.0
    for _ in range(INTERCEPT_PLANS):
        approach = plan_approach(model, start, goal, params, t0=t1, ctx=ctx, at_least=aim)
        moved = float(np.linalg.norm(target.position(t1 + approach.duration_s) - goal))
        if moved <= tol:
            break
        aim, goal = intercept_aim(target, t1, approach.duration_s)
    info["approach_planned_miss_m"] = planned = approach.miss_m + moved
    closer = planned <= APPROACH_SHARE * params.capture_tolerance and planned < error
    second = _tracked(model, result, approach, (approach.found or closer) and moved <= tol,
                      target, params, ctx, info, "approach",
                      f"no reactionless approach from there (it would end "
                      f"{info['approach_planned_miss_m']:.3g} m away)",
                      f"approaching it reactionlessly over {approach.duration_s:.2f} s")
    return result if second is None else SimulationResult.concatenate([result, second])


def tracking_drift(run: SimulationResult) -> float:
    """Largest distance (rad) of a tracked run's joints from its reference, any joint and sample."""
    return float(np.max(np.abs(run.q - run.series[Q_REF])))


def _drifted(run: SimulationResult, plan: Plan, ctx: RunContext) -> bool:
    """Whether computed torque kept ``plan``'s base still and the arm drifted off it.

    More than :data:`TRACKING_DRIFT` from the reference (each stage's own, for a run
    tracked in stages).
    """
    return (plan.reactionless and ctx.tracking != PD and Q_REF in run.series
            and run.status != "failed" and tracking_drift(run) > TRACKING_DRIFT)


def _distance(model: FloatingBaseModel, run: SimulationResult, target: Target, i: int = -1
              ) -> float:
    """The end-effector's distance from the target at ``run``'s sample ``i`` (the end), m.

    In the model's independent rows.
    """
    rows = independent_rows(model)
    return float(np.linalg.norm((run.ee_position[i] - target.position(run.t[i]))[rows]))


def _finished(model: FloatingBaseModel, result: SimulationResult, target: Target,
              params: CaptureParams, ctx: RunContext, run_ctx: RunContext, info: dict,
              matching: bool) -> SimulationResult:
    """The tracked plan ``result`` with the stages that follow where it ends off the target.

    The matching stage (``matching``), the approach, the re-plans
    (:func:`_matching_stage`, :func:`_approach_stage`, :func:`_replan_stages`); fills
    ``info``.
    """
    if matching and result.status == "timeout":  # stopped short of the moving grasp point
        result = _matching_stage(model, result, target, params, run_ctx, info)
    if result.status == "timeout":  # the plan ran to its end and left the arm off the target
        result = _approach_stage(model, result, target, params, run_ctx, info)
    if result.status == "timeout":  # and the approach did not get there
        result = _replan_stages(model, result, target, params, ctx, info)
    return result


def _tracked(model: FloatingBaseModel, result: SimulationResult, plan: CapturePlan, run: bool,
             target: Target, params: CaptureParams, ctx: RunContext, info: dict, stage: str,
             skipped: str, running: str) -> SimulationResult | None:
    """``plan``, made from where the tracked run ``result`` ended, tracked to capture.

    Only when ``run``; the log says where the run ended and ``running`` or ``skipped``.
    Sets ``info``'s ``{stage}_time_s`` and ``{stage}_duration_s``. None where not run. A
    plan not ``found`` is tracked with its steps bounded (:func:`_bounded`).
    """
    t1 = float(result.t[-1])
    ctx.say(f"t = {t1:.2f} s: {info[f'{stage}_start_error_m']:.3g} m off the target; "
            + (running if run else skipped))
    if not run:
        return None
    info[f"{stage}_time_s"], info[f"{stage}_duration_s"] = t1, plan.duration_s
    reference = plan.reference(ctx.knot_dt)
    return plan_and_track(model, result.final_state, plan.plan,
                          _bounded(ctx, plan.found, len(reference.t)), target=target,
                          tolerance=params.capture_tolerance, reference=reference)


def _staged(model: FloatingBaseModel, initial: State, found: CapturePlan, target: Target,
            params: CaptureParams, ctx: RunContext) -> SimulationResult | None:
    """A found plan whose law runs in pieces (:class:`AnchoredLaw`), tracked stage by stage.

    The tracking drifts off a long reactionless path as a whole-path law does (its
    feedback, reactionless too, cannot correct the directions the null space lacks). So
    the path is run :data:`TRACK_STAGE_STEPS` steps at a time: each stage polishes the rest
    of the path exact from the tracked state at rest (:meth:`Transcription.polish`, at most
    :data:`ANCHOR_ITERATIONS`), plans its law up to that many steps on (``end``,
    :class:`PathLaw`; the last stage to the path's end), timed as a plan is
    (:func:`timed_plan`), and tracks it (:func:`~reactionless.planning.tracking.plan_and_track`)
    to rest. Returns the stages end to end (info ``tracking_stages``), or None where a
    stage's path does not polish, its law's profile leaves the stops (the joint limits
    less the margin) or its tracking stops otherwise than at rest or on the target: the
    caller then tracks the plan whole, as if there were no stages.
    """
    goal, rows = found.goal, independent_rows(model)
    lower, upper = joint_bounds(model, params.limit_margin)
    torques, tol = run_torque_limits(model, ctx), params.capture_tolerance / 1000.0
    Q, state, t, runs = found.knots, initial, found.plan.t0, []
    while True:
        kin = ZeroMomentumKinematics(model, state)
        y0 = kin.initial_vector(state)
        K = len(Q) - 1
        path = Transcription(kin, y0, rows, lower + PATH_CLEARANCE, upper - PATH_CLEARANCE, K)
        R = path.resolved(goal, Q[1:], tol)
        if R is None:
            return None
        last = K <= 1.5 * TRACK_STAGE_STEPS
        law = path_law(path, R)
        law = law if last else replace(law, end=TRACK_STAGE_STEPS / K)
        profile = law.profile(kin, y0, params.samples)
        if not profile_followed(kin, profile, *plan_stops(model, params.limit_margin, state.q)):
            return None
        plan, T = timed_plan(model, kin, y0, law, profile, params, t0=t, torque_limits=torques)
        ends = float(np.linalg.norm((kin.terms(profile.y[-1]).ee - goal)[rows]))
        stage = CapturePlan(plan, R, ends, True, T, 0, 0, law, profile, goal=goal)
        runs.append(plan_and_track(model, state, plan, ctx, target=target,
                                   tolerance=params.capture_tolerance,
                                   reference=stage.reference(ctx.knot_dt)))
        if runs[-1].status not in ("timeout", "captured"):
            return None
        if runs[-1].status == "captured" or last:
            break
        state, t = runs[-1].final_state, float(runs[-1].t[-1])
        Q = np.vstack([state.q, R[TRACK_STAGE_STEPS + 1:]])
    done = runs[0] if len(runs) == 1 else SimulationResult.concatenate(runs)
    return done.with_(info={**done.info, "tracking_stages": len(runs)})


def _replan_stages(model: FloatingBaseModel, result: SimulationResult, target: Target,
                   params: CaptureParams, ctx: RunContext, info: dict) -> SimulationResult:
    """The tracked run ``result``, planned again from where it ends while that gets closer.

    Each stage is a search from the tracked state at the run's end (:func:`plan_capture`
    with :func:`replan_params`: the distance left over the run's first distance of the
    budget, at least :data:`FOLLOW_UP_SHARE`; no loop gaits), tracked when its plan would
    end within :data:`REPLAN_PROGRESS` of the distance it starts from, found or not (a plan
    that finds no path stops, at rest, where its path comes closest: :func:`closest_law`),
    then finished by the approach where its tracking ends near the target. A plan is only
    an estimate of where the arm goes (a long path's law, and its tracking, drift), and
    each stage starts from where the arm is: at most :data:`REPLANS` stages, while each
    tracked one ends at rest (``timeout``) :data:`REPLAN_PROGRESS` closer than the last.
    A stage is simulated before it is run: one whose tracking (and approach) would leave
    the arm farther from the target than where it starts, uncaptured, is not run (a long
    plan's tracking drifts; a plan that finds no path can meet a stop), and the run ends
    where the last stage did (``follow_up_tracked_error_m``: where the first stage would
    have ended, when it is the one left out). Fills ``info``'s ``follow_up_*`` entries (the
    first stage), ``replans`` (the stages tracked) and ``plan_laws`` (their laws'
    :func:`law_name`, appended).
    """
    def distance(run: SimulationResult, i: int) -> float:
        return _distance(model, run, target, i)

    runs, first, previous = [result], distance(result, 0), np.inf
    info["replans"] = 0
    for stage in range(REPLANS):
        error = distance(result, -1)
        if result.status != "timeout" or error > REPLAN_PROGRESS * previous:
            break
        previous = error
        plan = plan_capture(model, result.final_state, target,
                            replan_params(params, error / max(first, error)),
                            t0=float(result.t[-1]), ctx=ctx)
        notes = info if stage == 0 else {}
        notes["follow_up_start_error_m"], notes["follow_up_planned_miss_m"] = error, plan.miss_m
        second = _tracked(model, result, plan, plan.miss_m < REPLAN_PROGRESS * error, target,
                          params, ctx, notes, "follow_up",
                          f"no plan from there that gets closer (the closest would end "
                          f"{plan.miss_m:.3g} m away)",
                          f"planning again: a plan of {plan.duration_s:.2f} s"
                          + ("" if plan.found else f" to within {plan.miss_m:.3g} m"))
        if second is None:
            break
        if second.status == "timeout":
            second = _approach_stage(model, second, target, params, ctx, {})
        tracked = distance(second, -1)
        if second.status != "captured" and tracked > error:
            # simulated before it is run: a stage that would leave the arm farther off
            # (a long plan's tracking drifting, a plan meeting a stop) is not run
            ctx.say(f"t = {result.t[-1]:.2f} s: that plan, tracked, would end {tracked:.3g} m "
                    f"off, farther than {error:.3g} m: not run")
            notes["follow_up_time_s"] = notes["follow_up_duration_s"] = None
            notes["follow_up_tracked_error_m"] = tracked
            break
        info["replans"] += 1
        info.setdefault("plan_laws", []).append(law_name(plan.law))
        runs.append(second)
        result = second
    return runs[0] if len(runs) == 1 else SimulationResult.concatenate(runs)


def _bounded(ctx: RunContext, found: bool, knots: int) -> RunContext:
    """``ctx``, its DOP853 bounded for a plan not ``found`` whose reference has ``knots``.

    :data:`STALLED_TRACKING_STEPS` and :data:`STALLED_STEPS_PER_KNOT` for each knot (a
    closest path that the law cannot follow would take the closed loop millions).
    """
    if found or ctx.integrator.method != "dop853" or ctx.integrator.max_steps is not None:
        return ctx
    steps = STALLED_TRACKING_STEPS + STALLED_STEPS_PER_KNOT * knots
    return replace(ctx, integrator=replace(ctx.integrator, max_steps=steps))


def capture_target(model: FloatingBaseModel, initial: State, params: CaptureParams) -> Target:
    """The target of a ``capture`` run: ``params.target`` at ``t = 0``, moving as set.

    The ``target_*`` settings, as :func:`~reactionless.planning.targets.moving_target`
    takes them (``target_inertia``: a body spinning off its principal axes tumbles).
    """
    point = target_vector(model, params.target)
    return moving_target(model, initial, point, velocity=params.target_velocity,
                         orbit_rate=params.target_orbit_rate, handle=params.target_handle,
                         spin=params.target_spin, inertia=params.target_inertia)


def _stalled_message(found: CapturePlan, info: dict, params: CaptureParams,
                     reach: np.ndarray) -> str:
    """The first part of a ``stalled`` run's message: how close the search came and why.

    ``found``: the :class:`CapturePlan`; ``info``: the run's metrics so far; ``reach``:
    ``J_g P``'s singular values at the start (m/rad, largest first).
    """
    message = (f"no reactionless path to the target found: the closest planned end point "
               f"misses it by {found.miss_m:.3g} m")
    if found.gait_knots is not None and found.gait_knots > GAIT_MAX_KNOTS:
        message += (f"; reactionless loops to it would take about {found.gait_knots} "
                    f"steps, beyond the {GAIT_MAX_KNOTS} of the longest gait at one site "
                    "tried" + (f" and the {params.staged_gait_steps} of the longest closed "
                               "in stages ([strategy] staged_gait_steps)"
                               if found.gait_knots > params.staged_gait_steps else ""))
    if found.staged_left:
        message += (f"; loops closed in stages stopped {found.staged_left:.2g} rad short "
                    "of a goal configuration" + _staged_budget_words(found, params))
    if info["search_budget_spent"]:
        message += (f"; the search stopped at its budget of {params.search_budget} "
                    "configurations ([strategy] search_budget)")
    ratio = info["reactionless_reach_ratio"]
    if ratio < UNEVEN_REACH:
        message += ("; at the start the reactionless joint motions "
                    + ("do not move the end-effector in one direction at all"
                       if ratio < NO_REACH else
                       f"move the end-effector {1.0 / ratio:.3g} times less in one "
                       "direction than in another")
                    + " (J_g P's singular values "
                    + ", ".join(f"{v:.2g}" for v in reach)
                    + " m/rad): another start configuration, or gjm, is what to try")
    return message


def _staged_budget_words(found: CapturePlan, params: CaptureParams) -> str:
    """Why the gait in stages stopped where its budget did: spent, or foreseen spent."""
    if not found.staged_budget_spent:
        return ""
    budget = f"their budget of {params.staged_gait_budget} configurations"
    if found.staged_projection is None:
        return f" at {budget} ([strategy] staged_gait_budget)"
    return (f": at the rate they closed it the whole way would take about "
            f"{found.staged_projection:.3g} configurations, beyond {budget} "
            "([strategy] staged_gait_budget)")


@register("capture", CaptureParams,
          "reactionless capture: a searched reactionless path ending on the target")
def run_capture(model, initial, params: CaptureParams, ctx: RunContext):
    """Run ``capture`` (see module docstring)."""
    target = capture_target(model, initial, params)
    check_reachable(model, initial, target.position(0.0))
    matching = params.match_velocity and moves(target)
    aim = (StandoffTarget(target, MATCH_STANDOFF * params.capture_tolerance,
                          end_effector_position(model, initial)) if matching else target)
    found = plan_capture(model, initial, aim, params, ctx=ctx)
    reach = reactionless_reach(model, initial)
    tol = params.capture_tolerance
    reference = found.reference(ctx.knot_dt)
    run_ctx = _bounded(ctx.within(TRACKING_PROGRESS, 1.0), found.found, len(reference.t))
    result = None
    if found.found and isinstance(found.law, AnchoredLaw) and not moves(target):
        result = _staged(model, initial, found, target, params, run_ctx)
    if result is None:
        result = plan_and_track(model, initial, found.plan, run_ctx, target=target,
                                tolerance=tol, reference=reference)
    info = {"planned_miss_m": found.miss_m, "path_miss_m": found.path_miss_m,
            "path_found": found.found,
            "plan_duration_s": found.duration_s, "search_starts": found.starts_tried,
            "search_evaluations": found.paths_evaluated, "knots": params.knots,
            "path_steps": len(found.knots) - 1,
            "plan_law": law_name(found.law),
            "plan_laws": [law_name(found.law)],
            "planned_base_turn_rad": profile_turn(found.profile.kin, found.profile),
            "search_budget_spent": found.paths_evaluated >= params.search_budget,
            "continuation_evaluations": found.continuation_evaluations,
            "gait_knots_estimate": found.gait_knots,
            "staged_gait_left_rad": found.staged_left,
            "staged_gait_budget_spent": found.staged_budget_spent,
            "staged_gait_projection": found.staged_projection,
            "reactionless_reach_m_per_rad": reach.tolist(),
            "reactionless_reach_ratio": float(reach[-1] / max(reach[0], 1e-300)),
            "max_joint_rate_rad_s": params.max_joint_rate,
            "approach_start_error_m": None, "approach_planned_miss_m": None,
            "approach_time_s": None, "approach_duration_s": None,
            "intercept_plans": found.intercept_plans,
            "intercept_miss_m": found.intercept_miss_m,
            "follow_up_start_error_m": None, "follow_up_planned_miss_m": None,
            "follow_up_tracked_error_m": None,
            "follow_up_time_s": None, "follow_up_duration_s": None, "replans": 0,
            "match_velocity": params.match_velocity, "match_start_error_m": None,
            "match_planned_miss_m": None, "match_time_s": None, "match_duration_s": None,
            "tracking_stages": result.info.get("tracking_stages", 1),
            "tracking_feedback": "reactionless" if found.plan.reactionless else "plain",
            "tracking_drift_rad": None}
    first, base_info = result, dict(info)
    result = _finished(model, result, target, params, ctx, run_ctx, info, matching)
    if result.status != "captured" and _drifted(first, found.plan, ctx):
        info["tracking_drift_rad"] = drift = tracking_drift(first)
        ctx.say(f"the tracked arm drifted {drift:.3g} rad off its plan and the run ended "
                f"{_distance(model, result, target):.3g} m off: tracking the plan again with "
                "the feedback on every joint")
        again = plan_and_track(model, initial, replace(found.plan, reactionless=False),
                               run_ctx, target=target, tolerance=tol, reference=reference)
        plain = {**base_info, "tracking_feedback": "plain", "tracking_drift_rad": drift}
        again = _finished(model, again, target, params, ctx, run_ctx, plain, matching)
        if again.status != "failed" and (
                again.status == "captured"
                or _distance(model, again, target) < _distance(model, result, target)):
            result, info = again, plain
    status = message = None
    if not found.found and result.status != "captured":
        status = "stalled"
        message = _stalled_message(found, info, params, reach)
        if result.status == "failed":
            message += (f" (its tracking in full dynamics stopped at t = {result.t[-1]:.2f} s: "
                        f"{result.message})")
        if result.status == "joint_limit":
            message += f" (and that plan stops at a joint limit at t = {result.t[-1]:.2f} s)"
    if info["follow_up_planned_miss_m"] is not None and info["follow_up_time_s"] is None:
        tracked = info.get("follow_up_tracked_error_m")
        message = ((message or result.message)
                   + f"; the plan from where the tracked plan ended "
                   f"({info['follow_up_start_error_m']:.3g} m off) would end "
                   f"{info['follow_up_planned_miss_m']:.3g} m away"
                   + ("" if tracked is None else f" ({tracked:.3g} m as tracked)")
                   + ", and was not run")
    if (info["approach_planned_miss_m"] is not None and info["approach_time_s"] is None
            and info["follow_up_time_s"] is None):
        message = ((message or result.message)
                   + f"; the reactionless approach from where the tracked plan ended "
                   f"({info['approach_start_error_m']:.3g} m off) would end "
                   f"{info['approach_planned_miss_m']:.3g} m away, and was not run")
    if result.status != "captured" and found.intercept_miss_m > tol:
        message = (message or result.message) + _outrun(model, initial, target, found, params)
    ctx.report(1.0, "capture done")
    done = finish(result, target=target, tolerance=tol, info=info, status=status,
                  message=message)
    if params.target_mass is None:
        return done
    done = done.with_(info={**done.info, **impact_metrics(done, target, params)})
    if params.absorb_duration is None:
        return done
    return absorption_stage(done, target, params, ctx)


def _outrun(model: FloatingBaseModel, initial: State, target: Target, found: CapturePlan,
            params: CaptureParams) -> str:
    """What a run's message adds where a moving target outran the plans' intercepts."""
    k = found.intercept_plans
    text = (f"; the target moves {found.intercept_miss_m:.3g} m past the plan's goal while "
            f"the plan runs ({found.duration_s:.3g} s, after {k} intercept "
            f"plan{'' if k == 1 else 's'})")
    try:
        check_reachable(model, initial, target.position(found.plan.t0 + found.duration_s))
    except PlanningError:
        return text + ": by then it is beyond the arm's reach"
    return (text + f": a higher max_joint_rate (now {params.max_joint_rate:g} rad/s) makes "
            "the plans shorter")


def target_body(target: Target, params: CaptureParams, t: float) -> dict:
    """The target body of ``params`` at ``t`` (s), inertial frame.

    ``mass`` kg, ``moments`` (3,) and ``inertia`` (3, 3) kg m^2 about its centre (inertial
    axes), the centre's ``velocity`` m/s, ``angular_velocity`` rad/s and the ``handle`` (the
    grasp point less the centre, m).
    """
    mass = float(params.target_mass)
    moments = (np.full(3, mass * DEFAULT_TARGET_GYRATION_SQ) if params.target_inertia is None
               else np.asarray(params.target_inertia, dtype=float))
    v, w, handle, R = body_motion(target, t)
    return {"mass": mass, "moments": moments, "inertia": R @ np.diag(moments) @ R.T,
            "velocity": v, "angular_velocity": w, "handle": handle}


def absorption_stage(result: SimulationResult, target: Target, params: CaptureParams,
                     ctx: RunContext) -> SimulationResult:
    """``result`` with the target held after its capture (``absorb_duration``).

    At the capture sample the target is welded to the end-effector
    (:func:`~reactionless.dynamics.impact.weld_impact`, its centre where the target's is
    then) and the combined system is run for ``absorb_duration`` s under the hold of
    :func:`~reactionless.planning.absorption.absorb` (the run's integrator, sampling and
    torque limits). Adds ``weld_impulse_ns``, ``weld_moment_impulse_nms``,
    ``weld_energy_loss_j``, ``weld_base_angular_velocity_rad_s``, the welded body's
    ``payload_centre_m`` (3,) and ``payload_inertia_kg_m2`` (3, 3) in the end-effector
    frame (what rebuilds the held model: :func:`~reactionless.scenario.run_dir.load_run`), and
    :func:`~reactionless.planning.absorption.absorption_metrics` (None where the run did not
    capture) to its info, and that run as :attr:`absorption`.
    """
    keys = ("weld_impulse_ns", "weld_moment_impulse_nms", "weld_energy_loss_j",
            "weld_base_angular_velocity_rad_s", "payload_centre_m", "payload_inertia_kg_m2",
            *ABSORPTION_METRICS)
    info = {**result.info, **dict.fromkeys(keys),
            "absorb_frequency_rad_s": params.absorb_frequency}
    k = capture_sample(result, target, params.capture_tolerance)
    if k is None:
        return result.with_(info=info)
    t = float(result.t[k])
    body = target_body(target, params, t)
    weld = weld_impact(result.model, result.state(k), mass=body["mass"],
                       inertia=body["inertia"],
                       centre=np.asarray(target.position(t), dtype=float) - body["handle"],
                       velocity=body["velocity"], angular_velocity=body["angular_velocity"])
    ctx.say(f"capture: the target held from t = {t:.3f} s, its momentum absorbed for "
            f"{params.absorb_duration:g} s")
    held = absorb(weld.model, weld.state, duration=params.absorb_duration,
                  frequency=params.absorb_frequency, t0=t, output_dt=ctx.output_dt,
                  max_torque=ctx.torque_limits(result.model), integrator=ctx.integrator)
    info.update(weld_impulse_ns=float(np.linalg.norm(weld.impulse)),
                weld_moment_impulse_nms=float(np.linalg.norm(weld.moment_impulse)),
                weld_energy_loss_j=weld.energy_loss,
                weld_base_angular_velocity_rad_s=float(np.linalg.norm(weld.base_angular_velocity)),
                payload_centre_m=weld.payload_centre.tolist(),
                payload_inertia_kg_m2=weld.payload_inertia.tolist(), **absorption_metrics(held))
    return result.with_(info=info, absorption=held)


def impact_metrics(result: SimulationResult, target: Target, params: CaptureParams) -> dict:
    """The grasp's impact at capture, with the target body of ``params`` (``target_mass``).

    :func:`~reactionless.dynamics.impact.grasp_impact` at the first sample within the
    capture tolerance (the end-effector taken as on the grasp point): ``impact_impulse_ns``
    (its norm, N s), ``impact_relative_speed_m_s``, ``impact_energy_loss_j``, and the
    base's angular velocity after it, ``impact_base_angular_velocity_rad_s`` (norm) (all
    None where the run did not capture); ``target_mass_kg``, ``target_inertia_kg_m2``.
    """
    body = target_body(target, params, 0.0)
    out = {"target_mass_kg": body["mass"], "target_inertia_kg_m2": body["moments"].tolist(),
           "impact_impulse_ns": None, "impact_relative_speed_m_s": None,
           "impact_energy_loss_j": None, "impact_base_angular_velocity_rad_s": None}
    k = capture_sample(result, target, params.capture_tolerance)
    if k is None:
        return out
    body = target_body(target, params, float(result.t[k]))
    impact = grasp_impact(result.model, result.state(k), mass=body["mass"],
                          inertia=body["inertia"], velocity=body["velocity"],
                          angular_velocity=body["angular_velocity"], handle=body["handle"])
    out.update(impact_impulse_ns=float(np.linalg.norm(impact.impulse)),
               impact_relative_speed_m_s=float(np.linalg.norm(impact.relative_velocity)),
               impact_energy_loss_j=impact.energy_loss,
               impact_base_angular_velocity_rad_s=float(
                   np.linalg.norm(impact.base_angular_velocity)))
    return out
