"""Strategy ``hdc``: holonomic distribution control with Algorithm 1 (Sec. III-B).

At each planning step (Algorithm 1, steps 2-5) every primitive is evolved in full
dynamics over the window ``dt``: its desired joint motion is the kinematic integral of
the primitive's rates from the current joint angles, tracked by the run's law (computed
torque, or the PD law (14)) from the current state. For each primitive the time ``t*`` in
the window at which the end-effector is closest to the goal is found, and the primitive
with the smallest such distance is chosen; the next step starts from that primitive's
state at ``t*`` (NOTES.md). The run stops when the end-effector is within the capture
tolerance (``captured``), when no primitive brings it closer by at least
``min_progress`` (``stalled``: the limitation the paper names), or at the time limit
(``timeout``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields, replace

import numpy as np
import pydantic

from reactionless.control import COMPUTED_TORQUE
from reactionless.dynamics import end_effector_position
from reactionless.model.robot import FloatingBaseModel, State
from reactionless.planning.base import RunContext, StrategyParams, register
from reactionless.planning.batch import MIN_BATCH, screen_candidates, stacked_references
from reactionless.planning.common import finish, singularity_series
from reactionless.planning.kinematics import ZeroMomentumKinematics
from reactionless.planning.primitives import AT_REST, Primitive, primitive_reference, primitives
from reactionless.planning.targets import (
    DEFAULT_CAPTURE_TOLERANCE,
    capture_condition,
    check_reachable,
    ee_distance,
    target_vector,
)
from reactionless.planning.tracking import tracking_breakpoints
from reactionless.simulation import (
    PRIMITIVE,
    Q_REF,
    IntegratorSettings,
    SimulationResult,
    output_times,
    simulate,
)
from reactionless.simulation.integrators import NonFiniteState

DEFAULT_PRIMITIVE_SPEED = 0.4  # rad/s, |zeta_dot| of eq. (13)
DEFAULT_WINDOW = 5.0  # s, the paper's dt
DEFAULT_PRESELECT = 6  # primitives confirmed in full dynamics per planning step
PREDICTOR_KNOT_DT = 0.25  # s, spacing of the predictor's distance samples
PREDICTOR_RTOL = 1e-7


class HdcParams(StrategyParams):
    """Parameters of ``hdc``.

    Attributes
    ----------
    target : list of float
        Goal point of the end-effector, m, inertial frame ([x, y] for a planar model).
    window : float
        Planning window ``dt`` of Algorithm 1, s (paper: 5 s).
    primitive_speed : float
        ``|zeta_dot|`` of eq. (13): joint-space speed of the actuated joints, rad/s.
    capture_tolerance : float
        Capture radius around the target, m.
    max_time : float
        Time limit, s.
    min_progress : float
        A step must bring the end-effector this much closer, m, or the plan has stalled.
    preselect : int
        With more primitives than this, only this many, the best by
        :meth:`Window.preselect` are evolved in full dynamics.
    """

    target: list[float]
    window: float = pydantic.Field(DEFAULT_WINDOW, gt=0)
    primitive_speed: float = pydantic.Field(DEFAULT_PRIMITIVE_SPEED, gt=0)
    capture_tolerance: float = pydantic.Field(DEFAULT_CAPTURE_TOLERANCE, gt=0)
    max_time: float = pydantic.Field(60.0, gt=0)
    min_progress: float = pydantic.Field(1e-3, ge=0)
    preselect: int = pydantic.Field(DEFAULT_PRESELECT, ge=1)

    def planned_duration(self) -> float:
        """HDC's time budget ``max_time``, s."""
        return float(self.max_time)


@dataclass(frozen=True)
class KinematicRun:
    """A candidate's screen without dynamics: its reference's samples (computed torque).

    ``t`` (N,) sample times, s; ``status`` ``"captured"`` where the reference's
    end-effector comes within the capture radius (the samples end there), else
    ``"completed"``.
    """

    t: np.ndarray
    status: str


