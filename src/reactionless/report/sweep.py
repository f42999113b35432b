"""``sweep_report.html`` for a ``reactionless sweep`` folder.

The page (self-contained, like :mod:`reactionless.report.build`'s) shows the runs' statuses,
the success rate (status ``captured`` or ``completed``) and quantiles of the main metrics
against each axis column (a table and a line plot each; a random axis is cut into deciles),
heat maps of the success rate and of the median base attitude change over every pair of
numeric axis columns (one panel per value of a text axis such as the strategy), and the
worst runs (errors, then other failures, then the largest base attitude change) with
their scenarios, which are also written to ``DIR/worst/run-NNNNNN.toml`` for
``reactionless run``. Each heat map is also written as a PNG file,
``DIR/figures/heatmap_{success,base_attitude}_X_Y.png`` (X, Y the axis columns), for papers
and slides.
"""

from __future__ import annotations

import itertools
import math
import re
from pathlib import Path

import numpy as np

from reactionless import __version__
from reactionless.errors import ReactionlessError
from reactionless.plots import DEFAULT_DPI, png_bytes
from reactionless.report.markup import badge, code_block, esc, image, page, tag
from reactionless.report.markup import table as html_table
from reactionless.report.values import metric_name
from reactionless.scenario import Scenario
from reactionless.scenario.sweep import (
    SUCCESS,
    SWEEP_RESOLVED_FILE,
    Sweep,
    read_recorded,
    write_atomically,
)

SWEEP_REPORT_FILE = "sweep_report.html"
WORST_DIR = "worst"
FIGURES_DIR = "figures"
RESULTS_FILE = "results.parquet"
CHUNKS_DIR = "chunks"
#: Metrics summarised against the axes, when the runs report them.
SWEEP_METRICS = ("base_attitude_change_rad", "final_position_error_m", "capture_time_s",
                 "max_abs_torque_nm", "wall_time_s", "capture_relative_speed_m_s",
                 "impact_impulse_ns", "absorb_settle_time_s", "absorb_max_torque_nm",
                 "locked_angular_velocity_rad_s")
#: Metrics drawn on a logarithmic scale.
LOG_METRICS = ("base_attitude_change_rad", "final_position_error_m", "momentum_drift_rel")
#: Bins of a random axis column (quantiles) in the tables and line plots, and in heat maps.
LINE_BINS, HEAT_BINS = 10, 8
#: Heat maps drawn at most (pairs of grid axis columns first, no pair of two random ones).
MAX_HEAT_MAPS = 3
#: Text axis columns with at most this many values split the plots (one line / panel each).
MAX_GROUPS = 6
WORST_COUNT = 10
QUANTILES = (0.1, 0.5, 0.9)


class SweepReportError(ReactionlessError):
    """A sweep report cannot be made (not a sweep folder, no results)."""


def write_sweep_report(directory: str | Path, *, worst: int = WORST_COUNT) -> Path:
    """Write ``DIR/sweep_report.html`` (and ``DIR/worst/*.toml``); return the page's path.

    The page is built completely, then renamed into place.

    Raises
    ------
    SweepReportError
        If ``directory`` holds no sweep (``sweep.resolved.toml``) or no rows yet.
    """
    folder = Path(directory)
    sweep, df, partial = load_sweep_results(folder)
    worst_rows = worst_runs(df, worst)
    files = _write_worst(folder, sweep, worst_rows)
    figures: dict[str, bytes] = {}
    text = sweep_report(folder, sweep, df, worst_rows, files, partial=partial, figures=figures)
    if figures:
        (folder / FIGURES_DIR).mkdir(exist_ok=True)
        for name, data in figures.items():
            write_atomically(folder / FIGURES_DIR / name, data)
    return write_atomically(folder / SWEEP_REPORT_FILE, text)


