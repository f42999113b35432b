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
        at rest: :func:`spline_values` of :attr:`coefficients`.
        """
        qq = spline_values(self._knot_list, self.coefficients, t, self.hold_start,
                           self.hold_end)
        n = self._n
        return qq[:n], qq[n:]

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
        """``[q_d, 0]`` (2n,) held after the last knot."""
        return np.concatenate([self.y[-1, self.kin.na :], np.zeros(self._n)])


def spline_values(knots, coefficients: np.ndarray, times, start: np.ndarray, end: np.ndarray,
                  t_end=None, lanes: np.ndarray | None = None) -> np.ndarray:
    """Piecewise cubics in the power basis at ``times``, held before and after the knots.

    On interval ``k`` the value is ``[1, u, u^2, u^3] @ coefficients[k]`` with
    ``u = t - knots[k]`` (:attr:`Reference.coefficients`); at ``t <= knots[0]`` it is
    ``start``, at ``t >= t_end`` it is ``end``.

    Parameters
    ----------
    knots : sequence of float (N,)
        Increasing knot times, s, shared by every spline (a list is fastest for one time).
    coefficients : ndarray (N - 1, 4, m), or (B, N - 1, 4, m) with ``lanes``
        One spline, or ``B`` splines on the same knots.
    times : float or ndarray (L,)
        Evaluation times, s.
    start, end : ndarray (m,), or (B, m) with ``lanes``
        Values held before the first knot and from ``t_end`` on.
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
        if times >= (knots[-1] if t_end is None else t_end):
            return end.copy()
        if times <= knots[0]:  # (with one knot every time is before or after)
            return start.copy()
        k = bisect_right(knots, times) - 1
        u = times - knots[k]
        return np.array((1.0, u, u * u, u * u * u)) @ coefficients[k]
    t = np.asarray(times, dtype=float)
    if t.ndim == 0:
        return spline_values(knots, coefficients, float(t), start=start, end=end,
                             t_end=t_end, lanes=lanes)
    knots = np.asarray(knots, dtype=float)
    m = len(knots) - 1
    if m < 1:  # one knot: held everywhere
        return np.where((t >= knots[0])[:, None], end if lanes is None else end[lanes],
                        start if lanes is None else start[lanes])
    k = np.searchsorted(knots, t, side="right") - 1
    np.minimum(np.maximum(k, 0, out=k), m - 1, out=k)
    u = t - knots[k]
    powers = np.stack((np.ones_like(u), u, u * u, u * u * u), axis=1)[:, None, :]  # (L, 1, 4)
    C = coefficients[k] if lanes is None else coefficients[lanes, k]  # (L, 4, m)
    out = np.matmul(powers, C)[:, 0]  # row by row the product one time takes
    t_stop = knots[-1] if t_end is None else (t_end if lanes is None else t_end[lanes])
    after = t >= t_stop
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
                        rtol: float = REFERENCE_RTOL, atol: float = REFERENCE_ATOL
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
