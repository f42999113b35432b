"""The strategies on the paper robot (Sec. III-IV), and Algorithm 1's choice by hand.

Runs start from the paper's ``phi = [-1.3, 2.9, 2.6]`` rad towards ``x = [2.8, -0.5]`` m and
are sampled every 0.05 s; each expensive run happens once per session (module fixtures).

* task-space (eq. 15-18) reports ``singular`` with its time, without NaN or exception,
  also with the S watch switched off or the joint-rate watch loosened;
* Algorithm 1, step 5, on hand-made candidates (plain rule, an S floor, an accept screen),
  on the robot for one short window, and its stops (``stalled``, ``captured``);
* hdc switches primitives and does not capture; gjm captures but turns the base; hybrid
  captures, keeps S above its threshold, turns the base far less than gjm and changes its
  angular velocity less than hdc;
* regression values of the hybrid and gjm runs.
"""

from dataclasses import dataclass

import numpy as np
import pytest

from reactionless import builtin_model
from reactionless.dynamics import end_effector_position
from reactionless.planning import RunContext, run_strategy
from reactionless.planning import hdc as hdc_module
from reactionless.planning.common import singularity_of
from reactionless.planning.hdc import Candidate, Screen, Window, choose, hdc_search
from reactionless.planning.kinematics import ZeroMomentumKinematics
from reactionless.planning.primitives import Primitive, primitives
from reactionless.planning.targets import target_vector
from reactionless.planning.task_space import TaskSpaceSettings, task_space_plan

PAPER_Q0 = [-1.3, 2.9, 2.6]  # rad
TARGET = [2.8, -0.5]  # m
CTX = RunContext(tracking="pd", output_dt=0.05)
PAPER_SPEED = 0.4  # rad/s, |zeta_dot| of eq. (13) for hdc and hybrid
TOL = 0.01  # m, the default capture tolerance

ARRAYS = ("t", "base_position", "base_quaternion", "base_linear_velocity",
          "base_angular_velocity", "q", "qd", "tau", "ee_position", "linear_momentum",
          "angular_momentum", "coupling_momentum", "joint_linear_momentum")


@pytest.fixture(scope="module")
def model():
    return builtin_model("paper-planar3")


@pytest.fixture(scope="module")
def start(model):
    return model.state(PAPER_Q0)


def run(model, start, kind, **params):
    return run_strategy(model, start, kind, {"target": TARGET, **params}, CTX)


@pytest.fixture(scope="module")
def gjm(model, start):
    return run(model, start, "gjm")


@pytest.fixture(scope="module")
def task_space(model, start):
    return run(model, start, "task-space", duration=30.0)


@pytest.fixture(scope="module")
def hdc(model, start):
    return run(model, start, "hdc", primitive_speed=PAPER_SPEED)


@pytest.fixture(scope="module")
def hybrid(model, start):
    return run(model, start, "hybrid", primitive_speed=PAPER_SPEED)


def assert_finite(result):
    """No NaN or inf in any recorded array or series."""
    for name in ARRAYS:
        assert np.all(np.isfinite(getattr(result, name))), name
    for key, value in result.series.items():
        assert np.all(np.isfinite(np.asarray(value, dtype=float))), key
    for key, value in result.metrics.items():
        if isinstance(value, float):
            assert np.isfinite(value), key


def max_omega(result, t_max=np.inf):
    """Largest base angular speed, rad/s, up to ``t_max`` s."""
    w = result.base_angular_velocity[result.t <= t_max]
    return float(np.max(np.linalg.norm(w, axis=1)))


# ---------------------------------------------------------------------- task space
def test_task_space_from_the_paper_start_reports_singular_with_its_time(task_space):
    r = task_space
    assert r.status == "singular"
    t_sing = r.info["singular_time_s"]
    assert t_sing is not None and np.isfinite(t_sing) and 0.0 < t_sing < 30.0
    assert r.t[-1] == pytest.approx(t_sing)
    assert "singular" in r.message
    assert not r.metrics["captured"]
    assert_finite(r)
    assert len(r.series["singularity_index"]) == len(r.t)


