"""Holding a captured target: the rigid grasp's impact and the absorption of its momentum.

Physics checked: the model with a payload welded on has the mass matrix of the robot's
URDF with the same body on a fixed joint (urdfdom's merge, Pinocchio's parse), MuJoCo's
mass matrix and bias forces for that URDF, and the robot's mass matrix plus the body's
kinetic energy; the rigid grasp conserves the linear momentum and
the angular momentum about the inertial origin of robot and target, the target then
moves with the end-effector body, the energy lost is what the kinetic energies say and
never negative; the hold's joints follow the critically damped closed form, the
momentum stays what it was, and the base ends turning at ``I_G^-1 L_G``.
"""

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from reactionless import ModelError, ReactionlessError, ShapeError, builtin_model
from reactionless.dynamics import (
    center_of_mass,
    end_effector_jacobian,
    equations_of_motion,
    momentum,
    weld_impact,
)
from reactionless.model.robot import FloatingBaseModel
from reactionless.planning.absorption import (
    ABSORPTION_METRICS,
    SETTLED_RATE,
    absorb,
    absorption_metrics,
    locked_angular_velocity,
)
from reactionless.validation import random_state

MODELS = ["paper-planar3", "satellite-7dof"]


def _body(model, rng):
    """A target's mass, inertia (inertial axes), velocity, angular velocity, centre offset."""
    mass = float(rng.uniform(5.0, 200.0))
    a, b, c = rng.uniform(0.2, 1.5, 3)  # a box of these sides, turned at random
    R, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    inertia = R @ np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) @ R.T * mass / 12.0
    v, w = 0.05 * rng.standard_normal(3), 0.05 * rng.standard_normal(3)
    c = 0.3 * rng.standard_normal(3)
    if model.kind == "planar":
        v[2] = c[2] = w[0] = w[1] = 0.0
        inertia = np.diag(np.diag(inertia))  # a box turned about z
    return mass, inertia, v, w, c


def _ee_pose(model, state):
    qp, _ = model.to_pinocchio(state)
    data = model.create_data()
    pin.framesForwardKinematics(model.pin_model, data, qp)
    pose = data.oMf[model.ee_frame_id]
    return pose.translation.copy(), pose.rotation.copy()


def _totals(model, state, mass=0.0, inertia=None, v=None, w=None, centre=None):
    """Linear momentum and angular momentum about the origin of a robot (+ a free body)."""
    P, L_G = momentum(model, state)
    L = L_G + np.cross(center_of_mass(model, state), P)
    if mass:
        P, L = P + mass * v, L + inertia @ w + np.cross(centre, mass * v)
    return P, L


def _assert_same(totals, expected, rtol=1e-9):
    """Two (linear, angular) momentum pairs agree to ``rtol`` of the larger entries."""
    for a, b in zip(totals, expected, strict=True):
        np.testing.assert_allclose(a, b, atol=rtol * (1.0 + np.abs(b).max()))


def _grasped(model, seed):
    """The rigid grasp of a random body from a random, slowly moving state of ``model``."""
    rng = np.random.default_rng(seed)
    state = random_state(model, rng, rate_scale=0.2)
    mass, inertia, v, w, c = _body(model, rng)
    p, _ = _ee_pose(model, state)
    return weld_impact(model, state, mass=mass, inertia=inertia, centre=p + c, velocity=v,
                       angular_velocity=w)


def _kinetic(model, state):
    qp, vp = model.to_pinocchio(state)
    return float(pin.computeKineticEnergy(model.pin_model, model.create_data(), qp, vp))


