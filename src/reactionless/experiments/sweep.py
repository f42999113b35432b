"""Sweeps: thousands of generated scenarios in chunks, resumable, into one Parquet table.

:func:`run_sweep` runs a :class:`~reactionless.scenario.sweep.Sweep` into a folder::

    DIR/sweep.resolved.toml      the resolved sweep, its SHA-256 and the chunk size
    DIR/chunks/00000.parquet     one row per run of each chunk, written atomically
    DIR/results.parquet          every chunk, sorted by run id (written at the end)
    DIR/runs/000123/             with keep=("trajectories",): each run as `reactionless run`
                                 writes it

The runs are grouped into chunks of consecutive run ids (about 1-60 s of work each: one
task per run would drown a scheduler in overhead); a chunk is one task, on a local process
pool or a Dask cluster (:func:`dask_cluster`). A row holds the run id, every axis value,
the status, every scalar metric, the wall time and the error of a run that raised (status
``error``). Re-running on the same folder skips the chunks already written; a sweep whose
runs differ from the folder's (another SHA-256) is refused. A worker that dies loses its
chunk only, which is run again (at most :data:`RETRIES` times, then its runs are rows with
status ``error``).
"""

from __future__ import annotations

import logging
import math
import os
import time
from collections import Counter, deque
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, BrokenExecutor, Executor, Future, wait
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from reactionless.errors import ReactionlessError
from reactionless.experiments.parallel import executor, worker_count
from reactionless.scenario import OutputError
from reactionless.scenario.sweep import (
    ERROR,
    SUCCESS,
    SWEEP_RESOLVED_FILE,
    Sweep,
    read_recorded,
    run_chunk,
    run_row,
    write_atomically,
)

CHUNKS_DIR = "chunks"
RESULTS_FILE = "results.parquet"
RUNS_DIR = "runs"
KEEP_OPTIONS = ("trajectories",)
#: Times a chunk whose worker died is run again before its runs become error rows.
RETRIES = 2
#: Seconds of work a chunk aims at when its size is chosen from a first run.
CHUNK_SECONDS = 10.0
#: Chunks per worker at least (so that the work spreads when runs are few).
CHUNKS_PER_WORKER = 4
#: Dask settings of the workers of ``--scheduler local`` (a cluster at ``tcp://`` keeps its
#: own). A chunk is a CPU-bound Python loop that holds the GIL; Dask's defaults wake other
#: threads of the worker process that take it from the chunk: the statistical profiler
#: (a look at every thread's stack each 10 ms) and the event-loop health check (each
#: 20 ms). Measured on the 2-core machine, they cost the worker 5-9 ms of CPU per 45 ms
#: run beside the run itself; without them 1-3 ms. Neither changes a result.
LOCAL_DASK_CONFIG = {
    "distributed.worker.profile.enabled": False,  # no task profiles on the dashboard
    "distributed.admin.tick.interval": "1s",  # loop health checked each second (was 20 ms)
}


