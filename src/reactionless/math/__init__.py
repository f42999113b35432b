"""Small math helpers: rotations, quaternions, skew matrices (no robot knowledge)."""

from reactionless.math.arrays import as_vector, jsonable
from reactionless.math.interpolation import cubic_hermite
from reactionless.math.rotations import (
    normalised_quaternion,
    quat_from_yaw,
    quat_multiply,
    quat_rate,
    quat_rotate,
    quat_to_matrix,
    rotation_angle,
    skew,
    yaw_from_matrix,
)

__all__ = [
    "as_vector", "cubic_hermite", "jsonable", "normalised_quaternion", "quat_from_yaw",
    "quat_multiply", "quat_rate", "quat_rotate", "quat_to_matrix", "rotation_angle", "skew",
    "yaw_from_matrix",
]
