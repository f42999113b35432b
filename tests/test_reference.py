"""The planners' kinematics (eq. 3-5, 15-18) and their integrated references.

* :class:`ZeroMomentumKinematics` against the dynamics layer (H~bm, J_g, B, end-effector)
  at states with a rotated, displaced base, planar and spatial;
* the task-space law (16), (4): reactionless joint rates that give the requested linear
  velocity of the end-effector;
* the singularity index (18) of the planar robot in closed form;
* an integrated reference against the free-floating dynamics with the joints prescribed
  to follow it (base attitude and end-effector), and its stop events.
"""

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline

from reactionless import builtin_model
from reactionless.dynamics import (
    coupling_inertia,
    end_effector_position,
    generalized_jacobian,
    momentum_base_map,
    task_coupling,
)
from reactionless.planning.common import dependent_rows, independent_rows, singularity_of
from reactionless.planning.kinematics import ZeroMomentumKinematics
from reactionless.planning.primitives import primitive_rates, primitives
from reactionless.planning.reference import integrate_reference
from reactionless.planning.task_space import task_space_rates
from reactionless.simulation import simulate
from reactionless.validation import assert_relative, random_state

PAPER_Q0 = [-1.3, 2.9, 2.6]
MODELS = ["paper-planar3", "satellite-7dof"]


def sample_states(model, seed, k=3):
    """The paper's start (planar) and ``k`` random states with a rotated, displaced base."""
    rng = np.random.default_rng(seed)
    out = [model.state(PAPER_Q0, base_yaw=0.7)] if model.n == 3 else []
    return out + [random_state(model, rng, base_twist=False, rate_scale=0.0) for _ in range(k)]


def terms_at(model, state):
    kin = ZeroMomentumKinematics(model, state)
    return kin, kin.terms(kin.initial_vector(state))


# ---------------------------------------------------------------------- kinematic terms
@pytest.mark.parametrize("name", MODELS)
def test_planner_terms_equal_the_dynamics_layer(name):
    model = builtin_model(name)
    for s in sample_states(model, seed=31):
        assert abs(s.base_rotation[0, 1]) > 1e-3  # the base really is rotated
        _, terms = terms_at(model, s)
        assert_relative(terms.Hbm, coupling_inertia(model, s), 1e-12, "H~bm")
        assert_relative(terms.Jg, generalized_jacobian(model, s), 1e-12, "J_g")
        assert_relative(terms.B, momentum_base_map(model, s), 1e-12, "B")
        # at the start the CoM is where it is, so the end-effector is the true one
        np.testing.assert_allclose(terms.ee, end_effector_position(model, s), atol=1e-12)


def test_planar_reference_vector_is_yaw_then_joints():
    model = builtin_model("paper-planar3")
    s = model.state(PAPER_Q0, base_yaw=-2.5, base_position=[1.0, -2.0, 0.0])
    kin = ZeroMomentumKinematics(model, s)
    np.testing.assert_allclose(kin.initial_vector(s), [-2.5, *PAPER_Q0], atol=1e-14)


@pytest.mark.parametrize("name", MODELS)
def test_planner_end_effector_holds_the_com_in_place(name):
    """Moving the base with the arm fixed moves the CoM; the planner's end-effector puts
    the CoM back where the motion started."""
    model = builtin_model(name)
    s = sample_states(model, seed=32, k=1)[-1]
    kin = ZeroMomentumKinematics(model, s)
    shifted = s.replace(base_position=s.base_position + [0.3, -0.2, 0.0])
    np.testing.assert_allclose(kin.terms(kin.initial_vector(shifted)).ee,
                               end_effector_position(model, s), atol=1e-12)


