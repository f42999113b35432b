"""Reading a run directory back: the model, the sampled states and the recorded metrics.

A run directory (see :mod:`reactionless.scenario.output`) holds ``trajectory.csv``,
``metrics.json`` and ``scenario.resolved.toml``. :func:`load_run` rebuilds the model from
the resolved scenario, the sampled states from the CSV, and returns a
:class:`~reactionless.simulation.SimulationResult` whose derived series (end-effector,
momentum) are recomputed with that model, so that plots and animations see exactly what a
fresh run would give. The recorded metrics are kept as the result's ``info`` and its
``settings``; extra CSV columns (``singularity_index``, ``q_ref1`` ...) become its
``series``.
"""

from __future__ import annotations

import json
import re
import shutil
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from reactionless.errors import ModelError, ReactionlessError
from reactionless.model import FloatingBaseModel, State
from reactionless.scenario.output import (
    ABSORPTION_FILE,
    METRICS_FILE,
    RESOLVED_FILE,
    TRAJECTORY_FILE,
)
from reactionless.scenario.scenario import Scenario
from reactionless.simulation import SimulationResult

#: Relative disagreement between the recorded and the recomputed end-effector positions
#: above which :func:`load_run` warns that the model no longer matches the run.
EE_MISMATCH_TOL = 1e-6

#: Metrics keys that are not strategy information.
_NOT_INFO = ("settings", "versions")


class RunDirectoryError(ReactionlessError):
    """A run directory is missing, incomplete, or holds a file that cannot be read."""


@dataclass(frozen=True, eq=False)
class LoadedRun:
    """A run read back from its directory.

    Attributes
    ----------
    directory : Path
        The run directory, absolute.
    scenario : Scenario
        The resolved scenario (rebuilds the model and the start state).
    result : SimulationResult
        The sampled run; derived series recomputed with the model, ``info`` = the recorded
        metrics, ``settings`` = the recorded settings.
    metrics : dict
        ``metrics.json`` as written.
    warnings : tuple of str
        Doubts about the run (for instance a model that no longer reproduces it).
    """

    directory: Path
    scenario: Scenario
    result: SimulationResult
    metrics: dict
    warnings: tuple[str, ...] = ()

    @property
    def model(self) -> FloatingBaseModel:
        """The robot of the run."""
        return self.scenario.model

    @property
    def strategy(self) -> str:
        """The strategy kind (``hdc``, ``gjm`` ...)."""
        return self.scenario.kind

    def to_pandas(self):
        """The trajectory as a :class:`pandas.DataFrame` (the columns of ``trajectory.csv``)."""
        return self.result.to_pandas()


def load_run(directory: str | Path) -> LoadedRun:
    """Read the run stored in ``directory``.

    Parameters
    ----------
    directory : str or Path
        A directory written by ``reactionless run`` (or :func:`write_run`).

    Returns
    -------
    LoadedRun

    Raises
    ------
    RunDirectoryError
        If the directory or one of its three files is missing, or a file cannot be parsed
        (one-line message naming the file).
    ScenarioError
        If ``scenario.resolved.toml`` no longer validates (for instance its URDF is gone).
    """
    folder = Path(directory)
    if not folder.exists():
        raise RunDirectoryError(f"{directory}: no such run directory")
    if not folder.is_dir():
        raise RunDirectoryError(f"{directory}: is not a directory")
    for name in (TRAJECTORY_FILE, METRICS_FILE, RESOLVED_FILE):
        if not (folder / name).is_file():
            raise RunDirectoryError(
                f"{directory}: not a run directory (no {name}); write one with "
                "'reactionless run SCENARIO --out DIR'"
            )
    metrics = read_json_object(folder / METRICS_FILE)
    scenario = Scenario.from_toml(folder / RESOLVED_FILE)
    model = scenario.model
    columns = _read_trajectory(folder / TRAJECTORY_FILE, model)
    t, states, tau, extra = _samples(model, columns, folder / TRAJECTORY_FILE)

    info = {k: v for k, v in metrics.items() if k not in _NOT_INFO}
    result = SimulationResult.from_states(
        model, t, states, tau, status=str(metrics.get("status", "completed")),
        message=str(metrics.get("message", "")), settings=dict(metrics.get("settings") or {}),
        series=extra, info=info, wall_time_s=float(metrics.get("sim_wall_time_s") or 0.0),
        n_rhs=int(metrics.get("rhs_evaluations") or 0))
    held = _absorption(folder, model, metrics)
    if held is not None:
        result = result.with_(absorption=held)
    warnings = []
    recorded = np.column_stack([columns[f"ee_{ax}"] for ax in "xyz"])
    scale = max(1.0, float(np.max(np.abs(recorded))))
    gap = float(np.max(np.abs(recorded - result.ee_position)))
    if gap > EE_MISMATCH_TOL * scale:
        warnings.append(
            f"{directory}: the model of {RESOLVED_FILE} puts the end-effector up to "
            f"{gap:.3g} m away from the recorded one; has the model changed since the run?"
        )
    return LoadedRun(folder.resolve(), scenario, result, metrics, tuple(warnings))


