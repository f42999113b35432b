"""The package's one DOP853 (``reactionless.simulation.dop853``) against scipy's.

* its vendored Butcher tables equal the ones scipy ships, to the last bit;
* a lone run (``integrate(method="dop853")``) takes the steps of scipy's public
  ``solve_ivp(method="DOP853")``: the same evaluations, samples equal to round-off, the
  same event time, on ODEs with closed forms and on a robot's closed loop;
* side by side (``integrate_lanes``) every lane takes its lone run's steps.
"""

import numpy as np
import pytest
from oracles.systems import terminal_events
from scipy.integrate import solve_ivp

from reactionless import builtin_model
from reactionless.control import PDController
from reactionless.model import default_gains
from reactionless.simulation import ForwardSystem, IntegratorSettings, dop853, integrate
from reactionless.simulation.integrators import NonFiniteState, Trajectory
from reactionless.simulation.lanes import integrate_lanes, integrate_lanes_stiff


def forced(t, y):
    """A forced damped oscillator (y0, y1) next to an exponential decay y2 = 2 exp(-t/2)."""
    return np.array([y[1], -4.0 * y[0] - 0.3 * y[1] + np.sin(3.0 * t), -0.5 * y[2]])


def oscillator(t, y):
    """x'' = -4 x: x = cos 2t, v = -2 sin 2t from (1, 0)."""
    return np.array([y[1], -4.0 * y[0]])


def counting(fun):
    calls = [0]

    def counted(t, y):
        calls[0] += 1
        return fun(t, y)

    return counted, calls


def scipy_run(fun, y0, t_out, settings, events=()):
    wrapped = terminal_events(events)
    return solve_ivp(fun, (t_out[0], t_out[-1]), y0, method="DOP853", t_eval=t_out,
                     rtol=settings.rtol, atol=settings.atol, max_step=settings.max_step,
                     events=wrapped or None)


def test_tables_equal_scipys_to_the_last_bit():
    from scipy.integrate._ivp import dop853_coefficients as co

    for name in ("C", "A", "B", "E3", "E5", "D"):
        ours, theirs = getattr(dop853, name), getattr(co, name)
        assert ours.shape == theirs.shape, name
        assert np.array_equal(ours.view(np.int64), theirs.view(np.int64)), name
    assert (dop853.N_STAGES, dop853.N_STAGES_EXTENDED, dop853.INTERPOLATOR_POWER) == (
        co.N_STAGES, co.N_STAGES_EXTENDED, co.INTERPOLATOR_POWER)


@pytest.mark.parametrize("fun, y0, exact", [
    (oscillator, [1.0, 0.0], lambda t: np.stack([np.cos(2 * t), -2 * np.sin(2 * t)], 1)),
    (forced, [1.0, 0.0, 2.0], None),
])
@pytest.mark.parametrize("settings", [IntegratorSettings(rtol=1e-10, atol=1e-10),
                                      IntegratorSettings(rtol=1e-6, atol=1e-8, max_step=0.05),
                                      IntegratorSettings(rtol=1e-3, atol=1e-6)])
def test_dop853_takes_scipys_steps(fun, y0, exact, settings):
    y0 = np.array(y0)
    t_out = np.linspace(0.0, 6.0, 61)
    ours_fun, ours_calls = counting(fun)
    ours = integrate(ours_fun, y0, t_out, settings)
    ref = scipy_run(fun, y0, t_out, settings)
    assert ours.status == "completed" and ref.status == 0
    assert ours.n_rhs == ours_calls[0] == ref.nfev
    np.testing.assert_array_equal(ours.t, ref.t)
    np.testing.assert_allclose(ours.y, ref.y.T, rtol=0, atol=1e-12)
    if exact is not None:
        np.testing.assert_allclose(ours.y, exact(t_out), rtol=0, atol=1e3 * settings.rtol)


