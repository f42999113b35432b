"""Validation: independent oracles (MuJoCo) and the tolerance rule the tests share.

:mod:`reactionless.validation.mujoco` imports MuJoCo lazily (a test extra); importing this
package does not need it.
"""

from reactionless.validation.compare import assert_relative, relative_error
from reactionless.validation.mujoco import (
    MujocoOracle,
    MujocoRun,
    MujocoUnavailable,
    PDGains,
    import_mujoco,
)
from reactionless.validation.sampling import random_state

__all__ = [
    "MujocoOracle",
    "MujocoRun",
    "MujocoUnavailable",
    "PDGains",
    "assert_relative",
    "import_mujoco",
    "random_state",
    "relative_error",
]