#: ``formats`` of :func:`animate_runs`: ``auto`` is a GIF, plus an MP4 when ffmpeg is found.
ANIMATION_FORMATS = ("auto", "gif", "mp4")


@dataclass(frozen=True)
class Animation:
    """What :func:`animate_runs` wrote.

    Attributes
    ----------
    files : tuple of Path
        The animation files, absolute.
    frames : int
        Number of frames.
    playback_s : float
        Playback time, s (the last frame's hold included).
    warnings : tuple of str
        The warnings of the loaded runs.
    """

    files: tuple[Path, ...]
    frames: int
    playback_s: float
    warnings: tuple[str, ...] = ()


def animation_stem(directory: str | Path, vs: str | Path | None = None) -> Path:
    """Where :func:`animate_runs` writes, without the suffix.

    ``DIR/animation``, or ``DIR/animation-vs-OTHER`` (OTHER the other directory's name)
    for a side-by-side comparison.
    """
    folder = Path(directory)
    if vs is None:
        return folder / "animation"
    other = Path(vs).resolve().name or "other"
    return folder / f"animation-vs-{other}"


def animate_runs(directory: str | Path, *, vs: str | Path | None = None, formats: str = "auto",
                 fps: float | None = None, speed: float | None = None,
                 max_frames: int | None = None, base_size: float | None = None,
                 progress: Callable[[float, str], None] | None = None) -> Animation:
    """Render the run in ``directory`` (beside the one in ``vs``) into animation files.

    Parameters
    ----------
    directory : str or Path
        A run directory; the files go into it (see :func:`animation_stem`).
    vs : str or Path, optional
        A second run directory, drawn side by side on the same time axis.
    formats : {"auto", "gif", "mp4"}
        ``auto`` writes a GIF, and an MP4 too when ``ffmpeg`` is on ``PATH``.
    fps, speed, max_frames, base_size : optional
        As for :func:`reactionless.plots.save_animation` (None: its defaults).
    progress : callable, optional
        ``progress(done_fraction, message)``.

    Raises
    ------
    RunDirectoryError
        If a run cannot be read.
    PlotError
        On bad options, or ``formats="mp4"`` without ffmpeg. No file is left behind.
    """
    from reactionless.plots import PlotError, save_animation

    if formats not in ANIMATION_FORMATS:
        raise PlotError(f"unknown animation format '{formats}'; use one of "
                        f"{', '.join(ANIMATION_FORMATS)}")
    runs = [load_run(directory)]
    if vs is not None:
        runs.append(load_run(vs))
    stem = animation_stem(runs[0].directory, None if vs is None else runs[1].directory)
    suffixes: Sequence[str]
    if formats == "auto":
        suffixes = [".gif", ".mp4"] if shutil.which("ffmpeg") else [".gif"]
    else:
        suffixes = [f".{formats}"]
    titles = [f"{run.strategy}: {run.directory.name} ({run.result.status})" for run in runs]
    options = {k: v for k, v in dict(fps=fps, speed=speed, max_frames=max_frames,
                                     base_size=base_size).items() if v is not None}
    paths = [stem.with_suffix(sfx) for sfx in suffixes]
    saved = save_animation([run.result for run in runs], paths, titles=titles,
                           progress=progress, **options)
    warnings = tuple(w for run in runs for w in run.warnings)
    return Animation(saved.files, saved.frames, saved.playback_s, warnings)


