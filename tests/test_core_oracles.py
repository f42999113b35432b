"""The reactionless quantities against their plain oracles, one configuration and stacked.

``oracles.kinematics`` computes eq. (3), (4), (5), (12)-(13) and (18) the obvious way, one
configuration at a time. Here the library's functions (:mod:`reactionless.dynamics` and
the planners' :class:`ZeroMomentumKinematics`) are checked against it, and their stacked
form (a leading axis of K configurations) against their single form:

* the same quantities agree to round-off (1e-12 absolute or relative, or bit for bit where
  a planner decision depends on it);
* references integrated side by side agree with the lone ones to the integration tolerance.
"""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import settings as hypothesis_settings
from hypothesis import strategies as st
from oracles.cases import MODELS, start
from oracles.kinematics import (
    plain_attitude_rate,
    plain_null_direction,
    plain_primitive_rates,
    plain_singularity_series,
    plain_terms,
)

from reactionless import builtin_model
from reactionless.dynamics import (
    Partition,
    coupling_inertia,
    coupling_to_task,
    generalized_jacobian,
    kinematic_pass,
    momentum_base_map,
    null_direction,
    null_space_projector,
    partitioned_rates,
    primitive_joint_rates,
    reaction_null_space,
    singularity_index,
    task_coupling,
    task_singularity_index,
)
from reactionless.planning.kinematics import ZeroMomentumKinematics
from reactionless.planning.primitives import primitive_rates, primitives
from reactionless.simulation import SimulationResult
from reactionless.validation import random_state


@pytest.fixture(params=MODELS)
def model(request):
    return builtin_model(request.param)


def configurations(model, rng, K):
    """K random Pinocchio configurations (K, nq), quaternions not unit (spatial)."""
    Q = np.stack([model.to_pinocchio(random_state(model, rng))[0] for _ in range(K)])
    if model.kind == "spatial":
        Q[:, 3:7] *= rng.uniform(0.5, 1.5, (K, 1))
    return Q


