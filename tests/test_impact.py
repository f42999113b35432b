"""The grasp's impact (``reactionless.dynamics.impact``): a plastic point impact.

Physics checked: the robot and target's linear momentum and angular momentum about the
inertial origin are the same just before and just after; the grasp holds after (the
end-effector point moves with the target's grasp point); the kinetic energy lost is the
closed form ``v_rel^T K^-1 v_rel / 2``; no impulse where nothing moves relative; a target
much heavier than the arm keeps its velocity and imposes it on the grasp point.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from reactionless import ShapeError, builtin_model
from reactionless.dynamics import (
    center_of_mass,
    end_effector_position,
    end_effector_velocity,
    equations_of_motion,
    momentum,
)
from reactionless.dynamics.impact import grasp_impact
from reactionless.validation import random_state

MODELS = ["paper-planar3", "satellite-7dof"]


def _target(model, rng, scale=1.0):
    """A target's mass, inertia, velocity, angular velocity and handle (planar: in-plane)."""
    mass = float(rng.uniform(5.0, 200.0)) * scale
    A = rng.standard_normal((3, 3))
    inertia = (A @ A.T + 3.0 * np.eye(3)) * mass * 0.05
    v, w = 0.05 * rng.standard_normal(3), 0.05 * rng.standard_normal(3)
    r = 0.3 * rng.standard_normal(3)
    if model.kind == "planar":
        v[2] = r[2] = w[0] = w[1] = 0.0
        inertia = np.diag(np.diag(inertia))
    return mass, inertia, v, w, r


def _totals(model, state, mass, inertia, v, w, centre):
    """Linear momentum (3,) and angular momentum about the origin (3,) of robot + target."""
    P, L_G = momentum(model, state)
    L = L_G + np.cross(center_of_mass(model, state), P)
    return P + mass * v, L + inertia @ w + np.cross(centre, mass * v)


def _kinetic(model, state, mass, inertia, v, w):
    qp, vp = model.to_pinocchio(state)
    nu = model.velocity_map(qp) @ vp
    M = equations_of_motion(model, state).mass_matrix
    return 0.5 * nu @ M @ nu + 0.5 * mass * v @ v + 0.5 * w @ inertia @ w


@pytest.mark.parametrize("name", MODELS)
def test_the_impact_conserves_momentum_holds_the_grasp_and_loses_the_closed_form_energy(name):
    model = builtin_model(name)
    rng = np.random.default_rng(51)
    for _ in range(3):
        state = random_state(model, rng)
        mass, inertia, v, w, r = _target(model, rng)
        centre = end_effector_position(model, state) - r  # the handle on the end-effector
        out = grasp_impact(model, state, mass=mass, inertia=inertia, velocity=v,
                           angular_velocity=w, handle=r)
        before = _totals(model, state, mass, inertia, v, w, centre)
        after = _totals(model, out.state, mass, inertia, out.target_velocity,
                        out.target_angular_velocity, centre)
        for a, b in zip(after, before, strict=True):
            np.testing.assert_allclose(a, b, atol=1e-9 * (1.0 + np.abs(b).max()))
        grasp = out.target_velocity + np.cross(out.target_angular_velocity, r)
        np.testing.assert_allclose(end_effector_velocity(model, out.state), grasp, atol=1e-10)
        lost = (_kinetic(model, state, mass, inertia, v, w)
                - _kinetic(model, out.state, mass, inertia, out.target_velocity,
                           out.target_angular_velocity))
        assert out.energy_loss > 0.0
        assert lost == pytest.approx(out.energy_loss, rel=1e-7, abs=1e-12)
        np.testing.assert_array_equal(out.state.q, state.q)  # an instant: nothing moved


@pytest.mark.parametrize("name", MODELS)
def test_a_target_moving_with_the_end_effector_takes_no_impulse(name):
    model = builtin_model(name)
    rng = np.random.default_rng(52)
    state = random_state(model, rng)
    mass, inertia, _, w, r = _target(model, rng)
    v = end_effector_velocity(model, state) - np.cross(w, r)
    out = grasp_impact(model, state, mass=mass, inertia=inertia, velocity=v,
                       angular_velocity=w, handle=r)
    assert np.abs(out.impulse).max() < 1e-9 and out.energy_loss < 1e-12
    np.testing.assert_allclose(out.state.qd, state.qd, atol=1e-9)


