"""Build ``report.html`` for a run directory or a ``reactionless paper`` output.

:func:`report_kind` tells the two apart (a paper output's ``metrics.json`` has a ``claims``
entry; a run directory holds ``trajectory.csv``, ``metrics.json`` and
``scenario.resolved.toml``), :func:`build_report` returns the page as a string and
:func:`write_report` writes it as ``DIR/report.html``, atomically (a temporary file renamed
into place), and only after the whole page has been built.

A run's figures are drawn from its ``trajectory.csv`` (read back with
:func:`~reactionless.scenario.run_dir.load_run`); a paper output's figures are the PNG files
``reactionless paper`` wrote, and any that are missing (``--no-figures``) are drawn from the
strategy sub-directories. GIF animations in the directory (``animation.gif``, as written by
``reactionless animate``) or in a strategy sub-directory are embedded as they are.
"""

from __future__ import annotations

import os
import secrets
from pathlib import Path

from reactionless import __version__
from reactionless.errors import ReactionlessError
from reactionless.plots import (
    COMPARISON_FILENAME,
    PAPER_FIGURES,
    PlotError,
    compare_results,
    plot_result,
)
from reactionless.report.markup import badge, esc, key_value_table, page, table, tag
from reactionless.report.parts import (
    animation_figure,
    animation_files,
    figure_grid,
    figure_image,
    metrics_table,
    png_file_figure,
    provenance_table,
    scenario_block,
    warnings_block,
)
from reactionless.report.values import (
    SUMMARY_KEYS,
    flatten,
    metric_name,
    show,
    show_in,
    summary_unit,
)
from reactionless.scenario import METRICS_FILE, RESOLVED_FILE, RUN_FILES, load_run, read_json_object

REPORT_FILE = "report.html"
RUN, PAPER = "run", "paper"

#: Figures of a single run: plot kind -> caption (kinds whose series is missing are left out).
RUN_FIGURES = {
    "path": "End-effector and base-CoM paths in the x-y plane",
    "joints": "Joint angles and joint rates",
    "torques": "Joint torques",
    "base_angular_velocity": "Base angular velocity (inertial frame)",
    "singularity_index": "Singularity index S, eq. (18)",
    "primitives": "Active HDC primitive",
    "hold": "Holding the captured target: base angular velocity (the locked stack's dashed), "
            "joint rates, torques",
}

#: Display names of the paper's strategies.
STRATEGY_NAMES = {"hdc": "HDC", "task_space": "task space", "hybrid": "hybrid", "gjm": "GJM"}


class ReportError(ReactionlessError):
    """A report cannot be made: the directory is missing or is not a run or paper output."""


# ---------------------------------------------------------------------- entry points
def report_kind(directory: str | Path) -> str:
    """Return ``"run"`` or ``"paper"`` for the output in ``directory``.

    Raises
    ------
    ReportError
        If ``directory`` is missing, is not a directory, or holds neither output.
    """
    folder = Path(directory)
    if not folder.exists():
        raise ReportError(f"{directory}: no such directory")
    if not folder.is_dir():
        raise ReportError(f"{directory}: is not a directory")
    if not (folder / METRICS_FILE).is_file():
        missing = [METRICS_FILE]
    elif isinstance(_read_json(folder / METRICS_FILE).get("claims"), dict):
        return PAPER
    else:
        missing = [name for name in RUN_FILES if not (folder / name).is_file()]
    if missing:
        raise ReportError(
            f"{directory}: not a run or paper output (no {', '.join(missing)}); write one with "
            "'reactionless run SCENARIO --out DIR' or 'reactionless paper --out DIR'")
    return RUN


def build_report(directory: str | Path) -> str:
    """Return the HTML page for the run or paper output in ``directory``.

    Raises
    ------
    ReportError, ReactionlessError
        If the directory is not a readable run or paper output.
    """
    folder = Path(directory)
    if report_kind(folder) == PAPER:
        return paper_report(folder)
    return run_report(folder)


def write_report(directory: str | Path) -> Path:
    """Write ``report.html`` into ``directory`` and return its path.

    The page is built completely first, then written to a temporary file in the directory
    and renamed into place, so a failure leaves no (partial) report behind.
    """
    folder = Path(directory)
    text = build_report(folder)
    target = folder / REPORT_FILE
    tmp = folder / f".{REPORT_FILE}.tmp-{secrets.token_hex(4)}"
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return target.resolve()


