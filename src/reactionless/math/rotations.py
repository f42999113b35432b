"""Rotation helpers.

Quaternions are stored scalar-last, ``(qx, qy, qz, qw)``, as Pinocchio stores them in a
free-flyer configuration. A quaternion ``W_quat_B`` rotates base-frame vectors into the
inertial frame.
"""

from __future__ import annotations

import numpy as np


def skew(v: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrix ``[v]x`` with ``skew(a) @ b == cross(a, b)``; v (3,) -> (3, 3)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def quat_from_yaw(yaw: float) -> np.ndarray:
    """Quaternion (4,), scalar last, of a rotation by ``yaw`` (rad) about the inertial z axis."""
    return np.array([0.0, 0.0, np.sin(0.5 * yaw), np.cos(0.5 * yaw)])


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of two scalar-last quaternions (4,)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ]
    )


def quat_to_matrix(quat: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a scalar-last quaternion (4,), normalised here.

    A stack of quaternions (K, 4) gives a stack of matrices (K, 3, 3).
    """
    quat = np.asarray(quat, dtype=float)
    if quat.ndim == 1:
        x, y, z, w = quat / np.linalg.norm(quat)
    else:
        x, y, z, w = (quat / np.sqrt(np.einsum("ij,ij->i", quat, quat))[:, None]).T
    one = 1.0 if quat.ndim == 1 else np.ones_like(x)
    R = np.array(
        [
            [one - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), one - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), one - 2 * (x * x + y * y)],
        ]
    )
    return R if quat.ndim == 1 else np.moveaxis(R, -1, 0)


def yaw_from_matrix(R: np.ndarray) -> float:
    """Yaw (rad) of the Z-Y-X Euler decomposition of a rotation matrix (3, 3)."""
    return float(np.arctan2(R[1, 0], R[0, 0]))


def rotation_angle(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Angle (rad, in [0, pi]) of the relative rotation ``R_a^T R_b`` between two attitudes."""
    R = R_a.T @ R_b
    # atan2 of sine and cosine keeps full precision for small angles, unlike arccos.
    s = 0.5 * np.linalg.norm([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    c = 0.5 * (np.trace(R) - 1.0)
    return float(np.arctan2(s, c))
