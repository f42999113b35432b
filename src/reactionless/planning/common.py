"""Pieces shared by the strategies.

Task-space partitioning, the singularity measures along a run (``S`` of eq. 18 and the
scale-free one), the stop events of a plan (singularity, joint rates, joint limits), the
joint-limit metrics and the finishing touches every result gets.
"""

from __future__ import annotations

import numpy as np

from reactionless.dynamics.kinematics import dependent_rows, independent_rows
from reactionless.dynamics.reactionless import (
    task_normalised_singularity_index,
    task_singularity_index,
)
from reactionless.errors import ScenarioError
from reactionless.model.robot import FloatingBaseModel
from reactionless.planning.kinematics import KinematicTerms, ZeroMomentumKinematics
from reactionless.planning.targets import as_target, moves, target_metrics
from reactionless.simulation import (
    SINGULARITY_INDEX,
    SINGULARITY_MEASURE,
    TARGET_PATH,
    SimulationResult,
)

__all__ = ["DEFAULT_MAX_JOINT_RATE", "DEFAULT_SINGULARITY_THRESHOLDS", "NORMALISED",
           "PAPER_S", "SINGULARITY_MEASURES", "check_within_limits", "dependent_rows", "finish",
           "independent_rows", "joint_limit_event", "joint_limit_metrics", "measure_of",
           "normalised_singularity_of", "plan_singularity_series", "rate_limit_event",
           "singularity_of",
           "singularity_series", "singularity_threshold"]

DEFAULT_MAX_JOINT_RATE = 2.0  # rad/s

#: The singularity measures a task-space plan can watch: the scale-free one
#: (:func:`~reactionless.dynamics.normalised_singularity_index`, in [0, 1]) and ``S`` of
#: eq. (18) (kg m^2 for a planar arm, its scale the arm's).
NORMALISED, PAPER_S = "normalised", "S"
SINGULARITY_MEASURES = (NORMALISED, PAPER_S)
#: Default thresholds per measure. 0.01 for the normalised measure: on the paper's case
#: (start [-1.3, 2.9, 2.6] rad, target [2.8, -0.5] m) the plan's S = 5 is where its
#: normalised measure is 0.0089, and 0.01 stops that plan within 1 ms of where S = 5 does.
DEFAULT_SINGULARITY_THRESHOLDS = {NORMALISED: 0.01, PAPER_S: 5.0}

#: A joint-limit event stops this far (rad or m) beyond the bound it watches, so that a
#: plan starting on a bound and leaving it inwards does not fire at once.
LIMIT_SLACK = 1e-9
#: rad, inside the limit where a tracked arm's limit watch stops the run
TRACKED_LIMIT_INSET = 1e-6
#: rad (or m): how far beyond a limit a joint must go for ``joint_limits_violated``. A plan
#: from a start on a limit stops LIMIT_SLACK beyond it, localised to round-off past that
VIOLATION_TOLERANCE = 10 * LIMIT_SLACK


def singularity_threshold(measure: str, threshold: float | None) -> float:
    """``threshold``, or the default of ``measure`` when None.

    The defaults are :data:`DEFAULT_SINGULARITY_THRESHOLDS`.
    """
    return DEFAULT_SINGULARITY_THRESHOLDS[measure] if threshold is None else float(threshold)


def rate_limit_event(law, limit: float, model: FloatingBaseModel | None = None) -> tuple:
    """A reference stop event (status ``rate_limit``): a planned joint rate exceeds its bound.

    The bound is ``limit`` (rad/s), or the model's
    :attr:`~reactionless.model.FloatingBaseModel.joint_rate_limits` where smaller. Near a
    singular configuration the planned rates grow without bound; this watch stops the plan
    before torques run away (the plan's own measure may still be above its threshold).
    """
    bound = np.full(1, float(limit)) if model is None else np.minimum(limit,
                                                                      model.joint_rate_limits)

    def too_fast(t, y, terms):
        return float(np.min(bound - np.abs(law(t, y, terms))))

    words = (f"a planned joint rate exceeds {limit} rad/s" if model is None
             or np.all(bound == limit) else "a planned joint rate exceeds its limit")
    return (too_fast, "rate_limit", words)


