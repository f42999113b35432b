"""Reference profiles and the PD tracking law (eq. 14, 17)."""

from reactionless.control.pd import DEFAULT_KD, DEFAULT_KP, JointReference, PDController
from reactionless.control.profiles import PROFILES, PointToPoint, quintic_velocity

__all__ = [
    "DEFAULT_KD",
    "DEFAULT_KP",
    "PROFILES",
    "JointReference",
    "PDController",
    "PointToPoint",
    "quintic_velocity",
]
