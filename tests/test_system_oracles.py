"""The ODE right-hand sides, the reference spline, the recording and whole runs against
their plain oracles (tests/oracles/systems.py).

* pieces evaluated at the same inputs (right-hand sides, reference spline, recording, the
  PD law and quaternion kinematics, lone against side by side) agree to round-off;
* whole runs, integrated by the package and by scipy's ``solve_ivp`` on the plain
  right-hand side, agree to the integration tolerance they were asked for (the adaptive
  steps differ once the right-hand sides differ in the last bits);
* planner decisions taken side by side (HDC's screen) are those of the candidates evolved
  one by one.
"""

import dataclasses

import numpy as np
import pytest
from oracles import systems as oracle
from oracles.cases import MODELS, PAPER_Q0, start
from oracles.systems import series_gap

from reactionless import builtin_model
from reactionless.control import PDController, PointToPoint, pd_torques
from reactionless.model import default_gains
from reactionless.planning import RunContext, run_strategy
from reactionless.planning.hdc import Window
from reactionless.planning.kinematics import ZeroMomentumKinematics
from reactionless.planning.primitives import (
    Primitive,
    null_direction,
    primitive_rates,
    primitives,
)
from reactionless.planning.reference import integrate_reference
from reactionless.simulation import ForwardSystem, IntegratorSettings, SimulationResult, simulate
from reactionless.simulation.integrators import NonFiniteState
from reactionless.simulation.system import PrescribedSystem, configuration_rate
from reactionless.validation import random_state


@pytest.fixture(params=MODELS)
def model(request):
    return builtin_model(request.param)


def gains(model):
    kp, kd = default_gains(model.name)
    return np.asarray(kp, float), np.asarray(kd, float)


def one_by_one(monkeypatch):
    """Make every HDC window evolve its candidates alone (no side-by-side screen)."""
    monkeypatch.setattr(Window, "evolve_all",
                        lambda self, prims, screen=None: [self.evolve(p) for p in prims])


# ---------------------------------------------------------------------- same inputs
@pytest.mark.parametrize("wrenches", [False, True])
def test_rhs_equals_the_plain_rhs(model, wrenches):
    rng = np.random.default_rng(7)
    goal = rng.standard_normal(model.n)
    kp, kd = gains(model)
    ctl = PDController(lambda t: (goal, 0.1 * goal), kp, kd)
    kw = {}
    if wrenches:
        kw = {"base_wrench": rng.standard_normal(model.nb), "ee_wrench": rng.standard_normal(6)}
    system = ForwardSystem(model, ctl, **kw)
    for _ in range(10):
        y = system.initial_vector(random_state(model, rng))
        if model.kind == "spatial":
            y[3:7] *= 1.3  # an unnormalised quaternion, as an integrator stage gives
        np.testing.assert_allclose(system(0.3, y), oracle.forward_rhs(system, 0.3, y),
                                   rtol=1e-12, atol=1e-12)


def test_rhs_reports_non_finite_states(model):
    system = ForwardSystem(model, PDController(lambda t: (np.zeros(model.n),) * 2))
    y = system.initial_vector(start(model))
    y[-1] = np.nan
    with pytest.raises(NonFiniteState):
        system(0.0, y)


def test_prescribed_rhs_equals_the_plain_rhs(model):
    s0 = start(model)
    profile = PointToPoint(s0.q, s0.q + 0.4, 2.0, "cycloidal")
    system = PrescribedSystem(model, profile)
    rng = np.random.default_rng(2)
    for t in (0.0, 0.7, 1.9, 2.5):
        qp, vp = model.to_pinocchio(random_state(model, rng))
        y = np.concatenate([qp[: model.nq_base], vp[: model.nb]])
        if model.kind == "spatial":
            y[3:7] *= 0.8
        np.testing.assert_allclose(system(t, y), oracle.prescribed_rhs(model, profile, t, y),
                                   rtol=1e-12, atol=1e-12)
        _, tau = system.base_acceleration_and_torques(t, y)
        np.testing.assert_allclose(tau, oracle.prescribed_accelerations(model, profile, t, y)[3],
                                   rtol=1e-12, atol=1e-10)


