"""Capture plans: a searched path's law timed into a reference the controller tracks.

:func:`plan_capture` (a fixed or moving target), :func:`plan_approach` (the straight
reactionless approach from a state), :func:`plan_matching` (arriving with a moving grasp
point's velocity). The duration keeps the planned joint rates within their limits and the
feedforward torques within :data:`TORQUE_SHARE` of the torque limits
(:func:`unit_time_torques`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.interpolate import CubicHermiteSpline, make_interp_spline

from reactionless.control import torque_limits
from reactionless.dynamics.eom import free_base_solve, pinocchio_mass_and_bias
from reactionless.errors import PlanningError
from reactionless.math.rotations import normalised_quaternion, quat_rotate
from reactionless.model.robot import FloatingBaseModel, State
from reactionless.planning.base import RunContext
from reactionless.planning.capture.laws import (
    APPROACH_BAND,
    REFERENCE_KNOTS_PER_STEP,
    PathLaw,
    approach_law,
    closest_sample,
    profile_miss,
    progress,
    smoothstep,
    within_stops,
)
from reactionless.planning.capture.params import (
    PATH_CLEARANCE,
    CaptureParams,
)
from reactionless.planning.capture.search import search_path
from reactionless.planning.capture.transcription import Transcription
from reactionless.planning.common import independent_rows, joint_limit_event
from reactionless.planning.kinematics import ZeroMomentumKinematics
from reactionless.planning.reference import Reference
from reactionless.planning.targets import (
    Target,
    as_target,
    check_reachable,
)
from reactionless.planning.tracking import Plan

RATE_MARGIN = 1.03
# of each joint's torque limit, the plan's feedforward torques at most: the feedback and
# what the samples miss take the rest (a plan that saturates leaves its reference in the
# directions the reactionless feedback cannot correct)
TORQUE_SHARE = 0.5
# The peak feedforward torques are taken on the profile's cubic Hermite resampled this many
# times more densely (at most TORQUE_SAMPLES samples): on a 6-joint arm whose law passes
# near a fold of J_g P the accelerations peak between the profile's samples (random6-s41
# seed 41 case 0: 4.7x / 5.9x the samples' peak at 4x / 16x, and the run saturated)
TORQUE_RESAMPLING = 8
TORQUE_SAMPLES = 20_000
#: Searches at most to aim a plan at a moving target's position at the plan's end.
INTERCEPT_PLANS = 3
#: An intercept's next plan lasts this many times the last one at least (:func:`intercept_aim`).
INTERCEPT_SLACK = 1.25
#: With ``match_velocity``: the plan stops this many capture tolerances short of the moving
#: grasp point (on the side the end-effector comes from) ...
MATCH_STANDOFF = 5.0
#: ... and the matching stage closes that gap in this many times the time the grasp point
#: takes to cover it (at least ``min_duration``), ...
MATCH_TIME_FACTOR = 4.0
#: ... then follows the grasp point for this share of that time more.
MATCH_FOLLOW = 0.5


@dataclass(frozen=True)
class CapturePlan:
    """The outcome of the search: the plan and what it took.

    Attributes
    ----------
    plan : Plan
    knots : ndarray (K + 1, n)
        The transcribed path's joint angles, rad, the start first.
    miss_m : float
        Distance of the plan's end-effector at its end from the target, m: at the end of
        the law, or of the approach that follows it where the law ends near the target
        (:meth:`_Search.profile`).
    found : bool
        Whether the plan ends within ``capture_tolerance / 10`` of the target.
    duration_s : float
    starts_tried : int
    paths_evaluated : int
        Configurations at which ``H~bm`` or the end-effector were evaluated.
    law : PathLaw
    profile : Reference
        The law integrated in ``s`` (:meth:`PathLaw.profile`).
    path_miss_m : float or None
        Distance of the law's end from the target, m (the approach's start).
    goal : ndarray (3,) or None
        The point the plan aims at, m: a moving target's position at the plan's end.
    intercept_plans : int
        Plans searched to aim at a moving target (1 for a fixed one).
    intercept_miss_m : float
        Distance from ``goal`` to the target's position at the plan's end, m (0 for a fixed
        target).
    continuation_evaluations : int
        Configurations the search's continuation evaluated (apart from
        ``paths_evaluated``: :meth:`_Search.continued`).
    gait_knots : int or None
        The cheapest loop gait's estimated steps, where the search ranked gaits.
    staged_left : float or None
        Where the loop gait closed in stages stopped: the way left to its goal
        configuration, rad (None where it was not tried).
    staged_budget_spent : bool
        Whether the gait in stages stopped for want of ``staged_gait_budget``.
    staged_projection : float or None
        Where foreseen: the configurations the gait in stages would have taken in all.
    """

    plan: Plan
    knots: np.ndarray
    miss_m: float
    found: bool
    duration_s: float
    starts_tried: int
    paths_evaluated: int
    law: PathLaw
    profile: Reference
    path_miss_m: float | None = None
    goal: np.ndarray | None = None
    intercept_plans: int = 1
    intercept_miss_m: float = 0.0
    continuation_evaluations: int = 0
    gait_knots: int | None = None
    staged_left: float | None = None
    staged_budget_spent: bool = False
    staged_projection: float | None = None

    def reference(self, knot_dt: float) -> Reference:
        """The plan's reference in time, knots at most ``knot_dt`` s apart.

        And at least :data:`REFERENCE_KNOTS_PER_STEP` knots a step of the path: a long
        path's loops are finer than a run's usual spacing, and a cubic between knots
        several steps apart leaves the path, so that its tracking drifts in the directions
        that the reactionless correction leaves alone.

        From the profile (:meth:`PathLaw.in_time`, no second integration) when the profile
        meets none of the plan's stops (a joint limit); otherwise the plan integrated in
        time with its stops (:meth:`~reactionless.planning.tracking.Plan.reference`).
        """
        plan, profile = self.plan, self.profile
        # the steps the plan runs: a law that stops part of the way along its path (``end``
        # below 1: a tracking stage, a closest law) runs that share of them; counted on the
        # whole path, a stage's knots were K / TRACK_STAGE_STEPS times denser, as many
        # integrator restarts under computed torque
        steps = max((len(self.knots) - 1) * self.law.end, 1.0)
        knot_dt = min(knot_dt, self.duration_s / (REFERENCE_KNOTS_PER_STEP * steps))
        t, terms = plan.t0 + self.duration_s * profile.t, profile.kin.terms(profile.y)
        if all(np.all(stop(t, profile.y, terms) > 0) for stop, *_ in plan.events):
            return self.law.in_time(self.profile, plan.t0, self.duration_s, plan.t1, knot_dt)
        return plan.reference(knot_dt=knot_dt)


#: share of a joint's range that the margin takes from each side at most
MARGIN_RANGE_SHARE = 0.25


def joint_bounds(model: FloatingBaseModel, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Joint position limits (n,) rad (m for a prismatic joint) shrunk by ``margin``.

    A joint whose range is under four margins (a gripper's finger, a short slide) is
    shrunk by :data:`MARGIN_RANGE_SHARE` of its range on each side instead, so that half
    of it is left; +-inf where the model has none.
    """
    lower, upper = model.joint_limits
    shrink = np.minimum(margin, MARGIN_RANGE_SHARE * (upper - lower))
    return lower + shrink, upper - shrink


