"""Reference profiles and the tracking laws: PD (eq. 14, 17) and computed torque."""

from reactionless.control.computed_torque import (
    DEFAULT_BASE_RATE_GAIN,
    DEFAULT_CT_KD,
    DEFAULT_CT_KP,
    ComputedTorqueController,
    reactionless_accelerations,
)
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
from reactionless.control.saturation import (
    effort_limits,
    saturate,
    saturation_summary,
    torque_limits,
)

#: The tracking laws of ``[control] tracking``: the paper's PD (14) and computed torque.
PD = "pd"
COMPUTED_TORQUE = "computed-torque"
TRACKING_LAWS = (COMPUTED_TORQUE, PD)

__all__ = [
    "COMPUTED_TORQUE", "DEFAULT_BASE_RATE_GAIN", "DEFAULT_CT_KD", "DEFAULT_CT_KP", "DEFAULT_KD",
    "DEFAULT_KP", "PD", "PROFILES", "TRACKING_LAWS", "ComputedTorqueController", "Gain",
    "JointReference", "PDController", "PointToPoint", "as_gain", "describe_gain",
    "effort_limits", "gain_size_error", "pd_torques", "quintic_velocity",
    "reactionless_accelerations", "saturate", "saturation_summary", "torque_limits",
]