# ---------------------------------------------------------------------- against the oracles
def test_planner_kinematics_equal_the_plain_terms(model):
    rng = np.random.default_rng(11)
    for _ in range(5):
        kin = ZeroMomentumKinematics(model, random_state(model, rng))
        y = kin.initial_vector(random_state(model, rng))
        if model.kind == "spatial":
            y[:4] *= 0.7
        fast, slow = kin.terms(y), plain_terms(kin, y)
        for name in ("Hbm", "Jg", "B", "ee"):
            np.testing.assert_allclose(getattr(fast, name), getattr(slow, name),
                                       rtol=1e-12, atol=1e-12)
        omega = rng.standard_normal(1 if model.kind == "planar" else 3)
        np.testing.assert_allclose(kin.attitude_rate(y, omega),
                                   plain_attitude_rate(kin, y, omega), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("m", [0, 1, 2, 3])
def test_stacked_null_direction_is_bit_identical(m):
    """Bit-identical on purpose: HDC's degeneracy threshold makes its law discontinuous,
    and round-off there can change how an adaptive step crosses it."""
    rng = np.random.default_rng(m)
    Has = rng.standard_normal((200, m, m + 1)) * 10.0 ** rng.uniform(-4, 3, (200, 1, 1))
    stacked = null_direction(Has)
    for Ha, c in zip(Has, stacked, strict=True):
        np.testing.assert_array_equal(null_direction(Ha), plain_null_direction(Ha))
        np.testing.assert_array_equal(c, null_direction(Ha))
        np.testing.assert_allclose(Ha @ c, 0.0, atol=1e-12 * np.abs(Ha).max(initial=1.0) ** (m + 1))


@hypothesis_settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_base_maps_and_stacked_rates_equal_the_lone_ones(seed):
    """Stacked ZeroMomentumKinematics.terms and primitive_joint_rates, row by row, against
    terms() of one vector, primitive_rates() and the oracle (both models)."""
    rng = np.random.default_rng(seed)
    for name in MODELS:
        model = builtin_model(name)
        kin = ZeroMomentumKinematics(model, start(model))
        prims = primitives(model.n, model.m)
        Y = np.array([kin.initial_vector(random_state(model, rng)) for _ in range(4)])
        Y[:, : kin.na] *= 1.3 if name == "satellite-7dof" else 1.0  # non-unit quaternions
        lean = kin.terms(Y, jacobian=False)
        full = kin.terms(Y)
        chosen = [prims[k] for k in rng.integers(0, len(prims), len(Y))]
        rates = primitive_joint_rates(lean.Hbm, np.array([p.joints for p in chosen]),
                                      np.array([p.sign for p in chosen], float), 0.4)
        ydot = kin.rate(Y, rates, lean)
        for k, y in enumerate(Y):
            terms = kin.terms(y)
            np.testing.assert_allclose(lean.Hbm[k], terms.Hbm, rtol=0, atol=1e-12)
            np.testing.assert_allclose(lean.B[k], terms.B, rtol=0, atol=1e-11)
            for f in ("Hbm", "Jg", "B", "ee"):
                np.testing.assert_allclose(getattr(full, f)[k], getattr(terms, f),
                                           rtol=1e-12, atol=1e-11)
            lone = primitive_rates(terms.Hbm, chosen[k], 0.4)
            np.testing.assert_allclose(rates[k], lone, rtol=0, atol=1e-12)
            np.testing.assert_allclose(lone, plain_primitive_rates(terms.Hbm, chosen[k].joints,
                                                                   chosen[k].sign, 0.4),
                                       rtol=0, atol=1e-12)
            np.testing.assert_allclose(ydot[k], kin.rate(y, lone, terms), rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", MODELS)
def test_stacked_singularity_series_equals_the_sample_by_sample_one(name):
    """S (18) along a run, all samples at once against the oracle sample by sample; a
    stretched planar arm (J_g singular, S = 0) among them."""
    from reactionless.planning.common import singularity_series

    model = builtin_model(name)
    rng = np.random.default_rng(11)
    states = [random_state(model, rng) for _ in range(40)]
    if name == "paper-planar3":
        states.append(model.state([0.0, 0.0, 0.0]))
    run = SimulationResult.from_states(model, np.arange(len(states)) * 0.1, states,
                                        np.zeros((len(states), model.n)))
    fast = singularity_series(model, run)
    slow = plain_singularity_series(model, run)
    np.testing.assert_allclose(fast, slow, rtol=1e-9, atol=1e-12)
    assert np.all(fast >= 0)
    if name == "paper-planar3":
        assert fast[-1] == pytest.approx(0.0, abs=1e-9)


def test_stacked_references_equal_the_lone_references(model):
    """All primitives' references side by side: the lone references to the tolerance
    (each lane takes its own steps), rates at the knots from the same law."""
    from reactionless.planning.batch import stacked_references
    from reactionless.planning.hdc import primitive_reference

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


# ---------------------------------------------------------------------- single vs stacked
def test_every_dynamics_function_agrees_single_and_stacked(model):
    """eq. (3), B, (4), (5), (8), (13), (18), (7)/(16): a stack of K configurations equals
    the K single evaluations (and a State equals its configuration)."""
    rng = np.random.default_rng(5)
    Q = configurations(model, rng, 6)
    p = kinematic_pass(model, Q)
    stacked = {
        "Hbm": coupling_inertia(model, Q),
        "B": momentum_base_map(model, Q),
        "Jg": generalized_jacobian(model, Q),
        "Hbh": task_coupling(model, Q),
        "N": reaction_null_space(model, Q),
    }
    np.testing.assert_array_equal(coupling_inertia(model, p), stacked["Hbm"])
    P = null_space_projector(stacked["Hbm"])
    S = task_singularity_index(model, stacked["Hbm"], stacked["Jg"])
    for k, qp in enumerate(Q):
        single = {
            "Hbm": coupling_inertia(model, qp),
            "B": momentum_base_map(model, qp),
            "Jg": generalized_jacobian(model, qp),
            "Hbh": task_coupling(model, qp),
            "N": reaction_null_space(model, qp),
        }
        for name, value in single.items():
            np.testing.assert_allclose(stacked[name][k], value, rtol=1e-12, atol=1e-11,
                                       err_msg=name)
        np.testing.assert_allclose(P[k], null_space_projector(single["Hbm"]), atol=1e-12)
        # S is a product of singular values of H~bm J_g^+: at a random configuration their
        # spread (1e4 here) and J_g's condition number magnify B's last-bit differences
        assert S[k] == pytest.approx(
            task_singularity_index(model, single["Hbm"], single["Jg"]), rel=1e-7)
        np.testing.assert_allclose(single["Hbh"], coupling_to_task(single["Hbm"],
                                                                     single["Jg"]), atol=0)
    state = model.state(random_state(model, rng).q)
    qp = model.to_pinocchio(state)[0]
    np.testing.assert_array_equal(coupling_inertia(model, state), coupling_inertia(model, qp))
    # eq. (7)/(16): the partitioned rates solve H x = 0, stacked as single
    H = stacked["Hbm"]
    m, n = H.shape[1:]
    part = Partition(dependent=np.arange(m), independent=np.arange(m, n))
    xi = rng.standard_normal((len(H), n - m))
    x = partitioned_rates(H, part, xi)
    for k in range(len(H)):
        np.testing.assert_allclose(x[k], partitioned_rates(H[k], part, xi[k]), atol=1e-12)
        np.testing.assert_allclose(H[k] @ x[k], 0.0, atol=1e-9)
    # eq. (18) of the dependent block: single and stacked
    Hd = stacked["Hbh"][:, :, -m:] if model.kind == "spatial" else stacked["Hbh"][:, :, 2:]
    np.testing.assert_allclose(singularity_index(Hd), [singularity_index(h) for h in Hd],
                               rtol=1e-12)


def test_null_space_rates_leave_the_base_still(model):
    """Joint rates along eq. (8)'s basis, eq. (13)'s projector and every primitive turn the
    base by less than 1e-12 rad/s per rad/s of joint rate, one configuration and stacked."""
    rng = np.random.default_rng(9)
    Q = configurations(model, rng, 5)
    B = momentum_base_map(model, Q)
    Hbm = coupling_inertia(model, Q)
    omega_rows = slice(2, 3) if model.kind == "planar" else slice(3, 6)
    N = reaction_null_space(model, Q)
    np.testing.assert_allclose((B @ N)[:, omega_rows], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.swapaxes(N, 1, 2) @ N,
                               np.broadcast_to(np.eye(N.shape[2]), (len(Q),) + (N.shape[2],) * 2),
                               atol=1e-12)
    zeta = rng.standard_normal((len(Q), model.n))
    qd = (null_space_projector(Hbm) @ zeta[..., None])[..., 0]
    np.testing.assert_allclose(np.einsum("kij,kj->ki", B, qd)[:, omega_rows], 0.0,
                               atol=1e-12 * np.abs(qd).max())
    for prim in primitives(model.n, model.m):
        joints = np.tile(prim.joints, (len(Q), 1))
        rates = primitive_joint_rates(Hbm, joints, np.full(len(Q), prim.sign), 1.0)
        np.testing.assert_allclose(np.einsum("kij,kj->ki", B, rates)[:, omega_rows], 0.0,
                                   atol=1e-12)
        for k in range(len(Q)):
            lone = primitive_joint_rates(Hbm[k], prim.joints, prim.sign, 1.0)
            np.testing.assert_allclose(rates[k], lone, rtol=0, atol=1e-15)
            np.testing.assert_allclose((B[k] @ lone)[omega_rows], 0.0, atol=1e-12)
