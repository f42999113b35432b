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


def _lean_dop853_available() -> bool:
    """Tell whether scipy's DOP853 tables, which the lean loop reads, can be imported.

    They live in a private scipy module: a scipy that moves them makes every layer fall
    back to the plain (``solve_ivp``) path instead of failing.
    """
    try:
        from scipy.integrate._ivp import dop853_coefficients as co
        from scipy.integrate._ivp.common import select_initial_step  # noqa: F401

        return co.N_STAGES == 12 and co.A.shape[0] >= 16
    except (ImportError, AttributeError):
        return False


#: Whether the fast paths can run at all with the installed scipy.
FAST_PATHS_AVAILABLE = _lean_dop853_available()


def plain() -> bool:
    """True inside :func:`plain_paths` (or without the fast paths): take the plain path."""
    return _PLAIN.get() or not FAST_PATHS_AVAILABLE


@contextmanager
def plain_paths(enabled: bool = True) -> Iterator[None]:
    """Within this block every layer takes its plain reference path (for tests)."""
    token = _PLAIN.set(enabled)
    try:
        yield
    finally:
        _PLAIN.reset(token)