def load_sweep_results(folder: Path):
    """``(sweep, rows, partial)``: the folder's sweep and its rows (a DataFrame).

    The rows are ``results.parquet``, or, while the sweep is unfinished, the chunks there
    (``partial`` then True).
    """
    import pandas as pd

    if not folder.is_dir():
        raise SweepReportError(f"{folder}: no such directory")
    doc = read_recorded(folder, SweepReportError)
    for key in ("sha256", "chunk_runs"):
        doc.pop(key, None)
    sweep = Sweep.from_dict(doc, source=str(folder / SWEEP_RESOLVED_FILE))
    results = folder / RESULTS_FILE
    if results.is_file():
        return sweep, pd.read_parquet(results), False
    chunks = sorted((folder / CHUNKS_DIR).glob("[0-9]*.parquet"))
    if not chunks:
        raise SweepReportError(f"{folder}: no runs yet (no {RESULTS_FILE}, no chunks)")
    df = pd.concat([pd.read_parquet(p) for p in chunks], ignore_index=True)
    return sweep, df.sort_values("run_id", ignore_index=True), True


def worst_runs(df, count: int):
    """The ``count`` worst rows: errors, then other failures, then by base attitude change."""
    rank = np.where(df["status"] == "error", 0, np.where(df["status"].isin(SUCCESS), 2, 1))
    key = df.assign(_rank=rank)
    by = ["_rank"]
    ascending = [True]
    if "base_attitude_change_rad" in df:
        by.append("base_attitude_change_rad")
        ascending.append(False)
    by.append("run_id")
    ascending.append(True)
    return key.sort_values(by, ascending=ascending, na_position="first").head(count)


def axis_columns(sweep: Sweep, df, *, random: bool | None = None) -> list[str]:
    """The result columns of the sweep's axes, in the order of the file.

    ``random``: True for the columns of random (and Sobol) axes only, False for those of
    grid axes only.
    """
    out = []
    for a in sweep.axes:
        if random is not None and (a.kind != "grid") != random:
            continue
        if a.key in df:
            out.append(a.key)
        else:
            out.extend(c for c in df.columns if c.startswith(f"{a.key}["))
    return out


def sweep_report(folder: Path, sweep: Sweep, df, worst_rows, files: dict[int, Path], *,
                 partial: bool, figures: dict[str, bytes] | None = None) -> str:
    """The HTML page (see the module docstring).

    ``figures``, when given, receives each heat map's PNG by file name.
    """
    success = df["status"].isin(SUCCESS)
    columns = axis_columns(sweep, df)
    binned = set(axis_columns(sweep, df, random=True))
    groups = [c for c in columns if _is_text(df[c]) and df[c].nunique() <= MAX_GROUPS]
    numeric = [c for c in columns if not _is_text(df[c]) and df[c].nunique() > 1]
    group = groups[0] if groups else None
    metrics = [m for m in SWEEP_METRICS if m in df and df[m].notna().any()]
    subtitle = [
        badge(f"success {success.mean():.1%} of {len(df)} runs",
              "ok" if success.all() else "bad" if not success.any() else "info"),
        esc(f"sweep {sweep.name}: {sweep.count} runs; folder {folder.resolve()}"),
        esc(f"report written by reactionless {__version__}"),
    ]
    warnings = ([f"unfinished sweep: {len(df)} of {sweep.count} runs (the chunks written so "
                 "far); re-run 'reactionless sweep' to finish it"] if partial else [])
    overview = "".join(tag("div", esc(w), class_="warning") for w in warnings)
    overview += _status_table(df, group)
    axes_part = "".join(_axis_part(df, c, metrics, group, c in binned) for c in columns)
    sections = [("overview", "Overview", overview),
                ("axes", "Against each axis", axes_part or tag("p", "No axes."))]
    pairs = sorted((p for p in itertools.combinations(numeric, 2)
                    if not (p[0] in binned and p[1] in binned)),
                   key=lambda p: (p[0] in binned) + (p[1] in binned))[:MAX_HEAT_MAPS]
    if pairs:
        sections.append(("heatmaps", "Heat maps", "".join(
            _heat_maps(df, x, y, group, binned, figures) for x, y in pairs)))
    sections += [
        ("worst", "Worst runs", _worst_part(df, worst_rows, files, columns)),
        ("sweep", "The sweep", code_block((folder / SWEEP_RESOLVED_FILE).read_text())),
    ]
    return page(f"Sweep report: {sweep.name}", subtitle, sections)