@dataclass
class SweepRun:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    out_dir : Path
        The sweep folder.
    runs : int
        Runs of the sweep (all of them, also those of chunks written before).
    chunks, chunks_skipped : int
        Chunks of the sweep, and those already there when it started.
    chunk_runs : int
        Runs per chunk.
    statuses : dict
        Status -> number of runs.
    where : str
        What ran the chunks (``2 local processes``, ``Dask at tcp://...``).
    wall_time_s : float
        Wall time of this call, s.
    """

    out_dir: Path
    runs: int
    chunks: int
    chunks_skipped: int
    chunk_runs: int
    statuses: dict = field(default_factory=dict)
    where: str = ""
    wall_time_s: float = 0.0

    @property
    def failures(self) -> int:
        """Runs that did not succeed (any status but ``captured`` / ``completed``)."""
        return sum(n for s, n in self.statuses.items() if s not in SUCCESS)

    @property
    def errors(self) -> int:
        """Runs that raised (status ``error``)."""
        return self.statuses.get(ERROR, 0)

    @property
    def results(self) -> Path:
        """``DIR/results.parquet``."""
        return self.out_dir / RESULTS_FILE


#: ``progress(done_runs, total_runs, failures, errors)``.
Progress = Callable[[int, int, int, int], None]


def run_sweep(sweep: Sweep, out_dir: str | Path, *, workers: int | None = None,
              scheduler: str | None = None, keep: tuple[str, ...] = (),
              progress: Progress | None = None) -> SweepRun:
    """Run every chunk of ``sweep`` not yet in ``out_dir``, then write ``results.parquet``.

    Parameters
    ----------
    sweep : Sweep
        The sweep; every scenario it generates is validated here first.
    out_dir : str or Path
        The sweep folder: created, or resumed if it holds the same sweep.
    workers : int, optional
        Local processes (None: every core; 1: in this process), or the workers of
        ``scheduler = "local"``.
    scheduler : str, optional
        None: a local process pool; ``"local"``: a Dask ``LocalCluster`` of ``workers``
        processes; ``tcp://HOST:PORT``: the Dask scheduler of a running cluster (its
        workers must import this package, and see ``out_dir`` with ``keep``).
    keep : tuple of str
        ``("trajectories",)``: also write each run's folder into ``DIR/runs/``.
    progress : callable, optional
        ``progress(done_runs, total_runs, failures, errors)`` after each chunk.

    Returns
    -------
    SweepRun

    Raises
    ------
    ReactionlessError
        On a scenario the schema refuses, a folder that holds something else or another
        sweep, a scheduler that cannot be reached; nothing is written then.
    """
    start = time.perf_counter()
    unknown = sorted(set(keep) - set(KEEP_OPTIONS))
    if unknown:
        raise ReactionlessError(f"--keep: unknown '{unknown[0]}' (known: "
                                f"{', '.join(KEEP_OPTIONS)})")
    sweep.validate()
    out = Path(os.path.abspath(out_dir))
    recorded = _check_folder(out, sweep)
    with _backend(workers, scheduler) as (pool, slots, where):
        chunk_runs = recorded or sweep.chunk_runs or _chunk_size(sweep, slots)
        _start_folder(out, sweep, chunk_runs, fresh=recorded is None)
        bounds = chunk_bounds(sweep.count, chunk_runs)
        done = _chunks_done(out, len(bounds))
        counts = Counter()
        for k in done:
            counts.update(_statuses(chunk_path(out, k, len(bounds))))
        pending = [k for k in range(len(bounds)) if k not in done]

        def finished(k: int, rows: list[dict]) -> None:
            write_table(rows, chunk_path(out, k, len(bounds)))
            counts.update(row["status"] for row in rows)
            _report(progress, counts, sweep.count)

        _report(progress, counts, sweep.count)
        keep_dir = str(out / RUNS_DIR) if "trajectories" in keep else None
        doc = sweep.resolved()
        tasks = {k: (doc, sweep.sha256, *bounds[k], keep_dir) for k in pending}
        _run_chunks(pool, slots, tasks, finished, restart=scheduler is None)
    merge_chunks(out, len(bounds))
    return SweepRun(out, sweep.count, len(bounds), len(done), chunk_runs, dict(counts), where,
                    time.perf_counter() - start)


# ---------------------------------------------------------------------- chunks
def chunk_bounds(count: int, chunk_runs: int) -> list[tuple[int, int]]:
    """``[(start, stop), ...]``: the run ids of each chunk, consecutive, ``chunk_runs`` each."""
    return [(s, min(s + chunk_runs, count)) for s in range(0, count, chunk_runs)]


def chunk_path(out: Path, k: int, chunks: int) -> Path:
    """``DIR/chunks/NNNNN.parquet`` (at least five digits)."""
    return out / CHUNKS_DIR / f"{k:0{max(5, len(str(chunks - 1)))}d}.parquet"


def write_table(rows: list[dict], path: Path) -> None:
    """Write ``rows`` as one Parquet file at ``path``, atomically (a renamed temporary)."""
    import pyarrow.parquet as pq

    _atomic_parquet(rows_table(rows), path, pq)


def rows_table(rows: list[dict]):
    """A :class:`pyarrow.Table` of ``rows`` (dicts; missing entries are nulls)."""
    import pyarrow as pa

    names = list(dict.fromkeys(k for row in rows for k in row))
    columns = {}
    for name in names:
        values = [row.get(name) for row in rows]
        try:
            columns[name] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):  # mixed kinds: keep them as text
            columns[name] = pa.array([None if v is None else str(v) for v in values])
    return pa.table(columns)


def merge_chunks(out: Path, chunks: int) -> Path:
    """Write ``DIR/results.parquet``: every chunk's rows, sorted by run id; return its path.

    Columns that some chunks lack are nulls there; a column that is integer in one chunk
    and floating-point in another becomes floating-point.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    tables = [pq.read_table(chunk_path(out, k, chunks)) for k in range(chunks)]
    table = pa.concat_tables(tables, promote_options="permissive")
    table = table.sort_by("run_id")
    path = out / RESULTS_FILE
    _atomic_parquet(table, path, pq)
    return path


