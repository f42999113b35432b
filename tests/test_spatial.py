"""The 7-DOF spatial arm ``satellite-7dof``: model, primitives, reactionless laws in 3-D.

* the model: masses, inertias, per-joint default gains;
* primitives for n = 7, m = 3: 35 subsets, 70 signed primitives, each a null direction;
* every spatial reactionless kinematic law gives joint rates whose zero-momentum base
  angular velocity is below 1e-12 rad/s (checked with the dynamics layer's base map, not
  with the planner's own kinematics);
* the spatial closed loop agrees with MuJoCo at the default gains.
"""

import numpy as np
import pytest

from reactionless import builtin_model
from reactionless.control import PDController
from reactionless.dynamics import coupling_inertia, equations_of_motion, momentum_base_map
from reactionless.model import default_gains
from reactionless.model.builtin import SATELLITE_7DOF_HOME
from reactionless.planning.kinematics import ZeroMomentumKinematics
from reactionless.planning.primitives import null_direction, primitive_rates, primitives
from reactionless.planning.task_space import task_space_rates
from reactionless.simulation import IntegratorSettings, simulate

HOME = np.array(SATELLITE_7DOF_HOME)


@pytest.fixture(scope="module")
def arm():
    return builtin_model("satellite-7dof")


def spatial_states(model, k, seed=21):
    """``k`` states at rest, joints spread around the home pose, base turned."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(k):
        quat = rng.standard_normal(4)
        out.append(model.state(HOME + 0.6 * rng.standard_normal(model.n),
                               base_quaternion=quat / np.linalg.norm(quat)))
    return out


def base_omega(model, state, qd):
    """Base angular velocity (3,) rad/s that zero momentum gives joint rates ``qd``."""
    return (momentum_base_map(model, state.replace(qd=qd)) @ qd)[3:6]


# ---------------------------------------------------------------------- model
def test_model_is_a_plausible_space_arm(arm):
    assert (arm.kind, arm.n, arm.m, arm.degree_of_redundancy) == ("spatial", 7, 3, 4)
    masses = [inertia.mass for inertia in arm.pin_model.inertias[1:]]
    assert masses[0] == pytest.approx(400.0)
    assert sum(masses[1:]) == pytest.approx(41.0)
    assert all(2.0 <= m <= 10.0 for m in masses[1:])
    H_m = equations_of_motion(arm, arm.state(HOME)).H_m
    assert np.all(np.linalg.eigvalsh(H_m) > 0)
    assert 0.01 < H_m[6, 6] < 0.05  # the wrist roll: a few kg at a few cm radius


def test_default_gains_scale_the_paper_loop_to_each_joint(arm):
    assert default_gains("paper-planar3") == (49.0, 14.0)
    kp, kd = map(np.array, default_gains("satellite-7dof"))
    inertia = np.diag(equations_of_motion(arm, arm.state(HOME)).H_m)
    np.testing.assert_allclose(kp / inertia, 49.0, rtol=5e-3)
    np.testing.assert_allclose(kd / inertia, 14.0, rtol=5e-3)
    # 7 rad/s, critically damped, on every joint
    np.testing.assert_allclose(np.sqrt(kp / inertia), 7.0, rtol=5e-3)


# ---------------------------------------------------------------------- primitives
def test_primitives_for_seven_joints_and_three_constraints(arm):
    prims = primitives(7, 3)
    assert len(prims) == 70
    subsets = {p.joints for p in prims}
    assert len(subsets) == 35 and all(len(j) == 4 for j in subsets)
    assert {p.code for p in prims} == set(range(-35, 0)) | set(range(1, 36))
    # at a generic pose every subset has a one-dimensional null space (at the home pose,
    # with all roll joints at zero, some subsets lose rank and their primitive is off)
    Hbm = coupling_inertia(arm, spatial_states(arm, 1)[0])
    for p in prims:
        c = null_direction(Hbm[:, list(p.joints)])
        assert np.linalg.norm(c) > 1e-3
        assert np.linalg.norm(Hbm[:, list(p.joints)] @ c) < 1e-12 * np.linalg.norm(c)
        qd = primitive_rates(Hbm, p, 0.3)
        assert np.linalg.norm(qd) == pytest.approx(0.3)
        locked = [j for j in range(7) if j not in p.joints]
        assert np.all(qd[locked] == 0.0)


# ---------------------------------------------------------------------- laws
def test_every_primitive_leaves_the_base_attitude_alone(arm):
    for s in spatial_states(arm, 3):
        Hbm = coupling_inertia(arm, s)
        for p in primitives(7, 3):
            qd = primitive_rates(Hbm, p, 0.5)
            assert np.linalg.norm(base_omega(arm, s, qd)) < 1e-12


def test_task_space_law_is_reactionless_with_the_pseudo_inverse(arm):
    """``qd = J_g^+ x_h`` with omega from eq. (16): J_g is 6 x 7, yet H~bm qd = 0."""
    rng = np.random.default_rng(22)
    for s in spatial_states(arm, 4):
        kin = ZeroMomentumKinematics(arm, s)
        terms = kin.terms(kin.initial_vector(s))
        v = 0.05 * rng.standard_normal(3)
        qd, S = task_space_rates(arm, terms, v)
        assert S > 0
        assert np.linalg.norm(base_omega(arm, s, qd)) < 1e-12
        np.testing.assert_allclose((terms.Jg @ qd)[:3], v, atol=1e-12)  # the linear part


# ---------------------------------------------------------------------- MuJoCo
def test_spatial_closed_loop_matches_mujoco_at_the_default_gains(arm):
    pytest.importorskip("mujoco")
    from reactionless.validation import MujocoOracle, PDGains

    kp, kd = map(np.array, default_gains("satellite-7dof"))
    s0 = arm.state(HOME, qd=0.05 * np.ones(7), base_angular_velocity=[0.01, -0.02, 0.005])
    goal = HOME + np.linspace(0.4, -0.4, 7)
    run = MujocoOracle(arm, timestep=1e-3, pd_gains=PDGains(kp, kd)).simulate_pd(
        s0, duration=0.5, q_goal=goal)
    ours = simulate(arm, s0, duration=0.5, output_dt=0.5,
                    controller=PDController(lambda t: (goal, np.zeros(7)), kp=kp, kd=kd),
                    integrator=IntegratorSettings(method="rk4", step=1e-3))
    a, b = ours.final_state, run.final_state
    np.testing.assert_allclose(a.q, b.q, atol=1e-8)
    np.testing.assert_allclose(a.qd, b.qd, atol=1e-8)
    np.testing.assert_allclose(a.base_angular_velocity, b.base_angular_velocity, atol=1e-8)


# ---------------------------------------------------------------------- HDC in 3-D
def test_predictor_keeps_the_primitive_full_dynamics_would_choose(arm):
    """Over one 1 s window the kinematic predictor's 6 include the best of all 70.

    The best in full dynamics as ``hdc_search`` finds it: all 70 screened side by side,
    the contenders confirmed alone (test_system_oracles.py: the same choice as all 70
    evolved one by one)."""
    from reactionless.dynamics import end_effector_position
    from reactionless.planning import RunContext
    from reactionless.planning.hdc import Window

    kp, kd = map(np.array, default_gains("satellite-7dof"))
    ctx = RunContext(tracking="pd", kp=kp, kd=kd, output_dt=0.05)
    s0 = arm.state([0.3, 0.7, -0.4, 1.3, 0.5, 0.8, 0.2])
    target = end_effector_position(arm, s0) + np.array([0.3, 0.0, 0.4])
    prims = primitives(7, 3)
    win = Window(arm, s0, 0.0, 1.0, target=target, speed=0.2, tolerance=0.01, ctx=ctx)
    kept = win.preselect(prims, 6)
    assert len(kept) == 6 and len(set(kept)) == 6
    best = win.confirm(win.evolve_all(prims))
    assert best.primitive in kept


# ---------------------------------------------------------------------- the documented pair
#: A documented start/target pair on satellite-7dof (README, "Spatial arms"): base at rest at
#: the origin, target 0.32 m from the start's tool point.
PAIR_Q0 = [0.3, 0.7, -0.4, 1.3, 0.5, 0.8, 0.2]  # rad
PAIR_TARGET = [1.194, 0.163, -1.328]  # m, inertial frame


@pytest.fixture(scope="module")
def pair_runs(arm):
    from reactionless.planning import RunContext, run_strategy

    kp, kd = map(np.array, default_gains("satellite-7dof"))
    ctx = RunContext(tracking="pd", kp=kp, kd=kd, output_dt=0.05)
    s0 = arm.state(PAIR_Q0)
    common = {"target": PAIR_TARGET, "capture_tolerance": 0.01}
    gjm = run_strategy(arm, s0, "gjm", {**common, "duration": 20.0}, ctx)
    hybrid = run_strategy(arm, s0, "hybrid", {
        **common, "hdc_duration": 15.0, "task_space_duration": 10.0,
        "singularity_measure": "S", "singularity_threshold": 10.0, "primitive_speed": 0.2,
        "preselect": 6}, ctx)
    return gjm, hybrid


def test_hybrid_captures_with_100x_less_base_rotation_than_gjm(pair_runs):
    gjm, hybrid = pair_runs
    assert gjm.status == "captured" and hybrid.status == "captured"
    assert hybrid.metrics["final_position_error_m"] <= 0.01 * (1 + 1e-9)
    ratio = gjm.metrics["base_attitude_change_rad"] / hybrid.metrics["base_attitude_change_rad"]
    assert ratio >= 100.0
    assert hybrid.metrics["min_singularity_index"] >= 10.0