@dataclass
class Candidate:
    """One primitive evolved over a window.

    ``usable`` is the last sample the planner may stop at (a screen can cut a window short;
    so does a joint limit: the window ends before the tracked joints pass one, where the
    reference stopped at the limit and the arm overshoots it); ``best_index`` is
    Algorithm 1's ``t*`` within ``[0, usable]``.
    """

    primitive: Primitive
    result: SimulationResult | KinematicRun
    distance: np.ndarray
    q_ref: np.ndarray
    usable: int = -1
    best_index: int = 0
    screened: bool = False
    batched: bool = False  # ranked by the stacked screen; re-run alone once chosen
    reference: object = None  # the primitive's kinematic Reference, when kept for a re-run

    def __post_init__(self):
        if self.usable < 0:
            self.usable = len(self.distance) - 1
        model = getattr(self.result, "model", None)  # a kinematic screen's run has none:
        # its reference already stops at a limit
        if model is not None and model.has_joint_limits and len(self.result.t):
            q = self.result.q
            lower, upper = model.joint_limits
            lower, upper = np.minimum(lower, q[0]), np.maximum(upper, q[0])  # a start past one
            out = np.nonzero(((q < lower) | (q > upper)).any(axis=1))[0]
            if len(out):
                self.usable = min(self.usable, max(int(out[0]) - 1, 0))
        self.settle_best()

    def settle_best(self) -> None:
        """``t*``: the capture sample, else the closest sample within the usable part."""
        if self.result.status == "captured" and self.usable == len(self.distance) - 1:
            self.best_index = self.usable
        else:
            self.best_index = int(np.argmin(self.distance[: self.usable + 1]))

    @property
    def best_distance(self) -> float:
        """Distance to the goal at ``t*``, m."""
        return float(self.distance[self.best_index])


@dataclass(frozen=True)
class Screen:
    """Extra rules for choosing among candidates (used by the hybrid's first stage).

    Attributes
    ----------
    s_floor : float
        A candidate's window is cut where its singularity index (18) (with ``normalised``:
        the scale-free measure) first falls below this (0: no cut).
    accept : callable or None
        ``accept(state, t) -> bool``; states it accepts rank before all others. Each
        candidate is checked at its ``t*`` and every ``every`` seconds along its window.
    every : float
        Spacing of the checks, s.
    """

    s_floor: float = 0.0
    accept: Callable[[State, float], bool] | None = None
    every: float = 1.0
    normalised: bool = False

    def memoized(self) -> Screen:
        """The same screen, its ``accept`` asked once per state and time (then remembered)."""
        if self.accept is None:
            return self
        accept, seen = self.accept, {}

        def once(state: State, t: float) -> bool:
            key = (float(t), *(np.asarray(getattr(state, f.name)).tobytes()
                               for f in fields(state)))
            if key not in seen:
                seen[key] = accept(state, t)
            return seen[key]

        return replace(self, accept=once)


#: Tolerance (rtol = atol) of the side-by-side screen, unless the run's own is looser. The
#: screen only ranks the candidates; the contenders are re-run alone at the run's own
#: tolerance (:meth:`Window.confirm`).
SCREEN_TOLERANCE = 1e-7

#: Candidates of a screen within this of the best (or of the capture radius) are re-run
#: alone before the choice, m: the screen's distances differ from the lone runs' by its
#: integration error, and captured candidates tie at the capture radius.
CONFIRM_MARGIN = 1e-5


#: How much closer to the goal a candidate's lone run may come than its screen shows, m:
#: the bound a screen puts on the lone run's distances (:meth:`Window.evolve_accepted`).
#: Measured: under computed torque (the reference itself) within 2.8e-4 m on the paper's
#: hybrid windows, 1e-8 m on satellite-7dof's; the PD screen within 3e-8 m
#: (benchmarks/PROFILES.md).
SCREEN_DISTANCE_BOUND = 5e-3

#: A screen whose best candidate comes no closer to the goal than ``min_progress`` times
#: this fraction decides alone that the planning step stalls (:func:`screen_stalls`).
STALL_SCREEN_FRACTION = 0.5


def screen_stalls(best: Candidate, d_now: float, min_progress: float) -> bool:
    """Whether the screened ``best`` candidate shows that the planning step stalls.

    True where it comes less than ``STALL_SCREEN_FRACTION * min_progress`` closer than
    ``d_now`` (m): a lone run would have to come ``min_progress / 2`` closer than its
    screen to make the progress the step needs, far beyond the screens' error (the paper
    robot's screens are within 2e-4 m of the lone runs, benchmarks/PROFILES.md). The
    lone runs would only be thrown away: a stalled step records nothing.
    """
    return (min_progress > 0
            and best.best_distance > d_now - STALL_SCREEN_FRACTION * min_progress)