# ---------------------------------------------------------------------- task-space law
@pytest.mark.parametrize("name", MODELS)
def test_task_space_rates_are_reactionless_and_give_the_velocity(name):
    model = builtin_model(name)
    rng = np.random.default_rng(33)
    ind, dep = independent_rows(model), dependent_rows(model)
    for s in sample_states(model, seed=34):
        _, terms = terms_at(model, s)
        v = 0.1 * rng.standard_normal(len(ind))  # m/s, inertial frame
        qd, S = task_space_rates(model, terms, v)
        assert S > 0 and S == singularity_of(model, terms)
        # eq. (3): zero base angular velocity when the base moves as zero momentum says
        omega = (momentum_base_map(model, s) @ qd)[model.nb - model.m:]
        assert np.linalg.norm(omega) < 1e-12
        assert np.abs(coupling_inertia(model, s) @ qd).max() < 1e-11
        # eq. (4): the end-effector's linear velocity is the requested one ...
        xh = generalized_jacobian(model, s) @ qd
        np.testing.assert_allclose(xh[ind], v, atol=1e-12)
        # ... and its angular velocity the dependent one of eq. (16)
        Hbh = task_coupling(model, s)
        w = -np.linalg.solve(Hbh[:, dep], Hbh[:, ind] @ v)
        np.testing.assert_allclose(xh[dep], w, atol=1e-9 * max(1.0, np.abs(w).max()))


@pytest.mark.parametrize("name", MODELS)
def test_task_space_rates_of_a_stack_are_those_of_each_state(name):
    """Eq. (16), (4) on K configurations at once (the reference's knots in one call): the
    rates and ``S`` of each state alone."""
    model = builtin_model(name)
    rng = np.random.default_rng(35)
    states = sample_states(model, seed=36, k=4)
    kin = ZeroMomentumKinematics(model, states[0])
    Y = np.array([kin.initial_vector(s) for s in states])
    terms = kin.terms(Y)
    v = 0.1 * rng.standard_normal((len(states), len(independent_rows(model))))
    qd, S = task_space_rates(model, terms, v)
    for k, s in enumerate(states):
        qd_k, S_k = task_space_rates(model, terms_at(model, s)[1], v[k])
        np.testing.assert_allclose(qd[k], qd_k, rtol=1e-12, atol=1e-14)
        assert S[k] == pytest.approx(S_k, rel=1e-12)


@pytest.mark.parametrize("kind", ["task-space", "gjm"])
def test_a_reference_whose_law_stacks_is_the_one_evaluated_knot_by_knot(kind):
    """The task-space and GJM laws evaluate the reference's knots in one call: the same
    reference (knots, vectors, rates) as the law called at every knot."""
    from dataclasses import replace

    from reactionless.planning.task_space import TaskSpaceSettings, gjm_law, task_space_law

    model = builtin_model("paper-planar3")
    start, target = model.state(PAPER_Q0), np.array([2.8, -0.5, 0.0])
    if kind == "gjm":
        plan = gjm_law(model, start, target, duration=6.0, settle=1.0, gain=1.0)
    else:
        settings = TaskSpaceSettings(T=6.0, settle=1.0, threshold=0.0, gain=1.0)
        plan = task_space_law(model, start, target, settings, t0=0.0)
    assert plan.stacks
    stacked = plan.reference(knot_dt=0.01)
    alone = replace(plan, stacks=False).reference(knot_dt=0.01)
    assert stacked.status == alone.status and len(stacked.t) > 200
    np.testing.assert_array_equal(stacked.t, alone.t)
    np.testing.assert_array_equal(stacked.y, alone.y)
    np.testing.assert_allclose(stacked.yd, alone.yd, rtol=1e-12, atol=1e-15)


def test_singularity_index_of_the_planar_robot_in_closed_form():
    """S = |H~bh^d| (18) and, by Cramer's rule on H~bh J_g = H~bm,
    |H~bh^d| = |det [J_g,v; H~bm]| / |det J_g|: S vanishes where no reactionless joint
    rate can give some linear velocity of the end-effector."""
    model = builtin_model("paper-planar3")
    states = sample_states(model, seed=35, k=6)
    for s in states:
        _, terms = terms_at(model, s)
        Hbm, Jg = coupling_inertia(model, s), generalized_jacobian(model, s)
        S = singularity_of(model, terms)
        assert S == pytest.approx(abs(task_coupling(model, s)[0, 2]), rel=1e-12)
        cramer = abs(np.linalg.det(np.vstack([Jg[:2], Hbm]))) / abs(np.linalg.det(Jg))
        assert S == pytest.approx(cramer, rel=1e-9)
    # at the paper's start (regression of the built-in model, kg m^2)
    _, terms = terms_at(model, model.state(PAPER_Q0))
    assert singularity_of(model, terms) == pytest.approx(28.84, rel=1e-3)


