"""Computed-torque tracking (control/computed_torque.py), torque limits, the tracking key."""

from __future__ import annotations

import numpy as np
import pytest

from reactionless.control import ComputedTorqueController, torque_limits
from reactionless.errors import ScenarioError
from reactionless.experiments import PAPER_SETUPS
from reactionless.metrics import attitude_change
from reactionless.model import builtin_model
from reactionless.model.robot import FloatingBaseModel
from reactionless.planning import run_strategy
from reactionless.planning.base import RunContext
from reactionless.planning.kinematics import ZeroMomentumKinematics
from reactionless.planning.primitives import (
    BLEND_TIME,
    primitive_rates,
    primitive_reference,
    primitives,
)
from reactionless.planning.tracking import track
from reactionless.scenario import Scenario
from reactionless.simulation import IntegratorSettings, simulate

#: A primitive that moves from each model's paper start, and the run's length (s).
CASES = {"paper-planar3": (0, 2.0), "satellite-7dof": (4, 1.0)}


def _start(name):
    model = builtin_model(name)
    return model, model.state(np.array(PAPER_SETUPS[name].start))


def _on_reference(model, start, ref):
    """``start`` moving with the reference's first rates, at zero momentum."""
    kin = ZeroMomentumKinematics(model, start)
    qd = ref.yd[0, kin.na :]
    twist = kin.terms(ref.y[0]).B @ qd
    if model.kind == "planar":
        lin, ang = [twist[0], twist[1], 0.0], [0.0, 0.0, twist[2]]
    else:
        lin, ang = twist[:3], twist[3:]
    return start.replace(qd=qd, base_linear_velocity=np.array(lin),
                         base_angular_velocity=np.array(ang))


@pytest.mark.parametrize("name", list(CASES))
def test_computed_torque_tracks_a_reactionless_reference_with_the_base_still(name):
    model, start = _start(name)
    k, duration = CASES[name]
    ref = primitive_reference(model, start, 0.0, duration, primitives(model.n, model.m)[k],
                              speed=0.3, knot_dt=0.05)
    assert ref.status == "completed"
    start = _on_reference(model, start, ref)
    runs = {law: track(model, start, ref, t0=0.0, ctx=RunContext.for_model(
        model, tracking=law, output_dt=0.05)) for law in ("computed-torque", "pd")}
    ct, pd = runs["computed-torque"], runs["pd"]
    moved = np.abs(ct.q[-1] - ct.q[0]).max()
    assert moved > 0.05  # the reference moves the arm
    assert np.abs(ct.q - ref.joint_angles(ct.t)).max() < 1e-6
    turn_ct = attitude_change(ct.base_quaternion)
    turn_pd = attitude_change(pd.base_quaternion)
    assert turn_ct < 1e-6
    assert turn_pd > 100 * max(turn_ct, 1e-12)  # PD's tracking error turns the base


def test_a_base_rotation_at_the_start_decays_at_the_rate_k_w():
    model, start = _start("paper-planar3")
    w0 = 0.02  # rad/s about z, joints at rest: not reactionless
    moving = start.replace(base_angular_velocity=np.array([0.0, 0.0, w0]))
    q0, zero = start.q.copy(), np.zeros(model.n)
    k_w = 3.0
    law = ComputedTorqueController(model, lambda t: (q0, zero, zero), k_w=k_w)
    run = simulate(model, moving, duration=1.0, controller=law, output_dt=0.1)
    w = run.base_angular_velocity[:, 2]
    np.testing.assert_allclose(w, w0 * np.exp(-k_w * (run.t - run.t[0])), rtol=1e-7, atol=1e-13)
    assert np.abs(run.qd[-1]).max() > 1e-4  # the joints took the momentum up


def test_torques_saturate_at_the_limit_and_the_run_says_so():
    model, start = _start("paper-planar3")
    params = {"q_final": [-1.0, 2.5, 2.3], "duration": 2.0}
    free = run_strategy(model, start, "joint-trajectory", params,
                        RunContext.for_model(model, output_dt=0.05))
    peak = np.abs(free.tau).max()
    assert free.info["torque_saturated"] is False and free.info["saturated_time_s"] == 0.0
    assert free.info["saturated_samples"] == 0
    for law in ("pd", "computed-torque"):
        limit = 0.5 * peak
        run = run_strategy(model, start, "joint-trajectory", {**params, "tracking": law},
                           RunContext.for_model(model, output_dt=0.05, max_torque=limit))
        assert np.abs(run.tau).max() <= limit * (1 + 1e-12)
        assert np.isclose(np.abs(run.tau).max(), limit)
        m = run.metrics
        assert m["torque_saturated"] is True
        assert 0.0 < m["saturated_time_s"] <= run.t[-1]
        at_limit = np.any(np.abs(run.tau) >= limit * (1 - 1e-9), axis=1)
        assert m["saturated_samples"] == at_limit.sum() > 0
        assert f"({m['saturated_samples']} samples)" in run.message
        assert run.settings["control"]["max_torque_nm"] == [limit] * model.n
        assert run.settings["control"]["law"] == law


def test_torque_limits_come_from_max_torque_or_the_urdf_efforts():
    urdf = builtin_model("paper-planar3")
    assert torque_limits(urdf) is None  # the built-in joints are unlimited (1e10)
    np.testing.assert_array_equal(torque_limits(urdf, [1.0, 2.0, 3.0]), [1.0, 2.0, 3.0])
    with pytest.raises(ScenarioError, match="control.max_torque"):
        torque_limits(urdf, [1.0, 2.0])
    limited = FloatingBaseModel.from_urdf("examples/scenarios/planar_arm.urdf", kind="planar")
    limits = torque_limits(limited)
    np.testing.assert_array_equal(limits, [200.0, 200.0, np.inf])  # the third: continuous


