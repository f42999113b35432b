"""Scenario files: validation, resolution, running, and the atomic output writer."""

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from reactionless.errors import ScenarioError, ShapeError
from reactionless.model import planar_chain_urdf
from reactionless.scenario import (
    RESOLVED_FILE,
    RUN_FILES,
    OutputError,
    Scenario,
    atomic_directory,
    write_run,
)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "scenarios"

REQUIRED_COLUMNS = [
    "t", "base_x", "base_y", "base_z", "base_qx", "base_qy", "base_qz", "base_qw",
    "base_yaw", "base_wx", "base_wy", "base_wz", "q1", "q2", "q3", "qd1", "qd2", "qd3",
    "tau1", "tau2", "tau3", "ee_x", "ee_y", "ee_z", "Lx", "Ly", "Lz",
]
REQUIRED_KEYS = [
    "status", "duration_s", "base_attitude_change_rad", "max_base_angular_velocity_rad_s",
    "max_abs_torque_nm", "momentum_drift_rel", "sim_wall_time_s", "settings", "versions",
]


def base_dict(**sections):
    """A short, fast scenario (1 s simulated, 0.05 s sampling), with sections overridden."""
    data = {
        "model": {"builtin": "paper-planar3"},
        "initial": {"q": [0.3803, -0.6198, 1.2867]},
        "strategy": {
            "kind": "joint-trajectory",
            "profile": "cycloidal",
            "q_final": [-1.5708, -1.5708, -1.5708],
            "duration": 1.0,
            "tracking": "pd",
        },
        "control": {"kp": 49.0, "kd": 14.0},
        "simulation": {"duration": 1.0, "output_dt": 0.05},
    }
    for name, table in sections.items():
        if table is None:
            data.pop(name)
        else:
            data[name] = table
    return data


def urdf_file(folder: Path, name: str = "arm.urdf") -> Path:
    path = folder / name
    path.write_text(planar_chain_urdf(3))
    return path


def urdf_model(**extra):
    return {"urdf": "arm.urdf", "kind": "planar", "base_link": "base", "end_effector": "ee",
            **extra}


def error_of(data, *, source="s.toml", base_dir=None) -> str:
    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict(data, source=source, base_dir=base_dir)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{source}: ")
    return message


# ---------------------------------------------------------------------- good input
def test_defaults_are_filled_in():
    data = base_dict(control=None, simulation=None)
    s = Scenario.from_dict(data)
    r = s.resolved()
    assert r["model"] == {"builtin": "paper-planar3"}
    assert r["initial"] == {
        "q": [0.3803, -0.6198, 1.2867],
        "qd": [0.0, 0.0, 0.0],
        "base_position": [0.0, 0.0, 0.0],
        "base_yaw": 0.0,
        "base_linear_velocity": [0.0, 0.0, 0.0],
        "base_angular_velocity": [0.0, 0.0, 0.0],
    }
    assert r["control"] == {"kp": 49.0, "kd": 14.0, "tracking": "computed-torque"}
    assert r["simulation"]["integrator"] == "dop853"
    assert r["simulation"]["max_step"] == math.inf
    assert "duration" not in r["simulation"]  # the strategy's own duration applies
    assert r["strategy"]["kind"] == "joint-trajectory"
    assert s.context().duration is None


def test_resolved_is_a_fixed_point_through_toml():
    s = Scenario.from_dict(base_dict(initial={"q": [0, 1, 2], "base_quaternion": [0, 0, 0, 1]}))
    text = s.to_toml()
    assert text.startswith("# ")
    again = Scenario.from_dict(tomllib.loads(text))
    assert again.resolved() == s.resolved()
    assert again.resolved()["initial"]["q"] == [0.0, 1.0, 2.0]
    assert "base_yaw" not in again.resolved()["initial"]


def test_sequences_may_be_tuples_and_arrays():
    data = base_dict(initial={"q": np.array([0.1, 0.2, 0.3]), "qd": (0.0, 0.0, 0.1)})
    s = Scenario.from_dict(data)
    np.testing.assert_allclose(s.initial.qd, [0.0, 0.0, 0.1])
    assert s.resolved()["initial"]["q"] == [0.1, 0.2, 0.3]