def _payload_urdf_model(model, mass, c, inertia):
    """``model``'s URDF with the body on a fixed joint at the end-effector link, parsed."""
    i, c = inertia.tolist(), c.tolist()
    body = (f'<link name="payload"><inertial><origin xyz="0 0 0"/><mass value="{mass!r}"/>'
            f'<inertia ixx="{i[0][0]!r}" ixy="{i[0][1]!r}" ixz="{i[0][2]!r}" iyy="{i[1][1]!r}" '
            f'iyz="{i[1][2]!r}" izz="{i[2][2]!r}"/></inertial></link>'
            f'<joint name="weld" type="fixed"><parent link="{model.ee_frame}"/>'
            f'<child link="payload"/><origin xyz="{c[0]!r} {c[1]!r} {c[2]!r}"/></joint>')
    urdf = model.urdf.replace("</robot>", body + "</robot>")
    return FloatingBaseModel.from_urdf(urdf, kind=model.kind, base_link=model.base_link,
                                       end_effector=model.ee_frame)


@pytest.mark.parametrize("name", MODELS)
def test_a_payload_has_mujocos_mass_matrix_and_bias_forces(name):
    """MuJoCo, compiled from the URDF with the body on a fixed joint (kept a body of its
    own: no static fusing), against :meth:`FloatingBaseModel.with_payload`."""
    from reactionless.dynamics import equations_of_motion as eom
    from reactionless.validation import assert_relative
    from reactionless.validation.mujoco import MujocoOracle

    model = builtin_model(name)
    rng = np.random.default_rng(60)
    mass, inertia, _, _, c = _body(model, rng)
    held = model.with_payload(mass, c, inertia)
    oracle = MujocoOracle(_payload_urdf_model(model, mass, c, inertia))
    for _ in range(3):
        state = random_state(model, rng)
        assert_relative(eom(held, state).mass_matrix, oracle.mass_matrix(state), 1e-9,
                        "mass matrix")
        assert_relative(eom(held, state).bias, oracle.bias(state), 1e-9, "bias")


@pytest.mark.parametrize("name", MODELS)
def test_a_payload_is_the_urdf_body_on_a_fixed_joint_and_adds_its_kinetic_energy(name):
    model = builtin_model(name)
    rng = np.random.default_rng(61)
    mass, inertia, _, _, c = _body(model, rng)
    held = model.with_payload(mass, c, inertia)
    parsed = _payload_urdf_model(model, mass, c, inertia)
    assert held.total_mass == pytest.approx(model.total_mass + mass, rel=1e-12)
    assert held.n == model.n and held.name.endswith("+payload") and "payload" in held.notes[-1]
    for _ in range(3):
        state = random_state(model, rng)
        M = equations_of_motion(held, state).mass_matrix
        np.testing.assert_allclose(M, equations_of_motion(parsed, state).mass_matrix,
                                   atol=1e-9 * np.abs(M).max())
        # the robot's mass matrix plus the body's: its centre twist is S J nu
        p, R = _ee_pose(model, state)
        r = R @ np.array(c)
        S = np.eye(6)
        S[:3, 3:] = -np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        qp, _ = model.to_pinocchio(state)
        SJ = S @ end_effector_jacobian(model, qp)
        G = np.zeros((6, 6))
        G[:3, :3], G[3:, 3:] = mass * np.eye(3), R @ inertia @ R.T
        rows = [0, 1, 5] if model.kind == "planar" else list(range(6))
        SJ, G = SJ[rows], G[np.ix_(rows, rows)]
        expected = equations_of_motion(model, state).mass_matrix + SJ.T @ G @ SJ
        np.testing.assert_allclose(M, expected, atol=1e-9 * np.abs(M).max())


@pytest.mark.parametrize("mass, centre, inertia, message", [
    (0.0, np.zeros(3), np.eye(3), "mass must be positive"),
    (float("nan"), np.zeros(3), np.eye(3), "mass must be positive"),
    (1.0, [0.0, 0.0], np.eye(3), "centre"),
    (1.0, np.zeros(3), -np.eye(3), "positive definite"),
    (1.0, np.zeros(3), np.diag([1.0, 1.0, 3.0]), "triangle inequality"),
    (1.0, np.zeros(3), np.eye(2), r"\(3, 3\)"),
])
def test_a_bad_payload_is_one_model_error(mass, centre, inertia, message):
    with pytest.raises(ModelError, match=message):
        builtin_model("satellite-7dof").with_payload(mass, centre, inertia)


