"""The paper's runs and figures on a process pool (``experiments.parallel``).

* the task queue hands out the runs first (in the order given), then the figures, the
  costliest first (the comparison, then two-panel figures), ties in the order queued;
* one scheduler for any number of workers: a pool of one is this process (its tasks run
  when submitted, need not pickle, and raise where their result is read);
* with two workers a short variant of the experiment writes the same run folders, the
  same figure files (the same pixels) and the same summary as in one process, and the
  progress and log hooks work for both.
"""

import dataclasses
import json
import os

import numpy as np
import pytest
from PIL import Image

from reactionless.experiments import PAPER_SETUPS, run_paper
from reactionless.experiments.parallel import (
    InlineExecutor,
    TaskQueue,
    drain,
    executor,
    figure_cost,
    process_pool,
)
from reactionless.plots import COMPARISON_FILENAME, PAPER_FIGURES


def test_queue_gives_runs_first_then_the_costliest_figures():
    queue = TaskQueue()
    queue.add("fig04", rank=1, cost=1.0)
    queue.add("hdc", rank=0, cost=0.0)
    queue.add("comparison", rank=1, cost=5.0)
    queue.add("fig05", rank=1, cost=1.0)
    queue.add("gjm", rank=0, cost=0.0)
    queue.add("fig03", rank=1, cost=2.0)
    assert len(queue) == 6
    assert [queue.pop() for _ in range(6)] == ["hdc", "gjm", "comparison", "fig03", "fig04",
                                               "fig05"]
    assert len(queue) == 0


def test_figure_costs_rank_the_comparison_then_the_joints_figures():
    names = {spec.kind: spec.filename for spec in PAPER_FIGURES}
    assert figure_cost(COMPARISON_FILENAME) > figure_cost(names["joints"])
    assert figure_cost(names["joints"]) > figure_cost(names["torques"])
    assert figure_cost(names["torques"]) == figure_cost(names["singularity_index"]) == 1.0


def test_a_pool_of_one_is_this_process():
    pool = executor(1)
    assert isinstance(pool, InlineExecutor)
    seen = []
    with pool:
        future = pool.submit(lambda x: (seen.append(x), os.getpid())[1], 3)  # no pickling
        assert future.done() and seen == [3] and future.result() == os.getpid()
        failed = pool.submit(lambda: 1 / 0)
        with pytest.raises(ZeroDivisionError):
            failed.result()


def test_drain_runs_the_queue_and_what_finished_tasks_add():
    queue, order = TaskQueue(), []
    queue.add(("a", lambda: "a"), rank=0, cost=0.0)
    queue.add(("b", lambda: "b"), rank=0, cost=0.0)

    def finished(label, future):
        order.append(future.result())
        if label == "a":
            queue.add(("c", lambda: "c"), rank=1, cost=0.0)

    with executor(1) as pool:
        drain(pool, 1, queue, finished)
    assert order == ["a", "b", "c"] and len(queue) == 0


def _die():
    os._exit(1)


def test_a_dead_worker_fails_its_task_and_those_not_yet_handed_out():
    queue, errors = TaskQueue(), []
    queue.add(("dies", _die), rank=0, cost=0.0)
    queue.add(("after", os.getpid), rank=0, cost=0.0)
    with process_pool(1) as pool:
        drain(pool, 1, queue, lambda label, future: errors.append(
            (label, type(future.exception()).__name__)))
    assert errors == [("dies", "BrokenProcessPool"), ("after", "BrokenProcessPool")]


class Hooks:
    """Progress and log calls, recorded."""

    def __init__(self):
        self.progress, self.log = [], []

    def on_progress(self, fraction, message):
        self.progress.append((fraction, message))


@pytest.fixture(scope="module")
def short_papers(tmp_path_factory):
    """A short variant of the paper robot's experiment, in one process and on two."""
    short = dataclasses.replace(  # (what is compared does not need the runs to get far)
        PAPER_SETUPS["paper-planar3"], window=1.0, task_space_T=2.0, hybrid=(1.0, 1.0),
        output_dt=0.1,
        parameters={"gjm_duration": 2.0, "hdc_max_time": 2.0, "settle_time": 0.5},
    )
    root = tmp_path_factory.mktemp("papers")
    hooks = Hooks(), Hooks()
    runs = tuple(
        run_paper(root / name, setup=short, workers=workers, progress=h.on_progress,
                  log=h.log.append)
        for name, workers, h in zip(("one", "two"), (1, 2), hooks, strict=True)
    )
    return runs, hooks


def test_two_workers_write_what_one_process_writes(short_papers):
    (one, two), _ = short_papers
    keys = ["hdc", "task_space", "hybrid", "gjm"]
    assert list(two.results) == list(one.results) == keys + [f"{k}-ct" for k in keys]
    metrics = json.loads((one.out_dir / "metrics.json").read_text())
    for key in keys:  # the paper's runs with its PD (14), then with the default law
        assert metrics[key]["controller"] == "pd"
        assert metrics[f"{key}-ct"]["controller"] == "computed-torque"
    assert "| controller | pd | pd | pd | pd | computed-torque |" in (
        one.out_dir / "summary.md").read_text()
    names = [p.name for p in one.figures]
    assert [p.name for p in two.figures] == names
    assert names == [spec.filename for spec in PAPER_FIGURES] + [COMPARISON_FILENAME]
    for name in names:
        a = np.asarray(Image.open(one.out_dir / name))
        b = np.asarray(Image.open(two.out_dir / name))
        np.testing.assert_array_equal(a, b, err_msg=name)
    for key in one.results:
        assert ((one.out_dir / key / "trajectory.csv").read_bytes()
                == (two.out_dir / key / "trajectory.csv").read_bytes())

    def table(run):  # the summary without its wall times
        lines = (run.out_dir / "summary.md").read_text().splitlines()
        return [ln for ln in lines if "wall time" not in ln.lower()]

    assert table(one) == table(two)


def test_progress_and_log_for_one_worker_and_two(short_papers):
    _, (one, two) = short_papers
    for hooks in (one, two):
        fractions = [f for f, _ in hooks.progress]
        assert fractions == sorted(fractions) and fractions[-1] == 1.0
        messages = [m for _, m in hooks.progress]
        for key in ("hdc", "task_space", "hybrid", "gjm"):
            assert any(m.startswith(f"{key}: ") for m in messages), key
        assert "figures" in messages
    # in this process every run also reports as it goes, and logs its decisions
    assert len(one.progress) > len(two.progress)
    assert one.log[0] == "--- hybrid-ct (hybrid)"  # the longest first
    assert {"--- task_space (task-space)", "--- hybrid (hybrid)", "--- gjm (gjm)"} <= set(
        one.log)
    assert len(one.log) > 4
