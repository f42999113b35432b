"""Pieces shared by the run and the paper reports: metrics, provenance, figures, animations."""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from reactionless.plots import DEFAULT_DPI, png_bytes
from reactionless.report.markup import code_block, esc, image, key_value_table, table, tag
from reactionless.report.values import METRIC_NAMES, flatten, is_scalar, metric_name, show

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
GIF_SIGNATURES = (b"GIF87a", b"GIF89a")
#: The animation file ``reactionless animate DIR`` writes, shown first.
ANIMATION_FILE = "animation.gif"

#: metrics.json entries that are not metrics.
NOT_METRICS = ("settings", "versions", "claims")


def figure_image(fig: Figure, caption: str, *, full: bool = False) -> str:
    """A ``<figure>`` of a matplotlib figure as an embedded PNG (no file, no pyplot)."""
    return image(png_bytes(fig, dpi=DEFAULT_DPI), "image/png", alt=caption, caption=caption,
                 full=full)


def warnings_block(warnings: list[str]) -> str:
    """Markup for the doubts about the directory (empty when there are none)."""
    return "".join(tag("div", esc(w), class_="warning") for w in warnings)


def metrics_table(metrics: dict) -> str:
    """The metrics of one run as a table, known metrics first, then the rest as recorded.

    Lists of records (HDC's ``primitive_sequence``) follow as tables of their own, folded.
    """
    known = [k for k in METRIC_NAMES if k in metrics]
    rest = [k for k in metrics if k not in METRIC_NAMES and k not in NOT_METRICS]
    rows, records = [], []
    for key in known + rest:
        value = metrics[key]
        if not is_scalar(value):
            records.append(key)
            continue
        name, unit = metric_name(key)
        rows.append((name, show(value, unit), key))
    out = table(("metric", "value", "key in metrics.json"), rows)
    for key in records:
        out += records_table(key, metrics[key])
    return out


def records_table(key: str, value) -> str:
    """A folded table of a list of records (dicts), or of a nested dict."""
    if isinstance(value, dict):
        body = key_value_table((k, show(v)) for k, v in flatten(value))
    else:
        dicts = [v for v in value if isinstance(v, dict)]
        columns = list(dict.fromkeys(k for d in dicts for k in d))
        rows = []
        for i, entry in enumerate(value, start=1):
            if isinstance(entry, dict):
                rows.append([str(i)] + [show(entry.get(c), metric_name(c)[1]) for c in columns])
            else:
                rows.append([str(i), show(entry)] + [""] * (len(columns) - 1))
        body = table(["#", *columns], rows, numeric=set(range(1, len(columns) + 1)))
    name, _ = metric_name(key)
    return tag("details", tag("summary", esc(f"{name} ({key}, {len(value)} entries)")) + body)


#: Settings shown first, in this order; the rest follow as recorded.
_SETTINGS_ORDER = ("model", "model_sha256", "mode", "strategy", "control", "integrator",
                   "output_dt_s", "scenario_source")


def provenance_table(settings: dict, versions: dict) -> str:
    """What produced the run: model, strategy and parameters, integrator, versions.

    The resolved scenario inside ``settings`` is left out (it is shown as TOML).
    """
    ordered = {k: settings[k] for k in _SETTINGS_ORDER if k in settings}
    ordered.update({k: v for k, v in settings.items() if k not in ordered and k != "scenario"})
    rows = [(name, show(value, metric_name(name.rsplit(".", 1)[-1])[1]))
            for name, value in flatten(ordered)]
    if versions:
        rows.append(("versions", ", ".join(f"{k} {v}" for k, v in versions.items())))
    return key_value_table(rows)


def scenario_block(path: Path) -> str:
    """The resolved scenario file as a code block (a note when it is missing)."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        return tag("p", esc(f"{path.name}: cannot be read ({exc})"), class_="muted")
    return tag("p", esc(f"{path.name}: every default filled in; "
                        "'reactionless run' on it repeats the run."), class_="muted") + \
        code_block(text, language="toml")


def figure_grid(figures: list[str]) -> str:
    """Lay out finished ``<figure>`` markup in a grid."""
    return tag("div", "".join(figures), class_="figures")


def _file_figure(path: Path, caption: str, mime: str, signatures, full: bool) -> str | None:
    """A ``<figure>`` of the image file ``path``, or None when it is missing or not one."""
    try:
        data = path.read_bytes()
    except OSError:
        return None
    if not data.startswith(signatures):
        return None
    return image(data, mime, alt=caption, caption=caption, full=full)


def png_file_figure(path: Path, caption: str, *, full: bool = False) -> str | None:
    """A ``<figure>`` of a PNG file, or None when it is missing or not a PNG."""
    return _file_figure(path, caption, "image/png", PNG_SIGNATURE, full)


def animation_files(folder: Path) -> list[Path]:
    """GIF files in ``folder``: ``animation.gif`` first, then the others by name."""
    if not folder.is_dir():
        return []
    gifs = sorted(p for p in folder.glob("*.gif") if p.is_file())
    return sorted(gifs, key=lambda p: p.name != ANIMATION_FILE)


def animation_figure(path: Path, caption: str) -> str | None:
    """A ``<figure>`` of an animated GIF, or None when the file is not a GIF."""
    return _file_figure(path, caption, "image/gif", GIF_SIGNATURES, True)
