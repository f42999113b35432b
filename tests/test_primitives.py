"""Primitives of holonomic distribution control (Sec. III-B, eq. 12-13).

* the primitive rule: ``2 C(n, m + 1)`` primitives, the paper's numbering, labels, codes;
* the null direction (generalized cross product) against the null space of random
  (m, m + 1) matrices and against the projector form of eq. (13) (hypothesis, pinned
  examples);
* primitive joint rates: unit speed, locked joints at zero, sign, rank loss;
* on the real robots: every primitive's joint rates leave the base attitude alone when
  the base twist follows from zero momentum (eq. 3).
"""

from math import comb

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from reactionless import builtin_model
from reactionless.dynamics import coupling_inertia, momentum_base_map, null_space_projector
from reactionless.planning.primitives import (
    Primitive,
    null_direction,
    primitive_rates,
    primitives,
)
from reactionless.validation import random_state

PAPER_Q0 = [-1.3, 2.9, 2.6]

#: Hypothesis: reproducible (derandomized), no deadline.
PROPERTIES = settings(
    derandomize=True,
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)

entries = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)


@st.composite
def wide_matrices(draw, max_m=3):
    """A (m, m + 1) matrix, 1 <= m <= max_m, as nested lists."""
    m = draw(st.integers(1, max_m))
    rows = draw(st.lists(st.lists(entries, min_size=m + 1, max_size=m + 1),
                         min_size=m, max_size=m))
    return rows


def _cross_scale(H: np.ndarray) -> float:
    """Size of ``H @ c`` terms: ``c`` has m x m minors, so ``H c`` is of order |H|^(m+1)."""
    return max(1.0, float(np.abs(H).max())) ** (H.shape[0] + 1)


# ---------------------------------------------------------------------- the rule
@pytest.mark.parametrize("n, m", [(3, 1), (7, 3), (4, 1), (6, 3), (7, 1), (5, 4)])
def test_there_are_two_primitives_per_subset_of_m_plus_1_joints(n, m):
    prims = primitives(n, m)
    assert len(prims) == 2 * comb(n, m + 1)
    assert len({(p.joints, p.sign) for p in prims}) == len(prims)
    assert all(len(p.joints) == m + 1 for p in prims)
    assert all(list(p.joints) == sorted(set(p.joints)) for p in prims)
    assert all(0 <= j < n for p in prims for j in p.joints)


def test_the_paper_counts_six_and_seventy():
    assert len(primitives(3, 1)) == 6
    assert len(primitives(7, 3)) == 70


def test_paper_numbering_for_the_planar_robot():
    prims = primitives(3, 1)
    # P1 = joints 1 and 2, P2 = joints 1 and 3, P3 = joints 2 and 3 (0-based here)
    assert [(p.number, p.sign, p.joints) for p in prims] == [
        (1, +1, (0, 1)), (1, -1, (0, 1)),
        (2, +1, (0, 2)), (2, -1, (0, 2)),
        (3, +1, (1, 2)), (3, -1, (1, 2)),
    ]
    assert [p.label for p in prims] == ["P+1", "P-1", "P+2", "P-2", "P+3", "P-3"]
    assert [p.code for p in prims] == [1, -1, 2, -2, 3, -3]


def test_numbering_for_a_7dof_arm_is_lexicographic():
    prims = primitives(7, 3)
    subsets = [p.joints for p in prims[::2]]
    assert [p.number for p in prims[::2]] == list(range(1, 36))
    assert subsets == sorted(subsets)
    assert subsets[0] == (0, 1, 2, 3) and subsets[-1] == (3, 4, 5, 6)
    assert prims[-1].label == "P-35" and prims[-1].code == -35
    assert all(a.joints == b.joints and (a.sign, b.sign) == (1, -1)
               for a, b in zip(prims[::2], prims[1::2], strict=True))


@pytest.mark.parametrize("n, m", [(3, 0), (3, 3), (3, 4), (7, -1)])
def test_primitives_need_0_lt_m_lt_n(n, m):
    with pytest.raises(ValueError, match="0 < m < n"):
        primitives(n, m)


