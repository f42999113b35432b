"""Moving targets: the Clohessy-Wiltshire motion, a spinning grasp point, and their capture.

The closed forms of :class:`~reactionless.planning.targets.MovingTarget` are checked
against the equations they solve (finite differences of the positions), and capture of a
drifting, an orbiting and a spinning target is checked in full dynamics: captured at the
target's position at that time, the base still.
"""

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from reactionless.cli import main
from reactionless.dynamics import end_effector_position
from reactionless.errors import PlanningError, ShapeError
from reactionless.model import builtin_model
from reactionless.planning.targets import (
    FixedTarget,
    MovingTarget,
    as_target,
    check_reachable,
    moving_target,
)

EXAMPLES = Path(__file__).parents[1] / "examples" / "scenarios"
N_LEO = 1.13e-3  # rad/s, a 400 km orbit
small = st.floats(-0.5, 0.5)
vec = st.tuples(small, small, small).map(np.array)


def _hill_positions(target: MovingTarget, t: np.ndarray) -> np.ndarray:
    """The centre's position in the Hill frame (N, 3): the inertial ones turned back."""
    p = target.position(t) - target._turned_handle(t)[0] - target.origin
    c, s = np.cos(target.orbit_rate * t), np.sin(target.orbit_rate * t)
    return np.stack([c * p[:, 0] + s * p[:, 1], -s * p[:, 0] + c * p[:, 1], p[:, 2]], axis=1)


@settings(max_examples=40, deadline=None)
@given(r0=vec, v0=st.tuples(small, small, small).map(lambda v: 0.01 * np.array(v)),
       n=st.floats(1e-4, 2e-3), t=st.floats(0.0, 2000.0))
def test_clohessy_wiltshire_closed_form_solves_its_equations(r0, v0, n, t):
    """x'' - 3 n^2 x - 2 n y' = 0, y'' + 2 n x' = 0, z'' + n^2 z = 0 in the Hill frame."""
    target = MovingTarget(r0, v0, n)
    h = 0.1  # s: truncation and round-off both below 1e-12 m/s^2
    r = _hill_positions(target, np.array([t - h, t, t + h]) + h)
    d1 = (r[2] - r[0]) / (2 * h)
    d2 = (r[2] - 2 * r[1] + r[0]) / h**2
    x, y, z = r[1]
    # the equations' terms are n^2 |r| and n |v|: agreement to 1e-4 of them
    scale = 1e-4 * (n**2 * np.linalg.norm(r[1]) + n * np.linalg.norm(d1)) + 1e-12
    assert abs(d2[0] - 3 * n**2 * x - 2 * n * d1[1]) < scale
    assert abs(d2[1] + 2 * n * d1[0]) < scale
    assert abs(d2[2] + n**2 * z) < scale


@settings(max_examples=40, deadline=None)
@given(r0=vec, v0=vec.map(lambda v: 0.01 * v), n=st.sampled_from([0.0, 1e-4, N_LEO]),
       handle=vec, spin=vec.map(lambda w: 0.2 * w), t=st.floats(0.0, 300.0))
def test_velocity_is_the_derivative_of_the_position(r0, v0, n, handle, spin, t):
    target = MovingTarget(r0, v0, n, handle, spin, np.array([0.3, -0.2, 0.1]))
    h = 1e-4
    fd = (target.position(t + h) - target.position(t - h)) / (2 * h)
    assert np.allclose(target.velocity(t), fd, atol=1e-7)
    assert np.allclose(target.position(0.0), r0)  # the grasp point at t = 0
    # vectorised over times: the same as one at a time
    ts = np.array([0.0, t, 2 * t])
    assert np.allclose(target.position(ts)[1], target.position(t))
    assert np.allclose(target.velocity(ts)[2], target.velocity(2 * t))


