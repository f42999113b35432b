"""Strategy ``capture``: one reactionless joint path that ends with the end-effector on the target.

The reactionless joint rates at a configuration are the null space of ``H~bm`` (eq. 3, 8);
a path whose rates stay there never turns the base. On the paper's arm that distribution
is 2-D in a 3-D joint space and not integrable (eq. 9-11), so by Chow's theorem every
joint configuration can be reached with the base still; the same holds on the spatial arms
whose reactionless fields bracket-generate. A target is therefore capturable when some
arm configuration puts the end-effector there. This strategy searches for such a path
directly instead of growing it greedily (HDC) or along a straight line (task space):

* **Path family.** In normalised time ``s`` in [0, 1] the joints move as
  ``dq/ds = (E - H~bm^+ H~bm)(q) w(s)`` (eq. 13's projector, so every path of the family is
  exactly reactionless), with ``w(s) = b(s) C phi(s)``: a bump ``b(s) = 30 s^2 (1 - s)^2``
  (rest, and zero acceleration, at both ends) times a constant and ``harmonics`` sine and
  cosine pairs per joint (the oscillating terms produce the Lie-bracket motions that reach
  directions the fields do not span). ``C`` (n, 1 + 2 harmonics) are the unknowns.
* **Shooting.** The end-effector at ``s = 1`` (zero momentum: CoM fixed, base attitude
  unchanged) must be the target; joint limits, with a margin, are penalised at the nodes.
  A trust-region Gauss-Newton iteration on ``C`` (minimum-norm steps, a Jacobian by finite
  differences with every perturbed path integrated side by side by RK4 in ``s``) from the
  zero motion, then from seeded random motions of growing size, until the end-effector
  misses the target by less than ``tolerance / 100``.
* **Timing.** The path does not depend on how fast it is run: the duration ``T`` is the
  shortest that keeps every planned joint rate within ``max_joint_rate`` (and the model's
  rate limits), at least ``min_duration``.
* **Reference and tracking.** The chosen ``C`` is integrated in time with the project's
  DOP853 (:class:`~reactionless.planning.tracking.Plan`), polished by a few Newton steps on
  that accurate end point, and tracked in full dynamics by the run's controller
  (:func:`~reactionless.planning.tracking.plan_and_track`).

Statuses: ``captured``; ``stalled`` when no path of the family reaches the target (the
closest one found is run, stopping at a joint limit if it meets one, and reported);
otherwise the tracking's own.

A target is a :class:`Target`: a position (and velocity) over time. The planner aims at
the target's position at the arrival time; a fixed point is :class:`FixedTarget`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import pydantic

from reactionless.dynamics.reactionless import null_space_projector
from reactionless.model.robot import FloatingBaseModel, State
from reactionless.planning.base import RunContext, StrategyParams, register
from reactionless.planning.common import finish, independent_rows, joint_limit_event
from reactionless.planning.kinematics import ZeroMomentumKinematics
from reactionless.planning.targets import DEFAULT_CAPTURE_TOLERANCE, check_reachable, target_vector
from reactionless.planning.tracking import Plan, plan_and_track

DEFAULT_CAPTURE_RATE = 0.5  # rad/s, largest planned joint rate
DEFAULT_HARMONICS = 2
DEFAULT_STEPS = 12
DEFAULT_RESTARTS = 8
DEFAULT_LIMIT_MARGIN = 0.05  # rad
FD_STEP = 1e-6
RATE_MARGIN = 1.03


class CaptureParams(StrategyParams):
    """Parameters of ``capture``.

    Attributes
    ----------
    target : list of float
        End-effector goal, m, inertial frame ([x, y] for a planar model).
    capture_tolerance : float
        Capture radius, m.
    max_joint_rate : float
        Largest planned joint rate, rad/s: it sets the duration.
    min_duration : float
        Shortest plan, s.
    settle_time : float
        Time tracked after the plan ends, s.
    harmonics : int
        Sine/cosine pairs per joint in the path family (0: a bump per joint only).
    steps : int
        RK4 steps in ``s`` of the search's paths.
    restarts : int
        Random starts of the search after the zero motion.
    seed : int
        Seed of the random starts (the search is deterministic for a seed).
    limit_margin : float
        Distance kept from the joint position limits, rad.
    """

    target: list[float]
    capture_tolerance: float = pydantic.Field(DEFAULT_CAPTURE_TOLERANCE, gt=0)
    max_joint_rate: float = pydantic.Field(DEFAULT_CAPTURE_RATE, gt=0)
    min_duration: float = pydantic.Field(5.0, gt=0)
    settle_time: float = pydantic.Field(2.0, ge=0)
    harmonics: int = pydantic.Field(DEFAULT_HARMONICS, ge=0, le=6)
    steps: int = pydantic.Field(DEFAULT_STEPS, ge=4, le=400)
    restarts: int = pydantic.Field(DEFAULT_RESTARTS, ge=0, le=100)
    seed: int = 0
    limit_margin: float = pydantic.Field(DEFAULT_LIMIT_MARGIN, ge=0)


@dataclass(frozen=True)
class FixedTarget:
    """A target point that does not move: ``point`` (3,) m, inertial frame."""

    point: np.ndarray

    def position(self, t: float) -> np.ndarray:
        """Position (3,) m at time ``t`` (s)."""
        return self.point

    def velocity(self, t: float) -> np.ndarray:
        """Velocity (3,) m/s at time ``t`` (s)."""
        return np.zeros(3)


class Target(Protocol):
    """A target: its position (3,) m and velocity (3,) m/s, inertial frame, at time t (s)."""

    def position(self, t: float) -> np.ndarray:
        """Position (3,) m at time ``t`` (s)."""

    def velocity(self, t: float) -> np.ndarray:
        """Velocity (3,) m/s at time ``t`` (s)."""


def _bump(s):
    """``30 s^2 (1 - s)^2``: unit area, zero value and slope at both ends."""
    return 30.0 * s * s * (1.0 - s) ** 2


def path_basis(s: float, harmonics: int) -> np.ndarray:
    """``b(s) phi(s)`` (1 + 2 harmonics,): the bump times 1, sin, cos of 2 pi k s."""
    k = np.arange(1, harmonics + 1)
    wave = np.concatenate([[1.0], np.sin(2 * np.pi * k * s), np.cos(2 * np.pi * k * s)])
    return _bump(s) * wave


def reactionless_rates(Hbm: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``(E - H~bm^+ H~bm) w``: the reactionless part of joint rates ``w``, eq. (13).

    ``Hbm`` (m, n) or (L, m, n); ``w`` (n,) or (L, n) rad/s (or rad per unit ``s``).
    """
    P = null_space_projector(Hbm)
    return P @ w if w.ndim == 1 else np.einsum("lij,lj->li", P, w)


