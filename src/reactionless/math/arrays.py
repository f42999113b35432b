"""Boundary checks for array arguments."""

from __future__ import annotations

import numpy as np

from reactionless.errors import ShapeError


def as_vector(value, size: int, name: str) -> np.ndarray:
    """Return ``value`` as a finite float64 vector of length ``size``.

    Parameters
    ----------
    value : array_like
        The user's input.
    size : int
        Required length.
    name : str
        Argument name used in the error message.

    Raises
    ------
    ShapeError
        If the shape is wrong or an entry is NaN or infinite.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name}: expected {size} numbers, got {value!r}") from exc
    if arr.ndim == 0 and size == 1:
        arr = arr.reshape(1)
    if arr.shape != (size,):
        raise ShapeError(f"{name}: expected {size} numbers, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ShapeError(f"{name}: contains NaN or infinite values: {arr.tolist()}")
    return arr
