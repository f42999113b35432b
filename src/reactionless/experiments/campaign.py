"""Campaigns: many independent scenarios, spread over the machine's cores.

:func:`run_campaign` runs each scenario as ``reactionless run`` would, in its own
sub-directory of the output folder, on a pool of processes, and writes an index of what
happened: ``index.json`` (one entry per scenario: status, key metrics, timings, the error
of a scenario that could not run) and ``index.csv`` (the same, one row each). A scenario
that fails (a malformed file, an unreachable target, an integration failure) is recorded
as such; the others run on. The folder appears atomically when the campaign ends.
"""

from __future__ import annotations

import csv
import io
import json
import re
import time
from collections.abc import Callable, Sequence
from concurrent.futures import BrokenExecutor, Future
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path

from reactionless.errors import ReactionlessError
from reactionless.experiments.parallel import TaskQueue, drain, executor, worker_count
from reactionless.math import jsonable
from reactionless.scenario import Scenario, atomic_directory, write_run
from reactionless.simulation import provenance

INDEX_JSON = "index.json"
INDEX_CSV = "index.csv"

#: Metrics copied into the index (when the run reports them).
INDEX_METRICS = (
    "captured", "capture_time_s", "final_position_error_m", "base_attitude_change_rad",
    "max_base_angular_velocity_rad_s", "max_abs_torque_nm", "momentum_drift_rel",
    "duration_s", "sim_wall_time_s",
)


@dataclass
class CampaignEntry:
    """One scenario of a campaign and how it went.

    Attributes
    ----------
    name : str
        Its sub-directory (unique within the campaign).
    source : str
        The scenario file, or the scenario's own ``source``.
    ok : bool
        True if it ran and its outputs were written (whatever the run's status).
    status : str
        The run's status (``completed``, ``captured``, ``failed``, ...), or ``error``
        when it could not run at all.
    error : str
        Why it could not run (one line), else empty.
    metrics : dict
        :data:`INDEX_METRICS` of the run.
    wall_time_s : float
        Wall time of the scenario in its worker (loading, planning, simulation, writing).
    """

    name: str
    source: str
    ok: bool = False
    status: str = "error"
    error: str = ""
    metrics: dict = field(default_factory=dict)
    wall_time_s: float = 0.0


@dataclass
class Campaign:
    """What :func:`run_campaign` produced."""

    out_dir: Path
    entries: list[CampaignEntry]
    workers: int
    wall_time_s: float

    @property
    def failures(self) -> list[CampaignEntry]:
        """Entries that could not run, or whose run failed."""
        return [e for e in self.entries if _failed(e)]


def run_campaign(scenarios: Sequence[str | Path | Scenario], out_dir: str | Path,
                 workers: int | None = None, *,
                 progress: Callable[[float, str], None] | None = None) -> Campaign:
    """Run every scenario into ``out_dir / NAME`` on ``workers`` processes.

    Parameters
    ----------
    scenarios : sequence of path or Scenario
        Scenario files (TOML) or :class:`~reactionless.scenario.Scenario` objects. A file
        is named by its stem, an object by its ``source``; repeated names get ``-2``,
        ``-3``, ...
    out_dir : str or Path
        The campaign folder: made (or replaced, if it holds an earlier campaign) when the
        campaign ends, with one sub-directory per scenario that ran, ``index.json`` and
        ``index.csv``.
    workers : int, optional
        Processes (None: every core; 1: one after the other, in this process). The
        scenarios start in the order given, one per free worker (:func:`~reactionless.
        experiments.parallel.drain`).
    progress : callable, optional
        ``progress(done_fraction, message)`` after each scenario.

    Returns
    -------
    Campaign
    """
    items = list(scenarios)
    if not items:
        raise ReactionlessError("a campaign needs at least one scenario")
    names = _names(items)
    n_workers = worker_count(workers, len(items))
    start = time.perf_counter()
    entries: dict[str, CampaignEntry] = {}
    with atomic_directory(out_dir, marker=INDEX_JSON) as tmp:
        queue = TaskQueue()  # in the order given
        for name, item in zip(names, items, strict=True):
            queue.add(((name, item), partial(run_entry, name, item, tmp / name)), rank=0,
                      cost=0.0)

        def finished(label: tuple[str, str | Path | Scenario], future: Future) -> None:
            name, item = label
            try:
                entries[name] = future.result()
            except BrokenExecutor as exc:  # a worker died (out of memory, ...)
                entries[name] = CampaignEntry(name, _source(item), error=f"worker died: {exc}")
            if progress is not None:
                progress(len(entries) / len(items), f"{name}: {entries[name].status}")

        with executor(n_workers) as pool:
            drain(pool, n_workers, queue, finished)
        ordered = [entries[name] for name in names]
        wall = time.perf_counter() - start
        _write_index(tmp, ordered, n_workers, wall)
    return Campaign(Path(out_dir), ordered, n_workers, wall)


def run_entry(name: str, item: str | Path | Scenario, out_dir: Path) -> CampaignEntry:
    """Run one scenario into ``out_dir``; never raises for a bad scenario (it is recorded)."""
    start = time.perf_counter()
    entry = CampaignEntry(name, _source(item))
    try:
        scenario = item if isinstance(item, Scenario) else Scenario.from_toml(item)
        result = scenario.run()
        write_run(result, scenario, out_dir)
    except Exception as exc:  # recorded per scenario; the campaign goes on
        message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        entry.error = message if isinstance(exc, ReactionlessError) else (
            f"{type(exc).__name__}: {message}")
    else:
        metrics = result.metrics
        entry.ok, entry.status = True, result.status
        entry.metrics = {key: metrics.get(key) for key in INDEX_METRICS if key in metrics}
    entry.wall_time_s = time.perf_counter() - start
    return entry


# ---------------------------------------------------------------------- helpers
def _failed(entry: CampaignEntry) -> bool:
    return not entry.ok or entry.status == "failed"


def _source(item) -> str:
    return item.source if isinstance(item, Scenario) else str(item)


def _names(items) -> list[str]:
    names, seen = [], {}
    for item in items:
        raw = Path(item).stem if not isinstance(item, Scenario) else item.source
        base = re.sub(r"[^A-Za-z0-9._-]+", "-", raw).strip("-.") or "scenario"
        seen[base] = seen.get(base, 0) + 1
        names.append(base if seen[base] == 1 else f"{base}-{seen[base]}")
    return names


def _write_index(folder: Path, entries: list[CampaignEntry], workers: int, wall: float) -> None:
    doc = {
        "scenarios": [asdict(e) for e in entries],
        "count": len(entries),
        "ok": sum(e.ok for e in entries),
        "failed": sum(_failed(e) for e in entries),
        "workers": workers,
        "wall_time_s": wall,
        "versions": provenance(),
    }
    (folder / INDEX_JSON).write_text(json.dumps(jsonable(doc), indent=2, allow_nan=False))
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["name", "source", "ok", "status", "error", *INDEX_METRICS, "wall_time_s"])
    for e in entries:
        writer.writerow([e.name, e.source, e.ok, e.status, e.error,
                         *("" if e.metrics.get(k) is None else e.metrics[k]
                           for k in INDEX_METRICS), f"{e.wall_time_s:.6g}"])
    (folder / INDEX_CSV).write_text(buffer.getvalue())
