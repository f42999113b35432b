"""Independent runs spread over the machine's cores (process pools).

Runs share nothing (each builds its own Pinocchio data), so a pool of processes gives a
near-linear speed-up on a multi-core machine. On Linux the pool forks, so its workers start
in milliseconds with every module already imported; elsewhere they spawn.

Tasks are module-level functions (pickled by name); a pool of one worker is this process
(:class:`InlineExecutor`), where the same scheduler runs them one after the other.
"""

from __future__ import annotations

import heapq
import multiprocessing
import os
import pickle
from collections.abc import Callable
from concurrent.futures import (
    FIRST_COMPLETED,
    BrokenExecutor,
    Executor,
    Future,
    ProcessPoolExecutor,
    wait,
)
from functools import partial
from pathlib import Path

from reactionless.scenario import Scenario, write_run
from reactionless.simulation import SimulationResult


def worker_count(workers: int | None, tasks: int) -> int:
    """Processes to use: ``workers`` (None: every core), never more than ``tasks``.

    Raises
    ------
    ValueError
        If ``workers`` is given and below 1.
    """
    if workers is not None and workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    available = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    cores = workers or available or os.cpu_count() or 1
    return max(1, min(cores, tasks))


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` processes (forked where the platform allows it)."""
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("fork" if "fork" in methods else None)
    return ProcessPoolExecutor(max_workers=workers, mp_context=context)


class InlineExecutor(Executor):
    """A pool of one worker that is this process: a task runs when it is submitted.

    Its futures are done when :meth:`submit` returns (holding the result or the exception),
    so a scheduler written for a process pool needs no branch of its own.
    """

    def submit(self, fn, /, *args, **kwargs) -> Future:
        """Run ``fn(*args, **kwargs)`` now; return its finished future."""
        future: Future = Future()
        try:
            value = fn(*args, **kwargs)
        except Exception as exc:  # handed to the caller by future.result(), as a pool does
            future.set_exception(exc)
        else:
            future.set_result(value)
        return future


def executor(workers: int) -> Executor:
    """A pool of ``workers`` processes (:func:`process_pool`); for one, this process.

    With ``workers == 1`` the pool is an :class:`InlineExecutor`: no process is started,
    and the tasks' arguments need not pickle.
    """
    return InlineExecutor() if workers <= 1 else process_pool(workers)


def picklable(obj) -> bool:
    """Whether ``obj`` can be sent to a worker process."""
    try:
        pickle.dumps(obj)
    except Exception:  # lambdas, closures, open handles: anything pickle refuses
        return False
    return True


def run_and_write(scenario: Scenario, out_dir: str | Path, log: Callable[[str], None] | None = None,
                  *, progress: Callable[[float, str], None] | None = None,
                  label: str | None = None) -> SimulationResult:
    """Run ``scenario`` and write its outputs into ``out_dir`` (as ``reactionless run``).

    ``log`` and ``progress`` are the run's hooks (:meth:`Scenario.run`); with ``log`` and a
    ``label`` the run's log starts with the line ``--- label (kind)``.
    """
    if log is not None and label is not None:
        log(f"--- {label} ({scenario.kind})")
    result = scenario.run(progress=progress, log=log)
    write_run(result, scenario, out_dir)
    return result


#: Relative drawing cost of a paper figure by plot kind (measured: a one-panel figure
#: about 0.1 s of CPU, the two-panel joints figure twice that, the seven-panel comparison
#: five times); kinds not listed count 1.
FIGURE_COSTS = {"joints": 2.0, "path": 1.2}
COMPARISON_COST = 5.0


def figure_cost(name: str) -> float:
    """Relative cost of drawing the paper figure ``name`` (a file name), for scheduling."""
    from reactionless.plots import COMPARISON_FILENAME, PAPER_FIGURES

    if name == COMPARISON_FILENAME:
        return COMPARISON_COST
    kinds = {spec.filename: spec.kind for spec in PAPER_FIGURES}
    return FIGURE_COSTS.get(kinds.get(name, ""), 1.0)


class TaskQueue:
    """Tasks waiting for a worker, taken most urgent first.

    Urgency is ``(rank, cost)``: a lower rank first (runs before figures, so that every
    run starts as early as possible and unlocks its figures), then the higher cost (the
    longest tasks first, so that the short ones fill the gaps at the end); ties in the
    order added.
    """

    def __init__(self) -> None:
        self._items: list[tuple[int, float, int, object]] = []
        self._count = 0

    def __len__(self) -> int:
        return len(self._items)

    def add(self, task, *, rank: int, cost: float) -> None:
        """Queue ``task`` (anything: handed back by :meth:`pop`)."""
        heapq.heappush(self._items, (rank, -cost, self._count, task))
        self._count += 1

    def pop(self):
        """Remove and return the most urgent task."""
        return heapq.heappop(self._items)[-1]


def drain(pool: Executor, workers: int, queue: TaskQueue,
          finished: Callable[[object, Future], None]) -> None:
    """Run the tasks of ``queue`` on ``pool`` until the queue is empty and none is running.

    A queued task is ``(label, call)``, ``call`` a :func:`functools.partial` of a
    module-level function. The pool gets one task per free worker, so that the next task is
    chosen when a worker frees up; ``finished(label, future)`` is called for every task
    that ends, and may queue more. Once a worker has died, the tasks not yet handed out fail
    as well (their futures hold the pool's :class:`~concurrent.futures.BrokenExecutor`).
    """
    running: dict[Future, object] = {}
    while queue or running:
        while queue and len(running) < workers:
            label, call = queue.pop()
            running[_submit(pool, call)] = label
        done, _ = wait(running, return_when=FIRST_COMPLETED)
        for future in done:
            finished(running.pop(future), future)


def _submit(pool: Executor, call) -> Future:
    """``pool.submit(call)``; a pool broken by a dead worker fails the task's future."""
    try:
        return pool.submit(call)
    except BrokenExecutor as exc:
        future: Future = Future()
        future.set_exception(exc)
        return future


def run_scenarios_with_figures(
    scenarios: dict[str, Scenario], out_dir: Path, *, workers: int, target=None,
    figures: bool = True, progress: Callable[[float, str], None] | None = None,
    weights: dict[str, float] | None = None, log: Callable[[str], None] | None = None,
) -> tuple[dict[str, SimulationResult], list[Path]]:
    """Run ``scenarios`` (written to ``out_dir / key``) and draw the paper figures.

    The tasks go to :func:`executor`'s pool through :func:`drain`: the runs first, in the
    order given (longest first is best), then the figures, the costliest first
    (:class:`TaskQueue`). A run's figures are queued as soon as it ends, the comparison
    figure once every run has ended.

    ``progress(fraction, message)`` is called after each run (its weight in ``weights``
    added) and, in this process, during each run as well (:func:`_queue_runs`).

    Returns
    -------
    (results, written)
        The results keyed like ``scenarios``, and the figure files in the order
        ``paper_figures`` writes them.
    """
    # matplotlib only where figures are drawn: a sweep's or a campaign's workers never
    # pay its import (about 1 s of a worker's start)
    from reactionless.plots import COMPARISON_FILENAME, PAPER_FIGURES, paper_figures

    weights = weights or {}
    order = [spec.filename for spec in PAPER_FIGURES] + [COMPARISON_FILENAME]
    results: dict[str, SimulationResult] = {}
    written: list[Path] = []
    queue = TaskQueue()

    def report(fraction: float, message: str) -> None:
        if progress is not None:
            progress(min(fraction, 0.99), message)

    def queue_figures(runs: dict[str, SimulationResult], names: list[str]) -> None:
        for name in names:
            call = partial(paper_figures, runs, out_dir, target=target, only={name})
            queue.add((("figure", name), call), rank=1, cost=figure_cost(name))

    def finished(label: tuple[str, str], future: Future) -> None:
        what, key = label
        if what == "figure":
            written.extend(future.result())
            return
        results[key] = future.result()
        report(sum(weights.get(k, 0.0) for k in results), f"{key}: {results[key].status}")
        if figures:
            queue_figures({key: results[key]},
                          [spec.filename for spec in PAPER_FIGURES if spec.key == key])
            if len(results) == len(scenarios):
                report(0.95, "figures")
                queue_figures({k: results[k] for k in scenarios}, [COMPARISON_FILENAME])

    with executor(workers) as pool:
        _queue_runs(queue, scenarios, out_dir, weights, pool=pool, progress=report, log=log)
        drain(pool, workers, queue, finished)
    results = {key: results[key] for key in scenarios}
    written.sort(key=lambda path: order.index(path.name))
    return results, written


def _queue_runs(queue: TaskQueue, scenarios: dict[str, Scenario], out_dir: Path,
                weights: dict[str, float], *, pool: Executor, progress, log) -> None:
    """Queue one :func:`run_and_write` task per scenario, in order, with the hooks it gets.

    In this process a run reports its progress within its share of ``weights`` (after the
    runs queued before it); a worker process gets no progress hook, and ``log`` only if it
    pickles.
    """
    inline = isinstance(pool, InlineExecutor)
    run_log = log if inline or (log is not None and picklable(log)) else None
    offset = 0.0
    for key, scenario in scenarios.items():
        weight = weights.get(key, 0.0)
        run_progress = _share(progress, offset, weight, key) if inline else None
        call = partial(run_and_write, scenario, out_dir / key, run_log,
                       progress=run_progress, label=key)
        queue.add((("run", key), call), rank=0, cost=0.0)
        offset += weight


def _share(progress: Callable[[float, str], None], offset: float, weight: float, key: str):
    """``progress`` of one run: its fractions mapped onto ``[offset, offset + weight]``."""

    def run_progress(fraction: float, message: str) -> None:
        progress(offset + weight * fraction, f"{key}: {message}")

    return run_progress
