"""One tolerance rule for comparing reactionless against an oracle.

Errors are measured norm-wise, relative to the size of the reference: entry-wise relative
errors are meaningless for the many exact zeros of a mass matrix or a bias vector.
"""

from __future__ import annotations

import numpy as np

#: Below this reference size (in its own units) the error is taken as absolute.
ABSOLUTE_FLOOR = 1e-12


def relative_error(actual, expected, *, floor: float = ABSOLUTE_FLOOR) -> float:
    """``max|actual - expected| / max(max|expected|, floor)``; arrays of one shape.

    Parameters
    ----------
    actual, expected : array_like
        Arrays of the same shape (any units, the same for both).
    floor : float
        Scale used when ``expected`` is (nearly) zero, so that the error is then absolute.

    Raises
    ------
    ValueError
        If the shapes differ.
    """
    a = np.asarray(actual, dtype=float)
    e = np.asarray(expected, dtype=float)
    if a.shape != e.shape:
        raise ValueError(f"shapes differ: {a.shape} vs {e.shape}")
    if a.size == 0:
        return 0.0
    scale = max(float(np.max(np.abs(e))), floor)
    return float(np.max(np.abs(a - e))) / scale


def assert_relative(actual, expected, rtol: float, what: str = "value") -> None:
    """Raise ``AssertionError`` if :func:`relative_error` exceeds ``rtol``.

    The message names ``what``, the error and the worst entry.
    """
    err = relative_error(actual, expected)
    if not err <= rtol:
        a = np.asarray(actual, dtype=float)
        e = np.asarray(expected, dtype=float)
        worst = np.unravel_index(int(np.argmax(np.abs(a - e))), a.shape)
        raise AssertionError(
            f"{what}: relative error {err:.3e} > {rtol:.1e}; worst entry {worst}: "
            f"{a[worst]!r} vs {e[worst]!r}"
        )
