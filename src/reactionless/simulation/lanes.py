"""Many independent ODEs of one size, integrated side by side, each with its own steps.

HDC evolves every primitive of a planning step from the same state over the same window:
``B`` independent systems of equal dimension ("lanes"). Integrated one by one, each pays
Python's overhead per right-hand side; stacked into one ODE with one step size, every
lane steps as the hardest one does. :func:`integrate_lanes` is DOP853
(:mod:`~reactionless.simulation.dop853`) with a step size, an error norm, an accept/reject
decision and a clock *per lane*: one call of the right-hand side per stage evaluates every
lane still running, each at its own time, and a lane that reaches the end drops out. Each
lane takes the steps it would take alone, so its samples equal a lone run's to round-off.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from reactionless.simulation import dop853
from reactionless.simulation.integrators import IntegratorSettings, NonFiniteState, Trajectory

#: ``rhs(t, Y, lanes) -> Ydot``: times (L,) s, states (L, d) and lane numbers (L,) of the
#: lanes to evaluate, derivatives (L, d).
LaneRhs = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


class LaneStepTooSmall(FloatingPointError):
    """A lane's step size fell below the spacing of floating-point numbers at its time."""


def _lanes_trajectory(t_out, Y, lane_rhs, n_calls, stopped) -> Trajectory:
    return Trajectory(t_out, Y, "completed", "reached the final time", lane_rhs, n_calls,
                      None, stopped)


