"""Per-joint PD gains: the scenario's ``[control]``, PDController and RunContext.

* ``kp``/``kd`` take one number or a list of n numbers, checked (size, positive, finite)
  with one-line errors that name the field;
* a scenario without ``[control]`` takes the built-in model's own gains (49/14 for the
  paper robot, ``49 I_i``/``14 I_i`` for satellite-7dof), and the resolved scenario and the
  run's metrics.json record the gains used;
* the PD law broadcasts per-joint gains, and a scalar gain computes what it always did.
"""

import json
import tomllib

import numpy as np
import pytest

from reactionless import builtin_model
from reactionless.control import PDController
from reactionless.errors import ScenarioError
from reactionless.model import default_gains
from reactionless.planning import RunContext, run_strategy
from reactionless.scenario import RESOLVED_FILE, Scenario, write_run

Q7 = [0.3, 0.7, -0.4, 1.3, 0.5, 0.8, 0.2]


def arm_dict(**control):
    """A 0.2 s joint-trajectory scenario on satellite-7dof (``control=None``: no table)."""
    data = {
        "model": {"builtin": "satellite-7dof"},
        "initial": {"q": Q7},
        "strategy": {"kind": "joint-trajectory", "q_final": [q + 0.05 for q in Q7],
                     "duration": 0.2},
        "simulation": {"duration": 0.2, "output_dt": 0.05},
    }
    if control:
        data["control"] = control
    return data


def error_of(data) -> str:
    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict(data, source="s.toml")
    message = str(info.value)
    assert "\n" not in message and message.startswith("s.toml: ")
    return message


# ---------------------------------------------------------------------- scenario files
def test_builtin_defaults_apply_without_a_control_table():
    kp, kd = default_gains("satellite-7dof")
    s = Scenario.from_dict(arm_dict())
    assert s.resolved()["control"] == {"kp": kp, "kd": kd, "tracking": "computed-torque"}
    ctx = s.context()
    np.testing.assert_array_equal(ctx.kp, kp)
    np.testing.assert_array_equal(ctx.kd, kd)
    paper = Scenario.from_dict({**arm_dict(), "model": {"builtin": "paper-planar3"},
                                "initial": {"q": [-1.3, 2.9, 2.6]},
                                "strategy": {"kind": "joint-trajectory",
                                             "q_final": [-1.2, 2.9, 2.6], "duration": 0.2}})
    assert paper.resolved()["control"] == {"kp": 49.0, "kd": 14.0,
                                           "tracking": "computed-torque"}
    assert paper.context().kp == 49.0 and isinstance(paper.context().kp, float)


def test_a_gain_left_out_takes_the_model_default_and_ints_become_floats():
    s = Scenario.from_dict(arm_dict(kp=[100, 100, 50, 50, 5, 5, 1]))
    assert s.resolved()["control"]["kp"] == [100.0, 100.0, 50.0, 50.0, 5.0, 5.0, 1.0]
    assert s.resolved()["control"]["kd"] == default_gains("satellite-7dof")[1]
    assert Scenario.from_dict(arm_dict(kp=3, kd=2)).resolved()["control"] == {
        "kp": 3.0, "kd": 2.0, "tracking": "computed-torque"}


BAD = {
    "too few": ({"kp": [1.0] * 6}, "control.kp: expected one number or 7 numbers"),
    "too many": ({"kd": [1.0] * 8}, "control.kd: expected one number or 7 numbers"),
    "empty": ({"kp": []}, "control.kp: expected a number or a list of numbers"),
    "negative entry": ({"kp": [1, -2, 3, 4, 5, 6, 7]}, "control.kp: entry [1] should be "
                       "greater than 0"),
    "zero": ({"kd": 0.0}, "control.kd: input should be greater than 0"),
    "string entry": ({"kd": [1, "a", 1, 1, 1, 1, 1]}, "control.kd: entry [1] should be a valid "
                     "number"),
    "bool entry": ({"kp": [1, 1, True, 1, 1, 1, 1]}, "control.kp: entry [2] should be a valid"),
    "table": ({"kp": {"joint1": 1.0}}, "control.kp: input should be a valid number or a list"),
    "nan entry": ({"kp": [1, float("nan"), 1, 1, 1, 1, 1]}, "control.kp[1]: nan is not allowed"),
    "inf": ({"kd": float("inf")}, "control.kd: inf is not allowed"),
}


@pytest.mark.parametrize("case", list(BAD), ids=list(BAD))
def test_bad_gains_name_the_field(case):
    control, expected = BAD[case]
    assert expected in error_of(arm_dict(**control))


def test_run_records_the_gains_used(tmp_path):
    kp = [2000.0, 2500.0, 700.0, 800.0, 8.0, 20.0, 0.8]
    s = Scenario.from_dict(arm_dict(kp=kp))
    out = write_run(s.run(), s, tmp_path / "run")
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["settings"]["control"] == {"law": "pd", "kp": kp,
                                              "kd": default_gains("satellite-7dof")[1]}
    again = Scenario.from_dict(tomllib.loads((out / RESOLVED_FILE).read_text()))
    assert again.resolved() == s.resolved()


# ---------------------------------------------------------------------- the law
def test_pd_law_broadcasts_per_joint_gains():
    q_d, qd_d = np.array([1.0, 2.0, 3.0]), np.array([0.1, 0.2, 0.3])
    pd = PDController(lambda t: (q_d, qd_d), kp=[1.0, 10.0, 100.0], kd=(2.0, 3.0, 4.0))
    tau = pd(0.0, np.zeros(3), np.zeros(3))
    np.testing.assert_array_equal(tau, [1.0 + 0.2, 20.0 + 0.6, 300.0 + 1.2])
    scalar = PDController(lambda t: (q_d, qd_d), kp=49.0, kd=14.0)
    assert isinstance(scalar.kp, float)
    np.testing.assert_array_equal(scalar(0.0, np.ones(3), np.ones(3)),
                                  49.0 * (q_d - 1.0) + 14.0 * (qd_d - 1.0))
    assert not pd.kp.flags.writeable
    with pytest.raises(ValueError, match="kp: every gain must be positive and finite"):
        PDController(lambda t: (q_d, qd_d), kp=[1.0, np.nan, 1.0])


def test_run_context_checks_the_gain_size():
    with pytest.raises(ScenarioError, match="kd: every gain must be positive"):
        RunContext(kd=[1.0, -1.0])
    ctx = RunContext(kp=[1.0] * 6)
    with pytest.raises(ScenarioError, match=r"control\.kp: expected one number or 7 numbers"):
        run_strategy(builtin_model("satellite-7dof"), builtin_model("satellite-7dof").state(Q7),
                     "joint-trajectory", {"q_final": Q7, "duration": 0.1}, ctx)
    assert RunContext(kp=[1.0] * 7, tracking="pd").describe()["control"]["kp"] == [1.0] * 7
