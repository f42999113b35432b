"""Every fast path gives the trajectories of the plain reference path it replaces.

``reactionless.simulation.paths.plain_paths()`` switches every layer to its plain path (the
obvious implementation the fast one was derived from). Each test runs the same thing both
ways and compares:

* pieces evaluated at the same inputs (right-hand side, reference spline, planner
  kinematics, null directions, recording) agree to round-off (1e-12 relative or tighter);
* whole runs integrated both ways agree to the integration tolerance they were asked
  for: the fast right-hand side differs from the plain one in the last bits, the adaptive
  integrator then takes slightly different steps, and the difference stays at the
  tolerance level;
* planner decisions (HDC's primitive choices and their times) are equal.
"""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import settings as hypothesis_settings
from hypothesis import strategies as st

from reactionless import builtin_model
from reactionless.model import default_gains
from reactionless.planning.kinematics import ZeroMomentumKinematics
from reactionless.planning.primitives import (
    null_direction,
    null_direction_plain,
    primitives,
)
from reactionless.simulation import (
    IntegratorSettings,
    SimulationResult,
    integrate,
)
from reactionless.simulation.paths import plain, plain_paths
from reactionless.simulation.result import SERIES
from reactionless.validation import random_state

MODELS = ["paper-planar3", "satellite-7dof"]
PAPER_Q0 = [-1.3, 2.9, 2.6]
ARM_Q0 = [0.3, 0.7, -0.4, 1.3, 0.5, 0.8, 0.2]


@pytest.fixture(params=MODELS)
def model(request):
    return builtin_model(request.param)


def start(model):
    return model.state(PAPER_Q0 if model.n == 3 else ARM_Q0)


def gains(model):
    kp, kd = default_gains(model.name)
    return np.asarray(kp, float), np.asarray(kd, float)


def series_gap(a, b) -> float:
    """Largest absolute difference over every recorded series, relative to its scale."""
    worst = 0.0
    for name in ("t", *SERIES):
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        scale = max(1.0, float(np.max(np.abs(y)))) if y.size else 1.0
        worst = max(worst, float(np.max(np.abs(x - y))) / scale if y.size else 0.0)
    return worst


def test_the_switch_is_scoped():
    assert not plain()
    with plain_paths():
        assert plain()
        with plain_paths(False):
            assert not plain()
        assert plain()
    assert not plain()


# ---------------------------------------------------------------------- same inputs
def test_planner_kinematics_equal_the_plain_terms(model):
    rng = np.random.default_rng(11)
    for _ in range(5):
        kin = ZeroMomentumKinematics(model, random_state(model, rng))
        y = kin.initial_vector(random_state(model, rng))
        if model.kind == "spatial":
            y[:4] *= 0.7
        fast, slow = kin.terms(y), kin.terms_plain(y)
        for name in ("Hbm", "Jg", "B", "ee"):
            np.testing.assert_allclose(getattr(fast, name), getattr(slow, name),
                                       rtol=1e-12, atol=1e-12)
        omega = rng.standard_normal(1 if model.kind == "planar" else 3)
        rate = kin.attitude_rate(y, omega)
        with plain_paths():
            np.testing.assert_allclose(rate, kin.attitude_rate(y, omega), rtol=1e-12,
                                       atol=1e-15)


@pytest.mark.parametrize("m", [1, 2, 3])
def test_stacked_null_direction_is_bit_identical(m):
    """Bit-identical on purpose: HDC's degeneracy threshold makes its law discontinuous,
    and round-off there can change how an adaptive step crosses it."""
    rng = np.random.default_rng(m)
    for _ in range(200):
        Ha = rng.standard_normal((m, m + 1)) * 10.0 ** rng.uniform(-4, 3)
        np.testing.assert_array_equal(null_direction(Ha), null_direction_plain(Ha))


