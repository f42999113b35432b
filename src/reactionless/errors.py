"""Typed exceptions raised by the reactionless API.

Every error the API raises on bad input derives from :class:`ReactionlessError`, so
callers (and the CLI) can catch one type and print one line.
"""

from __future__ import annotations


class ReactionlessError(Exception):
    """Base class of every error raised on bad input or an impossible request."""


class ModelError(ReactionlessError):
    """A robot model cannot be built: unknown name, broken URDF, missing link or frame."""


class ScenarioError(ReactionlessError):
    """A scenario file is malformed, incomplete or inconsistent."""


class ShapeError(ReactionlessError, ValueError):
    """An array argument has the wrong shape or contains NaN/inf."""


class PlanningError(ReactionlessError):
    """A planner was asked for something it cannot do (for instance an unreachable target)."""
