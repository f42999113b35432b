"""Kinematic references: integrate a planner's joint-rate law, then let PD (14) track it.

A *law* maps ``(t, y, terms)`` to joint rates ``qd_d`` (n,), where ``y = [attitude, q_d]``
is the reference vector of :class:`~reactionless.planning.kinematics.ZeroMomentumKinematics`
and ``terms`` its :class:`KinematicTerms` at ``y``. The reference is integrated with scipy's
DOP853 and stored as a C1 cubic Hermite spline through knots every ``knot_dt`` seconds
(positions and the law's rates at the knots), so tracking costs one cubic evaluation per
right-hand side.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from reactionless.math import cubic_hermite
from reactionless.planning.kinematics import KinematicTerms, ZeroMomentumKinematics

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
        """``(q_d, qd_d)`` at time ``t`` (s); held (zero rate) outside the knots."""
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
        """Reference joint angles (len(times), n) at many times."""
        return np.array([self.joint(t)[0] for t in times])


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

    wrapped = []
    for ev, *_ in events:

        def f(t, y, ev=ev):
            return ev(t, y, kin.terms(y))

        f.terminal = True
        wrapped.append(f)
    n_knots = max(int(np.ceil((t1 - t0) / knot_dt - 1e-9)), 1)
    t_eval = np.linspace(t0, t1, n_knots + 1)
    status, message = "completed", "reference reached its end"
    sol = solve_ivp(rhs, (t0, t1), y0, method="DOP853", t_eval=t_eval, rtol=rtol, atol=atol,
                    events=wrapped or None)
    t, Y = sol.t, sol.y.T
    if sol.status == 1:
        k = next(i for i, te in enumerate(sol.t_events) if len(te))
        te, ye = sol.t_events[k][0], sol.y_events[k][0]
        status = events[k][1]
        what = events[k][2] if len(events[k]) > 2 else status
        message = f"{what} at t = {te:.4g} s"
        if len(t) == 0 or te > t[-1] + 1e-12:
            t = np.append(t, te)
            Y = np.vstack([Y.reshape(-1, len(y0)), ye])
    elif sol.status < 0:
        status, message = "failed", sol.message
    if len(t) == 0:
        t, Y = np.array([t0]), y0[None, :]
    Yd = np.array([rhs(tk, yk) for tk, yk in zip(t, Y, strict=True)])
    return Reference(kin, t, Y, Yd, status, message)