# ---------------------------------------------------------------------- whole runs
def test_lean_dop853_takes_scipys_steps():
    """The lean DOP853 loop against ``solve_ivp(method="DOP853")`` on the same problems:
    same evaluations, samples equal to round-off, same event (time and state), same
    failure on a non-finite derivative, max_step honoured."""
    from reactionless.simulation.integrators import NonFiniteState, _dop853, _scipy

    def rhs(t, y):
        return np.array([y[1], -4.0 * y[0] - 0.3 * y[1] + np.sin(3.0 * t), -0.5 * y[2]])

    y0 = np.array([1.0, 0.0, 2.0])
    t_out = np.linspace(0.0, 6.0, 61)
    events = [lambda t, y: y[2] - 0.2]  # y2 = 2 exp(-t / 2) crosses 0.2 at t = 2 ln 10
    for settings, evs in ((IntegratorSettings(rtol=1e-10, atol=1e-10), []),
                          (IntegratorSettings(rtol=1e-6, atol=1e-8, max_step=0.05), []),
                          (IntegratorSettings(rtol=1e-9, atol=1e-9), events)):
        counts = [0, 0]

        def counted(t, y, k, counts=counts):
            counts[k] += 1
            return rhs(t, y)

        lean = _dop853(lambda t, y: counted(t, y, 0), y0, t_out, settings, evs)
        ref = _scipy(lambda t, y: counted(t, y, 1), y0, t_out, settings, evs)
        assert lean.status == ref.status and lean.event_index == ref.event_index
        assert counts[0] == counts[1]
        np.testing.assert_allclose(lean.t, ref.t, rtol=0, atol=1e-13)
        np.testing.assert_allclose(lean.y, ref.y, rtol=0, atol=1e-12)
    assert lean.status == "event" and lean.t[-1] == pytest.approx(2 * np.log(10), abs=1e-8)

    def bad(t, y):
        if t > 1.0:
            raise NonFiniteState("non-finite state derivative")
        return rhs(t, y)

    out = _dop853(bad, y0, t_out, IntegratorSettings(), [])
    assert out.status == "failed" and "non-finite" in out.message


def test_stacked_references_equal_the_lone_references(model):
    """All primitives' references side by side: the lone references to the tolerance
    (each lane takes its own steps), rates at the knots from the same law."""
    from reactionless.planning.batch import stacked_references
    from reactionless.planning.hdc import primitive_reference
    from reactionless.planning.kinematics import ZeroMomentumKinematics

    s0 = start(model)
    prims = primitives(model.n, model.m)
    prims = prims if len(prims) <= 12 else prims[::6]
    kin = ZeroMomentumKinematics(model, s0)
    stacked = stacked_references(kin, s0, 0.0, 2.0, prims, speed=0.4, knot_dt=0.05)
    for p, ref in zip(prims, stacked, strict=True):
        lone = primitive_reference(model, s0, 0.0, 2.0, p, speed=0.4, knot_dt=0.05, kin=kin)
        np.testing.assert_array_equal(ref.t, lone.t)
        np.testing.assert_allclose(ref.y, lone.y, rtol=0, atol=1e-9)
        np.testing.assert_allclose(ref.yd, lone.yd, rtol=0, atol=1e-9)
        for t in (0.0, 0.37, 1.2, 2.0, 2.5):
            np.testing.assert_allclose(ref.joint(t)[0], lone.joint(t)[0], rtol=0, atol=1e-9)
        times = np.array([-1.0, 0.0, 0.013, 1.0, 1.99, 2.0, 3.0])
        expected = np.array([ref.joint(t)[0] for t in times])
        np.testing.assert_allclose(ref.joint_angles(times), expected, rtol=0, atol=1e-13)


@hypothesis_settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_base_maps_and_stacked_rates_equal_the_lone_ones(seed):
    """ZeroMomentumKinematics.base_maps and stacked_primitive_rates, row by row, against
    terms() and primitive_rates() at random configurations (both models)."""
    from reactionless.planning.kinematics import ZeroMomentumKinematics
    from reactionless.planning.primitives import primitive_rates, stacked_primitive_rates

    rng = np.random.default_rng(seed)
    for name in MODELS:
        model = builtin_model(name)
        kin = ZeroMomentumKinematics(model, start(model))
        prims = primitives(model.n, model.m)
        Y = np.array([kin.initial_vector(random_state(model, rng)) for _ in range(4)])
        Y[:, : kin.na] *= 1.3 if name == "satellite-7dof" else 1.0  # non-unit quaternions
        Hbm, B = kin.base_maps(Y)
        chosen = [prims[k] for k in rng.integers(0, len(prims), len(Y))]
        rates = stacked_primitive_rates(Hbm, np.array([p.joints for p in chosen]),
                                        np.array([p.sign for p in chosen], float), 0.4)
        for k, y in enumerate(Y):
            terms = kin.terms(y)
            np.testing.assert_allclose(Hbm[k], terms.Hbm, rtol=0, atol=1e-12)
            np.testing.assert_allclose(B[k], terms.B, rtol=0, atol=1e-11)
            np.testing.assert_allclose(rates[k], primitive_rates(terms.Hbm, chosen[k], 0.4),
                                       rtol=0, atol=1e-12)


