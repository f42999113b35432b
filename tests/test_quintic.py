"""The task-space quintic of eq. (17): boundary values, zero boundary accelerations, and
position the integral of velocity, with a non-zero start velocity (the hybrid's case)."""

import numpy as np
import pytest
from scipy.integrate import quad

from reactionless.control import quintic_velocity

T = 4.0  # s
X_I, X_F = np.array([0.2, -0.8, 0.0]), np.array([2.8, -0.5, 0.0])  # m
V_I, V_F = np.array([0.3, -0.2, 0.0]), np.array([-0.1, 0.05, 0.0])  # m/s


def velocity(t):
    return quintic_velocity(t, T, X_I, X_F, V_I, V_F)[1]


def test_boundary_positions_and_velocities():
    pos0, vel0 = quintic_velocity(0.0, T, X_I, X_F, V_I, V_F)
    posT, velT = quintic_velocity(T - 1e-12, T, X_I, X_F, V_I, V_F)
    np.testing.assert_allclose(pos0, X_I, atol=1e-14)
    np.testing.assert_allclose(vel0, V_I, atol=1e-14)
    np.testing.assert_allclose(posT, X_F, atol=1e-10)
    np.testing.assert_allclose(velT, V_F, atol=1e-10)


@pytest.mark.parametrize("t", [0.0, T])
def test_boundary_accelerations_are_zero(t):
    h = 1e-6  # one-sided differences inside [0, T)
    a = velocity(h) - velocity(0.0) if t == 0.0 else velocity(T - 1e-12) - velocity(T - h)
    a = a / h
    np.testing.assert_allclose(a, 0.0, atol=1e-4)


@pytest.mark.parametrize("t", [0.7, 2.0, 3.3])
def test_position_is_the_integral_of_velocity(t):
    pos = quintic_velocity(t, T, X_I, X_F, V_I, V_F)[0]
    integral = np.array([quad(lambda s, i=i: velocity(s)[i], 0.0, t)[0] for i in range(3)])
    np.testing.assert_allclose(pos, X_I + integral, atol=1e-12)


def test_holds_the_goal_after_T():
    pos, vel = quintic_velocity(T + 1.0, T, X_I, X_F, V_I, 0.0)
    np.testing.assert_allclose(pos, X_F)
    np.testing.assert_allclose(vel, 0.0)