def test_closed_forms_on_named_cases():
    # the drift without an orbit: a straight line
    drift = MovingTarget(np.array([1.0, 2.0, 0.0]), np.array([0.01, -0.02, 0.0]))
    assert np.allclose(drift.position(10.0), [1.1, 1.8, 0.0])
    # at rest on the V-bar (along the orbit, same altitude): at rest in the Hill frame, so
    # in the inertial frame it turns about the origin at the orbit's rate
    vbar = MovingTarget(np.array([0.0, 2.0, 0.0]), np.zeros(3), N_LEO)
    t = 500.0
    angle = N_LEO * t
    assert np.allclose(vbar.position(t), [-2.0 * np.sin(angle), 2.0 * np.cos(angle), 0.0])
    # one orbit later a target above the V-bar by dx has drifted back by 12 pi dx
    # (with vy0 = -2 n dx instead it goes round a closed ellipse)
    dx = 0.1
    above = MovingTarget(np.array([dx, 0.0, 0.0]), np.zeros(3), N_LEO)
    period = 2 * np.pi / N_LEO
    assert np.allclose(_hill_positions(above, np.array([period]))[0],
                       [dx, -12 * np.pi * dx, 0.0], atol=1e-9)
    ellipse = MovingTarget(np.array([dx, 0.0, 0.0]), np.array([0.0, -2.0 * N_LEO * dx, 0.0]),
                           N_LEO)
    assert np.allclose(_hill_positions(ellipse, np.array([period]))[0], [dx, 0, 0], atol=1e-9)
    # a spinning handle: its distance from the centre stays, a quarter turn moves it by 90 deg
    spin = MovingTarget(np.array([1.2, 0.0, 0.0]), np.zeros(3), 0.0, np.array([0.2, 0.0, 0.0]),
                        np.array([0.0, 0.0, 0.1]))
    assert np.allclose(spin.position(np.pi / 2 / 0.1), [1.0, 0.2, 0.0])
    assert np.allclose(spin.velocity(0.0), [0.0, 0.02, 0.0])


def test_moving_target_from_settings():
    model = builtin_model("paper-planar3")
    start = model.state(np.array([-1.3, 2.9, 2.6]))
    point = np.array([2.8, -0.5, 0.0])
    assert isinstance(moving_target(model, start, point), FixedTarget)
    # a handle that does not spin, or spins about itself, does not move
    assert not moving_target(model, start, point, handle=[0.1, 0.0]).moving
    target = moving_target(model, start, point, velocity=[0.0, 0.01], orbit_rate=N_LEO)
    assert target.moving and target.velocity0.tolist() == [0.0, 0.01, 0.0]
    with pytest.raises(ShapeError, match="target_velocity"):
        moving_target(model, start, point, velocity=[0.0, float("nan")])
    with pytest.raises(PlanningError, match="about z only"):
        moving_target(model, start, point, handle=[0.1, 0.0], spin=[0.1, 0.0, 0.0])
    with pytest.raises(PlanningError, match="z = 0"):
        moving_target(model, start, point, velocity=[0.0, 0.0, 0.01])
    assert np.allclose(as_target(point).position(np.array([0.0, 3.0])), [point, point])


def _run(tmp_path, name: str, motion: str) -> dict:
    """The example ``paper_capture.toml`` with the target moving as ``motion`` says."""
    scenario = tmp_path / f"{name}.toml"
    text = (EXAMPLES / "paper_capture.toml").read_text()
    assert "target = [2.8, -0.5]\n" in text
    scenario.write_text(text.replace("target = [2.8, -0.5]\n", f"target = [2.8, -0.5]\n{motion}\n"))
    assert main(["run", str(scenario), "--out", str(tmp_path / name), "--quiet"]) == 0
    return json.loads((tmp_path / name / "metrics.json").read_text())


@pytest.mark.parametrize("name, motion", [
    ("drift", "target_velocity = [-0.005, 0.004]"),
    ("orbit", f"target_velocity = [0.0, 0.01]\ntarget_orbit_rate = {N_LEO}"),
    ("spin", "target_handle = [0.15, 0.0]\ntarget_spin = [0.0, 0.0, 0.03]"),
])
def test_a_moving_target_is_intercepted_with_the_base_still(tmp_path, name, motion):
    m = _run(tmp_path, name, motion)
    assert m["status"] == "captured", m["message"]
    assert m["target_moving"] and m["base_attitude_change_rad"] < 1e-12
    start, at_capture = np.array(m["target_m"]), np.array(m["target_at_capture_m"])
    assert np.linalg.norm(at_capture - start) > 0.05  # it moved on while the arm came
    # the plan aimed where the target would be at its end, not where it started
    assert m["intercept_miss_m"] < m["capture_tolerance_m"] / 10
    assert m["intercept_plans"] <= 3
    assert 0.0 < m["capture_relative_speed_m_s"] < 0.1
    assert m["min_position_error_m"] <= m["capture_tolerance_m"] * (1 + 1e-9)


