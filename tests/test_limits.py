"""The scale-free singularity measure, the plan's statuses, and joint limits.

* the normalised measure is unchanged when every mass and inertia is scaled by ``a`` and
  every length by ``b`` (URDFs scaled here), while ``S`` of eq. (18) scales by ``a b^2``;
  it is 0 exactly where ``S`` is 0 and at most 1;
* a plan stops ``singular`` only on its measure, ``rate_limit`` on its joint-rate watch,
  ``joint_limit`` on a position limit; the plan's ``S`` is recorded next to the tracked one;
* limits come from the URDF or the scenario (checked), ``q_final`` outside them is refused,
  gjm runs through them and says so, and no reactionless strategy leaves them.
"""

import xml.etree.ElementTree as ET
from dataclasses import replace

import hypothesis
import hypothesis.strategies as st
import numpy as np
import pytest

from reactionless import builtin_model
from reactionless.dynamics import (
    coupling_to_task,
    dependent_rows,
    generalized_jacobian,
    kinematic_pass,
    normalised_singularity_index,
    task_normalised_singularity_index,
    task_singularity_index,
)
from reactionless.dynamics.reactionless import coupling_inertia
from reactionless.errors import ModelError, ScenarioError
from reactionless.model import FloatingBaseModel, planar_chain_urdf, satellite_7dof_urdf
from reactionless.planning import RunContext, run_strategy
from reactionless.planning.common import joint_limit_metrics
from reactionless.scenario import Scenario

PAPER_Q0 = [-1.3, 2.9, 2.6]  # rad
TARGET = [2.8, -0.5]  # m
CTX = RunContext(output_dt=0.05)


# ---------------------------------------------------------------------- scaled models
def scaled_urdf(text: str, mass: float, length: float) -> str:
    """``text`` with every mass times ``mass``, every length times ``length`` and every
    inertia times ``mass * length**2``."""
    root = ET.fromstring(text)
    for origin in root.iter("origin"):
        xyz = [float(v) * length for v in origin.get("xyz", "0 0 0").split()]
        origin.set("xyz", " ".join(repr(v) for v in xyz))
    for el in root.iter("mass"):
        el.set("value", repr(float(el.get("value")) * mass))
    for el in root.iter("inertia"):
        for key, value in el.attrib.items():
            el.set(key, repr(float(value) * mass * length**2))
    return ET.tostring(root, encoding="unicode")


def measures(model: FloatingBaseModel, q) -> tuple[float, float]:
    """``(S, normalised)`` at joint angles ``q``, base at rest at the origin."""
    p = kinematic_pass(model, model.state(q), jacobian=True)
    Hbm, Jg = coupling_inertia(model, p), generalized_jacobian(model, p)
    return task_singularity_index(model, Hbm, Jg), task_normalised_singularity_index(model, Hbm,
                                                                                     Jg)


@pytest.mark.parametrize("kind, urdf", [("planar", planar_chain_urdf),
                                        ("spatial", satellite_7dof_urdf)])
def test_the_normalised_measure_does_not_see_the_arms_scale(kind, urdf):
    a, b = 3.7, 0.42  # mass and length factors
    base = FloatingBaseModel.from_urdf(urdf(), kind=kind, end_effector="ee")
    scaled = FloatingBaseModel.from_urdf(scaled_urdf(urdf(), a, b), kind=kind,
                                         end_effector="ee")
    assert scaled.characteristic_length == pytest.approx(b * base.characteristic_length)
    rng = np.random.default_rng(5)
    for q in rng.uniform(-np.pi, np.pi, size=(6, base.n)):
        S0, N0 = measures(base, q)
        S1, N1 = measures(scaled, q)
        assert 0.0 < N0 <= 1.0
        assert N1 == pytest.approx(N0, rel=1e-9)
        # S of eq. (18) is (a b^2)^m times larger: its scale is the arm's
        assert S1 == pytest.approx((a * b**2) ** base.m * S0, rel=1e-9)


