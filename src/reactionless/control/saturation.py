"""Joint torque limits: where they come from, the clip, and what a run reports of it."""

from __future__ import annotations

import numpy as np

from reactionless.errors import ScenarioError
from reactionless.model.robot import FloatingBaseModel

#: An effort limit at or above this (N m) means "no limit": the URDF loader writes 1e10
#: for a joint without limits (``continuous`` joints, the built-in models).
UNBOUNDED_EFFORT = 1e10


def effort_limits(model: FloatingBaseModel) -> np.ndarray | None:
    """The URDF's joint effort limits (n,) N m, or None when no joint has one.

    Positive, finite entries below :data:`UNBOUNDED_EFFORT` are limits; the others are
    ``inf`` (that joint unlimited).
    """
    effort = np.array(model.pin_model.effortLimit[-model.n :], dtype=float)
    limited = np.isfinite(effort) & (effort > 0) & (effort < UNBOUNDED_EFFORT)
    if not limited.any():
        return None
    return np.where(limited, effort, np.inf)


def torque_limits(model: FloatingBaseModel, max_torque=None) -> np.ndarray | None:
    """The joint torque limits (n,) N m of a run: ``max_torque`` or the URDF's efforts.

    ``max_torque`` is one positive number for every joint or one per joint; None takes
    :func:`effort_limits`. Returns None for a run without limits.

    Raises
    ------
    ScenarioError
        If ``max_torque`` has the wrong size or a value that is not positive.
    """
    if max_torque is None:
        return effort_limits(model)
    limits = np.asarray(max_torque, dtype=float)
    if limits.ndim > 1 or (limits.ndim == 1 and limits.shape != (model.n,)):
        raise ScenarioError(f"control.max_torque: expected one number or {model.n} numbers "
                            f"(one per joint), got {limits.size}")
    if not np.all(limits > 0):
        raise ScenarioError(f"control.max_torque: every limit must be positive, got "
                            f"{limits.tolist()}")
    return np.broadcast_to(limits, (model.n,)).copy()


def saturate(tau: np.ndarray, limits: np.ndarray | None) -> np.ndarray:
    """``tau`` (n,) or (..., n) N m clipped to ``[-limits, limits]`` (None: unchanged)."""
    return tau if limits is None else np.clip(tau, -limits, limits)


def saturation_summary(t: np.ndarray, tau: np.ndarray, limits: np.ndarray | None) -> dict:
    """``torque_saturated``, ``saturated_time_s`` and ``saturated_samples`` of a run's samples.

    A sample is saturated where a joint's torque is at its limit (to 1e-9 relative). The
    time is the sum of the sampling intervals (s) that start at a saturated sample (0 where
    only the last sample, or one repeated at a stage's start, is); the count is of samples.

    Parameters
    ----------
    t : ndarray (N,)
        Sample times, s.
    tau : ndarray (N, n)
        Joint torques, N m.
    limits : ndarray (n,) or None
    """
    if limits is None or len(t) == 0:
        return {"torque_saturated": False, "saturated_time_s": 0.0, "saturated_samples": 0}
    at_limit = np.any(np.abs(tau) >= limits * (1.0 - 1e-9), axis=1)
    dt = np.append(np.diff(t), 0.0)
    return {"torque_saturated": bool(at_limit.any()),
            "saturated_time_s": float(np.sum(dt[at_limit])),
            "saturated_samples": int(at_limit.sum())}