# ---------------------------------------------------------------------- helpers
def read_json_object(path: Path, error: type[ReactionlessError] = RunDirectoryError) -> dict:
    """The JSON object (a dict) in the file ``path``.

    Raises
    ------
    ReactionlessError
        ``error`` (default :class:`RunDirectoryError`), naming ``path``, if the file cannot
        be read, is not valid JSON or holds something other than an object.
    """
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{path}: cannot read ({exc})") from None
    except json.JSONDecodeError as exc:
        raise error(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(doc, dict):
        raise error(f"{path}: expected a JSON object, got {type(doc).__name__}")
    return doc


def _state_columns(model: FloatingBaseModel) -> list[str]:
    """The CSV columns :func:`load_run` needs, for a model with ``n`` joints."""
    groups = _column_groups(model.n)
    return ["t", *(c for key in ("p", "quat", "w", "v", "q", "qd", "tau") for c in groups[key]),
            *(f"ee_{ax}" for ax in "xyz")]


def _column_groups(n: int) -> dict[str, list[str]]:
    """The CSV columns of each part of the sampled state (and ``tau``), ``n`` joints."""
    return {"p": [f"base_{ax}" for ax in "xyz"],
            "quat": [f"base_{ax}" for ax in ("qx", "qy", "qz", "qw")],
            "w": [f"base_w{ax}" for ax in "xyz"], "v": [f"base_v{ax}" for ax in "xyz"],
            **{name: [f"{name}{j + 1}" for j in range(n)] for name in ("q", "qd", "tau")}}


#: Derived columns of ``trajectory.csv`` that are recomputed, not read as series.
_DERIVED = {"base_yaw", *(f"{p}{ax}" for p in ("L", "P") for ax in "xyz")}


def _absorption(folder: Path, model: FloatingBaseModel, metrics: dict) -> SimulationResult | None:
    """The hold of ``absorption.csv`` (a capture that held its target), or None.

    Its model is the run's with the target welded on, rebuilt from ``target_mass_kg``,
    ``payload_centre_m`` and ``payload_inertia_kg_m2``.
    """
    path = folder / ABSORPTION_FILE
    keys = ("target_mass_kg", "payload_centre_m", "payload_inertia_kg_m2")
    if not path.is_file() or any(metrics.get(key) is None for key in keys):
        return None
    try:
        held = model.with_payload(*(metrics[key] for key in keys))
    except ModelError as exc:
        raise RunDirectoryError(f"{folder / METRICS_FILE}: {exc}") from None
    t, states, tau, _ = _samples(held, _read_trajectory(path, held), path)
    return SimulationResult.from_states(held, t, states, tau,
                                        status=str(metrics.get("absorb_status", "completed")))


def _read_trajectory(path: Path, model: FloatingBaseModel) -> dict[str, np.ndarray]:
    import pandas as pd

    try:
        frame = pd.read_csv(path)
    except pd.errors.EmptyDataError:
        raise RunDirectoryError(f"{path}: empty file") from None
    except (pd.errors.ParserError, UnicodeDecodeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RunDirectoryError(f"{path}: not a readable CSV ({first})") from None
    except OSError as exc:
        raise RunDirectoryError(f"{path}: cannot read ({exc.strerror or exc})") from None
    missing = [c for c in _state_columns(model) if c not in frame.columns]
    if missing:
        shown = ", ".join(missing[:6]) + (" ..." if len(missing) > 6 else "")
        raise RunDirectoryError(f"{path}: missing columns {shown} (the model has {model.n} joints)")
    if len(frame) == 0:
        raise RunDirectoryError(f"{path}: no samples")
    return {str(name): pd.to_numeric(frame[name], errors="coerce").to_numpy(dtype=float)
            for name in frame.columns}


def _samples(model: FloatingBaseModel, cols: dict[str, np.ndarray], path: Path):
    """Times, states, torques and extra series from the CSV columns."""
    needed = _state_columns(model)
    for name in needed:
        bad = ~np.isfinite(cols[name])
        if bad.any():
            row = int(np.argmax(bad)) + 2  # 1-based, after the header line
            raise RunDirectoryError(f"{path}: line {row}: column {name} is not a finite number")
    t = cols["t"]
    if np.any(np.diff(t) < 0):
        row = int(np.argmax(np.diff(t) < 0)) + 3
        raise RunDirectoryError(f"{path}: line {row}: time goes backwards")

    parts = {key: np.column_stack([cols[c] for c in names])
             for key, names in _column_groups(model.n).items()}
    p, quat, w, v, q, qd, tau = parts.values()
    norms = np.linalg.norm(quat, axis=1)
    if np.any(norms < 1e-9):
        row = int(np.argmax(norms < 1e-9)) + 2
        raise RunDirectoryError(f"{path}: line {row}: the base quaternion is zero")
    quat = quat / norms[:, None]
    states = [State(p[k], quat[k], q[k], v[k], w[k], qd[k]) for k in range(len(t))]
    return t, states, tau, _extra_series(cols, set(needed) | _DERIVED)


def _extra_series(cols: dict[str, np.ndarray], known: set[str]) -> dict[str, np.ndarray]:
    """Group the remaining columns: ``name`` -> (N,), ``name1 .. nameK`` -> (N, K)."""
    rest = [c for c in cols if c not in known]
    groups: dict[str, list[tuple[int, str]]] = {}
    singles: list[str] = []
    for name in rest:
        match = re.fullmatch(r"(.*\D)(\d+)", name)
        if match:
            groups.setdefault(match.group(1), []).append((int(match.group(2)), name))
        else:
            singles.append(name)
    out = {name: cols[name] for name in singles}
    for base, members in groups.items():
        members.sort()
        if [k for k, _ in members] == list(range(1, len(members) + 1)) and base not in out:
            out[base] = np.column_stack([cols[name] for _, name in members])
        else:  # not a 1..K family: keep the columns as they are
            out.update({name: cols[name] for _, name in members})
    return out
