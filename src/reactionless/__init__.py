"""reactionless: reactionless motion of robot arms on free-floating satellites.

Layers (each imports only those below it): ``math`` < ``model`` < ``dynamics`` <
``metrics`` < ``control`` < ``simulation`` < ``planning`` < ``plots`` < ``scenario`` < ``cli``.
"""

import sys as _sys

from reactionless import interrupts as _interrupts

# The console script handles signals from its package's first line, before anything loads.
if _interrupts.is_console_script((getattr(_sys, "argv", None) or [""])[0]):
    _interrupts.exit_on_signal()

from reactionless.errors import (  # noqa: E402 (after the signal handlers)
    ModelError,
    PlanningError,
    ReactionlessError,
    ScenarioError,
    ShapeError,
)

#: Names of the package loaded on first use (Pinocchio takes a second to import, and the
#: command line handles signals before it loads: ``reactionless.interrupts``).
_LAZY = {"FloatingBaseModel": "reactionless.model", "State": "reactionless.model",
         "builtin_model": "reactionless.model"}


def __getattr__(name: str):
    """``__version__``, ``FloatingBaseModel`` and the other :data:`_LAZY` names, on first use."""
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            value = version("reactionless")
        except PackageNotFoundError:  # running from a source tree without installation
            value = "0.0.0+source"
    elif name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
    else:
        raise AttributeError(f"module 'reactionless' has no attribute '{name}'")
    globals()[name] = value
    return value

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