# ---------------------------------------------------------------------- null direction
@PROPERTIES
@given(rows=wide_matrices())
@example(rows=[[1.0, 0.0]])  # m = 1: c = [0, -1]
@example(rows=[[0.0, 0.0]])  # m = 1, H = 0: c = 0 (trivially in the null space)
@example(rows=[[1.0, 2.0, 3.0], [2.0, 4.0, 6.0]])  # parallel rows: rank 1
@example(rows=[[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
def test_null_direction_is_in_the_null_space(rows):
    H = np.array(rows)
    c = null_direction(H)
    assert c.shape == (H.shape[1],)
    assert np.abs(H @ c).max() <= 1e-12 * _cross_scale(H)


def test_null_direction_closed_forms():
    # m = 1: c = [h2, -h1]; m = 2: the cross product of the two rows
    np.testing.assert_allclose(null_direction(np.array([[3.0, 5.0]])), [5.0, -3.0], rtol=1e-15)
    a, b = np.array([1.0, 2.0, -0.5]), np.array([0.3, -1.0, 2.0])
    np.testing.assert_allclose(null_direction(np.vstack([a, b])), np.cross(a, b), atol=1e-14)
    # m = 3 on the identity columns: the direction of the free 4th coordinate
    c = null_direction(np.eye(3, 4))
    np.testing.assert_allclose(c / np.linalg.norm(c) * np.sign(c[3]), [0, 0, 0, 1], atol=1e-15)


@PROPERTIES
@given(rows=wide_matrices(), z=st.lists(entries, min_size=4, max_size=4))
@example(rows=[[-2.0, 1.0]], z=[1.0, 0.0, 0.0, 0.0])
@example(rows=[[0.0, 1.0]], z=[0.0, 0.0, 0.0, 0.0])  # zeta_dot = 0: no motion
@example(rows=[[1.0, 2.0, 3.0], [0.0, 1.0, -1.0]], z=[0.0, 0.0, 1.0, 0.0])
def test_null_direction_equals_the_projector_of_eq_13(rows, z):
    H = np.array(rows)
    sv = np.linalg.svd(H, compute_uv=False)
    assume(sv[-1] > 1e-3 and sv[-1] > 1e-3 * sv[0])  # full rank: the null space is a line
    c = null_direction(H)
    u = c / np.linalg.norm(c)
    P = null_space_projector(H)  # E - H^+ H of eq. (13)
    # (E - H^+ H) applied to the primitive's rates returns them ...
    np.testing.assert_allclose(P @ u, u, atol=1e-9)
    # ... and the projector is the rank-one projector onto the null direction, so eq. (13)
    # with any zeta_dot moves along +-u
    np.testing.assert_allclose(P, np.outer(u, u), atol=1e-9)
    zeta = np.array(z[: H.shape[1]])
    np.testing.assert_allclose(P @ zeta, (u @ zeta) * u, atol=1e-9 * max(1.0, np.abs(zeta).max()))


# ---------------------------------------------------------------------- primitive rates
@st.composite
def constraint_and_primitive(draw):
    """A random H~bm (m, n) with 1 <= m < n <= 7 and one of its primitives."""
    n = draw(st.integers(2, 7))
    m = draw(st.integers(1, n - 1))
    rows = draw(st.lists(st.lists(entries, min_size=n, max_size=n), min_size=m, max_size=m))
    prims = primitives(n, m)
    k = draw(st.integers(0, len(prims) - 1))
    return np.array(rows), prims[k]


@PROPERTIES
@given(case=constraint_and_primitive(), speed=st.floats(0.01, 5.0))
@example(case=(np.array([[10.0, 1.0, 0.1]]), Primitive(3, -1, (1, 2))), speed=0.4)
def test_primitive_rates_move_the_actuated_joints_at_the_speed_in_the_null_space(case, speed):
    H, p = case
    a = H[:, list(p.joints)]
    sv = np.linalg.svd(a, compute_uv=False)
    assume(sv[-1] > 1e-6)  # H~bm^a of full rank: the primitive is available
    qd = primitive_rates(H, p, speed)
    locked = [j for j in range(H.shape[1]) if j not in p.joints]
    assert np.all(qd[locked] == 0.0)  # servo-locked joints stay exactly at rest
    assert np.linalg.norm(qd) == pytest.approx(speed, rel=1e-12)
    assert np.abs(H @ qd).max() <= 1e-12 * max(1.0, np.abs(H).max()) * speed
    # the other sign of the same subset moves exactly the other way
    flipped = primitive_rates(H, Primitive(p.number, -p.sign, p.joints), speed)
    np.testing.assert_array_equal(flipped, -qd)
    # and the rates are eq. (13) with zeta_dot along them: (E - H^+ H) zeta_dot = zeta_dot
    P = null_space_projector(a)
    np.testing.assert_allclose(P @ qd[list(p.joints)], qd[list(p.joints)],
                               atol=1e-9 * speed)


@pytest.mark.parametrize(
    "H, primitive",
    [
        (np.array([[1.0, 0.0, 0.0]]), Primitive(3, +1, (1, 2))),  # H~bm^a = 0 (m = 1)
        (np.array([[1.0, 2.0, 3.0, 4.0], [2.0, 4.0, 6.0, 0.0]]),
         Primitive(1, -1, (0, 1, 2))),  # parallel rows (m = 2)
        (np.array([[1, 0, 0, 1, 0], [0, 1, 0, 0, 1], [1, 1, 0, 1, 1.0]]),
         Primitive(1, +1, (0, 1, 2, 3))),  # rank 2 of 3 (m = 3)
    ],
)
def test_rank_deficient_primitives_are_unavailable(H, primitive):
    c = null_direction(H[:, list(primitive.joints)])
    np.testing.assert_allclose(c, 0.0, atol=1e-12)
    np.testing.assert_array_equal(primitive_rates(H, primitive, 0.4), np.zeros(H.shape[1]))


def test_a_primitive_keeps_its_sign_along_a_path():
    """The null direction is smooth where H~bm^a has full rank: no sign flips along a
    path, so P+k means the same turning direction all the way."""
    model = builtin_model("paper-planar3")
    q_path = np.linspace(PAPER_Q0, [0.4, 1.2, -0.8], 200)
    for p in primitives(3, 1)[::2]:
        rates = [primitive_rates(coupling_inertia(model, model.state(q)), p, 1.0) for q in q_path]
        dots = [a @ b for a, b in zip(rates[:-1], rates[1:], strict=True)]
        assert min(dots) > 0.9, p.label


# ---------------------------------------------------------------------- the robots
@pytest.mark.parametrize("name", ["paper-planar3", "satellite-7dof"])
def test_every_primitive_leaves_the_base_attitude_alone(name):
    """Eq. (3): the base angular velocity from zero momentum is zero for every primitive."""
    model = builtin_model(name)
    rng = np.random.default_rng(2024)
    states = [model.state(PAPER_Q0)] if model.n == 3 else []
    states += [random_state(model, rng, base_twist=False, rate_scale=0.0) for _ in range(3)]
    prims = primitives(model.n, model.m)
    assert len(prims) == {3: 6, 7: 70}[model.n]
    angular = slice(model.nb - model.m, model.nb)  # omega_z (planar) or omega (spatial)
    for s in states:
        H = coupling_inertia(model, s)
        B = momentum_base_map(model, s)
        moved = 0
        for p in prims:
            qd = primitive_rates(H, p, 1.0)
            omega = (B @ qd)[angular]
            assert np.linalg.norm(omega) < 1e-12, (p.label, omega)
            if np.linalg.norm(qd) > 0:
                moved += 1
                assert np.linalg.norm(qd) == pytest.approx(1.0, rel=1e-12)
        assert moved >= len(prims) - 2  # at most one subset degenerate at these poses
