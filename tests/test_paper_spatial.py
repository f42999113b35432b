"""``reactionless paper --model satellite-7dof``: the paper's comparison on the 7-DOF arm.

* the per-model settings: the documented start/target pair (README, "Spatial arms"), its
  stage durations, primitive speed, threshold and sampling, the model's per-joint gains;
* a fast variant of the experiment (window 2.5 s, samples every 0.1 s, shorter task-space
  and GJM plans) runs end to end through ``main(["paper", "--model", ...])``: four runs,
  the figures, metrics.json with the claims, summary.md naming the model and the pair, and
  the hybrid turns the base at least 100 times less than GJM on the documented pair.
"""

import dataclasses
import json

import numpy as np
import pytest

from reactionless.cli import main
from reactionless.experiments import PAPER_SETUPS, paper_scenarios
from reactionless.model import default_gains
from reactionless.plots import COMPARISON_FILENAME, PAPER_FIGURES

PAIR_Q0 = [0.3, 0.7, -0.4, 1.3, 0.5, 0.8, 0.2]  # rad
PAIR_TARGET = [1.194, 0.163, -1.328]  # m


def test_the_seven_dof_experiment_uses_the_documented_pair():
    scenarios = paper_scenarios("satellite-7dof")
    assert list(scenarios) == ["hdc", "task_space", "hybrid", "gjm"]
    kp, kd = default_gains("satellite-7dof")
    for s in scenarios.values():
        r = s.resolved()
        assert r["model"] == {"builtin": "satellite-7dof"}
        assert r["initial"]["q"] == PAIR_Q0
        assert r["strategy"]["target"] == PAIR_TARGET
        assert r["strategy"]["capture_tolerance"] == 0.01
        assert r["control"] == {"kp": kp, "kd": kd, "tracking": "pd"}  # the paper's (14)
        assert r["simulation"]["output_dt"] == 0.05
    hybrid = scenarios["hybrid"].resolved()["strategy"]
    assert (hybrid["hdc_duration"], hybrid["task_space_duration"]) == (15.0, 10.0)
    assert (hybrid["primitive_speed"], hybrid["singularity_threshold"]) == (0.2, 10.0)
    assert hybrid["preselect"] == 6
    assert scenarios["gjm"].resolved()["strategy"]["duration"] == 25.0  # the hybrid's total
    # the paper robot keeps the paper's settings
    planar = paper_scenarios()["hybrid"].resolved()
    assert planar["initial"]["q"] == [-1.3, 2.9, 2.6]
    assert planar["control"] == {"kp": 49.0, "kd": 14.0, "tracking": "pd"}
    assert planar["simulation"]["output_dt"] == 0.01


@pytest.fixture(scope="module")
def fast_paper(tmp_path_factory):
    """``reactionless paper --model satellite-7dof`` with a fast variant of its settings."""
    base = PAPER_SETUPS["satellite-7dof"]
    fast = dataclasses.replace(
        base, window=2.5, output_dt=0.1, task_space_T=10.0,
        parameters={**base.parameters, "gjm_duration": 10.0, "hdc_max_time": 10.0,
                    "settle_time": 2.0},
    )
    out = tmp_path_factory.mktemp("paper7") / "out"
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(PAPER_SETUPS, "satellite-7dof", fast)
        code = main(["paper", "--model", "satellite-7dof", "--out", str(out), "--quiet"])
    return code, out


def test_fast_variant_runs_end_to_end(fast_paper):
    code, out = fast_paper
    assert code == 0
    for key in ("hdc", "task_space", "hybrid", "gjm"):
        assert (out / key / "trajectory.csv").is_file()
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs == sorted([f.filename for f in PAPER_FIGURES] + [COMPARISON_FILENAME])
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["settings"]["model"] == "satellite-7dof"
    assert doc["settings"]["start_q_rad"] == PAIR_Q0
    assert doc["settings"]["target_m"] == PAIR_TARGET
    assert doc["settings"]["kp"] == default_gains("satellite-7dof")[0]
    hybrid = json.loads((out / "hybrid" / "metrics.json").read_text())
    assert hybrid["settings"]["control"]["kd"] == default_gains("satellite-7dof")[1]
    assert set(doc["claims"]) == {"1_hdc", "2_task_space", "3_hybrid", "4_gjm"}
    # the texts are the paper's (as for the paper robot)
    assert doc["claims"]["2_task_space"]["text"].startswith("Task-space control from the same")
    summary = (out / "summary.md").read_text()
    assert "on `satellite-7dof`" in summary.splitlines()[0]
    assert f"q0 = {PAIR_Q0} rad" in summary and f"target {PAIR_TARGET} m" in summary
    assert "primitive_speed = 0.2" in summary and "window 2.5 s" in summary


def test_hybrid_turns_the_base_100x_less_than_gjm_on_the_pair(fast_paper):
    _, out = fast_paper
    doc = json.loads((out / "metrics.json").read_text())
    hy, gjm = doc["hybrid"], doc["gjm"]
    assert hy["captured"] and gjm["captured"]
    assert hy["min_singularity_index"] >= 10.0
    check = doc["claims"]["4_gjm"]["checks"][1]
    assert check["holds"]
    assert check["numbers"]["ratio"] == pytest.approx(
        gjm["base_attitude_change_rad"] / hy["base_attitude_change_rad"])
    assert check["numbers"]["ratio"] >= 100.0
    assert np.isfinite(doc["wall_time_s"])


def test_unknown_model_is_one_line_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["paper", "--model", "paper-planar9", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "--model: no paper experiment for 'paper-planar9'" in err
    assert "paper-planar3, satellite-7dof" in err
    assert not out.exists()
