"""Time integration: a fixed-step RK4 and the adaptive methods of ``scipy.integrate``.

Both take a first-order system ``y' = f(t, y)`` on a flat vector and return samples at
requested output times, stopping early at a terminal event (a scalar function of
``(t, y)`` that crosses zero).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from reactionless.math import cubic_hermite
from reactionless.simulation.paths import plain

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
        if settings.method == "dop853" and not plain():
            traj = _dop853(counted, y_start, times, settings, events)
        else:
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


# ---------------------------------------------------------------------- lean DOP853
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
_ERROR_EXPONENT = -1.0 / 8.0  # the embedded estimator is of order 7


class _Dop853Tables:
    """Butcher tables of Hairer's DOP853 (scipy's arrays), in the shapes the loop uses."""

    def __init__(self):
        from scipy.integrate._ivp import dop853_coefficients as co

        n = co.N_STAGES  # 12 stages, the 13th evaluation is the next step's first (FSAL)
        self.n = n
        self.rows = [np.ascontiguousarray(co.A[s, :s]) for s in range(1, n)]
        self.C = co.C[:n].tolist()
        self.B = np.ascontiguousarray(co.B)
        self.E3, self.E5 = co.E3.copy(), co.E5.copy()
        self.extra_rows = [np.ascontiguousarray(co.A[s, :s]) for s in range(n + 1, 16)]
        self.extra_C = co.C[n + 1 : 16].tolist()
        self.D = np.ascontiguousarray(co.D)
        self.interpolator_power = co.INTERPOLATOR_POWER


_TABLES: list[_Dop853Tables] = []


def dop853_tables() -> _Dop853Tables:
    """DOP853's tables (built once, from scipy's)."""
    if not _TABLES:
        _TABLES.append(_Dop853Tables())
    return _TABLES[0]


def _dop853(rhs, y0, t_out, settings, events) -> Trajectory:
    """DOP853 (Hairer's 8(5,3) pair with its 7th-order dense output) in one lean loop.

    The method of ``scipy.integrate.solve_ivp(method="DOP853")``, with scipy's tables,
    initial step, error norm and step control, so it takes the same steps: the same
    results to round-off (``tests/test_fast_paths.py``), without scipy's per-call wrappers
    (about 7 us per right-hand side, as much as the paper robot's whole RHS). Output at
    ``t_out`` and event roots from the dense output; terminal events as ``_scipy``.
    """
    from scipy.integrate._ivp.common import select_initial_step
    from scipy.optimize import brentq

    tab = dop853_tables()
    rtol, atol, max_step = settings.rtol, settings.atol, settings.max_step
    t, t_end = float(t_out[0]), float(t_out[-1])
    y = np.array(y0, dtype=float)
    n = len(y)
    K = np.empty((16, n))
    F = np.empty((tab.interpolator_power, n))
    try:
        K[0] = rhs(t, y)
        h_abs = select_initial_step(rhs, t, y, t_end, max_step, K[0], 1, 7, rtol, atol)
    except NonFiniteState as exc:
        return Trajectory(t_out[:1], y[None, :], "failed", str(exc), 0)
    ts, ys = [], []
    k_out = 0
    values = [float(ev(t, y)) for ev in events]
    status, message, event_index = "completed", "reached the final time", None
    try:
        while True:
            # ------------------------------------------------ one accepted step
            min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
            h_abs = min(h_abs, max_step) if h_abs > max_step else max(h_abs, min_step)
            rejected = False
            while True:
                if h_abs < min_step:
                    raise _StepTooSmall
                t_new = t + h_abs
                if t_new > t_end:
                    t_new = t_end
                h = t_new - t
                h_abs = abs(h)
                for s, (a, c) in enumerate(zip(tab.rows, tab.C[1:], strict=True), start=1):
                    stage = np.dot(K[:s].T, a)  # a fresh array: safe to scale in place
                    stage *= h
                    stage += y
                    K[s] = rhs(t + c * h, stage)
                y_new = y + h * np.dot(K[: tab.n].T, tab.B)
                K[tab.n] = f_new = rhs(t_new, y_new)
                scale = atol + np.maximum(np.abs(y), np.abs(y_new)) * rtol
                e5 = np.dot(K[: tab.n + 1].T, tab.E5) / scale
                e3 = np.dot(K[: tab.n + 1].T, tab.E3) / scale
                n5 = math.sqrt(float(np.dot(e5, e5))) ** 2  # as np.linalg.norm(e5) ** 2
                n3 = math.sqrt(float(np.dot(e3, e3))) ** 2
                if n5 == 0.0 and n3 == 0.0:
                    error = 0.0
                else:
                    error = h_abs * n5 / math.sqrt((n5 + 0.01 * n3) * n)
                if error < 1.0:
                    factor = _MAX_FACTOR if error == 0.0 else min(
                        _MAX_FACTOR, _SAFETY * error**_ERROR_EXPONENT)
                    if rejected:
                        factor = min(1.0, factor)
                    h_abs *= factor
                    break
                h_abs *= max(_MIN_FACTOR, _SAFETY * error**_ERROR_EXPONENT)
                rejected = True
            # ------------------------------------------------ dense output, events, samples
            have_dense = False

            def dense(times, t_old=t, y_old=y, h=h):
                x = ((np.asarray(times, dtype=float) - t_old) / h)[:, None]
                out = np.zeros((len(x), n))
                for i, row in enumerate(F[::-1]):
                    out += row
                    out *= x if i % 2 == 0 else 1.0 - x
                return out + y_old

            def make_dense(t_old=t, y_old=y, h=h, y_new=y_new, f_new=f_new):
                for s, (a, c) in enumerate(zip(tab.extra_rows, tab.extra_C, strict=True),
                                           start=tab.n + 1):
                    K[s] = rhs(t_old + c * h, y_old + np.dot(K[:s].T, a) * h)
                delta = y_new - y_old
                F[0] = delta
                F[1] = h * K[0] - delta
                F[2] = 2.0 * delta - h * (f_new + K[0])
                F[3:] = h * np.dot(tab.D, K)

            t_stop = t_new
            if events:
                new_values = [float(ev(t_new, y_new)) for ev in events]
                active = [i for i, (g, g_new) in enumerate(zip(values, new_values, strict=True))
                          if (g <= 0.0 <= g_new) or (g >= 0.0 >= g_new)]
                if active:
                    make_dense()
                    have_dense = True
                    roots = [brentq(lambda tt, ev=events[i]: ev(tt, dense([tt])[0]), t, t_new,
                                    xtol=4 * EPS, rtol=4 * EPS) for i in active]
                    first = int(np.argmin(roots))
                    t_stop, event_index = roots[first], active[first]
                    status = "event"
                    message = f"event {event_index} at t = {t_stop:.6g} s"
                values = new_values
            k_new = int(np.searchsorted(t_out, t_stop, side="right"))
            if k_new > k_out:
                if not have_dense:
                    make_dense()
                ts.extend(t_out[k_out:k_new].tolist())
                ys.extend(dense(t_out[k_out:k_new]))
                k_out = k_new
            if status == "event":
                if not ts or t_stop > ts[-1]:
                    ts.append(t_stop)
                    ys.append(dense([t_stop])[0])
                break
            t, y = t_new, y_new
            K[0] = f_new
            if t >= t_end:
                break
    except NonFiniteState as exc:
        return Trajectory(t_out[:1], np.array(y0, dtype=float)[None, :], "failed", str(exc), 0)
    except _StepTooSmall:
        status, message = "failed", "Required step size is less than spacing between numbers."
    y_arr = np.array(ys).reshape(len(ts), n)
    return Trajectory(np.array(ts, dtype=float), y_arr, status, message, 0, event_index)


class _StepTooSmall(Exception):
    """The step size fell below the spacing of floating-point numbers at ``t``."""


EPS = np.finfo(float).eps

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