def plan_stops(model: FloatingBaseModel, margin: float, q0: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """Where a plan from joint angles ``q0`` (n,) rad stops, (n,) each: :func:`joint_bounds`.

    A joint that starts beyond them, or within :data:`PATH_CLEARANCE` of them (within the
    margin, or on a limit itself), has its stop that clearance beyond its start, or at the
    limit itself where that is nearer: its path may move inwards from the start
    (:class:`~reactionless.planning.capture.transcription.Transcription` keeps the start as
    its bound), and the law's strays of a few 1e-4 rad there do not stop the plan. The
    search judges profiles against the same stops (``Transcription.bounds`` widened).
    """
    lower, upper = joint_bounds(model, margin)
    q0 = np.asarray(q0, dtype=float)
    limits_lo, limits_hi = model.joint_limits
    # room for the law's strays (a few 1e-4 rad) where the limit itself leaves it
    below = np.clip(q0 - limits_lo, 0.0, PATH_CLEARANCE)
    above = np.clip(limits_hi - q0, 0.0, PATH_CLEARANCE)
    return np.minimum(lower, q0 - below), np.maximum(upper, q0 + above)


def joint_rate_bounds(model: FloatingBaseModel, rate: float) -> np.ndarray:
    """Per-joint rate bound (n,) rad/s: ``rate``, or the model's rate limit where lower."""
    return np.minimum(np.full(model.n, float(rate)), model.joint_rate_limits)


def plan_capture(model: FloatingBaseModel, initial: State, target: Target | np.ndarray,
                 params: CaptureParams, *, t0: float = 0.0,
                 ctx: RunContext | None = None) -> CapturePlan:
    """Search a reactionless path from ``initial`` to ``target`` (see the module docstring).

    ``target`` is a :class:`~reactionless.planning.targets.Target` (or a point (3,) m,
    inertial frame); ``initial`` must be at rest (zero momentum). A moving target is
    intercepted: the plan aims at the target's position at the plan's end, ``t0 + T``,
    with ``T`` the duration of the plan to the previous aim (at most
    :data:`INTERCEPT_PLANS` searches; they stop when the aim moves less than
    ``capture_tolerance / 10``, or leaves the arm's reach). Returns the
    :class:`CapturePlan` whose ``plan`` ends at rest with the end-effector on its ``goal``
    (``found``) or as close as the search came.
    """
    target = as_target(target)
    goal, aim = np.asarray(target.position(t0), dtype=float), 0.0
    best = None
    for k in range(1, INTERCEPT_PLANS + 1):
        found = _plan_to(model, initial, goal, params, t0, ctx, at_least=aim)
        moved = float(np.linalg.norm(target.position(t0 + found.duration_s) - goal))
        found = replace(found, goal=goal, intercept_plans=k, intercept_miss_m=moved)
        if best is None or (found.found, -moved) >= (best.found, -best.intercept_miss_m):
            best = found
        if moved <= params.capture_tolerance / 10.0 or k == INTERCEPT_PLANS:
            break
        aim, goal = intercept_aim(target, t0, found.duration_s)
        try:
            check_reachable(model, initial, goal)
        except PlanningError:
            break
    return replace(best, intercept_plans=k)


def intercept_aim(target: Target, t0: float, duration: float) -> tuple[float, np.ndarray]:
    """The next aim at a moving target, after a plan of ``duration`` s from ``t0`` (s).

    A plan may run slower than it must (its path does not depend on its timing): the next
    plan lasts :data:`INTERCEPT_SLACK` times ``duration`` at least and aims at the target's
    position then, so that a path to the new aim about as fast as the last one arrives
    exactly when the target does. Returns that duration (s) and position (3,) m.
    """
    aim = INTERCEPT_SLACK * duration
    return aim, np.asarray(target.position(t0 + aim), dtype=float)


def _plan_to(model: FloatingBaseModel, initial: State, goal: np.ndarray,
             params: CaptureParams, t0: float, ctx: RunContext | None, *,
             at_least: float = 0.0) -> CapturePlan:
    """:func:`plan_capture`'s search for one fixed ``goal`` (3,) m, lasting ``at_least`` s."""
    kin = ZeroMomentumKinematics(model, initial)
    y0 = kin.initial_vector(initial)
    lower, upper = joint_bounds(model, params.limit_margin)
    path = Transcription(kin, y0, independent_rows(model), lower + PATH_CLEARANCE,
                         upper - PATH_CLEARANCE, params.knots)
    searched = search_path(path, goal, params, ctx)
    knots, law, miss, profile = searched.knots, searched.law, searched.miss, searched.profile
    if miss >= params.capture_tolerance / 10.0:  # none found: stop where the closest comes nearest
        cut, cut_profile = closest_law(kin, law, profile, goal, path.rows,
                                       *plan_stops(model, params.limit_margin, initial.q))
        if cut is not law:
            law, profile = cut, cut_profile
            miss = float(np.linalg.norm((kin.terms(profile.y[-1]).ee - goal)[path.rows]))
    plan, T = timed_plan(model, kin, y0, law, profile, params, t0=t0,
                         torque_limits=run_torque_limits(model, ctx), at_least=at_least)
    found = bool(miss < params.capture_tolerance / 10.0)
    path_miss = float(np.linalg.norm((kin.terms(profile.y[-1]).ee - goal)[path.rows]))
    return CapturePlan(plan, knots, miss, found, T, searched.starts_tried, searched.evaluations,
                       law, profile, path_miss, goal,
                       continuation_evaluations=searched.continuation_evaluations,
                       gait_knots=searched.gait_knots, staged_left=searched.staged_left,
                       staged_budget_spent=searched.staged_budget_spent,
                       staged_projection=searched.staged_projection)


def unit_time_torques(model: FloatingBaseModel, kin: ZeroMomentumKinematics,
                      profile: Reference) -> np.ndarray:
    """Peak feedforward joint torques (n,) N m of a law's profile run in ``T`` = 1 s.

    The free-floating inverse dynamics of eq. (1) with no base wrench
    (:func:`~reactionless.dynamics.eom.free_base_solve`) along the profile's cubic Hermite
    interpolant (where its reference in time takes its knots' positions), sampled
    :data:`TORQUE_RESAMPLING` times more densely than the profile (at most
    :data:`TORQUE_SAMPLES` samples): its joint rates ``dq/ds`` and accelerations
    ``d2q/ds2`` taken as per second, the base moving as zero momentum makes it. In space
    there is no gravity: run over ``T`` seconds, the same motion needs these torques
    divided by ``T^2``.
    """
    na, t = kin.na, profile.t
    if len(t) < 2:
        return np.zeros(len(profile.y[0]) - na)
    count = max(len(t), min(TORQUE_RESAMPLING * (len(t) - 1) + 1, TORQUE_SAMPLES))
    s = np.linspace(t[0], t[-1], count)
    curve = CubicHermiteSpline(t, profile.y, profile.yd)
    y = curve(s)
    qs, qss = curve(s, 1)[:, na:], curve(s, 2)[:, na:]
    twist = np.einsum("kij,kj->ki", kin.terms(y, jacobian=False).B, qs)  # mixed, inertial
    qp = kin.configuration(y)
    if not kin.planar:  # Pinocchio's base twist is body-local: R^T (velocity_map's transpose)
        quat = normalised_quaternion(y[:, :4])
        qp[:, 3:7] = quat
        inverse = quat * np.array([-1.0, -1.0, -1.0, 1.0])
        twist = np.concatenate([quat_rotate(inverse, twist[:, :3]),
                                quat_rotate(inverse, twist[:, 3:6])], axis=1)
    M, c = pinocchio_mass_and_bias(model, qp, np.concatenate([twist, qs], axis=1),
                                   data=kin.data)
    tau = free_base_solve(M, c, qss, model.nb)[1]
    return np.abs(tau).max(axis=0)


def run_torque_limits(model: FloatingBaseModel, ctx: RunContext | None) -> np.ndarray | None:
    """The joint torque limits (n,) N m a plan is timed for: the run's, or the URDF's."""
    return torque_limits(model) if ctx is None else ctx.torque_limits(model)


def timed_plan(model: FloatingBaseModel, kin: ZeroMomentumKinematics, y0: np.ndarray,
               law: PathLaw, profile: Reference, params: CaptureParams, *, t0: float,
               torque_limits: np.ndarray | None = None,
               at_least: float = 0.0) -> tuple[Plan, float]:
    """The plan running ``law`` from ``y0`` at ``t0`` (s), and its duration ``T`` (s).

    ``T`` is the shortest that keeps the profile's peak joint rates within
    ``max_joint_rate`` (and the model's rate limits), at least ``min_duration`` and
    ``at_least`` (s: an intercept's), and, with
    ``torque_limits`` (n,) N m, its feedforward torques within :data:`TORQUE_SHARE` of them
    (:func:`unit_time_torques`: ``T^2`` at least their peak over that share of the limit);
    the plan runs ``settle_time`` on, and stops at the joint limits less ``limit_margin``.
    """
    peak = np.abs(profile.yd[:, kin.na:]).max(axis=0)
    # the samples miss the peaks that fall between them: 3 % covers it
    T = float(max(params.min_duration, at_least, RATE_MARGIN * np.max(
        peak / joint_rate_bounds(model, params.max_joint_rate))))
    if torque_limits is not None:
        torques = unit_time_torques(model, kin, profile)
        T = max(T, float(np.sqrt(np.max(torques / (TORQUE_SHARE * torque_limits)))))
    return stopped_plan(model, kin, y0, law, params, t0=t0, T=T,
                        end=t0 + T + params.settle_time), T


def stopped_plan(model: FloatingBaseModel, kin: ZeroMomentumKinematics, y0: np.ndarray,
                 law: PathLaw, params: CaptureParams, *, t0: float, T: float, end: float
                 ) -> Plan:
    """The plan running ``law`` over ``[t0, t0 + T]`` (s), to ``end``, with its stops.

    A plan stops at the joint limits less ``limit_margin``: the tracked arm, braking from
    the plan's rate, stays within the limits themselves; a tracked arm that drifts off the
    plan onto a limit stops there (``joint_limit``).
    """
    lower, upper = plan_stops(model, params.limit_margin, y0[kin.na:])
    inner = model.has_joint_limits and bool(np.all(lower < upper))
    limit = joint_limit_event(model.with_limits(joint_limits=np.column_stack([lower, upper]))
                              if inner else model, y0[kin.na:], kin.na)
    # a joint path's reference turns the base a little: computed torque then tracks it
    # plainly (keeping the base still would hold the joints off the path)
    return Plan(kin, y0, law.law(t0, T), t0, end, () if limit is None else (limit,),
                reactionless=not law.exact, stop_at_limits=True, max_step=law.max_step * T)


def law_name(law: PathLaw) -> str:
    """The name of a plan's law in the metrics ``plan_law`` and ``plan_laws``.

    ``"joint-path"`` for one that runs the joints along its path (it turns the base within
    ``max_base_turn``), else ``"reactionless"``.
    """
    return "joint-path" if law.exact else "reactionless"


def closest_law(kin: ZeroMomentumKinematics, law: PathLaw, profile: Reference,
                goal: np.ndarray, rows: np.ndarray, lower: np.ndarray, upper: np.ndarray
                ) -> tuple[PathLaw, Reference]:
    """``law`` stopped, at rest, where its profile comes closest to ``goal`` (3,) m.

    At the sample :func:`closest_sample` picks (before the profile first comes within
    :data:`STOP_CLEARANCE` of the stops ``lower``, ``upper`` (n,) rad, or ends early:
    :meth:`PathLaw.profile`), the law with its :attr:`PathLaw.end` there (the same motion
    up to that point) and its profile: the given profile's prefix, retimed (its cubic
    Hermite at the same progress, the law's rates there), not integrated again (a wild
    law's integration errors grow, and a second profile can leave the stops before the
    first did). ``(law, profile)`` as given where that is the profile's end (or its
    start). A plan that finds no path then ends at rest, within the stops, as near as its
    path comes: where a re-plan from the tracked state can take over
    (:func:`_replan_stages`).
    """
    i = closest_sample(kin, profile, goal, rows, lower, upper)[0]
    if i == 0 or (i == len(profile.t) - 1 and profile.status != "failed"):
        return law, profile
    cut = replace(law, end=law.end * float(progress(profile.t[i], law.ramp)[0]))
    s = profile.t
    sigma = cut.end * progress(s, cut.ramp)[0]
    Y = profile.vectors(np.interp(sigma, law.end * progress(s, law.ramp)[0], s))
    terms = kin.terms(Y)
    qd = cut.rates(terms, Y[:, kin.na:], s)
    return cut, Reference(kin, s, Y, kin.rate(Y, qd, terms), "completed",
                          f"the law stopped at progress {cut.end:.4g}")


def plan_approach(model: FloatingBaseModel, state: State, goal: np.ndarray,
                  params: CaptureParams, *, t0: float,
                  ctx: RunContext | None = None, at_least: float = 0.0) -> CapturePlan:
    """The reactionless approach (:func:`approach_law`) from ``state`` at ``t0`` (s) to ``goal``.

    ``state``: zero momentum (a run from rest), e.g. where a tracked plan ended. Its
    ``found`` says whether the approach's profile ends within ``capture_tolerance / 10``
    of ``goal`` (3,) m within the joint limits less the margin.
    """
    kin = ZeroMomentumKinematics(model, state)
    y0 = kin.initial_vector(state)
    rows = independent_rows(model)
    law = approach_law(kin, y0, goal, rows, max(model.reach(), 0.1))
    profile = law.profile(kin, y0, params.samples)
    enough = params.capture_tolerance / 10.0
    miss = profile_miss(kin, profile, goal, rows,
                        *plan_stops(model, params.limit_margin, state.q), enough)
    plan, T = timed_plan(model, kin, y0, law, profile, params, t0=t0,
                         torque_limits=run_torque_limits(model, ctx), at_least=at_least)
    return CapturePlan(plan, np.array([state.q, state.q]), miss, bool(miss < enough), T, 0, 0,
                       law, profile, goal=np.asarray(goal, dtype=float))


@dataclass(frozen=True)
class StandoffTarget:
    """A point ``distance`` (m) short of a moving target's grasp point, towards ``side``.

    What a ``match_velocity`` plan aims at (the end-effector stops short of the grasp point
    on the side it comes from; :func:`plan_matching` takes it from there). ``side`` (3,) m:
    the end-effector at the run's start.
    """

    target: object
    distance: float
    side: np.ndarray

    moving = True

    def position(self, t):
        """Position (3,) m at time ``t`` (s); (N, 3) for times (N,)."""
        p = np.asarray(self.target.position(t), dtype=float)
        towards = self.side - p
        norm = np.linalg.norm(towards, axis=-1, keepdims=True)
        return p + self.distance * np.where(norm > 1e-12, towards / np.maximum(norm, 1e-300),
                                            0.0)

    def velocity(self, t):
        """The grasp point's velocity (3,) m/s (the offset's own rate is left out)."""
        return self.target.velocity(t)


def plan_matching(model: FloatingBaseModel, state: State, target: Target,
                  params: CaptureParams, *, t0: float) -> CapturePlan:
    """A reactionless stage from ``state`` at ``t0`` (s) onto a moving grasp point, at its speed.

    With ``p_0`` the end-effector at ``t0``, ``p_h(t)`` the grasp point and
    ``g = smoothstep((t - t0) / T_m)``, the end-effector is asked to follow
    ``p(t) = (1 - g) p_0 + g p_h(t)``: at rest at ``t0``, on the grasp point and moving with
    it from ``t0 + T_m`` on (for :data:`MATCH_FOLLOW` ``T_m`` more), within the reaction
    null space (:class:`PathLaw` with uniform progress, the joints held where the
    end-effector leaves them free). ``T_m`` is :data:`MATCH_TIME_FACTOR` times the time
    the grasp point takes to cover the gap at its speed, at least ``min_duration``: not
    rescaled by the rates (the target keeps its own time). ``miss_m`` is how close the
    profile comes to the grasp point (at the same time) before it leaves the joint limits
    less the margin or its rates exceed ``max_joint_rate``, ``goal`` the grasp point then;
    ``found`` where that is within ``capture_tolerance / 10`` (the tracked run is captured
    there; following the grasp point on may run into a fold of ``J_g P``).
    """
    kin = ZeroMomentumKinematics(model, state)
    y0 = kin.initial_vector(state)
    rows = independent_rows(model)
    p0 = kin.terms(y0).ee
    gap = float(np.linalg.norm((np.asarray(target.position(t0)) - p0)[rows]))
    speed = float(np.linalg.norm(np.asarray(target.velocity(t0))[rows]))
    T_m = max(params.min_duration, MATCH_TIME_FACTOR * gap / max(speed, 1e-9))
    T = (1.0 + MATCH_FOLLOW) * T_m
    s = np.linspace(0.0, 1.0, max(params.samples, 100) + 1)
    g = smoothstep(np.clip(s * T / T_m, 0.0, 1.0))[:, None]
    curve = (1.0 - g) * p0 + g * np.asarray(target.position(t0 + s * T), dtype=float)
    q = np.asarray(y0[kin.na:], dtype=float)
    # the joints held on as many knots as the curve has: the profile's step budget and its
    # sampling follow the knots (PathLaw.profile)
    law = PathLaw(make_interp_spline(s, np.repeat(q[None], len(s), axis=0), k=1),
                  make_interp_spline(s, curve[:, rows], k=3), max(model.reach(), 0.1),
                  ramp=0.0, band=APPROACH_BAND)
    profile = law.profile(kin, y0, params.samples)
    # the run is captured where the end-effector first meets the grasp point: how close the
    # profile comes, within the stops, before its rates exceed the bounds
    lower, upper = plan_stops(model, params.limit_margin, q)
    qs = profile.y[:, kin.na:]
    rates = np.abs(profile.yd[:, kin.na:]) / T
    fine = np.cumprod(within_stops(qs, lower, upper)
                      & np.all(rates <= RATE_MARGIN * joint_rate_bounds(
                          model, params.max_joint_rate), axis=1)).astype(bool)
    times = t0 + profile.t * T
    gaps = np.linalg.norm((kin.terms(profile.y).ee - target.position(times))[:, rows], axis=1)
    k = int(np.argmin(np.where(fine, gaps, np.inf))) if fine.any() else 0
    miss = float(gaps[k])
    plan = stopped_plan(model, kin, y0, law, params, t0=t0, T=T, end=t0 + T)
    return CapturePlan(plan, np.array([q, q]), miss, bool(miss < params.capture_tolerance / 10),
                       T, 0, 0, law, profile, goal=np.asarray(target.position(times[k]),
                                                              dtype=float))