@pytest.mark.parametrize("name", MODELS)
def test_the_rigid_grasp_conserves_momentum_and_the_target_moves_with_the_hand(name):
    model = builtin_model(name)
    rng = np.random.default_rng(62)
    for _ in range(3):
        state = random_state(model, rng)
        mass, inertia, v, w, c = _body(model, rng)
        p, _ = _ee_pose(model, state)
        out = weld_impact(model, state, mass=mass, inertia=inertia, centre=p + c, velocity=v,
                          angular_velocity=w)
        _assert_same(_totals(out.model, out.state), _totals(model, state, mass, inertia, v, w,
                                                              p + c))
        # the target after: its velocity changed by the impulse, that of the hand's body there
        qp, vp = out.model.to_pinocchio(out.state)
        twist = end_effector_jacobian(model, qp) @ (model.velocity_map(qp) @ vp)
        v_after = v + out.impulse / mass
        w_after = w + np.linalg.solve(inertia, out.moment_impulse) if model.kind == "spatial" \
            else w + np.array([0, 0, out.moment_impulse[2] / inertia[2, 2]])
        np.testing.assert_allclose(twist[:3] + np.cross(twist[3:], c), v_after, atol=1e-10)
        np.testing.assert_allclose(twist[3:] if model.kind == "spatial" else twist[5],
                                   w_after if model.kind == "spatial" else w_after[2], atol=1e-10)
        lost = (_kinetic(model, state) + 0.5 * mass * v @ v + 0.5 * w @ inertia @ w
                - _kinetic(out.model, out.state))
        assert out.energy_loss > 0.0
        assert lost == pytest.approx(out.energy_loss, rel=1e-7, abs=1e-12)
        np.testing.assert_array_equal(out.state.q, state.q)


@pytest.mark.parametrize("name", MODELS)
def test_a_target_moving_with_the_hand_takes_no_impulse(name):
    model = builtin_model(name)
    rng = np.random.default_rng(63)
    state = random_state(model, rng)
    mass, inertia, _, _, c = _body(model, rng)
    p, _ = _ee_pose(model, state)
    qp, vp = model.to_pinocchio(state)
    twist = end_effector_jacobian(model, qp) @ (model.velocity_map(qp) @ vp)
    w = twist[3:].copy()
    v = twist[:3] + np.cross(w, c)
    out = weld_impact(model, state, mass=mass, inertia=inertia, centre=p + c, velocity=v,
                      angular_velocity=w)
    assert np.abs(out.impulse).max() < 1e-9 and np.abs(out.moment_impulse).max() < 1e-9
    assert out.energy_loss < 1e-12
    np.testing.assert_allclose(out.state.qd, state.qd, atol=1e-9)


@settings(max_examples=20, deadline=None, derandomize=True)
@given(st.floats(0.1, 1e4), st.floats(-0.2, 0.2), st.floats(-0.2, 0.2), st.floats(-0.1, 0.1))
def test_the_rigid_grasp_never_creates_energy(mass, vx, vy, wz):
    model = builtin_model("satellite-7dof")
    state = model.state(np.full(model.n, 0.3), qd=np.linspace(-0.02, 0.03, model.n))
    p, _ = _ee_pose(model, state)
    out = weld_impact(model, state, mass=mass, inertia=np.eye(3) * mass * 0.1,
                      centre=p + [0.1, 0.05, 0.0], velocity=[vx, vy, 0.0],
                      angular_velocity=[0.0, 0.0, wz])
    assert out.energy_loss >= 0.0
    assert np.isfinite(out.state.qd).all() and np.isfinite(out.impulse).all()


