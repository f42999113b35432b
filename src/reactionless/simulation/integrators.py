"""Time integration of one system: DOP853, scipy's RK45 and a fixed-step RK4.

Each takes a first-order system ``y' = f(t, y)`` on a flat vector and returns samples at
requested output times, stopping early at a terminal event (a scalar function of
``(t, y)`` that crosses zero). DOP853 is the package's own
(:mod:`~reactionless.simulation.dop853`), RK45 is ``scipy.integrate.solve_ivp``'s.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from reactionless.math import cubic_hermite
from reactionless.simulation import dop853

#: Integrator names accepted everywhere (scenario files, API). "rk4" is fixed-step;
#: the others are adaptive Runge-Kutta methods with error control (DOP853 of
#: :mod:`~reactionless.simulation.dop853`, scipy's RK45).
INTEGRATORS = ("dop853", "rk45", "rk4")
DEFAULT_INTEGRATOR = "dop853"
#: Share of a run's span between two progress reports of :func:`integrate`, at least.
PROGRESS_STEP = 0.005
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
    max_steps : int or None
        Accepted steps at most (``dop853`` only; None: no bound). Past it the run ends
        ``failed``, its samples so far kept: a bound on the work for a right-hand side
        that may demand ever smaller steps.
    """

    method: str = DEFAULT_INTEGRATOR
    rtol: float = DEFAULT_RTOL
    atol: float = DEFAULT_ATOL
    step: float = DEFAULT_RK4_STEP
    max_step: float = np.inf
    max_steps: int | None = None

    def __post_init__(self):
        if self.method not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}, not '{self.method}'")
        for name in ("rtol", "atol", "step", "max_step"):
            if not getattr(self, name) > 0:
                raise ValueError(f"integrator {name} must be positive")
        if self.max_steps is not None and not self.max_steps > 0:
            raise ValueError("integrator max_steps must be positive")

    def describe(self) -> dict:
        """The settings as a JSON-ready dict (only the ones the method uses)."""
        if self.method == "rk4":
            return {"method": "rk4", "step_s": self.step}
        out = {"method": self.method, "rtol": self.rtol, "atol": self.atol}
        if np.isfinite(self.max_step):
            out["max_step_s"] = self.max_step
        if self.max_steps is not None and self.method == "dop853":
            out["max_steps"] = self.max_steps
        return out