def test_relative_urdf_resolves_against_the_scenario_folder(tmp_path, monkeypatch):
    folder = tmp_path / "scenarios"
    folder.mkdir()
    urdf = urdf_file(folder)
    path = folder / "s.toml"
    path.write_text(tomli_w.dumps(base_dict(model=urdf_model())))
    monkeypatch.chdir(tmp_path)  # not the scenario's folder
    s = Scenario.from_toml(path)
    assert s.model.n == 3 and s.model.kind == "planar"
    assert s.resolved()["model"] == {
        "urdf": str(urdf.resolve()), "kind": "planar", "base_link": "base", "end_effector": "ee",
    }


def test_urdf_defaults_are_resolved(tmp_path):
    urdf_file(tmp_path)
    s = Scenario.from_dict(base_dict(model={"urdf": "arm.urdf"}), base_dir=tmp_path)
    table = s.resolved()["model"]
    assert table["kind"] == "spatial"
    assert table["base_link"] == "base" and table["end_effector"] == "ee"


@pytest.mark.parametrize("tracking", ["pd", "prescribed"])
def test_run_records_settings_and_completes(tracking):
    strategy = {**base_dict()["strategy"], "tracking": tracking}
    s = Scenario.from_dict(base_dict(strategy=strategy))
    messages = []
    result = s.run(log=messages.append)
    assert result.status == "completed"
    assert result.t[-1] == pytest.approx(1.0)
    assert result.settings["scenario"] == s.resolved()
    assert len(result.settings["model_sha256"]) == 64
    assert any("joint-trajectory" in m for m in messages)
    if tracking == "prescribed":  # the joints follow the profile exactly
        np.testing.assert_allclose(result.q[-1], [-1.5708] * 3, atol=1e-9)


def test_strategy_size_errors_name_the_source():
    strategy = {**base_dict()["strategy"], "q_final": [0.0, 0.0]}
    s = Scenario.from_dict(base_dict(strategy=strategy), source="x.toml")
    with pytest.raises(ShapeError, match=r"^x\.toml: strategy\.q_final"):
        s.run()


def test_updated_and_with_strategy():
    s = Scenario.from_dict(base_dict())
    shorter = s.updated({"simulation": {"duration": 0.5}})
    assert shorter.simulation.duration == 0.5
    assert shorter.simulation.output_dt == s.simulation.output_dt
    other = s.with_strategy("joint-trajectory", {"q_final": [0, 0, 0], "duration": 2.0})
    assert other.params.q_final == [0.0, 0.0, 0.0] and other.params.tracking == "pd"


def test_updated_model_takes_the_new_models_default_gains():
    """A scenario moved to another model re-derives the gains that were defaults; gains the
    scenario set itself stay."""
    from reactionless.model import default_gains

    s = Scenario.from_dict(base_dict())  # paper-planar3, default gains 49 / 14
    arm = {"model": {"builtin": "satellite-7dof"},
           "initial": {"q": [0.3, 0.7, -0.4, 1.3, 0.5, 0.8, 0.2]},
           "strategy": {"kind": "gjm", "target": [1.2, 0.2, -1.3]}}
    moved = s.updated(arm)
    kp, kd = default_gains("satellite-7dof")
    assert moved.control.kp == kp and moved.control.kd == kd
    set_by_hand = Scenario.from_dict(base_dict(control={"kp": 30.0})).updated(arm)
    assert set_by_hand.control.kp == 30.0 and set_by_hand.control.kd == kd
    back = moved.updated({"model": {"builtin": "paper-planar3"},
                          "initial": base_dict()["initial"],
                          "strategy": base_dict()["strategy"]})
    assert back.control.kp == 49.0 and back.control.kd == 14.0


#: panda_on_satellite.toml needs the URDF that examples/mount_published_arm.py writes from an
#: installed package; tests/test_published_arm.py checks it.
GENERATED_URDF_EXAMPLES = {"panda_on_satellite.toml"}


@pytest.mark.parametrize(
    "path", sorted(p for p in EXAMPLES.glob("*.toml") if p.name not in GENERATED_URDF_EXAMPLES),
    ids=lambda p: p.name,
)
def test_examples_load(path):
    s = Scenario.from_toml(path)
    assert s.kind in ("joint-trajectory", "capture")
    assert Scenario.from_dict(s.resolved()).resolved() == s.resolved()


def test_urdf_example_runs_briefly():
    s = Scenario.from_toml(EXAMPLES / "urdf_planar_arm.toml")
    assert s.model.base_link == "bus" and s.model.ee_frame == "tool0"
    result = s.updated({"simulation": {"duration": 0.5, "output_dt": 0.05}}).run()
    assert result.status == "completed"


