"""Fast paths and the plain reference path they must reproduce.

Every speed-up of the simulation and planning layers (a leaner right-hand side, vectorised
recording, cheaper reference evaluation, candidates evaluated in a batch or in parallel)
has a plain counterpart that computes the same thing the obvious way. The plain path is
what the fast one is tested against (``tests/test_fast_paths.py``): inside
``with plain_paths():`` every layer takes its plain path.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

_PLAIN: ContextVar[bool] = ContextVar("reactionless_plain_paths", default=False)


def plain() -> bool:
    """True inside :func:`plain_paths`: take the plain path."""
    return _PLAIN.get()


@contextmanager
def plain_paths(enabled: bool = True) -> Iterator[None]:
    """Within this block every layer takes its plain reference path (for tests)."""
    token = _PLAIN.set(enabled)
    try:
        yield
    finally:
        _PLAIN.reset(token)
