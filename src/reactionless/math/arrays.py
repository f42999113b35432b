"""Boundary checks for array arguments."""

from __future__ import annotations

import numpy as np

from reactionless.errors import ShapeError


def as_vector(value, size: int, name: str) -> np.ndarray:
    """Return ``value`` (array_like) as a finite float64 vector of length ``size``.

    ``name`` is the argument name used in the error message.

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


def jsonable(obj):
    """Convert numpy scalars and arrays (nested in dicts, lists, tuples) to JSON types.

    Non-finite floats become None, so that the JSON is strict (``allow_nan=False``).
    """
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        return float(obj) if np.isfinite(obj) else None
    return obj
