"""Physics: invariants, closed forms and one algorithm against another (levels 2-4).

* momentum conservation over a 20 s torque-driven run at the default integrator settings;
* joint rates in the reaction null space leave the base attitude alone (eq. 3, 8);
* H~bm of eq. (3) from the blocks of M (eq. 2) equals the one from the centroidal map;
* free-base inverse dynamics and forward dynamics invert each other;
* the Generalized Jacobian (eq. 4) against finite differences of the end-effector pose;
* hypothesis properties of M and of the null space, with pinned examples.
"""

from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from scipy.integrate import simpson

from reactionless import FloatingBaseModel, builtin_model
from reactionless.control import PDController, PointToPoint
from reactionless.dynamics import (
    center_of_mass,
    centroidal_map,
    coupling_derivative,
    coupling_inertia,
    end_effector_pose,
    equations_of_motion,
    forward_dynamics,
    free_base_inverse_dynamics,
    generalized_jacobian,
    momentum,
    momentum_base_map,
    reaction_null_space,
)
from reactionless.math import quat_multiply, skew
from reactionless.simulation import ForwardSystem, simulate
from reactionless.validation import assert_relative, random_state

DATA = Path(__file__).parent / "data"
PAPER_Q0 = np.array([-1.3, 2.9, 2.6])

MODELS = {
    "paper-planar3": lambda: builtin_model("paper-planar3"),
    "satellite-7dof": lambda: builtin_model("satellite-7dof"),
    "arm7": lambda: FloatingBaseModel.from_urdf(DATA / "arm7_satellite.urdf"),
    "branched": lambda: FloatingBaseModel.from_urdf(
        DATA / "branched_satellite.urdf", base_link="satellite"
    ),
}

#: Hypothesis: reproducible (derandomized), no deadline (first calls build models).
PROPERTIES = settings(
    derandomize=True,
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)


@cache
def load(name):
    return MODELS[name]()


@pytest.fixture(params=sorted(MODELS))
def model(request):
    return load(request.param)


def zero_momentum_base_twist(model, state, qd):
    """Mixed base twist (nb,) that makes the total momentum zero, from the blocks of M."""
    eom = equations_of_motion(model, state)
    return -np.linalg.solve(eom.H_b, eom.H_bm @ qd)


def with_base_twist(model, state, twist):
    if model.kind == "planar":
        v, w = [twist[0], twist[1], 0.0], [0.0, 0.0, twist[2]]
    else:
        v, w = twist[:3], twist[3:]
    return state.replace(
        base_linear_velocity=np.asarray(v, float), base_angular_velocity=np.asarray(w, float)
    )


def pd_gains(model, state):
    """The paper's gains for the paper robot; for a spatial arm the same 7 rad/s,
    critically damped law scaled by each joint's own inertia (its wrist is light)."""
    if model.kind == "planar":
        return 49.0, 14.0
    inertia = np.diag(equations_of_motion(model, state).H_m)
    return 49.0 * inertia, 14.0 * inertia


# ---------------------------------------------------------------------- momentum
@pytest.mark.parametrize(
    "name, moving_base",
    [("paper-planar3", False), ("satellite-7dof", False), ("satellite-7dof", True)],
)
def test_momentum_is_conserved_over_a_20s_torque_driven_run(name, moving_base):
    model = load(name)
    rng = np.random.default_rng(11)
    if name == "paper-planar3":
        s0 = model.state(PAPER_Q0)
    else:
        # Away from the shoulder's aligned-axes configuration (q2 = 0), where joints 1 and 3
        # nearly coincide and the PD loop is stiff (DOP853 then needs 10x more steps).
        q0 = np.linspace(0.3, -0.4, model.n)
        s0 = model.state(q0)
        if moving_base:
            s0 = model.state(
                q0,
                qd=0.05 * rng.standard_normal(model.n),
                base_quaternion=[0.1, -0.3, 0.2, 0.9],
                base_linear_velocity=0.05 * rng.standard_normal(3),
                base_angular_velocity=0.02 * rng.standard_normal(3),
            )
    goal = s0.q + np.linspace(0.6, -0.6, model.n)
    ref = PointToPoint(s0.q, goal, 10.0)
    kp, kd = pd_gains(model, s0)
    result = simulate(
        model, s0, duration=20.0, controller=PDController(lambda t: ref(t)[:2], kp=kp, kd=kd)
    )
    assert result.status == "completed"
    assert result.settings["integrator"]["method"] == "dop853"  # the default settings
    # the motion is not trivial: the arm carries momentum that the base must balance
    assert result.metrics["peak_coupling_momentum_nms"] > 0.1
    assert result.metrics["momentum_drift_rel"] < 1e-9
    # the same, computed here from the recorded series
    P, L = result.linear_momentum, result.angular_momentum
    P_scale = max(np.linalg.norm(result.joint_linear_momentum, axis=1).max(),
                  np.linalg.norm(P[0]))
    L_scale = max(np.linalg.norm(result.coupling_momentum, axis=1).max(), np.linalg.norm(L[0]))
    assert np.linalg.norm(P - P[0], axis=1).max() / P_scale < 1e-9
    assert np.linalg.norm(L - L[0], axis=1).max() / L_scale < 1e-9
    # the base position is the integral of the recorded base velocity (Simpson, 10 ms)
    travel = simpson(result.base_linear_velocity, x=result.t, axis=0)
    np.testing.assert_allclose(result.base_position[-1] - result.base_position[0], travel,
                               atol=1e-6)