def _signed_dependent(model, q) -> float:
    """``H~bh^d`` (the omega entry) of the planar robot, with its sign."""
    p = kinematic_pass(model, model.state(q), jacobian=True)
    Hbh = coupling_to_task(coupling_inertia(model, p), generalized_jacobian(model, p))
    return float(Hbh[0, dependent_rows(model)][0])


def test_the_normalised_measure_is_zero_exactly_where_S_is():
    """On the segment from the paper's start (``H~bh^d > 0``) to a configuration with
    ``H~bh^d < 0`` both measures vanish at the same root and nowhere else sampled."""
    model = builtin_model("paper-planar3")
    q0, q1 = np.array(PAPER_Q0), np.array([-1.3, 2.0, 0.2])
    h0, h1 = _signed_dependent(model, q0), _signed_dependent(model, q1)
    assert h0 > 0 > h1
    lo, hi = 0.0, 1.0
    for _ in range(80):  # bisection on the signed entry
        mid = 0.5 * (lo + hi)
        if _signed_dependent(model, q0 + mid * (q1 - q0)) > 0:
            lo = mid
        else:
            hi = mid
    S, N = measures(model, q0 + lo * (q1 - q0))
    assert S < 1e-9 and N < 1e-9
    for s in np.linspace(0.0, 1.0, 11):
        S, N = measures(model, q0 + s * (q1 - q0))
        assert (S > 1e-6) == (N > 1e-8)
    # J_g singular (the arm stretched out): S is 0 (up to round-off), so is the measure
    S, N = measures(model, [0.3, 0.0, 0.0])
    assert S < 1e-9 and N < 1e-9
    Hbh = np.array([[np.nan, np.nan, np.nan]])
    assert normalised_singularity_index(Hbh, dependent_rows(model), 3.0) == 0.0


# ---------------------------------------------------------------------- statuses
@pytest.fixture(scope="module")
def model():
    return builtin_model("paper-planar3")


def task_space(model, q0=PAPER_Q0, **params):
    return run_strategy(model, model.state(q0), "task-space",
                        {"target": TARGET, "duration": 30.0, **params}, CTX)


def test_a_tiny_joint_rate_bound_stops_the_plan_with_rate_limit(model):
    r = task_space(model, max_joint_rate=0.05)
    assert r.status == "rate_limit" and "exceeds 0.05 rad/s" in r.message
    assert r.info["singular_time_s"] is None
    t_stop = r.info["plan_stop_time_s"]
    assert r.t[-1] == pytest.approx(t_stop)
    # the plan's S was nowhere near its threshold there: not a singular stop
    assert r.info["plan_final_singularity_index"] > 5.0
    assert np.abs(np.diff(r.series["q_ref"], axis=0)).max() / CTX.output_dt < 0.05 + 1e-3


def test_the_plans_measure_alone_gives_singular(model):
    """Without the joint-rate watch the default (normalised, 0.01) stops the paper's plan
    singular; the recorded plan S there is small and the tracked S is another series."""
    r = task_space(model, max_joint_rate=1e3)
    assert r.status == "singular" and "normalised singularity measure below 0.01" in r.message
    assert r.info["singular_time_s"] == pytest.approx(r.info["plan_stop_time_s"])
    plan_S = r.series["plan_singularity_index"]
    assert len(plan_S) == len(r.t) == len(r.series["singularity_index"])
    assert plan_S[0] == pytest.approx(r.series["singularity_index"][0], rel=1e-9)
    assert r.info["plan_final_singularity_index"] < 6.0  # where S = 5 stops (5.0 to 5.6)
    assert r.series["singularity_measure"].max() <= 1.0
    # the paper's S with its threshold 5 stops within a few ms of it
    s = task_space(model, max_joint_rate=1e3, singularity_measure="S")
    assert s.status == "singular" and "singularity index S below 5.0" in s.message
    assert abs(s.info["singular_time_s"] - r.info["singular_time_s"]) < 0.005


