"""The PD tracking law of eq. (14)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: A joint reference: time (s) -> (q_d (n,) rad, qd_d (n,) rad/s).
JointReference = Callable[[float], tuple[np.ndarray, np.ndarray]]

DEFAULT_KP = 49.0
DEFAULT_KD = 14.0

#: A PD gain: one number for every joint, or one per joint (n,).
Gain = float | np.ndarray


def as_gain(value, name: str = "gain") -> Gain:
    """Return ``value`` as a float, or as a read-only float array (n,) for per-joint gains.

    A scalar stays a Python float, so the uniform-gain law computes exactly what it did
    before per-joint gains existed; a sequence becomes a 1-D array that broadcasts against
    the joint vectors.

    Raises
    ------
    ValueError
        If ``value`` is not a number or a 1-D sequence of numbers, or has an entry that is
        not finite and positive; the message starts with ``name``.
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim > 1 or arr.size == 0:
        raise ValueError(f"{name}: expected a number or a list of numbers, one per joint")
    if not (np.all(np.isfinite(arr)) and np.all(arr > 0)):
        raise ValueError(f"{name}: every gain must be positive and finite, got {arr.tolist()}")
    if arr.ndim == 0:
        return float(arr)
    arr = arr.copy()
    arr.flags.writeable = False
    return arr


def gain_size_error(gain: Gain, n: int) -> str | None:
    """Describe why ``gain`` does not fit ``n`` joints, or return None if it does."""
    if isinstance(gain, np.ndarray) and gain.shape != (n,):
        return f"expected one number or {n} numbers (one per joint), got {gain.size}"
    return None


def describe_gain(gain: Gain) -> float | list[float]:
    """A gain as plain JSON/TOML data: a float, or a list of floats."""
    return gain.tolist() if isinstance(gain, np.ndarray) else float(gain)


def pd_torques(kp: Gain, kd: Gain, q_d, qd_d, q, qd) -> np.ndarray:
    """The PD law (14): ``tau = Kp (q_d - q) + Kd (qd_d - qd)``.

    Batched by broadcasting: the references and the states are (n,) for one configuration
    or (..., n) for many (a leading batch axis, one row per candidate or sample).

    Parameters
    ----------
    kp : float or ndarray (n,)
        Proportional gain, N m / rad: one for every joint or one per joint.
    kd : float or ndarray (n,)
        Derivative gain, N m s / rad.
    q_d, qd_d : ndarray (n,) or (..., n)
        Reference joint angles, rad, and rates, rad/s.
    q, qd : ndarray (n,) or (..., n)
        Joint angles, rad, and rates, rad/s.

    Returns
    -------
    ndarray (n,) or (..., n)
        Joint torques, N m.
    """
    return kp * (q_d - q) + kd * (qd_d - qd)


@dataclass(frozen=True)
class PDController:
    """The PD law (14) tracking one reference (:func:`pd_torques`); the paper's gains are 49, 14.

    A controller is a plain callable ``controller(t, q, qd) -> tau`` with ``q``, ``qd`` the
    joint angles (n,) rad and rates (n,) rad/s and ``tau`` (n,) N m.

    Attributes
    ----------
    reference : callable
        ``t -> (q_d, qd_d)``.
    kp, kd : float or ndarray (n,)
        Gains, N m / rad and N m s / rad, as in :func:`pd_torques`.
    max_torque : ndarray (n,) or None
        Torque limits, N m (None: unlimited).
    """

    reference: JointReference
    kp: Gain = DEFAULT_KP
    kd: Gain = DEFAULT_KD
    max_torque: np.ndarray | None = None

    def __post_init__(self):
        object.__setattr__(self, "kp", as_gain(self.kp, "kp"))
        object.__setattr__(self, "kd", as_gain(self.kd, "kd"))

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Joint torques (n,) N m at time ``t`` (s), clipped to ``max_torque`` (n,) if set."""
        q_d, qd_d = self.reference(t)
        if self.max_torque is None:
            return pd_torques(self.kp, self.kd, q_d, qd_d, q, qd)
        return np.clip(pd_torques(self.kp, self.kd, q_d, qd_d, q, qd), -self.max_torque,
                       self.max_torque)
