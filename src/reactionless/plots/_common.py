"""Shared helpers of the plotting layer: figures, saving, look-ups in a result, marks.

Figures are created as :class:`matplotlib.figure.Figure` objects, never through pyplot, so
that plotting works headless and never touches a notebook's or GUI's global state. A caller
who wants a pyplot-managed window passes ``fig=plt.figure()`` (or ``ax=``) instead.
"""

from __future__ import annotations

import io
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine

from reactionless.errors import ReactionlessError
from reactionless.simulation import SimulationResult

#: Resolution of saved figures, dots per inch.
DEFAULT_DPI = 120

#: Keys looked up (in ``result.info``, then ``result.settings`` at any depth) for ...
TARGET_KEYS = ("target_m", "target", "target_position", "x_desired", "goal")
#: ... the capture tolerance, m,
TOLERANCE_KEYS = ("capture_tolerance_m", "capture_tolerance", "tolerance_m")
#: ... the singularity-index threshold of eq. (18),
THRESHOLD_KEYS = ("singularity_threshold", "singularity_threshold_s",
                  "singularity_index_threshold", "s_min")
#: ... the time the run became singular, s,
SINGULAR_TIME_KEYS = ("singular_time_s", "singularity_time_s", "time_singular_s")
#: ... and the time(s) of the hybrid strategy's stage change, s.
STAGE_SWITCH_KEYS = ("stage_switch_time_s",)

TIME_LABEL = "time $t$ (s)"
TARGET_STYLE = dict(color="k", marker="*", markersize=13, linestyle="none")
STAGE_STYLE = dict(color="0.35", linestyle="-.", linewidth=1.1)


class PlotError(ReactionlessError, ValueError):
    """A plot cannot be drawn: unknown kind, missing series, wrong number of axes."""


# ---------------------------------------------------------------------- figures
class ResultFigure(Figure):
    """A :class:`~matplotlib.figure.Figure` that shows itself in Jupyter and IPython.

    Figures here are not registered with pyplot, so a notebook's inline backend never sees
    them; ``_repr_png_`` lets ``result.plot("path")`` as the last line of a cell display the
    figure all the same, whether or not pyplot (or ``%matplotlib inline``) was ever used.
    """

    def _repr_png_(self) -> bytes:
        """The figure as PNG bytes (IPython's rich display protocol)."""
        return png_bytes(self)


def new_figure(figsize: tuple[float, float]) -> Figure:
    """Make an unmanaged figure (no pyplot) with constrained layout; ``figsize`` in inches.

    It is a :class:`ResultFigure`: a notebook displays it as a PNG.
    """
    return ResultFigure(figsize=figsize, layout="constrained")


def root_figure(ax: Axes) -> Figure:
    """Return the top-level figure holding ``ax`` (not a sub-figure)."""
    fig = ax.figure
    return fig.figure if getattr(fig, "figure", None) is not None else fig


def as_axes_list(ax) -> list[Axes]:
    """Flatten an ``Axes`` or a (nested) sequence / array of them into a list."""
    if isinstance(ax, Axes):
        return [ax]
    return list(np.asarray(ax, dtype=object).ravel())


def write_png(fig: Figure, target, *, dpi: int = DEFAULT_DPI) -> None:
    """Render ``fig`` as a PNG into ``target`` (a path or a binary file object).

    A figure with constrained layout (every figure :func:`new_figure` makes) is drawn
    once, on an Agg canvas, layout and rendering in the same pass, and written whole: the
    layout already fits everything inside the figure with its own margins. ``savefig``
    would draw it twice (a draw to lay it out, then the real one), and three times' worth
    with ``bbox_inches="tight"``; the pixels are the same as ``savefig`` without
    ``bbox_inches``. Any other figure goes through ``savefig`` with the tight bounding box,
    which is what makes the labels of a figure without a layout engine fit.
    """
    if not isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine):
        fig.savefig(target, format="png", dpi=dpi, bbox_inches="tight")
        return
    canvas, figure_dpi = fig.canvas, fig.dpi
    agg = FigureCanvasAgg(fig)  # becomes fig.canvas (no window manager) until restored
    try:
        fig.set_dpi(dpi)
        agg.print_png(target)
    finally:
        fig.set_dpi(figure_dpi)
        fig.set_canvas(canvas)


def png_bytes(fig: Figure, *, dpi: int = DEFAULT_DPI) -> bytes:
    """Render ``fig`` to PNG bytes (as :func:`write_png`; no file, no pyplot)."""
    buffer = io.BytesIO()
    write_png(fig, buffer, dpi=dpi)
    return buffer.getvalue()