def test_a_joint_limit_stops_task_space_with_joint_limit(model):
    """Joint 2 falls from 2.9 rad along the paper's plan; a lower bound at 2.85 stops it."""
    lower = [-np.inf, 2.85, -np.inf]
    tight = model.with_limits([[lo, np.inf] for lo in lower])
    r = task_space(tight)
    assert r.status == "joint_limit" and "position limit" in r.message
    assert r.series["q_ref"][:, 1].min() >= 2.85 - 1e-6
    assert r.series["q_ref"][-1, 1] == pytest.approx(2.85, abs=1e-6)
    assert r.info["plan_stop_time_s"] < 12.0  # before the rate watch's 12.75 s


def test_joint_space_statuses_and_its_q_final_check(model):
    start = model.state(PAPER_Q0)
    params = {"method": "partition", "independent": [1, 3], "q_final": [-1.3, 0.0],
              "duration": 10.0, "singularity_threshold": 0.0}
    fast = run_strategy(model, start, "joint-space", {**params, "max_joint_rate": 0.01}, CTX)
    assert fast.status == "rate_limit"
    # joint 2 (dependent) falls from 2.9 to 2.81 rad before the rate watch fires at 4.8 s
    tight = model.with_limits([[-2.0, 2.0], [2.85, 3.2], [-3.0, 3.0]])
    r = run_strategy(tight, start, "joint-space", params, CTX)
    assert r.status == "joint_limit"
    assert r.series["q_ref"][:, 1].min() >= 2.85 - 1e-6
    assert r.series["q_ref"][-1, 1] == pytest.approx(2.85, abs=1e-6)
    with pytest.raises(ScenarioError, match=r"strategy\.q_final\[1\]: .* outside joint 3"):
        run_strategy(tight, start, "joint-space", {**params, "q_final": [-1.3, -3.5]}, CTX)
    with pytest.raises(ScenarioError, match=r"strategy\.q_final\[0\]"):
        run_strategy(tight, start, "joint-trajectory",
                     {"q_final": [2.5, 3.0, 0.0], "duration": 2.0}, CTX)


def test_gjm_runs_through_its_limits_and_says_so(model):
    tight = model.with_limits([[-2.0, 2.0], [2.85, 3.2], [-3.0, 3.0]])
    r = run_strategy(tight, tight.state(PAPER_Q0), "gjm", {"target": TARGET}, CTX)
    assert r.status == "captured"
    assert r.metrics["joint_limits_violated"] is True
    assert r.metrics["joint_limit_margin_rad"] < 0.0
    assert r.metrics["plan_joint_limits_violated"] is True
    free = run_strategy(model, model.state(PAPER_Q0), "gjm", {"target": TARGET}, CTX)
    assert free.metrics["joint_limit_margin_rad"] is None
    assert free.metrics["joint_limits_violated"] is False


def test_joint_limit_metrics_on_a_constructed_series(model):
    tight = model.with_limits([[-1.0, 1.0], [-2.0, 2.0], [0.0, np.inf]])
    q = np.array([[0.0, 0.0, 1.0], [0.9, 1.5, 5.0], [0.2, -1.8, 0.3]])
    out = joint_limit_metrics(tight, q)
    assert out == {"joint_limit_margin_rad": pytest.approx(0.1), "joint_limits_violated": False}
    out = joint_limit_metrics(tight, np.vstack([q, [0.0, 0.0, -0.25]]))
    assert out["joint_limit_margin_rad"] == pytest.approx(-0.25)
    assert out["joint_limits_violated"] is True
    # on a limit to round-off (an arm that starts there): not a violation
    for past in (1e-12, 1.1e-9):  # round-off, and a plan's stop from a start on a limit
        out = joint_limit_metrics(tight, np.vstack([q, [0.0, 0.0, -past]]))
        assert out["joint_limit_margin_rad"] == pytest.approx(-past)
        assert out["joint_limits_violated"] is False
    out = joint_limit_metrics(tight, np.vstack([q, [0.0, 0.0, -1e-7]]))
    assert out["joint_limits_violated"] is True


