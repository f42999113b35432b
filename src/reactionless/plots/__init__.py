"""Plots of simulation results (matplotlib only; numerics live in the layers below).

* :func:`plot_result` draws one run (``result.plot(kind)`` calls it): ``path``,
  ``joints``, ``torques``, ``base_angular_velocity``, ``singularity_index``,
  ``primitives``, ``hold`` (a capture's hold of its target) or ``overview``.
* :func:`compare_results` puts several strategies side by side.
* :func:`paper_figures` writes the paper's figures 2-13 and a comparison figure.
* :func:`save_figure` writes a PNG and closes the figure; :func:`write_png` and
  :func:`png_bytes` render one (a single draw for a figure with constrained layout).
* :func:`save_animation` renders one run, or several side by side, into a GIF / MP4.

Figures are plain :class:`matplotlib.figure.Figure` objects, not registered with pyplot:
this works headless (saving goes through Agg) and leaves a notebook's backend alone. Pass
``fig=plt.figure()`` or ``ax=`` to draw into pyplot-managed figures instead.

What a result records is picked up where it exists: the target and capture tolerance
(``info["target_m"]``, ``info["capture_tolerance_m"]`` or the strategy settings), the
singularity threshold and singular time, and the hybrid stage change
(``info["stage_switch_time_s"]``), which every time panel marks.
"""

from reactionless.plots._common import DEFAULT_DPI, PlotError, png_bytes, save_figure, write_png
from reactionless.plots.animation import SavedAnimation, frame_count, save_animation
from reactionless.plots.compare import attitude_change_series, compare_results
from reactionless.plots.paper import COMPARISON_FILENAME, PAPER_FIGURES, paper_figures
from reactionless.plots.result import KINDS, plot_result, primitive_levels

__all__ = [
    "COMPARISON_FILENAME",
    "DEFAULT_DPI",
    "KINDS",
    "PAPER_FIGURES",
    "PlotError",
    "SavedAnimation",
    "attitude_change_series",
    "compare_results",
    "frame_count",
    "paper_figures",
    "plot_result",
    "png_bytes",
    "primitive_levels",
    "save_animation",
    "save_figure",
    "write_png",
]