@pytest.mark.parametrize("name", ["paper-planar3", "satellite-7dof"])
def test_end_effector_velocity_is_the_jacobian_times_the_mixed_velocity(name):
    from reactionless.dynamics import end_effector_jacobian, end_effector_velocity

    model = builtin_model(name)
    rng = np.random.default_rng(3)
    n = model.n
    state = model.state(rng.uniform(-1, 1, n), qd=rng.uniform(-1, 1, n))
    state = state.replace(base_linear_velocity=np.array([0.1, -0.2, 0.0 if n == 3 else 0.3]),
                          base_angular_velocity=np.array([0.0, 0.0, 0.05]) if n == 3
                          else np.array([0.02, -0.01, 0.05]))
    if n == 3:
        nu = np.concatenate([state.base_linear_velocity[:2], state.base_angular_velocity[2:],
                             state.qd])
    else:
        nu = np.concatenate([state.base_linear_velocity, state.base_angular_velocity, state.qd])
    J = end_effector_jacobian(model, state)
    assert np.allclose(end_effector_velocity(model, state), J[:3] @ nu, atol=1e-12)


def test_a_target_of_the_users_own_is_evaluated_at_every_time():
    """An object with only ``position`` and ``velocity`` (no ``moving`` flag) moves: the
    capture condition, the distances and the metrics follow it in time."""
    from reactionless.planning.targets import capture_condition, ee_distance, moves, target_metrics
    from reactionless.simulation import simulate

    class Sliding:
        def position(self, t):
            t = np.asarray(t, dtype=float)
            return np.stack([2.8 + 0.0 * t, -0.5 + 0.1 * t, 0.0 * t], axis=-1)

        def velocity(self, t):
            return np.broadcast_to([0.0, 0.1, 0.0], np.shape(t) + (3,)).copy()

    model = builtin_model("paper-planar3")
    start = model.state(np.array([-1.3, 2.9, 2.6]))
    target = Sliding()
    assert moves(target) and not moves(np.array([2.8, -0.5, 0.0]))
    condition = capture_condition(model, target, 0.01)
    assert condition(0.0, start) != pytest.approx(condition(5.0, start))
    result = simulate(model, start, duration=1.0, output_dt=0.5,
                      controller=lambda t, q, v: np.zeros(3))  # at rest: no torque
    d = ee_distance(result, target)
    ee = result.ee_position
    assert np.allclose(d, np.linalg.norm(ee - target.position(result.t), axis=1))
    m = target_metrics(result, target, 0.01)
    assert m["target_moving"] and m["target_final_m"] == pytest.approx([2.8, -0.4, 0.0])


def _tumbler(spin, inertia=(2.0, 3.0, 5.0)):
    return MovingTarget(point=np.array([1.0, 0.2, 0.1]), velocity0=np.array([0.001, 0, 0]),
                        handle=np.array([0.2, 0.1, -0.05]), spin=np.asarray(spin, dtype=float),
                        inertia=np.asarray(inertia, dtype=float))


def test_a_target_spinning_off_its_principal_axes_tumbles_as_a_free_body():
    """Euler's equations, no torque: its angular momentum (inertial) and kinetic energy
    stay; the grasp point's velocity is its position's derivative; a spin near the
    intermediate axis turns over (the intermediate-axis theorem); the answer at a time does
    not depend on the times asked before."""
    moments = np.array([2.0, 3.0, 5.0])
    w0 = np.array([0.01, 0.3, 0.01])
    target = _tumbler(w0)
    assert target.tumbles
    t = np.linspace(0.0, 250.0, 1001)
    R, w = target.attitude(t)
    body = np.einsum("kji,kj->ki", R, w)
    L = np.einsum("kij,kj->ki", R, moments * body)
    np.testing.assert_allclose(L, np.broadcast_to(moments * w0, L.shape), atol=1e-9)
    energy = 0.5 * np.einsum("ki,ki->k", body, moments * body)
    np.testing.assert_allclose(energy, 0.5 * w0 @ (moments * w0), rtol=1e-9)
    np.testing.assert_allclose(np.einsum("kij,kil->kjl", R, R),
                               np.broadcast_to(np.eye(3), R.shape), atol=1e-9)
    assert body[:, 1].min() < -0.29 and body[:, 1].max() > 0.29  # it turned over
    h = 1e-5
    inner = t[1:-1]
    np.testing.assert_allclose((target.position(inner + h) - target.position(inner - h)) / (2 * h),
                               target.velocity(inner), atol=1e-8)
    later = _tumbler(w0)
    later.position(np.array([450.0, 3.0]))
    assert np.array_equal(later.position(237.3), _tumbler(w0).position(237.3))
    with pytest.raises(PlanningError, match="t = 0"):
        target.position(-1.0)


