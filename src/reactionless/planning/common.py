"""Pieces shared by the strategies.

Task-space partitioning, the singularity index along a run, and the finishing touches
every result gets.
"""

from __future__ import annotations

import numpy as np

from reactionless.dynamics.kinematics import dependent_rows, independent_rows
from reactionless.dynamics.reactionless import task_singularity_index
from reactionless.model.robot import FloatingBaseModel
from reactionless.planning.kinematics import KinematicTerms, ZeroMomentumKinematics
from reactionless.planning.targets import target_metrics
from reactionless.simulation import SINGULARITY_INDEX, SimulationResult

__all__ = ["DEFAULT_MAX_JOINT_RATE", "dependent_rows", "finish", "independent_rows",
           "rate_limit_event", "singularity_of", "singularity_series"]

DEFAULT_MAX_JOINT_RATE = 2.0  # rad/s


def rate_limit_event(law, limit: float) -> tuple:
    """A reference stop event: a planned joint rate exceeds ``limit`` (rad/s).

    Near a singular configuration the planned rates grow without bound; stopping at a
    bound reports the singularity (status ``singular``) before torques run away.
    """

    def too_fast(t, y, terms):
        return limit - float(np.max(np.abs(law(t, y, terms))))

    return (too_fast, "singular", f"a planned joint rate exceeds {limit} rad/s")


def singularity_of(model: FloatingBaseModel, terms: KinematicTerms):
    """Singularity index ``S`` of eq. (18) at ``terms``: a float, or (K,) for stacked terms.

    0 where ``J_g`` is singular (:func:`~reactionless.dynamics.task_singularity_index`).
    """
    return task_singularity_index(model, terms.Hbm, terms.Jg)


def singularity_series(model: FloatingBaseModel, result: SimulationResult) -> np.ndarray:
    """``S`` (N,) of eq. (18) at every sampled state of a run, all samples at once."""
    kin = ZeroMomentumKinematics(model, result.state(0))
    Y = kin.initial_vectors(result.base_quaternion, result.q)
    return singularity_of(model, kin.terms(Y))


def finish(result: SimulationResult, *, target: np.ndarray | None, tolerance: float, info: dict,
           status: str | None = None, message: str | None = None) -> SimulationResult:
    """A copy of a run's result with the singularity series, target metrics and ``info``.

    ``status`` and ``message``, when given, replace the result's own.
    """
    S = singularity_series(result.model, result)
    merged = {**result.info, **info, "min_singularity_index": float(S.min())}
    merged.setdefault("singular_time_s", None)
    if target is not None:
        merged.update(target_metrics(result, target, tolerance))
    changes = {"series": {**result.series, SINGULARITY_INDEX: S}, "info": merged}
    if status is not None:
        changes["status"] = status
    if message is not None:
        changes["message"] = message
    return result.with_(**changes)
