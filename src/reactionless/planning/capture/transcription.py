"""The reactionless path problem on equal steps of ``s``: :class:`Transcription`.

Unknowns are the joint angles at the knots; each step satisfies eq. (3) at its midpoint and
the last knot puts the end-effector on the target. Besides the solver (Levenberg-Marquardt
on a sparse Jacobian, eq. (3)'s rows from Pinocchio's centroidal derivatives): the goal
configurations a search starts towards (:func:`goal_configuration`, :func:`gait_goal`), its
seeded starts (:func:`initial_paths`) and the test for a solved path that no continuous path
is near (:func:`jump`).
Joint angles in rad, end-effector positions in m (inertial frame, zero momentum: base
attitude and system CoM held).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.interpolate import make_interp_spline
from scipy.linalg import LinAlgError, cho_solve_banded, cholesky_banded
from scipy.optimize import least_squares
from scipy.sparse.linalg import factorized

from reactionless.planning.capture.params import DEFAULT_KNOTS
from reactionless.planning.gaits import CLEARANCE as GAIT_CLEARANCE
from reactionless.planning.kinematics import ZeroMomentumKinematics

DEFAULT_ITERATIONS = 150
STALL_ITERATIONS = 15
COUPLING_TOL = 1e-10  # rad, largest scaled residual of eq. (3) on a step of the path
SMOOTHING = 1e-2  # weight of the penalty on bends in the search's first stage
# Levenberg-Marquardt iterations at most for the rest of such a path (it starts from the
# rest as it was, a configuration or so off: a few iterations where it solves)
ANCHOR_ITERATIONS = 50
FD_STEP = 1e-6
#: rad, kept by the loop gaits' goal configurations inside the path's bounds: twice the
#: clearance every gait knot keeps (a goal on a bound makes every gait to it refused)
GAIT_GOAL_CLEARANCE = 2 * GAIT_CLEARANCE
# where the goal configuration's least squares from the start ends off the goal (a local
# minimum), it starts again from this many seeded draws within the limits
GOAL_DRAWS = 8
GOAL_DRAW_SEED = 0
CONTINUATION_REFINE_STEP = 0.2
# rad: a path with a longer step is refused (past MAX_KNOTS it cannot be refined, and the
# midpoint rule on such a step is no continuous path: on the Panda a 3.4 rad step, whose law
# then left the stops by 1.2-1.6 rad)
CONTINUATION_LONGEST_STEP = 2 * CONTINUATION_REFINE_STEP
# A solved path's step longer than this many times its median step (and than
# CONTINUATION_LONGEST_STEP) is a jump (:func:`jump`): the midpoint rule holds across it, but
# no continuous reactionless path is near. On a random 6-joint arm two starts "solved" so
# with a 6.1 rad step among steps of 0.15; refined from their splines to 192 and 768
# steps, the polish kept the jump (4.2, then 2.7 rad, against medians of 0.05 and 0.024)
# and the laws missed by 0.29-0.65 m throughout; a penalty on steps longer than 0.4 rad
# left the same start unsolved (coupling 5e-3 rad): the jump was the whole solution. On a
# redundant 7-joint arm a path with a 1.5 rad jump, refined to 768 steps, got there (its
# law follows the end-effector, whatever the joints do across the jump), so the rule holds
# on arms without self-motion (Transcription.self_motion)
JUMP_RATIO = 10.0


@dataclass
class Transcription:
    """The reactionless path problem transcribed on ``knots`` equal steps of ``s`` in [0, 1].

    Unknowns are the joint angles ``q_1 .. q_K`` at the knots (``q_0`` is the start); a
    limited joint is written ``q = c + r sin(z)`` so that every iterate stays within its
    limits less the margin. (``sin``, not ``tanh``: a knot driven onto a limit through
    ``tanh`` has ``z`` run off, ``dq/dz`` vanishing, and stays there; through ``sin`` it
    passes the limit's ``z`` and comes back, a finite step from anywhere. Paths that ride a
    limit for hundreds of knots, as the loops of a residual homotopy on a 6-joint arm do,
    then still solve: see :data:`HOMOTOPY_MAX_KNOTS` and benchmarks/PROFILES.md.)
    Residuals, all zero on a solution:

    * ``H~bm(q_{k-1/2}) (q_k - q_{k-1}) / |H~bm(q_0)|`` (K m,), rad: eq. (3) at each step's
      midpoint (the midpoint rule), scaled by the coupling at the start;
    * ``10 (p_E(q_K) - p_target) / reach`` (rows,): the end-effector on the target
      (zero momentum: CoM fixed, base attitude unchanged).

    Attributes
    ----------
    kin : ZeroMomentumKinematics
    y0 : ndarray (na + n,)
        Start reference vector ``[attitude, q]``.
    rows : ndarray of int
        End-effector rows constrained.
    lower, upper : ndarray (n,)
        Joint limits, rad, margin applied (+-inf where none).
    knots : int
        Steps ``K`` of the transcription.
    spent : callable or None
        ``spent(transcription) -> bool``: when true, :meth:`descend` stops iterating (the
        search's budget; passed on to :meth:`refined` transcriptions).
    offset : ndarray (K m,) or None
        Where set, the coupling residuals are asked to equal it instead of zero (the
        residual homotopy of :meth:`_Search.homotopy`; not passed on to :meth:`refined`).
    """

    kin: ZeroMomentumKinematics
    y0: np.ndarray
    rows: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    knots: int = DEFAULT_KNOTS
    evaluations: int = field(default=0, init=False)
    spent: object = field(default=None, repr=False, compare=False)
    offset: np.ndarray | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        na = self.kin.na
        self.q0 = np.asarray(self.y0[na:], dtype=float)
        # a start within the margin keeps its own value as the bound
        lo, hi = np.minimum(self.lower, self.q0), np.maximum(self.upper, self.q0)
        self.limited = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
        lo, hi = np.where(self.limited, lo, -1.0), np.where(self.limited, hi, 1.0)
        self.centre = np.where(self.limited, 0.5 * (lo + hi), 0.0)
        self.half = np.where(self.limited, 0.5 * (hi - lo), 1.0)
        self.m = self.coupling(self.q0[None]).shape[1]
        self.scale = 1.0 / max(np.linalg.norm(self.coupling(self.q0[None])[0]), 1e-300)
        self.reach = max(self.kin.model.reach(), 0.1)

    @property
    def n(self) -> int:
        """Joints."""
        return len(self.q0)

    @property
    def self_motion(self) -> bool:
        """Whether the reaction null space is wider than the end-effector rows.

        ``n - m`` dimensions against the rows: then ``J_g P`` has a kernel, and the joints
        move with the end-effector held (a spatial arm of seven joints; not the paper's,
        nor a 6-joint one).
        """
        return self.n - self.m > len(self.rows)

    def _stack(self, Q: np.ndarray) -> np.ndarray:
        Y = np.empty((len(Q), len(self.y0)))
        Y[:, : self.kin.na] = self.y0[: self.kin.na]
        Y[:, self.kin.na:] = Q
        self.evaluations += len(Q)
        return Y

    def coupling(self, Q: np.ndarray) -> np.ndarray:
        """``H~bm`` (3) (L, m, n) at joint angles ``Q`` (L, n) rad, the start attitude kept."""
        return self.kin.coupling(self._stack(Q))

    def coupling_derivative(self, Q: np.ndarray, D: np.ndarray) -> np.ndarray:
        """``d(H~bm(q) d) / dq`` (L, m, n) at joint angles ``Q`` (L, n) rad, steps ``D`` held.

        ``D`` (L, n) rad; one evaluation per configuration, as :meth:`coupling`.
        """
        return self.kin.coupling_derivative(self._stack(Q), D)

    def bounds(self, clearance: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Joint limits (n,) rad, margin applied, less ``clearance`` (+-inf where none).

        Widened (``clearance`` < 0), never past the model's limits themselves, or the start
        where it is past them: a start on a limit has its stop there.
        """
        lo = np.where(self.limited, self.centre - self.half + clearance, -np.inf)
        hi = np.where(self.limited, self.centre + self.half - clearance, np.inf)
        if np.any(np.asarray(clearance) < 0.0):
            lower, upper = self.kin.model.joint_limits
            lo = np.maximum(lo, np.minimum(lower, self.q0))
            hi = np.minimum(hi, np.maximum(upper, self.q0))
        return lo, hi

    def refined(self, knots: int) -> Transcription:
        """The same problem on ``knots`` steps (its own count of evaluations)."""
        return Transcription(self.kin, self.y0, self.rows, self.lower, self.upper, knots,
                             spent=self.spent)

    def draws(self, rng: np.random.Generator, count: int) -> np.ndarray:
        """``count`` configurations (count, n) rad, uniform within the limits.

        An unlimited joint's within pi of the start; each draw takes two vectors of
        ``rng`` in turn.
        """
        return np.array([np.where(self.limited,
                                  self.centre + self.half * rng.uniform(-1, 1, self.n),
                                  self.q0 + rng.uniform(-np.pi, np.pi, self.n))
                         for _ in range(count)]).reshape(count, self.n)

    def resample(self, Q: np.ndarray) -> np.ndarray:
        """Knot angles (K, n) rad of this transcription on the cubic spline through ``Q``.

        ``Q`` (L + 1, n): knot angles of a path on L equal steps, the start first.
        """
        spline = make_interp_spline(np.linspace(0.0, 1.0, len(Q)), Q, k=3)
        return spline(np.linspace(0.0, 1.0, self.knots + 1))[1:]

    def polish(self, goal: np.ndarray, Q0: np.ndarray, *, tol: float,
               iterations: int = DEFAULT_ITERATIONS, coupling_tol: float = COUPLING_TOL
               ) -> tuple[np.ndarray, float, float]:
        """:meth:`solve`'s exact stage alone, from knot angles ``Q0`` (K, n) rad.

        ``Q0``: a path solved on fewer steps, resampled (:meth:`resample`); it stops once
        eq. (3) holds within ``coupling_tol`` (rad) and the end-effector within ``tol`` (m).
        Returns as :meth:`solve`.
        """
        z = self.descend(self.unknowns(Q0), goal, tol=tol, iterations=iterations,
                         smooth_steps=True, coupling_tol=coupling_tol)
        return self._outcome(z, goal)

    def resolved(self, goal: np.ndarray, Q0: np.ndarray, tol: float) -> np.ndarray | None:
        """The rest of a path solved again from this transcription's start: knots (K + 1, n).

        ``Q0`` (K, n) rad: the rest's knots as they were, a little off from the start the
        law or the tracking got to; :meth:`polish` from there (at most
        :data:`ANCHOR_ITERATIONS`). None unless it ends within ``tol`` (m) and
        :data:`COUPLING_TOL`.
        """
        Q, miss, coupling = self.polish(goal, Q0, tol=tol, iterations=ANCHOR_ITERATIONS)
        return Q if miss < tol and coupling < COUPLING_TOL else None

    def _outcome(self, z: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, float, float]:
        K, m = self.knots, self.m
        g = self.residuals(z, goal)
        return (self.joints(z), float(np.linalg.norm(g[K * m:]) * self.reach / 10.0),
                float(np.abs(g[: K * m]).max()))

    def end_effector(self, Q: np.ndarray) -> np.ndarray:
        """End-effector positions (L, 3) m at joint angles ``Q`` (L, n), attitude kept."""
        return self.kin.terms(self._stack(Q)).ee

    def joints(self, z: np.ndarray) -> np.ndarray:
        """Knot angles (K + 1, n) rad, the start first, of unknowns ``z`` (K n,)."""
        Z = z.reshape(self.knots, self.n)
        Q = np.where(self.limited, self.centre + self.half * np.sin(Z), Z)
        return np.vstack([self.q0, Q])

    def unknowns(self, Q: np.ndarray) -> np.ndarray:
        """Unknowns (K n,) of knot angles ``Q`` (K, n) rad (clipped inside the limits)."""
        u = np.clip((Q - self.centre) / self.half, -1 + 1e-9, 1 - 1e-9)
        return np.where(self.limited, np.arcsin(u), Q).ravel()

    def residuals(self, z: np.ndarray, goal: np.ndarray, smoothing: float = 0.0
                  ) -> np.ndarray:
        """Residuals (K m + rows [+ (K - 1) n],) of unknowns ``z`` (see the class docstring).

        With ``smoothing`` > 0, then ``smoothing K (d_k - d_{k-1})`` and
        ``smoothing sqrt(K) d_k`` (rad) for the steps ``d_k = q_k - q_{k-1}``: penalties on
        bends and on length.
        """
        Q = self.joints(z)
        D = np.diff(Q, axis=0)
        H = self.coupling(0.5 * (Q[1:] + Q[:-1]))
        c = np.einsum("kij,kj->ki", H, D).ravel() * self.scale
        if self.offset is not None:
            c = c - self.offset
        e = (self.end_effector(Q[-1:])[0] - goal)[self.rows] * (10.0 / self.reach)
        if smoothing > 0:
            K = self.knots
            return np.concatenate([c, e, smoothing * K * np.diff(D, axis=0).ravel(),
                                   smoothing * np.sqrt(K) * D.ravel()])
        return np.concatenate([c, e])

    def jacobian(self, z: np.ndarray, smoothing: float = 0.0) -> sp.csr_matrix:
        """Jacobian of :meth:`residuals` (rows of it, K n), sparse.

        The coupling rows exactly (:meth:`coupling_derivative`), the end-effector rows by
        forward differences (one configuration and its ``n`` neighbours).
        """
        K, n, m = self.knots, self.n, self.m
        Z = z.reshape(K, n)
        Q = self.joints(z)
        D = np.diff(Q, axis=0)
        M = 0.5 * (Q[1:] + Q[:-1])
        H = self.coupling(M)
        G = self.coupling_derivative(M, D)  # d(H d)/d(midpoint), (K, m, n)
        this, prev = (H + 0.5 * G) * self.scale, (-H + 0.5 * G) * self.scale
        dq = np.where(self.limited, self.half * np.cos(Z), 1.0)  # dq/dz (K, n)
        rows = np.arange(K * m).reshape(K, m)
        r_idx = np.broadcast_to(rows[:, :, None], (K, m, n))
        c_idx = np.broadcast_to((np.arange(K) * n)[:, None, None] + np.arange(n), (K, m, n))
        parts = [(r_idx, c_idx, this * dq[:, None, :]),
                 (r_idx[1:], c_idx[:-1], prev[1:] * dq[:-1, None, :])]
        qK = Q[-1]
        E = self.end_effector(np.vstack([qK, qK + FD_STEP * np.eye(n)]))
        Je = ((E[1:] - E[0]).T / FD_STEP)[self.rows] * (10.0 / self.reach) * dq[-1]
        nr = len(self.rows)
        parts.append((np.broadcast_to((K * m + np.arange(nr))[:, None], (nr, n)),
                      np.broadcast_to((K - 1) * n + np.arange(n), (nr, n)), Je))
        data = np.concatenate([v.ravel() for _, _, v in parts])
        ij = (np.concatenate([r.ravel() for r, _, _ in parts]),
              np.concatenate([c.ravel() for _, c, _ in parts]))
        G = sp.csr_matrix((data, ij), shape=(K * m + nr, K * n))
        if smoothing <= 0:
            return G
        # second differences of [q_0, Q]: q_0 is fixed
        D2 = sp.diags([np.ones(K), -2 * np.ones(K + 1), np.ones(K)], [-1, 0, 1],
                      shape=(K + 1, K + 1))
        D1 = sp.diags([np.ones(K), -np.ones(K - 1)], [0, -1], shape=(K, K))
        chain = sp.diags(dq.ravel())
        S2 = sp.kron(D2.tocsr()[1:K, 1:], sp.identity(n)) @ chain
        S1 = sp.kron(D1, sp.identity(n)) @ chain
        return sp.vstack([G, smoothing * K * S2, smoothing * np.sqrt(K) * S1]).tocsr()

    def solve(self, goal: np.ndarray, Q0: np.ndarray, *, tol: float,
              iterations: int = DEFAULT_ITERATIONS) -> tuple[np.ndarray, float, float]:
        """Solve from knot angles ``Q0`` (K, n) rad, in two stages of :meth:`descend`.

        First with penalties on bends and length (:data:`SMOOTHING`) and plain damping:
        the path finds its way to the target as a short smooth curve (the midpoint rule
        alone also admits zig-zags, solutions of the steps that no smooth path is near).
        Then without the penalties, damping steps in the norm of the path's differences:
        the smooth path is made exact. Returns the knot angles (K + 1, n) rad, the
        end-effector miss (m) and the largest scaled coupling residual (rad).
        """
        z = self.descend(self.unknowns(Q0), goal, tol=tol, iterations=iterations // 2,
                         smoothing=SMOOTHING)
        z = self.descend(z, goal, tol=tol, iterations=iterations, smooth_steps=True)
        return self._outcome(z, goal)

    def descend(self, z: np.ndarray, goal: np.ndarray, *, tol: float, iterations: int,
                smoothing: float = 0.0, smooth_steps: bool = False,
                coupling_tol: float = COUPLING_TOL, corrections: int = 0) -> np.ndarray:
        """Levenberg-Marquardt on :meth:`residuals` from unknowns ``z`` (K n,).

        Steps ``(G^T G + mu M) dz = -G^T g`` (banded Cholesky, :class:`_Banded`), ``mu``
        adapted by the ratio of actual to predicted decrease; ``M`` the identity, or with
        ``smooth_steps`` the Gram matrix of the steps' differences (plus a little
        identity). With ``corrections``, each step is corrected up to that many times while
        that lowers the residual, ``dz += -(G^T G + mu M)^-1 G^T g(z + dz)`` (the same
        factorisation, one evaluation of the residuals, half the configurations of the
        Jacobian's: the step brought back towards the curved solution set its
        linearisation overshoots). Stops when the
        end-effector is within ``tol`` (m) and eq. (3) within ``coupling_tol`` (rad, default
        :data:`COUPLING_TOL`), or when
        :data:`STALL_ITERATIONS` iterations took less than 10 % off the squared residual,
        or when ``spent(self)`` turns true.
        """
        K, m, n = self.knots, self.m, self.n
        g = self.residuals(z, goal, smoothing)
        f, mu = g @ g, 1e-2
        if smooth_steps:
            D = sp.diags([np.ones(K * n), -np.ones((K - 1) * n)], [0, -n], shape=(K * n, K * n))
            M = ((D.T @ D) * K + 1e-3 * sp.identity(K * n)).tocsc()
        else:
            M = sp.identity(K * n, format="csc")
        damping = _BandForm.of(M)  # the same at every iteration
        history = []
        for _ in range(iterations):
            if (np.abs(g[: K * m]).max() < coupling_tol
                    and np.linalg.norm(g[K * m: K * m + len(self.rows)]) * self.reach / 10 < tol):
                break
            if self.spent is not None and self.spent(self):
                break
            history.append(f)
            if len(history) > STALL_ITERATIONS and f > 0.9 * history[-STALL_ITERATIONS - 1]:
                break  # stalled: less than 10 % in the last iterations
            G = self.jacobian(z, smoothing)
            A, b = (G.T @ G).tocsc(), G.T @ g
            banded = _Banded(A, damping)
            while mu < 1e10:
                solve = banded.solver(mu)
                step = solve(-b)
                g_new = self.residuals(z + step, goal, smoothing)
                f_new = g_new @ g_new
                predicted = f - np.sum((g + G @ step) ** 2)
                for _ in range(corrections):
                    corrected = step + solve(-(G.T @ g_new))
                    g_c = self.residuals(z + corrected, goal, smoothing)
                    if not g_c @ g_c < f_new:
                        break
                    step, g_new, f_new = corrected, g_c, g_c @ g_c
                ratio = (f - f_new) / max(predicted, 1e-300)
                if ratio > 1e-4:
                    z, g, f = z + step, g_new, f_new
                    mu = max(mu * (0.2 if ratio > 0.75 else 0.7), 1e-12)
                    break
                mu *= 4.0
            else:
                break
        return z


@dataclass(frozen=True)
class _BandForm:
    """A symmetric sparse matrix (N, N) and its upper band form, as LAPACK stores it.

    ``band[u + i - j, j] = matrix[i, j]`` for ``i <= j``, ``u`` the half-bandwidth. The
    damping matrix of a descent is put in this form once (:meth:`Transcription.descend`),
    the normal matrix at every iteration; a compressed matrix is made canonical in place
    (sorted, duplicates summed: cheap in its own format, where the coordinate format sorts
    its entries again on every call).
    """

    matrix: sp.spmatrix
    u: int
    band: np.ndarray

    @classmethod
    def of(cls, S: sp.spmatrix) -> _BandForm:
        """The band form of ``S`` (its upper triangle read)."""
        S = S.tocsc()
        S.sum_duplicates()
        C = S.tocoo()
        upper = C.row <= C.col
        u = int(np.max(C.col[upper] - C.row[upper], initial=0))
        band = np.zeros((u + 1, S.shape[0]))
        band[u + C.row[upper] - C.col[upper], C.col[upper]] = C.data[upper]
        return cls(S, u, band)

    def padded(self, u: int) -> np.ndarray:
        """The band form with ``u`` (at least :attr:`u`) super-diagonals."""
        if u == self.u:
            return self.band
        out = np.zeros((u + 1, self.band.shape[1]))
        out[u - self.u:] = self.band
        return out


class _Banded:
    """Solves with ``A + mu M`` (symmetric positive definite, sparse) in LAPACK's band form.

    Levenberg-Marquardt's normal matrices are banded: eq. (3) at a step's midpoint couples
    two neighbouring knots, the bend penalty a joint's angles at knots two apart, so the
    half-bandwidth is at most ``2 n`` and a banded Cholesky factorisation (``O(K n^3)``)
    replaces a general sparse LU. ``A`` is put in band form once (``M`` too, unless it
    comes in that form already: :class:`_BandForm`), each ``mu`` then costs one
    factorisation. Where the factorisation
    fails (``A + mu M`` not numerically positive definite: ``mu`` tiny against ``A``'s
    range), SuperLU's pivoted LU solves instead.
    """

    def __init__(self, A: sp.spmatrix, M: sp.spmatrix | _BandForm):
        normal = _BandForm.of(A)
        damping = M if isinstance(M, _BandForm) else _BandForm.of(M)
        self.u = max(normal.u, damping.u)
        self.A, self.Ab = normal.matrix, normal.padded(self.u)
        self.M, self.Mb = damping.matrix, damping.padded(self.u)

    def solver(self, mu: float):
        """``x -> (A + mu M)^-1 x``."""
        try:
            factor = cholesky_banded(self.Ab + mu * self.Mb, lower=False)
        except LinAlgError:
            return factorized((self.A + mu * self.M).tocsc())
        return lambda x: cho_solve_banded((factor, False), x)


def goal_configuration(path: Transcription, goal: np.ndarray, q_start: np.ndarray,
                       clearance: float = 0.0, x0: np.ndarray | None = None) -> np.ndarray:
    """Joint angles (n,) rad near ``q_start`` that put the end-effector on ``goal``.

    Bounded least squares (scipy's trust-region reflective) on the end-effector miss with
    a small pull towards ``q_start``, within the limits less the margin and ``clearance``
    (rad; at most half of each joint's range less the margin), attitude kept; from
    ``x0`` (n,) rad, by default ``q_start``.
    """
    lo, hi = path.bounds(np.minimum(clearance, 0.5 * path.half))
    x0 = np.clip(q_start if x0 is None else x0, lo + 1e-9 * path.half, hi - 1e-9 * path.half)

    def miss(q):
        e = (path.end_effector(q[None])[0] - goal)[path.rows] * (10.0 / path.reach)
        return np.concatenate([e, 1e-3 * (q - q_start)])

    return least_squares(miss, x0, bounds=(lo, hi), method="trf").x


def reaching_configuration(path: Transcription, goal: np.ndarray, q_start: np.ndarray,
                           tol: float, clearances: tuple[float, ...] = (0.0,)
                           ) -> np.ndarray | None:
    """A goal configuration (n,) rad near ``q_start`` that reaches ``goal`` (3,) m, or None.

    :func:`goal_configuration` from ``q_start`` with each of ``clearances`` (rad) in turn,
    the first whose end-effector is within ``tol`` (m) of the goal; where none is (the
    least squares ended in a local minimum), the one nearest ``q_start`` of those reached
    so from :data:`GOAL_DRAWS` seeded draws within the bounds; None where none is.
    """
    def reached(x0: np.ndarray | None) -> np.ndarray | None:
        for clearance in clearances:
            q = goal_configuration(path, goal, q_start, clearance, x0)
            if np.linalg.norm((path.end_effector(q[None])[0] - goal)[path.rows]) < tol:
                return q
        return None

    q_goal = reached(None)
    if q_goal is not None:
        return q_goal
    rng = np.random.default_rng(GOAL_DRAW_SEED)
    found = [q for q in (reached(draw) for draw in path.draws(rng, GOAL_DRAWS)) if q is not None]
    return min(found, key=lambda q: float(np.linalg.norm(q - q_start)), default=None)


def gait_goal(path: Transcription, goal: np.ndarray, q_start: np.ndarray, tol: float
              ) -> np.ndarray | None:
    """A loop gait's goal configuration (n,) rad near ``q_start``, or None.

    :func:`reaching_configuration` kept :data:`GAIT_GOAL_CLEARANCE` inside the path's
    bounds where that reaches ``goal`` (3,) m (within ``tol``, m), else on them. A gait's
    knots keep clear of the bounds, so a goal on one makes every gait to it fail.
    """
    return reaching_configuration(path, goal, q_start, tol, (GAIT_GOAL_CLEARANCE, 0.0))


def initial_paths(path: Transcription, goal: np.ndarray, rng: np.random.Generator,
                  attempt: int, tol: float = 0.0) -> np.ndarray:
    """Knot angles (K, n) rad to start the search from on ``attempt`` (0, 1, ...).

    Attempt 0: the straight line in joint space to the goal configuration nearest the
    start (with ``tol`` > 0, m: :func:`reaching_configuration`'s, where one is). Later
    attempts: to the goal configuration nearest a random draw (within the
    limits), with loops of random size added (sine and cosine waves of 1 to 3 cycles,
    amplitude growing with the attempt): loops are what a reactionless path needs to
    reach directions the null space does not span.
    """
    n = path.n
    if attempt == 0:
        q_goal = reaching_configuration(path, goal, path.q0, tol) if tol > 0 else None
        if q_goal is None:
            q_goal = goal_configuration(path, goal, path.q0)
    else:
        q_goal = goal_configuration(path, goal, path.draws(rng, 1)[0])
    s = np.linspace(0.0, 1.0, path.knots + 1)[1:, None]
    Q = path.q0 + (q_goal - path.q0) * s
    if attempt > 0:
        amplitude = 0.3 * attempt ** 0.5
        for cycles in (1, 2, 3):
            a, b = rng.normal(0.0, amplitude / cycles, (2, n))
            Q = Q + np.sin(2 * np.pi * cycles * s) * a + (1 - np.cos(2 * np.pi * cycles * s)) * b
    return Q


def jump(Q: np.ndarray) -> float:
    """The longest step (rad) of knots ``Q`` (K + 1, n) rad where it is a jump; 0 where none is.

    A jump: longer than :data:`CONTINUATION_LONGEST_STEP` and than :data:`JUMP_RATIO` times
    the median step (a path whose steps are all long is coarse, not broken).
    """
    steps = np.linalg.norm(np.diff(Q, axis=0), axis=1)
    longest = float(steps.max(initial=0.0))
    if longest > max(CONTINUATION_LONGEST_STEP, JUMP_RATIO * float(np.median(steps))):
        return longest
    return 0.0


def unrefined_jump(path: Transcription, Q: np.ndarray) -> float:
    """The :func:`jump` of knots ``Q`` that keeps a path of ``path`` from being refined.

    On an arm without self-motion (:attr:`Transcription.self_motion`) the jump itself (0
    where none is): refined from its spline, the polish keeps it on the finer steps. On a
    redundant arm 0: its end-effector law needs no continuous joint path.
    """
    return 0.0 if path.self_motion else jump(Q)