# ---------------------------------------------------------------------- one run
def run_report(folder: Path) -> str:
    """The page of one run directory (see :func:`build_report`)."""
    run = load_run(folder)
    metrics, result = run.metrics, run.result
    settings = metrics.get("settings") or {}
    strategy = settings.get("strategy") or {}
    kind = strategy.get("kind", run.strategy) if isinstance(strategy, dict) else run.strategy
    status = str(metrics.get("status", result.status))
    title = f"Run report: {kind} on {metrics.get('model', run.model.name)}"
    subtitle = [
        _status_badge(status) + " " + esc(metrics.get("message", "")),
        esc(f"run directory: {run.directory}"),
        esc(f"report written by reactionless {__version__}"),
    ]
    figures = []
    for plot_kind, caption in RUN_FIGURES.items():
        try:
            fig = plot_result(result, plot_kind)
        except PlotError:  # the run has no such series (S for a joint trajectory, ...)
            continue
        figures.append(figure_image(fig, caption))
    sections = [("metrics", "Metrics",
                 warnings_block(list(run.warnings)) + metrics_table(metrics))]
    animations = _animations([(folder, "")])
    if animations:
        sections.append(("animation", "Animation", animations))
    sections += [
        ("figures", "Figures", tag("p", esc(
            f"Drawn from trajectory.csv ({len(result.t)} samples)."), class_="muted")
         + figure_grid(figures)),
        ("provenance", "Provenance",
         provenance_table(settings, metrics.get("versions") or {})),
        ("scenario", "Scenario", scenario_block(folder / RESOLVED_FILE)),
    ]
    return page(title, subtitle, sections)


# ---------------------------------------------------------------------- the paper
def paper_report(folder: Path) -> str:
    """The page of a ``reactionless paper`` output (see :func:`build_report`)."""
    doc = _read_json(folder / METRICS_FILE)
    claims = doc["claims"]
    keys = [k for k, v in doc.items() if isinstance(v, dict) and "status" in v]
    warnings = [f"{folder / k}: missing; its scenario and figures are left out"
                for k in keys if not (folder / k).is_dir()]
    held = sum(bool(c.get("holds")) for c in claims.values() if isinstance(c, dict))
    subtitle = [
        badge(f"claims holding: {held}/{len(claims)}", "ok" if held == len(claims) else "bad"),
        esc(f"paper output: {folder.resolve()}"),
        esc(f"report written by reactionless {__version__}"),
    ]
    figures, figure_warnings = _paper_figures(folder, keys)
    sections = [
        ("claims", "The paper's claims", warnings_block(warnings) + claims_markup(claims)),
        ("summary", "Summary", summary_table(doc, keys)),
    ]
    animations = _animations([(folder, "")] + [(folder / k, k) for k in keys])
    if animations:
        sections.append(("animation", "Animations", animations))
    sections += [
        ("figures", "Figures", warnings_block(figure_warnings) + figure_grid(figures)),
        ("runs", "The runs", "".join(_strategy_details(folder, k, doc[k]) for k in keys)),
        ("provenance", "Provenance", _paper_provenance(doc)),
    ]
    return page("Reactionless capture: the paper's experiments", subtitle, sections)


def claims_markup(claims: dict) -> str:
    """One card per claim: holds or not, its text, and each check with its numbers."""
    cards = []
    for key, claim in claims.items():
        if not isinstance(claim, dict):
            continue
        holds = bool(claim.get("holds"))
        number, _, name = str(key).partition("_")
        heading = (f"Claim {number}: {STRATEGY_NAMES.get(name, name.replace('_', ' '))}"
                   if number.isdigit() else str(key))
        items = []
        for check in claim.get("checks") or []:
            ok = bool(check.get("holds"))
            numbers = "; ".join(f"{k} = {show(v, metric_name(k)[1])}"
                                for k, v in (check.get("numbers") or {}).items())
            items.append(tag("li", tag("span", "&#10003;" if ok else "&#10007;",
                                       class_=f"mark {'ok' if ok else 'bad'}",
                                       title="holds" if ok else "does not hold")
                             + esc(check.get("check", "")) + " " + _verdict(ok)
                             + tag("div", esc(numbers), class_="numbers")))
        body = (tag("h3", esc(heading) + " " + _verdict(holds))
                + tag("p", esc(claim.get("text", "")))
                + tag("ul", "".join(items), class_="checks"))
        cards.append(tag("div", body, class_=f"card {'ok' if holds else 'bad'}", id=f"claim-{key}"))
    return "".join(cards)


def summary_table(doc: dict, keys: list[str]) -> str:
    """The summary table: one row per metric, one column per strategy."""
    rows = []
    for metric in SUMMARY_KEYS:
        if not any(metric in doc[k] for k in keys):
            continue
        name, unit = metric_name(metric)
        shown = summary_unit(unit)
        label = f"{name} [{shown}]" if shown else name
        rows.append([label] + [show_in(doc[k].get(metric), unit) if metric in doc[k] else "-"
                               for k in keys])
    header = ["metric", *(STRATEGY_NAMES.get(k, k) for k in keys)]
    return table(header, rows, numeric=set(range(1, len(keys) + 1)))


