"""Strategies ``task-space`` (Sec. III-C, eq. 15-18) and ``gjm`` (the conventional baseline).

``task-space``: the end-effector's linear velocity ``v`` is independent and follows the
quintic (17) from the current end-effector position to the target in ``T`` seconds (plus a
small position feedback ``position_gain`` that removes integration drift); its angular
velocity ``omega`` is dependent, ``omega = -H~bh^d^{-1} H~bh^i v`` (16), so the motion is
reactionless; joint rates follow from ``qd = J_g^{-1} [v; omega]`` (4), tracked by PD (14).
A singularity measure is watched along the plan (``singularity_measure``: the scale-free
``"normalised"`` one by default, or ``"S"`` of eq. 18): when it falls below
``singularity_threshold`` the run stops cleanly with status ``singular`` and its time; the
joint-rate watch stops it with ``rate_limit``, a joint position limit with ``joint_limit``.
On a redundant arm ``redundancy`` adds joint rates along the free directions of
``[J_g,v; H~bm]`` that climb a measure of the distance to the singularity (see
:mod:`reactionless.planning.redundancy`); the motion stays exactly reactionless.

``gjm``: resolved motion rate control with the Generalized Jacobian,
``qd = J_g,v^+ v`` with ``J_g,v`` the linear-velocity rows of ``J_g``; no reactionless
constraint, so the base turns.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import pydantic

from reactionless.control import quintic_velocity
from reactionless.dynamics.reactionless import (
    Partition,
    coupling_to_task,
    partitioned_rates,
    singularity_index,
)
from reactionless.model.robot import FloatingBaseModel, State
from reactionless.planning.base import RunContext, StrategyParams, register
from reactionless.planning.common import (
    DEFAULT_MAX_JOINT_RATE,
    PAPER_S,
    SINGULARITY_MEASURES,
    dependent_rows,
    finish,
    independent_rows,
    joint_limit_event,
    joint_limit_metrics,
    measure_of,
    plan_singularity_series,
    rate_limit_event,
    singularity_threshold,
)
from reactionless.planning.kinematics import KinematicTerms, ZeroMomentumKinematics
from reactionless.planning.redundancy import (
    DEFAULT_REDUNDANCY_GAIN,
    NONE,
    REDUNDANCY_CHOICES,
    check_redundancy,
    quintic_weight,
    spare_motion,
)
from reactionless.planning.reference import REFERENCE_RTOL, Reference
from reactionless.planning.targets import DEFAULT_CAPTURE_TOLERANCE, check_reachable, target_vector
from reactionless.planning.tracking import Plan, plan_and_track
from reactionless.simulation import PLAN_SINGULARITY_INDEX, SimulationResult

DEFAULT_SINGULARITY_THRESHOLD = 5.0  # kg m^2 (S of eq. 18 for the planar robot)
DEFAULT_SINGULARITY_MEASURE = "normalised"
DEFAULT_POSITION_GAIN = 1.0  # 1/s


class TaskSpaceParams(StrategyParams):
    """Parameters of ``task-space``.

    Attributes
    ----------
    target : list of float
        End-effector goal, m, inertial frame ([x, y] for a planar model).
    duration : float
        ``T`` of the quintic (17), s (paper: 30 s).
    settle_time : float
        Extra time after ``T`` for PD to settle onto the target, s.
    capture_tolerance : float
        Capture radius, m.
    singularity_measure : {"normalised", "S"}
        The measure watched: the scale-free one (in [0, 1],
        :func:`~reactionless.dynamics.normalised_singularity_index`) or ``S`` of eq. (18).
    singularity_threshold : float or None
        Stop with status ``singular`` when the measure falls below this (None: the
        measure's default, 0.01 normalised or 5 kg m^2 for ``S``; 0: no watch).
    position_gain : float
        Feedback gain on the planned end-effector position, 1/s (0: pure eq. 17).
    max_joint_rate : float
        Stop with status ``rate_limit`` when a planned joint rate exceeds this, rad/s (or
        the model's joint rate limit where smaller).
    redundancy : str
        ``"none"`` (eq. 16 alone) or a measure of
        :data:`~reactionless.planning.redundancy.REDUNDANCY_MEASURES` that the arm's free
        directions climb (a redundant arm only).
    redundancy_gain : float
        Gain of that gradient step, rad/s per unit of ``d ln mu / d alpha``.
    """

    target: list[float]
    duration: float = pydantic.Field(30.0, gt=0)
    settle_time: float = pydantic.Field(5.0, ge=0)
    capture_tolerance: float = pydantic.Field(DEFAULT_CAPTURE_TOLERANCE, gt=0)
    singularity_measure: Literal[SINGULARITY_MEASURES] = DEFAULT_SINGULARITY_MEASURE  # type: ignore[valid-type]
    singularity_threshold: float | None = pydantic.Field(None, ge=0)
    position_gain: float = pydantic.Field(DEFAULT_POSITION_GAIN, ge=0)
    max_joint_rate: float = pydantic.Field(DEFAULT_MAX_JOINT_RATE, gt=0)
    redundancy: Literal[REDUNDANCY_CHOICES] = NONE  # type: ignore[valid-type]
    redundancy_gain: float = pydantic.Field(DEFAULT_REDUNDANCY_GAIN, ge=0)


class GjmParams(StrategyParams):
    """Parameters of ``gjm`` (same meaning as for ``task-space``)."""

    target: list[float]
    duration: float = pydantic.Field(20.0, gt=0)
    settle_time: float = pydantic.Field(5.0, ge=0)
    capture_tolerance: float = pydantic.Field(DEFAULT_CAPTURE_TOLERANCE, gt=0)
    position_gain: float = pydantic.Field(DEFAULT_POSITION_GAIN, ge=0)


@dataclass(frozen=True)
class QuinticPlan:
    """The quintic (17) from ``start`` to ``goal`` (3,) m, starting at ``t0`` for ``T`` s.

    ``v_start`` (3,) m/s is the initial velocity ``xdot_I`` (zero by default); the final
    velocity is zero.
    """

    start: np.ndarray
    goal: np.ndarray
    t0: float
    T: float
    rows: np.ndarray
    v_start: np.ndarray | float = 0.0

    def desired_velocity(self, t, ee: np.ndarray, gain: float) -> np.ndarray:
        """Planned velocity plus position feedback, restricted to the moving rows.

        ``t`` (s) and ``ee`` (3,) m, or times (N,) and end-effector positions (N, 3).
        """
        pos, vel = quintic_velocity(np.subtract(t, self.t0), self.T, self.start, self.goal,
                                    self.v_start)
        return (vel + gain * (pos - ee))[..., self.rows]


def task_space_rates(model: FloatingBaseModel, terms: KinematicTerms, v: np.ndarray):
    """Eq. (16) and (4): joint rates (n,) and ``S`` for independent velocity ``v``.

    Returns ``(qd, S)``; ``qd`` is zero when ``S`` vanishes (the caller stops before).
    For stacked terms (K configurations) and ``v`` (K, k_i): ``qd`` (K, n) and ``S`` (K,).
    """
    Hbh = coupling_to_task(terms.Hbm, terms.Jg)
    dep = dependent_rows(model)
    S = singularity_index(Hbh[..., dep])
    part = Partition(dep, independent_rows(model))
    if np.ndim(S):
        qd = np.zeros(terms.Jg.shape[:1] + terms.Jg.shape[2:])
        ok = S > 1e-300
        try:
            if ok.any():
                qd[ok] = _joint_rates(terms.Jg[ok], partitioned_rates(Hbh[ok], part, v[ok]))
        except np.linalg.LinAlgError:  # one matrix singular to LAPACK: each state alone
            for k in np.flatnonzero(ok):
                qd[k] = _joint_rates(terms.Jg[k], partitioned_rates(Hbh[k], part, v[k]))
        return qd, S
    if S <= 1e-300:
        return np.zeros(terms.Jg.shape[1]), 0.0
    return _joint_rates(terms.Jg, partitioned_rates(Hbh, part, v)), S


def _joint_rates(Jg: np.ndarray, xh: np.ndarray) -> np.ndarray:
    """Eq. (4) solved for the joint rates (n,) / (K, n) of task rates ``xh`` (k,) / (K, k)."""
    if Jg.shape[-2] != Jg.shape[-1]:
        return _pinv_times(Jg, xh)
    return np.linalg.solve(Jg, xh) if xh.ndim == 1 else np.linalg.solve(Jg, xh[..., None])[..., 0]


def _pinv_times(J: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``pinv(J) x``: (k, n), (k,) -> (n,), or stacked (K, k, n), (K, k) -> (K, n)."""
    if x.ndim == 1:
        return np.linalg.pinv(J) @ x
    return (np.linalg.pinv(J) @ x[..., None])[..., 0]


@dataclass(frozen=True)
class TaskSpaceSettings:
    """How a task-space motion (eq. 15-17) is planned and watched.

    Attributes
    ----------
    T : float
        Duration of the quintic (15), s.
    settle : float
        Time the plan runs on after the quintic ends, s.
    threshold : float
        The plan stops (``"singular"``) where its singularity measure falls below this
        (0: no watch).
    gain : float
        Position feedback gain of the desired velocity, 1/s.
    max_joint_rate : float
        The plan stops (``"rate_limit"``) where a planned joint rate exceeds this, rad/s
        (or the model's rate limit where smaller): near ``S = 0`` the rates grow without
        bound. A joint position limit stops it with ``"joint_limit"``.
    continue_motion : bool
        Start the quintic with the end-effector velocity that the current joint rates give
        (``xdot_I = J_g qd``), so that a stage following another one continues its motion
        instead of restarting from rest (the hybrid's smooth transition).
    redundancy : str
        Other than ``"none"``, the rates of eq. (16) get the gradient step of
        :func:`~reactionless.planning.redundancy.spare_motion` (the watches see the sum).
    redundancy_gain : float
        Its gain, rad/s.
    measure : {"S", "normalised"}
        The singularity measure ``threshold`` applies to (``"S"``, eq. 18, unless set).
    """

    T: float
    settle: float
    threshold: float
    gain: float
    max_joint_rate: float = DEFAULT_MAX_JOINT_RATE
    continue_motion: bool = False
    redundancy: str = NONE
    redundancy_gain: float = DEFAULT_REDUNDANCY_GAIN
    measure: str = PAPER_S

    def info(self) -> dict:
        """The settings as a result's ``info`` entries."""
        out = {"singularity_measure": self.measure,
               "singularity_threshold": self.threshold, "position_gain_1_s": self.gain,
               "task_space_duration_s": self.T, "settle_time_s": self.settle,
               "max_joint_rate_rad_s": self.max_joint_rate}
        if self.redundancy != NONE:
            out.update(redundancy=self.redundancy, redundancy_gain_rad_s=self.redundancy_gain)
        return out


def task_space_law(model: FloatingBaseModel, initial: State, target: np.ndarray,
                   settings: TaskSpaceSettings, *, t0: float) -> Plan:
    """The task-space plan (eq. 15-17) from ``initial`` at ``t0`` (s) to ``target`` (3,) m.

    Its reference ends with status ``"singular"`` where the singularity measure falls
    below ``settings.threshold``, ``"rate_limit"`` where a planned joint rate exceeds
    ``settings.max_joint_rate`` and ``"joint_limit"`` where a joint reaches a position
    limit (see :class:`TaskSpaceSettings`).
    """
    ts = settings
    kin = ZeroMomentumKinematics(model, initial)
    y0 = kin.initial_vector(initial)
    terms0 = kin.terms(y0)
    rows = independent_rows(model)
    v_start = 0.0
    if ts.continue_motion:
        v_start = np.zeros(3)
        v_start[: len(rows)] = (terms0.Jg @ initial.qd)[rows]
    plan = QuinticPlan(terms0.ee, target, t0, ts.T, rows, v_start)
    spare = spare_motion(model, kin, ts.redundancy, ts.redundancy_gain,
                         weight=quintic_weight(t0, ts.T))

    def law(t, y, terms):  # one state, or (without the spare motion) a stack of them
        qd = task_space_rates(model, terms, plan.desired_velocity(t, terms.ee, ts.gain))[0]
        return qd if spare is None else qd + spare(t, y, terms)

    def singular(t, y, terms):
        return measure_of(model, terms, ts.measure) - ts.threshold

    events = [rate_limit_event(law, ts.max_joint_rate, model)]
    if ts.threshold > 0:
        what = ("singularity index S" if ts.measure == PAPER_S
                else "normalised singularity measure")
        events.insert(0, (singular, "singular", f"{what} below {ts.threshold}"))
    limit = joint_limit_event(model, initial.q, kin.na)
    if limit is not None:
        events.append(limit)
    if spare is not None:
        events.append(spare.stall_event(t0))
    return Plan(kin, y0, law, t0, t0 + ts.T + ts.settle, tuple(events),
                failed_status="singular", stacks=spare is None)


def task_space_plan(model: FloatingBaseModel, initial: State, target: np.ndarray,
                    settings: TaskSpaceSettings, *, t0: float, knot_dt: float,
                    rtol: float = REFERENCE_RTOL) -> Reference:
    """The kinematic task-space reference of :func:`task_space_law`.

    Knots every ``knot_dt`` s, DOP853 at ``rtol`` (relative and absolute).
    """
    plan = task_space_law(model, initial, target, settings, t0=t0)
    return plan.reference(knot_dt=knot_dt, rtol=rtol, atol=rtol)


def task_space_stage(model: FloatingBaseModel, initial: State, target: np.ndarray,
                     settings: TaskSpaceSettings, *, t0: float, tolerance: float,
                     ctx: RunContext) -> tuple[SimulationResult, dict]:
    """Plan (eq. 15-17) and PD-track a task-space motion from ``initial`` at ``t0`` (s).

    Returns the tracked run (``captured`` within ``tolerance`` m of ``target``,
    ``singular``, ``rate_limit``, ``joint_limit``, ``stalled`` or ``timeout``) with the
    series :data:`~reactionless.simulation.PLAN_SINGULARITY_INDEX` (``S`` of the plan),
    and its ``info`` entries (``plan_min_singularity_index``, ``plan_final_singularity_index``:
    the plan's ``S`` over the run and where it ended).
    """
    plan = task_space_law(model, initial, target, settings, t0=t0)
    ref = plan.reference(knot_dt=ctx.knot_dt, rtol=REFERENCE_RTOL, atol=REFERENCE_RTOL)
    result = plan_and_track(model, initial, plan, ctx, target=target, tolerance=tolerance,
                            reference=ref)
    S_knots, S_plan = plan_singularity_series(model, ref, result.t)
    info = {**settings.info(), "plan_min_singularity_index": float(S_knots.min()),
            "plan_final_singularity_index": float(S_knots[-1])}
    for key in ("singular_time_s", "plan_stop_time_s"):
        if key in result.info:
            info[key] = result.info[key]
    result = result.with_(series={**result.series, PLAN_SINGULARITY_INDEX: S_plan})
    return result, info


@register("task-space", TaskSpaceParams, "reactionless task-level control, eq. (15)-(18)")
def run_task_space(model, initial, params: TaskSpaceParams, ctx: RunContext):
    """Run ``task-space`` (see module docstring)."""
    target = target_vector(model, params.target)
    check_reachable(model, initial, target)
    check_redundancy(model, params.redundancy)
    settings = TaskSpaceSettings(
        T=params.duration, settle=params.settle_time,
        threshold=singularity_threshold(params.singularity_measure, params.singularity_threshold),
        gain=params.position_gain, max_joint_rate=params.max_joint_rate,
        redundancy=params.redundancy, redundancy_gain=params.redundancy_gain,
        measure=params.singularity_measure)
    result, info = task_space_stage(model, initial, target, settings, t0=0.0,
                                    tolerance=params.capture_tolerance, ctx=ctx)
    return finish(result, target=target, tolerance=params.capture_tolerance, info=info)


def gjm_law(model: FloatingBaseModel, initial: State, target: np.ndarray, *, duration: float,
            settle: float, gain: float) -> Plan:
    """GJM's plan from ``initial`` to ``target`` (3,) m, inertial frame.

    The quintic (17) over ``duration`` s, then ``settle`` s more, with position feedback
    ``gain`` 1/s, resolved by the pseudo-inverse of the Generalized Jacobian's moving rows
    (eq. 4; the base turns as it will).
    """
    kin = ZeroMomentumKinematics(model, initial)
    y0 = kin.initial_vector(initial)
    rows = independent_rows(model)
    quintic = QuinticPlan(kin.terms(y0).ee, target, 0.0, duration, rows)

    def law(t, y, terms):  # one state or a stack of them
        v = quintic.desired_velocity(t, terms.ee, gain)
        return _pinv_times(terms.Jg[..., rows, :], v)

    return Plan(kin, y0, law, 0.0, duration + settle, reactionless=False, stacks=True)


@register("gjm", GjmParams, "resolved motion rate control with the Generalized Jacobian")
def run_gjm(model, initial, params: GjmParams, ctx: RunContext):
    """Run ``gjm`` (see module docstring)."""
    target = target_vector(model, params.target)
    check_reachable(model, initial, target)
    plan = gjm_law(model, initial, target, duration=params.duration,
                   settle=params.settle_time, gain=params.position_gain)
    kin = plan.kin
    ref = plan.reference(knot_dt=ctx.knot_dt)
    result = plan_and_track(model, initial, plan, ctx, target=target,
                            tolerance=params.capture_tolerance, reference=ref)
    # the baseline runs through its limits: its metrics say so, also of the plan
    plan_limits = joint_limit_metrics(model, ref.y[:, kin.na :])
    return finish(result, target=target, tolerance=params.capture_tolerance,
                  info={"position_gain_1_s": params.position_gain,
                        "task_space_duration_s": params.duration,
                        "plan_joint_limits_violated": plan_limits["joint_limits_violated"]})