# ---------------------------------------------------------------------- references
def prescribed(ref, na):
    """Exact joint motion of a reference: its C1 Hermite spline and two derivatives."""
    spline = CubicHermiteSpline(ref.t, ref.y[:, na:], ref.yd[:, na:])
    d1, d2 = spline.derivative(1), spline.derivative(2)
    return lambda t: (spline(t), d1(t), d2(t))


@pytest.mark.parametrize("law_kind", ["primitive", "generic"])
def test_reference_attitude_and_end_effector_match_the_dynamics(law_kind):
    """The planner integrates the base attitude from B and the end-effector from the
    fixed CoM; prescribing its joint motion in the free-floating dynamics gives the same.
    A primitive's reference leaves the base at rest; a generic joint motion turns it."""
    model = builtin_model("paper-planar3")
    s0 = model.state(PAPER_Q0, base_yaw=0.3)
    kin = ZeroMomentumKinematics(model, s0)
    p = primitives(3, 1)[2]  # P+2
    direction = np.array([0.3, -0.2, 0.25])

    def law(t, y, terms):
        if law_kind == "primitive":
            return primitive_rates(terms.Hbm, p, 0.4) * np.sin(t)
        return direction * np.sin(t)

    ref = integrate_reference(kin, kin.initial_vector(s0), law, 0.0, 3.0, knot_dt=0.01)
    assert ref.status == "completed" and ref.t_end == pytest.approx(3.0)
    run = simulate(model, s0, duration=3.0, prescribed=prescribed(ref, kin.na), output_dt=0.5)
    y = np.array([[np.interp(t, ref.t, ref.y[:, i]) for i in range(ref.y.shape[1])]
                  for t in run.t])
    np.testing.assert_allclose(run.base_yaw, y[:, 0], atol=1e-7)
    ee = np.array([kin.terms(yk).ee for yk in y])
    np.testing.assert_allclose(run.ee_position, ee, atol=1e-6)
    turn = np.ptp(run.base_yaw)
    if law_kind == "primitive":
        assert turn < 1e-7 and np.abs(run.base_angular_velocity).max() < 1e-7
    else:
        assert turn > 0.05


def test_reference_stops_at_an_event_and_then_holds():
    model = builtin_model("paper-planar3")
    s0 = model.state(PAPER_Q0)
    kin = ZeroMomentumKinematics(model, s0)
    rates = np.array([0.1, -0.2, 0.3])

    def law(t, y, terms):
        return rates

    def past_joint1(t, y, terms):  # stop when joint 1 has turned by 0.05 rad
        return 0.05 - (y[1] - PAPER_Q0[0])

    ref = integrate_reference(kin, kin.initial_vector(s0), law, 0.0, 2.0, knot_dt=0.1,
                              events=[(past_joint1, "limit", "joint 1 at its limit")])
    assert ref.status == "limit"
    assert ref.t_end == pytest.approx(0.5, abs=1e-9)
    assert "joint 1 at its limit at t = 0.5 s" in ref.message
    q_end, qd_end = ref.joint(ref.t_end + 1.0)  # held, at rest, after its end
    np.testing.assert_allclose(q_end, np.add(PAPER_Q0, 0.5 * rates), atol=1e-9)
    np.testing.assert_array_equal(qd_end, 0.0)
    q_mid, qd_mid = ref.joint(0.25)
    np.testing.assert_allclose(q_mid, np.add(PAPER_Q0, 0.25 * rates), atol=1e-9)
    np.testing.assert_allclose(qd_mid, rates, atol=1e-9)