def test_base_pose_derivative_is_the_mixed_base_twist():
    """Regression: the ODE used Pinocchio's ``data.oMi``, which ``aba`` does not update."""
    model = load("satellite-7dof")
    rng = np.random.default_rng(12)
    system = ForwardSystem(model, lambda t, q, qd: np.zeros(model.n))
    for s in [random_state(model, rng) for _ in range(3)]:
        ydot = system(0.0, system.initial_vector(s))
        np.testing.assert_allclose(ydot[:3], s.base_linear_velocity, atol=1e-13)
        w_quat = np.concatenate([s.base_angular_velocity, [0.0]])
        np.testing.assert_allclose(
            ydot[3:7], 0.5 * quat_multiply(w_quat, s.base_quaternion), atol=1e-13
        )
        np.testing.assert_allclose(ydot[7 : 7 + model.n], s.qd, atol=0)


# ---------------------------------------------------------------------- reaction null space
def test_null_space_joint_rates_leave_the_base_attitude_alone(model):
    rng = np.random.default_rng(13)
    for _ in range(5):
        s = random_state(model, rng, base_twist=False)
        N = reaction_null_space(model, s)
        assert N.shape == (model.n, model.degree_of_redundancy)
        qd = N @ rng.standard_normal(N.shape[1])
        qd /= np.linalg.norm(qd)
        s = s.replace(qd=qd)
        # base twist from zero momentum, two ways: the centroidal map and the blocks of M
        twist_cmm = momentum_base_map(model, s) @ qd
        twist_M = zero_momentum_base_twist(model, s, qd)
        assert np.linalg.norm(twist_cmm[model.nb - model.m :]) < 1e-12  # rad/s
        assert np.linalg.norm(twist_M[model.nb - model.m :]) < 1e-12
        np.testing.assert_allclose(twist_cmm, twist_M, atol=1e-12)
        P, L = momentum(model, with_base_twist(model, s, twist_M))
        assert np.linalg.norm(P) < 1e-10 and np.linalg.norm(L) < 1e-10


def test_rates_outside_the_null_space_do_rotate_the_base(model):
    rng = np.random.default_rng(14)
    s = random_state(model, rng, base_twist=False)
    Hbm = coupling_inertia(model, s)
    qd = Hbm.T @ np.ones(model.m)  # orthogonal to the null space
    twist = momentum_base_map(model, s) @ qd
    assert np.linalg.norm(twist[model.nb - model.m :]) > 1e-6


def test_coupling_inertia_from_the_blocks_of_M(model):
    """H~bm = H_wm - [r_0g]x J_T (eq. 2-3) equals the centroidal-map H~bm."""
    rng = np.random.default_rng(15)
    for _ in range(5):
        s = random_state(model, rng)
        eom = equations_of_motion(model, s)
        w = model.total_mass
        r0g = center_of_mass(model, s) - s.base_position
        if model.kind == "planar":
            J_T = np.vstack([eom.H_bm[:2], np.zeros(model.n)])
            H_wm = eom.H_bm[2:3]
            from_blocks = H_wm - (skew(r0g) @ J_T)[2:3]
            # H_b = [[w E, w r0g^T], [w r0g^, H_w]] restricted to x, y, yaw
            np.testing.assert_allclose(eom.H_b[:2, 2], w * np.array([-r0g[1], r0g[0]]),
                                       rtol=1e-12, atol=1e-12)
        else:
            J_T, H_wm = eom.H_bm[:3], eom.H_bm[3:]
            from_blocks = H_wm - skew(r0g) @ J_T
            np.testing.assert_allclose(eom.H_b[:3, :3], w * np.eye(3), atol=1e-12 * w)
            np.testing.assert_allclose(eom.H_b[3:, :3], w * skew(r0g), atol=1e-10)
            np.testing.assert_allclose(J_T, centroidal_map(model, s)[:3, 6:], atol=1e-12)
        assert_relative(from_blocks, coupling_inertia(model, s), 1e-12, "H~bm")