# ---------------------------------------------------------------------- tables
def _status_table(df, group: str | None) -> str:
    statuses = sorted(df["status"].unique())
    if group is None:
        rows = [[s, str(int((df["status"] == s).sum()))] for s in statuses]
        return html_table(["status", "runs"], rows, numeric={1})
    values = sorted(df[group].unique())
    rows = [[s] + [str(int(((df["status"] == s) & (df[group] == v)).sum())) for v in values]
            for s in statuses]
    rows.append(["success rate"] + [
        f"{df.loc[df[group] == v, 'status'].isin(SUCCESS).mean():.1%}" for v in values])
    return html_table(["status", *(f"{group} = {v}" for v in values)], rows,
                      numeric=set(range(1, len(values) + 1)))


def _levels(df, column: str, bins: int | None):
    """``(labels, x)``: each row's level of ``column`` and the level's position.

    With ``bins``, a column of more distinct values is cut into that many quantile bins,
    each at its middle.
    """
    import pandas as pd

    col = df[column]
    if bins is None or _is_text(col) or col.nunique() <= bins:
        return col, col
    bins = pd.qcut(col, bins, duplicates="drop")
    mids = bins.map(lambda iv: iv.mid).astype(float)
    return bins.astype(str), mids


def _summary(df, column: str, metrics: list[str], group: str | None, binned: bool):
    """Rows ``(group value, level label, x, runs, success rate, {metric: quantiles})``."""
    labels, xs = _levels(df, column, LINE_BINS if binned else None)
    frame = df.assign(_level=labels, _x=xs)
    keys = ["_x", "_level"] if group is None or group == column else [group, "_x", "_level"]
    out = []
    for key, part in frame.groupby(keys, sort=True, observed=True):
        key = key if isinstance(key, tuple) else (key,)
        g = None if len(key) == 2 else key[0]
        qs = {m: part[m].dropna().quantile(QUANTILES).to_numpy() if part[m].notna().any()
              else None for m in metrics}
        out.append((g, key[-1], key[-2], len(part), part["status"].isin(SUCCESS).mean(), qs))
    return out


def _axis_part(df, column: str, metrics: list[str], group: str | None, binned: bool) -> str:
    rows_data = _summary(df, column, metrics, group, binned)
    split = group is not None and group != column
    header = ([group] if split else []) + [column, "runs", "success"] + [
        f"{metric_name(m)[0]} [{metric_name(m)[1]}] median (10-90 %)" for m in metrics]
    rows = []
    for g, label, _, n, rate, qs in rows_data:
        cells = ([str(g)] if split else []) + [_show(label), str(n), f"{rate:.1%}"]
        cells += ["-" if qs[m] is None else
                  f"{qs[m][1]:.3g} ({qs[m][0]:.3g} - {qs[m][2]:.3g})" for m in metrics]
        rows.append(cells)
    first = 1 if split else 0
    out = tag("h3", esc(column)) + html_table(
        header, rows, numeric=set(range(first + 1, len(header))))
    if not _is_text(df[column]) and df[column].nunique() > 1:
        out += _line_figure(column, rows_data, metrics, split, binned)
    return out