def test_the_task_space_stop_is_just_before_S_reaches_its_threshold(model, start, task_space):
    """The default run stops at the joint-rate watch; the same plan without it runs on
    for only a few hundredths of a second before S (18) falls to the threshold. There
    the plan's S equals the threshold."""
    target = target_vector(model, TARGET)
    threshold = task_space.info["singularity_threshold"]
    settings = TaskSpaceSettings(T=30.0, settle=5.0, threshold=threshold, gain=1.0,
                                 max_joint_rate=1e3)
    ref = task_space_plan(model, start, target, settings, t0=0.0, knot_dt=0.05)
    assert ref.status == "singular" and "singularity index" in ref.message
    t_sing = task_space.info["singular_time_s"]
    assert 0.0 < ref.t_end - t_sing < 0.2
    kin = ZeroMomentumKinematics(model, start)
    assert singularity_of(model, kin.terms(ref.y[-1])) == pytest.approx(threshold, rel=1e-6)
    # the plan's joint rates run away towards that point (the torques of Fig. 7)
    assert np.abs(ref.yd[-1, 1:]).max() > 10 * np.abs(ref.yd[len(ref.t) // 2, 1:]).max()


def test_task_space_with_the_S_event_reports_that_time(model, start, task_space):
    r = run(model, start, "task-space", duration=30.0, max_joint_rate=1e3)
    assert r.status == "singular" and "singularity index S below" in r.message
    assert r.info["singular_time_s"] > task_space.info["singular_time_s"]
    assert r.info["singular_time_s"] < 30.0
    assert_finite(r)


@pytest.mark.parametrize("max_joint_rate", [2.0, 1e9])
def test_task_space_without_the_S_watch_still_ends_cleanly(model, start, max_joint_rate):
    """threshold = 0 switches the S event off: the joint-rate watch (or, with that
    loosened too, the integrator giving up near S = 0) still ends the run as singular."""
    r = run(model, start, "task-space", duration=30.0, singularity_threshold=0.0,
            max_joint_rate=max_joint_rate)
    assert r.status == "singular"
    assert 0.0 < r.info["singular_time_s"] < 30.0
    if max_joint_rate == 2.0:
        assert "joint rate exceeds" in r.message
    assert_finite(r)


# ---------------------------------------------------------------------- Algorithm 1 by hand
@dataclass
class FakeRun:
    """What :func:`choose` reads of a candidate's run: times, status, states, S."""

    t: np.ndarray
    S: np.ndarray = None
    status: str = "completed"
    model: object = None

    def state(self, k):
        return ("state", k)


def candidate(number, distance, S=None, status="completed"):
    d = np.asarray(distance, dtype=float)
    t = np.arange(len(d), dtype=float)  # 1 s samples
    fake = FakeRun(t, None if S is None else np.asarray(S, float), status)
    return Candidate(Primitive(number, +1, (0, 1)), fake, d, np.zeros((len(d), 3)))


def three_candidates(S_b=None):
    # A reaches 0.6 m at t = 2, B 0.4 m at t = 3, C only moves away (t* = 0)
    return [
        candidate(1, [1.0, 0.8, 0.6, 0.7]),
        candidate(2, [1.0, 0.9, 0.5, 0.4, 0.45], S=S_b),
        candidate(3, [1.0, 1.1, 1.2]),
    ]


def test_choose_takes_the_smallest_closest_approach():
    cands = three_candidates()
    assert [c.best_index for c in cands] == [2, 3, 0]  # t* = argmin of each window
    best = choose(cands)
    assert best.primitive.number == 2
    assert best.best_index == 3 and best.best_distance == 0.4
    assert not best.screened


def test_choose_with_an_S_floor_cuts_a_window(monkeypatch):
    monkeypatch.setattr(hdc_module, "singularity_series", lambda model, res: res.S)
    cands = three_candidates(S_b=[9.0, 9.0, 0.1, 9.0, 9.0])
    for c in cands:
        if c.result.S is None:
            c.result.S = np.full(len(c.distance), 9.0)
    best = choose(cands, Screen(s_floor=1.0))
    # B's window ends before S first drops below the floor (sample 2): its best is 0.9 m
    b = cands[1]
    assert b.usable == 1 and b.best_index == 1 and b.best_distance == 0.9
    assert best.primitive.number == 1 and best.best_index == 2


def test_choose_prefers_accepted_states():
    """Only states at t <= 1 s are accepted: B's is 0.9 m away, A's 0.8 m, so A wins
    at t = 1 s although B comes closest."""
    seen = []

    def accept(state, t):
        seen.append(t)
        return t <= 1.0

    cands = three_candidates()
    best = choose(cands, Screen(accept=accept, every=1.0))
    assert best.primitive.number == 1
    assert best.best_index == 1 and best.best_distance == 0.8 and best.screened
    assert 0.0 not in seen  # the start of a window is never a candidate step


def test_choose_without_an_accepted_state_falls_back_to_the_plain_rule():
    best = choose(three_candidates(), Screen(accept=lambda s, t: False))
    assert best.primitive.number == 2 and best.best_index == 3 and not best.screened


def test_a_captured_candidate_stops_at_its_capture_sample():
    c = candidate(1, [1.0, 0.5, 0.02, 0.01], status="captured")
    assert c.best_index == 3


def test_algorithm_1_on_the_robot_for_one_short_window(model, start):
    """Step 3-5 for all six primitives over 1 s; the choice is the brute-force argmin,
    and hdc_search takes it as its first decision, stopping at t*."""
    target = target_vector(model, TARGET)
    win = Window(model, start, 0.0, 1.0, target=target, speed=PAPER_SPEED, tolerance=TOL,
                 ctx=CTX)
    cands = [win.evolve(p) for p in primitives(3, 1)]
    for c in cands:
        assert c.best_index == int(np.argmin(c.distance))
        assert c.distance[0] == pytest.approx(np.linalg.norm(
            end_effector_position(model, start) - target))
    d_best = [c.distance.min() for c in cands]
    best = choose(cands)
    assert best.best_distance == min(d_best)
    assert best is cands[int(np.argmin(d_best))]
    out = hdc_search(model, start, target, t0=0.0, t_limit=1.0, window=1.0,
                     speed=PAPER_SPEED, tolerance=TOL, min_progress=1e-3, ctx=CTX)
    assert out.decisions[0]["primitive"] == best.primitive.label
    assert out.decisions[0]["distance_m"] == pytest.approx(best.best_distance, rel=1e-9)
    assert out.result.t[-1] == pytest.approx(best.result.t[best.best_index])


def test_hdc_stalls_when_no_primitive_brings_it_closer(model, start):
    r = run(model, start, "hdc", window=0.5, max_time=2.0, min_progress=10.0)
    assert r.status == "stalled"
    assert r.info["planning_steps"] == 0
    assert len(r.t) == 1 and not r.metrics["captured"]
    np.testing.assert_array_equal(r.q[0], PAPER_Q0)


@pytest.mark.parametrize("kind, params", [
    ("hdc", {"window": 1.0, "max_time": 2.0}),
    ("hybrid", {"window": 1.0, "hdc_duration": 2.0, "task_space_duration": 2.0}),
    ("task-space", {"duration": 2.0}),
    ("gjm", {"duration": 2.0}),
])
def test_a_target_within_tolerance_at_the_start_is_captured_at_once(model, start, kind, params):
    ee = end_effector_position(model, start)
    target = [ee[0] + 0.005, ee[1]]  # 5 mm away, inside the 10 mm tolerance
    r = run_strategy(model, start, kind, {"target": target, **params}, CTX)
    assert r.status == "captured", r.message
    assert r.metrics["capture_time_s"] == 0.0
    assert r.metrics["final_position_error_m"] == pytest.approx(0.005, abs=1e-9)
    assert r.t[-1] == 0.0


# ---------------------------------------------------------------------- the paper runs
def test_hdc_switches_primitives_and_does_not_capture(hdc):
    r = hdc
    assert r.status in ("stalled", "timeout")
    assert not r.metrics["captured"]
    assert r.metrics["min_position_error_m"] > TOL
    assert r.info["primitive_switches"] >= 1
    codes = set(np.unique(r.series["primitive"]))
    assert len(codes) >= 2 and 0 not in codes
    # every planning step brings the end-effector closer (Algorithm 1, step 5)
    d = [step["distance_m"] for step in r.info["primitive_sequence"]]
    assert all(b < a for a, b in zip(d[:-1], d[1:], strict=True))
    assert r.info["primitive_speed_rad_s"] == PAPER_SPEED
    assert_finite(r)


def test_gjm_captures_but_turns_the_base(gjm):
    assert gjm.status == "captured"
    assert gjm.metrics["final_position_error_m"] <= TOL * (1 + 1e-9)
    assert gjm.metrics["base_attitude_change_rad"] > 0.05
    assert_finite(gjm)


def test_hybrid_captures_with_S_bounded_away_from_zero(hybrid):
    r = hybrid
    assert r.status == "captured"
    assert r.metrics["final_position_error_m"] <= TOL * (1 + 1e-9)
    assert r.info["hdc_stage_status"] in ("timeout", "stalled")
    assert r.info["stage_switch_time_s"] <= 10.0 + 1e-9
    assert r.info["min_singularity_index"] > r.info["singularity_threshold"] > 0
    assert_finite(r)


def test_hybrid_turns_the_base_ten_times_less_than_gjm(hybrid, gjm):
    assert (hybrid.metrics["base_attitude_change_rad"]
            < 0.1 * gjm.metrics["base_attitude_change_rad"])


def test_hybrid_changes_the_base_angular_velocity_less_than_hdc(hybrid, hdc):
    """The paper's claim 3: about half of HDC's maximum change."""
    key = "max_base_angular_velocity_change_rad_s"
    assert hybrid.metrics[key] < 0.6 * hdc.metrics[key]


def test_reactionless_strategies_keep_the_base_still_where_gjm_does_not(
        gjm, task_space, hdc, hybrid):
    """The plans are exactly reactionless (see test_reference.py); what the base feels
    comes from the PD tracking error. Before its singularity the smooth task-space motion
    keeps it an order of magnitude below gjm's; hybrid and hdc, whose references start each
    window or stage with a jump in joint rate, stay below it by smaller factors (hdc's
    spikes are the paper's claim 1)."""
    w_gjm = max_omega(gjm)
    assert max_omega(task_space, task_space.info["singular_time_s"] - 1.0) < 0.1 * w_gjm
    assert max_omega(hybrid) < 0.3 * w_gjm
    assert max_omega(hdc) < 0.7 * w_gjm
    att = gjm.metrics["base_attitude_change_rad"]
    for r in (task_space, hdc, hybrid):
        assert r.metrics["base_attitude_change_rad"] < 0.2 * att, r.settings["strategy"]


# Regression values: what this code produced when the tests were written (PD gains 49/14,
# DOP853 at its default tolerances, 0.05 s samples). They are not the paper's numbers;
# they catch unintended changes of behaviour. The runs reproduce them to within 3e-5
# relative (the rounding of the pinned digits); with the integrator's tolerances at 1e-9
# or 1e-11 instead of 1e-10 they move by less than 1e-6. Hence REGRESSION_RTOL.
REGRESSION = {
    "hybrid": {"capture_time_s": 18.740, "base_attitude_change_rad": 6.3025e-3,
               "max_base_angular_velocity_change_rad_s": 7.2344e-3},
    "gjm": {"capture_time_s": 18.434, "base_attitude_change_rad": 0.15777},
    "hdc": {"final_position_error_m": 0.33324, "duration_s": 14.85},
    "task-space": {"singular_time_s": 12.750},
}
REGRESSION_RTOL = 1e-4


@pytest.mark.parametrize("kind", sorted(REGRESSION))
def test_regression_values(kind, request):
    r = request.getfixturevalue(kind.replace("-", "_"))
    for key, value in REGRESSION[kind].items():
        assert r.metrics[key] == pytest.approx(value, rel=REGRESSION_RTOL), key
