"""The paper's runs and figures on a process pool (``experiments.parallel``).

* the task queue hands out the runs first (in the order given), then the figures, the
  costliest first (the comparison, then two-panel figures), ties in the order queued;
* with two workers a short variant of the experiment writes the same run folders, the
  same figure files (the same pixels) and the same summary as in one process.
"""

import dataclasses

import numpy as np
import pytest
from PIL import Image

from reactionless.experiments import PAPER_SETUPS, run_paper
from reactionless.experiments.parallel import TaskQueue, figure_cost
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


@pytest.fixture(scope="module")
def short_papers(tmp_path_factory):
    """A short variant of the paper robot's experiment, in one process and on two."""
    short = dataclasses.replace(
        PAPER_SETUPS["paper-planar3"], window=2.5, task_space_T=6.0, hybrid=(3.0, 3.0),
        output_dt=0.1,
        parameters={"gjm_duration": 6.0, "hdc_max_time": 5.0, "settle_time": 1.0},
    )
    root = tmp_path_factory.mktemp("papers")
    return (run_paper(root / "one", setup=short, workers=1),
            run_paper(root / "two", setup=short, workers=2))


def test_two_workers_write_what_one_process_writes(short_papers):
    one, two = short_papers
    assert list(two.results) == list(one.results) == ["hdc", "task_space", "hybrid", "gjm"]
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
