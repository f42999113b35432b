"""Well-formed but absurd scenarios: one line before anything runs, never a hang or a warning.

Each bound is that of :mod:`reactionless.scenario.budget` (or the schema's start-state
magnitude); a scenario just inside a bound still loads.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import tomli_w

import reactionless
from reactionless.cli import main
from reactionless.errors import ScenarioError
from reactionless.scenario import Scenario
from reactionless.scenario.budget import MAX_SAMPLES, MAX_STEPS, pd_loop_fastest_mode


def _scenario(**sections) -> dict:
    data = {
        "model": {"builtin": "paper-planar3"},
        "initial": {"q": [0.3803, -0.6198, 1.2867]},
        "strategy": {"kind": "joint-trajectory", "q_final": [-1.5708, -1.5708, -1.5708],
                     "duration": 2.0, "tracking": "pd"},
        "simulation": {"duration": 1.0, "output_dt": 0.05},
    }
    for name, table in sections.items():
        data[name] = {**data.get(name, {}), **table}
    return data


def _error(data: dict) -> str:
    with pytest.raises(ScenarioError) as err:
        Scenario.from_dict(data)
    message = str(err.value)
    assert "\n" not in message
    return message


@pytest.mark.parametrize("sections, expected", [
    ({"simulation": {"output_dt": 1e-7}}, "1e+07 samples, past the limit"),
    ({"simulation": {"duration": 1e300}}, "samples, past the limit"),
    ({"simulation": {"integrator": "rk4", "step": 1e-9}}, "simulation.step: 1 s in steps of"),
    ({"simulation": {"max_step": 1e-9}}, "simulation.max_step"),
    ({"control": {"tracking": "pd", "kp": 1e12}}, "control.kp, control.kd: the PD loop with "
                                                   "kp = 1e+12, kd = 14 has a mode at"),
    ({"initial": {"qd": [1e5, 0.0, 0.0]}}, "initial.qd, base_angular_velocity: a start rate"),
    ({"initial": {"q": [1e300, 0.0, 0.0]}}, "initial.q[0]: input should be less than or equal"),
    ({"simulation": {"rtol": 1e-300}}, "simulation.rtol: input should be greater than or equal"),
])
def test_absurd_scenario_is_one_line_before_running(sections, expected):
    assert expected in _error(_scenario(**sections))


def test_the_bounds_are_bounds_not_a_ban():
    inside = 0.5 * MAX_SAMPLES
    Scenario.from_dict(_scenario(simulation={"output_dt": 1.0 / inside}))
    Scenario.from_dict(_scenario(control={"kp": 1e4}))  # stiff, but within the budget


def test_the_stiffness_estimate_is_the_pd_loops_fastest_mode():
    # one joint of inertia I under kp, kd: s^2 I + s kd + kp = 0, |s| = sqrt(kp / I)
    # when underdamped; the free-floating arm is not one joint, but the mode grows so
    from reactionless.model import builtin_model
    model = builtin_model("paper-planar3")
    state = model.state([0.3803, -0.6198, 1.2867])
    slow, fast = (pd_loop_fastest_mode(model, state, kp, 1.0) for kp in (1e4, 1e8))
    assert fast / slow == pytest.approx(100.0, rel=1e-3)  # sqrt(1e8 / 1e4)
    assert fast * 1.0 < MAX_STEPS < pd_loop_fastest_mode(model, state, 1e12, 1.0)


def test_computed_torque_ignores_the_pd_gains_budget():
    # kp is not used by computed torque: no stiffness refusal
    Scenario.from_dict(_scenario(strategy={"tracking": "computed-torque"},
                                 control={"kp": 1e12}))


# ---------------------------------------------------------------------- truncated runs
def test_a_simulation_shorter_than_the_plan_is_run_and_reported_truncated(tmp_path, capsys):
    path = tmp_path / "short.toml"
    path.write_text(tomli_w.dumps(_scenario()))
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "(truncated by simulation.duration)" in out
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["truncated"] is True
    assert metrics["duration_s"] == pytest.approx(1.0)
    assert "truncated" in metrics["message"]


def test_a_full_length_run_is_not_truncated():
    result = Scenario.from_dict(_scenario(simulation={"duration": 2.0})).run()
    assert result.metrics["truncated"] is False


def test_task_space_honours_a_shorter_simulation_duration():
    data = _scenario(simulation={"duration": 0.5, "output_dt": 0.1})
    data["strategy"] = {"kind": "task-space", "target": [2.0, 1.5], "duration": 5.0}
    data["initial"] = {"q": [-1.3, 2.9, 2.6]}
    result = Scenario.from_dict(data).run()
    assert result.t[-1] == pytest.approx(0.5)
    assert result.metrics["truncated"] is True


# ---------------------------------------------------------------------- warnings
NOISY = """
import sys, warnings
import numpy as np
from reactionless import cli

def noisy(args):
    np.float64(1e300) * np.float64(1e300)  # RuntimeWarning: overflow
    warnings.warn("a library's deprecation", UserWarning, stacklevel=1)
    return 0

old = cli.COMMANDS["models"]
cli.COMMANDS["models"] = cli.Command(old.name, old.help, old.arguments, noisy, old.loads)
sys.exit(cli.main(["models"]))
"""


def test_no_warning_reaches_the_terminal():
    src = str(Path(reactionless.__file__).parents[1])
    env = {**os.environ, "PYTHONPATH": src, "PYTHONWARNINGS": "default"}
    done = subprocess.run([sys.executable, "-c", NOISY], capture_output=True, text=True,
                          env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""


def test_max_samples_sets_the_sample_bound_and_is_checked():
    data = _scenario(simulation={"output_dt": 0.01, "max_samples": 50})
    assert "past the limit of 5e+01 (simulation.max_samples)" in _error(data)
    fine = Scenario.from_dict(_scenario(simulation={"output_dt": 0.05, "max_samples": 50}))
    assert fine.context().max_samples == 50
    assert fine.resolved()["simulation"]["max_samples"] == 50
    assert "max_samples = 50" in fine.to_toml()
    for bad in (1, 2.5, "many", True):
        assert "simulation.max_samples" in _error(_scenario(simulation={"max_samples": bad}))


def test_a_reference_longer_than_max_samples_is_sampled_coarser_not_changed():
    # a planned duration the budget check cannot see beforehand is sampled at
    # duration / max_samples; the integrator's steps (and so the motion) are the same
    from reactionless.model import builtin_model
    from reactionless.planning import RunContext, run_strategy
    model = builtin_model("paper-planar3")
    start = model.state([0.3803, -0.6198, 1.2867])
    params = {"q_final": [0.1, -0.2], "duration": 8.0}
    fine = run_strategy(model, start, "joint-space", params, RunContext(output_dt=0.01))
    coarse = run_strategy(model, start, "joint-space", params,
                          RunContext(output_dt=0.01, max_samples=40))
    assert len(fine.t) == 801 and fine.settings["output_dt_s"] == 0.01
    assert len(coarse.t) == 41
    assert coarse.settings["output_dt_s"] == pytest.approx(0.2)
    assert coarse.settings["max_samples"] == 40
    assert coarse.t[-1] == fine.t[-1] == pytest.approx(8.0)
    for name in ("q", "qd"):
        a, b = getattr(coarse, name), getattr(fine, name)[::20]
        assert a.shape == b.shape and abs(a - b).max() < 1e-12
    with pytest.raises(ScenarioError, match="simulation.max_samples"):
        RunContext(max_samples=1)
