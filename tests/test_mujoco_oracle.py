"""Pinocchio-based reactionless against MuJoCo, loaded from the same URDF text.

Level 1 of the test pyramid: an independent engine. Every quantity is compared in
reactionless's mixed base-velocity convention (the oracle converts MuJoCo's free joint),
at seeded random states with a rotated, moving base.
"""

import sys
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from reactionless import FloatingBaseModel, builtin_model
from reactionless.control import PDController, PointToPoint
from reactionless.dynamics import center_of_mass, equations_of_motion, forward_dynamics
from reactionless.simulation import IntegratorSettings, simulate
from reactionless.validation import (
    MujocoOracle,
    MujocoUnavailable,
    PDGains,
    assert_relative,
    random_state,
)
from reactionless.validation.mujoco import mujoco_body_name

DATA = Path(__file__).parent / "data"
RTOL = 1e-9
N_STATES = 4

ROBOTS = {
    "paper-planar3": lambda: builtin_model("paper-planar3"),
    "satellite-7dof": lambda: builtin_model("satellite-7dof"),
    "arm7": lambda: FloatingBaseModel.from_urdf(DATA / "arm7_satellite.urdf"),
    "branched": lambda: FloatingBaseModel.from_urdf(
        DATA / "branched_satellite.urdf", base_link="satellite"
    ),
    # Rooted at the massless `world` link: MuJoCo must not weld it to its world body.
    "branched-world-root": lambda: FloatingBaseModel.from_urdf(DATA / "branched_satellite.urdf"),
}


@cache
def twin(name):
    model = ROBOTS[name]()
    return model, MujocoOracle(model)


def states(model, seed):
    rng = np.random.default_rng(seed)
    return [random_state(model, rng) for _ in range(N_STATES)]


@pytest.fixture(params=sorted(ROBOTS))
def robot(request):
    return twin(request.param)


def test_mass_matrix_agrees(robot):
    model, oracle = robot
    for s in states(model, 1):
        eom = equations_of_motion(model, s)
        M_mj = oracle.mass_matrix(s)
        assert_relative(eom.mass_matrix, M_mj, RTOL, "mass matrix")
        # The arm block on its own scale (the base block dominates the whole matrix).
        nb = model.nb
        assert_relative(eom.H_m, M_mj[nb:, nb:], RTOL, "H_m")
        assert_relative(eom.H_bm, M_mj[:nb, nb:], RTOL, "H_bm")


def test_bias_forces_agree(robot):
    model, oracle = robot
    for s in states(model, 2):
        eom = equations_of_motion(model, s)
        c_mj = oracle.bias(s)
        assert_relative(eom.bias, c_mj, RTOL, "bias")
        assert_relative(eom.c_m, c_mj[model.nb :], RTOL, "c_m")


def test_accelerations_agree(robot):
    model, oracle = robot
    rng = np.random.default_rng(3)
    for s in states(model, 3):
        tau = 20.0 * rng.standard_normal(model.n)
        a_b, qdd = forward_dynamics(model, s, tau)
        a_b_mj, qdd_mj = oracle.accelerations(s, tau)
        assert_relative(a_b, a_b_mj, RTOL, "base acceleration")
        assert_relative(qdd, qdd_mj, RTOL, "qdd")


def test_accelerations_with_external_wrenches_agree(robot):
    model, oracle = robot
    rng = np.random.default_rng(4)
    for s in states(model, 4)[:2]:
        tau = 5.0 * rng.standard_normal(model.n)
        kw = dict(base_wrench=10.0 * rng.standard_normal(model.nb),
                  ee_wrench=3.0 * rng.standard_normal(6))
        a_b, qdd = forward_dynamics(model, s, tau, **kw)
        a_b_mj, qdd_mj = oracle.accelerations(s, tau, **kw)
        assert_relative(a_b, a_b_mj, RTOL, "base acceleration")
        assert_relative(qdd, qdd_mj, RTOL, "qdd")


def test_state_round_trips_through_mujoco(robot):
    model, oracle = robot
    for s in states(model, 5):
        back = oracle.state_of(oracle.load(s))
        for field in ("base_position", "q", "qd", "base_linear_velocity",
                      "base_angular_velocity"):
            np.testing.assert_allclose(getattr(back, field), getattr(s, field), atol=1e-14)
        # q and -q are the same attitude
        sign = np.sign(back.base_quaternion @ s.base_quaternion)
        np.testing.assert_allclose(sign * back.base_quaternion, s.base_quaternion, atol=1e-14)


def test_mujoco_sees_the_same_bodies(robot):
    model, oracle = robot
    mjm = oracle.mj_model
    assert mjm.body_mass.sum() == pytest.approx(model.total_mass, rel=1e-14)
    assert mjm.nv == model.nb + model.n
    assert mjm.nu == 0  # the oracle's model has no actuators
    base = oracle.mujoco.mj_name2id(mjm, oracle.mujoco.mjtObj.mjOBJ_BODY,
                                    mujoco_body_name(model.base_link))
    for s in states(model, 7)[:2]:
        oracle.evaluate(s)  # runs mj_forward on the oracle's data
        np.testing.assert_allclose(oracle.mj_data.subtree_com[base], center_of_mass(model, s),
                                   atol=1e-12)