# ---------------------------------------------------------------------- dynamics
def test_inverse_then_forward_dynamics_round_trip(model):
    rng = np.random.default_rng(16)
    for _ in range(4):
        s = random_state(model, rng)
        qdd = 2.0 * rng.standard_normal(model.n)
        a_b, tau = free_base_inverse_dynamics(model, s, qdd)
        a_b2, qdd2 = forward_dynamics(model, s, tau)
        assert_relative(qdd2, qdd, 1e-9, "qdd")
        assert_relative(a_b2, a_b, 1e-9, "base acceleration")
        # and eq. (1) holds with F_b = 0
        eom = equations_of_motion(model, s)
        lhs = eom.mass_matrix @ np.concatenate([a_b, qdd]) + eom.bias
        np.testing.assert_allclose(lhs[: model.nb], 0.0, atol=1e-9 * np.abs(lhs).max())
        assert_relative(lhs[model.nb :], tau, 1e-9, "tau")


def _advance(model, s, twist, h):
    """The state moved by ``h`` seconds along constant joint rates and base twist."""
    q = s.q + h * s.qd
    if model.kind == "planar":
        yaw = 2 * np.arctan2(s.base_quaternion[2], s.base_quaternion[3]) + h * twist[2]
        return model.state(q, base_position=s.base_position + h * np.r_[twist[:2], 0.0],
                           base_yaw=yaw)
    R = pin.exp3(h * twist[3:]) @ s.base_rotation
    return model.state(q, base_position=s.base_position + h * twist[:3],
                       base_quaternion=pin.Quaternion(R).coeffs())


def test_generalized_jacobian_against_finite_differences(model):
    """x_h_dot = J_g qd (eq. 4) under the zero-momentum base motion."""
    rng = np.random.default_rng(17)
    h = 1e-5
    for _ in range(4):
        s = random_state(model, rng, base_twist=False)
        twist = zero_momentum_base_twist(model, s, s.qd)
        (p1, R1), (p0, R0) = (end_effector_pose(model, _advance(model, s, twist, sign * h))
                              for sign in (1.0, -1.0))
        v = (p1 - p0) / (2 * h)
        w = pin.log3(R1 @ R0.T) / (2 * h)
        xdot = np.r_[v, w] if model.kind != "planar" else np.r_[v[:2], w[2]]
        assert_relative(xdot, generalized_jacobian(model, s) @ s.qd, 1e-7, "x_h_dot")


def test_coupling_derivative_against_central_differences(model):
    """d(H~bm(q) qd)/dq from Pinocchio's derivatives, against central differences of eq. (3).

    At random attitudes and joint angles, one configuration and a stack; the stack's rows
    are the single calls'.
    """
    rng = np.random.default_rng(29)
    states = [random_state(model, rng, base_twist=False) for _ in range(3)]
    h = 1e-6
    for s in states:
        exact = coupling_derivative(model, s, s.qd)
        num = np.column_stack([
            (coupling_inertia(model, model.state(s.q + h * e, base_quaternion=s.base_quaternion))
             - coupling_inertia(model, model.state(s.q - h * e,
                                                   base_quaternion=s.base_quaternion))) @ s.qd
            / (2 * h) for e in np.eye(model.n)])
        assert exact.shape == (len(model.angular_rows), model.n)
        assert_relative(exact, num, 1e-6, "d(H~bm qd)/dq")
    stack = np.stack([model.to_pinocchio(s)[0] for s in states])
    batch = coupling_derivative(model, stack, np.stack([s.qd for s in states]))
    for k, s in enumerate(states):
        np.testing.assert_allclose(batch[k], coupling_derivative(model, s, s.qd), rtol=0,
                                   atol=1e-12)