# ---------------------------------------------------------------------- executors
class DaskExecutor(Executor):
    """A :class:`concurrent.futures.Executor` over a ``distributed.Client``.

    Tasks are not pure (each chunk runs once per submission); a task whose worker dies is
    rescheduled by Dask itself. Nothing is kept after a task ends (its result is handed to
    the returned future and released on the cluster).
    """

    def __init__(self, client) -> None:
        self.client = client

    def submit(self, fn, /, *args, **kwargs) -> Future:
        """Submit ``fn(*args, **kwargs)`` to the cluster; return a plain future of it."""
        future: Future = Future()
        task = self.client.submit(fn, *args, pure=False, **kwargs)

        def transmit(done) -> None:  # called in a thread of the client
            try:
                future.set_result(done.result())
            except BaseException as exc:  # handed to the caller, as a pool does
                future.set_exception(exc)

        task.add_done_callback(transmit)
        return future

    def threads(self) -> int:
        """Threads of the cluster's workers (at least 1)."""
        return max(1, sum(self.client.nthreads().values()))


@contextmanager
def dask_cluster(scheduler: str, workers: int | None = None) -> Iterator[DaskExecutor]:
    """Connect to a Dask scheduler (``tcp://HOST:PORT``) or start a ``LocalCluster``.

    ``scheduler = "local"`` starts ``workers`` worker processes (default: every core) of
    one thread each, with :data:`LOCAL_DASK_CONFIG`, closed on exit.

    Raises
    ------
    ReactionlessError
        If ``distributed`` is not installed or the scheduler cannot be reached (10 s).
    """
    try:
        import dask
        import distributed
    except ImportError:
        raise ReactionlessError("--scheduler: needs dask's distributed package "
                                "(pip install 'dask[distributed]')") from None
    cluster = None
    try:
        if scheduler == "local":
            with dask.config.set(LOCAL_DASK_CONFIG):  # the nannies hand it to their workers
                cluster = distributed.LocalCluster(
                    n_workers=worker_count(workers, 10**9), threads_per_worker=1,
                    processes=True,
                    silence_logs=logging.ERROR,  # no warnings from the nannies as it closes
                    dashboard_address=":0")  # a free port: never a clash with another
            client = distributed.Client(cluster)
        else:
            client = distributed.Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        if cluster is not None:
            cluster.close()
        text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ReactionlessError(f"--scheduler {scheduler}: cannot connect ({text})") from None
    try:
        yield DaskExecutor(client)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


@contextmanager
def _backend(workers: int | None, scheduler: str | None):
    """Yield ``(pool, slots, description)`` for a local pool or a Dask cluster."""
    if scheduler is None:
        n = worker_count(workers, 10**9)
        yield None, n, f"{n} local process{'es' if n > 1 else ''}"
        return
    if scheduler != "local" and workers is not None:
        raise ReactionlessError("--workers: not used with --scheduler ADDRESS (the "
                                "cluster's workers run the chunks)")
    with dask_cluster(scheduler, workers) as pool:
        n = pool.threads()
        where = (f"Dask LocalCluster of {n} processes" if scheduler == "local"
                 else f"Dask at {scheduler} ({n} threads)")
        yield pool, n, where


def _run_chunks(pool: Executor | None, slots: int, tasks: dict[int, tuple],
                finished: Callable[[int, list[dict]], None], *, restart: bool) -> None:
    """Run every chunk of ``tasks`` (chunk -> ``run_chunk`` arguments) on ``pool``.

    ``pool`` None: a local pool of ``slots`` processes (:func:`~reactionless.experiments.
    parallel.executor`), made again after a worker died (``restart``); the chunks it was
    running are queued again, at most :data:`RETRIES` times each, then written as error
    rows. At most ``slots`` chunks are out at a time (one more for a Dask cluster, so
    that no worker waits for the next), each handed to ``finished`` as it ends.
    """
    queue = deque(sorted(tasks))
    deaths: Counter = Counter()
    while queue:
        own = pool is None
        current = executor(slots) if own else pool
        window = slots if own else slots + 1
        running: dict[Future, int] = {}
        broken = False
        try:
            while queue or running:
                while queue and len(running) < window and not broken:
                    k = queue.popleft()
                    running[_submit(current, tasks[k])] = k
                if not running:
                    break
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                for future in done:
                    k = running.pop(future)
                    rows = _outcome(future, k, tasks[k], deaths)
                    if rows is None:  # its worker died: run it again on a fresh pool
                        broken = broken or restart
                        queue.appendleft(k)
                    else:
                        finished(k, rows)
                if broken and not running:
                    break
        finally:
            if own:
                current.shutdown(wait=True, cancel_futures=True)


def _submit(pool: Executor, args: tuple) -> Future:
    try:
        return pool.submit(run_chunk, *args)
    except BrokenExecutor as exc:
        future: Future = Future()
        future.set_exception(exc)
        return future