def test_configuration_rate_one_and_stacked_equal_the_plain_one(model):
    rng = np.random.default_rng(4)
    Q, V = [], []
    for _ in range(6):
        qp, vp = model.to_pinocchio(random_state(model, rng))
        Q.append(qp)
        V.append(vp + rng.standard_normal(len(vp)))
    Q, V = np.array(Q), np.array(V)
    spatial = model.kind == "spatial"
    stacked = configuration_rate(Q, V, spatial=spatial)
    for k in range(len(Q)):
        plain = oracle.configuration_rate(model, Q[k], V[k])
        np.testing.assert_allclose(configuration_rate(Q[k], V[k], spatial=spatial), plain,
                                   rtol=0, atol=1e-14)
        np.testing.assert_allclose(stacked[k], plain, rtol=0, atol=1e-14)


def test_pd_law_one_and_stacked():
    rng = np.random.default_rng(0)
    kp, kd = rng.uniform(1, 50, 4), 14.0
    q_d, qd_d, q, qd = rng.standard_normal((4, 5, 4))
    stacked = pd_torques(kp, kd, q_d, qd_d, q, qd)
    ctl = PDController(lambda t: (q_d[2], qd_d[2]), kp, kd)
    np.testing.assert_allclose(ctl(0.0, q[2], qd[2]), stacked[2], rtol=0, atol=0)
    np.testing.assert_allclose(stacked, kp * (q_d - q) + kd * (qd_d - qd), rtol=0, atol=0)


def test_reference_spline_equals_the_plain_hermite_formula(model):
    s0 = start(model)
    kin = ZeroMomentumKinematics(model, s0)
    p = primitives(model.n, model.m)[1]
    ref = integrate_reference(kin, kin.initial_vector(s0),
                              lambda t, y, terms: primitive_rates(terms.Hbm, p, 0.4), 0.0, 2.0,
                              knot_dt=0.05)
    times = np.concatenate([np.linspace(-0.5, 2.5, 301), ref.t])
    for t in times:
        for fast, slow in zip(ref.joint(t), oracle.reference_joint(ref, t), strict=True):
            np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-14)
    plain_angles = np.array([oracle.reference_joint(ref, t)[0] for t in times])
    np.testing.assert_allclose(ref.joint_angles(times), plain_angles, rtol=0, atol=1e-14)
    assert ref.coefficients.shape == (len(ref.t) - 1, 4, 2 * model.n)


def test_vectorised_recording_equals_per_sample_recording(model):
    rng = np.random.default_rng(3)
    states = [random_state(model, rng) for _ in range(25)]
    Q = np.array([model.to_pinocchio(s)[0] for s in states])
    V = np.array([model.to_pinocchio(s)[1] for s in states])
    if model.kind == "spatial":
        Q[:, 3:7] *= 1.0 + 1e-3 * rng.standard_normal((len(Q), 1))  # unnormalised
    t = np.arange(len(states)) * 0.1
    tau = rng.standard_normal((len(states), model.n))
    fast = SimulationResult(model, t, Q, V, tau)
    slow = oracle.record(model, t, Q, V, tau)
    assert series_gap(fast, slow) < 1e-12
    np.testing.assert_array_equal(fast.tau, slow.tau)


def test_cached_series_are_the_fresh_ones_after_head_and_with(model):
    """A result's series are computed on demand; ``head`` slices what was cached and
    ``with_`` carries it over, both equal to a result built fresh from the samples."""
    kp, kd = gains(model)
    s0 = start(model)
    goal = s0.q + 0.2
    ctl = PDController(lambda t: (goal, np.zeros(model.n)), kp, kd)
    run = simulate(model, s0, duration=1.0, controller=ctl, output_dt=0.05)
    assert "_derived" not in run.__dict__ and "_mixed" not in run.__dict__
    ee = run.ee_position  # forward kinematics alone
    assert "_derived" not in run.__dict__
    fresh = SimulationResult(model, run.t, run.q_pin, run.v_pin, run.tau)
    assert series_gap(run, fresh) == 0.0
    head = run.head(9)
    assert "_derived" in head.__dict__  # sliced from the cache
    np.testing.assert_array_equal(head.ee_position, ee[:10])
    assert series_gap(head, SimulationResult(model, run.t[:10], run.q_pin[:10],
                                             run.v_pin[:10], run.tau[:10])) == 0.0
    tagged = run.with_(status="captured", info={"x": 1})
    assert tagged.linear_momentum is run.linear_momentum
    assert run.status == "completed" and run.info == {} and tagged.metrics["x"] == 1
    for k in (0, 7, len(run.t) - 1):
        a, b = run.state(k), model.from_pinocchio(run.q_pin[k], run.v_pin[k])
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_allclose(a.base_angular_velocity, run.base_angular_velocity[k],
                                   rtol=0, atol=1e-15)
    with pytest.raises(dataclasses.FrozenInstanceError):
        run.status = "x"


