"""Robot models on a free-floating base: built-in robots and URDF loading."""

from reactionless.model.builtin import (
    BUILTIN_MODELS,
    builtin_model,
    default_gains,
    model_default_gains,
    planar_chain_urdf,
    satellite_7dof_urdf,
)
from reactionless.model.robot import PLANAR, SPATIAL, FloatingBaseModel, State

__all__ = [
    "BUILTIN_MODELS", "PLANAR", "SPATIAL", "FloatingBaseModel", "State", "builtin_model",
    "default_gains", "model_default_gains", "planar_chain_urdf", "satellite_7dof_urdf",
]