def test_the_gripper_arm_example_freezes_its_fingers_and_captures_with_the_base_still():
    s = Scenario.from_toml(EXAMPLES / "capture_gripper_arm.toml")
    assert s.model.n == 6 and "finger_1" not in s.model.joint_names
    assert "joint 'finger_2' frozen at 0 (fixed_joints)" in s.model.notes
    result = s.run()
    m = result.metrics
    assert result.status == "captured" and not m["joint_limits_violated"]
    assert m["base_attitude_change_rad"] < 1e-12
    assert result.settings["model_notes"] == list(s.model.notes)


# ---------------------------------------------------------------------- bad input
BAD = {
    "q too short": (dict(initial={"q": [0.1, 0.2]}), "initial.q: expected 3 numbers, got 2"),
    "qd too long": (dict(initial={"q": [0, 0, 0], "qd": [0, 0, 0, 0]}),
                    "initial.qd: expected 3 numbers, got 4"),
    "base_position size": (dict(initial={"q": [0, 0, 0], "base_position": [0, 0]}),
                           "initial.base_position: expected 3 numbers, got 2"),
    "nan in q": (dict(initial={"q": [0.1, math.nan, 0.3]}), "initial.q[1]: nan is not allowed"),
    "inf in q": (dict(initial={"q": [0.1, math.inf, 0.3]}), "initial.q[1]: inf is not allowed"),
    "nan in strategy": (dict(strategy={**base_dict()["strategy"], "duration": math.nan}),
                        "strategy.duration: nan is not allowed"),
    "q not a list": (dict(initial={"q": "abc"}), "initial.q: input should be a valid list"),
    "q string item": (dict(initial={"q": [0, "a", 0]}), "initial.q[1]: input should be a valid"),
    "missing q": (dict(initial={}), "initial.q: missing required key"),
    "missing strategy": (dict(strategy=None), "strategy: missing section [strategy]"),
    "missing model": (dict(model=None), "model: missing section [model]"),
    "missing kind": (dict(strategy={"q_final": [0, 0, 0], "duration": 1.0}),
                     "strategy.kind: missing required key"),
    "unknown kind": (dict(strategy={"kind": "teleport"}), "strategy.kind: unknown strategy"),
    "kind not a string": (dict(strategy={"kind": 3}), "strategy.kind: expected a strategy name"),
    "strategy unknown key": (dict(strategy={**base_dict()["strategy"], "speed": 2.0}),
                             "strategy.speed"),
    "strategy missing key": (dict(strategy={"kind": "joint-trajectory", "duration": 1.0}),
                             "strategy.q_final"),
    "strategy bad profile": (dict(strategy={**base_dict()["strategy"], "profile": "linear"}),
                             "strategy.profile"),
    "negative strategy duration": (dict(strategy={**base_dict()["strategy"], "duration": -1.0}),
                                   "strategy.duration"),
    "negative sim duration": (dict(simulation={"duration": -2.0}),
                              "simulation.duration: input should be greater than 0, got -2.0"),
    "zero output_dt": (dict(simulation={"output_dt": 0.0}), "simulation.output_dt"),
    "unknown integrator": (dict(simulation={"integrator": "euler"}), "simulation.integrator"),
    "unknown simulation key": (dict(simulation={"duraton": 1.0}),
                               "simulation.duraton: unknown key (did you mean 'duration'?) "
                               "(allowed: duration,"),
    "unknown section": (dict(extras={"a": 1}), "extras: unknown key (allowed: model,"),
    "misspelt section": (dict(simulaton={"duration": 1.0}),
                         "simulaton: unknown key (did you mean 'simulation'?)"),
    "misspelt strategy key": (dict(strategy={**base_dict()["strategy"], "profil": "quintic"}),
                              "strategy.profil: unknown key (did you mean 'profile'?)"),
    "misspelt control key": (dict(control={"kpp": 3.0}),
                             "control.kpp: unknown key (did you mean 'kp'?)"),
    "misspelt strategy kind": (dict(strategy={"kind": "hybird"}),
                               "unknown strategy 'hybird' (did you mean 'hybrid'?)"),
    "misspelt model name": (dict(model={"builtin": "paper-planar"}),
                            "unknown model 'paper-planar' (did you mean 'paper-planar3'?)"),
    "unknown model key": (dict(model={"builtin": "paper-planar3", "colour": "red"}),
                          "model.colour: unknown key"),
    "string for number": (dict(control={"kp": "49"}), "control.kp: input should be a valid number"),
    "bool for number": (dict(control={"kd": True}), "control.kd: input should be a valid number"),
    "negative gain": (dict(control={"kp": -1.0}), "control.kp"),
    "section not a table": (dict(control=3), "control: input should be a valid dictionary"),
    "unknown model name": (dict(model={"builtin": "paper-planar4"}),
                           "model.builtin: unknown model 'paper-planar4'"),
    "builtin and urdf": (dict(model={"builtin": "paper-planar3", "urdf": "a.urdf"}),
                         "model: give builtin = NAME"),
    "neither builtin nor urdf": (dict(model={}), "model: give builtin = NAME"),
    "builtin with end_effector": (dict(model={"builtin": "paper-planar3", "end_effector": "x"}),
                                  "model.end_effector: only for a urdf model"),
    "bad model kind": (dict(model={"urdf": "a.urdf", "kind": "2d"}), "model.kind"),
    "yaw and quaternion": (dict(initial={"q": [0, 0, 0], "base_yaw": 0.1,
                                         "base_quaternion": [0, 0, 0, 1]}),
                           "initial.base_yaw: give base_yaw or base_quaternion, not both"),
    "planar base off plane": (dict(initial={"q": [0, 0, 0], "base_position": [0, 0, 1.0]}),
                              "initial: a planar model's base moves in x, y and yaw only"),
}


