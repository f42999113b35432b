"""Pieces shared by the strategies.

Task-space partitioning, the singularity index along a run, and the finishing touches
every result gets.
"""

from __future__ import annotations

import numpy as np

from reactionless.dynamics.reactionless import singularity_index
from reactionless.model.robot import PLANAR, FloatingBaseModel
from reactionless.planning.kinematics import KinematicTerms, ZeroMomentumKinematics
from reactionless.planning.targets import target_metrics
from reactionless.simulation import SINGULARITY_INDEX, SimulationResult
from reactionless.simulation.paths import plain

DEFAULT_MAX_JOINT_RATE = 2.0  # rad/s


def rate_limit_event(law, limit: float) -> tuple:
    """A reference stop event: a planned joint rate exceeds ``limit`` (rad/s).

    Near a singular configuration the planned rates grow without bound; stopping at a
    bound reports the singularity (status ``singular``) before torques run away.
    """

    def too_fast(t, y, terms):
        return limit - float(np.max(np.abs(law(t, y, terms))))

    return (too_fast, "singular", f"a planned joint rate exceeds {limit} rad/s")


def dependent_rows(model: FloatingBaseModel) -> np.ndarray:
    """Dependent end-effector velocity components of eq. (15): the angular velocity."""
    return np.array([2]) if model.kind == PLANAR else np.array([3, 4, 5])


def independent_rows(model: FloatingBaseModel) -> np.ndarray:
    """Independent components of eq. (15): the linear velocity (vx, vy[, vz])."""
    return np.array([0, 1]) if model.kind == PLANAR else np.array([0, 1, 2])


def task_coupling_of(terms: KinematicTerms) -> np.ndarray | None:
    """``H~bh = H~bm J_g^{-1}`` (pseudo-inverse if not square); None if ``J_g`` is singular."""
    Jg = terms.Jg
    if Jg.shape[0] == Jg.shape[1]:
        try:
            return np.linalg.solve(Jg.T, terms.Hbm.T).T
        except np.linalg.LinAlgError:
            return None
    return terms.Hbm @ np.linalg.pinv(Jg)


def singularity_of(model: FloatingBaseModel, terms: KinematicTerms) -> float:
    """Singularity index ``S`` of eq. (18) at ``terms`` (0 where ``J_g`` is singular)."""
    Hbh = task_coupling_of(terms)
    if Hbh is None or not np.all(np.isfinite(Hbh)):
        return 0.0
    return singularity_index(Hbh[:, dependent_rows(model)])


def singularity_series(model: FloatingBaseModel, result: SimulationResult) -> np.ndarray:
    """``S`` (N,) of eq. (18) at every sampled state of a run.

    All samples at once (:meth:`ZeroMomentumKinematics.coupling_terms` and stacked linear
    algebra); sample by sample by :func:`singularity_of` on the plain path, or where a
    ``J_g`` is singular (S = 0 there).
    """
    kin = ZeroMomentumKinematics(model, result.state(0))
    Y = kin.initial_vectors(result.base_quaternion, result.q)
    if not plain():
        try:
            return singularity_indices(model, *kin.coupling_terms(Y))
        except np.linalg.LinAlgError:
            pass
    return np.array([singularity_of(model, kin.terms(y)) for y in Y])


def singularity_indices(model: FloatingBaseModel, Hbm: np.ndarray, Jg: np.ndarray
                        ) -> np.ndarray:
    """``S`` (K,) of eq. (18) from stacked ``H~bm`` (K, m, n) and ``J_g`` (K, k, n).

    As :func:`singularity_of` row by row; raises ``LinAlgError`` if a square ``J_g`` is
    singular.
    """
    if Jg.shape[1] == Jg.shape[2]:
        Hbh = np.linalg.solve(np.swapaxes(Jg, 1, 2), np.swapaxes(Hbm, 1, 2))
        Hbh = np.swapaxes(Hbh, 1, 2)
    else:
        Hbh = Hbm @ np.linalg.pinv(Jg)
    Hd = Hbh[:, :, dependent_rows(model)]
    S = np.sqrt(np.maximum(np.linalg.det(Hd @ np.swapaxes(Hd, 1, 2)), 0.0))
    S[~np.all(np.isfinite(Hbh.reshape(len(Hbh), -1)), axis=1)] = 0.0
    return S


def finish(
    result: SimulationResult,
    *,
    target: np.ndarray | None,
    tolerance: float,
    info: dict,
    status: str | None = None,
    message: str | None = None,
) -> SimulationResult:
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
