"""The PD tracking law of eq. (14)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: A joint reference: time (s) -> (q_d (n,) rad, qd_d (n,) rad/s).
JointReference = Callable[[float], tuple[np.ndarray, np.ndarray]]

DEFAULT_KP = 49.0
DEFAULT_KD = 14.0


@dataclass(frozen=True)
class PDController:
    """``tau = Kp (q_d - q) + Kd (qd_d - qd)``, eq. (14); the paper's gains are 49 and 14.

    A controller is a plain callable ``controller(t, q, qd) -> tau`` with ``q``, ``qd`` the
    joint angles (n,) rad and rates (n,) rad/s and ``tau`` (n,) N m.

    Attributes
    ----------
    reference : callable
        ``t -> (q_d, qd_d)``.
    kp : float
        Proportional gain, N m / rad.
    kd : float
        Derivative gain, N m s / rad.
    """

    reference: JointReference
    kp: float = DEFAULT_KP
    kd: float = DEFAULT_KD

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Joint torques (n,) N m at time ``t`` (s)."""
        q_d, qd_d = self.reference(t)
        return self.kp * (q_d - q) + self.kd * (qd_d - qd)
