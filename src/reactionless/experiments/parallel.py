"""Independent runs spread over the machine's cores (process pools).

Runs share nothing (each builds its own Pinocchio data), so a pool of processes gives a
near-linear speed-up on a multi-core machine. On Linux the pool forks, so its workers start
in milliseconds with every module already imported; elsewhere they spawn.

Tasks are module-level functions (they are pickled by name); their arguments and results
(scenarios, :class:`~reactionless.simulation.SimulationResult`) pickle with their model.
"""

from __future__ import annotations

import heapq
import multiprocessing
import os
import pickle
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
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


def picklable(obj) -> bool:
    """Whether ``obj`` can be sent to a worker process."""
    try:
        pickle.dumps(obj)
    except Exception:  # lambdas, closures, open handles: anything pickle refuses
        return False
    return True


def run_and_write(scenario: Scenario, out_dir: str | Path, log=None) -> SimulationResult:
    """Run ``scenario`` and write its outputs into ``out_dir`` (as ``reactionless run``)."""
    result = scenario.run(log=log)
    write_run(result, scenario, out_dir)
    return result


def render_paper_figures(results: dict, out_dir: str | Path, target,
                         names: list[str]) -> list[Path]:
    """The paper figures ``names`` (file names), drawn by ``paper_figures``."""
    from reactionless.plots import paper_figures

    return paper_figures(results, out_dir, target=target, only=set(names))


def figure_names(key: str) -> list[str]:
    """File names of the paper figures drawn from the result ``key`` alone."""
    from reactionless.plots.paper import PAPER_FIGURES

    return [spec.filename for spec in PAPER_FIGURES if spec.key == key]


#: Relative drawing cost of a paper figure by plot kind (measured: a one-panel figure
#: about 0.1 s of CPU, the two-panel joints figure twice that, the seven-panel comparison
#: five times); kinds not listed count 1.
FIGURE_COSTS = {"joints": 2.0, "path": 1.2}
COMPARISON_COST = 5.0


def figure_cost(name: str) -> float:
    """Relative cost of drawing the paper figure ``name`` (a file name), for scheduling."""
    from reactionless.plots.paper import COMPARISON_FILENAME, PAPER_FIGURES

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


def run_scenarios_with_figures(
    scenarios: dict[str, Scenario],
    out_dir: Path,
    *,
    workers: int,
    target=None,
    figures: bool = True,
    progress=None,
    weights: dict[str, float] | None = None,
    log=None,
) -> tuple[dict[str, SimulationResult], list[Path]]:
    """Run ``scenarios`` (written to ``out_dir / key``) and draw the paper figures, in a pool.

    The pool gets one task per free worker, never more, so that the next task is chosen
    when a worker frees up (:class:`TaskQueue`): the runs first, in the order given
    (longest first is best), then the figures, the costliest first. A run's figures are
    queued as soon as it ends, the comparison figure once every run has ended. With
    ``workers == 1`` everything happens in this process, in order.

    Returns
    -------
    (results, written)
        The results keyed like ``scenarios``, and the figure files in the order
        ``paper_figures`` writes them.
    """
    from reactionless.plots.paper import COMPARISON_FILENAME, PAPER_FIGURES

    weights = weights or {}
    order = [spec.filename for spec in PAPER_FIGURES] + [COMPARISON_FILENAME]
    results: dict[str, SimulationResult] = {}
    written: list[Path] = []

    def report(fraction, message):
        if progress is not None:
            progress(min(fraction, 0.99), message)

    if workers <= 1:
        done = 0.0
        for key, scenario in scenarios.items():
            if log is not None:
                log(f"--- {key} ({scenario.kind})")
            results[key] = run_and_write(scenario, out_dir / key, log)
            done += weights.get(key, 0.0)
            report(done, f"{key}: {results[key].status}")
        if figures:
            report(0.95, "figures")
            written = render_paper_figures(results, out_dir, target, order)
        return results, written
    worker_log = log if log is not None and picklable(log) else None
    queue = TaskQueue()
    for key, scenario in scenarios.items():
        queue.add(("run", key, (run_and_write, scenario, out_dir / key, worker_log)),
                  rank=0, cost=0.0)

    def queue_figures(runs: dict[str, SimulationResult], names: list[str]) -> None:
        for name in names:
            queue.add(("figure", name, (render_paper_figures, runs, out_dir, target, [name])),
                      rank=1, cost=figure_cost(name))

    with process_pool(workers) as pool:
        running: dict = {}
        done = 0.0
        while queue or running:
            while queue and len(running) < workers:
                what, key, (fn, *args) = queue.pop()
                running[pool.submit(fn, *args)] = (what, key)
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in finished:
                what, key = running.pop(future)
                if what == "figure":
                    written += future.result()
                    continue
                results[key] = future.result()
                done += weights.get(key, 0.0)
                report(done, f"{key}: {results[key].status}")
                if figures:
                    queue_figures({key: results[key]}, figure_names(key))
                    if len(results) == len(scenarios):
                        report(0.95, "figures")
                        queue_figures({k: results[k] for k in scenarios}, [COMPARISON_FILENAME])
    results = {key: results[key] for key in scenarios}
    written.sort(key=lambda path: order.index(path.name))
    return results, written