@pytest.mark.parametrize("case", list(BAD), ids=list(BAD))
def test_bad_input_names_the_field(case):
    sections, expected = BAD[case]
    message = error_of(base_dict(**sections))
    assert expected in message, message


def test_max_step_may_be_infinite():
    s = Scenario.from_dict(base_dict(simulation={"max_step": math.inf}))
    assert s.context().integrator.max_step == math.inf


def test_urdf_file_missing(tmp_path):
    message = error_of(base_dict(model=urdf_model()), base_dir=tmp_path)
    assert "model.urdf: file not found" in message and str(tmp_path) in message


def test_urdf_does_not_parse(tmp_path):
    (tmp_path / "arm.urdf").write_text("<robot name='x'><link name='a'></robot")
    message = error_of(base_dict(model=urdf_model()), base_dir=tmp_path)
    assert "model.urdf: arm.urdf: not valid XML" in message


def test_urdf_lacks_end_effector(tmp_path):
    urdf_file(tmp_path)
    message = error_of(base_dict(model=urdf_model(end_effector="tool0")), base_dir=tmp_path)
    assert "model.end_effector:" in message and "'tool0' not found" in message


def test_urdf_lacks_base_link(tmp_path):
    urdf_file(tmp_path)
    message = error_of(base_dict(model=urdf_model(base_link="bus")), base_dir=tmp_path)
    assert "model.base_link:" in message and "'bus' not found" in message


