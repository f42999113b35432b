"""Cubic Hermite interpolation between two samples with known slopes."""

from __future__ import annotations

import numpy as np


def cubic_hermite(t0: float, y0: np.ndarray, f0: np.ndarray, t1: float, y1: np.ndarray,
                  f1: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Value and time derivative at ``t`` of the cubic through ``(t0, y0)``, ``(t1, y1)``.

    ``f0`` and ``f1`` are the slopes ``dy/dt`` at the two ends; arrays of any one shape.
    The interpolant is C1 across consecutive intervals that share an end sample.
    """
    h = t1 - t0
    s = (t - t0) / h
    s2, s3 = s * s, s * s * s
    value = ((2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * h * f0
             + (3 * s2 - 2 * s3) * y1 + (s3 - s2) * h * f1)
    slope = ((6 * s2 - 6 * s) / h * (y0 - y1) + (3 * s2 - 4 * s + 1) * f0
             + (3 * s2 - 2 * s) * f1)
    return value, slope
