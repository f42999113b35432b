"""Kinematic references: integrate a planner's joint-rate law, then let PD (14) track it.

A *law* maps ``(t, y, terms)`` to joint rates ``qd_d`` (n,), where ``y = [attitude, q_d]``
is the reference vector of :class:`~reactionless.planning.kinematics.ZeroMomentumKinematics`
and ``terms`` its :class:`KinematicTerms` at ``y``. The reference is integrated with
DOP853 and stored as a C1 cubic Hermite spline through knots every ``knot_dt`` seconds
(positions and the law's rates at the knots), so tracking costs one cubic evaluation per
right-hand side (:func:`spline_values`, for one time or many, one reference or many).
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
        """``(q_d, qd_d)`` (n,) rad and rad/s at time ``t`` (s); held outside the knots.

        Before the first knot the start (angles and rates), after the last the end angles
        at rest (at the last knot itself its angles and rates): :func:`spline_values` of
        :attr:`coefficients`.
        """
        qq = spline_values(self._knot_list, self.coefficients, t, self.hold_start,
                           self.hold_end)
        n = self._n
        return qq[:n], qq[n:]

    def joint_state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q_d, qd_d, qdd_d)`` (n,) rad, rad/s and rad/s^2 at time ``t`` (s).

        The C2 quintic Hermite reference of :attr:`full_coefficients` (the knots' angles
        and rates as :meth:`joint`'s cubic, which agrees with it to the interpolation
        error; accelerations continuous, for laws that feed them forward). Held outside
        the knots as :meth:`joint`, with the first knot's acceleration up to the first
        knot (so that the start itself has the acceleration the motion starts with) and
        zero acceleration after the last.
        """
        qq = spline_values(self._knot_list, self.full_coefficients, t, self.hold_start_full,
                           self.hold_end_full)
        n = self._n
        return qq[:n], qq[n : 2 * n], qq[2 * n :]

    def vectors(self, times: np.ndarray) -> np.ndarray:
        """Reference vectors ``[attitude, q_d]`` (len(times), na + n) at many times (s).

        The cubic Hermite through the knots' vectors and the law's rates there (the
        attitude and the joints alike; the joints as :meth:`joint`'s spline), held at the
        first knot before it and at the last knot after it.
        """
        t = np.asarray(times, dtype=float).reshape(-1)
        if len(self.t) < 2:
            return np.repeat(self.y[:1], len(t), axis=0)
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 2)
        at = np.clip(t, self.t[0], self.t[-1])[:, None]
        return cubic_hermite(self.t[k, None], self.y[k], self.yd[k], self.t[k + 1, None],
                             self.y[k + 1], self.yd[k + 1], at)[0]

    def joint_angles(self, times: np.ndarray) -> np.ndarray:
        """Reference joint angles (len(times), n) rad at many times (s), as :meth:`joint`."""
        times = np.asarray(times, dtype=float).reshape(-1)
        return spline_values(self.t, self.coefficients, times, start=self.hold_start,
                             end=self.hold_end)[:, : self._n]

    @cached_property
    def coefficients(self) -> np.ndarray:
        """Power-basis coefficients (N - 1, 4, 2n) of the spline, per knot interval.

        On interval ``k`` (``t[k] <= t <= t[k + 1]``), with ``u = t - t[k]`` (s),
        ``[q_d, qd_d] = [1, u, u^2, u^3] @ coefficients[k]``: the cubic Hermite polynomial
        through the knots' angles (rad) and rates (rad/s), and its derivative. Empty
        (0, 4, 2n) for a single knot.
        """
        na = self.kin.na
        y0, y1 = self.y[:-1, na:], self.y[1:, na:]
        h = np.diff(self.t)[:, None]
        d0, d1 = self.yd[:-1, na:], self.yd[1:, na:]
        slope = (y1 - y0) / h
        c2 = (3.0 * slope - 2.0 * d0 - d1) / h
        c3 = (d0 + d1 - 2.0 * slope) / (h * h)
        value = np.stack([y0, d0, c2, c3], axis=1)
        rate = np.stack([d0, 2.0 * c2, 3.0 * c3, np.zeros_like(c3)], axis=1)
        return np.ascontiguousarray(np.concatenate([value, rate], axis=2))

    @cached_property
    def knot_accelerations(self) -> np.ndarray:
        """Joint accelerations (N, n) rad/s^2 at the knots.

        Second-order differences of the law's rates there (``np.gradient``; zero for a
        single knot).
        """
        rates = self.yd[:, self.kin.na :]
        if len(self.t) < 2:
            return np.zeros_like(rates)
        return np.gradient(rates, self.t, axis=0, edge_order=2 if len(self.t) > 2 else 1)

    @cached_property
    def full_coefficients(self) -> np.ndarray:
        """Power-basis coefficients (N - 1, 6, 3n) of the C2 reference of :meth:`joint_state`.

        On interval ``k``, ``[q_d, qd_d, qdd_d] = [1, u, ..., u^5] @ full_coefficients[k]``
        (rad, rad/s, rad/s^2): the quintic Hermite polynomial through the knots' angles,
        rates and :attr:`knot_accelerations`, and its two derivatives.
        """
        na = self.kin.na
        p0, p1 = self.y[:-1, na:], self.y[1:, na:]
        v0, v1 = self.yd[:-1, na:], self.yd[1:, na:]
        acc = self.knot_accelerations
        a0, a1 = acc[:-1], acc[1:]
        h = np.diff(self.t)[:, None]
        # In s = u / h: the residuals of the quadratic start at s = 1 (value, rate, accel.)
        r0 = p1 - p0 - v0 * h - 0.5 * a0 * h**2
        r1 = (v1 - v0 - a0 * h) * h
        r2 = (a1 - a0) * h**2
        c3 = (10 * r0 - 4 * r1 + 0.5 * r2) / h**3
        c4 = (-15 * r0 + 7 * r1 - r2) / h**4
        c5 = (6 * r0 - 3 * r1 + 0.5 * r2) / h**5
        zero = np.zeros_like(c3)
        value = np.stack([p0, v0, 0.5 * a0, c3, c4, c5], axis=1)
        rate = np.stack([v0, a0, 3 * c3, 4 * c4, 5 * c5, zero], axis=1)
        accel = np.stack([a0, 6 * c3, 12 * c4, 20 * c5, zero, zero], axis=1)
        return np.ascontiguousarray(np.concatenate([value, rate, accel], axis=2))

    @cached_property
    def hold_start_full(self) -> np.ndarray:
        """``[q_d, qd_d, qdd_d]`` (3n,) of the first knot, held up to it."""
        return np.concatenate([self.hold_start, self.knot_accelerations[0]])

    @cached_property
    def hold_end_full(self) -> np.ndarray:
        """``[q_d, 0, 0]`` (3n,) held after the last knot."""
        return np.concatenate([self.hold_end, np.zeros(self._n)])

    @cached_property
    def _n(self) -> int:
        return self.y.shape[1] - self.kin.na

    @cached_property
    def _knot_list(self) -> list[float]:
        return self.t.tolist()

    @cached_property
    def hold_start(self) -> np.ndarray:
        """``[q_d, qd_d]`` (2n,) held before the first knot."""
        na = self.kin.na
        return np.concatenate([self.y[0, na:], self.yd[0, na:]])

    @cached_property
    def hold_end(self) -> np.ndarray:
        """``[q_d, 0]`` (2n,) held after the last knot (the end time itself has its rate)."""
        return np.concatenate([self.y[-1, self.kin.na :], np.zeros(self._n)])