def screen_settings(settings: IntegratorSettings) -> IntegratorSettings:
    """The integrator settings of a screen for a run integrated with ``settings``."""
    rtol, atol = max(settings.rtol, SCREEN_TOLERANCE), max(settings.atol, SCREEN_TOLERANCE)
    return IntegratorSettings(method="dop853", rtol=rtol, atol=atol,
                              max_step=settings.max_step)


@dataclass(frozen=True)
class Window:
    """One planning step of Algorithm 1 (steps 3-5): the candidates and what they aim at.

    Every candidate is evolved from ``state`` at ``t0`` to ``t1`` (module docstring).

    Attributes
    ----------
    model : FloatingBaseModel
    state : State
        Where every candidate starts (the previous step's state at its ``t*``).
    t0, t1 : float
        The window, s.
    target : ndarray (3,)
        Goal point of the end-effector, m, inertial frame.
    speed : float
        ``|zeta_dot|`` of eq. (13), rad/s.
    tolerance : float
        Capture radius, m.
    ctx : RunContext
        Tracking law, gains, integrator and sampling of the runs.
    previous : Primitive or None
        The primitive that ran up to ``t0`` (None: the first window). With computed torque
        every candidate's rates blend from its rates (from zero at a start at rest) over
        :data:`~reactionless.planning.primitives.BLEND_TIME` (the reference's
        accelerations enter the torques: no step in the rates).
    """

    model: FloatingBaseModel
    state: State
    t0: float
    t1: float
    target: np.ndarray
    speed: float
    tolerance: float
    ctx: RunContext
    previous: Primitive | None = None

    @property
    def blend_from(self) -> Primitive | None:
        """The primitive the references blend from (computed torque only), or None.

        :data:`~reactionless.planning.primitives.AT_REST` in a first window that starts
        with the joints at rest.
        """
        if self.ctx.tracking != COMPUTED_TORQUE:
            return None
        if self.previous is None:
            return AT_REST if not np.any(self.state.qd) else None
        return self.previous

    def reference(self, primitive: Primitive, *, kin=None):
        """The primitive's zero-momentum reference over the window (knots: ctx.knot_dt)."""
        return primitive_reference(self.model, self.state, self.t0, self.t1, primitive,
                                   speed=self.speed, knot_dt=self.ctx.knot_dt, kin=kin,
                                   blend_from=self.blend_from)

    def evolve(self, primitive: Primitive, reference=None) -> Candidate:
        """Evolve one primitive over the window, alone (with its capture event).

        ``reference`` is the primitive's kinematic reference if it was integrated already
        (:meth:`reference`).
        """
        model, ctx = self.model, self.ctx
        ref = reference or self.reference(primitive)
        result = simulate(model, self.state, duration=self.t1 - self.t0, t0=self.t0,
                          controller=ctx.controller(model, ref.joint, ref.joint_state),
                          integrator=ctx.integrator, output_dt=ctx.output_dt,
                          stop_conditions=[capture_condition(model, self.target, self.tolerance)],
                          stop_statuses=["captured"],
                          breakpoints=tracking_breakpoints(ctx, ref))
        return Candidate(primitive, result, ee_distance(result, self.target),
                         ref.joint_angles(result.t))

    def evolve_all(self, prims: list[Primitive], screen: Screen | None = None
                   ) -> list[Candidate]:
        """Evolve every primitive over the window.

        References side by side (:func:`~reactionless.planning.batch.stacked_references`);
        with DOP853 the candidates are screened: with PD in full dynamics side by side at
        :func:`screen_settings`, with computed torque on their references alone
        (:meth:`kinematic_screen`: that law tracks them to its integration error). Without
        a :class:`Screen` they are returned marked ``batched`` for :meth:`confirm`; with
        one that has an ``accept`` rule, the ones it could choose are evolved alone
        (:meth:`evolve_accepted`); otherwise every candidate is evolved alone.
        """
        model, state, ctx = self.model, self.state, self.ctx
        if len(prims) < MIN_BATCH:
            return [self.evolve(p) for p in prims]
        kin = ZeroMomentumKinematics(model, state)
        refs = stacked_references(kin, state, self.t0, self.t1, prims, speed=self.speed,
                                  knot_dt=ctx.knot_dt, blend_from=self.blend_from)
        if refs is None:  # a singular base block or a non-finite rate somewhere
            refs = [self.reference(p, kin=kin) for p in prims]

        def one_by_one():
            return [self.evolve(p, ref) for p, ref in zip(prims, refs, strict=True)]

        if ctx.integrator.method != "dop853" or (screen is not None and screen.accept is None):
            return one_by_one()
        if ctx.tracking == COMPUTED_TORQUE:
            screened = [self.kinematic_screen(p, ref, kin)
                        for p, ref in zip(prims, refs, strict=True)]
        else:
            try:
                runs = screen_candidates(model, state, self.t0, self.t1, refs, kp=ctx.kp,
                                         kd=ctx.kd, integrator=screen_settings(ctx.integrator),
                                         max_torque=ctx.torque_limits(model),
                                         output_dt=ctx.output_dt, target=self.target,
                                         tolerance=self.tolerance)
            except (ValueError, NonFiniteState):  # references of unequal knots, a diverging lane
                return one_by_one()
            screened = [Candidate(p, run, ee_distance(run, self.target),
                                  ref.joint_angles(run.t), batched=True, reference=ref)
                        for p, ref, run in zip(prims, refs, runs, strict=True)]
        if screen is not None:
            return self.evolve_accepted(prims, refs, screened, screen)
        return screened

    def evolve_accepted(self, prims: list[Primitive], refs: list, screened: list[Candidate],
                        screen: Screen) -> list[Candidate]:
        """The candidates that ``choose(..., screen)`` could take, evolved alone.

        A candidate's screen (``screened``: its reference under computed torque, which
        tracks it to ~1e-9 rad; the side-by-side PD run at :func:`screen_settings`) bounds
        its lone run: no sample comes closer to the goal than the screen's closest approach
        less :data:`SCREEN_DISTANCE_BOUND`. Candidates are evolved in the order of that
        bound; once the choice among those evolved is an accepted state (``screen.accept``)
        closer than the next candidate's bound, no candidate left can be chosen (its
        accepted states are all farther), and they are left out. Without an accepted state
        every candidate is evolved (the plain rule ranks them all). ``screen`` should be
        :meth:`Screen.memoized`: each choice asks it again about the states already seen.
        """
        bounds = [float(np.min(c.distance)) - SCREEN_DISTANCE_BOUND for c in screened]
        lone: dict[int, Candidate] = {}
        for k in np.argsort(bounds, kind="stable"):
            if lone:
                best = choose([replace(c, usable=-1, best_index=0, screened=False)
                               for c in lone.values()], screen)
                if best.screened and bounds[k] > best.best_distance:
                    break
            lone[int(k)] = self.evolve(prims[k], refs[k])
        return [lone[k] for k in sorted(lone)]

    def kinematic_screen(self, primitive: Primitive, ref, kin) -> Candidate:
        """A candidate ranked on its reference: the end-effector's distance at the samples.

        The samples of a lone run (every ``ctx.output_dt``), the reference interpolated
        between its knots (:meth:`~reactionless.planning.reference.Reference.vectors`); a
        reference that ended early is held at its last configuration. Ends at the first
        sample within the capture radius (status ``captured``).
        """
        t = output_times(self.t0, self.t1 - self.t0, self.ctx.output_dt)
        Y = ref.vectors(t)
        distance = np.linalg.norm(kin.terms(Y).ee - self.target, axis=1)
        inside = np.nonzero(distance <= self.tolerance)[0]
        status = "completed"
        if len(inside):
            t, distance, Y, status = (t[: inside[0] + 1], distance[: inside[0] + 1],
                                      Y[: inside[0] + 1], "captured")
        return Candidate(primitive, KinematicRun(t, status), distance, Y[:, kin.na:],
                         batched=True, reference=ref)

    def confirm(self, cands: list[Candidate]) -> Candidate:
        """Re-run alone the screened candidates that could be the choice; choose among them.

        The contenders are within a margin of the best screened ``t*`` distance or of the
        capture radius (captures tie there and are decided by the lone runs). The margin
        starts at :data:`CONFIRM_MARGIN` and grows to eight times any lone-vs-screened gap
        above a quarter of it, until it covers the screen's error.
        """
        d0 = min(c.best_distance for c in cands)
        margin = CONFIRM_MARGIN
        lone: dict[int, Candidate] = {}
        while True:
            bound = max(d0, self.tolerance) + margin
            for k, c in enumerate(cands):
                if c.best_distance <= bound and k not in lone:
                    lone[k] = self.evolve(c.primitive, c.reference)
            gap = max((abs(lone[k].best_distance - cands[k].best_distance) for k in lone
                       if cands[k].result.status != "captured"
                       and lone[k].result.status != "captured"), default=0.0)
            if gap <= margin / 4:  # (the gap only grows with the contenders: this ends)
                return choose(list(lone.values()))
            margin = 8.0 * gap

    def preselect(self, prims: list[Primitive], keep: int) -> list[Primitive]:
        """The ``keep`` primitives a kinematic predictor ranks best for the window.

        The predictor is the zero-momentum reference alone (no dynamics, no PD), at
        :data:`PREDICTOR_RTOL`, with the end-effector's distance to ``target`` every
        :data:`PREDICTOR_KNOT_DT`; primitives are ranked by their closest approach
        (README, "Spatial arms").
        """
        state, t0, t1, speed = self.state, self.t0, self.t1, self.speed
        kin = ZeroMomentumKinematics(self.model, state)
        refs = stacked_references(kin, state, t0, t1, prims, speed=speed,
                                  knot_dt=PREDICTOR_KNOT_DT, rtol=PREDICTOR_RTOL,
                                  atol=PREDICTOR_RTOL)
        if refs is None:  # a stacked run that failed: one by one
            refs = [primitive_reference(self.model, state, t0, t1, p, speed=speed,
                                        knot_dt=PREDICTOR_KNOT_DT, kin=kin,
                                        rtol=PREDICTOR_RTOL, atol=PREDICTOR_RTOL)
                    for p in prims]
        scores = [min(float(np.linalg.norm(kin.terms(y).ee - self.target))
                      for y in (ref.y[1:] if len(ref.y) > 1 else ref.y))  # held: its start
                  for ref in refs]
        order = np.argsort(scores, kind="stable")[:keep]
        return [prims[k] for k in sorted(order)]