@pytest.mark.parametrize("spin, inertia", [
    ([0.0, 0.0, 0.05], (2.0, 3.0, 5.0)),  # about a principal axis
    ([0.02, -0.03, 0.05], (4.0, 4.0, 4.0)),  # a sphere
])
def test_a_spin_that_cannot_tumble_is_the_constant_closed_form(spin, inertia):
    steady = MovingTarget(point=np.array([1.0, 0.2, 0.1]), velocity0=np.array([0.001, 0, 0]),
                          handle=np.array([0.2, 0.1, -0.05]), spin=np.asarray(spin, dtype=float))
    target = _tumbler(spin, inertia)
    assert not target.tumbles
    t = np.linspace(0.0, 300.0, 301)
    np.testing.assert_array_equal(target.position(t), steady.position(t))


def test_a_capture_of_a_tumbling_target_grasps_its_handle_with_the_base_still():
    from reactionless.planning.base import run_strategy
    from reactionless.planning.targets import body_motion

    model = builtin_model("satellite-7dof")
    start = model.state([0.0, 0.6, 0.0, -1.2, 0.0, 0.9, 0.0])
    ee = end_effector_position(model, start)
    params = {"target": (ee + [0.25, -0.15, 0.1]).tolist(), "target_handle": [0.12, 0.0, 0.05],
              "target_spin": [0.02, 0.05, 0.01], "target_inertia": [2.0, 3.0, 5.0],
              "target_mass": 40.0}
    run = run_strategy(model, start, "capture", params)
    m = run.metrics
    assert run.status == "captured", run.message
    assert m["target_tumbles"] and m["base_attitude_change_rad"] < 1e-12
    # the impact sees the tumbling body's own angular velocity at the capture, not its start
    target = moving_target(model, start, np.array(params["target"]),
                           handle=params["target_handle"], spin=params["target_spin"],
                           inertia=params["target_inertia"])
    _, w, _, _ = body_motion(target, m["capture_time_s"])
    assert not np.allclose(w, params["target_spin"], atol=1e-4)
    assert m["impact_impulse_ns"] > 0.0


@settings(max_examples=12, deadline=None, derandomize=True)
@given(sides=st.tuples(*[st.floats(0.2, 2.0)] * 3), spin=vec, t=st.floats(0.0, 250.0))
def test_a_tumbling_body_keeps_its_angular_momentum_and_energy(sides, spin, t):
    a, b, c = sides  # a box: its moments always satisfy the triangle inequality
    moments = np.array([b * b + c * c, a * a + c * c, a * a + b * b]) / 12.0
    target = _tumbler(spin, moments)
    R, w = target.attitude(t)
    body = R.T @ w
    np.testing.assert_allclose(R @ (moments * body), moments * spin, atol=1e-9)
    assert 0.5 * body @ (moments * body) == pytest.approx(0.5 * spin @ (moments * spin),
                                                          rel=1e-8, abs=1e-14)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)


def test_a_standoff_point_is_short_of_the_grasp_point_on_the_given_side():
    from reactionless.planning.capture.plans import StandoffTarget

    grasp = MovingTarget(point=np.array([1.0, 0.0, 0.0]), velocity0=np.array([0.0, 0.01, 0.0]))
    aim = StandoffTarget(grasp, 0.05, np.array([0.0, 0.0, 0.0]))
    t = np.array([0.0, 10.0])
    offset = aim.position(t) - grasp.position(t)
    np.testing.assert_allclose(np.linalg.norm(offset, axis=1), 0.05)
    np.testing.assert_allclose(offset[0], [-0.05, 0.0, 0.0])  # towards the side
    np.testing.assert_array_equal(aim.velocity(t), grasp.velocity(t))


