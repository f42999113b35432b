"""Time integration: a fixed-step RK4 and the adaptive methods of ``scipy.integrate``.

Both take a first-order system ``y' = f(t, y)`` on a flat vector and return samples at
requested output times, stopping early at a terminal event (a scalar function of
``(t, y)`` that crosses zero).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from reactionless.math import cubic_hermite

#: Integrator names accepted everywhere (scenario files, API). "rk4" is fixed-step;
#: the others are scipy's adaptive Runge-Kutta methods with error control.
INTEGRATORS = ("dop853", "rk45", "rk4")
DEFAULT_INTEGRATOR = "dop853"
DEFAULT_RTOL = 1e-10
DEFAULT_ATOL = 1e-10
DEFAULT_RK4_STEP = 1e-3

Event = Callable[[float, np.ndarray], float]


@dataclass(frozen=True)
class IntegratorSettings:
    """How a run is integrated.

    Attributes
    ----------
    method : str
        One of :data:`INTEGRATORS`.
    rtol, atol : float
        Relative and absolute tolerances (adaptive methods).
    step : float
        Step size, s (``rk4`` only).
    max_step : float
        Largest step an adaptive method may take, s.
    """

    method: str = DEFAULT_INTEGRATOR
    rtol: float = DEFAULT_RTOL
    atol: float = DEFAULT_ATOL
    step: float = DEFAULT_RK4_STEP
    max_step: float = np.inf

    def __post_init__(self):
        if self.method not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}, not '{self.method}'")
        for name in ("rtol", "atol", "step", "max_step"):
            if not getattr(self, name) > 0:
                raise ValueError(f"integrator {name} must be positive")

    def describe(self) -> dict:
        """The settings as a JSON-ready dict (only the ones the method uses)."""
        if self.method == "rk4":
            return {"method": "rk4", "step_s": self.step}
        out = {"method": self.method, "rtol": self.rtol, "atol": self.atol}
        if np.isfinite(self.max_step):
            out["max_step_s"] = self.max_step
        return out


@dataclass
class Trajectory:
    """Raw integration output: ``t`` (N,), ``y`` (N, dim), how it ended, and its cost."""

    t: np.ndarray
    y: np.ndarray
    status: str
    message: str
    n_rhs: int
    event_index: int | None = None


class NonFiniteState(FloatingPointError):
    """Raised from a right-hand side that produced NaN or inf."""


def integrate(
    rhs: Callable[[float, np.ndarray], np.ndarray],
    y0: np.ndarray,
    t_out: np.ndarray,
    settings: IntegratorSettings,
    *,
    events: Sequence[Event] = (),
    project: Callable[[np.ndarray], np.ndarray] | None = None,
    breakpoints: Sequence[float] = (),
) -> Trajectory:
    """Integrate ``y' = rhs(t, y)`` from ``t_out[0]`` and sample at ``t_out`` (s).

    Parameters
    ----------
    rhs : callable
        Right-hand side ``(t, y) -> ydot``.
    y0 : ndarray (dim,)
        Initial state.
    t_out : ndarray (N,)
        Increasing output times; the first is the start time.
    settings : IntegratorSettings
    events : sequence of callables
        Terminal events ``(t, y) -> float``; integration stops where one changes sign and
        that time is appended as the last sample.
    project : callable, optional
        Applied to the state after each fixed step (for instance to renormalise a
        quaternion); adaptive methods apply it only to their output samples.
    breakpoints : sequence of float
        Times (s) where the right-hand side is not smooth (a reference profile ends, a
        stage changes); integration restarts there instead of stepping across.

    Returns
    -------
    Trajectory
        ``status`` is ``"completed"``, ``"event"`` (with ``event_index``) or ``"failed"``.
    """
    counter = [0]

    def counted(t, y):
        counter[0] += 1
        return rhs(t, y)

    def piece(y_start, times):
        if settings.method == "rk4":
            return _rk4(counted, y_start, times, settings.step, events, project)
        traj = _scipy(counted, y_start, times, settings, events)
        if project is not None:
            traj.y = np.array([project(row) for row in traj.y]).reshape(traj.y.shape)
        return traj

    cuts = sorted(b for b in breakpoints if t_out[0] < b < t_out[-1])
    if not cuts:
        traj = piece(y0, t_out)
        traj.n_rhs = counter[0]
        return traj
    ts, ys, y_start, traj = [], [], y0, None
    edges = [t_out[0], *cuts, t_out[-1]]
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        inner = t_out[(t_out > a) & (t_out < b)]
        times = np.concatenate([[a], inner, [b]])
        traj = piece(y_start, times)
        keep = np.isin(traj.t, t_out) | (traj.status == "event") & (traj.t == traj.t[-1])
        if not ts:
            keep[0] = True
        else:
            keep[0] = False
        ts.append(traj.t[keep])
        ys.append(traj.y[keep])
        if traj.status != "completed":
            break
        y_start = traj.y[-1]
    traj.t, traj.y = np.concatenate(ts), np.concatenate(ys)
    traj.n_rhs = counter[0]
    return traj


def _scipy(rhs, y0, t_out, settings, events) -> Trajectory:
    method = {"dop853": "DOP853", "rk45": "RK45"}[settings.method]
    wrapped = []
    for ev in events:

        def f(t, y, ev=ev):
            return ev(t, y)

        f.terminal = True
        wrapped.append(f)
    try:
        sol = solve_ivp(
            rhs,
            (t_out[0], t_out[-1]),
            y0,
            method=method,
            t_eval=t_out,
            rtol=settings.rtol,
            atol=settings.atol,
            max_step=settings.max_step,
            events=wrapped or None,
        )
    except NonFiniteState as exc:
        return Trajectory(t_out[:1], y0[None, :], "failed", str(exc), 0)
    t, y = sol.t, sol.y.T
    if sol.status == 1:
        k = next(i for i, te in enumerate(sol.t_events) if len(te))
        te, ye = sol.t_events[k][0], sol.y_events[k][0]
        if len(t) == 0 or te > t[-1]:
            t = np.append(t, te)
            y = np.vstack([y, ye]) if len(y) else ye[None, :]
        return Trajectory(t, y, "event", f"event {k} at t = {te:.6g} s", 0, k)
    if sol.status < 0:
        return Trajectory(t, y, "failed", sol.message, 0)
    return Trajectory(t, y, "completed", "reached the final time", 0)


def _rk4(rhs, y0, t_out, h, events, project) -> Trajectory:
    ts, ys = [t_out[0]], [np.array(y0, dtype=float)]
    t0, t_end = float(t_out[0]), float(t_out[-1])
    t, y = t0, np.array(y0, dtype=float)
    values = [ev(t, y) for ev in events]
    k_out, step = 1, 0
    while k_out < len(t_out) and t < t_end - 1e-12:
        step += 1
        t_new = min(t0 + step * h, t_end)  # no accumulated round-off in t
        h_step = t_new - t
        try:
            k1 = rhs(t, y)
            k2 = rhs(t + 0.5 * h_step, y + 0.5 * h_step * k1)
            k3 = rhs(t + 0.5 * h_step, y + 0.5 * h_step * k2)
            k4 = rhs(t_new, y + h_step * k3)
        except NonFiniteState as exc:
            return Trajectory(np.array(ts), np.array(ys), "failed", str(exc), 0)
        y_new = y + (h_step / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if project is not None:
            y_new = project(y_new)
        # Output samples inside (t, t_new]: on a step boundary take the step's state,
        # between boundaries a cubic Hermite interpolation from the end slopes.
        f_new = None
        while k_out < len(t_out) and t_out[k_out] <= t_new + 1e-9 * h:
            if t_out[k_out] >= t_new - 1e-9 * h:
                ys.append(y_new.copy())
            else:
                f_new = rhs(t_new, y_new) if f_new is None else f_new
                ys.append(cubic_hermite(t, y, k1, t_new, y_new, f_new, t_out[k_out])[0])
            ts.append(t_out[k_out])
            k_out += 1
        for i, ev in enumerate(events):
            v = ev(t_new, y_new)
            if values[i] != 0 and np.sign(v) != np.sign(values[i]):
                frac = values[i] / (values[i] - v)
                te = t + frac * h_step
                ye = y + frac * (y_new - y)
                while ts and ts[-1] > te:
                    ts.pop()
                    ys.pop()
                ts.append(te)
                ys.append(ye)
                return Trajectory(
                    np.array(ts), np.array(ys), "event", f"event {i} at t = {te:.6g} s", 0, i
                )
            values[i] = v
        t, y = t_new, y_new
    return Trajectory(np.array(ts), np.array(ys), "completed", "reached the final time", 0)