def _outcome(future: Future, k: int, args: tuple, deaths: Counter) -> list[dict] | None:
    """The rows of a finished chunk; None to run it again after its worker died."""
    try:
        return future.result()
    except Exception as exc:
        if not _worker_died(exc):
            text = str(exc).splitlines()[0] if str(exc) else ""
            raise ReactionlessError(f"chunk {k}: {type(exc).__name__}: {text}") from exc
        deaths[k] += 1
        if deaths[k] <= RETRIES:
            return None
        _, _, start, stop, _ = args
        message = f"worker died running this run's chunk {deaths[k]} times ({exc})"
        return [{"run_id": i, "status": ERROR, "message": message, "error": message}
                for i in range(start, stop)]


def _worker_died(exc: BaseException) -> bool:
    """Whether ``exc`` says the process running a task died (pool broken, Dask KilledWorker)."""
    return isinstance(exc, BrokenExecutor) or type(exc).__name__ == "KilledWorker"


# ---------------------------------------------------------------------- the folder
def _check_folder(out: Path, sweep: Sweep) -> int | None:
    """Check that ``out`` may receive ``sweep``; return the recorded chunk size if resumed.

    Raises
    ------
    OutputError
        If ``out`` is a file, or a non-empty folder without ``sweep.resolved.toml``, or
        holds another sweep (another SHA-256 or chunk size).
    """
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out}: exists and is not a directory")
    if not out.is_dir() or not any(out.iterdir()):
        return None
    resolved = out / SWEEP_RESOLVED_FILE
    if not resolved.is_file():
        raise OutputError(f"{out}: exists and is not a sweep folder (no {SWEEP_RESOLVED_FILE});"
                          " choose another --out or remove it")
    recorded = read_recorded(out, OutputError)
    if recorded.get("sha256") != sweep.sha256:
        raise OutputError(
            f"{out}: holds another sweep (sha256 {str(recorded.get('sha256'))[:12]}, this "
            f"one {sweep.sha256[:12]}); choose another --out, or remove it to start again")
    size = recorded.get("chunk_runs")
    if not isinstance(size, int) or size < 1:
        raise OutputError(f"{resolved}: chunk_runs: missing or not a positive integer")
    if sweep.chunk_runs is not None and sweep.chunk_runs != size:
        raise OutputError(f"{out}: its chunks have {size} runs each, the sweep asks for "
                          f"chunk_runs = {sweep.chunk_runs}; choose another --out")
    return size


def _start_folder(out: Path, sweep: Sweep, chunk_runs: int, *, fresh: bool) -> None:
    """Create ``DIR/chunks/`` and, for a new folder, ``sweep.resolved.toml`` (atomically).

    Temporaries that a killed run left in ``chunks/`` are removed.
    """
    (out / CHUNKS_DIR).mkdir(parents=True, exist_ok=True)
    if fresh:
        write_atomically(out / SWEEP_RESOLVED_FILE, sweep.to_toml(chunk_runs=chunk_runs))
    for stale in (out / CHUNKS_DIR).glob(".*.tmp-*"):
        stale.unlink(missing_ok=True)


def _chunks_done(out: Path, chunks: int) -> set[int]:
    """Chunks whose Parquet file is there and readable."""
    import pyarrow.parquet as pq

    done = set()
    for k in range(chunks):
        path = chunk_path(out, k, chunks)
        if path.is_file():
            try:
                pq.read_metadata(path)
            except Exception:  # unreadable (a disk error): run the chunk again
                continue
            done.add(k)
    return done


def _statuses(path: Path) -> list[str]:
    import pyarrow.parquet as pq

    return [str(s) for s in pq.read_table(path, columns=["status"]).column("status").to_pylist()]


def _chunk_size(sweep: Sweep, slots: int) -> int:
    """Runs per chunk, from timing run 0 here.

    About :data:`CHUNK_SECONDS` of work, and at least :data:`CHUNKS_PER_WORKER` chunks per
    worker.
    """
    begin = time.perf_counter()
    run_row(sweep, 0)
    seconds = max(time.perf_counter() - begin, 1e-3)
    by_time = max(1, round(CHUNK_SECONDS / seconds))
    spread = max(1, math.ceil(sweep.count / (CHUNKS_PER_WORKER * slots)))
    return min(by_time, spread)


# ---------------------------------------------------------------------- helpers
def _report(progress: Progress | None, counts: Counter, total: int) -> None:
    if progress is not None:
        done = sum(counts.values())
        failures = sum(n for s, n in counts.items() if s not in SUCCESS)
        progress(done, total, failures, counts.get(ERROR, 0))


def _atomic_parquet(table, path: Path, pq) -> None:
    import pyarrow as pa

    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    write_atomically(path, sink.getvalue().to_pybytes())
