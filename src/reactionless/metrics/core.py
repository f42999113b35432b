"""Metric functions on sampled time series."""

from __future__ import annotations

import numpy as np

from reactionless.math import quat_to_matrix, rotation_angle


def attitude_change(quaternions: np.ndarray) -> float:
    """Largest rotation angle (rad) of the base from its first attitude.

    Parameters
    ----------
    quaternions : ndarray (N, 4)
        Base attitudes ``W_quat_B``, scalar last.
    """
    R0 = quat_to_matrix(quaternions[0])
    return max(rotation_angle(R0, quat_to_matrix(qk)) for qk in quaternions)


def max_norm(vectors: np.ndarray) -> float:
    """Largest Euclidean norm of the rows of ``vectors`` (N, k)."""
    if vectors.size == 0:
        return 0.0
    return float(np.max(np.linalg.norm(vectors, axis=1)))


def max_jump(series: np.ndarray) -> float:
    """Largest absolute change of any column between consecutive samples of (N, k)."""
    if len(series) < 2:
        return 0.0
    return float(np.max(np.abs(np.diff(series, axis=0))))


def momentum_drift(linear: np.ndarray, angular: np.ndarray, linear_scale: float,
                   angular_scale: float) -> float:
    """Relative drift of the total momentum from its initial value.

    ``max(max_t |P(t) - P(0)| / P_scale, max_t |L(t) - L(0)| / L_scale)`` where the scales
    are the momentum magnitudes the motion involves (for example the largest momentum the
    joint rates carry, or the initial momentum, whichever is larger).

    Parameters
    ----------
    linear : ndarray (N, 3)
        Linear momentum, kg m/s, inertial frame.
    angular : ndarray (N, 3)
        Angular momentum about the system CoM, kg m^2/s, inertial frame.
    linear_scale, angular_scale : float
        Normalising magnitudes (positive).
    """
    dP = max_norm(linear - linear[0]) / max(linear_scale, 1e-300)
    dL = max_norm(angular - angular[0]) / max(angular_scale, 1e-300)
    return float(max(dP, dL))
