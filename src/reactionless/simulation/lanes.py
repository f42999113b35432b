"""Many independent ODEs of one size, integrated side by side, each with its own steps.

HDC evolves every primitive of a planning step from the same state over the same window:
``B`` independent systems of equal dimension ("lanes"). Integrated one by one, each pays
Python's overhead per right-hand side; stacked into one ODE with one step size, every
lane steps as the hardest one does (on ``satellite-7dof`` the hardest of 70 candidates
needs 2.6 times the median's evaluations). :func:`integrate_lanes` is DOP853 (Hairer's
8(5,3) pair and 7th-order dense output, the lean loop of
:func:`~reactionless.simulation.integrators.integrate`) run on all lanes at once with a
step size, an error norm, an accept/reject decision and a clock *per lane*: one call of
the right-hand side per stage evaluates every lane still running, each at its own time,
and a lane that reaches the end drops out. Each lane therefore takes the steps it would
take alone (the same initial step rule, error norm and step control), so its samples
equal a lone run's to round-off.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from reactionless.simulation.integrators import (
    _ERROR_EXPONENT,
    _MAX_FACTOR,
    _MIN_FACTOR,
    _SAFETY,
    IntegratorSettings,
    NonFiniteState,
    dop853_tables,
)

#: ``rhs(t, Y, lanes) -> Ydot``: times (L,) s, states (L, d) and lane numbers (L,) of the
#: lanes to evaluate, derivatives (L, d).
LaneRhs = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


@dataclass
class LaneTrajectory:
    """Samples of every lane at shared output times.

    Attributes
    ----------
    t : ndarray (N,)
        Output times, s.
    y : ndarray (N, B, d)
        State of each lane at each output time.
    n_rhs : ndarray of int (B,)
        Right-hand side evaluations spent on each lane.
    n_calls : int
        Calls of the stacked right-hand side.
    stopped : ndarray of bool (B,)
        Lanes ended by the ``stop`` condition; their samples after the step where it fell
        to zero are NaN.
    """

    t: np.ndarray
    y: np.ndarray
    n_rhs: np.ndarray
    n_calls: int
    stopped: np.ndarray


class LaneStepTooSmall(FloatingPointError):
    """A lane's step size fell below the spacing of floating-point numbers at its time."""