def joint_limit_event(model: FloatingBaseModel, q0: np.ndarray, na: int) -> tuple | None:
    """A reference stop event (status ``joint_limit``): a joint reaches a position limit.

    ``q0`` (n,) rad: the plan's start; a start beyond a bound (a tracked state a little
    past it) is taken as that joint's bound instead, so the plan never goes further out.
    ``na``: the attitude entries before the joint angles in the reference vector ``y``.
    None when the model has no finite limit.
    """
    if not model.has_joint_limits:
        return None
    lower, upper = model.joint_limits
    lo = np.minimum(lower, q0) - LIMIT_SLACK
    hi = np.maximum(upper, q0) + LIMIT_SLACK

    def at_limit(t, y, terms):  # y (na + n,) -> float, or (K, na + n) -> (K,)
        q = y[..., na:]
        margin = np.min(np.minimum(q - lo, hi - q), axis=-1)
        return float(margin) if margin.ndim == 0 else margin

    return (at_limit, "joint_limit", "a joint reached its position limit")


def joint_limit_condition(model: FloatingBaseModel, q0: np.ndarray):
    """Stop condition ``(t, state) -> margin`` (rad) for :func:`simulate`.

    The tracked arm's smallest distance (rad) of a joint to its position limit less
    :data:`TRACKED_LIMIT_INSET` (the event's localisation stays inside the limit), or to
    ``q0`` (n,) rad where that is nearer the limit (a start on it, :data:`LIMIT_SLACK`
    out); None when the model has no finite limit.
    """
    if not model.has_joint_limits:
        return None
    lower, upper = model.joint_limits
    lo = np.minimum(lower + TRACKED_LIMIT_INSET, q0 - LIMIT_SLACK)
    hi = np.maximum(upper - TRACKED_LIMIT_INSET, q0 + LIMIT_SLACK)
    nq_base = model.nq_base

    def of_configuration(t: float, qp: np.ndarray) -> float:
        q = qp[nq_base:]
        return float(np.min(np.minimum(q - lo, hi - q)))

    def condition(t: float, state) -> float:
        return of_configuration(t, model.to_pinocchio(state)[0])

    condition.of_configuration = of_configuration  # simulate's fast path for events
    return condition


def joint_limit_margins(model: FloatingBaseModel, q: np.ndarray) -> np.ndarray:
    """Distance to the nearest limit, (K,) rad, of joint angles ``q`` (K, n).

    (A float for ``q`` (n,).) Negative where a joint is beyond one, ``inf`` without limits.
    """
    lower, upper = model.joint_limits
    q = np.asarray(q, dtype=float)
    return np.min(np.minimum(q - lower, upper - q), axis=-1)


def joint_limit_metrics(model: FloatingBaseModel, q_series: np.ndarray) -> dict:
    """``joint_limit_margin_rad`` and ``joint_limits_violated`` of joint angles (N, n) rad.

    The margin is the smallest distance to a limit over the samples (negative when a
    joint went beyond one), None when the arm has no limits; ``joint_limits_violated`` is
    whether it is below ``-VIOLATION_TOLERANCE`` (1e-8 rad: an arm that starts on a limit
    sits on it to round-off, and a plan from there stops 1e-9 rad beyond it).
    """
    if not model.has_joint_limits or len(q_series) == 0:
        return {"joint_limit_margin_rad": None, "joint_limits_violated": False}
    margin = float(np.min(joint_limit_margins(model, np.atleast_2d(q_series))))
    return {"joint_limit_margin_rad": margin,
            "joint_limits_violated": bool(margin < -VIOLATION_TOLERANCE)}


def check_within_limits(model: FloatingBaseModel, q: np.ndarray, name: str,
                        joints: np.ndarray | None = None) -> None:
    """Raise :class:`ScenarioError` if joint angles ``q`` are outside the position limits.

    ``q`` (rad, m for a prismatic joint) of ``joints`` (0-based, default all); the one-line
    message names ``name``.
    """
    lower, upper = model.joint_limits
    idx = np.arange(model.n) if joints is None else np.asarray(joints)
    q = np.asarray(q, dtype=float)
    for k, j in enumerate(idx):
        if not lower[j] <= q[k] <= upper[j]:
            unit = "m" if model.prismatic[j] else "rad"
            raise ScenarioError(f"{name}[{k}]: {q[k]:.6g} {unit} is outside joint {j + 1}'s "
                                f"limits [{lower[j]:.6g}, {upper[j]:.6g}]")