def test_the_tracking_key_round_trips_through_the_resolved_scenario(tmp_path):
    base = {"model": {"builtin": "paper-planar3"}, "initial": {"q": [-1.3, 2.9, 2.6]},
            "strategy": {"kind": "joint-trajectory", "q_final": [-1.0, 2.5, 2.3],
                         "duration": 1.0}}
    default = Scenario.from_dict(base, source="x")
    assert default.resolved()["control"]["tracking"] == "computed-torque"
    assert default.context().tracking == "computed-torque"
    chosen = Scenario.from_dict({**base, "control": {"tracking": "pd", "max_torque": [5, 6, 7]}},
                                source="x")
    path = tmp_path / "scenario.resolved.toml"
    path.write_text(chosen.to_toml())
    again = Scenario.from_toml(path)
    assert again.resolved()["control"] == chosen.resolved()["control"]
    assert again.context().tracking == "pd"
    assert again.context().max_torque == (5.0, 6.0, 7.0)
    with pytest.raises(ScenarioError, match="control.tracking"):
        Scenario.from_dict({**base, "control": {"tracking": "lqr"}}, source="x")


def test_a_blended_primitive_switch_is_reactionless_and_starts_at_the_old_rates():
    model, start = _start("paper-planar3")
    old, new = primitives(model.n, model.m)[0], primitives(model.n, model.m)[2]
    ref = primitive_reference(model, start, 0.0, 1.0, new, speed=0.4, knot_dt=0.01,
                              blend_from=old)
    kin = ZeroMomentumKinematics(model, start)
    Hbm = kin.terms(ref.y[0]).Hbm
    np.testing.assert_allclose(ref.yd[0, 1:], primitive_rates(Hbm, old, 0.4), atol=1e-12)
    after = np.searchsorted(ref.t, BLEND_TIME + 0.05)
    np.testing.assert_allclose(ref.yd[after, 1:], primitive_rates(kin.terms(ref.y[after]).Hbm,
                                                                  new, 0.4), atol=1e-12)
    assert np.abs(ref.y[:, 0] - ref.y[0, 0]).max() < 1e-12  # the base yaw never moves
    # the C2 reference: rates and accelerations continuous through the knots
    for t in (0.25, BLEND_TIME, 0.73):
        e = 1e-6
        (_, v1, a1), (_, v0, a0) = ref.joint_state(t + e), ref.joint_state(t - e)
        assert np.abs(v1 - v0).max() < 1e-5 and np.abs(a1 - a0).max() < 1e-4


def test_computed_torque_rhs_stays_on_the_integrator_tolerance():
    """A looser tolerance changes the tracking only at its own level (no drift)."""
    model, start = _start("paper-planar3")
    ref = primitive_reference(model, start, 0.0, 1.0, primitives(model.n, model.m)[0],
                              speed=0.4, knot_dt=0.05)
    start = _on_reference(model, start, ref)
    ctx = RunContext.for_model(model, output_dt=0.05,
                               integrator=IntegratorSettings(rtol=1e-8, atol=1e-8))
    run = track(model, start, ref, t0=0.0, ctx=ctx)
    assert np.abs(run.q - ref.joint_angles(run.t)).max() < 1e-5
    assert attitude_change(run.base_quaternion) < 1e-7


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("limit", [None, 3.0])
def test_the_laws_accelerations_are_abas_of_its_torques(name, limit):
    """``accelerations_at_state`` (the right-hand side without ABA) equals ABA of
    ``torques_at_state``'s torques; None where a limit clips them; the stacked sample
    torques equal the one-by-one ones."""
    import pinocchio as pin

    model, start = _start(name)
    number, duration = CASES[name]
    ctx = RunContext.for_model(model, max_torque=limit)
    ref = primitive_reference(model, start, 0.0, duration, primitives(model.n, model.m)[number],
                              speed=0.4, knot_dt=ctx.knot_dt)
    law = ctx.controller(model, ref.joint, ref.joint_state)
    rng = np.random.default_rng(3)
    qp0, vp0 = model.to_pinocchio(start)
    data = model.create_data()
    times, Q, V, clipped = [], [], [], 0
    for k in range(12):
        qp = qp0.copy()
        qp[model.nq_base:] += rng.normal(scale=0.05, size=model.n)
        vp = vp0 + rng.normal(scale=0.2 * (1 + 3 * (k % 2)), size=len(vp0))
        t = float(rng.uniform(0.0, duration))
        tau = law.torques_at_state(t, qp, vp)
        f = np.zeros(len(vp))
        f[model.nb:] = tau
        aba = pin.aba(model.pin_model, data, qp, vp, f)
        fast = law.accelerations_at_state(t, qp, vp)
        if limit is not None and np.any(np.abs(tau) >= limit):
            assert fast is None
            clipped += 1
        else:
            np.testing.assert_allclose(fast, aba, rtol=0, atol=1e-10 * (1 + np.abs(aba).max()))
        times.append(t), Q.append(qp), V.append(vp)
    stacked = law.torques_at_states(np.array(times), np.array(Q), np.array(V))
    one = np.array([law.torques_at_state(t, q, v) for t, q, v in zip(times, Q, V, strict=True)])
    np.testing.assert_allclose(stacked, one, rtol=0, atol=1e-10 * (1 + np.abs(one).max()))
    if limit is not None:
        assert clipped > 0