# ---------------------------------------------------------------------- figures
def _line_figure(column: str, rows_data, metrics: list[str], split: bool, binned: bool) -> str:
    from matplotlib.figure import Figure

    metrics = metrics[:2]
    panels = ["success", *metrics]
    fig = Figure(figsize=(4.2 * len(panels), 3.2))  # fixed margins: a layout engine
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.17, top=0.95, wspace=0.38)
    axes = fig.subplots(1, len(panels), squeeze=False)[0]  # costs seconds per figure
    by_group: dict = {}
    for g, _, x, _, rate, qs in rows_data:
        by_group.setdefault(g, []).append((float(x), rate, qs))
    for g, points in by_group.items():
        points.sort(key=lambda p: p[0])
        x = np.array([p[0] for p in points])
        label = str(g) if split else None
        axes[0].plot(x, [100 * p[1] for p in points], marker="o", ms=3, label=label)
        for ax, m in zip(axes[1:], metrics, strict=True):
            q = np.array([p[2][m] if p[2][m] is not None else [np.nan] * 3 for p in points])
            line = ax.plot(x, q[:, 1], marker="o", ms=3, label=label)[0]
            ax.fill_between(x, q[:, 0], q[:, 2], color=line.get_color(), alpha=0.2, lw=0)
    axes[0].set_ylabel("success [%]")
    axes[0].set_ylim(-5, 105)
    for ax, m in zip(axes[1:], metrics, strict=True):
        name, unit = metric_name(m)
        ax.set_ylabel(f"{name} [{unit}]" if unit else name)
        if m in LOG_METRICS:
            ax.set_yscale("log")
    for ax in axes:
        ax.set_xlabel(column)
        ax.grid(True, alpha=0.3)
    if split:
        axes[0].legend(fontsize=8)
    caption = (f"Success rate and metrics (median, band 10-90 %) against {column}"
               + (" (quantile bins)" if binned else ""))
    return _figure(fig, caption)


def _heat_maps(df, x: str, y: str, group: str | None, binned: set[str],
               figures: dict[str, bytes] | None = None) -> str:
    """Heat maps over ``(x, y)``: success rate, median base attitude change.

    One panel per value of ``group``; a random axis column in quantile bins. Each PNG
    also goes into ``figures`` (by file name) when given.
    """
    from matplotlib.colors import LogNorm
    from matplotlib.figure import Figure

    xl, _ = _levels(df, x, HEAT_BINS if x in binned else None)
    yl, _ = _levels(df, y, HEAT_BINS if y in binned else None)
    frame = df.assign(_x=xl, _y=yl, _ok=df["status"].isin(SUCCESS).astype(float))
    values = sorted(frame[group].unique()) if group is not None else [None]
    kinds = [("_ok", "success rate [%]", "success")]
    if "base_attitude_change_rad" in df:
        kinds.append(("base_attitude_change_rad", "median base attitude change [rad]",
                      "base_attitude"))
    xs, ys = _order(frame["_x"]), _order(frame["_y"])
    out = ""
    for column, title, short in kinds:
        fig = Figure(figsize=(4.6 * len(values) + 1.0, 3.9))
        fig.subplots_adjust(left=0.1 / len(values), right=0.9, bottom=0.14, top=0.92,
                            wspace=0.3)
        axes = fig.subplots(1, len(values), squeeze=False)[0]
        grids = []
        for v in values:
            part = frame if v is None else frame[frame[group] == v]
            stat = part.groupby(["_y", "_x"], observed=True)[column]
            cell = stat.mean() if column == "_ok" else stat.median()
            grid = np.full((len(ys), len(xs)), np.nan)
            for (yy, xx), value in cell.items():
                grid[ys.index(yy), xs.index(xx)] = value * (100 if column == "_ok" else 1)
            grids.append(grid)
        finite = np.concatenate([g[np.isfinite(g)] for g in grids])
        if column == "_ok":
            norm, cmap = None, "RdYlGn"
            limits = {"vmin": 0.0, "vmax": 100.0}
        else:
            positive = finite[finite > 0]
            low = float(positive.min()) if positive.size else 1e-20
            high = float(max(positive.max(), low * 10)) if positive.size else 1.0
            norm, cmap, limits = LogNorm(vmin=low, vmax=high), "viridis", {}
        for ax, v, grid in zip(axes, values, grids, strict=True):
            shown = grid if norm is None else np.clip(grid, norm.vmin, None)
            im = ax.imshow(np.ma.masked_invalid(shown), origin="lower", aspect="auto",
                           cmap=cmap, norm=norm, interpolation="nearest", **limits)
            _ticks(ax, xs, ys)
            ax.set_xlabel(x)
            ax.set_ylabel(y)
            ax.set_title(f"{group} = {v}" if v is not None else title, fontsize=10)
        fig.colorbar(im, cax=fig.add_axes((0.92, 0.14, 0.015, 0.78)), label=title)
        caption = f"{title} over {x} and {y}" + (f", per {group}" if group else "")
        data = png_bytes(fig, dpi=DEFAULT_DPI)
        out += image(data, "image/png", alt=caption, caption=caption, full=True)
        if figures is not None:
            figures[f"heatmap_{short}_{_file_part(x)}_{_file_part(y)}.png"] = data
    return out