def test_dop853_finds_scipys_event():
    """y2 = 2 exp(-t / 2) crosses 0.2 at t = 2 ln 10: the same root as solve_ivp's."""
    y0 = np.array([1.0, 0.0, 2.0])
    t_out = np.linspace(0.0, 6.0, 61)
    settings = IntegratorSettings(rtol=1e-9, atol=1e-9)
    events = [lambda t, y: y[0] - 5.0, lambda t, y: y[2] - 0.2]  # the first never fires
    ours = integrate(forced, y0, t_out, settings, events=events)
    ref = scipy_run(forced, y0, t_out, settings, events)
    assert ours.status == "event" and ours.event_index == 1 and ref.status == 1
    assert ours.t[-1] == pytest.approx(ref.t_events[1][0], abs=1e-13)
    assert ours.t[-1] == pytest.approx(2 * np.log(10), abs=1e-8)
    np.testing.assert_allclose(ours.y[-1], ref.y_events[1][0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ours.y[:-1], ref.y.T, rtol=0, atol=1e-12)
    assert ours.n_rhs == ref.nfev


def test_dop853_fails_as_scipy_on_a_blow_up_and_on_a_non_finite_state():
    """y' = y^2 from 1 blows up at t = 1: the step falls below the spacing of numbers."""
    t_out = np.linspace(0.0, 2.0, 21)
    settings = IntegratorSettings(rtol=1e-8, atol=1e-8)

    def blow_up(t, y):
        return y * y

    ours = integrate(blow_up, np.array([1.0]), t_out, settings)
    ref = scipy_run(blow_up, np.array([1.0]), t_out, settings)
    assert ours.status == "failed" and ref.status == -1
    assert ours.message == ref.message
    np.testing.assert_array_equal(ours.t, ref.t)

    def bad(t, y):
        if t > 1.0:
            raise NonFiniteState("non-finite state derivative")
        return forced(t, y)

    out = integrate(bad, np.array([1.0, 0.0, 2.0]), t_out, IntegratorSettings())
    assert out.status == "failed" and "non-finite" in out.message


def test_a_step_bound_ends_the_run_failed_with_the_samples_so_far():
    """With ``max_steps`` the run takes the unbounded run's first steps and stops there."""
    t_out = np.linspace(0.0, 10.0, 101)
    free = integrate(forced, np.array([1.0, 0.0, 2.0]), t_out, IntegratorSettings(rtol=1e-10))
    bounded = IntegratorSettings(rtol=1e-10, max_steps=20)
    cut = integrate(forced, np.array([1.0, 0.0, 2.0]), t_out, bounded)
    assert free.status == "completed" and cut.status == "failed"
    assert cut.message == "more than 20 steps"
    assert 1 < len(cut.t) < len(free.t)
    np.testing.assert_array_equal(cut.y[:, 0], free.y[: len(cut.t), 0])
    assert cut.n_rhs < free.n_rhs
    assert bounded.describe()["max_steps"] == 20
    assert "max_steps" not in IntegratorSettings(method="rk4", max_steps=5).describe()
    with pytest.raises(ValueError, match="max_steps"):
        IntegratorSettings(max_steps=0)


def test_a_step_bound_spent_at_a_breakpoint_ends_the_run_there():
    """Pieces between breakpoints share the bound: the piece that starts with it spent
    ends the run at its start (failed), with the samples before it."""
    t_out = np.linspace(0.0, 10.0, 101)
    free = integrate(forced, np.array([1.0, 0.0, 2.0]), t_out, IntegratorSettings(rtol=1e-10),
                     breakpoints=np.arange(0.5, 10.0, 0.5))
    for bound in range(1, 40):  # some bounds are spent exactly at a piece's end
        cut = integrate(forced, np.array([1.0, 0.0, 2.0]), t_out,
                        IntegratorSettings(rtol=1e-10, max_steps=bound),
                        breakpoints=np.arange(0.5, 10.0, 0.5))
        assert cut.status == "failed" and cut.message == f"more than {bound} steps"
        assert 0 < len(cut.t) < len(free.t) and np.all(np.isfinite(cut.y))
        np.testing.assert_allclose(cut.y, free.y[: len(cut.t)], rtol=1e-12, atol=1e-12)


def test_a_robot_run_takes_scipys_steps():
    """The paper robot's PD loop (its closed-loop right-hand side) for 2 s."""
    model = builtin_model("paper-planar3")
    kp, kd = default_gains(model.name)
    state = model.state([-1.3, 2.9, 2.6])
    goal = state.q + 0.3
    system = ForwardSystem(model, PDController(lambda t: (goal, np.zeros(3)), kp, kd))
    qp, vp = model.to_pinocchio(state)
    y0 = np.concatenate([qp, vp])
    t_out = np.linspace(0.0, 2.0, 41)
    settings = IntegratorSettings(rtol=1e-9, atol=1e-9)
    ours = integrate(system, y0, t_out, settings)
    ref = scipy_run(system, y0, t_out, settings)
    assert abs(ours.n_rhs - ref.nfev) <= 0.01 * ref.nfev
    np.testing.assert_allclose(ours.y, ref.y.T, rtol=0, atol=1e-10)


def test_a_lone_run_is_one_lane():
    traj = integrate(oscillator, np.array([1.0, 0.0]), np.linspace(0, 1, 11),
                     IntegratorSettings())
    assert isinstance(traj, Trajectory) and traj.lanes == 1
    assert traj.Y.shape == (11, 1, 2) and traj.y.shape == (11, 2)
    assert traj.n_rhs == traj.lane_rhs[0] == traj.n_calls
    lanes = integrate_lanes(lambda t, Y, lanes: -Y, np.ones((3, 2)), np.linspace(0, 1, 11),
                            IntegratorSettings())
    with pytest.raises(ValueError, match="3 lanes"):
        _ = lanes.y


def test_integrate_lanes_takes_each_lanes_own_steps():
    """Damped oscillators of very different stiffness side by side: each lane matches its
    closed form to the tolerance and its lone integration to round-off, and spends its
    own number of evaluations (the slow lanes are not stepped as the stiff one)."""
    w = np.array([1.0, 3.0, 10.0, 60.0, 0.2])
    zeta = np.array([0.0, 0.05, 0.2, 0.5, 0.0])

    def rhs(t, Y, lanes):
        x, v = Y[:, 0], Y[:, 1]
        return np.stack([v, -w[lanes] ** 2 * x - 2 * zeta[lanes] * w[lanes] * v], axis=1)

    Y0 = np.tile([1.0, 0.0], (len(w), 1))
    t_out = np.linspace(0.0, 3.0, 151)
    settings = IntegratorSettings(rtol=1e-10, atol=1e-10)
    traj = integrate_lanes(rhs, Y0, t_out, settings)
    assert traj.Y.shape == (151, 5, 2)
    for b in range(len(w)):
        wd = w[b] * np.sqrt(1 - zeta[b] ** 2)
        exact = np.exp(-zeta[b] * w[b] * t_out) * (
            np.cos(wd * t_out) + zeta[b] * w[b] / wd * np.sin(wd * t_out))
        np.testing.assert_allclose(traj.Y[:, b, 0], exact, rtol=0, atol=1e-8)
        lone = integrate(lambda t, y, b=b: rhs(np.array([t]), y[None], np.array([b]))[0],
                         Y0[b], t_out, settings)
        np.testing.assert_allclose(traj.Y[:, b], lone.y, rtol=0, atol=1e-10)
        assert abs(traj.lane_rhs[b] - lone.n_rhs) <= 0.01 * lone.n_rhs
    assert traj.lane_rhs[3] > 10 * traj.lane_rhs[4]
    assert traj.lane_rhs.max() <= traj.n_calls < traj.lane_rhs.sum()


def test_integrate_lanes_stops_a_lane_where_asked():
    """A lane whose stop value falls to zero ends at that step; the others run on."""
    def rhs(t, Y, lanes):
        return -Y

    def stop(t, Y, lanes):
        return np.where(lanes == 1, Y[:, 0] - 0.5, 1.0)  # lane 1: exp(-t) = 0.5 at ln 2

    t_out = np.linspace(0.0, 2.0, 201)
    traj = integrate_lanes(rhs, np.ones((3, 1)), t_out, IntegratorSettings(), stop=stop)
    assert traj.stopped.tolist() == [False, True, False]
    np.testing.assert_allclose(traj.Y[:, 0, 0], np.exp(-t_out), rtol=0, atol=1e-9)
    kept = np.isfinite(traj.Y[:, 1, 0])
    last = np.nonzero(kept)[0][-1]  # the last sample inside the step where the stop fell
    np.testing.assert_allclose(traj.Y[kept, 1, 0], np.exp(-t_out[kept]), rtol=0, atol=1e-9)
    assert np.all(np.isnan(traj.Y[last + 1 :, 1])) and t_out[last + 1] > np.log(2)
    assert traj.lane_rhs[1] < traj.lane_rhs[0]


def test_integrate_lanes_reports_a_non_finite_lane():
    def rhs(t, Y, lanes):
        out = -Y.copy()
        if np.any(t > 0.5):
            out[lanes == 1] = np.nan
        if not np.all(np.isfinite(out)):
            raise NonFiniteState("nan")
        return out

    with pytest.raises(NonFiniteState):
        integrate_lanes(rhs, np.ones((3, 2)), np.linspace(0, 1, 11), IntegratorSettings())


def test_integrate_lanes_stiff_follows_the_closed_forms():
    """BDF on stiff lanes (decay rates up to 2000 1/s next to slow oscillators): each lane
    within the tolerance of its closed form, in far fewer evaluations than DOP853."""
    w = np.array([1.0, 3.0, 40.0, 100.0])
    zeta = np.array([0.0, 0.1, 5.0, 10.0])  # overdamped: fast modes near 400 and 2000 1/s

    def rhs(t, Y, lanes):
        x, v = Y[:, 0], Y[:, 1]
        return np.stack([v, -w[lanes] ** 2 * x - 2 * zeta[lanes] * w[lanes] * v], axis=1)

    def exact(b, t):
        if zeta[b] < 1:
            wd = w[b] * np.sqrt(1 - zeta[b] ** 2)
            return np.exp(-zeta[b] * w[b] * t) * (np.cos(wd * t)
                                                   + zeta[b] * w[b] / wd * np.sin(wd * t))
        r = np.sqrt(zeta[b] ** 2 - 1)
        l1, l2 = -w[b] * (zeta[b] - r), -w[b] * (zeta[b] + r)
        return (l2 * np.exp(l1 * t) - l1 * np.exp(l2 * t)) / (l2 - l1)

    Y0 = np.tile([1.0, 0.0], (len(w), 1))
    t_out = np.linspace(0.0, 5.0, 251)
    settings = IntegratorSettings(rtol=1e-8, atol=1e-8)
    stiff = integrate_lanes_stiff(rhs, Y0, t_out, settings)
    for b in range(len(w)):
        np.testing.assert_allclose(stiff.Y[:, b, 0], exact(b, t_out), rtol=0, atol=1e-5)
        explicit = integrate_lanes(rhs, Y0, t_out, settings)
        np.testing.assert_allclose(explicit.Y[:, b, 0], exact(b, t_out), rtol=0, atol=1e-6)
    assert stiff.n_calls < explicit.n_calls / 5


def test_restarts_at_breakpoints_follow_the_solution_in_even_steps():
    """A right-hand side whose forcing has a kink at each breakpoint: the restarted run
    follows the closed form to the tolerance, and restarting with the step the previous
    piece would have taken next costs fewer evaluations than a fresh start in each."""
    cuts = [0.5, 1.0, 1.5]

    def fun(t, y):  # y' = -y + sum_c max(t - c, 0)
        return np.array([-y[0] + sum(max(t - c, 0.0) for c in cuts)])

    def exact(t):
        out = np.exp(-t)
        for c in cuts:
            out += np.where(t >= c, (t - c) - 1.0 + np.exp(-(t - c)), 0.0)
        return out

    t_out = np.linspace(0.0, 2.0, 41)
    settings = IntegratorSettings(rtol=1e-10, atol=1e-10)
    counted, calls = counting(fun)
    traj = integrate(counted, np.array([1.0]), t_out, settings, breakpoints=cuts)
    np.testing.assert_allclose(traj.y[:, 0], exact(t_out), rtol=0, atol=1e-9)
    fresh = 0
    for a, b in zip([0.0, *cuts], [*cuts, 2.0], strict=True):
        c2, n2 = counting(fun)
        integrate(c2, np.array([1.0]), np.linspace(a, b, 11), settings)
        fresh += n2[0]
    assert calls[0] < fresh


def test_pieces_between_breakpoints_give_exactly_the_output_times():
    """Breakpoints on and off the output grid, and a terminal event in a later piece: the
    samples are the output times (a breakpoint off the grid is not one of them) up to the
    event, then the event's time."""
    def fun(t, y):
        return np.array([1.0 + 0.0 * y[0]])

    t_out = np.linspace(0.0, 3.0, 301)
    cuts = [0.333, 1.0, 1.2777, 2.5]
    settings = IntegratorSettings(rtol=1e-10, atol=1e-10)
    traj = integrate(fun, np.array([0.0]), t_out, settings, breakpoints=cuts)
    np.testing.assert_array_equal(traj.t, t_out)
    np.testing.assert_allclose(traj.y[:, 0], t_out, atol=1e-12)
    stop = integrate(fun, np.array([0.0]), t_out, settings, breakpoints=cuts,
                     events=[lambda t, y: y[0] - 1.835])
    assert stop.status == "event"
    np.testing.assert_array_equal(stop.t[:-1], t_out[t_out < 1.835])
    assert stop.t[-1] == pytest.approx(1.835, abs=1e-12)


def test_lanes_restart_at_breakpoints_as_a_lone_run_does():
    """Lanes with a breakpoint: each lane's samples equal its lone run's (same
    breakpoints) to round-off, with its evaluations (to one dense output, 3, or 1 %)."""
    rates = np.array([0.5, 2.0, 8.0])

    def rhs(t, Y, lanes):
        return -rates[lanes, None] * Y + np.maximum(t - 0.7, 0.0)[:, None]

    Y0 = np.ones((3, 1))
    t_out = np.linspace(0.0, 2.0, 21)
    settings = IntegratorSettings(rtol=1e-10, atol=1e-10)
    traj = integrate_lanes(rhs, Y0, t_out, settings, breakpoints=[0.7])
    for b in range(3):
        lone = integrate(lambda t, y, b=b: rhs(np.array([t]), y[None], np.array([b]))[0],
                         Y0[b], t_out, settings, breakpoints=[0.7])
        np.testing.assert_allclose(traj.Y[:, b], lone.y, rtol=0, atol=1e-12)
        assert abs(traj.lane_rhs[b] - lone.n_rhs) <= max(3, 0.01 * lone.n_rhs)


def test_a_restart_on_a_piece_far_shorter_than_its_step_takes_one_step():
    """A breakpoint a hair before the end: the last piece is one step, not a division by 0."""
    from reactionless.simulation.integrators import _dop853

    settings = IntegratorSettings(method="dop853", rtol=1e-10, atol=1e-12)
    t, y, status, _, _, _ = _dop853(lambda t, y: -y, np.array([1.0]),
                                    np.array([1.0, 1.0 + 1e-12]), settings, [], h_start=0.1)
    assert status == "completed" and t[-1] == 1.0 + 1e-12
    assert abs(y[-1, 0] - np.exp(-1e-12)) < 1e-15
