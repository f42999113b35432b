"""The ``joint-space`` strategy (eq. 6-7 and the pseudo-inverse of [13]) on its own.

Its planned reference is checked with dynamics functions composed here, not with the
planner's code: at every sample the base angular velocity that zero momentum implies for
the reference's joint rates (``momentum_base_map``, confirmed by ``momentum``) is below
1e-12 rad/s. The reference rates are read back from the recorded PD torque of (14):
``qd_d = qd + (tau - kp (q_d - q)) / kd``. The tracked run brings the independent joints
to ``q_final``, and a motion that drives ``H~bm^d`` to a rank loss stops ``singular``.
"""

import numpy as np
import pytest

from reactionless import builtin_model
from reactionless.dynamics import coupling_inertia, momentum, momentum_base_map
from reactionless.planning import RunContext, run_strategy

PAPER_Q0 = [-1.3, 2.9, 2.6]  # rad
SPATIAL_Q0 = [0.3, 0.5, -0.4, 1.0, 0.2, 0.6, -0.3]  # rad, away from the stretched arm
KP, KD = 49.0, 14.0
# 10 s profile + 5 s settle
CTX = RunContext(tracking="pd", kp=KP, kd=KD, output_dt=0.05, duration=15.0)
OMEGA_TOL = 1e-12  # rad/s


@pytest.fixture(scope="module")
def planar():
    return builtin_model("paper-planar3")


def reference_rates(result, kp, kd):
    """Reference joint rates (K, n) rad/s at the samples, from tau = kp e + kd e_dot."""
    q, qd, tau = result.q, result.qd, result.tau
    return qd + (tau - kp * (result.series["q_ref"] - q)) / kd


def base_angular_velocity(model, q, qd):
    """Base angular velocity (3,) rad/s that zero total momentum gives for ``qd`` at ``q``.

    ``momentum_base_map`` gives the base twist; ``momentum`` of the state with that base
    twist must then vanish (a second Pinocchio algorithm confirms the map).
    """
    state = model.state(q)
    nu_b = momentum_base_map(model, state) @ qd
    if model.nb == 3:
        lin, ang = [nu_b[0], nu_b[1], 0.0], [0.0, 0.0, nu_b[2]]
    else:
        lin, ang = nu_b[:3], nu_b[3:]
    moving = model.state(q, qd=qd, base_linear_velocity=lin, base_angular_velocity=ang)
    P, L = momentum(model, moving)
    scale = model.total_mass * (1.0 + np.abs(qd).max())
    assert np.abs(P).max() < 1e-10 * scale and np.abs(L).max() < 1e-10 * scale
    return np.asarray(ang, dtype=float)


def assert_reactionless_reference(model, result, kp, kd):
    rates = reference_rates(result, kp, kd)
    assert np.abs(rates).max() > 0.05  # the reference moves
    worst = max(np.linalg.norm(base_angular_velocity(model, q, qd))
                for q, qd in zip(result.series["q_ref"], rates, strict=True))
    assert worst < OMEGA_TOL, worst


def test_partition_reference_is_reactionless_and_reaches_q_final(planar):
    q_final = [2.0, 2.0]
    r = run_strategy(planar, planar.state(PAPER_Q0), "joint-space",
                     {"method": "partition", "q_final": q_final, "duration": 10.0}, CTX)
    assert r.status == "completed", r.message
    assert r.info["independent_joints"] == [2, 3]
    assert_reactionless_reference(planar, r, KP, KD)
    np.testing.assert_allclose(r.series["q_ref"][-1, 1:], q_final, atol=1e-6)
    np.testing.assert_allclose(r.q[-1, 1:], q_final, atol=1e-3)  # after 5 s of settling
    # the dependent joint moved as eq. (7) requires, not along a profile of its own
    assert abs(r.q[-1, 0] - PAPER_Q0[0]) > 1e-2


def test_pseudo_inverse_reference_is_reactionless(planar):
    q_final = [-1.0, 2.0, 2.0]
    r = run_strategy(planar, planar.state(PAPER_Q0), "joint-space",
                     {"method": "pseudo-inverse", "q_final": q_final, "duration": 10.0}, CTX)
    assert r.status == "completed", r.message
    assert r.info["method"] == "pseudo-inverse"
    assert_reactionless_reference(planar, r, KP, KD)
    # the projected motion heads for q_final without reaching it
    d0 = np.linalg.norm(np.subtract(PAPER_Q0, q_final))
    assert 0.0 < np.linalg.norm(r.q[-1] - q_final) < 0.5 * d0


def test_partition_stops_where_H_bm_d_loses_rank(planar):
    """Joint 2 dependent: moving joint 3 from 2.6 to 0 rad takes H~bm's joint-2 entry
    through zero (it is -3.56 kg m^2 at the start). With the watch at 0.5 kg m^2 the plan
    stops there with status ``singular``, and the last reference state has
    |H~bm^d| = 0.5 (computed here with ``coupling_inertia``)."""
    threshold = 0.5
    start = planar.state(PAPER_Q0)
    assert abs(coupling_inertia(planar, start)[0, 1]) > 3.0
    r = run_strategy(planar, start, "joint-space",
                     {"method": "partition", "independent": [1, 3], "q_final": [-1.3, 0.0],
                      "duration": 10.0, "singularity_threshold": threshold},
                     RunContext(tracking="pd", kp=KP, kd=KD, output_dt=0.05))
    assert r.status == "singular"
    assert "H~bm^d lost rank" in r.message
    t_sing = r.info["singular_time_s"]
    assert 1.0 < t_sing < 10.0
    assert r.t[-1] == pytest.approx(t_sing)
    H_d = coupling_inertia(planar, planar.state(r.series["q_ref"][-1]))[0, 1]
    assert abs(H_d) == pytest.approx(threshold, rel=1e-6)
    assert np.all(np.isfinite(r.tau)) and np.all(np.isfinite(r.q))


def test_partition_on_the_spatial_arm_is_reactionless():
    model = builtin_model("satellite-7dof")
    ctx = RunContext.for_model(model, tracking="pd", output_dt=0.05, duration=6.0)
    start = model.state(SPATIAL_Q0)
    q_final = np.add(SPATIAL_Q0[3:], 0.3).tolist()
    r = run_strategy(model, start, "joint-space",
                     {"method": "partition", "q_final": q_final, "duration": 4.0}, ctx)
    assert r.status == "completed", r.message
    assert r.info["independent_joints"] == [4, 5, 6, 7]
    assert_reactionless_reference(model, r, np.asarray(ctx.kp), np.asarray(ctx.kd))
    np.testing.assert_allclose(r.q[-1, 3:], q_final, atol=1e-3)
