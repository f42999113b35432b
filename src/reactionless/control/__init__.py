"""Reference profiles and the PD tracking law (eq. 14, 17)."""

from reactionless.control.pd import (
    DEFAULT_KD,
    DEFAULT_KP,
    Gain,
    JointReference,
    PDController,
    as_gain,
    describe_gain,
    gain_size_error,
    pd_torques,
)
from reactionless.control.profiles import PROFILES, PointToPoint, quintic_velocity

__all__ = [
    "DEFAULT_KD", "DEFAULT_KP", "PROFILES", "Gain", "JointReference", "PDController",
    "PointToPoint", "as_gain", "describe_gain", "gain_size_error", "pd_torques", "quintic_velocity",
]
