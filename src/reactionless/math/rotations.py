"""Rotation helpers.

Quaternions are stored scalar-last, ``(qx, qy, qz, qw)``, as Pinocchio stores them in a
free-flyer configuration. A quaternion ``W_quat_B`` rotates base-frame vectors into the
inertial frame.
"""

from __future__ import annotations

import math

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
    return np.array([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz])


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
    R = np.array([[one - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), one - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), one - 2 * (x * x + y * y)]])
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


def _components(a: np.ndarray) -> tuple:
    """The entries along the last axis: Python floats for a vector, columns for a stack."""
    return tuple(a.tolist()) if a.ndim == 1 else tuple(np.moveaxis(a, -1, 0))


def _rotated(x, y, z, w, vx, vy, vz) -> tuple:
    """``R v`` component-wise: ``v + 2 w (u x v) + 2 u x (u x v)``, ``u`` the vector part."""
    cx, cy, cz = y * vz - z * vy, z * vx - x * vz, x * vy - y * vx
    return (vx + 2.0 * (w * cx + y * cz - z * cy),
            vy + 2.0 * (w * cy + z * cx - x * cz),
            vz + 2.0 * (w * cz + x * cy - y * cx))


def _rate(x, y, z, w, ox, oy, oz, sign: float) -> tuple:
    """``0.5 quat * [omega; 0]`` (sign +1) or ``0.5 [omega; 0] * quat`` (sign -1)."""
    return (0.5 * (w * ox + sign * (y * oz - z * oy)),
            0.5 * (w * oy + sign * (z * ox - x * oz)),
            0.5 * (w * oz + sign * (x * oy - y * ox)),
            -0.5 * (x * ox + y * oy + z * oz))


def _assemble(parts: tuple, single: bool, lead: tuple, out: np.ndarray | None = None
              ) -> np.ndarray:
    if single:
        if out is None:
            return np.array(parts)
        out[: len(parts)] = parts
        return out
    if out is None:
        out = np.empty(lead + (len(parts),))
    for i, part in enumerate(parts):
        out[..., i] = part
    return out


def normalise_quaternion(quat: np.ndarray) -> np.ndarray:
    """Scale scalar-last quaternions (4,) or (K, 4) to unit norm in place and return them.

    For a view into a larger array (the base quaternions of Pinocchio configurations in a
    right-hand side). One arithmetic for one quaternion (Python floats) and for a stack
    (columns): a stack's rows are what each row alone gives, to the bit.
    """
    if quat.ndim == 1:
        x, y, z, w = quat.tolist()
        inv = 1.0 / math.sqrt(x * x + y * y + z * z + w * w)
        quat[0], quat[1], quat[2], quat[3] = x * inv, y * inv, z * inv, w * inv
        return quat
    x, y, z, w = _components(quat)
    quat *= (1.0 / np.sqrt(x * x + y * y + z * z + w * w))[..., None]
    return quat


def normalised_quaternion(quat: np.ndarray) -> np.ndarray:
    """Unit copy of a scalar-last quaternion (4,) or of a stack of them (K, 4)."""
    return normalise_quaternion(np.array(quat, dtype=float))


def quat_rotate(quat: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R(quat) v``: a body-frame vector in the inertial frame.

    ``quat`` (4,) or (K, 4), unit, scalar last; ``v`` (3,) or (K, 3) in the body frame.
    Returns (3,) or (K, 3). No matrix is formed.
    """
    quat, v = np.asarray(quat, dtype=float), np.asarray(v, dtype=float)
    single = quat.ndim == 1 and v.ndim == 1
    parts = _rotated(*_components(quat), *_components(v))
    return _assemble(parts, single, np.broadcast_shapes(quat.shape[:-1], v.shape[:-1]))


def quat_rate(quat: np.ndarray, omega: np.ndarray, *, frame: str = "body") -> np.ndarray:
    """Time derivative of a unit scalar-last quaternion ``W_quat_B`` for an angular velocity.

    ``quat`` (4,) or (K, 4); ``omega`` (3,) or (K, 3), rad/s, in the body frame
    (``frame="body"``: ``qdot = 0.5 quat * [omega; 0]``, Pinocchio's free-flyer convention)
    or in the inertial frame (``frame="world"``: ``qdot = 0.5 [omega; 0] * quat``).
    Returns (4,) or (K, 4), 1/s.
    """
    if frame not in ("body", "world"):
        raise ValueError(f"frame must be 'body' or 'world', not '{frame}'")
    quat, omega = np.asarray(quat, dtype=float), np.asarray(omega, dtype=float)
    single = quat.ndim == 1 and omega.ndim == 1
    parts = _rate(*_components(quat), *_components(omega), 1.0 if frame == "body" else -1.0)
    return _assemble(parts, single, np.broadcast_shapes(quat.shape[:-1], omega.shape[:-1]))


def pose_rate(quat: np.ndarray, twist: np.ndarray, out: np.ndarray | None = None
              ) -> np.ndarray:
    """Rate of a pose ``(W_p_B, W_quat_B)`` moving with a body-frame twist.

    ``[quat_rotate(quat, v), quat_rate(quat, omega, frame="body")]``: the position rate
    ``W_pdot_B = R v`` (m/s) and the quaternion rate (1/s) of a free-flyer whose twist
    ``[v, omega]`` (m/s, rad/s) is given in the body frame, as Pinocchio's free-flyer
    velocity is. ``quat`` (4,) or (K, 4), unit, scalar last; ``twist`` (6,) or (K, 6).
    Returns (7,) or (K, 7), written into the first 7 entries of the last axis of ``out``
    if given (then ``out`` is returned). Component-wise arithmetic: on Python floats for
    one quaternion (the right-hand-side hot path), on columns for a stack.
    """
    if type(quat) is not np.ndarray or type(twist) is not np.ndarray:
        quat, twist = np.asarray(quat, dtype=float), np.asarray(twist, dtype=float)
    if quat.ndim == 1 and twist.ndim == 1:  # the right-hand side's hot path: floats only
        x, y, z, w = quat.tolist()
        vx, vy, vz, ox, oy, oz = twist[:6].tolist()
        px, py, pz = _rotated(x, y, z, w, vx, vy, vz)
        qx, qy, qz, qw = _rate(x, y, z, w, ox, oy, oz, 1.0)
        if out is None:
            return np.array((px, py, pz, qx, qy, qz, qw))
        out[0], out[1], out[2], out[3], out[4], out[5], out[6] = px, py, pz, qx, qy, qz, qw
        return out
    q = _components(quat)
    vx, vy, vz, ox, oy, oz = _components(twist[..., :6])
    parts = _rotated(*q, vx, vy, vz) + _rate(*q, ox, oy, oz, 1.0)
    return _assemble(parts, False, np.broadcast_shapes(quat.shape[:-1], twist.shape[:-1]),
                     out)