def test_malformed_toml(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[model\nbuiltin = 'paper-planar3'\n")
    with pytest.raises(ScenarioError, match=r"bad\.toml: not valid TOML"):
        Scenario.from_toml(path)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(ScenarioError, match="scenario file not found"):
        Scenario.from_toml(tmp_path / "nope.toml")
    with pytest.raises(ScenarioError, match="is a directory"):
        Scenario.from_toml(tmp_path)


def test_toml_nan_literal(tmp_path):
    path = tmp_path / "nan.toml"
    path.write_text(tomli_w.dumps(base_dict()).replace("0.3803", "nan"))
    with pytest.raises(ScenarioError, match=r"nan\.toml: initial\.q\[0\]: nan is not allowed"):
        Scenario.from_toml(path)


# ---------------------------------------------------------------------- outputs
@pytest.fixture(scope="module")
def short_run():
    s = Scenario.from_dict(base_dict(), source="short.toml")
    return s, s.run()


def test_write_run_writes_the_three_files(tmp_path, short_run):
    s, result = short_run
    out = write_run(result, s, tmp_path / "a" / "b" / "run")
    assert out == tmp_path / "a" / "b" / "run"
    assert sorted(p.name for p in out.iterdir()) == sorted(RUN_FILES)
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert [c for c in REQUIRED_COLUMNS if c not in header] == []
    metrics = json.loads((out / "metrics.json").read_text())
    assert [k for k in REQUIRED_KEYS if k not in metrics] == []
    assert metrics["settings"]["scenario"]["strategy"] == s.resolved()["strategy"]
    assert tomllib.loads((out / RESOLVED_FILE).read_text())["strategy"] == s.resolved()["strategy"]
    assert sorted(p.name for p in out.parent.iterdir()) == ["run"]  # no temporary left


def test_resolved_scenario_repeats_the_run_exactly(tmp_path, short_run):
    s, result = short_run
    out = write_run(result, s, tmp_path / "first")
    again = Scenario.from_toml(out / RESOLVED_FILE)
    assert again.resolved() == s.resolved()
    second = again.run()
    first_metrics = dict(result.metrics, sim_wall_time_s=None, wall_time_s=None)
    assert dict(second.metrics, sim_wall_time_s=None, wall_time_s=None) == first_metrics
    np.testing.assert_array_equal(second.q, result.q)
    np.testing.assert_array_equal(second.tau, result.tau)


def test_write_run_replaces_an_earlier_run(tmp_path, short_run):
    s, result = short_run
    out = tmp_path / "run"
    write_run(result, s, out)
    write_run(result, s, out)  # an earlier run of its own files only
    (out / "stale.txt").write_text("old")
    with pytest.raises(OutputError, match="holds files a run did not write"):
        write_run(result, s, out)  # the user's file is not deleted without force
    assert (out / "stale.txt").read_text() == "old"
    write_run(result, s, out, force=True)
    assert sorted(p.name for p in out.iterdir()) == sorted(RUN_FILES)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_write_run_refuses_unrelated_directory(tmp_path, short_run):
    s, result = short_run
    (tmp_path / "keep.txt").write_text("precious")
    with pytest.raises(OutputError, match="not an earlier output"):
        write_run(result, s, tmp_path)
    assert (tmp_path / "keep.txt").read_text() == "precious"
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match="not a directory"):
        write_run(result, s, tmp_path / "file")


def test_failed_write_leaves_nothing(tmp_path, short_run, monkeypatch):
    s, result = short_run

    def broken(self, path):
        Path(path).write_text("half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(type(result), "to_csv", broken)  # results are frozen
    with pytest.raises(OSError):
        write_run(result, s, tmp_path / "new" / "run")
    assert list(tmp_path.iterdir()) == []


def test_failed_write_keeps_the_earlier_run(tmp_path, short_run, monkeypatch):
    s, result = short_run
    write_run(result, s, tmp_path / "run")
    before = (tmp_path / "run" / "metrics.json").read_text()
    monkeypatch.setattr(type(result), "to_json", lambda self, path: 1 / 0)
    with pytest.raises(ZeroDivisionError):
        write_run(result, s, tmp_path / "run")
    assert (tmp_path / "run" / "metrics.json").read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_atomic_directory_for_nested_runs(tmp_path, short_run):
    s, result = short_run
    with atomic_directory(tmp_path / "experiment") as tmp:
        write_run(result, s, tmp / "pd")
        write_run(result, s, tmp / "again")
        assert not (tmp_path / "experiment").exists()
    assert sorted(p.name for p in (tmp_path / "experiment").iterdir()) == ["again", "pd"]


def test_fixed_joints_freeze_urdf_joints_and_are_resolved(tmp_path):
    urdf_file(tmp_path)
    data = base_dict(model=urdf_model(fixed_joints={"joint3": 0.5}),
                     initial={"q": [0.1, 0.2]},
                     strategy={"kind": "joint-trajectory", "q_final": [0.2, 0.3],
                               "duration": 0.5})
    s = Scenario.from_dict(data, base_dir=tmp_path)
    assert s.model.joint_names == ("joint1", "joint2")
    assert s.resolved()["model"]["fixed_joints"] == {"joint3": 0.5}
    assert "joint 'joint3' frozen at 0.5 (fixed_joints)" in s.model.notes
    again = Scenario.from_dict(tomllib.loads(s.to_toml()), base_dir=tmp_path)
    assert again.resolved() == s.resolved()


@pytest.mark.parametrize("model, fragment", [
    ({"builtin": "paper-planar3", "fixed_joints": ["joint1"]},
     "model.fixed_joints: only for a urdf model"),
    (urdf_model(fixed_joints=["elbow"]), "'elbow' is not a moving joint of the URDF"),
    (urdf_model(fixed_joints="joint3"), "model.fixed_joints: input should be a list of joint "
     "names or a table of joint name = position"),
    (urdf_model(fixed_joints={"joint3": "x"}), "model.fixed_joints: joint3: the position "
     "should be a finite number (rad, m for a prismatic joint), got 'x'"),
])
def test_bad_fixed_joints_name_the_field(tmp_path, model, fragment):
    urdf_file(tmp_path)
    assert fragment in error_of(base_dict(model=model), base_dir=tmp_path)