@dataclass
class HdcOutcome:
    """What Algorithm 1 produced: the stitched run, its status, and the decisions taken."""

    result: SimulationResult | None
    status: str
    decisions: list[dict]


def hdc_search(model: FloatingBaseModel, initial: State, target: np.ndarray, *, t0: float,
               t_limit: float, window: float, speed: float, tolerance: float,
               min_progress: float, ctx: RunContext,
               progress_span: tuple[float, float] = (0.0, 1.0), screen: Screen | None = None,
               preselect: int | None = DEFAULT_PRESELECT) -> HdcOutcome:
    """Run Algorithm 1 from ``initial`` at ``t0`` until capture, stall or ``t_limit``.

    With a :class:`Screen` the choice of step 5 follows its extra rules; without one it is
    the paper's: the primitive whose ``t*`` is closest to the goal. With more primitives
    than ``preselect`` only the ones :meth:`Window.preselect` keeps are evolved in full
    dynamics (None: all of them).
    """
    prims = primitives(model.n, model.m)
    state, t = initial, t0
    d_now = float(np.linalg.norm(end_effector_position(model, state) - target))
    if d_now <= tolerance:  # step 6 holds already: no step to take
        return HdcOutcome(None, "captured", [])
    parts: list[SimulationResult] = []
    decisions: list[dict] = []
    status = "timeout"
    lo, hi = progress_span
    previous: Primitive | None = None
    while t < t_limit - 1e-9:
        t_end = min(t + window, t_limit)
        win = Window(model, state, t, t_end, target, speed, tolerance, ctx, previous)
        pool = prims
        if preselect is not None and len(prims) > preselect:
            pool = win.preselect(prims, preselect)
        step_screen = screen.memoized() if screen is not None else None
        cands = win.evolve_all(pool, step_screen)
        best = choose(cands, step_screen)
        if best.batched and not screen_stalls(best, d_now, min_progress):
            best = win.confirm(cands)  # the screen ranked them: decide and record on lone runs
        no_progress = best.best_distance > d_now - min_progress and not best.screened
        if no_progress or best.best_index == 0:
            if t_end < t + window - 1e-9:  # a window cut short by the time limit
                break
            status = "stalled"
            ctx.say(f"t = {t:.2f} s: no primitive brings the end-effector closer than "
                    f"{d_now:.4f} m; HDC stalls")
            break
        part = best.result.head(best.best_index)
        part = part.with_(series={**part.series,
                                  PRIMITIVE: np.full(len(part.t), best.primitive.code),
                                  Q_REF: best.q_ref[: best.best_index + 1]})
        parts.append(part)
        decisions.append({
            "t_start_s": t, "primitive": best.primitive.label,
            "t_best_s": float(part.t[-1]), "distance_m": best.best_distance,
            **({"screened": best.screened} if screen is not None else {}),
        })
        ctx.say(f"t = {t:.2f} s: {best.primitive.label} chosen, distance "
                f"{best.best_distance:.4f} m at t* = {part.t[-1]:.2f} s")
        state, t, d_now = part.final_state, float(part.t[-1]), best.best_distance
        previous = best.primitive
        ctx.report(lo + (hi - lo) * (t - t0) / (t_limit - t0), f"HDC t={t:.1f}s d={d_now:.3f}m")
        # Captured: the capture event fired, or a sample between two integrator steps came
        # within the tolerance (the event only sees sign changes at step ends).
        if best.best_distance <= tolerance * (1 + 1e-9):
            status = "captured"
            break
    result = SimulationResult.concatenate(parts) if parts else None
    return HdcOutcome(result, status, decisions)