# ---------------------------------------------------------------------- where limits come from
URDF = """<robot name="r"><link name="base"><inertial><mass value="100"/>
<inertia ixx="10" iyy="10" izz="10" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
<origin xyz="0.5 0 0"/><axis xyz="0 0 1"/>
<limit lower="-1.5" upper="2.0" effort="10" velocity="0.8"/></joint>
<link name="l1"><inertial><origin xyz="0.5 0 0"/><mass value="5"/>
<inertia ixx="0.1" iyy="0.4" izz="0.4" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="j2" type="continuous"><parent link="l1"/><child link="l2"/>
<origin xyz="1 0 0"/><axis xyz="0 0 1"/></joint>
<link name="l2"><inertial><origin xyz="0.5 0 0"/><mass value="5"/>
<inertia ixx="0.1" iyy="0.4" izz="0.4" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>"""


def test_limits_from_the_urdf_and_from_the_scenario(tmp_path):
    model = FloatingBaseModel.from_urdf(URDF, kind="planar")
    lower, upper = model.joint_limits
    np.testing.assert_array_equal(lower, [-1.5, -np.inf])
    np.testing.assert_array_equal(upper, [2.0, np.inf])
    np.testing.assert_array_equal(model.joint_rate_limits, [0.8, np.inf])
    assert builtin_model("satellite-7dof").has_joint_limits is False
    path = tmp_path / "arm.urdf"
    path.write_text(URDF)
    data = {"model": {"urdf": str(path), "kind": "planar",
                      "joint_limits": [[-1.0, 1.0], [-np.inf, 0.5]],
                      "joint_rate_limits": [0.5, 1.0]},
            "initial": {"q": [0.0, 0.0]},
            "strategy": {"kind": "joint-trajectory", "q_final": [0.5, 0.2], "duration": 1.0}}
    scenario = Scenario.from_dict(data, source="s.toml")
    np.testing.assert_array_equal(scenario.model.joint_limits[1], [1.0, 0.5])
    np.testing.assert_array_equal(scenario.model.joint_rate_limits, [0.5, 1.0])
    for limits, match in (([[-1.0, 1.0]], r"model\.joint_limits: expected 2 pairs"),
                          ([[-1.0, 1.0], [0.5, 0.5]], r"model\.joint_limits\[1\]: lower")):
        bad = {**data, "model": {**data["model"], "joint_limits": limits}}
        with pytest.raises(ScenarioError, match=match) as info:
            Scenario.from_dict(bad, source="s.toml")
        assert "\n" not in str(info.value)
    with pytest.raises(ModelError, match="joint_rate_limits"):
        model.with_limits(joint_rate_limits=[1.0, 0.0])
    # a start outside the limits is refused, naming the joint; on a limit it is fine
    outside = {**data, "initial": {"q": [1.2, 0.0]}}
    with pytest.raises(ScenarioError, match=r"^s\.toml: initial: q\[0\]: 1\.2 rad is outside "
                       r"joint 1's limits \[-1, 1\]$"):
        Scenario.from_dict(outside, source="s.toml")
    Scenario.from_dict({**data, "initial": {"q": [1.0, 0.5]}}, source="s.toml")
    # and from the API, for every strategy
    limited = model.with_limits(joint_limits=[[-1.0, 1.0], [-np.inf, 0.5]])
    for kind in ("gjm", "capture"):
        with pytest.raises(ScenarioError, match=r"^initial\.q\[0\]: 1\.2 rad is outside"):
            run_strategy(limited, limited.state([1.2, 0.0]), kind, {"target": [1.5, 0.5]})


# ---------------------------------------------------------------------- never past a limit
#: Joint limits of the property: a band of +-0.35 rad around each start joint.
BAND = 0.35
#: How far the PD-tracked joints may pass a bound the reference stops on, rad (a
#: hybrid's task-space stage starts moving and overshoots by 5e-4 rad at most here).
TRACKING_SLACK = 5e-3


def _within(result, lower, upper, slack):
    for q in (result.series["q_ref"], result.q):
        assert (q >= lower - slack).all() and (q <= upper + slack).all()
        slack = TRACKING_SLACK