# ---------------------------------------------------------------------- whole runs
@pytest.mark.parametrize("rtol", [1e-10, 1e-7])
def test_forward_runs_agree_to_the_tolerance(model, rtol):
    kp, kd = gains(model)
    s0 = start(model)
    goal = s0.q + np.linspace(0.3, -0.3, model.n)
    ctl = PDController(lambda t: (goal, np.zeros(model.n)), kp, kd)
    settings = IntegratorSettings(rtol=rtol, atol=rtol)
    fast = simulate(model, s0, duration=3.0, controller=ctl, integrator=settings)
    slow = oracle.forward_run(model, s0, ctl, duration=3.0, integrator=settings)
    assert series_gap(fast, slow) < 100 * rtol
    assert fast.status == slow.status


def test_prescribed_and_rk4_runs_agree(model):
    s0 = start(model)
    profile = PointToPoint(s0.q, s0.q + 0.4, 2.0, "cycloidal")
    fast = simulate(model, s0, duration=2.5, prescribed=profile, breakpoints=[2.0])
    slow = oracle.prescribed_run(model, s0, profile, duration=2.5, breakpoints=[2.0])
    assert series_gap(fast, slow) < 1e-8
    kp, kd = gains(model)
    ctl = PDController(lambda t: profile(t)[:2], kp, kd)
    rk4 = IntegratorSettings(method="rk4", step=1e-3)
    fast = simulate(model, s0, duration=1.0, controller=ctl, integrator=rk4)
    slow = oracle.forward_run(model, s0, ctl, duration=1.0, integrator=rk4)
    assert series_gap(fast, slow) < 1e-12


def test_capture_event_on_configurations_equals_the_state_event(model):
    """The capture condition read on Pinocchio configurations stops where the State one
    does: same event time to the tolerance, same status."""
    from reactionless.planning.targets import capture_condition

    kp, kd = gains(model)
    s0 = start(model)
    goal = s0.q + np.linspace(0.3, -0.3, model.n)
    ctl = PDController(lambda t: (goal, np.zeros(model.n)), kp, kd)
    free = simulate(model, s0, duration=3.0, controller=ctl, output_dt=0.5)
    stop = capture_condition(model, free.ee_position[-1], 0.01)
    assert hasattr(stop, "of_configuration")
    kw = dict(duration=5.0, stop_conditions=[stop], stop_statuses=["captured"])
    fast = simulate(model, s0, controller=ctl, **kw)
    slow = oracle.forward_run(model, s0, ctl, **kw)
    assert fast.status == slow.status == "captured"
    assert fast.t[-1] == pytest.approx(slow.t[-1], abs=1e-9)
    assert series_gap(fast, slow) < 1e-8