@pytest.mark.parametrize("kwargs, message", [
    ({"mass": -1.0}, "mass must be positive"),
    ({"inertia": np.diag([1.0, -1.0, 1.0])}, "positive definite"),
    ({"inertia": np.diag([1.0, 1.0, 3.0])}, "triangle inequality"),
    ({"centre": [0.0, float("nan"), 0.0]}, "centre"),
])
def test_bad_rigid_grasp_parameters_are_one_clear_error(kwargs, message):
    model = builtin_model("satellite-7dof")
    args = {"mass": 10.0, "inertia": np.eye(3), "centre": np.zeros(3),
            "velocity": np.zeros(3), **kwargs}
    with pytest.raises(ShapeError, match=message):
        weld_impact(model, model.state(np.zeros(model.n)), **args)


@pytest.mark.parametrize("name", MODELS)
def test_the_hold_is_the_damped_closed_form_and_ends_at_the_locked_stacks_spin(name):
    grasp = _grasped(builtin_model(name), 64)
    frequency = 1.5
    run = absorb(grasp.model, grasp.state, duration=20.0, frequency=frequency, t0=3.0)
    t = run.t - 3.0
    closed = grasp.state.q + grasp.state.qd * (t * np.exp(-frequency * t))[:, None]
    np.testing.assert_allclose(run.q, closed, atol=1e-8)
    _assert_same(_totals(run.model, run.final_state), _totals(grasp.model, grasp.state), 1e-8)
    spin = locked_angular_velocity(run.model, run.final_state)
    np.testing.assert_allclose(run.final_state.base_angular_velocity, spin,
                               atol=1e-7 * np.abs(spin).max())
    m = absorption_metrics(run)
    assert tuple(m) == ABSORPTION_METRICS  # what a capture that did not capture reports as None
    assert m["absorb_status"] == "completed" and m["absorb_duration_s"] == pytest.approx(20.0)
    # |q - q_grasp|' = |qd+| (1 - w t) exp(-w t): below the settled rate from the closed form
    peak = np.abs(grasp.state.qd).max()
    late = t[np.abs(peak * (1 - frequency * t) * np.exp(-frequency * t)) >= SETTLED_RATE][-1]
    assert m["absorb_settle_time_s"] == pytest.approx(late, abs=0.02)
    assert m["locked_angular_velocity_rad_s"] == pytest.approx(
        m["absorb_base_angular_velocity_rad_s"], rel=1e-6)
    assert run.settings["absorption"]["frequency_rad_s"] == frequency


def test_a_hold_within_torque_limits_saturates_says_so_and_keeps_the_momentum():
    grasp = _grasped(builtin_model("satellite-7dof"), 65)
    free = absorb(grasp.model, grasp.state, duration=4.0)
    limit = 0.3 * np.abs(free.tau).max(axis=0)
    run = absorb(grasp.model, grasp.state, duration=4.0, max_torque=limit)
    assert np.all(np.abs(run.tau) <= limit * (1 + 1e-9))
    m = absorption_metrics(run)
    assert m["absorb_torque_saturated"] and m["absorb_saturated_time_s"] > 0.0
    assert not absorption_metrics(free)["absorb_torque_saturated"]
    assert run.settings["absorption"]["max_torque_nm"] == pytest.approx(limit.tolist())
    _assert_same(_totals(run.model, run.final_state), _totals(grasp.model, grasp.state), 1e-8)


def test_the_locked_spin_of_a_rigid_stack_is_its_own_angular_velocity():
    """A system moving as one rigid body (joint rates zero) turns at ``I_G^-1 L_G``."""
    model = builtin_model("satellite-7dof")
    w = np.array([0.03, -0.02, 0.05])
    state = model.state(np.full(model.n, 0.2), base_angular_velocity=w)
    np.testing.assert_allclose(locked_angular_velocity(model, state), w, atol=1e-12)


