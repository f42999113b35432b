"""The redundancy option of task-space and hybrid control (planning/redundancy.py).

* the free directions ``N`` of ``[J_g,v; H~bm]`` (r = 1 for satellite-7dof) and the
  central-difference gradient of ``ln mu`` along them;
* with the option on, the law's joint rates are still exactly reactionless (zero-momentum
  base angular velocity < 1e-12 rad/s, from the dynamics layer's base map) and still give
  the planned end-effector linear velocity;
* a documented start/target pair on satellite-7dof where plain task-space control stops at
  ``S < 10`` (15.8 s into a 20 s plan) and every measure of the option keeps ``S`` above 20
  and completes the plan;
* the option is refused, in one line naming the field, for an arm without a free direction
  (the paper robot), and the hybrid hands it to its task-space stage.
"""

import numpy as np
import pytest

from reactionless import builtin_model
from reactionless.dynamics import momentum_base_map
from reactionless.errors import ScenarioError
from reactionless.model.builtin import SATELLITE_7DOF_HOME
from reactionless.planning import RunContext, run_strategy
from reactionless.planning.common import singularity_of
from reactionless.planning.kinematics import ZeroMomentumKinematics
from reactionless.planning.redundancy import (
    REDUNDANCY_MEASURES,
    measure_gradient,
    spare_count,
    spare_directions,
    spare_motion,
)
from reactionless.planning.task_space import (
    TaskSpaceSettings,
    task_space_plan,
    task_space_rates,
)
from reactionless.scenario import Scenario

#: Plain task-space control stops singular on this pair; the option does not (README,
#: "Using the redundancy"). Base at rest at the origin; target 0.52 m from the tool point.
SINGULAR_Q0 = [-0.1246, 0.1447, 0.5544, 1.8652, -0.0751, 0.2436, 0.0064]  # rad
SINGULAR_TARGET = [1.016, 0.374, -0.654]  # m


@pytest.fixture(scope="module")
def arm():
    return builtin_model("satellite-7dof")


def states(model, k, seed=31):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(k):
        quat = rng.standard_normal(4)
        out.append(model.state(np.array(SATELLITE_7DOF_HOME) + 0.5 * rng.standard_normal(7),
                               base_quaternion=quat / np.linalg.norm(quat)))
    return out


def test_free_directions_keep_the_task_and_the_base(arm):
    assert spare_count(arm) == 1 and spare_count(builtin_model("paper-planar3")) == 0
    for s in states(arm, 3):
        kin = ZeroMomentumKinematics(arm, s)
        terms = kin.terms(kin.initial_vector(s))
        N = spare_directions(arm, terms)
        assert N.shape == (7, 1)
        np.testing.assert_allclose(N.T @ N, np.eye(1), atol=1e-12)
        np.testing.assert_allclose(terms.Jg[:3] @ N, 0.0, atol=1e-12)
        np.testing.assert_allclose(terms.Hbm @ N, 0.0, atol=1e-10)


@pytest.mark.parametrize("name", list(REDUNDANCY_MEASURES))
def test_gradient_predicts_the_change_of_the_measure(arm, name):
    measure = REDUNDANCY_MEASURES[name]
    s = states(arm, 1, seed=32)[0]
    kin = ZeroMomentumKinematics(arm, s)
    y = kin.initial_vector(s)
    N = spare_directions(arm, kin.terms(y))
    g = measure_gradient(arm, kin, y, N, measure)[0]  # step 1e-3 rad
    eps = 1e-5
    dy = np.zeros_like(y)
    dy[4:] = eps * N[:, 0]
    change = np.log(measure(arm, kin.terms(y + dy))) - np.log(measure(arm, kin.terms(y - dy)))
    assert change / (2 * eps) == pytest.approx(g, rel=1e-3, abs=1e-6)


@pytest.mark.parametrize("name", list(REDUNDANCY_MEASURES))
def test_law_with_the_option_is_exactly_reactionless(arm, name):
    rng = np.random.default_rng(33)
    for s in states(arm, 3, seed=34):
        kin = ZeroMomentumKinematics(arm, s)
        y = kin.initial_vector(s)
        terms = kin.terms(y)
        v = 0.05 * rng.standard_normal(3)
        extra = spare_motion(arm, kin, name, 2.0)(0.0, y, terms)
        assert np.linalg.norm(extra) > 1e-6  # the option does move the arm
        qd = task_space_rates(arm, terms, v)[0] + extra
        omega = (momentum_base_map(arm, s.replace(qd=qd)) @ qd)[3:6]
        assert np.linalg.norm(omega) < 1e-12
        np.testing.assert_allclose((terms.Jg @ qd)[:3], v, atol=1e-12)


@pytest.fixture(scope="module")
def singular_pair_plans(arm):
    s0 = arm.state(SINGULAR_Q0)
    target = np.array(SINGULAR_TARGET)

    def plan(redundancy):
        settings = TaskSpaceSettings(T=20.0, settle=0.0, threshold=10.0, gain=1.0,
                                     redundancy=redundancy, redundancy_gain=1.0)
        return task_space_plan(arm, s0, target, settings, t0=0.0, knot_dt=0.5, rtol=1e-7)

    return {name: plan(name) for name in ("none", *REDUNDANCY_MEASURES)}