@pytest.mark.parametrize("name", ["paper-planar3", "satellite-7dof"])
def test_pd_run_matches_reactionless_rk4(name):
    """The same closed loop, 1 s of RK4 at 1 ms in both engines, from a moving base."""
    model = builtin_model(name)
    rng = np.random.default_rng(6)
    s0 = random_state(model, rng, rate_scale=0.1)
    # gains scaled to each joint's own inertia: 7 rad/s, critically damped (1 for the paper)
    inertia = 1.0 if model.n == 3 else np.diag(equations_of_motion(model, s0).H_m)
    kp, kd = 49.0 * inertia, 14.0 * inertia
    goal = s0.q + 0.5
    oracle = MujocoOracle(model, timestep=1e-3, pd_gains=PDGains(kp, kd))
    run = oracle.simulate_pd(s0, duration=1.0, q_goal=goal)
    ours = simulate(
        model, s0, duration=1.0, output_dt=0.5,
        controller=PDController(lambda t: (goal, np.zeros(model.n)), kp=kp, kd=kd),
        integrator=IntegratorSettings(method="rk4", step=1e-3),
    )
    assert run.steps == 1000 and run.t == pytest.approx(1.0)
    a, b = ours.final_state, run.final_state
    # Both are RK4 at 1 ms; they differ only in how the base attitude is integrated
    # (MuJoCo on SO(3), reactionless on quaternion components), far below 1e-8.
    np.testing.assert_allclose(a.q, b.q, atol=1e-8)
    np.testing.assert_allclose(a.qd, b.qd, atol=1e-8)
    np.testing.assert_allclose(a.base_position, b.base_position, atol=1e-8)
    np.testing.assert_allclose(a.base_linear_velocity, b.base_linear_velocity, atol=1e-8)
    np.testing.assert_allclose(a.base_angular_velocity, b.base_angular_velocity, atol=1e-8)
    sign = np.sign(a.base_quaternion @ b.base_quaternion)
    np.testing.assert_allclose(a.base_quaternion, sign * b.base_quaternion, atol=1e-8)


@pytest.mark.parametrize("name, kind", [("paper-planar3", "cycloidal"),
                                        ("satellite-7dof", "quintic")])
def test_pd_run_with_a_moving_reference_matches_reactionless_rk4(name, kind):
    """Tracking a point-to-point profile, so that the feed-forward ``kd qd_d`` of (14)
    matters: MuJoCo samples the reference at every RK4 stage, as reactionless's RK4
    evaluates its controller, and both engines agree as for a constant goal."""
    model = builtin_model(name)
    rng = np.random.default_rng(6)
    s0 = random_state(model, rng, rate_scale=0.1)
    inertia = 1.0 if model.n == 3 else np.diag(equations_of_motion(model, s0).H_m)
    kp, kd = 49.0 * inertia, 14.0 * inertia
    profile = PointToPoint(s0.q, s0.q + 0.3, 1.0, kind)

    def reference(t):
        q_d, qd_d, _ = profile(t)
        return q_d, qd_d

    oracle = MujocoOracle(model, timestep=1e-3, pd_gains=PDGains(kp, kd))
    run = oracle.simulate_pd(s0, duration=1.0, reference=reference, sample="stage")
    ours = simulate(
        model, s0, duration=1.0, output_dt=0.5,
        controller=PDController(reference, kp=kp, kd=kd),
        integrator=IntegratorSettings(method="rk4", step=1e-3),
    )
    assert run.steps == 1000
    a, b = ours.final_state, run.final_state
    for field in ("q", "qd", "base_position", "base_linear_velocity",
                  "base_angular_velocity"):
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), atol=1e-8,
                                   err_msg=field)
    sign = np.sign(a.base_quaternion @ b.base_quaternion)
    np.testing.assert_allclose(a.base_quaternion, sign * b.base_quaternion, atol=1e-8)


def test_stage_sampling_restores_the_control_callback():
    mujoco = pytest.importorskip("mujoco")
    model = builtin_model("paper-planar3")
    oracle = MujocoOracle(model, timestep=1e-3, pd_gains=PDGains(49.0, 14.0))
    profile = PointToPoint(np.zeros(3), np.ones(3), 0.1)
    oracle.simulate_pd(model.state([0.0, 0.5, 0.5]), duration=0.01,
                       reference=lambda t: profile(t)[:2], sample="stage")
    assert mujoco.get_mjcb_control() is None


def test_pd_with_reference_samples_it_per_step():
    model = builtin_model("paper-planar3")
    oracle = MujocoOracle(model, timestep=1e-3, pd_gains=PDGains(49.0, 14.0))
    s0 = model.state([-1.3, 2.9, 2.6])
    goal = np.array([-1.0, 2.5, 2.0])
    fixed = oracle.simulate_pd(s0, duration=0.2, q_goal=goal)
    held = oracle.simulate_pd(s0, duration=0.2, reference=lambda t: (goal, np.zeros(3)))
    np.testing.assert_array_equal(fixed.final_state.q, held.final_state.q)


def test_diverging_mujoco_run_is_reported(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT on its warning
    model = builtin_model("satellite-7dof")
    # the paper's uniform gains on the 0.016 kg m^2 wrist: kd / I is about 850 1/s, and RK4
    # at 10 ms (stable only up to about 280 1/s) diverges
    oracle = MujocoOracle(model, timestep=1e-2, pd_gains=PDGains(49.0, 14.0))
    s0 = model.neutral_state()
    with pytest.raises(Exception, match="diverged"):
        oracle.simulate_pd(s0, duration=0.05, q_goal=np.full(7, 0.5))


def test_missing_mujoco_gives_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # makes `import mujoco` fail
    with pytest.raises(MujocoUnavailable, match="pip install"):
        MujocoOracle(builtin_model("paper-planar3"))