def test_hdc_candidate_agrees_with_the_plain_candidate():
    from reactionless.planning.targets import capture_condition, ee_distance

    model = builtin_model("paper-planar3")
    s0 = model.state(PAPER_Q0)
    target = np.array([2.8, -0.5, 0.0])
    ctx = RunContext(tracking="pd")
    win = Window(model, s0, 0.0, 2.0, target=target, speed=0.4, tolerance=0.01, ctx=ctx)
    for p in primitives(3, 1):
        fast = win.evolve(p)
        ref = win.reference(p)
        ctl = PDController(lambda t, ref=ref: oracle.reference_joint(ref, t), ctx.kp, ctx.kd)
        slow = oracle.forward_run(model, s0, ctl, duration=2.0, integrator=ctx.integrator,
                                  output_dt=ctx.output_dt,
                                  stop_conditions=[capture_condition(model, target, 0.01)],
                                  stop_statuses=["captured"])
        distance = ee_distance(slow, target)
        np.testing.assert_allclose(fast.distance, distance, rtol=0, atol=1e-9)
        best = int(np.argmin(distance))
        assert fast.best_index == best
        q_ref = np.array([oracle.reference_joint(ref, t)[0] for t in slow.t])
        np.testing.assert_allclose(fast.q_ref, q_ref, rtol=0, atol=1e-9)
        assert series_gap(fast.result.head(fast.best_index), slow.head(best)) < 1e-8


def test_batched_rhs_equals_one_forward_system_per_candidate(model):
    """Lanes at their own times, in any order and any subset, equal one ForwardSystem
    per candidate (before, inside and after the references' knots)."""
    from reactionless.planning.batch import BatchForwardSystem
    from reactionless.planning.hdc import primitive_reference

    s0 = start(model)
    kp, kd = gains(model)
    prims = primitives(model.n, model.m)[:4]
    refs = [primitive_reference(model, s0, 0.0, 1.0, p, speed=0.4, knot_dt=0.05)
            for p in prims]
    batch = BatchForwardSystem(model, refs, kp, kd)
    singles = [ForwardSystem(model, PDController(r.joint, kp, kd)) for r in refs]
    rng = np.random.default_rng(5)
    for lanes in ([0, 1, 2, 3], [2, 0], [3]):
        times = rng.choice([-0.1, 0.0, 0.33, 0.5, 1.0, 1.7], size=len(lanes))
        ys = [singles[b].initial_vector(random_state(model, rng)) for b in lanes]
        if model.kind == "spatial":
            for y in ys:
                y[3:7] *= 1.2
        stacked = batch(times, np.array(ys), np.array(lanes))
        expected = np.array([oracle.forward_rhs(singles[b], t, y)
                             for b, t, y in zip(lanes, times, ys, strict=True)])
        np.testing.assert_allclose(stacked, expected, rtol=1e-11, atol=1e-11)


@pytest.mark.parametrize("name", MODELS)
def test_batched_screen_ranks_as_the_one_by_one_candidates(name):
    """The side-by-side screen of a window against each candidate evolved alone: at the
    run's own tolerance the lanes take the lone runs' steps (same samples to round-off);
    at the screen's looser tolerance the distances agree within the confirmation margin,
    and the confirmed choice is the one-by-one choice."""
    from reactionless.dynamics import end_effector_position
    from reactionless.planning.batch import screen_candidates
    from reactionless.planning.hdc import CONFIRM_MARGIN, choose
    from reactionless.planning.targets import ee_distance

    model = builtin_model(name)
    s0 = start(model)
    kp, kd = gains(model)
    ctx = RunContext(tracking="pd", kp=kp, kd=kd)
    target = end_effector_position(model, s0) + (np.array([0.3, -0.2, 0.0]) if name ==
                                                 "paper-planar3" else np.array([0.2, 0, 0.2]))
    prims = primitives(model.n, model.m)[:6]
    win = Window(model, s0, 0.0, 1.5, target=target, speed=0.3, tolerance=0.01, ctx=ctx)
    batched = win.evolve_all(prims)
    assert all(c.batched for c in batched)
    alone = [win.evolve(p) for p in prims]
    for b, a in zip(batched, alone, strict=True):
        n = min(len(b.distance), len(a.distance))
        np.testing.assert_allclose(b.distance[:n], a.distance[:n], rtol=0,
                                   atol=CONFIRM_MARGIN / 4)
    confirmed = win.confirm(batched)
    assert confirmed.primitive == choose(alone).primitive
    assert confirmed.best_distance == pytest.approx(choose(alone).best_distance, abs=1e-8)
    # at the run's own tolerance, every lane is its lone run
    refs = [c.reference for c in batched]
    screens = {stiff: screen_candidates(model, s0, 0.0, 1.5, refs, kp=kp, kd=kd,
                                        integrator=ctx.integrator, output_dt=ctx.output_dt,
                                        target=target, tolerance=0.01, stiff=stiff)
               for stiff in (False, True)}
    for k, (p, ref) in enumerate(zip(prims, refs, strict=True)):
        lone = win.evolve(p, ref)
        for stiff, atol in ((False, 1e-11), (True, 1e-7)):
            run = screens[stiff][k]
            n = min(len(run.t), len(lone.result.t))
            np.testing.assert_allclose(ee_distance(run, target)[:n], lone.distance[:n],
                                       rtol=0, atol=atol)
        # the recorded torques are the PD law's at the recorded states
        run = screens[False][k]
        refs_at = [oracle.reference_joint(ref, t) for t in run.t]
        expected = pd_torques(kp, kd, np.array([r[0] for r in refs_at]),
                              np.array([r[1] for r in refs_at]), run.q, run.qd)
        np.testing.assert_allclose(run.tau, expected, rtol=1e-9, atol=1e-9)
        # the same steps, up to round-off in the step control of the stiff wrist lanes
        # (satellite-7dof: 2.1 % since a reference's end time has its last rates)
        assert abs(run.n_rhs - lone.result.n_rhs) <= 0.03 * lone.result.n_rhs