def _rms_squared(x: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", x, x) / x.shape[1]


def initial_steps(rhs: LaneRhs, t0: float, Y0: np.ndarray, F0: np.ndarray, t_end: float,
                  settings: IntegratorSettings, order: int = 7) -> np.ndarray:
    """First step (B,) s of each lane: the rule of Hairer, Norsett and Wanner (II.4).

    The rule scipy's ``solve_ivp`` applies to one system, applied lane by lane (one extra
    stacked evaluation).
    """
    lanes = np.arange(len(Y0))
    interval = t_end - t0
    scale = settings.atol + np.abs(Y0) * settings.rtol
    d0 = np.sqrt(_rms_squared(Y0 / scale))
    d1 = np.sqrt(_rms_squared(F0 / scale))
    small = (d0 < 1e-5) | (d1 < 1e-5)
    h0 = np.where(small, 1e-6, 0.01 * d0 / np.where(small, 1.0, d1))
    h0 = np.minimum(h0, interval)
    F1 = rhs(t0 + h0, Y0 + h0[:, None] * F0, lanes)
    d2 = np.sqrt(_rms_squared((F1 - F0) / scale)) / h0
    flat = (d1 <= 1e-15) & (d2 <= 1e-15)
    h1 = np.where(flat, np.maximum(1e-6, h0 * 1e-3),
                  (0.01 / np.maximum(np.maximum(d1, d2), 1e-300)) ** (1.0 / (order + 1)))
    return np.minimum(np.minimum(100.0 * h0, h1), min(interval, settings.max_step))


def integrate_lanes(rhs: LaneRhs, Y0: np.ndarray, t_out: np.ndarray,
                    settings: IntegratorSettings, *, stop: LaneRhs | None = None
                    ) -> LaneTrajectory:
    """Integrate ``B`` independent systems ``y_b' = f_b(t, y_b)`` and sample at ``t_out``.

    Parameters
    ----------
    rhs : callable
        ``rhs(t, Y, lanes) -> Ydot`` for the lanes ``lanes`` (L,) at their own times
        ``t`` (L,) s and states ``Y`` (L, d).
    Y0 : ndarray (B, d)
        Initial states, all at ``t_out[0]``.
    t_out : ndarray (N,)
        Increasing output times, s; the first is the start time.
    settings : IntegratorSettings
        ``rtol``, ``atol`` and ``max_step`` of every lane (DOP853).
    stop : callable, optional
        ``stop(t, Y, lanes) -> (L,)``: a lane whose value is zero or negative at the end
        of an accepted step stops there (no root is sought: the caller re-runs such a lane
        with an event if it needs the exact point).

    Returns
    -------
    LaneTrajectory

    Raises
    ------
    NonFiniteState
        The right-hand side produced NaN or inf (raised by ``rhs``).
    LaneStepTooSmall
        A lane's step fell below the spacing of floating-point numbers.
    """
    tab = dop853_tables()
    rtol, atol, max_step = settings.rtol, settings.atol, settings.max_step
    t_out = np.asarray(t_out, dtype=float)
    Y = np.array(Y0, dtype=float)
    B, d = Y.shape
    t0, t_end = float(t_out[0]), float(t_out[-1])
    out = np.full((len(t_out), B, d), np.nan)
    out[0] = Y
    stopped = np.zeros(B, dtype=bool)
    if len(t_out) == 1 or t_end <= t0:
        return LaneTrajectory(t_out, out, np.zeros(B, dtype=int), 0, stopped)
    all_lanes = np.arange(B)
    F = rhs(np.full(B, t0), Y, all_lanes)
    h = initial_steps(rhs, t0, Y, F, t_end, settings)
    n_rhs = np.full(B, 2, dtype=int)
    n_calls = 2
    t = np.full(B, t0)
    k_out = np.ones(B, dtype=int)  # next output sample of each lane
    rejected = np.zeros(B, dtype=bool)
    active = np.ones(B, dtype=bool)
    n_stages = tab.n
    while True:
        A = all_lanes if active.all() else np.nonzero(active)[0]
        if len(A) == 0:
            break
        tA, yA, hA = t[A], Y[A], h[A]
        # A new step clamps its size to [min_step, max_step]; a retried one must not fall
        # below min_step (as the one-system loop).
        min_step = 10.0 * np.abs(np.nextafter(tA, np.inf) - tA)
        fresh = ~rejected[A]
        hA = np.where(fresh & (hA > max_step), max_step, hA)
        hA = np.where(fresh & (hA <= max_step), np.maximum(hA, min_step), hA)
        if np.any(hA < min_step):
            raise LaneStepTooSmall("a lane's step size fell below the spacing of numbers")
        t_new = np.minimum(tA + hA, t_end)
        hA = t_new - tA
        L = len(A)
        KA = np.empty((16, L, d))
        flat = KA.reshape(16, L * d)  # a view: the stage sums are one dot product each
        KA[0] = F[A]
        hcol = hA[:, None]
        for s, (a, c) in enumerate(zip(tab.rows, tab.C[1:], strict=True), start=1):
            stage = np.dot(a, flat[:s]).reshape(L, d)
            stage *= hcol
            stage += yA
            KA[s] = rhs(tA + c * hA, stage, A)
        y_new = yA + hcol * np.dot(tab.B, flat[:n_stages]).reshape(L, d)
        KA[n_stages] = f_new = rhs(t_new, y_new, A)
        n_calls += n_stages
        n_rhs[A] += n_stages
        scale = atol + np.maximum(np.abs(yA), np.abs(y_new)) * rtol
        e5 = np.dot(tab.E5, flat[: n_stages + 1]).reshape(L, d) / scale
        e3 = np.dot(tab.E3, flat[: n_stages + 1]).reshape(L, d) / scale
        g5 = np.einsum("ij,ij->i", e5, e5)
        g3 = np.einsum("ij,ij->i", e3, e3)
        denom = np.sqrt((g5 + 0.01 * g3) * d)
        error = hA * np.divide(g5, denom, out=np.zeros(L), where=denom > 0)
        ok = error < 1.0
        with np.errstate(divide="ignore"):
            grow = np.where(error == 0.0, _MAX_FACTOR,
                            np.minimum(_MAX_FACTOR, _SAFETY * error**_ERROR_EXPONENT))
            shrink = np.maximum(_MIN_FACTOR, _SAFETY * error**_ERROR_EXPONENT)
        grow = np.where(rejected[A], np.minimum(1.0, grow), grow)
        h[A] = hA * np.where(ok, grow, shrink)
        rejected[A] = ~ok
        if not ok.any():
            continue
        # ------------------------------------------------ accepted lanes: samples
        acc = np.nonzero(ok)[0]
        lanes = A[acc]
        k_new = np.searchsorted(t_out, t_new[acc], side="right")
        need = k_new > k_out[lanes]
        if need.any():
            sel = acc[need]
            _samples(rhs, tab, KA, sel, A[sel], tA[sel], yA[sel], hA[sel], y_new[sel],
                     f_new[sel], k_out[A[sel]], k_new[need], t_out, out)
            n_calls += 3
            n_rhs[A[sel]] += 3
            k_out[A[sel]] = k_new[need]
        Y[lanes] = y_new[acc]
        F[lanes] = f_new[acc]
        t[lanes] = t_new[acc]
        active[lanes[t_new[acc] >= t_end]] = False
        if stop is not None:
            ended = lanes[np.asarray(stop(t_new[acc], y_new[acc], lanes)) <= 0.0]
            stopped[ended] = True
            active[ended] = False
    return LaneTrajectory(t_out, out, n_rhs, n_calls, stopped)


def _samples(rhs, tab, KA, sel, lanes, t_old, y_old, h, y_new, f_new, k_from, k_to, t_out,
             out):
    """Dense output of the accepted steps ``sel`` (rows of ``KA``) at their new samples."""
    Ks = KA[:, sel].copy()  # C-contiguous (fancy indexing may give another layout)
    S, d = y_old.shape
    flat = Ks.reshape(16, S * d)
    hcol = h[:, None]
    for s, (a, c) in enumerate(zip(tab.extra_rows, tab.extra_C, strict=True),
                               start=tab.n + 1):
        Ks[s] = rhs(t_old + c * h, y_old + np.dot(a, flat[:s]).reshape(S, d) * hcol, lanes)
    delta = y_new - y_old
    Fc = np.empty((tab.interpolator_power, S, d))
    Fc[0] = delta
    Fc[1] = hcol * Ks[0] - delta
    Fc[2] = 2.0 * delta - hcol * (f_new + Ks[0])
    Fc[3:] = hcol[None] * np.dot(tab.D, flat).reshape(-1, S, d)
    rows, samples = _sample_rows(k_from, k_to)
    x = ((t_out[samples] - t_old[rows]) / h[rows])[:, None]
    value = np.zeros((len(rows), d))
    for i, coefficient in enumerate(Fc[::-1]):
        value += coefficient[rows]
        value *= x if i % 2 == 0 else 1.0 - x
    out[samples, lanes[rows]] = value + y_old[rows]


def _sample_rows(k_from: np.ndarray, k_to: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(step row, sample index) of every new sample: samples ``k_from[i]:k_to[i]``."""
    rows = np.repeat(np.arange(len(k_from)), k_to - k_from)
    samples = np.concatenate([np.arange(a, b) for a, b in zip(k_from, k_to, strict=True)])
    return rows, samples


def integrate_lanes_stiff(rhs: LaneRhs, Y0: np.ndarray, t_out: np.ndarray,
                          settings: IntegratorSettings) -> LaneTrajectory:
    """:func:`integrate_lanes` for stiff lanes: scipy's BDF on all lanes at once.

    The lanes share BDF's steps (variable order 1-5, implicit: its steps follow the
    accuracy asked for, not the fastest decay rate of the system); its Newton iterations
    use a block-diagonal Jacobian by forward differences (the lanes are independent: one
    stacked evaluation per state component of a lane, ``d + 1`` in all). For
    closed loops whose fastest mode is far faster than the motion (a PD loop on a light
    wrist, 300-800 1/s on ``satellite-7dof``) this takes a few hundred stacked evaluations
    where DOP853 takes thousands, its steps held by stability.

    Raises
    ------
    NonFiniteState
        The right-hand side produced NaN or inf, or BDF failed.
    """
    import scipy.sparse as sparse
    from scipy.integrate import solve_ivp

    Y0 = np.array(Y0, dtype=float)
    B, d = Y0.shape
    t_out = np.asarray(t_out, dtype=float)
    if len(t_out) == 1 or t_out[-1] <= t_out[0]:
        return LaneTrajectory(t_out, Y0[None].copy(), np.zeros(B, dtype=int), 0,
                              np.zeros(B, dtype=bool))
    lanes = np.arange(B)
    calls = [0]

    def fun(t, y):
        calls[0] += 1
        return rhs(np.full(B, t), y.reshape(B, d), lanes).reshape(-1)

    # The Jacobian is block diagonal (the lanes are independent): forward differences
    # perturb component j of every lane at once, d stacked evaluations per Jacobian.
    indices = (np.arange(B)[:, None, None] * d + np.arange(d)[None, None, :]).repeat(d, 1)
    indptr = np.arange(0, B * d * d + 1, d)
    step = np.sqrt(np.finfo(float).eps)

    def jac(t, y):
        Y = y.reshape(B, d)
        times = np.full(B, t)
        F0 = rhs(times, Y, lanes)
        blocks = np.empty((B, d, d))  # blocks[b, j] = d f_b / d y_bj
        for j in range(d):
            h = step * np.maximum(1.0, np.abs(Y[:, j]))
            Yp = Y.copy()
            Yp[:, j] += h
            h = Yp[:, j] - Y[:, j]  # the step actually taken
            blocks[:, j] = (rhs(times, Yp, lanes) - F0) / h[:, None]
        calls[0] += d + 1
        return sparse.csc_matrix((blocks.reshape(-1), indices.reshape(-1), indptr),
                                 shape=(B * d, B * d))

    sol = solve_ivp(fun, (t_out[0], t_out[-1]), Y0.reshape(-1), method="BDF", t_eval=t_out,
                    rtol=settings.rtol, atol=settings.atol, max_step=settings.max_step,
                    jac=jac)
    if sol.status != 0 or len(sol.t) != len(t_out):
        raise NonFiniteState(f"BDF failed: {sol.message}")
    Y = sol.y.T.reshape(len(t_out), B, d)
    return LaneTrajectory(t_out, Y, np.full(B, calls[0]), calls[0], np.zeros(B, dtype=bool))


__all__ = ["LaneRhs", "LaneStepTooSmall", "LaneTrajectory", "NonFiniteState",
           "initial_steps", "integrate_lanes", "integrate_lanes_stiff"]
