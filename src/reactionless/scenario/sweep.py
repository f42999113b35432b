"""Sweep files: a base scenario and axes that generate many scenarios from it.

A sweep file (TOML)::

    name = "workspace"
    base = "capture.toml"        # a scenario file (relative to this file), or an inline
                                 # [scenario] table
    seed = 20261216              # root of numpy's SeedSequence; run i gets spawn_key (i,)
    samples = 200                # points per grid cell of the random axes
    # chunk_runs = 50            # runs per chunk (default: chosen when the sweep starts)

    [[axis]]                     # a grid axis: every value
    key = "strategy.target[0]"   # a dotted path into the scenario, [k] for a list element
    values = [1.5, 2.0, 2.5]

    [[axis]]                     # a random axis, drawn per run
    key = "initial.q"
    distribution = "normal"      # mean, std; or "uniform" (low, high), "choice" (values),
    mean = [-1.3, 2.9, 2.6]      # or "sobol" (low, high: one scrambled Sobol sequence of
    std = 0.1                    # every sobol axis, the same points in every grid cell)

Grid axes multiply (the first slowest); each grid cell has ``samples`` runs when the sweep
has random axes (one otherwise). Run ``i`` is cell ``i // samples``, sample ``i % samples``;
its random axes are drawn in the order of the file from
``numpy.random.default_rng(SeedSequence(seed, spawn_key=(i,)))``, so a run's scenario
depends on its id only, never on how the runs are grouped or where they run.

Axes are applied to the base scenario's resolved tables (every default written out,
:meth:`Scenario.resolved`), shallower keys first: an axis whose values are whole tables
(``key = "strategy"``, ``values = [{kind = "capture", target = [2, 0]}, {kind = "gjm",
target = [2, 0]}]``) replaces the table, and an axis inside it (``strategy.target[0]``)
then sets one entry of the new table. Every generated scenario is validated by
:meth:`Sweep.validate` before anything runs; an error names the axis.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import os
import re
import secrets
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pydantic
import tomli_w

from reactionless.errors import ReactionlessError, ScenarioError
from reactionless.scenario.output import write_run
from reactionless.scenario.scenario import Scenario, read_toml
from reactionless.scenario.schema import describe_validation_error, normalize

#: The resolved sweep in an output folder (``reactionless sweep``).
SWEEP_RESOLVED_FILE = "sweep.resolved.toml"
#: Statuses that count as a success (progress bar, report); a run that raised.
SUCCESS = ("captured", "completed")
ERROR = "error"
#: Metrics that are not columns of a row (the columns of their own come first).
_NOT_COLUMNS = ("status", "message", "wall_time_s")
#: The tables of a scenario an axis may reach into.
SECTIONS = ("model", "initial", "strategy", "control", "simulation")
GRID, RANDOM, SOBOL = "grid", "random", "sobol"

_PART = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")
_INDEX = re.compile(r"\[(\d+)\]")

Number = float | int
Numbers = Number | list[Number]


class AxisSpec(pydantic.BaseModel):
    """One ``[[axis]]`` table (strict types, no unknown keys)."""

    model_config = pydantic.ConfigDict(extra="forbid", strict=True, frozen=True)

    key: str
    values: list[Any] | None = None
    labels: list[str] | None = None
    distribution: Literal["normal", "uniform", "choice", "sobol"] | None = None
    mean: Numbers | None = None
    std: Numbers | None = None
    low: Numbers | None = None
    high: Numbers | None = None


class SweepFile(pydantic.BaseModel):
    """The whole sweep file. ``sha256`` is written into ``sweep.resolved.toml`` and ignored."""

    model_config = pydantic.ConfigDict(extra="forbid", strict=True, frozen=True)

    name: str = "sweep"
    base: str | None = None
    scenario: dict[str, Any] | None = None
    seed: int = pydantic.Field(default=0, ge=0)
    samples: int | None = pydantic.Field(default=None, ge=1)
    chunk_runs: int | None = pydantic.Field(default=None, ge=1)
    sha256: str | None = None
    axis: list[AxisSpec] = []


@dataclass(frozen=True)
class Axis:
    """A checked axis.

    Attributes
    ----------
    index : int
        Its position in the file (1-based in messages).
    key : str
        The dotted path as written.
    path : tuple
        The path: table names (str) and list indices (int).
    kind : str
        ``grid``, ``random`` or ``sobol``.
    spec : AxisSpec
        The table as read.
    """

    index: int
    key: str
    path: tuple
    kind: str
    spec: AxisSpec

    @property
    def name(self) -> str:
        """``axis N (KEY)``, how messages name it."""
        return f"axis {self.index} ({self.key})"

    @cached_property
    def size(self) -> int:
        """Values of a grid axis; for a sobol axis its dimension (entries per value)."""
        if self.kind == GRID:
            return len(self.spec.values)
        return int(np.broadcast(np.asarray(self.spec.low, float),
                                np.asarray(self.spec.high, float)).size)

    def label(self, value) -> object:
        """The value as it appears in the results table (a label for a table value)."""
        if self.kind == GRID and self.spec.labels is not None:
            return self.spec.labels[self.spec.values.index(value)]
        if isinstance(value, dict):
            kinds = [v.get("kind") for v in self.spec.values or [] if isinstance(v, dict)]
            if value.get("kind") is not None and len(set(kinds)) == len(kinds):
                return str(value["kind"])
            return json.dumps(value, sort_keys=True, separators=(",", ":"))
        return value

    def draw(self, rng: np.random.Generator):
        """One value of a random axis (a float or a list of floats)."""
        s = self.spec
        if s.distribution == "normal":
            value = rng.normal(np.asarray(s.mean, float), np.asarray(s.std, float))
        elif s.distribution == "uniform":
            value = rng.uniform(np.asarray(s.low, float), np.asarray(s.high, float))
        else:  # choice
            return copy.deepcopy(s.values[int(rng.integers(len(s.values)))])
        return value.tolist() if np.ndim(value) else float(value)


class Sweep:
    """A validated sweep: a base scenario, its axes and the runs they generate.

    Build one with :meth:`from_toml` or :meth:`from_dict`; :meth:`validate` then checks every
    generated scenario. Runs are numbered ``0 .. count - 1`` (see the module docstring).
    """

    def __init__(self, parsed: SweepFile, base: dict, axes: list[Axis], source: str) -> None:
        self.source = source
        self.name = parsed.name
        self.seed = parsed.seed
        self.chunk_runs = parsed.chunk_runs
        self.base = base  # the base scenario's resolved tables
        self.axes = axes
        self.grid = [a for a in axes if a.kind == GRID]
        self.random = [a for a in axes if a.kind != GRID]
        self.samples = parsed.samples or 1
        self._order = sorted(axes, key=lambda a: len(a.path))  # tables before their entries

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_toml(cls, path: str | Path) -> Sweep:
        """Read a sweep file (not yet :meth:`validate`-d run by run).

        Raises
        ------
        ScenarioError
            If the file cannot be read or is wrong; one line naming the file and the key.
        """
        source, path = str(path), Path(path)
        return cls.from_dict(read_toml(path, "sweep"), source=source, base_dir=path.parent)

    @classmethod
    def from_dict(cls, data: dict, *, source: str = "sweep",
                  base_dir: str | Path | None = None) -> Sweep:
        """Check a sweep given as nested dicts (the TOML structure).

        The base scenario is validated, and every axis on its own (its key, its
        distribution's parameters); the scenarios the axes generate are checked by
        :meth:`validate`.

        Raises
        ------
        ScenarioError
            ``"<source>: <key>: <what>"`` or ``"<source>: axis N (KEY): <what>"``.
        """
        try:
            parsed = SweepFile.model_validate(data)
        except pydantic.ValidationError as exc:
            raise ScenarioError(f"{source}: {describe_validation_error(exc, SweepFile)}") from None
        base_dir = Path(base_dir or ".")
        if (parsed.base is None) == (parsed.scenario is None):
            what = "not both" if parsed.base is not None else "one is required"
            raise ScenarioError(f"{source}: base: give base = FILE or a [scenario] table, {what}")
        if parsed.base is not None:
            file = Path(parsed.base).expanduser()
            file = file if file.is_absolute() else base_dir / file
            base = Scenario.from_toml(file)
        else:
            base = Scenario.from_dict(parsed.scenario, source=f"{source}: scenario",
                                      base_dir=base_dir)
        axes = [_axis(k, spec, source) for k, spec in enumerate(parsed.axis, start=1)]
        keys = [a.key for a in axes]
        for a in axes:
            if keys.count(a.key) > 1:
                raise ScenarioError(f"{source}: {a.name}: the key appears in two axes")
        if any(a.kind != GRID for a in axes) and parsed.samples is None:
            raise ScenarioError(f"{source}: samples: required with a random axis "
                                "(points per grid cell)")
        if parsed.samples is not None and all(a.kind == GRID for a in axes):
            raise ScenarioError(f"{source}: samples: only for random axes (this sweep has none)")
        return cls(parsed, base.resolved(), axes, source)

    # ------------------------------------------------------------------ the runs
    @property
    def count(self) -> int:
        """Number of runs: the product of the grid axes' sizes times ``samples``."""
        return math.prod(a.size for a in self.grid) * self.samples

    def values(self, i: int) -> dict[str, object]:
        """The axis values of run ``i``, keyed by axis key, in the order of the file.

        Raises
        ------
        IndexError
            If ``i`` is not a run of the sweep.
        """
        if not 0 <= i < self.count:
            raise IndexError(f"run {i} is not in 0..{self.count - 1}")
        cell, sample = divmod(i, self.samples)
        out: dict[str, object] = {}
        if self.grid:
            where = np.unravel_index(cell, [a.size for a in self.grid])
            for a, k in zip(self.grid, where, strict=True):
                out[a.key] = copy.deepcopy(a.spec.values[int(k)])
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(i,)))
        sobol = iter(self._sobol[sample]) if self._sobol is not None else None
        for a in self.random:
            if a.kind == SOBOL:
                u = np.array([next(sobol) for _ in range(a.size)])
                low, high = (np.broadcast_to(np.asarray(x, float), (a.size,))
                             for x in (a.spec.low, a.spec.high))
                point = low + u * (high - low)
                scalar = np.ndim(a.spec.low) == 0 and np.ndim(a.spec.high) == 0
                out[a.key] = float(point[0]) if scalar else point.tolist()
            else:
                out[a.key] = a.draw(rng)
        return {a.key: out[a.key] for a in self.axes}

    def columns(self, i: int) -> dict[str, object]:
        """Run ``i``'s axis values as table columns.

        A list of numbers becomes the columns ``KEY[0]``, ``KEY[1]``, ...; a table its
        label (the ``labels`` entry, else its ``kind``).
        """
        out: dict[str, object] = {}
        for a, value in zip(self.axes, self.values(i).values(), strict=True):
            if isinstance(value, list) and all(_is_number(v) for v in value):
                out.update({f"{a.key}[{j}]": float(v) for j, v in enumerate(value)})
            else:
                label = a.label(value)
                out[a.key] = (label if isinstance(label, str | bool | int | float)
                              else json.dumps(label))
        return out

    def scenario_dict(self, i: int) -> dict:
        """The scenario tables of run ``i``: the base's resolved tables with its axis values.

        Raises
        ------
        ScenarioError
            If an axis key does not fit the scenario (an index past a list's end, a key
            inside a number); the message names the axis.
        """
        data = copy.deepcopy(self.base)
        values = self.values(i)
        for a in self._order:
            _set(data, a, values[a.key], self.source)
        return data

    def scenario(self, i: int) -> Scenario:
        """Run ``i``'s validated scenario (source ``"<sweep source>#<i>"``)."""
        return Scenario.from_dict(self.scenario_dict(i), source=f"{self.source}#{i}")

    def validate(self, progress: Callable[[int, int], None] | None = None) -> None:
        """Build every run's scenario once; raise on the first that the schema refuses.

        ``progress(done, count)`` is called every 1000 runs. Nothing is kept (a sweep of
        10^5 runs is checked in about a minute, in constant memory).

        Raises
        ------
        ScenarioError
            ``"<source>: axis N (KEY): run i: <field>: <what>"``, naming the axis whose
            value alone makes the base scenario invalid (or every axis, when only their
            combination does).
        """
        for i in range(self.count):
            data = self.scenario_dict(i)  # its errors name the axis already
            try:
                Scenario.from_dict(data, source="")
            except ScenarioError as exc:
                raise ScenarioError(self._blame(i, exc)) from None
            if progress is not None and (i + 1) % 1000 == 0:
                progress(i + 1, self.count)

    # ------------------------------------------------------------------ resolved form
    def resolved(self) -> dict:
        """The sweep as TOML-ready tables: the base scenario inline, every axis as read."""
        doc = {"name": self.name, "seed": self.seed}
        if self.random:
            doc["samples"] = self.samples
        doc["scenario"] = copy.deepcopy(self.base)
        doc["axis"] = [a.spec.model_dump(exclude_none=True) for a in self.axes]
        return doc

    @cached_property
    def sha256(self) -> str:
        """SHA-256 of :meth:`resolved` (canonical JSON): what defines the runs."""
        text = json.dumps(self.resolved(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def to_toml(self, *, chunk_runs: int | None = None) -> str:
        """The text of ``sweep.resolved.toml``: :meth:`resolved`, ``chunk_runs``, ``sha256``."""
        from reactionless import __version__

        doc = self.resolved()
        axes, scenario = doc.pop("axis"), doc.pop("scenario")
        if chunk_runs is not None:
            doc["chunk_runs"] = chunk_runs
        doc["sha256"] = self.sha256
        doc["scenario"] = scenario
        doc["axis"] = axes
        header = (f"# Resolved sweep, written by reactionless {__version__} from "
                  f"{self.source!r}: {self.count} runs.\n"
                  "# `reactionless sweep THIS_FILE --out DIR` repeats (or resumes) it.\n\n")
        return header + tomli_w.dumps(doc)

    # ------------------------------------------------------------------ helpers
    @cached_property
    def _sobol(self) -> np.ndarray | None:
        """``(samples, d)`` scrambled Sobol points in [0, 1) of every sobol axis, or None."""
        dims = sum(a.size for a in self.random if a.kind == SOBOL)
        if not dims:
            return None
        import warnings

        from scipy.stats import qmc

        engine = qmc.Sobol(dims, scramble=True, seed=np.random.default_rng(
            np.random.SeedSequence(self.seed, spawn_key=(2**63,))))
        with warnings.catch_warnings():  # a sample size that is not a power of 2
            warnings.simplefilter("ignore", UserWarning)
            return engine.random(self.samples)

    def _blame(self, i: int, exc: ScenarioError) -> str:
        """The message of run ``i``'s error, naming the axis (or axes) that cause it."""
        what = str(exc).removeprefix(": ")
        values = self.values(i)
        culprits = []
        for a in self.axes:
            data = copy.deepcopy(self.base)
            try:
                _set(data, a, values[a.key], self.source)
                Scenario.from_dict(data, source="")
            except ScenarioError:
                culprits.append(a)
        named = culprits or self.axes
        names = ", ".join(a.name for a in named)
        shown = "; ".join(f"{a.key} = {_short(values[a.key])}" for a in named)
        return f"{self.source}: {names}: run {i} ({shown}): {what}"


def read_recorded(folder: Path, error: type[ReactionlessError] = ScenarioError) -> dict:
    """The tables of ``folder / sweep.resolved.toml`` (with ``sha256`` and ``chunk_runs``).

    Raises
    ------
    ReactionlessError
        ``error``, naming the file, if it is missing or cannot be read.
    """
    path = folder / SWEEP_RESOLVED_FILE
    if not path.is_file():
        raise error(f"{folder}: not a sweep folder (no {SWEEP_RESOLVED_FILE})")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise error(f"{path}: cannot read ({exc})") from None


def write_atomically(path: Path, data: str | bytes) -> Path:
    """Write ``data`` to ``path`` through a renamed temporary next to it; return ``path``."""
    tmp = path.with_name(f".{path.name}.tmp-{secrets.token_hex(4)}")
    try:
        if isinstance(data, bytes):
            tmp.write_bytes(data)
        else:
            tmp.write_text(data, encoding="utf-8")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def load_sweep(path: str | Path) -> Sweep:
    """Read a sweep file and validate every scenario it generates."""
    sweep = Sweep.from_toml(path)
    sweep.validate()
    return sweep


# ---------------------------------------------------------------------- running runs
def run_chunk(doc: dict, sha256: str, start: int, stop: int,
              keep_dir: str | None = None) -> list[dict]:
    """Run the runs ``start .. stop - 1`` of the resolved sweep ``doc``: one row each.

    A module-level function (a worker process or a Dask worker imports it by name). A run
    that raises is a row with status ``error`` and its message; nothing else is caught.
    """
    sweep = _worker_sweep(doc, sha256)
    return [run_row(sweep, i, keep_dir) for i in range(start, stop)]


def run_row(sweep: Sweep, i: int, keep_dir: str | None = None) -> dict:
    """Run ``i`` of ``sweep`` as one row: run id, axis values, status, metrics, wall time.

    Columns: ``run_id``, the axis columns (:meth:`Sweep.columns`), ``status``,
    ``message``, every scalar metric of the run, ``wall_time_s`` (building and running the
    scenario in the worker, s) and ``error`` (empty unless the run raised).
    """
    begin = time.perf_counter()
    row: dict = {"run_id": i, **sweep.columns(i)}
    try:
        scenario = sweep.scenario(i)
        result = scenario.run()
        if keep_dir is not None:
            width = max(6, len(str(sweep.count - 1)))
            write_run(result, scenario, Path(keep_dir) / f"{i:0{width}d}")
    except Exception as exc:  # a row of its own: the chunk goes on
        text = str(exc).splitlines()[0] if str(exc) else ""
        message = text if isinstance(exc, ReactionlessError) else (
            f"{type(exc).__name__}: {text}" if text else type(exc).__name__)
        row.update(status=ERROR, message=message)
        row["wall_time_s"] = time.perf_counter() - begin
        row["error"] = message
        return row
    metrics = result.metrics
    row.update(status=result.status, message=str(metrics.get("message", "")))
    for key, value in metrics.items():
        if key not in _NOT_COLUMNS and key not in row and _scalar(value):
            row[key] = value
    row["wall_time_s"] = time.perf_counter() - begin
    row["error"] = ""
    return row


_WORKER_SWEEPS: dict[str, Sweep] = {}


def _worker_sweep(doc: dict, sha256: str) -> Sweep:
    """The :class:`Sweep` of a resolved document, built once per process."""
    sweep = _WORKER_SWEEPS.get(sha256)
    if sweep is None:
        sweep = Sweep.from_dict(doc, source=str(doc.get("name", "sweep")))
        _WORKER_SWEEPS.clear()
        _WORKER_SWEEPS[sha256] = sweep
    return sweep


def _scalar(value) -> bool:
    return value is None or isinstance(value, bool | int | float | str)



# ---------------------------------------------------------------------- helpers
def parse_key(key: str) -> tuple:
    """``"strategy.target[0]"`` -> ``("strategy", "target", 0)``.

    Raises
    ------
    ValueError
        If ``key`` is not a dotted path of names with optional ``[k]`` indices, or does not
        start with a scenario table.
    """
    path: list = []
    for part in key.split("."):
        match = _PART.match(part)
        if match is None:
            raise ValueError("expected a dotted path such as strategy.target[0]")
        path.append(match.group(1))
        path.extend(int(k) for k in _INDEX.findall(match.group(2)))
    if path[0] not in SECTIONS:
        raise ValueError(f"must start with a scenario table ({', '.join(SECTIONS)})")
    return tuple(path)


def _axis(index: int, spec: AxisSpec, source: str) -> Axis:
    """Check one axis table on its own."""
    name = f"{source}: axis {index} ({spec.key})"
    try:
        path = parse_key(spec.key)
    except ValueError as exc:
        raise ScenarioError(f"{name}: key: {exc}") from None
    given = {k for k in ("mean", "std", "low", "high") if getattr(spec, k) is not None}
    need = {None: set(), "choice": set(), "normal": {"mean", "std"},
            "uniform": {"low", "high"}, "sobol": {"low", "high"}}[spec.distribution]
    if spec.distribution in (None, "choice"):
        if not spec.values:
            raise ScenarioError(f"{name}: values: give a non-empty list of values")
    elif spec.values is not None:
        raise ScenarioError(f"{name}: values: not used by distribution "
                            f"'{spec.distribution}'")
    if given - need or need - given:
        extra, missing = sorted(given - need), sorted(need - given)
        what = (f"{', '.join(missing)}: missing required key" if missing else
                f"{', '.join(extra)}: not used by "
                f"{spec.distribution or 'a grid axis'}")
        raise ScenarioError(f"{name}: {what}")
    if spec.labels is not None:
        if spec.distribution is not None:
            raise ScenarioError(f"{name}: labels: only for a grid axis")
        if len(spec.labels) != len(spec.values) or len(set(spec.labels)) != len(spec.labels):
            raise ScenarioError(f"{name}: labels: one distinct label per value "
                                f"({len(spec.values)})")
    try:
        normalize(spec.values)
        for key in need:
            value = np.asarray(getattr(spec, key), float)
            if not np.all(np.isfinite(value)):
                raise ValueError(f"{key}: numbers must be finite")
        _check_bounds(spec)
    except (ScenarioError, ValueError) as exc:
        raise ScenarioError(f"{name}: {exc}") from None
    kind = {None: GRID, "sobol": SOBOL}.get(spec.distribution, RANDOM)
    return Axis(index, spec.key, path, kind, spec)


def _check_bounds(spec: AxisSpec) -> None:
    """The parameters of a distribution: broadcastable, ``std >= 0``, ``low < high``."""
    if spec.distribution == "normal":
        mean, std = np.asarray(spec.mean, float), np.asarray(spec.std, float)
        np.broadcast(mean, std)
        if np.any(std < 0):
            raise ValueError("std: must not be negative")
    elif spec.distribution in ("uniform", "sobol"):
        low, high = np.asarray(spec.low, float), np.asarray(spec.high, float)
        try:
            np.broadcast(low, high)
        except ValueError:
            raise ValueError("low, high: sizes do not match") from None
        if np.any(low >= high):
            raise ValueError("low, high: every low must be below its high")


def _set(data: dict, axis: Axis, value, source: str) -> None:
    """Put ``value`` at ``axis.path`` in the scenario tables ``data`` (in place)."""
    node, path = data, axis.path
    for depth, part in enumerate(path[:-1]):
        where = _shown(path[:depth + 1])
        nxt = path[depth + 1]
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                raise ScenarioError(f"{source}: {axis.name}: {where}: no such entry in the "
                                    f"base scenario")
            node = node[part]
            continue
        if not isinstance(node, dict):
            raise ScenarioError(f"{source}: {axis.name}: {_shown(path[:depth])} is not a table")
        if part not in node:
            node[part] = [] if isinstance(nxt, int) else {}
        node = node[part]
    last = path[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            size = len(node) if isinstance(node, list) else 0
            raise ScenarioError(f"{source}: {axis.name}: {_shown(path)}: the base scenario's "
                                f"{_shown(path[:-1])} has {size} entries")
        node[last] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        raise ScenarioError(f"{source}: {axis.name}: {_shown(path[:-1])} is not a table")


def _shown(path: tuple) -> str:
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
    return out


def _is_number(x) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _short(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, list):
        return "[" + ", ".join(_short(v) for v in value) + "]"
    return json.dumps(value) if isinstance(value, dict) else repr(value)