def integrate_lanes(rhs: LaneRhs, Y0: np.ndarray, t_out: np.ndarray,
                    settings: IntegratorSettings, *, stop: LaneRhs | None = None,
                    breakpoints=()) -> Trajectory:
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
    breakpoints : sequence of float
        Times (s) where the right-hand side is not smooth: every lane restarts there, as
        in :func:`~reactionless.simulation.integrators.integrate` (with the step it would
        have taken next).

    Returns
    -------
    Trajectory
        ``Y`` (N, B, d), ``lane_rhs`` (B,), ``n_calls`` (stacked calls) and ``stopped``
        (B,); the samples of a stopped lane after its last step are NaN.

    Raises
    ------
    NonFiniteState
        The right-hand side produced NaN or inf (raised by ``rhs``).
    LaneStepTooSmall
        A lane's step fell below the spacing of floating-point numbers.
    """
    t_out = np.asarray(t_out, dtype=float)
    cuts = sorted(b for b in breakpoints if t_out[0] < b < t_out[-1])
    if not cuts:
        return _lanes_piece(rhs, Y0, t_out, settings, stop)[0]
    Y = np.array(Y0, dtype=float)
    B, d = Y.shape
    out = np.full((len(t_out), B, d), np.nan)
    out[0] = Y
    lane_rhs, n_calls = np.zeros(B, dtype=int), 0
    stopped, h = np.zeros(B, dtype=bool), None
    edges = [float(t_out[0]), *cuts, float(t_out[-1])]
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        live = np.nonzero(~stopped)[0]
        if len(live) == 0:
            break
        inner = t_out[np.searchsorted(t_out, a, "right"):np.searchsorted(t_out, b, "left")]
        times = np.concatenate([[a], inner, [b]])

        def sub(fun, live=live):
            return None if fun is None else (lambda t, Yl, lanes: fun(t, Yl, live[lanes]))

        piece, h_next = _lanes_piece(sub(rhs), Y[live], times, settings, sub(stop),
                                     None if h is None else h[live])
        rows = np.searchsorted(t_out, times)
        keep = (rows < len(t_out)) & (t_out[np.minimum(rows, len(t_out) - 1)] == times)
        keep[0] = False
        out[np.ix_(rows[keep], live)] = piece.Y[keep]
        Y[live] = piece.Y[-1]
        stopped[live[piece.stopped]] = True
        lane_rhs[live] += piece.lane_rhs
        n_calls += piece.n_calls
        h = np.zeros(B) if h is None else h
        h[live] = h_next
    return _lanes_trajectory(t_out, out, lane_rhs, n_calls, stopped)


def _lanes_piece(rhs: LaneRhs, Y0: np.ndarray, t_out: np.ndarray,
                 settings: IntegratorSettings, stop: LaneRhs | None,
                 h_start: np.ndarray | None = None) -> tuple[Trajectory, np.ndarray]:
    """:func:`integrate_lanes` without breakpoints; also each lane's next step (B,) s.

    ``h_start`` (B,) s, if given, sizes the first steps instead of the initial-step
    estimate: each lane's interval in equal steps no longer than its entry.
    """
    rtol, atol, max_step = settings.rtol, settings.atol, settings.max_step
    Y = np.array(Y0, dtype=float)
    B, d = Y.shape
    t0, t_end = float(t_out[0]), float(t_out[-1])
    out = np.full((len(t_out), B, d), np.nan)
    out[0] = Y
    stopped = np.zeros(B, dtype=bool)
    if len(t_out) == 1 or t_end <= t0:
        return (_lanes_trajectory(t_out, out, np.zeros(B, dtype=int), 0, stopped),
                np.zeros(B) if h_start is None else h_start)
    all_lanes = np.arange(B)
    F = rhs(np.full(B, t0), Y, all_lanes)
    if h_start is None:
        h = dop853.initial_step(lambda t, y: rhs(t, y, all_lanes), np.full(B, t0), Y, F, t_end,
                                rtol=rtol, atol=atol, max_step=max_step)
        n_rhs = np.full(B, 2, dtype=int)
        n_calls = 2
    else:
        span = t_end - t0
        h = span / np.ceil(span / np.minimum(h_start, max_step) - 1e-9)
        n_rhs = np.ones(B, dtype=int)
        n_calls = 1
    h_next = h.copy()
    t = np.full(B, t0)
    k_out = np.ones(B, dtype=int)  # next output sample of each lane
    rejected = np.zeros(B, dtype=bool)
    active = np.ones(B, dtype=bool)
    n_stages = dop853.N_STAGES
    while True:
        A = all_lanes if active.all() else np.nonzero(active)[0]
        if len(A) == 0:
            break
        tA, yA, hA = t[A], Y[A], h[A]
        # A new step is clamped (a retried one must not fall below min_step).
        min_step = dop853.smallest_step(tA)
        hA = np.where(rejected[A], hA, dop853.clamp_step(hA, min_step, max_step))
        if np.any(hA < min_step):
            raise LaneStepTooSmall("a lane's step size fell below the spacing of numbers")
        t_new = np.minimum(tA + hA, t_end)
        hA = t_new - tA
        KA = np.empty((dop853.N_STAGES_EXTENDED, len(A), d))
        KA[0] = F[A]
        y_new, f_new = dop853.step(lambda tt, yy, A=A: rhs(tt, yy, A), tA, yA, hA, t_new, KA)
        n_calls += n_stages
        n_rhs[A] += n_stages
        error = dop853.error_norm(KA, yA, y_new, hA, rtol=rtol, atol=atol)
        h_tried = h[A]
        h[A], ok = dop853.step_control(hA, error, rejected[A])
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
            _samples(rhs, KA, sel, A[sel], tA[sel], yA[sel], hA[sel], y_new[sel], f_new[sel],
                     k_out[A[sel]], k_new[need], t_out, out)
            n_calls += 3
            n_rhs[A[sel]] += 3
            k_out[A[sel]] = k_new[need]
        Y[lanes] = y_new[acc]
        F[lanes] = f_new[acc]
        t[lanes] = t_new[acc]
        done = t_new[acc] >= t_end
        h_next[lanes] = np.where(done, np.maximum(h[lanes], h_tried[acc]), h[lanes])
        active[lanes[done]] = False
        if stop is not None:
            ended = lanes[np.asarray(stop(t_new[acc], y_new[acc], lanes)) <= 0.0]
            stopped[ended] = True
            active[ended] = False
    return _lanes_trajectory(t_out, out, n_rhs, n_calls, stopped), h_next


def _samples(rhs, KA, sel, lanes, t_old, y_old, h, y_new, f_new, k_from, k_to, t_out, out):
    """Dense output of the accepted steps ``sel`` (rows of ``KA``) at their new samples."""
    Ks = KA[:, sel].copy()  # C-contiguous (fancy indexing may give another layout)
    F = dop853.dense_output(lambda tt, yy: rhs(tt, yy, lanes), t_old, y_old, h, y_new, f_new,
                            Ks)
    # (step row, sample index) of every new sample: samples k_from[i]:k_to[i] of row i.
    rows = np.repeat(np.arange(len(k_from)), k_to - k_from)
    samples = np.concatenate([np.arange(a, b) for a, b in zip(k_from, k_to, strict=True)])
    x = (t_out[samples] - t_old[rows]) / h[rows]
    out[samples, lanes[rows]] = dop853.interpolate(F[:, rows], y_old[rows], x)


def integrate_lanes_stiff(rhs: LaneRhs, Y0: np.ndarray, t_out: np.ndarray,
                          settings: IntegratorSettings) -> Trajectory:
    """:func:`integrate_lanes` for stiff lanes: scipy's BDF on all lanes at once.

    The lanes share BDF's steps (variable order 1-5, implicit: its steps follow the
    accuracy asked for, not the fastest decay rate of the system); its Newton iterations
    use a block-diagonal Jacobian by forward differences (``d + 1`` stacked evaluations).
    For closed loops whose fastest mode is far faster than the motion (a PD loop on a light
    wrist) this takes a few hundred stacked evaluations where DOP853 takes thousands.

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
        return _lanes_trajectory(t_out, Y0[None].copy(), np.zeros(B, dtype=int), 0,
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
    return _lanes_trajectory(t_out, Y, np.full(B, calls[0]), calls[0], np.zeros(B, dtype=bool))


__all__ = ["LaneRhs", "LaneStepTooSmall", "NonFiniteState", "Trajectory", "integrate_lanes",
           "integrate_lanes_stiff"]