@pytest.mark.slow
def test_paper_strategies_agree_with_the_one_by_one_path(monkeypatch):
    """HDC on the paper robot, every window screened side by side, against every
    candidate evolved alone: same choices, same times, metrics equal to the tolerance."""
    model = builtin_model("paper-planar3")
    s0 = model.state(PAPER_Q0)
    params = {"target": [2.8, -0.5], "capture_tolerance": 0.01, "max_time": 20.0}
    ctx = RunContext.for_model(model, tracking="pd")  # the side-by-side PD screen
    fast = run_strategy(model, s0, "hdc", params, ctx)
    one_by_one(monkeypatch)
    slow = run_strategy(model, s0, "hdc", params, ctx)
    seq_f, seq_s = fast.info["primitive_sequence"], slow.info["primitive_sequence"]
    assert [d["primitive"] for d in seq_f] == [d["primitive"] for d in seq_s]
    for a, b in zip(seq_f, seq_s, strict=True):
        assert a["t_best_s"] == pytest.approx(b["t_best_s"], abs=1e-9)
        assert a["distance_m"] == pytest.approx(b["distance_m"], abs=1e-8)
    assert fast.status == slow.status
    for key in ("base_attitude_change_rad", "max_torque_jump_nm", "min_position_error_m"):
        assert fast.metrics[key] == pytest.approx(slow.metrics[key], rel=1e-6, abs=1e-9)


@pytest.mark.slow
def test_spatial_hdc_captures_with_the_one_by_one_choice(monkeypatch):
    """satellite-7dof's documented pair: the last planning step has five candidates whose
    capture events fire, tied at the capture radius to round-off; the screened and the
    one-by-one windows both take the earliest capture (P+12 at 7.23 s) through the same
    steps before."""
    from reactionless.experiments.paper import paper_scenarios

    scenario = paper_scenarios("satellite-7dof")["hdc"]
    fast = scenario.run()
    one_by_one(monkeypatch)
    slow = scenario.run()
    seq_f, seq_s = fast.info["primitive_sequence"], slow.info["primitive_sequence"]
    assert [d["primitive"] for d in seq_f] == [d["primitive"] for d in seq_s]
    assert seq_f[-1]["primitive"] == "P+12"
    assert fast.status == slow.status == "captured"
    assert fast.metrics["capture_time_s"] == pytest.approx(slow.metrics["capture_time_s"],
                                                           abs=1e-8)
    assert fast.metrics["base_attitude_change_rad"] == pytest.approx(
        slow.metrics["base_attitude_change_rad"], rel=1e-6)