def test_plain_task_space_stops_singular_where_the_option_does_not(arm, singular_pair_plans):
    plain = singular_pair_plans["none"]
    assert plain.status == "singular" and "singularity index S below 10" in plain.message
    assert 15.0 < plain.t_end < 16.5
    for name in REDUNDANCY_MEASURES:
        ref = singular_pair_plans[name]
        assert ref.status == "completed", (name, ref.message)
        S = [singularity_of(arm, ref.kin.terms(y)) for y in ref.y]
        assert min(S) > 20.0, name  # plain: 10 (the watch), the option: 21-27
        assert np.linalg.norm(ref.kin.terms(ref.y[-1]).ee - SINGULAR_TARGET) < 1e-3


def test_paper_robot_refuses_the_option_in_one_line():
    data = {"model": {"builtin": "paper-planar3"}, "initial": {"q": [-1.3, 2.9, 2.6]},
            "strategy": {"kind": "task-space", "target": [2.8, -0.5],
                         "redundancy": "singularity-index"}}
    scenario = Scenario.from_dict(data, source="s.toml")
    with pytest.raises(ScenarioError) as info:
        scenario.run()
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("s.toml: strategy.redundancy: 'paper-planar3' has no free")
    bad = {**data, "strategy": {**data["strategy"], "redundancy": "manipulability"}}
    with pytest.raises(ScenarioError, match=r"strategy\.redundancy"):
        Scenario.from_dict(bad, source="s.toml")


@pytest.mark.parametrize("kind", ["task-space", "hybrid"])
def test_strategies_hand_the_option_to_the_task_space_stage(arm, monkeypatch, kind):
    import reactionless.planning.hybrid as hybrid
    import reactionless.planning.task_space as task_space
    from reactionless.planning.hdc import HdcOutcome

    seen = {}

    class Stop(Exception):
        pass

    def fake_stage(model, initial, target, settings, **kwargs):
        seen.update(redundancy=settings.redundancy, redundancy_gain=settings.redundancy_gain)
        raise Stop

    monkeypatch.setattr(hybrid, "hdc_search", lambda *a, **k: HdcOutcome(None, "stalled", []))
    monkeypatch.setattr(hybrid, "task_space_stage", fake_stage)
    monkeypatch.setattr(task_space, "task_space_stage", fake_stage)
    with pytest.raises(Stop):
        run_strategy(arm, arm.state(SINGULAR_Q0), kind,
                     {"target": SINGULAR_TARGET, "redundancy": "smallest-singular-value",
                      "redundancy_gain": 0.5}, RunContext(tracking="pd"))
    assert seen["redundancy"] == "smallest-singular-value"
    assert seen["redundancy_gain"] == 0.5


def test_a_stiff_option_stops_the_plan_instead_of_creeping(arm):
    """The stall guard: past its evaluation budget the plan ends with status singular."""
    s = arm.state(SINGULAR_Q0)
    kin = ZeroMomentumKinematics(arm, s)
    motion = spare_motion(arm, kin, "singularity-index", 1.0)
    stalled, label, words = motion.stall_event(t0=2.0)
    y = kin.initial_vector(s)
    terms = kin.terms(y)
    assert label == "singular" and "stalled" in words
    motion.calls = 3999
    assert stalled(2.5, y, terms) > 0
    assert stalled(14.0, y, terms) > 0  # 4800 allowed by then
    motion.calls = 4001  # more than 4000, and more than 400 per planned second
    assert stalled(2.5, y, terms) == 0.0  # the stall is seen at 2.5 s ...
    assert stalled(2.4, y, terms) > 0 and stalled(2.6, y, terms) < 0  # ... a root there
    assert spare_motion(arm, kin, "none", 1.0) is None
    assert spare_motion(arm, kin, "singularity-index", 0.0) is None


def test_option_starts_and_ends_with_the_quintic(arm):
    """The option's rates follow the quintic's speed shape: none at rest, full half way."""
    from reactionless.planning.redundancy import quintic_weight

    w = quintic_weight(2.0, 10.0)
    assert w(2.0) == 0.0 and w(12.0) == 0.0 and w(20.0) == 0.0 and w(1.0) == 0.0
    assert w(7.0) == pytest.approx(1.0)
    s = arm.state(SINGULAR_Q0)
    kin = ZeroMomentumKinematics(arm, s)
    y = kin.initial_vector(s)
    motion = spare_motion(arm, kin, "singularity-index", 1.0, weight=w)
    assert np.all(motion(2.0, y, kin.terms(y)) == 0.0) and motion.calls == 0
    full = spare_motion(arm, kin, "singularity-index", 1.0)(0.0, y, kin.terms(y))
    np.testing.assert_allclose(motion(4.5, y, kin.terms(y)), w(4.5) * full, rtol=1e-12)