def test_integrate_lanes_takes_each_lanes_own_steps():
    """Damped oscillators of very different stiffness side by side: each lane matches its
    closed form to the tolerance and its lone integration to round-off, and spends its
    own number of evaluations (the slow lanes are not stepped as the stiff one)."""
    from reactionless.simulation.lanes import integrate_lanes

    w = np.array([1.0, 3.0, 10.0, 60.0, 0.2])
    zeta = np.array([0.0, 0.05, 0.2, 0.5, 0.0])

    def rhs(t, Y, lanes):
        x, v = Y[:, 0], Y[:, 1]
        return np.stack([v, -w[lanes] ** 2 * x - 2 * zeta[lanes] * w[lanes] * v], axis=1)

    Y0 = np.tile([1.0, 0.0], (len(w), 1))
    t_out = np.linspace(0.0, 3.0, 151)
    settings = IntegratorSettings(rtol=1e-10, atol=1e-10)
    traj = integrate_lanes(rhs, Y0, t_out, settings)
    assert traj.y.shape == (151, 5, 2)
    for b in range(len(w)):
        wd = w[b] * np.sqrt(1 - zeta[b] ** 2)
        exact = np.exp(-zeta[b] * w[b] * t_out) * (
            np.cos(wd * t_out) + zeta[b] * w[b] / wd * np.sin(wd * t_out))
        np.testing.assert_allclose(traj.y[:, b, 0], exact, rtol=0, atol=1e-8)
        lone = integrate(lambda t, y, b=b: rhs(np.array([t]), y[None], np.array([b]))[0],
                         Y0[b], t_out, settings)
        np.testing.assert_allclose(traj.y[:, b], lone.y, rtol=0, atol=1e-10)
        assert abs(traj.n_rhs[b] - lone.n_rhs) <= 0.01 * lone.n_rhs
    assert traj.n_rhs[3] > 10 * traj.n_rhs[4]
    assert traj.n_rhs.max() <= traj.n_calls < traj.n_rhs.sum()


def test_integrate_lanes_reports_a_non_finite_lane():
    from reactionless.simulation.integrators import NonFiniteState
    from reactionless.simulation.lanes import integrate_lanes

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
    from reactionless.simulation.lanes import integrate_lanes, integrate_lanes_stiff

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
        np.testing.assert_allclose(stiff.y[:, b, 0], exact(b, t_out), rtol=0, atol=1e-5)
    explicit = integrate_lanes(rhs, Y0, t_out, settings)
    assert stiff.n_calls < explicit.n_calls / 5


@pytest.mark.parametrize("name", MODELS)
def test_stacked_singularity_series_equals_the_sample_by_sample_one(name):
    """S (18) along a run, all samples at once against sample by sample; a stretched planar
    arm (J_g singular, S = 0) falls back to the sample-by-sample path."""
    from reactionless.planning.common import singularity_series

    model = builtin_model(name)
    rng = np.random.default_rng(11)
    states = [random_state(model, rng) for _ in range(40)]
    if name == "paper-planar3":
        states.append(model.state([0.0, 0.0, 0.0]))
    run = SimulationResult.from_samples(model, np.arange(len(states)) * 0.1, states,
                                        np.zeros((len(states), model.n)))
    fast = singularity_series(model, run)
    with plain_paths():
        slow = singularity_series(model, run)
    np.testing.assert_allclose(fast, slow, rtol=1e-9, atol=1e-12)
    assert np.all(fast >= 0)
    if name == "paper-planar3":
        assert fast[-1] == pytest.approx(0.0, abs=1e-9)