def test_generalized_jacobian_along_a_prescribed_motion():
    """From rest, prescribed joint motion: the simulated end-effector velocity is J_g qd."""
    model = load("paper-planar3")
    motion = PointToPoint(PAPER_Q0, PAPER_Q0 + [0.4, -0.3, 0.5], 2.0)
    result = simulate(model, model.state(PAPER_Q0), duration=2.0, prescribed=motion,
                      output_dt=1e-3)
    dt = result.t[1] - result.t[0]
    for k in (300, 1000, 1700):
        v = (result.ee_position[k + 1] - result.ee_position[k - 1]) / (2 * dt)
        Jg = generalized_jacobian(model, result.state(k))
        assert_relative(v[:2], (Jg @ result.qd[k])[:2], 1e-5, "end-effector velocity")


# ---------------------------------------------------------------------- properties
angles = st.floats(-np.pi, np.pi, allow_nan=False, allow_infinity=False)
quaternions = st.lists(st.floats(-1, 1, allow_nan=False), min_size=4, max_size=4).filter(
    lambda c: np.linalg.norm(c) > 0.1
)


@PROPERTIES
@given(q=st.lists(angles, min_size=7, max_size=7), quat=quaternions)
@example(q=[0.0] * 7, quat=[0.0, 0.0, 0.0, 1.0])  # stretched arm, identity attitude
@example(q=[np.pi] * 7, quat=[1.0, 0.0, 0.0, 0.0])  # folded, upside down
def test_mass_matrix_is_symmetric_positive_definite(q, quat):
    """M from RNEA columns (``M e_j = rnea(q, 0, e_j)``, both triangles computed, never
    symmetrised) is symmetric, and ``equations_of_motion`` (CRBA's upper triangle,
    mirrored) equals it in the mixed convention."""
    for name in ("satellite-7dof", "branched"):
        model = load(name)
        state = model.state(q, base_quaternion=quat)
        pm, data = model.pin_model, model.pin_model.createData()
        qp, _ = model.to_pinocchio(state)
        zero = np.zeros(pm.nv)
        bias = pin.rnea(pm, data, qp, zero, zero).copy()
        M_pin = np.column_stack([pin.rnea(pm, data, qp, zero, e).copy() - bias
                                 for e in np.eye(pm.nv)])
        scale = np.abs(M_pin).max()
        np.testing.assert_allclose(M_pin, M_pin.T, atol=1e-12 * scale)
        T = model.velocity_map(qp)
        M = equations_of_motion(model, state).mass_matrix
        np.testing.assert_allclose(M, T @ M_pin @ T.T, atol=1e-12 * scale)
        assert np.linalg.eigvalsh(M_pin).min() > 0


@PROPERTIES
@given(q=st.lists(angles, min_size=3, max_size=3),
       z=st.lists(st.floats(-1, 1, allow_nan=False), min_size=2, max_size=2))
@example(q=list(PAPER_Q0), z=[1.0, 0.0])  # the paper's initial configuration
@example(q=[0.0, 0.0, 0.0], z=[0.0, 1.0])  # stretched arm
def test_null_space_property_planar(q, z):
    model = load("paper-planar3")
    _check_null_space(model, model.state(q), np.asarray(z))


@PROPERTIES
@given(q=st.lists(angles, min_size=7, max_size=7),
       z=st.lists(st.floats(-1, 1, allow_nan=False), min_size=7, max_size=7))
@example(q=[0.0] * 7, z=[1.0, 0, 0, 0, 0, 0, 0.5])  # stretched arm: H~bm loses rank
def test_null_space_property_spatial(q, z):
    model = load("satellite-7dof")
    _check_null_space(model, model.state(q), np.asarray(z))


def _check_null_space(model, s, z):
    N = reaction_null_space(model, s)
    Hbm = coupling_inertia(model, s)
    np.testing.assert_allclose(N.T @ N, np.eye(N.shape[1]), atol=1e-12)
    np.testing.assert_allclose(Hbm @ N, 0.0, atol=1e-12 * max(1.0, np.abs(Hbm).max()))
    assert N.shape[1] >= model.degree_of_redundancy  # more where H~bm loses rank
    qd = N @ z[: N.shape[1]]
    twist = momentum_base_map(model, s.replace(qd=qd)) @ qd
    assert np.linalg.norm(twist[model.nb - model.m :]) < 1e-12 * max(1.0, np.linalg.norm(qd))