@dataclass
class Trajectory:
    """Integration output: samples of ``B`` independent systems ("lanes") at shared times.

    A lone run (:func:`integrate`) is one lane; :attr:`y` and :attr:`n_rhs` are its
    single-lane views. Side by side (:func:`~reactionless.simulation.lanes.integrate_lanes`)
    every lane has its own steps, cost and stop.

    Attributes
    ----------
    t : ndarray (N,)
        Output times, s.
    Y : ndarray (N, B, d)
        State of each lane at each output time; NaN after a lane stopped.
    status : str
        ``"completed"``, ``"event"`` (with :attr:`event_index`) or ``"failed"``.
    message : str
        How the run ended, in words.
    lane_rhs : ndarray of int (B,)
        Right-hand side evaluations spent on each lane.
    n_calls : int
        Calls of the right-hand side (one call evaluates every lane still running).
    event_index : int or None
        The terminal event that ended a lone run.
    stopped : ndarray of bool (B,)
        Lanes ended by a side-by-side run's ``stop`` condition.
    """

    t: np.ndarray
    Y: np.ndarray
    status: str
    message: str
    lane_rhs: np.ndarray
    n_calls: int
    event_index: int | None = None
    stopped: np.ndarray | None = None

    def __post_init__(self):
        if self.stopped is None:
            self.stopped = np.zeros(self.Y.shape[1], dtype=bool)

    @classmethod
    def single(cls, t: np.ndarray, y: np.ndarray, status: str, message: str, n_rhs: int = 0,
               event_index: int | None = None) -> Trajectory:
        """A lone run's trajectory from its times ``t`` (N,) s and states ``y`` (N, d)."""
        y = np.asarray(y, dtype=float)
        return cls(np.asarray(t, dtype=float), y[:, None, :], status, message,
                   np.array([n_rhs]), n_rhs, event_index)

    @property
    def lanes(self) -> int:
        """Number of lanes ``B``."""
        return self.Y.shape[1]

    @property
    def y(self) -> np.ndarray:
        """States (N, d) of a one-lane run."""
        if self.lanes != 1:
            raise ValueError(f"a run of {self.lanes} lanes has no single state array: read Y")
        return self.Y[:, 0]

    @property
    def n_rhs(self) -> int:
        """Right-hand side evaluations of a one-lane run."""
        if self.lanes != 1:
            raise ValueError(f"a run of {self.lanes} lanes: read lane_rhs")
        return int(self.lane_rhs[0])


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
    progress: Callable[[float], None] | None = None,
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
        stage changes, a spline's knot); integration restarts there instead of stepping
        across. DOP853 restarts with the step size the previous piece would have taken
        next (the right-hand side is smooth again after the breakpoint; a step too long is
        rejected and shrunk as any other), not with a fresh initial-step estimate, which
        starts orders of magnitude smaller and grows tenfold a step at most.
    progress : callable, optional
        ``progress(fraction)``, the share (0 to 1) of ``[t_out[0], t_out[-1]]``
        integrated so far: called at the breakpoints (each time the share has grown by
        :data:`PROGRESS_STEP` at least) and at the end.

    Returns
    -------
    Trajectory
        ``status`` is ``"completed"``, ``"event"`` (with ``event_index``) or ``"failed"``.
    """
    counter = [0]
    step_size = [None]  # DOP853: the step the last piece would have taken next, s
    steps = [0]  # DOP853: accepted steps over every piece (``settings.max_steps``)

    def counted(t, y):
        counter[0] += 1
        return rhs(t, y)

    def piece(y_start, times):
        if settings.method == "rk4":
            return _rk4(counted, y_start, times, settings.step, events, project)
        if settings.method == "dop853":
            t, y, status, message, event_index, step_size[0] = _dop853(
                counted, y_start, times, settings, events, h_start=step_size[0], steps=steps)
            if not len(t):  # no step taken: the step bound spent by the pieces before
                t, y = times[:1], np.array(y_start, dtype=float)[None, :]
        else:
            t, y, status, message, event_index = _scipy(counted, y_start, times, settings,
                                                        events)
        if project is not None:
            y = np.array([project(row) for row in y]).reshape(y.shape)
        return t, y, status, message, event_index

    cuts = sorted(b for b in breakpoints if t_out[0] < b < t_out[-1])
    if not cuts:
        t, y, status, message, event_index = piece(y0, t_out)
        if progress is not None:
            progress(1.0)
        return Trajectory.single(t, y, status, message, counter[0], event_index)
    ts, ys, y_start = [], [], y0
    edges = [t_out[0], *cuts, t_out[-1]]
    span, reported = float(t_out[-1] - t_out[0]), 0.0
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        if progress is not None and (a - t_out[0]) / span >= reported + PROGRESS_STEP:
            reported = float(a - t_out[0]) / span
            progress(reported)
        # the output times in [a, b]: a slice of the sorted t_out (a piece's own length of
        # work, not t_out's: a long run has thousands of pieces)
        here = t_out[np.searchsorted(t_out, a, "left"):np.searchsorted(t_out, b, "right")]
        inner = t_out[np.searchsorted(t_out, a, "right"):np.searchsorted(t_out, b, "left")]
        times = np.concatenate([[a], inner, [b]])
        t, y, status, message, event_index = piece(y_start, times)
        keep = np.isin(t, here) | (status == "event") & (t == t[-1])
        keep[0] = not ts
        ts.append(t[keep])
        ys.append(y[keep])
        if status != "completed":
            break
        y_start = y[-1]
    if progress is not None:
        progress(1.0)
    return Trajectory.single(np.concatenate(ts), np.concatenate(ys), status, message,
                             counter[0], event_index)


def _scipy(rhs, y0, t_out, settings, events):
    """``solve_ivp`` (RK45): ``(t, y, status, message, event_index)``."""
    wrapped = [functools.partial(ev) for ev in events]  # solve_ivp reads ``terminal``
    for f in wrapped:
        f.terminal = True
    try:
        sol = solve_ivp(rhs, (t_out[0], t_out[-1]), y0, method="RK45", t_eval=t_out,
                        rtol=settings.rtol, atol=settings.atol, max_step=settings.max_step,
                        events=wrapped or None)
    except NonFiniteState as exc:
        return t_out[:1], y0[None, :], "failed", str(exc), None
    t, y = sol.t, sol.y.T
    if sol.status == 1:
        k = next(i for i, te in enumerate(sol.t_events) if len(te))
        te, ye = sol.t_events[k][0], sol.y_events[k][0]
        if len(t) == 0 or te > t[-1]:
            t = np.append(t, te)
            y = np.vstack([y, ye]) if len(y) else ye[None, :]
        return t, y, "event", f"event {k} at t = {te:.6g} s", k
    if sol.status < 0:
        return t, y, "failed", sol.message, None
    return t, y, "completed", "reached the final time", None


def _dop853(rhs, y0, t_out, settings, events, h_start=None, steps=None):
    """DOP853 on one system, from the steps of :mod:`~reactionless.simulation.dop853`.

    The method of ``scipy.integrate.solve_ivp(method="DOP853")`` (the same tables,
    initial step, error norm and step control: the same steps, samples equal to round-off,
    ``tests/test_dop853.py``) in one loop without scipy's per-call wrappers. Output at
    ``t_out`` and event roots from the dense output; terminal events as ``solve_ivp``'s.
    A loop of its own rather than one lane of
    :func:`~reactionless.simulation.lanes.integrate_lanes` (benchmarks/PROFILES.md).

    ``h_start`` (s), if given, sizes the first step instead of
    :func:`~reactionless.simulation.dop853.initial_step`'s estimate (a restart at a
    breakpoint, :func:`integrate`): the interval divided into equal steps no longer than
    ``h_start``, so that the piece does not end with a short step.

    Returns
    -------
    tuple
        ``(t, y, status, message, event_index, h_next)``: times (N,) s, states (N, d), and
        the step (s) the integration would have taken next (None if it took none): the
        last step's proposal, or the step it was cut from to end at ``t_out[-1]``, if
        longer.
    """
    rtol, atol, max_step = settings.rtol, settings.atol, settings.max_step
    t, t_end = float(t_out[0]), float(t_out[-1])
    y = np.array(y0, dtype=float)
    n = len(y)
    if len(t_out) == 1 or t_end <= t:
        return t_out[:1], y[None, :], "completed", "reached the final time", None, h_start
    K = np.empty((dop853.N_STAGES_EXTENDED, n))
    try:
        K[0] = rhs(t, y)
        if h_start is None:
            h_abs = float(dop853.initial_step(rhs, t, y, K[0], t_end, rtol=rtol, atol=atol,
                                              max_step=max_step))
        else:  # a restart: the piece in equal steps no longer than h_start (no short last step)
            pieces = math.ceil((t_end - t) / min(float(h_start), max_step) - 1e-9)
            h_abs = (t_end - t) / max(pieces, 1)
    except NonFiniteState as exc:
        return t_out[:1], y[None, :], "failed", str(exc), None, None
    h_next = None
    ts, ys = [], []
    k_out = 0
    values = [float(ev(t, y)) for ev in events]
    status, message, event_index = "completed", "reached the final time", None
    steps = [0] if steps is None else steps  # accepted steps, shared by a run's pieces
    try:
        while True:
            if settings.max_steps is not None and steps[0] >= settings.max_steps:
                status, message = "failed", f"more than {settings.max_steps} steps"
                break
            steps[0] += 1
            h_tried = h_abs
            t_new, h, y_new, f_new, h_abs = _accepted_step(rhs, t, y, h_abs, t_end, K,
                                                           settings)
            h_next = max(h_abs, h_tried) if t_new >= t_end else h_abs
            # ------------------------------------------------ dense output, events, samples
            F = None
            t_stop = t_new
            if events:
                new_values = [float(ev(t_new, y_new)) for ev in events]
                active = [i for i, (g, g_new) in enumerate(zip(values, new_values, strict=True))
                          if (g <= 0.0 <= g_new) or (g >= 0.0 >= g_new)]
                if active:
                    F = dop853.dense_output(rhs, t, y, h, y_new, f_new, K)
                    roots = [dop853.event_root(events[i], t, t_new, F, y, h) for i in active]
                    first = int(np.argmin(roots))
                    t_stop, event_index = roots[first], active[first]
                    status = "event"
                    message = f"event {event_index} at t = {t_stop:.6g} s"
                values = new_values
            k_new = int(np.searchsorted(t_out, t_stop, side="right"))
            if k_new > k_out:
                if F is None:
                    F = dop853.dense_output(rhs, t, y, h, y_new, f_new, K)
                ts.extend(t_out[k_out:k_new].tolist())
                ys.extend(dop853.interpolate(F, y, (t_out[k_out:k_new] - t) / h))
                k_out = k_new
            if status == "event":
                if not ts or t_stop > ts[-1]:
                    ts.append(t_stop)
                    ys.append(dop853.interpolate(F, y, (t_stop - t) / h))
                break
            t, y = t_new, y_new
            K[0] = f_new
            if t >= t_end:
                break
    except NonFiniteState as exc:
        return t_out[:1], np.array(y0, dtype=float)[None, :], "failed", str(exc), None, None
    except _StepTooSmall:
        status, message = "failed", "Required step size is less than spacing between numbers."
    return (np.array(ts, dtype=float), np.array(ys).reshape(len(ts), n), status, message,
            event_index, h_next)


def _accepted_step(rhs, t, y, h_abs, t_end, K, settings):
    """One accepted DOP853 step from ``(t, y)``, retried with smaller steps until accepted.

    ``K`` (stages, d) holds ``rhs(t, y)`` in its first row and the stages on return.
    Returns ``(t_new, h, y_new, f_new, h_next)``.

    Raises
    ------
    _StepTooSmall
        The step fell below the spacing of floating-point numbers at ``t``.
    """
    min_step = float(dop853.smallest_step(t))
    h_abs = float(dop853.clamp_step(h_abs, min_step, settings.max_step))
    rejected = False
    while True:
        if h_abs < min_step:
            raise _StepTooSmall
        t_new = min(t + h_abs, t_end)
        h = t_new - t
        y_new, f_new = dop853.step(rhs, t, y, h, t_new, K)
        error = dop853.error_norm(K, y, y_new, h, rtol=settings.rtol, atol=settings.atol)
        h_next, accepted = dop853.step_control(h, error, rejected)
        h_abs = float(h_next)
        if accepted:
            return t_new, h, y_new, f_new, h_abs
        rejected = True


class _StepTooSmall(Exception):
    """The step size fell below the spacing of floating-point numbers at ``t``."""


def _rk4(rhs, y0, t_out, h, events, project):
    """Fixed-step RK4: ``(t, y, status, message, event_index)``."""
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
            return np.array(ts), np.array(ys), "failed", str(exc), None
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
                return np.array(ts), np.array(ys), "event", f"event {i} at t = {te:.6g} s", i
            values[i] = v
        t, y = t_new, y_new
    return np.array(ts), np.array(ys), "completed", "reached the final time", None