_POWERS = np.arange(8.0)


def spline_values(knots, coefficients: np.ndarray, times, start: np.ndarray, end: np.ndarray,
                  t_end=None, lanes: np.ndarray | None = None) -> np.ndarray:
    """Piecewise cubics in the power basis at ``times``, held before and after the knots.

    On interval ``k`` the value is ``[1, u, u^2, ...] @ coefficients[k]`` with
    ``u = t - knots[k]`` (:attr:`Reference.coefficients`); at ``t <= knots[0]`` it is
    ``start``, at ``t > t_end`` it is ``end`` (at ``t_end`` itself the last interval's
    cubic: a reference's end time has its last knot's rates).

    Parameters
    ----------
    knots : sequence of float (N,)
        Increasing knot times, s, shared by every spline (a list is fastest for one time).
    coefficients : ndarray (N - 1, d, m), or (B, N - 1, d, m) with ``lanes``
        One spline, or ``B`` splines on the same knots; ``d`` powers (4: cubic, 6: quintic).
    times : float or ndarray (L,)
        Evaluation times, s.
    start, end : ndarray (m,), or (B, m) with ``lanes``
        Values held before the first knot and after ``t_end``.
    t_end : float or ndarray (B,), optional
        Where each spline's hold begins, s (default: the last knot). A spline that ends
        between two knots has its last interval's coefficients on the interval it ends in.
    lanes : ndarray of int (L,), optional
        Which of the ``B`` splines each time evaluates.

    Returns
    -------
    ndarray (m,) for one time without ``lanes``, else (L, m)
        A new array.
    """
    if lanes is None and isinstance(times, float):
        if times > (knots[-1] if t_end is None else t_end):
            return end.copy()
        if times <= knots[0]:  # (with one knot every time is before or after)
            return start.copy()
        k = min(bisect_right(knots, times), len(knots) - 1) - 1
        u = times - knots[k]
        u2 = u * u
        if coefficients.shape[-2] == 4:
            return np.array((1.0, u, u2, u2 * u)) @ coefficients[k]
        if coefficients.shape[-2] == 6:
            return np.array((1.0, u, u2, u2 * u, u2 * u2, u2 * u2 * u)) @ coefficients[k]
        return u ** _POWERS[: coefficients.shape[-2]] @ coefficients[k]
    t = np.asarray(times, dtype=float)
    if t.ndim == 0:
        return spline_values(knots, coefficients, float(t), start=start, end=end,
                             t_end=t_end, lanes=lanes)
    knots = np.asarray(knots, dtype=float)
    m = len(knots) - 1
    if m < 1:  # one knot: held everywhere
        return np.where((t > knots[0])[:, None], end if lanes is None else end[lanes],
                        start if lanes is None else start[lanes])
    k = np.searchsorted(knots, t, side="right") - 1
    np.minimum(np.maximum(k, 0, out=k), m - 1, out=k)
    u = t - knots[k]
    if coefficients.shape[-2] == 4:
        powers = np.stack((np.ones_like(u), u, u * u, u * u * u), axis=1)[:, None, :]  # (L,1,4)
    else:
        powers = (u[:, None] ** _POWERS[: coefficients.shape[-2]])[:, None, :]
    C = coefficients[k] if lanes is None else coefficients[lanes, k]  # (L, 4, m)
    out = np.matmul(powers, C)[:, 0]  # row by row the product one time takes
    t_stop = knots[-1] if t_end is None else (t_end if lanes is None else t_end[lanes])
    after = t > t_stop
    if after.any():
        out[after] = end if lanes is None else end[lanes[after]]
    before = t <= knots[0]
    if before.any():
        out[before] = start if lanes is None else start[lanes[before]]
    return out