@dataclass
class Search:
    """Shooting over the path family from one start (see the module docstring).

    Attributes
    ----------
    kin : ZeroMomentumKinematics
        Zero-momentum kinematics of the start.
    y0 : ndarray (na + n,)
        Start reference vector ``[attitude, q]``.
    rows : ndarray of int
        End-effector rows constrained (x, y for a planar model; x, y, z).
    lower, upper : ndarray (n,)
        Joint limits, rad, with the margin applied (+-inf where none).
    harmonics, steps : int
    """

    kin: ZeroMomentumKinematics
    y0: np.ndarray
    rows: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    harmonics: int = DEFAULT_HARMONICS
    steps: int = DEFAULT_STEPS
    evaluations: int = field(default=0, init=False)

    @property
    def shape(self) -> tuple[int, int]:
        """Shape (n, 1 + 2 harmonics) of the coefficients ``C``."""
        return (len(self.y0) - self.kin.na, 1 + 2 * self.harmonics)

    def paths(self, C: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """RK4 in ``s`` of L paths side by side.

        ``C`` (L, n, K). Returns the end-effector at ``s = 1`` (L, 3) m, the joint angles
        at the nodes (steps + 1, L, n) rad, and the largest ``|dq/ds|`` per joint (L, n).
        """
        kin, na = self.kin, self.kin.na
        L = len(C)
        Y = np.tile(self.y0, (L, 1))
        h = 1.0 / self.steps
        nodes = [Y[:, na:].copy()]
        peak = np.zeros((L, C.shape[1]))

        def rate(Yk, s):
            qd = reactionless_rates(kin.terms(Yk, jacobian=False).Hbm,
                                    C @ path_basis(s, self.harmonics))
            out = np.zeros_like(Yk)
            out[:, na:] = qd
            return out

        for i in range(self.steps):
            s = i * h
            k1 = rate(Y, s)
            k2 = rate(Y + 0.5 * h * k1, s + 0.5 * h)
            k3 = rate(Y + 0.5 * h * k2, s + 0.5 * h)
            k4 = rate(Y + h * k3, s + h)
            np.maximum(peak, np.abs(k2[:, na:]), out=peak)
            Y = Y + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
            nodes.append(Y[:, na:].copy())
        self.evaluations += L
        return kin.terms(Y).ee, np.array(nodes), peak

    def residuals(self, C: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Residuals (L, R): end-effector miss (m), then limit excess at the nodes (rad)."""
        ee, nodes, _ = self.paths(C)
        miss = ee[:, self.rows] - goal[self.rows]
        over = np.maximum(nodes - self.upper, 0.0) + np.maximum(self.lower - nodes, 0.0)
        return np.concatenate([miss, over.transpose(1, 0, 2).reshape(len(C), -1)], axis=1)

    def solve(self, goal: np.ndarray, C0: np.ndarray, *, tol: float, iterations: int = 40
              ) -> tuple[np.ndarray, float]:
        """Trust-region Gauss-Newton from ``C0`` (n, K); returns ``(C, |residual|)``.

        Minimum-norm steps within a radius on ``C``; the Jacobian by finite differences
        (every perturbed path side by side), kept up to date between them by Broyden's
        rank-one update (one path per iteration) and recomputed after a rejected step.
        """
        x = C0.ravel().copy()
        p = len(x)

        def residual(x):
            return self.residuals(x.reshape(1, *self.shape), goal)[0]

        def jacobian(x):
            R = self.residuals(np.vstack([x, x + FD_STEP * np.eye(p)]).reshape(-1, *self.shape),
                               goal)
            return R[0], (R[1:] - R[0]).T / FD_STEP

        r, J = jacobian(x)
        fresh, radius = True, 1.0
        for _ in range(iterations):
            norm = np.linalg.norm(r)
            if norm < tol or radius < 1e-8:
                break
            step = -np.linalg.lstsq(J, r, rcond=None)[0]
            length = np.linalg.norm(step)
            if length > radius:
                step *= radius / length
            predicted = norm - np.linalg.norm(r + J @ step)
            r_new = residual(x + step)
            ratio = (norm - np.linalg.norm(r_new)) / max(predicted, 1e-300)
            J = J + np.outer(r_new - r - J @ step, step) / (step @ step)  # Broyden
            fresh = False
            if ratio > 0.1:
                x, r = x + step, r_new
            if ratio > 0.75 and length >= 0.99 * radius:
                radius *= 2.0
            elif ratio < 0.25:
                radius *= 0.3
                if not fresh:
                    r, J = jacobian(x)
                    fresh = True
        return x.reshape(self.shape), float(np.linalg.norm(r))

    def continuation(self, goal: np.ndarray, *, tol: float, stages: int = 4
                     ) -> tuple[np.ndarray, float]:
        """:meth:`solve` for goals moved from the start's end-effector to ``goal`` in stages.

        Each stage starts from the previous stage's coefficients; returns the last stage's.
        """
        start = self.paths(np.zeros((1, *self.shape)))[0][0]
        C = np.zeros(self.shape)
        miss = np.inf
        for k in range(1, stages + 1):
            C, miss = self.solve(start + (goal - start) * k / stages, C, tol=tol)
        return C, miss

    def law(self, C: np.ndarray, t0: float, T: float):
        """The plan's law in time, ``s = (t - t0) / T``.

        ``qd = (E - H~bm^+ H~bm) b(s) C phi(s) / T`` (n,) rad/s.
        """
        C = np.asarray(C, dtype=float)

        def law(t, y, terms):
            s = min(max((t - t0) / T, 0.0), 1.0)
            return reactionless_rates(terms.Hbm, C @ path_basis(s, self.harmonics)) / T

        return law


@dataclass(frozen=True)
class CapturePlan:
    """The outcome of the search: the plan and what it took."""

    plan: Plan
    coefficients: np.ndarray
    miss_m: float
    found: bool
    duration_s: float
    starts_tried: int
    paths_evaluated: int


def joint_bounds(model: FloatingBaseModel, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Joint position limits (n,) rad shrunk by ``margin``; +-inf where the model has none."""
    lower, upper = model.joint_limits
    return lower + margin, upper - margin


def joint_rate_bounds(model: FloatingBaseModel, rate: float) -> np.ndarray:
    """Per-joint rate bound (n,) rad/s: ``rate``, or the model's rate limit where lower."""
    return np.minimum(np.full(model.n, float(rate)), model.joint_rate_limits)


def plan_capture(model: FloatingBaseModel, initial: State, target: Target | np.ndarray,
                 params: CaptureParams, *, t0: float = 0.0,
                 ctx: RunContext | None = None) -> CapturePlan:
    """Search a reactionless path from ``initial`` to ``target`` (see the module docstring).

    ``target`` is a :class:`Target` (or a point (3,) m, inertial frame); ``initial`` must be
    at rest (zero momentum). Returns the :class:`CapturePlan` whose ``plan`` ends at rest
    with the end-effector on the target's position at the end of the plan (``found``) or
    as close as the search came.
    """
    if not hasattr(target, "position"):  # a point
        target = FixedTarget(np.asarray(target, dtype=float))
    kin = ZeroMomentumKinematics(model, initial)
    y0 = kin.initial_vector(initial)
    lower, upper = joint_bounds(model, params.limit_margin)
    search = Search(kin, y0, independent_rows(model), lower, upper, params.harmonics,
                    params.steps)
    goal = target.position(t0)
    tol = params.capture_tolerance / 100.0
    rng = np.random.default_rng(params.seed)
    best = (np.inf, np.zeros(search.shape))
    tried = 0
    for attempt in range(params.restarts + 1):
        tried += 1
        if attempt == 0:  # the zero motion, then a continuation along the way to the goal
            C, miss = search.solve(goal, np.zeros(search.shape), tol=tol)
            if miss >= tol:
                C, miss = search.continuation(goal, tol=tol)
        else:
            C, miss = search.solve(goal, rng.normal(0.0, 0.5 * attempt ** 0.5, search.shape),
                                   tol=tol)
        if ctx is not None:
            ctx.say(f"capture search start {attempt}: planned miss {miss:.2e} m")
            ctx.report(0.6 * (attempt + 1) / (params.restarts + 1), "searching a path")
        if miss < best[0]:
            best = (miss, C)
        if miss < tol:
            break
    miss, C = best
    _, _, peak = search.paths(C[None])
    # the RK4 stages sample the rates: 3 % covers what falls between them
    T = float(max(params.min_duration, RATE_MARGIN * np.max(
        peak[0] / joint_rate_bounds(model, params.max_joint_rate))))
    plan = Plan(kin, y0, search.law(C, t0, T), t0, t0 + T)
    C, miss = _polish(plan, search, C, goal, tol, ctx)
    # a plan that misses stops at the limits less the margin: the tracked arm, braking
    # from the plan's rate, stays within the limits themselves
    inner = model.has_joint_limits and bool(np.all(lower < upper))
    limit = joint_limit_event(model.with_limits(joint_limits=np.column_stack([lower, upper]))
                              if inner else model, initial.q, kin.na)
    plan = Plan(kin, y0, search.law(C, t0, T), t0, t0 + T + params.settle_time,
                () if limit is None else (limit,))
    return CapturePlan(plan, C, miss, bool(miss < 10 * tol), T, tried, search.evaluations)


def _polish(plan: Plan, search: Search, C: np.ndarray, goal: np.ndarray, tol: float,
            ctx: RunContext | None, rounds: int = 3) -> tuple[np.ndarray, float]:
    """Newton steps on the accurate end point (the plan's DOP853 reference), RK4 Jacobian."""
    rows = search.rows
    p = C.size
    X = np.vstack([C.ravel(), C.ravel() + FD_STEP * np.eye(p)]).reshape(-1, *search.shape)
    ee = search.paths(X)[0]
    J = ((ee[1:] - ee[0]).T / FD_STEP)[rows]
    miss = np.inf
    for _ in range(rounds):
        ref = Plan(plan.kin, plan.y0, search.law(C, plan.t0, plan.t1 - plan.t0), plan.t0,
                   plan.t1).reference(knot_dt=(plan.t1 - plan.t0) / 50.0, rtol=1e-9, atol=1e-9)
        r = (plan.kin.terms(ref.y[-1]).ee - goal)[rows]
        miss = float(np.linalg.norm(r))
        if ctx is not None:
            ctx.say(f"capture plan end point misses by {miss:.2e} m")
        if miss < tol / 10.0:
            break
        C = C - np.linalg.lstsq(J, r, rcond=None)[0].reshape(C.shape)
    return C, miss


@register("capture", CaptureParams,
          "reactionless capture: a searched reactionless path ending on the target")
def run_capture(model, initial, params: CaptureParams, ctx: RunContext):
    """Run ``capture`` (see module docstring)."""
    point = target_vector(model, params.target)
    check_reachable(model, initial, point)
    found = plan_capture(model, initial, FixedTarget(point), params, ctx=ctx)
    tol = params.capture_tolerance
    result = plan_and_track(model, initial, found.plan, ctx, target=point, tolerance=tol)
    info = {"planned_miss_m": found.miss_m, "path_found": found.found,
            "plan_duration_s": found.duration_s, "search_starts": found.starts_tried,
            "search_paths": found.paths_evaluated, "harmonics": params.harmonics,
            "max_joint_rate_rad_s": params.max_joint_rate}
    status = message = None
    if not found.found and result.status != "captured":
        status = "stalled"
        message = (f"no reactionless path to the target found: the closest planned end point "
                   f"misses it by {found.miss_m:.3g} m")
        if result.status == "joint_limit":
            message += f" (and that plan stops at a joint limit at t = {result.t[-1]:.2f} s)"
    ctx.report(1.0, "capture done")
    return finish(result, target=point, tolerance=tol, info=info, status=status,
                  message=message)