RUNS = {
    "joint-space": lambda tgt, q: {"method": "pseudo-inverse", "duration": 4.0,
                                   "q_final": list(q)},
    "hdc": lambda tgt, q: {"target": tgt, "window": 1.0, "max_time": 2.0,
                           "primitive_speed": 0.4},
    "task-space": lambda tgt, q: {"target": tgt, "duration": 3.0, "settle_time": 0.0},
    "hybrid": lambda tgt, q: {"target": tgt, "hdc_duration": 1.0, "task_space_duration": 2.0,
                              "settle_time": 0.0, "window": 1.0, "screen_singular": False},
}


@hypothesis.settings(max_examples=2, deadline=None, derandomize=True,
                     suppress_health_check=[hypothesis.HealthCheck.function_scoped_fixture])
@hypothesis.given(start=st.lists(st.floats(-2.5, 2.5), min_size=3, max_size=3),
                  reach=st.floats(1.0, 2.8), angle=st.floats(-np.pi, np.pi),
                  towards=st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3))
def test_no_reactionless_strategy_leaves_the_joint_limits(model, start, reach, angle, towards):
    q0 = np.array(start)
    lower, upper = q0 - BAND, q0 + BAND
    tight = model.with_limits(np.stack([lower, upper], axis=1))
    target = [0.5 + reach * np.cos(angle), reach * np.sin(angle)]
    q_final = q0 + BAND * np.array(towards)
    ctx = RunContext(output_dt=0.1)
    for kind, params in RUNS.items():
        r = run_strategy(tight, tight.state(q0), kind, params(target, q_final), ctx)
        _within(r, lower, upper, 1e-6)
        assert r.metrics["joint_limit_margin_rad"] >= -TRACKING_SLACK, kind


def test_figure_8_draws_the_plans_S_next_to_the_tracked_one(model):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from reactionless.plots.result import draw_singularity_index

    r = task_space(model, singularity_measure="S")  # the paper's run: stops on rate_limit
    fig, ax = plt.subplots()
    draw_singularity_index(ax, r)
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    np.testing.assert_array_equal(lines["$S$ (plan)"].get_ydata(),
                                  r.series["plan_singularity_index"])
    np.testing.assert_array_equal(lines["$S$ (tracked)"].get_ydata(),
                                  r.series["singularity_index"])
    assert f"rate_limit at {r.info['plan_stop_time_s']:.2f} s" in lines
    assert "threshold 5" in lines
    plt.close(fig)


def test_a_tracked_arm_that_reaches_a_limit_stops_there_when_its_plan_says_so(model):
    """A reference that drives joint 2 through its upper limit (no stop of its own): tracked
    plainly the arm runs through it; with ``stop_at_limits`` (as every ``capture`` plan is)
    the run stops ``joint_limit`` within the limits, at the limit."""
    from reactionless.planning.kinematics import ZeroMomentumKinematics
    from reactionless.planning.tracking import Plan, plan_and_track

    tight = model.with_limits([[-2.0, 2.0], [2.85, 3.2], [-3.0, 3.0]])
    start = tight.state(PAPER_Q0)
    kin = ZeroMomentumKinematics(tight, start)
    rate = np.array([0.0, 0.1, 0.0])  # rad/s: 3.2 rad at t = 3 s

    def law(t, y, terms):
        return rate

    plan = Plan(kin, kin.initial_vector(start), law, 0.0, 5.0, reactionless=False)
    through = plan_and_track(tight, start, plan, CTX)
    assert through.q[:, 1].max() > 3.2 + 0.1
    stopped = plan_and_track(tight, start, replace(plan, stop_at_limits=True), CTX)
    assert stopped.status == "joint_limit"
    assert 3.2 - 1e-5 < stopped.q[:, 1].max() <= 3.2
    assert stopped.t[-1] == pytest.approx(3.0, abs=0.05)
    assert joint_limit_metrics(tight, stopped.q)["joint_limits_violated"] is False