def choose(cands: list[Candidate], screen: Screen | None = None) -> Candidate:
    """Algorithm 1, step 5: the candidate whose ``t*`` is closest to the goal.

    With a ``screen``: windows are first cut where ``S`` falls below ``screen.s_floor``;
    then, if ``screen.accept`` is set, the closest *accepted* state wins (its time becomes
    that candidate's ``t*``); without an accepted state the plain rule applies.
    """
    if screen is not None and screen.s_floor > 0:
        for cand in cands:
            S = singularity_series(cand.result.model, cand.result,
                                   normalised=screen.normalised)
            low = np.nonzero(S < screen.s_floor)[0]
            if len(low):
                cand.usable = max(int(low[0]) - 1, 0)
                cand.settle_best()
    ranked = sorted(cands, key=_rank)
    if screen is None or screen.accept is None:
        return ranked[0]
    best: tuple[float, int, Candidate] | None = None
    for cand in ranked:
        res = cand.result
        dt = res.t[1] - res.t[0] if len(res.t) > 1 else 1.0
        stride = max(int(round(screen.every / dt)), 1)
        checks = {cand.best_index, *range(stride, cand.usable + 1, stride), cand.usable} - {0}
        for k in sorted(checks, key=lambda k: cand.distance[k]):
            if best is not None and cand.distance[k] >= best[0]:
                break
            if screen.accept(res.state(k), float(res.t[k])):
                best = (float(cand.distance[k]), k, cand)
                break
    if best is None:
        return ranked[0]
    _, k, cand = best
    cand.best_index, cand.screened = k, True
    return cand


