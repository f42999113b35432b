"""reactionless: reactionless motion of robot arms on free-floating satellites.

Layers (each imports only those below it): ``math`` < ``model`` < ``dynamics`` <
``metrics`` < ``control`` < ``simulation`` < ``planning`` < ``plots`` < ``scenario`` < ``cli``.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("reactionless")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+source"

from reactionless.errors import (
    ModelError,
    PlanningError,
    ReactionlessError,
    ScenarioError,
    ShapeError,
)
from reactionless.model import FloatingBaseModel, State, builtin_model

__all__ = [
    "FloatingBaseModel",
    "ModelError",
    "PlanningError",
    "ReactionlessError",
    "ScenarioError",
    "ShapeError",
    "State",
    "__version__",
    "builtin_model",
]
