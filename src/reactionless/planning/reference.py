"""Kinematic references: integrate a planner's joint-rate law, then let PD (14) track it.

A *law* maps ``(t, y, terms)`` to joint rates ``qd_d`` (n,), where ``y = [attitude, q_d]``
is the reference vector of :class:`~reactionless.planning.kinematics.ZeroMomentumKinematics`
and ``terms`` its :class:`KinematicTerms` at ``y``. The reference is integrated with
DOP853 and stored as a C1 cubic Hermite spline through knots every ``knot_dt`` seconds
(positions and the law's rates at the knots), so tracking costs one cubic evaluation per
right-hand side.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from reactionless.math import cubic_hermite
from reactionless.planning.kinematics import KinematicTerms, ZeroMomentumKinematics
from reactionless.simulation import IntegratorSettings, integrate
from reactionless.simulation.paths import plain

Law = Callable[[float, np.ndarray, KinematicTerms], np.ndarray]
#: A reference stop condition: ``(t, y, terms) -> float``; stops where it changes sign.
RefEvent = Callable[[float, np.ndarray, KinematicTerms], float]

REFERENCE_RTOL = 1e-10
REFERENCE_ATOL = 1e-10


@dataclass
class Reference:
    """A planned joint motion: knots ``t`` (N,), reference vectors ``y`` (N, na + n).

    Attributes
    ----------
    status : str
        ``"completed"`` or the label of the stop event that ended it.
    t_end : float
        Last time of the reference, s.
    """

    kin: ZeroMomentumKinematics
    t: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    status: str = "completed"
    message: str = ""

    @property
    def t_end(self) -> float:
        """Last time of the reference, s."""
        return float(self.t[-1])

    def joint(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(q_d, qd_d)`` at time ``t`` (s); held (zero rate) outside the knots.

        The spline of :meth:`joint_plain`, evaluated from per-interval power-basis
        coefficients (one small matrix product per call; equal to round-off).
        """
        if plain():
            return self.joint_plain(t)
        knots = self._knot_list
        if t >= knots[-1]:
            return self._end_q.copy(), np.zeros(self._n)
        if t <= knots[0]:
            return self._start_q.copy(), self._start_qd.copy()
        k = bisect_right(knots, t) - 1
        s = (t - knots[k]) * self._inv_h[k]
        qq = np.array((1.0, s, s * s, s * s * s)) @ self._coefficients[k]
        n = self._n
        return qq[:n], qq[n:]

    def joint_plain(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`joint` by the plain cubic Hermite formula (the reference path)."""
        na, knots = self.kin.na, self.t
        if t >= knots[-1]:
            return self.y[-1, na:].copy(), np.zeros(self.y.shape[1] - na)
        if t <= knots[0]:
            return self.y[0, na:].copy(), self.yd[0, na:].copy()
        k = int(np.searchsorted(knots, t, side="right")) - 1
        y, yd = self.y, self.yd
        return cubic_hermite(knots[k], y[k, na:], yd[k, na:], knots[k + 1], y[k + 1, na:],
                             yd[k + 1, na:], t)

    def joint_angles(self, times: np.ndarray) -> np.ndarray:
        """Reference joint angles (len(times), n) rad at many times (s), as :meth:`joint`."""
        times = np.asarray(times, dtype=float)
        if plain() or len(self.t) < 2:
            return np.array([self.joint(t)[0] for t in times]).reshape(len(times), self._n)
        knots, n = self.t, self._n
        k = np.searchsorted(knots, times, side="right") - 1
        k = np.minimum(np.maximum(k, 0), len(knots) - 2)
        s = ((times - knots[k]) / np.diff(knots)[k])[:, None]
        C = self._coefficients[k, :, :n]
        q = ((C[:, 3] * s + C[:, 2]) * s + C[:, 1]) * s + C[:, 0]
        q[times >= knots[-1]] = self._end_q
        q[times <= knots[0]] = self._start_q
        return q

    # ------------------------------------------------------------------ fast evaluation
    @cached_property
    def _n(self) -> int:
        return self.y.shape[1] - self.kin.na

    @cached_property
    def _knot_list(self) -> list[float]:
        return self.t.tolist()

    @cached_property
    def _end_q(self) -> np.ndarray:
        return self.y[-1, self.kin.na :].copy()

    @cached_property
    def _start_q(self) -> np.ndarray:
        return self.y[0, self.kin.na :].copy()

    @cached_property
    def _start_qd(self) -> np.ndarray:
        return self.yd[0, self.kin.na :].copy()

    @cached_property
    def _inv_h(self) -> list[float]:
        return (1.0 / np.diff(self.t)).tolist() if len(self.t) > 1 else []

    @cached_property
    def _coefficients(self) -> np.ndarray:
        """(N - 1, 4, 2n): ``[q_d, qd_d] = [1, s, s^2, s^3] @ C[k]`` on interval ``k``."""
        na = self.kin.na
        y0, y1 = self.y[:-1, na:], self.y[1:, na:]
        h = np.diff(self.t)[:, None]
        f0, f1 = h * self.yd[:-1, na:], h * self.yd[1:, na:]
        c2 = 3.0 * (y1 - y0) - 2.0 * f0 - f1
        c3 = 2.0 * (y0 - y1) + f0 + f1
        value = np.stack([y0, f0, c2, c3], axis=1)
        slope = np.stack([f0, 2.0 * c2, 3.0 * c3, np.zeros_like(c3)], axis=1) / h[:, :, None]
        return np.ascontiguousarray(np.concatenate([value, slope], axis=2))


def knot_times(t0: float, t1: float, knot_dt: float) -> np.ndarray:
    """Knots (N,) of a reference over [t0, t1] s: evenly spaced, at most ``knot_dt`` apart."""
    n_knots = max(int(np.ceil((t1 - t0) / knot_dt - 1e-9)), 1)
    return np.linspace(t0, t1, n_knots + 1)


def integrate_reference(
    kin: ZeroMomentumKinematics,
    y0: np.ndarray,
    law: Law,
    t0: float,
    t1: float,
    *,
    knot_dt: float = 0.01,
    events: Sequence[tuple] = (),
    rtol: float = REFERENCE_RTOL,
    atol: float = REFERENCE_ATOL,
) -> Reference:
    """Integrate ``ydot = [attitude rate, law(t, y)]`` from ``t0`` to ``t1`` (s).

    Parameters
    ----------
    kin : ZeroMomentumKinematics
    y0 : ndarray (na + n,)
        Start reference vector.
    law : callable
        ``(t, y, terms) -> qd_d``. Laws must stay finite: guard singular matrices with a
        stop event (the law is never evaluated past a terminal event).
    events : sequence of (callable, label[, description])
        Terminal stop conditions with the status to report (and words for the message).

    Returns
    -------
    Reference
        Ends early (status = the event's label) where an event fires.
    """

    def rhs(t, y):
        terms = kin.terms(y)
        return kin.rate(y, law(t, y, terms), terms)

    stops = [lambda t, y, ev=ev: ev(t, y, kin.terms(y)) for ev, *_ in events]
    settings = IntegratorSettings(method="dop853", rtol=rtol, atol=atol)
    traj = integrate(rhs, np.asarray(y0, dtype=float), knot_times(t0, t1, knot_dt), settings,
                     events=stops)
    t, Y = traj.t, traj.y
    status, message = "completed", "reference reached its end"
    if traj.status == "event":
        k = traj.event_index
        status = events[k][1]
        what = events[k][2] if len(events[k]) > 2 else status
        message = f"{what} at t = {t[-1]:.4g} s"
    elif traj.status == "failed":
        status, message = "failed", traj.message
    if len(t) == 0:
        t, Y = np.array([t0]), np.asarray(y0, dtype=float)[None, :]
    Yd = np.array([rhs(tk, yk) for tk, yk in zip(t, Y, strict=True)])
    return Reference(kin, t, Y, Yd, status, message)
