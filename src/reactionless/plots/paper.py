"""The paper's figures 2-13 and a comparison figure, written from a set of results."""

from __future__ import annotations

import logging
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from pathlib import Path

from reactionless.plots._common import DEFAULT_DPI, is_planar, save_figure, series
from reactionless.plots.compare import compare_results
from reactionless.plots.result import plot_result
from reactionless.simulation import SimulationResult
from reactionless.simulation.result import SINGULARITY_INDEX

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PaperFigure:
    """One figure of the paper: file name, result key, plot kind, caption, needed series."""

    filename: str
    key: str
    kind: str
    caption: str
    needs: tuple[str, ...] = ()


_HDC, _TS, _HY = "holonomic distribution control", "task-space control", "hybrid control"
_NEEDS_S = (SINGULARITY_INDEX,)  # the series these figures need

#: The paper's figures, in order (its numbers are in the file names).
PAPER_FIGURES: tuple[PaperFigure, ...] = tuple(
    PaperFigure(*row)
    for row in (
        ("fig02_hdc_path.png", "hdc", "path", f"Fig. 2: end-effector's path using {_HDC}"),
        ("fig03_hdc_joints.png", "hdc", "joints", f"Fig. 3: joint motions using {_HDC}"),
        ("fig04_hdc_torques.png", "hdc", "torques", f"Fig. 4: joint torques using {_HDC}"),
        ("fig05_hdc_base_angular_velocity.png", "hdc", "base_angular_velocity",
         f"Fig. 5: base angular velocity using {_HDC}"),
        ("fig06_task_space_joints.png", "task_space", "joints",
         f"Fig. 6: joint motions using {_TS}"),
        ("fig07_task_space_torques.png", "task_space", "torques",
         f"Fig. 7: joint torques using {_TS}"),
        ("fig08_task_space_singularity.png", "task_space", "singularity_index",
         f"Fig. 8: singularity index, {_TS}", _NEEDS_S),
        ("fig09_hybrid_path.png", "hybrid", "path", f"Fig. 9: end-effector's path using {_HY}"),
        ("fig10_hybrid_joints.png", "hybrid", "joints", f"Fig. 10: joint motions using {_HY}"),
        ("fig11_hybrid_torques.png", "hybrid", "torques", f"Fig. 11: joint torques using {_HY}"),
        ("fig12_hybrid_base_angular_velocity.png", "hybrid", "base_angular_velocity",
         f"Fig. 12: base angular velocity using {_HY}"),
        ("fig13_hybrid_singularity.png", "hybrid", "singularity_index",
         f"Fig. 13: singularity index, {_HY}", _NEEDS_S),
    )
)
COMPARISON_FILENAME = "fig_comparison.png"
#: Strategies of the comparison figure, in order.
COMPARISON_KEYS = ("hdc", "task_space", "hybrid", "gjm")


def _usable(result) -> bool:
    return isinstance(result, SimulationResult) and len(result.t) > 0


def paper_figures(
    results: Mapping[str, SimulationResult | None],
    out_dir: str | Path,
    *,
    target=None,
    tolerance: float | None = None,
    dpi: int = DEFAULT_DPI,
    only: Collection[str] | None = None,
) -> list[Path]:
    """Write the paper's figures 2-13 and ``fig_comparison.png`` into ``out_dir``.

    A spatial model's path figures (2, 9) add a 3-D view beside the x-y projection.

    Parameters
    ----------
    results : mapping of str -> SimulationResult
        Runs keyed ``"hdc"``, ``"task_space"``, ``"hybrid"`` and ``"gjm"`` (the last one only
        enters the comparison). A missing (or None, or empty) result skips its figures; a
        missing series (``singularity_index``) skips the figure that needs it.
    out_dir : str or Path
        Output folder (made if needed).
    target : array_like (2,) or (3,)
        Target point, m, inertial frame (the paper's is [2.8, -0.5]); None uses the one each
        result records.
    tolerance : float, optional
        Capture tolerance, m, drawn around the target.
    dpi : int
        Resolution of the PNG files.
    only : collection of str, optional
        File names to draw (the others are skipped); None draws them all. Lets the figures
        be drawn in separate processes.

    Returns
    -------
    list of Path
        The files written, in the order of the paper.
    """
    out = Path(out_dir)
    written: list[Path] = []
    for spec in PAPER_FIGURES:
        if only is not None and spec.filename not in only:
            continue
        result = results.get(spec.key)
        if not _usable(result):
            log.info("skipping %s: no '%s' result", spec.filename, spec.key)
            continue
        missing = [name for name in spec.needs if series(result, name) is None]
        if missing:
            log.info("skipping %s: the '%s' result has no series %s", spec.filename, spec.key,
                     ", ".join(missing))
            continue
        fig = plot_result(result, spec.kind, target=target, tolerance=tolerance,
                          title=spec.caption, three_d=not is_planar(result))
        written.append(save_figure(fig, out / spec.filename, dpi=dpi))
    runs = {k: results[k] for k in COMPARISON_KEYS if _usable(results.get(k))}
    if only is not None and COMPARISON_FILENAME not in only:
        pass
    elif runs:
        fig = compare_results(runs, target=target, tolerance=tolerance,
                              title="Comparison of the strategies")
        written.append(save_figure(fig, out / COMPARISON_FILENAME, dpi=dpi))
    else:
        log.info("skipping %s: no result to compare", COMPARISON_FILENAME)
    return written