def _rank(cand: Candidate) -> tuple:
    """Order of :func:`choose`: captures first, the earliest first; then the closest ``t*``.

    Every candidate whose capture event fired ends at the capture radius, so their distances
    tie to round-off; the earliest capture decides among them (the same choice on every
    path, and the sooner the better for Algorithm 1).
    """
    captured = cand.result.status == "captured" and cand.best_index == len(cand.distance) - 1
    if captured:
        return (0, float(cand.result.t[cand.best_index]), cand.best_distance)
    return (1, cand.best_distance, 0.0)


def switches(decisions: list[dict]) -> int:
    """Number of changes of primitive between consecutive planning steps."""
    labels = [d["primitive"] for d in decisions]
    return sum(a != b for a, b in zip(labels[:-1], labels[1:], strict=True))


@register("hdc", HdcParams, "holonomic distribution control with Algorithm 1 (Sec. III-B)")
def run_hdc(model, initial, params: HdcParams, ctx: RunContext):
    """Run ``hdc`` (see module docstring)."""
    target = target_vector(model, params.target)
    check_reachable(model, initial, target)
    t_limit = ctx.duration or params.max_time
    out = hdc_search(model, initial, target, t0=0.0, t_limit=t_limit, window=params.window,
                     speed=params.primitive_speed, tolerance=params.capture_tolerance,
                     min_progress=params.min_progress, ctx=ctx, preselect=params.preselect)
    result = out.result
    if result is None:  # stalled at once: record the initial state only
        result = SimulationResult.from_states(
            model, np.array([0.0]), [initial], np.zeros((1, model.n)),
            series={PRIMITIVE: np.zeros(1), Q_REF: initial.q[None, :]})
    return finish(result, target=target, tolerance=params.capture_tolerance, status=out.status,
                  message=f"HDC {out.status} after {len(out.decisions)} planning steps",
                  info={"primitive_switches": switches(out.decisions),
                        "planning_steps": len(out.decisions),
                        "primitive_sequence": out.decisions,
                        "primitive_speed_rad_s": params.primitive_speed,
                        "window_s": params.window})