def test_a_capture_that_holds_its_target_absorbs_its_momentum():
    from reactionless.planning.base import run_strategy

    model = builtin_model("paper-planar3")
    start = model.state([-1.3, 2.9, 2.6])
    moving = {"target": [2.8, -0.5], "target_velocity": [0.0, 0.005],
              "target_handle": [0.15, 0.0], "target_spin": [0.0, 0.0, 0.02],
              "target_mass": 50.0}
    run = run_strategy(model, start, "capture", {**moving, "absorb_duration": 6.0})
    m = run.metrics
    assert run.status == "captured" and run.absorption is not None
    held = run.absorption
    assert held.t[0] == pytest.approx(m["capture_time_s"]) and held.t[-1] == pytest.approx(
        m["capture_time_s"] + 6.0)
    assert held.model.total_mass == pytest.approx(model.total_mass + 50.0)
    assert m["weld_impulse_ns"] > 0 and m["weld_energy_loss_j"] > 0
    assert m["absorb_settle_time_s"] is not None and m["absorb_settle_time_s"] < 6.0
    assert m["absorb_final_joint_rate_rad_s"] < SETTLED_RATE
    # the target's spin and drift end up in the stack's: it turns as the momentum says
    assert m["absorb_base_angular_velocity_rad_s"] == pytest.approx(
        m["locked_angular_velocity_rad_s"], rel=1e-3)  # the joints still settling
    assert m["absorb_base_angular_velocity_rad_s"] > 1e-4
    np.testing.assert_allclose(held.q[0], run.q[np.argmin(np.abs(run.t - held.t[0]))])
    with pytest.raises(ReactionlessError, match="target_mass"):
        run_strategy(model, start, "capture", {"target": [2.8, -0.5], "absorb_duration": 5.0})


def test_the_cli_writes_the_hold_next_to_the_run(tmp_path):
    """``absorb_duration`` in a scenario: ``absorption.csv`` beside ``trajectory.csv`` (its
    state, momentum and torque columns), from the capture to its end; a second run into the
    folder replaces it."""
    import json

    import pandas as pd

    from reactionless.cli import main

    scenario = tmp_path / "hold.toml"
    scenario.write_text('[model]\nbuiltin = "paper-planar3"\n[initial]\nq = [-1.3, 2.9, 2.6]\n'
                        '[strategy]\nkind = "capture"\ntarget = [2.8, -0.5]\n'
                        'target_velocity = [0.0, 0.005]\ntarget_mass = 20.0\n'
                        'absorb_duration = 4.0\n')
    out = tmp_path / "out"
    for _ in range(2):
        assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    run, held = pd.read_csv(out / "trajectory.csv"), pd.read_csv(out / "absorption.csv")
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(held.columns) < set(run.columns) and {"q1", "qd3", "tau2", "base_wz"} < set(held)
    assert held["t"].iloc[0] == pytest.approx(metrics["capture_time_s"])
    assert held["t"].iloc[-1] == pytest.approx(metrics["capture_time_s"] + 4.0)
    assert metrics["absorb_settle_time_s"] is not None
    # read back: the hold on the robot with the target welded on, its momentum kept
    from reactionless.plots import PlotError, plot_result
    from reactionless.report import build_report
    from reactionless.scenario.run_dir import load_run

    loaded = load_run(out).result
    back = loaded.absorption
    assert back is not None and back.model.total_mass == pytest.approx(
        loaded.model.total_mass + 20.0)
    np.testing.assert_allclose(back.t, held["t"].to_numpy())
    _assert_same(_totals(back.model, back.final_state), _totals(back.model, back.state(0)), 1e-8)
    assert len(plot_result(loaded, "hold").axes) == 3
    with pytest.raises(PlotError, match="absorb_duration"):
        plot_result(loaded.with_(absorption=None), "hold")
    assert "Holding the captured target" in build_report(out)