def save_figure(fig: Figure, path: str | Path, *, dpi: int = DEFAULT_DPI) -> Path:
    """Write ``fig`` (PNG unless ``path`` names another format) and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure; if pyplot manages it, it is closed there too.
    path : str or Path
        Output file; ``.png`` is appended when it has no suffix. Parent folders are made.
        A PNG is written by :func:`write_png` (one draw); another format by ``savefig``
        (the whole figure when it has constrained layout, else its tight bounding box).
    dpi : int
        Resolution, dots per inch.

    Returns
    -------
    Path
        The file written.
    """
    path = Path(path)
    if not path.suffix:
        path = path.with_suffix(".png")
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".png":
        write_png(fig, path, dpi=dpi)
    else:
        layout = isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine)
        fig.savefig(path, dpi=dpi, bbox_inches=None if layout else "tight")
    pyplot = sys.modules.get("matplotlib.pyplot")
    if pyplot is not None:  # only a figure made by pyplot can be managed by it
        pyplot.close(fig)
    return path


# ---------------------------------------------------------------------- look-ups
def find_setting(result: SimulationResult, names: Sequence[str]):
    """Look up the first non-None value recorded under one of ``names``.

    ``result.info`` is searched first, then ``result.settings``, breadth-first through
    nested dicts. Returns None when no name is found.
    """
    queue: list[dict] = [result.info or {}, result.settings or {}]
    while queue:
        table = queue.pop(0)
        for name in names:
            if table.get(name) is not None:
                return table[name]
        queue.extend(v for v in table.values() if isinstance(v, dict))
    return None


def as_float(value) -> float | None:
    """Convert ``value`` to a finite float; None if it is missing or not a finite number."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        return None
    return out if np.isfinite(out) else None


def resolve_target(result: SimulationResult, target) -> np.ndarray | None:
    """Return the target point (3,) m, inertial frame, or None.

    ``target`` ([x, y] or [x, y, z]) if given, else the one the result records.
    """
    value = target if target is not None else find_setting(result, TARGET_KEYS)
    if value is None:
        return None
    try:
        arr = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        return None
    if arr.shape == (2,):
        arr = np.append(arr, 0.0)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise PlotError(f"target must be [x, y] or [x, y, z] in m, got {value!r}")
    return arr


def resolve_tolerance(result: SimulationResult, tolerance) -> float | None:
    """Return the capture tolerance, m: ``tolerance`` if given, else the result's, or None."""
    value = as_float(tolerance if tolerance is not None else find_setting(result, TOLERANCE_KEYS))
    return value if value is not None and value > 0 else None


def stage_switch_times(result: SimulationResult) -> list[float]:
    """Return the times (s) of the hybrid strategy's stage changes inside the run."""
    value = find_setting(result, STAGE_SWITCH_KEYS)
    if value is None or len(result.t) == 0:
        return []
    values = value if isinstance(value, Iterable) and not isinstance(value, str) else [value]
    t0, t1 = float(result.t[0]), float(result.t[-1])
    times = [as_float(v) for v in values]
    return [v for v in times if v is not None and t0 <= v <= t1]


def series(result: SimulationResult, name: str, *, columns: int | None = None):
    """Return ``result.series[name]`` as an array with one row per sample, or None.

    None when the series is missing or has another length (or, with ``columns``, another
    number of columns).
    """
    value = (result.series or {}).get(name)
    if value is None:
        return None
    arr = np.asarray(value)
    if arr.ndim == 0 or len(arr) != len(result.t):
        return None
    if columns is not None and (arr.ndim != 2 or arr.shape[1] != columns):
        return None
    return arr


def series_1d(result: SimulationResult, name: str) -> np.ndarray:
    """``result.series[name]`` as a 1-D array, one entry per sample, (N,).

    Raises
    ------
    PlotError
        If the result has no such series of its length, or it is not 1-D.
    """
    value = series(result, name)
    if value is None or value.ndim != 1:
        raise PlotError(f"the result has no series '{name}' (N,)")
    return value


def is_planar(result: SimulationResult) -> bool:
    """Tell whether the model is planar (base moving in x, y and yaw)."""
    return getattr(result.model, "kind", "spatial") == "planar"


# ---------------------------------------------------------------------- marks
def mark_stages(ax: Axes, result: SimulationResult, *, color=None, label: bool = True) -> None:
    """Draw each stage change as a dashed vertical line and shade the later stage."""
    times = stage_switch_times(result)
    if not times:
        return
    style = dict(STAGE_STYLE)
    if color is not None:
        style["color"] = color
    ends = [*times[1:], float(result.t[-1])]
    for k, (ts, te) in enumerate(zip(times, ends, strict=True)):
        ax.axvline(ts, label="stage switch" if (label and k == 0) else "_stage", **style)
        ax.axvspan(ts, te, color=style["color"], alpha=0.07 if k % 2 == 0 else 0.0, lw=0)


def finish_time_axes(ax: Axes, ylabel: str, *, legend: bool = True, ncols: int = 1) -> None:
    """Label a time-series panel, add a grid and (optionally) a legend."""
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if legend and ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="small", ncols=ncols, loc="best", framealpha=0.85)


def legend_columns(n: int) -> int:
    """Choose the number of legend columns for ``n`` entries."""
    return 1 if n <= 4 else 2 if n <= 8 else 3