def test_fastest_pd_rate_is_the_closed_loops_fastest_mode():
    """The stiffness measure that picks the screen's integrator: the largest eigenvalue of
    the PD loop linearised (finite differences of ForwardSystem, base free) at rest."""
    from reactionless.dynamics import equations_of_motion
    from reactionless.dynamics.eom import free_floating_joint_inertia
    from reactionless.planning.batch import STIFF_SPAN, fastest_pd_rate

    for name in MODELS:
        model = builtin_model(name)
        s0 = start(model)
        kp, kd = gains(model)
        system = ForwardSystem(model, PDController(lambda t, q=s0.q: (q, 0.0 * q),
                                                   kp, kd))
        y0 = system.initial_vector(s0)
        nq = model.pin_model.nq
        cols = [*range(model.nq_base, nq), *range(nq + model.nb, len(y0))]  # q, qd
        J = np.empty((len(cols), len(cols)))
        for j, c in enumerate(cols):
            dy = np.zeros(len(y0))
            dy[c] = 1e-6
            J[:, j] = ((system(0.0, y0 + dy) - system(0.0, y0 - dy)) / 2e-6)[cols]
        fastest = float(np.max(np.abs(np.linalg.eigvals(J))))
        estimate = fastest_pd_rate(model, s0, kd)
        if name == "satellite-7dof":  # overdamped fast modes: eig(S^-1 Kd) is the mode
            assert estimate == pytest.approx(fastest, rel=0.05)
            assert estimate * 5.0 > STIFF_SPAN
        else:  # near-critical modes: the same scale, far from stiff
            assert fastest <= estimate <= 1.5 * fastest
            assert estimate * 5.0 < STIFF_SPAN / 10
        # S is the inverse of the joint block of the inverse mass matrix
        eom = equations_of_motion(model, s0)
        S_inv = np.linalg.inv(eom.mass_matrix)[model.nb :, model.nb :]
        np.testing.assert_allclose(free_floating_joint_inertia(eom) @ S_inv,
                                   np.eye(model.n), rtol=0, atol=1e-9)


def test_a_degenerating_primitive_stops_its_reference_on_both_paths():
    """From the paper's start P-3 runs into a configuration where H~bm^a loses rank (3 s):
    its reference stops there (status degenerate, held after), the same side by side as
    alone; the other lanes run the whole window; the screen handles the shorter knots."""
    from reactionless.planning.batch import BatchForwardSystem, stacked_references
    from reactionless.planning.primitives import DEGENERATE_FRACTION, primitive_reference

    model = builtin_model("paper-planar3")
    s0 = model.state(PAPER_Q0)
    prims = primitives(3, 1)
    kin = ZeroMomentumKinematics(model, s0)
    stacked = stacked_references(kin, s0, 0.0, 5.0, prims, speed=0.4, knot_dt=0.01)
    for p, ref in zip(prims, stacked, strict=True):
        lone = primitive_reference(model, s0, 0.0, 5.0, p, speed=0.4, knot_dt=0.01, kin=kin)
        assert ref.status == lone.status
        np.testing.assert_allclose(ref.t, lone.t, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ref.y, lone.y, rtol=0, atol=1e-9)
    p3 = stacked[prims.index(Primitive(3, -1, (1, 2)))]
    assert p3.status == "degenerate" and 2.5 < p3.t_end < 3.5
    H = kin.terms(p3.y[-1]).Hbm
    c = null_direction(H[:, [1, 2]])
    assert np.linalg.norm(c) == pytest.approx(DEGENERATE_FRACTION * np.linalg.norm(H), rel=1e-3)
    q_end, qd_end = p3.joint(4.0)
    np.testing.assert_allclose(q_end, p3.y[-1, 1:], atol=1e-15)
    np.testing.assert_array_equal(qd_end, 0.0)
    assert all(r.status == "completed" for r in stacked if r is not p3)
    # the screen's per-lane knot ends give each lone reference's spline
    batch = BatchForwardSystem(model, stacked, 49.0, 14.0)
    times = np.array([0.0, 1.234, 3.0, p3.t_end - 1e-4, p3.t_end + 1e-4, 4.9, 6.0])
    for b, ref in enumerate(stacked):
        got = batch.references_at(times, np.full(len(times), b))
        expected = np.array([np.concatenate(oracle.reference_joint(ref, t)) for t in times])
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
