"""Plan, then track in full dynamics: the sequence every reference-based strategy runs.

A :class:`Plan` is a planner's joint-rate law from a start state over a time span, with
its stop conditions; :meth:`Plan.reference` integrates it into a kinematic
:class:`~reactionless.planning.reference.Reference` (zero momentum, so exactly
reactionless for a reactionless law). :func:`plan_and_track` integrates the reference,
tracks it with the run's law (computed torque, or PD (14): ``RunContext.tracking``) in the
floating-base dynamics of eq. (1), stops at capture
when there is a target, and sets the run's status from the plan and the run:

1. ``captured``: the end-effector came within the tolerance of the target;
2. the plan's own stop (its reference ends there; ``info["plan_stop_time_s"]`` says when):
   ``singular`` where its singularity measure fell below its threshold (also
   ``info["singular_time_s"]``), ``rate_limit`` where a planned joint rate exceeded its
   bound, ``joint_limit`` where a joint reached a position limit, ``stalled`` where the
   plan stopped making progress;
3. ``timeout``: a target was not reached by the end of the reference;
4. otherwise the run's own status (``completed``, or ``failed``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from reactionless.control import PD
from reactionless.model.robot import FloatingBaseModel, State
from reactionless.planning.base import RunContext
from reactionless.planning.common import joint_limit_condition
from reactionless.planning.kinematics import ZeroMomentumKinematics
from reactionless.planning.reference import (
    REFERENCE_ATOL,
    REFERENCE_RTOL,
    Law,
    Reference,
    integrate_reference,
)
from reactionless.planning.targets import capture_condition
from reactionless.simulation import Q_REF, SimulationResult, simulate

#: Reference statuses that end a run with that status (:func:`plan_and_track`).
PLAN_STOPS = ("singular", "rate_limit", "joint_limit", "stalled")


@dataclass(frozen=True)
class Plan:
    """A joint-rate law to integrate from a start over ``[t0, t1]`` s.

    Attributes
    ----------
    kin : ZeroMomentumKinematics
        The zero-momentum kinematics of the start state.
    y0 : ndarray (na + n,)
        The start's reference vector ``[attitude, q]``.
    law : callable
        ``(t, y, terms) -> qd_d`` (n,) rad/s, see :data:`~reactionless.planning.reference.Law`.
    t0, t1 : float
        Start and end of the plan, s.
    events : sequence of (callable, label[, description])
        Terminal stop conditions of the reference (see
        :func:`~reactionless.planning.reference.integrate_reference`).
    failed_status : str
        The reference's status when its integration fails (task space: ``"singular"``, the
        plan ran into ``S = 0`` faster than its event could see).
    reactionless : bool
        Whether the law's rates are reactionless (GJM's are not): computed torque keeps
        the base still only on a reactionless plan.
    stop_at_limits : bool
        Stop the tracked run where a joint reaches its position limit (status
        ``joint_limit``: :func:`~reactionless.planning.common.joint_limit_condition`).
    max_step : float
        The reference integration's longest step, s (:func:`integrate_reference`'s
        ``max_step``: a law with a strong feedback needs it for accurate knots).
    stacks : bool
        Whether ``law`` also takes N states at once (times (N,), vectors (N, na + n), their
        stacked terms -> rates (N, n)): the reference's knots are then evaluated in one call.
    """

    kin: ZeroMomentumKinematics
    y0: np.ndarray
    law: Law
    t0: float
    t1: float
    events: Sequence[tuple] = ()
    failed_status: str = "failed"
    reactionless: bool = True
    stacks: bool = False
    stop_at_limits: bool = False
    max_step: float = float("inf")

    def reference(self, *, knot_dt: float, rtol: float = REFERENCE_RTOL,
                  atol: float = REFERENCE_ATOL) -> Reference:
        """The kinematic reference, knots every ``knot_dt`` s, DOP853 at ``rtol``/``atol``."""
        ref = integrate_reference(self.kin, self.y0, self.law, self.t0, self.t1,
                                  knot_dt=knot_dt, events=self.events, rtol=rtol, atol=atol,
                                  stacked_law=self.law if self.stacks else None,
                                  max_step=self.max_step)
        if ref.status == "failed" and self.failed_status != "failed":
            ref = Reference(ref.kin, ref.t, ref.y, ref.yd, self.failed_status, ref.message)
        return ref


def plan_and_track(model: FloatingBaseModel, initial: State, plan: Plan, ctx: RunContext, *,
                   target: np.ndarray | None = None, tolerance: float | None = None,
                   breakpoints: Sequence[float] = (), reference: Reference | None = None
                   ) -> SimulationResult:
    """Integrate ``plan``'s reference and track it from ``initial`` (see the module docstring).

    Parameters
    ----------
    model : FloatingBaseModel
    initial : State
        The state at ``plan.t0`` (mixed base velocity, inertial frame).
    plan : Plan
    ctx : RunContext
        Gains of (14), integrator, sampling (the reference's knots are ``ctx.knot_dt``
        apart).
    target : ndarray (3,), optional
        End-effector goal, m, inertial frame: the run stops within ``tolerance`` (m) of it.
    breakpoints : sequence of float
        Times (s) where the reference is not smooth (the integrator restarts there).
    reference : Reference, optional
        The plan's reference when the caller has integrated it already.

    Returns
    -------
    SimulationResult
        With the series :data:`~reactionless.simulation.Q_REF`; ``info["plan_stop_time_s"]``
        for a plan that stopped early (and ``info["singular_time_s"]`` for ``singular``).
        A tracking whose integration failed (a non-finite state, a step bound) keeps its
        ``failed`` status and message.
    """
    ref = reference if reference is not None else plan.reference(knot_dt=ctx.knot_dt)
    result = track(model, initial, ref, t0=plan.t0, ctx=ctx, target=target,
                   tolerance=tolerance, breakpoints=breakpoints,
                   reactionless=plan.reactionless, stop_at_limits=plan.stop_at_limits)
    if result.status == "captured":
        return result.with_(message=f"captured at t = {result.t[-1]:.3f} s")
    if result.status == "failed":  # the integration itself failed: that is the outcome
        return result
    cut = ctx.duration is not None and ctx.duration < ref.t_end  # before the plan's stop
    if ref.status in PLAN_STOPS and not cut:
        info = {**result.info, "plan_stop_time_s": float(ref.t_end)}
        if ref.status == "singular":
            info["singular_time_s"] = float(ref.t_end)
        return result.with_(status=ref.status, message=f"{ref.status}: {ref.message}",
                            info=info)
    if target is not None:
        return result.with_(status="timeout", message=f"not within {tolerance} m of the "
                            f"target by t = {result.t[-1]:.2f} s")
    return result


def track(model: FloatingBaseModel, initial: State, ref: Reference, *, t0: float,
          ctx: RunContext, target: np.ndarray | None = None, tolerance: float | None = None,
          breakpoints: Sequence[float] = (), reactionless: bool = True,
          stop_at_limits: bool = False) -> SimulationResult:
    """Track ``ref`` from ``initial`` at ``t0`` (s) to its end, or to capture.

    The tracking law is the context's (:meth:`RunContext.controller`: computed torque or
    PD (14)); ``reactionless`` says whether ``ref`` is (computed torque keeps the base
    still only then); with ``stop_at_limits`` the run stops (``joint_limit``) where a joint
    reaches its position limit. The run is sampled every
    :meth:`RunContext.sample_interval` of its duration (``output_dt``, coarser for a
    reference longer than ``max_samples`` of it). The share of the reference's span
    tracked so far goes to ``ctx.report`` (at the knots, where the law restarts the
    integrator).

    A reference that ends at ``t0`` gives the one-sample run of the start. With a
    ``target``, a start within ``tolerance`` is captured there: the stop condition only
    sees the end-effector cross the tolerance sphere (inwards or, from inside, outwards).
    """
    stops, statuses, inside = [], [], False
    if target is not None:
        capture = capture_condition(model, target, tolerance)
        stops, statuses = [capture], ["captured"]
        inside = capture(t0, initial) <= 0.0
    limits = joint_limit_condition(model, initial.q) if stop_at_limits else None
    if limits is not None:
        stops, statuses = [*stops, limits], [*statuses, "joint_limit"]
    t_end = ref.t_end if ctx.duration is None else min(ref.t_end, ctx.duration)
    duration = t_end - t0
    at_start = inside or duration <= 0
    output_dt = ctx.output_dt if at_start else ctx.sample_interval(duration)
    if output_dt > ctx.output_dt:
        ctx.say(f"a reference of {duration:.6g} s: sampled every {output_dt:.4g} s, not "
                f"{ctx.output_dt:g} s ({ctx.max_samples} samples at most, "
                "simulation.max_samples)")

    def progress(fraction: float) -> None:
        ctx.report(fraction, f"tracking in full dynamics: t = {t0 + fraction * duration:.0f} "
                             f"of {t_end:.0f} s")

    result = simulate(model, initial, duration=ctx.output_dt if at_start else duration, t0=t0,
                      controller=ctx.controller(model, ref.joint, ref.joint_state,
                                                reactionless=reactionless),
                      integrator=ctx.integrator, output_dt=output_dt,
                      stop_conditions=stops, stop_statuses=statuses,
                      breakpoints=tracking_breakpoints(ctx, ref, breakpoints),
                      progress=None if at_start or ctx.progress is None else progress)
    if at_start:
        result = result.head(0)
        if inside:
            result = result.with_(status="captured")
    return result.with_(series={**result.series, Q_REF: ref.joint_angles(result.t)})


def tracking_breakpoints(ctx: RunContext, ref: Reference, breakpoints: Sequence[float] = ()
                         ) -> list[float]:
    """Where the integrator restarts while ``ref`` is tracked with ``ctx``'s law, s.

    ``breakpoints`` and, under computed torque, every interior knot of ``ref``: that law
    feeds the spline's accelerations forward, whose derivative jumps at each knot, so the
    closed loop is smooth between knots only (stepping across one costs DOP853 dozens of
    rejected steps).
    """
    if ctx.tracking == PD:
        return sorted(breakpoints)
    return sorted({*breakpoints, *ref.t[1:-1].tolist()})