def test_a_target_far_heavier_than_the_arm_imposes_its_velocity():
    model = builtin_model("satellite-7dof")
    rng = np.random.default_rng(53)
    state = random_state(model, rng)
    v = np.array([0.02, -0.01, 0.03])
    out = grasp_impact(model, state, mass=1e12, inertia=1e12 * np.eye(3), velocity=v)
    np.testing.assert_allclose(out.target_velocity, v, atol=1e-9)
    np.testing.assert_allclose(end_effector_velocity(model, out.state), v, atol=1e-9)


@settings(max_examples=20, deadline=None, derandomize=True)
@given(st.floats(0.1, 1e4), st.floats(-0.2, 0.2), st.floats(-0.2, 0.2))
def test_the_impact_never_creates_energy(mass, vx, vy):
    model = builtin_model("paper-planar3")
    state = model.state([-1.3, 2.9, 2.6], qd=[0.01, -0.02, 0.03])
    out = grasp_impact(model, state, mass=mass, inertia=np.eye(3) * mass * 0.1,
                       velocity=[vx, vy, 0.0], handle=[0.1, 0.05, 0.0])
    assert out.energy_loss >= 0.0
    assert np.isfinite(out.state.qd).all() and np.isfinite(out.impulse).all()


@pytest.mark.parametrize("kwargs, message", [
    ({"mass": 0.0}, "mass must be positive"),
    ({"mass": float("nan")}, "mass must be positive"),
    ({"inertia": -np.eye(3)}, "positive definite"),
    ({"inertia": np.eye(2)}, r"\(3, 3\)"),
    ({"velocity": [0.0, float("nan"), 0.0]}, "velocity"),
])
def test_bad_target_parameters_are_one_clear_error(kwargs, message):
    model = builtin_model("satellite-7dof")
    args = {"mass": 10.0, "inertia": np.eye(3), "velocity": np.zeros(3), **kwargs}
    with pytest.raises(ShapeError, match=message):
        grasp_impact(model, model.state(np.zeros(model.n)), **args)


def test_a_planar_target_out_of_the_plane_is_refused():
    model = builtin_model("paper-planar3")
    with pytest.raises(ShapeError, match="planar"):
        grasp_impact(model, model.state([-1.3, 2.9, 2.6]), mass=10.0, inertia=np.eye(3),
                     velocity=[0.0, 0.0, 0.1])


def test_a_capture_with_a_target_mass_reports_the_grasps_impact():
    """``capture`` with ``target_mass``: the impact at the capture sample; its relative speed
    is the run's own ``capture_relative_speed_m_s``; without a mass, no impact metrics."""
    from reactionless import ReactionlessError
    from reactionless.planning.base import run_strategy

    model = builtin_model("paper-planar3")
    start = model.state([-1.3, 2.9, 2.6])
    moving = {"target": [2.8, -0.5], "target_velocity": [0.0, 0.005],
              "target_handle": [0.15, 0.0], "target_spin": [0.0, 0.0, 0.02]}
    run = run_strategy(model, start, "capture", {**moving, "target_mass": 50.0,
                                                   "target_inertia": [4.0, 4.0, 6.0]})
    m = run.metrics
    assert run.status == "captured"
    assert m["target_mass_kg"] == 50.0 and m["target_inertia_kg_m2"] == [4.0, 4.0, 6.0]
    assert m["impact_relative_speed_m_s"] == pytest.approx(m["capture_relative_speed_m_s"],
                                                           rel=1e-9)
    assert m["impact_impulse_ns"] > 0 and m["impact_energy_loss_j"] > 0
    # the impulse is at most the target's mass times the relative speed (a lighter arm
    # takes less of it), the energy at most the target's relative kinetic energy
    assert m["impact_impulse_ns"] < 50.0 * m["impact_relative_speed_m_s"]
    assert m["impact_energy_loss_j"] < 0.5 * 50.0 * m["impact_relative_speed_m_s"] ** 2
    assert m["impact_base_angular_velocity_rad_s"] > 1e-9  # the grasp turns the base
    plain = run_strategy(model, start, "capture", moving).metrics
    assert "impact_impulse_ns" not in plain
    with pytest.raises(ReactionlessError, match="target_inertia"):
        run_strategy(model, start, "capture", {**moving, "target_mass": 50.0,
                                               "target_inertia": [1.0, -1.0, 1.0]})
