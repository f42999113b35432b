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


def did_you_mean(word: str, known) -> str:
    """``" (did you mean 'NAME'?)"`` for the entry of ``known`` nearest to ``word``, or ``""``.

    Nearness is :func:`difflib.get_close_matches` (ratio at least 0.6), so a typo such as
    ``profil`` finds ``profile`` and an unrelated word finds nothing.
    """
    import difflib

    matches = difflib.get_close_matches(str(word), [str(k) for k in known], n=1)
    return f" (did you mean '{matches[0]}'?)" if matches else ""