def singularity_of(model: FloatingBaseModel, terms: KinematicTerms):
    """Singularity index ``S`` of eq. (18) at ``terms``: a float, or (K,) for stacked terms.

    0 where ``J_g`` is singular (:func:`~reactionless.dynamics.task_singularity_index`).
    """
    return task_singularity_index(model, terms.Hbm, terms.Jg)


def normalised_singularity_of(model: FloatingBaseModel, terms: KinematicTerms):
    """The scale-free singularity measure in [0, 1] at ``terms``.

    A float, or (K,) for stacked terms
    (:func:`~reactionless.dynamics.task_normalised_singularity_index`).
    """
    return task_normalised_singularity_index(model, terms.Hbm, terms.Jg)


def measure_of(model: FloatingBaseModel, terms: KinematicTerms, measure: str):
    """The singularity measure ``measure`` (:data:`SINGULARITY_MEASURES`) at ``terms``."""
    if measure == PAPER_S:
        return singularity_of(model, terms)
    return normalised_singularity_of(model, terms)


def singularity_series(model: FloatingBaseModel, result: SimulationResult, *,
                       normalised: bool = False) -> np.ndarray:
    """``S`` (N,) of eq. (18) at every sampled state of a run, all samples at once.

    With ``normalised``: the scale-free measure (:func:`normalised_singularity_of`).
    """
    kin = ZeroMomentumKinematics(model, result.state(0))
    Y = kin.initial_vectors(result.base_quaternion, result.q)
    terms = kin.terms(Y)
    return normalised_singularity_of(model, terms) if normalised else singularity_of(model,
                                                                                     terms)


def plan_singularity_series(model: FloatingBaseModel, ref, times: np.ndarray
                            ) -> tuple[np.ndarray, np.ndarray]:
    """``S`` of eq. (18) of a plan's reference ``ref``.

    At its knots (N_knots,), and mapped to the sample times ``times`` (N,) s (linear
    between knots, held outside them).
    """
    S = np.atleast_1d(singularity_of(model, ref.kin.terms(ref.y)))
    return S, np.interp(np.asarray(times, dtype=float), ref.t, S)


def finish(result: SimulationResult, *, target, tolerance: float, info: dict,
           status: str | None = None, message: str | None = None) -> SimulationResult:
    """A copy of a run's result with the singularity series, metrics and ``info``.

    Series :data:`~reactionless.simulation.SINGULARITY_INDEX` (``S`` of eq. 18) and
    :data:`~reactionless.simulation.SINGULARITY_MEASURE` (the scale-free measure) of the
    tracked states; metrics ``min_singularity_index``, ``min_singularity_measure``,
    :func:`joint_limit_metrics`; with a moving ``target`` (a
    :class:`~reactionless.planning.targets.Target`, or a point (3,) m) the series
    :data:`~reactionless.simulation.TARGET_PATH`. ``status`` and ``message``, when given,
    replace the result's own.
    """
    model = result.model
    kin = ZeroMomentumKinematics(model, result.state(0))
    terms = kin.terms(kin.initial_vectors(result.base_quaternion, result.q))
    S, N = singularity_of(model, terms), normalised_singularity_of(model, terms)
    merged = {**result.info, **info, "min_singularity_index": float(S.min()),
              "min_singularity_measure": float(N.min()),
              **joint_limit_metrics(model, result.q)}
    merged.setdefault("singular_time_s", None)
    series = {**result.series, SINGULARITY_INDEX: S, SINGULARITY_MEASURE: N}
    if target is not None:
        merged.update(target_metrics(result, target, tolerance))
        if moves(target):
            series[TARGET_PATH] = as_target(target).position(result.t)
    changes = {"series": series, "info": merged}
    if status is not None:
        changes["status"] = status
    if message is not None:
        changes["message"] = message
    return result.with_(**changes)