def _paper_figures(folder: Path, keys: list[str]) -> tuple[list[str], list[str]]:
    """The paper's figures: the PNG files, or drawn from the runs where a file is missing."""
    specs = [(s.filename, s.key, s.kind, s.caption, s.needs) for s in PAPER_FIGURES]
    comparison = (COMPARISON_FILENAME, None, "comparison", "Comparison of the strategies", ())
    runs: dict[str, object] = {}
    warnings: list[str] = []

    def loaded(key):
        if key not in runs:
            try:
                runs[key] = load_run(folder / key).result
            except ReactionlessError as exc:
                runs[key] = None
                warnings.append(f"{key}: cannot be read back ({exc})")
        return runs[key]

    out = []
    for filename, key, kind, caption, needs in [comparison, *specs]:
        full = key is None
        fig = png_file_figure(folder / filename, caption, full=full)
        if fig is None:  # not written (--no-figures) or not a PNG: draw it from the runs
            fig = _draw_paper_figure(key, kind, caption, needs, keys, loaded, full)
        if fig is not None:
            out.append(fig)
    listed = {s[0] for s in specs} | {COMPARISON_FILENAME}
    for path in sorted(folder.glob("*.png")):
        if path.name not in listed:
            extra = png_file_figure(path, path.name)
            if extra is not None:
                out.append(extra)
    return out, warnings


def _draw_paper_figure(key, kind, caption, needs, keys, loaded, full) -> str | None:
    if key is None:
        results = {k: loaded(k) for k in keys}
        results = {k: r for k, r in results.items() if r is not None and len(r.t)}
        if not results:
            return None
        fig = compare_results(results, title=caption)
    else:
        result = loaded(key) if key in keys else None
        if result is None or any(name not in result.series for name in needs):
            return None
        try:
            fig = plot_result(result, kind, title=caption)
        except PlotError:
            return None
    return figure_image(fig, caption, full=full)


def _strategy_details(folder: Path, key: str, metrics: dict) -> str:
    """A folded section per strategy: status, metrics, provenance, resolved scenario."""
    run_metrics = _read_json_or_none(folder / key / METRICS_FILE) or {}
    settings = run_metrics.get("settings") or {}
    status = str(metrics.get("status", ""))
    summary = tag("summary", esc(f"{STRATEGY_NAMES.get(key, key)} ({key}/): ")
                  + _status_badge(status) + " " + esc(metrics.get("message", "")))
    body = (tag("h3", "Metrics") + metrics_table(metrics)
            + tag("h3", "Provenance")
            + provenance_table(settings, run_metrics.get("versions") or {})
            + tag("h3", "Scenario") + scenario_block(folder / key / RESOLVED_FILE))
    return tag("details", summary + body, id=f"run-{key}")


def _paper_provenance(doc: dict) -> str:
    settings = doc.get("settings") or {}
    rows = [(name, show(value, metric_name(name.rsplit(".", 1)[-1])[1]))
            for name, value in flatten(settings)]
    if "wall_time_s" in doc:
        rows.append(("total wall time", show(doc["wall_time_s"], "s")))
    versions = doc.get("versions") or {}
    if versions:
        rows.append(("versions", ", ".join(f"{k} {v}" for k, v in versions.items())))
    return key_value_table(rows)


# ---------------------------------------------------------------------- helpers
def _animations(folders: list[tuple[Path, str]]) -> str:
    """Embedded GIFs of the directories, captioned with their paths; empty if none."""
    figures = []
    for folder, label in folders:
        for path in animation_files(folder):
            name = f"{label}/{path.name}" if label else path.name
            caption = f"{STRATEGY_NAMES.get(label, label)}: {name}" if label else name
            fig = animation_figure(path, caption)
            if fig is not None:
                figures.append(fig)
    return figure_grid(figures) if figures else ""


def _verdict(holds: bool) -> str:
    return badge("holds" if holds else "does not hold", "ok" if holds else "bad")


def _status_badge(status: str) -> str:
    good = {"completed", "captured"}
    bad = {"failed", "singular", "rate_limit", "joint_limit", "stalled"}
    kind = "ok" if status in good else "bad" if status in bad else "info"
    return badge(status or "unknown", kind)


def _read_json(path: Path) -> dict:
    return read_json_object(path, ReportError)


def _read_json_or_none(path: Path) -> dict | None:
    try:
        return _read_json(path)
    except ReportError:
        return None