def _file_part(column: str) -> str:
    """An axis column as part of a file name: ``strategy.target[0]`` -> ``strategy.target0``."""
    return re.sub(r"[^A-Za-z0-9_.-]", "", column)


def _ticks(ax, xs: list, ys: list) -> None:
    for setter, levels in ((ax.set_xticks, xs), (ax.set_yticks, ys)):
        step = max(1, math.ceil(len(levels) / 8))
        positions = list(range(0, len(levels), step))
        setter(positions, [_show(levels[k]) for k in positions], fontsize=7)


def _order(levels) -> list:
    """Distinct levels, sorted by value (interval labels by their left end)."""
    unique = list(dict.fromkeys(levels))
    try:
        return sorted(unique, key=lambda v: float(str(v).strip("([").split(",")[0]))
    except ValueError:
        return sorted(unique, key=str)


def _figure(fig, caption: str) -> str:
    return image(png_bytes(fig, dpi=DEFAULT_DPI), "image/png", alt=caption, caption=caption)


# ---------------------------------------------------------------------- worst runs
def _worst_part(df, worst_rows, files: dict[int, Path], columns: list[str]) -> str:
    if worst_rows.empty:
        return tag("p", "No runs.")
    metric = "base_attitude_change_rad" if "base_attitude_change_rad" in df else None
    header = ["run", *columns, "status", "message"] + ([metric] if metric else [])
    rows = []
    for _, r in worst_rows.iterrows():
        rows.append([str(int(r["run_id"])), *(_show(r[c]) for c in columns), str(r["status"]),
                     str(r.get("message") or "")] + ([_show(r[metric])] if metric else []))
    out = html_table(header, rows, numeric={0})
    out += tag("p", esc("Each scenario below is written to DIR/worst/; rerun one with "
                        "'reactionless run DIR/worst/run-NNNNNN.toml --out OUT'."), class_="muted")
    for i, path in files.items():
        out += tag("details", tag("summary", esc(f"run {i}: {path.name}"))
                   + code_block(path.read_text(), language="toml"))
    return out


def _write_worst(folder: Path, sweep: Sweep, worst_rows) -> dict[int, Path]:
    """Write each worst run's resolved scenario to ``DIR/worst/run-NNNNNN.toml``."""
    out: dict[int, Path] = {}
    if worst_rows.empty:
        return out
    (folder / WORST_DIR).mkdir(exist_ok=True)
    width = max(6, len(str(sweep.count - 1)))
    for i in worst_rows["run_id"].astype(int):
        scenario = Scenario.from_dict(sweep.scenario_dict(int(i)),
                                      source=f"{sweep.name} run {i}")
        path = folder / WORST_DIR / f"run-{int(i):0{width}d}.toml"
        out[int(i)] = write_atomically(path, scenario.to_toml())
    return out


# ---------------------------------------------------------------------- helpers
def _is_text(col) -> bool:
    return col.dtype.kind not in "fiu"


def _show(value) -> str:
    if isinstance(value, float | np.floating):
        return "-" if not math.isfinite(value) else f"{value:.4g}"
    return str(value)