def _moving_capture(match: bool, **extra):
    from reactionless.planning.base import run_strategy

    model = builtin_model("paper-planar3")
    start = model.state([-1.3, 2.9, 2.6])
    moving = {"target": [2.8, -0.5], "target_velocity": [0.0, 0.005],
              "target_orbit_rate": N_LEO, "target_handle": [0.15, 0.0],
              "target_spin": [0.0, 0.0, 0.02], "match_velocity": match, **extra}
    return run_strategy(model, start, "capture", moving)


def test_matching_the_grasp_points_velocity_arrives_slower_relative_to_it():
    """``match_velocity``: the plan stops short, the matching stage brings the end-effector
    onto the moving handle at its velocity: the speed relative to it at capture (and the
    grasp's impulse) at most half the at-rest arrival's, the base still."""
    plain, matched = _moving_capture(False, target_mass=50.0), _moving_capture(True,
                                                                             target_mass=50.0)
    a, b = plain.metrics, matched.metrics
    assert plain.status == matched.status == "captured"
    assert b["match_time_s"] is not None and b["match_planned_miss_m"] < 1e-3
    assert b["capture_relative_speed_m_s"] < 0.6 * a["capture_relative_speed_m_s"]
    assert b["impact_impulse_ns"] < a["impact_impulse_ns"]
    assert b["base_attitude_change_rad"] < 1e-12
    # without it, no matching stage; a fixed target never has one
    assert a["match_time_s"] is None and not a["match_velocity"]


def test_the_matching_profile_meets_the_grasp_point_at_its_velocity():
    from reactionless.planning import capture as C

    model = builtin_model("satellite-7dof")
    start = model.state([0.0, 0.6, 0.0, -1.2, 0.0, 0.9, 0.0])
    ee = end_effector_position(model, start)
    target = MovingTarget(point=ee + [0.04, 0.02, -0.01], velocity0=np.array([-0.004, 0.0, 0.0]))
    params = C.CaptureParams(target=target.point.tolist())
    plan = C.plan_matching(model, start, target, params, t0=2.0)
    assert plan.found and plan.miss_m < 1e-3
    prof, kin = plan.profile, plan.profile.kin
    t = 2.0 + prof.t * plan.duration_s
    terms = kin.terms(prof.y)
    gap = np.linalg.norm(terms.ee - target.position(t), axis=1)
    k = int(np.argmin(gap))
    v_ee = terms.Jg[k, :3, :] @ prof.yd[k, kin.na:] / plan.duration_s
    np.testing.assert_allclose(v_ee, target.velocity(t[k]), atol=2e-5)  # 0.4 cm/s target
    assert np.abs(prof.yd[0, kin.na:]).max() / plan.duration_s < 1e-6  # it starts at rest


def test_the_reach_bound_counts_a_slides_travel():
    from reactionless import FloatingBaseModel
    from reactionless.model import planar_chain_urdf

    text = planar_chain_urdf(3).replace(  # the last joint a 0.5 m slide along its link
        '<joint name="joint3" type="revolute"><parent link="link2"/><child link="link3"/>'
        '<origin xyz="1.0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>'
        '<limit lower="-1e10" upper="1e10" effort="1e10" velocity="1e10"/>',
        '<joint name="joint3" type="prismatic"><parent link="link2"/><child link="link3"/>'
        '<origin xyz="1.0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>'
        '<limit lower="0" upper="0.5" effort="100" velocity="0.2"/>')
    model = FloatingBaseModel.from_urdf(text, kind="planar")
    mid = model.state([0.0, 0.0, 0.25])
    # (a joint frame moves with its joint: the slide's is at its position, 2.75 m)
    np.testing.assert_allclose(model.chain_points(mid)[:, 0], [0.5, 1.5, 2.75, 3.75])
    assert model.reach(mid) == pytest.approx(3.25)
    assert model.reach_bound(mid) == pytest.approx(3.5)  # stretched: 1 + 1 + 1.5
    assert model.reach_bound() == pytest.approx(3.5)
    check_reachable(model, mid, np.array([0.5 + 3.45, 0.0, 0.0]))  # within the slide's travel
    with pytest.raises(PlanningError, match="beyond the arm's reach of 3.500 m"):
        check_reachable(model, mid, np.array([0.5 + 3.55, 0.0, 0.0]))
    unbounded = model.with_limits(joint_limits=[[-np.inf, np.inf]] * 3)
    assert unbounded.reach_bound(mid) == np.inf
