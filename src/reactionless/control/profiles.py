"""Reference profiles: joint-space point-to-point motions and the task-space quintic (17).

Every profile maps a time (s) to position, velocity and acceleration, holds the final
value after its duration, and accepts vectors of any size for the endpoints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PROFILES = ("cycloidal", "quintic")


@dataclass(frozen=True)
class PointToPoint:
    """A rest-to-rest motion from ``start`` to ``goal`` over ``duration`` seconds.

    ``kind`` is ``"cycloidal"``, ``s(u) = u - sin(2 pi u) / (2 pi)`` as in ReDySim, or
    ``"quintic"``, ``s(u) = 10 u^3 - 15 u^4 + 6 u^5``, with ``u = t / duration``.
    """

    start: np.ndarray
    goal: np.ndarray
    duration: float
    kind: str = "cycloidal"

    def __post_init__(self):
        if self.kind not in PROFILES:
            raise ValueError(f"profile must be one of {PROFILES}, not '{self.kind}'")
        if not self.duration > 0:
            raise ValueError(f"profile duration must be positive, got {self.duration}")

    def _shape(self, t: float) -> tuple[float, float, float]:
        T = self.duration
        if t >= T:
            return 1.0, 0.0, 0.0
        if t <= 0.0:
            return 0.0, 0.0, 0.0
        u = t / T
        if self.kind == "cycloidal":
            w = 2.0 * np.pi
            return u - np.sin(w * u) / w, (1.0 - np.cos(w * u)) / T, w * np.sin(w * u) / T**2
        return (
            u**3 * (10.0 - 15.0 * u + 6.0 * u * u),
            30.0 * u * u * (1.0 - u) ** 2 / T,
            60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / T**2,
        )

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at time ``t`` (each of the endpoints' shape)."""
        s, sd, sdd = self._shape(float(t))
        d = self.goal - self.start
        return self.start + s * d, sd * d, sdd * d


def quintic_velocity(t: float, T: float, x_start, x_goal, v_start=0.0, v_goal=0.0
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Quintic interpolation of eq. (17): position and velocity at time ``t`` (s).

    ``xdot(t) = a + 3 b u^2 + 4 c u^3 + 5 d u^4`` with ``u = t / T``, ``v = (x_F - x_I)/T``,
    ``a = xdot_I``, ``b = 10 v - (6 xdot_I + 4 xdot_F)``, ``c = -15 v + (8 xdot_I + 7 xdot_F)``,
    ``d = 6 v - (3 xdot_I + 3 xdot_F)``; zero boundary accelerations. Holds ``x_F`` (and
    ``xdot_F``) after ``T``. ``t`` may be an array of times (N,): position and velocity are
    then (N,) + the endpoints' shape.
    """
    xI, xF = np.asarray(x_start, float), np.asarray(x_goal, float)
    vI = v_start if np.ndim(v_start) else np.full(xI.shape, float(v_start))
    vF = v_goal if np.ndim(v_goal) else np.full(xI.shape, float(v_goal))
    if np.ndim(t):  # times (N,): the same arithmetic, position and velocity (N, ...)
        t = np.asarray(t, dtype=float).reshape((-1,) + (1,) * xI.ndim)
        pos, vel = _quintic(np.maximum(t, 0.0) / T, T, xI, xF, vI, vF)
        after = t >= T
        pos = np.where(after, xF + (t - T) * vF, pos)
        return pos, np.where(after, np.asarray(vF, dtype=float), vel)
    if t >= T:
        return xF + (t - T) * vF, np.array(vF, dtype=float)
    return _quintic(max(t, 0.0) / T, T, xI, xF, vI, vF)


def _quintic(u, T, xI, xF, vI, vF):
    """Position and velocity of eq. (17) at normalised time ``u`` (a float or (N, 1))."""
    v = (xF - xI) / T
    a = vI
    b = 10 * v - (6 * vI + 4 * vF)
    c = -15 * v + (8 * vI + 7 * vF)
    d = 6 * v - (3 * vI + 3 * vF)
    u2, u3 = u * u, u * u * u
    vel = a + (3 * u2) * b + (4 * u3) * c + (5 * u2 * u2) * d
    pos = xI + T * (a * u + b * u3 + c * (u3 * u) + d * (u3 * u2))
    return pos, vel