def knot_times(t0: float, t1: float, knot_dt: float) -> np.ndarray:
    """Knots (N,) of a reference over [t0, t1] s: evenly spaced, at most ``knot_dt`` apart."""
    n_knots = max(int(np.ceil((t1 - t0) / knot_dt - 1e-9)), 1)
    return np.linspace(t0, t1, n_knots + 1)


def integrate_reference(kin: ZeroMomentumKinematics, y0: np.ndarray, law: Law, t0: float,
                        t1: float, *, knot_dt: float = 0.01, events: Sequence[tuple] = (),
                        rtol: float = REFERENCE_RTOL, atol: float = REFERENCE_ATOL,
                        breakpoints: Sequence[float] = (),
                        stacked_law: Law | None = None,
                        max_steps: int | None = None, max_step: float = np.inf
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
    breakpoints : sequence of float
        Times (s) where the law is not smooth (the integration restarts there).
    stacked_law : callable, optional
        The same law on many states at once, ``(t (N,), y (N, na + n), terms of the N)
        -> qd_d (N, n)``: the knots' rates in one call instead of one per knot.
    max_steps : int, optional
        DOP853's accepted steps at most; past it the reference ends, status ``failed``.
    max_step : float
        DOP853's longest step (same unit as ``t``): the knots are its dense output, which
        between long steps of a law with a strong feedback is far less accurate than the
        steps' ends.

    Returns
    -------
    Reference
        Ends early (status = the event's label) where an event fires.
    """

    def rhs(t, y):
        terms = kin.terms(y)
        return kin.rate(y, law(t, y, terms), terms)

    stops = [lambda t, y, ev=ev: ev(t, y, kin.terms(y)) for ev, *_ in events]
    settings = IntegratorSettings(method="dop853", rtol=rtol, atol=atol, max_steps=max_steps,
                                  max_step=max_step)
    traj = integrate(rhs, np.asarray(y0, dtype=float), knot_times(t0, t1, knot_dt), settings,
                     events=stops, breakpoints=breakpoints)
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
    if stacked_law is None:
        Yd = np.array([rhs(tk, yk) for tk, yk in zip(t, Y, strict=True)])
    else:
        terms = kin.terms(Y)
        Yd = kin.rate(Y, stacked_law(t, Y, terms), terms)
    return Reference(kin, t, Y, Yd, status, message)
