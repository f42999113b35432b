"""The coupling inertia ``H~bm`` (eq. 3) and the momentum base map, signs included.

MuJoCo's mass matrix gives both independently (tests/oracles/coupling.py). The second test
checks the relation the reactionless constraint rests on: with zero total momentum the
base turns at ``omega = -H~w^{-1} H~bm qd``, ``H~w`` the base's rotational inertia about
the system CoM at zero linear momentum (a Schur complement of eq. 2's ``H_b``); flipping
the sign of ``H~bm`` flips that ``omega``.
"""

from functools import cache

import numpy as np
import pytest
from oracles.coupling import base_rows, mujoco_coupling_inertia, mujoco_momentum_base_map

from reactionless import builtin_model
from reactionless.dynamics import coupling_inertia, equations_of_motion, momentum_base_map
from reactionless.validation import MujocoOracle, random_state

N_STATES = 3


@cache
def twin(name):
    model = builtin_model(name)
    return model, MujocoOracle(model)


@pytest.fixture(params=["paper-planar3", "satellite-7dof"])
def robot(request):
    return twin(request.param)


def states(model, seed):
    rng = np.random.default_rng(seed)
    return [random_state(model, rng) for _ in range(N_STATES)]


def test_coupling_inertia_equals_mujocos(robot):
    model, oracle = robot
    for s in states(model, 11):
        ours, theirs = coupling_inertia(model, s), mujoco_coupling_inertia(oracle, s)
        assert np.abs(theirs).max() > 1.0  # kg m^2: a real test of the sign
        np.testing.assert_allclose(ours, theirs, rtol=1e-10, atol=1e-10 * np.abs(theirs).max())


def test_momentum_base_map_equals_mujocos(robot):
    model, oracle = robot
    for s in states(model, 12):
        B = mujoco_momentum_base_map(oracle, s)
        np.testing.assert_allclose(momentum_base_map(model, s), B, rtol=1e-10,
                                   atol=1e-12 * np.abs(B).max())


def test_base_turns_at_minus_H_w_inverse_H_bm_qd(robot):
    model, oracle = robot
    lin, ang = base_rows(model)
    rng = np.random.default_rng(13)
    for s in states(model, 13):
        qd = rng.standard_normal(model.n)
        omega_mj = (mujoco_momentum_base_map(oracle, s) @ qd)[ang]
        assert np.abs(omega_mj).max() > 1e-3  # rad/s
        H_b = equations_of_motion(model, s).H_b
        H_w = H_b[np.ix_(ang, ang)] - H_b[np.ix_(ang, lin)] @ np.linalg.solve(
            H_b[np.ix_(lin, lin)], H_b[np.ix_(lin, ang)])
        omega = -np.linalg.solve(H_w, coupling_inertia(model, s) @ qd)
        np.testing.assert_allclose(omega, omega_mj, rtol=1e-10,
                                   atol=1e-10 * np.abs(omega_mj).max())
