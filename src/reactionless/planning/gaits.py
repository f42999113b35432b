"""Reactionless loop gaits: joint paths that reach what the null space alone does not.

The reactionless joint rates at ``q`` are ``X(q) u``, ``X = P E`` with ``P`` eq. (13)'s
projector onto the null space of ``H~bm`` (3) and ``E`` (n, k) an orthonormal basis of that
null space at the loop's start (``k = n - m``, ``m`` the rows of eq. 3). A path that moves
the joints straight towards a goal configuration within that distribution
(:func:`approach`) ends where what is left of the way is normal to it: an ``m``-vector of
"missing" joint motion. Where the distribution is not integrable, a closed loop of the
inputs in the plane of ``(u_a, u_b)`` enclosing the area ``A`` moves the joints by
``A [X_a, X_b] + O(A^1.5)`` (the Lie bracket) while every rate along it stays reactionless:
the motion the null space cannot make directly, made by loops (the steering of Lafferriere
and Sussmann by sinusoids, here by circles).

A gait (:func:`steer`) is: approach a *site* (a configuration where the loops' effect
is large), loop there with signed areas per plane, approach the goal configuration. The
areas are found by Gauss-Newton (finite-difference Jacobian, then Broyden updates) on
the way left to the goal where the final approach ends; a first estimate from the loops'
measured effect per unit area at the site (:func:`loop_effects`) sets how many loops
each plane needs (each at most :data:`LOOP_RADIUS` in the inputs, and within the joint
limits). Sites and goal configurations are drawn at random (seeded); the cheapest pair
by the estimated number of knots is tried first.

Every step between two knots satisfies eq. (3) at its midpoint to the fixed point's
tolerance (:func:`reactionless_steps`), so the knots are a start that
:meth:`reactionless.planning.capture.transcription.Transcription.polish` makes exact. The price is
length: on a nearly integrable distribution the loops' effect is small, and the gait
long; :func:`steer` gives up beyond ``max_knots``.

Where the loops must move the joints far normal to the distribution, the effect per unit
area changes along the way, and loops made at one site fall short of the first estimate
by several times whatever their area. :func:`steer_in_stages` closes the gait stage by
stage instead: from where each approach of the goal ends, it loops at the site reached
from there that closes the way left most cheaply (at most :data:`STAGE_LOOPS` loops),
approaches the goal again, and measures what is left. Given a ``realize`` (the plan's
reactionless law along each stage's knots, from where the last stage's law ended), it
measures what is left where the law ends instead: the steps' midpoint rule makes the
loops' bracket motion to second order in the step only, and over the tens of thousands of
knots of a 6-joint arm's far target those errors add up (a law along the whole gait ended
0.18-0.38 m off), while each stage sized for where the arm really is closes them.

All angles are joint angles, rad; the base attitude and the system CoM are held (zero
momentum), as in :class:`~reactionless.planning.kinematics.ZeroMomentumKinematics`.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import product

import numpy as np

from reactionless.dynamics.reactionless import null_space_projector

STEP = 0.08  # rad, largest joint step between two knots
LOOP_RADIUS = 1.0  # rad, largest loop radius in the inputs
PROBE_RADIUS = 0.2  # rad, loops that measure the effect per unit area
SITE_SPREAD = 0.8  # sites are drawn within this fraction of each joint range about its centre
PROBE_STEPS = 12
FIXED_POINT_ITERATIONS = 3
APPROACH_TOL = 1e-6  # rad, the approach stops when the projected way left is below it
MAX_APPROACH_STEPS = 400  # 32 rad of joint travel: beyond, the approach is not converging
NEWTON_ITERATIONS = 12
STALL_CHECK = 4
STEP_RCOND = 1e-3  # Gauss-Newton steps leave out directions of smaller relative singular value
BACKTRACKS = 3  # halvings of a Gauss-Newton step that does not shorten the way left
CLEARANCE = 0.02  # rad, kept by a gait's knots inside the path's limits
RESIDUAL_TOL = 1e-5  # rad, way left to the goal accepted
AREA_BOUND = 1e6  # rad^2: a first estimate beyond is no gait (a near-singular effect)
SCREENED_PAIRS = 4  # site-goal pairs walked per try at most (those leaving the limits skipped)
STAGE_SITES = 16  # sites a stage reaches from where its approach ended (steer_in_stages)
STAGE_LOOPS = 10  # loops of a site's largest radius per stage at most
STAGE_TRIES = 5  # the cheapest sites of a stage walked, until one shortens the way left
STAGE_SHARES = (1.0, 0.5, 0.25)  # of each site's areas walked (a stage leaving the limits)
STAGE_FAILS = 12  # stages in a row that shorten nothing: the gait is given up


def coupling(path, Q: np.ndarray) -> np.ndarray:
    """``H~bm`` (L, m, n) at joint angles ``Q`` (L, n) of the transcription ``path``."""
    return path.coupling(np.atleast_2d(Q))


def reactionless_steps(path, Q: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Steps ``X`` (L, n) rad from ``Q`` (L, n) along ``D`` (L, n), reactionless at the midpoint.

    ``X = P(Q + X / 2) D`` by :data:`FIXED_POINT_ITERATIONS` fixed-point iterations, so that
    ``H~bm(Q + X / 2) X = 0`` (eq. 3 by the midpoint rule) up to the iteration's
    remainder (each iteration multiplies it by about ``|X| |dP/dq| / 2``: 1e-7 of
    ``|H~bm| |X|`` for steps of :data:`STEP` on the paper robot).
    """
    X = np.einsum("kij,kj->ki", null_space_projector(coupling(path, Q)), D)
    for _ in range(FIXED_POINT_ITERATIONS):
        X = np.einsum("kij,kj->ki", null_space_projector(coupling(path, Q + 0.5 * X)), D)
    return X


def null_basis(path, Q: np.ndarray) -> np.ndarray:
    """Orthonormal bases (L, n, k) of the null space of ``H~bm`` at ``Q`` (L, n)."""
    H = coupling(path, Q)
    _, _, Vt = np.linalg.svd(H)
    return np.swapaxes(Vt[:, H.shape[1]:, :], 1, 2)


def normal_rows(path, Q: np.ndarray) -> np.ndarray:
    """Orthonormal rows (L, m, n) spanning the row space of ``H~bm`` at ``Q`` (L, n).

    ``R (q_goal - q)`` (m,) rad is the missing joint motion: the part of the way that
    the reactionless distribution does not contain.
    """
    H = coupling(path, Q)
    _, _, Vt = np.linalg.svd(H)
    return Vt[:, : H.shape[1], :]


def approach(path, q: np.ndarray, q_goal: np.ndarray) -> tuple[np.ndarray, list]:
    """Move reactionlessly from ``q`` (n,) towards ``q_goal`` (n,), rad.

    Steps of about :data:`STEP` at most along the projection of the way left, until its
    projection is below :data:`APPROACH_TOL`. Returns the end (n,) and the knots after
    ``q``, a list of (n,).
    """
    knots = []
    for _ in range(MAX_APPROACH_STEPS):
        d = q_goal - q
        x = null_space_projector(coupling(path, q)[0]) @ d
        size = np.linalg.norm(x)
        if size < APPROACH_TOL:
            break
        q = q + reactionless_steps(path, q[None], (d * min(1.0, STEP / size))[None])[0]
        knots.append(q)
    return q, knots


def _ring_points(radius: float, step: float) -> tuple[int, int]:
    """Steps of :func:`ring`'s way out (and back) and of one round."""
    return (max(1, int(np.ceil(radius / step))),
            max(PROBE_STEPS, int(np.ceil(2.0 * np.pi * radius / step))))


def missing_motion(path, q_goal: np.ndarray) -> np.ndarray:
    """The way left (n,) rad at the end of :func:`approach` from the start to ``q_goal``.

    Where the approach ends, what is left is normal to the distribution there: its norm is
    the distance to ``q_goal``. (Its part normal to the distribution at ``q_goal``,
    ``R(q_goal) (q_goal - q)``, may vanish while the approach ends far away; it serves as
    an estimate only.)
    """
    return q_goal - approach(path, path.q0.copy(), q_goal)[0]


def ring_steps(radius: float, count: int, step: float = STEP) -> int:
    """Steps of :func:`ring` (its points less one)."""
    out, per = _ring_points(radius, step)
    return 2 * out + count * per


def ring(radius: float, sign: float, count: int, step: float = STEP) -> np.ndarray:
    """Input positions (N, 2) rad: out to ``(radius, 0)``, round the circle ``count`` times, back.

    The circle about the origin turns anticlockwise for ``sign`` = +1 and encloses
    ``count pi radius^2`` in all; the way out and the way back retrace each other. Points
    at most ``step`` apart (at least :data:`PROBE_STEPS` on the circle).
    """
    out, per = _ring_points(radius, step)
    theta = sign * np.linspace(0.0, 2.0 * np.pi * count, per * count + 1)
    radial = np.linspace(0.0, radius, out + 1)
    return np.concatenate([
        np.column_stack([radial, np.zeros_like(radial)]),
        radius * np.column_stack([np.cos(theta[1:]), np.sin(theta[1:])]),
        np.column_stack([radial[-2::-1], np.zeros(out)]),
    ])


def loops(path, Q: np.ndarray, E: np.ndarray, plane: tuple[int, int], U: np.ndarray
          ) -> np.ndarray:
    """Knots (N - 1, L, n) of the input path ``U`` (N, 2) rad from each of ``Q`` (L, n).

    The inputs ``U`` (e.g. :func:`ring`) are coordinates in the plane ``(a, b)`` of the
    bases ``E`` (L, n, k); the joints follow ``X dU``, reactionless step by step
    (:func:`reactionless_steps`).
    """
    a, b = plane
    dU = np.diff(U, axis=0)
    out = np.empty((len(dU), *Q.shape))
    for i, (da, db) in enumerate(dU):
        Q = Q + reactionless_steps(path, Q, da * E[:, :, a] + db * E[:, :, b])
        out[i] = Q
    return out


def planes(k: int) -> list[tuple[int, int]]:
    """The input planes ``(a, b)``, ``a < b < k``."""
    return [(a, b) for a in range(k) for b in range(a + 1, k)]


def loop_effects(path, Q: np.ndarray) -> np.ndarray:
    """Missing motion per unit area (L, m, planes) of small loops at ``Q`` (L, n), rad/rad^2.

    One :func:`ring` of :data:`PROBE_RADIUS` per plane of :func:`null_basis`, measured by
    :func:`normal_rows` at its start: ``R [X_a, X_b]`` to first order.
    """
    E = null_basis(path, Q)
    R = normal_rows(path, Q)
    area = np.pi * PROBE_RADIUS ** 2
    U = ring(PROBE_RADIUS, 1.0, 1)
    cols = [np.einsum("kij,kj->ki", R, loops(path, Q, E, p, U)[-1] - Q) / area
            for p in planes(E.shape[2])]
    return np.stack(cols, axis=-1)


@dataclass
class Gait:
    """A gait: approach ``site``, loop there, approach ``goal``.

    Attributes
    ----------
    site, goal : ndarray (n,)
        Joint angles, rad: where the loops are made; the goal configuration (the
        end-effector on the target).
    areas : ndarray (planes,)
        Signed input area per plane, rad^2 (anticlockwise positive): the first estimate.
    radius : float
        Largest loop radius in the inputs, rad (the room at the site): a plane's area is
        made by as many loops of at most this radius as it needs (:meth:`counts_for`).
    """

    site: np.ndarray
    goal: np.ndarray
    areas: np.ndarray
    radius: float

    def counts_for(self, areas: np.ndarray) -> list[int]:
        """Loops per plane for ``areas`` (planes,) rad^2: each within :attr:`radius`."""
        limit = np.pi * self.radius ** 2
        return [int(np.ceil(abs(a) / limit - 1e-12)) if a != 0.0 else 0 for a in areas]

    @property
    def counts(self) -> list[int]:
        """Loops per plane for the first estimate's areas."""
        return self.counts_for(self.areas)

    def knots_estimate(self, areas: np.ndarray | None = None) -> int:
        """Knots the loops of ``areas`` (default: the first estimate's) take.

        The approaches are left out.
        """
        areas = self.areas if areas is None else areas
        total = 0
        for area, count in zip(areas, self.counts_for(areas), strict=True):
            if count:
                r = np.sqrt(abs(area) / count / np.pi)
                total += ring_steps(r, count)
        return total


def loop_at(path, q: np.ndarray, areas: np.ndarray, counts: list[int]
            ) -> tuple[np.ndarray, list]:
    """Loops at ``q`` (n,) rad: ``counts`` loops of equal radius per plane, ``areas`` in all.

    The planes are those of the null basis at ``q``, carried from one plane's loops to the
    next (projected at the current joints, signs kept). Returns the end (n,) and the knots
    after ``q``, a list of (n,).
    """
    E = null_basis(path, q[None])
    knots: list = []
    for plane, area, count in zip(planes(E.shape[2]), areas, counts, strict=True):
        if count == 0 or area == 0.0:
            continue
        F, T = np.linalg.qr(null_space_projector(coupling(path, q)[0]) @ E[0])
        E = (F * np.sign(np.diag(T)))[None]
        U = ring(np.sqrt(abs(area) / count / np.pi), np.sign(area), count)
        knots.extend(loops(path, q[None], E, plane, U)[:, 0])
        q = knots[-1]
    return q, knots


def walk(path, gait: Gait, areas: np.ndarray, counts: list[int] | None = None
         ) -> tuple[np.ndarray, np.ndarray]:
    """Run ``gait`` with ``areas``: knots (K, n) rad and the way left to its goal (n,).

    Each plane's area is made by ``counts`` loops of equal radius (default
    :meth:`Gait.counts_for` of ``areas``), by :func:`loop_at`.

    As in :func:`missing_motion`: the final approach ends where the way left is normal to
    the distribution, its norm the distance to the goal.
    """
    q, knots = approach(path, path.q0.copy(), gait.site)
    q, looped = loop_at(path, q, areas, gait.counts_for(areas) if counts is None else counts)
    knots.extend(looped)
    q, tail = approach(path, q, gait.goal)
    knots.extend(tail)
    return np.array(knots), gait.goal - q


def steer(path, rng: np.random.Generator, solve_goal, *,
          sites: int, goals: int, tries: int, max_knots: int, say=None,
          spent=lambda: False) -> np.ndarray | None:
    """Knots (K, n) rad of a reactionless gait to a goal configuration, or None.

    :func:`gait_candidates` ranked, then :func:`solve_cheapest` on those within
    ``max_knots``: up to ``tries`` solved by Newton on the areas. ``say(str)`` reports each
    gait tried; once ``spent()`` is true no gait is begun (nor a Newton iteration of one)
    and None is returned.
    """
    candidates = gait_candidates(path, rng, solve_goal, sites=sites, goals=goals, say=say)
    return solve_cheapest(candidates, path, tries, max_knots, say, spent)


def _draw(path, rng: np.random.Generator, scale: float) -> np.ndarray:
    """A random configuration (n,) rad.

    Limited joints within ``scale`` of their half-range about the range's centre, the
    others within pi of the start.
    """
    return np.where(path.limited, path.centre + scale * path.half * rng.uniform(-1, 1, path.n),
                    path.q0 + rng.uniform(-np.pi, np.pi, path.n))


def gait_candidates(path, rng: np.random.Generator, solve_goal, *, sites: int, goals: int,
                    say=None) -> list[tuple[int, Gait]]:
    """Site-goal pairs ``(knots estimate, gait)``, the cheapest first (possibly none).

    ``sites`` random sites (each where the approach from the start to a random draw ends,
    the approach within the limits) and ``goals`` goal configurations (the first nearest
    the start; ``solve_goal(q)`` the goal configuration nearest ``q``, None where none is
    found: left out) are paired; the pairs are ranked by the knots their loops need
    (estimated from :func:`loop_effects`; pairs whose areas exceed :data:`AREA_BOUND` are
    left out). ``say(str)`` reports where there is no goal or no site.
    """
    goal_configs = [g for g in (solve_goal(path.q0 if i == 0 else _draw(path, rng, 1.0))
                                for i in range(goals))
                    if g is not None]
    if not goal_configs:
        if say is not None:
            say("capture loop gaits: no goal configuration found")
        return []
    missing = [missing_motion(path, g) for g in goal_configs]
    # a site is where the approach to a drawn configuration ends: there the loops are made
    legs = [approach(path, path.q0.copy(), _draw(path, rng, SITE_SPREAD)) for _ in range(sites)]
    # the way there is every gait's first leg: it, too, must keep within the limits
    S = np.array([q for q, knots in legs if within(path, np.vstack([q[None], *knots]))])
    if len(S) == 0:
        if say is not None:
            say("capture loop gaits: no site within the joint limits")
        return []
    effects = loop_effects(path, S)
    lo, hi = path.bounds(CLEARANCE)
    room = np.min(np.minimum(S - lo, hi - S), axis=1)  # inf where no joint is limited
    radius = np.minimum(LOOP_RADIUS, 0.9 * room)
    # the estimate of what the loops must make: the way left normal at each goal
    normal = [normal_rows(path, g[None])[0] @ r for g, r in zip(goal_configs, missing, strict=True)]
    candidates = []
    for i, site in enumerate(S):
        pinv = np.linalg.pinv(effects[i], rcond=1e-6)
        for g, r in zip(goal_configs, normal, strict=True):
            areas = pinv @ r
            if not np.all(np.isfinite(areas)) or np.abs(areas).max() > AREA_BOUND:
                continue
            gait = Gait(site, g, areas, float(radius[i]))
            candidates.append((gait.knots_estimate(), gait))
    candidates.sort(key=lambda c: c[0])
    if not candidates and say is not None:
        say(f"capture loop gaits: none (every pair's areas beyond {AREA_BOUND:.0e} rad^2)")
    return candidates


def solve_cheapest(candidates: list, path, tries: int, max_knots: int, say=None,
                   spent=lambda: False) -> np.ndarray | None:
    """Newton on the cheapest of :func:`gait_candidates`' pairs within ``max_knots``.

    Returns the knots (K, n) rad of the first gait whose way left falls below
    :data:`RESIDUAL_TOL`, or None. A pair whose gait, walked with the estimated areas,
    leaves the joint limits (the approaches go straight through them) is passed over
    without counting as a try, up to :data:`SCREENED_PAIRS` times ``tries`` pairs walked
    in all.
    """
    if say is not None and candidates and candidates[0][0] > max_knots:
        say(f"capture loop gaits: none within {max_knots} knots (the cheapest about "
            f"{candidates[0][0]} knots)")
    candidates = [c for c in candidates if c[0] <= max_knots]
    tried = skipped = 0
    for estimate, gait in candidates[: SCREENED_PAIRS * tries]:
        if spent() or tried >= tries:
            return None
        first = walk(path, gait, gait.areas)
        if not within(path, first[0]):
            skipped += 1
            continue
        tried += 1
        knots = newton(path, gait, max_knots, spent, first=first)
        if say is not None:
            say(f"capture loop gait ({sum(gait.counts)} loops, about {estimate} knots): "
                f"{'found' if knots is not None else 'not found'}")
        if knots is not None:
            return knots
    if say is not None and skipped and not tried:
        say(f"capture loop gaits: the {skipped} cheapest leave the joint limits")
    return None


def newton(path, gait: Gait, max_knots: int, spent=lambda: False,
           first: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray | None:
    """Areas that close ``gait`` on its goal: knots (K, n) rad, or None.

    Gauss-Newton on the way left to the goal (n,) over the areas (planes,): a
    finite-difference Jacobian, then Broyden's updates; the minimum-norm step, its
    directions of singular values below :data:`STEP_RCOND` of the largest left out, at most
    the largest area (at least 1 rad^2) long, halved up to :data:`BACKTRACKS` times until
    the way left shortens (a fresh Jacobian when it does not). Gives up when the way left
    has not halved in :data:`STALL_CHECK` iterations, or does not shorten along a fresh
    Jacobian's step; a gait whose knots do not stay :func:`within` the limits is refused;
    once ``spent()`` is true, gives up too. ``first``: the walk of ``gait`` with its own
    areas, where it was made already.
    """
    areas = np.asarray(gait.areas, dtype=float).copy()
    knots, r = first if first is not None else walk(path, gait, areas)
    first, J, fresh = np.linalg.norm(r), None, False
    for iteration in range(NEWTON_ITERATIONS):
        if np.linalg.norm(r) < RESIDUAL_TOL:
            return knots if len(knots) <= max_knots and within(path, knots) else None
        if len(knots) > max_knots or not np.all(np.isfinite(r)):
            return None
        if iteration >= STALL_CHECK and np.linalg.norm(r) > 0.5 * first:
            return None  # not converging: the estimate was too far off
        if spent():
            return None
        if J is None:
            J, fresh = np.empty((len(r), len(areas))), True
            # kept (a loop more or less is no derivative), one at least where an area is 0
            counts = [max(1, count) for count in gait.counts_for(areas)]
            for j in range(len(areas)):
                h = 1e-3 * max(1.0, abs(areas[j]))
                shifted = areas.copy()
                shifted[j] += h
                J[:, j] = (walk(path, gait, shifted, counts)[1] - r) / h
        step = -np.linalg.lstsq(J, r, rcond=STEP_RCOND)[0]
        longest = max(1.0, np.abs(areas).max())
        if np.abs(step).max() > longest:
            step *= longest / np.abs(step).max()
        for _ in range(BACKTRACKS + 1):
            if gait.knots_estimate(areas + step) > max_knots:  # loops past the budget
                step = 0.5 * step
                continue
            knots_new, r_new = walk(path, gait, areas + step)
            if np.linalg.norm(r_new) < np.linalg.norm(r) or len(knots_new) > max_knots:
                break
            step = 0.5 * step
        else:
            if fresh:
                return None  # no descent along a fresh Jacobian's step
            J = None
            continue
        J = J + np.outer(r_new - r - J @ step, step) / max(step @ step, 1e-300)
        areas, knots, r, fresh = areas + step, knots_new, r_new, False
    closed = np.linalg.norm(r) < RESIDUAL_TOL and len(knots) <= max_knots
    return knots if closed and within(path, knots) else None


@dataclass(frozen=True)
class StagedGait:
    """What :func:`steer_in_stages` made.

    Attributes
    ----------
    knots : ndarray (K, n) or None
        The gait's knots, rad, where it closed on the goal configuration (None otherwise).
        With ``realize``, each stage's knots from where the last stage's law ended.
    stages : int
        Stages walked.
    left : float
        The way left to the goal configuration where the stages stopped, rad.
    pieces : tuple
        With ``realize``: what it returned for each stage, in order (the first approach
        first), where the gait closed (empty otherwise).
    """

    knots: np.ndarray | None
    stages: int
    left: float
    pieces: tuple = ()


def steer_in_stages(path, rng: np.random.Generator, q_goal: np.ndarray, *, max_knots: int,
                    spent=lambda: False, say=None, realize=None) -> StagedGait:
    """A reactionless gait to ``q_goal`` (n,) rad closed stage by stage: a :class:`StagedGait`.

    From the end of the approach of ``q_goal``, each stage reaches :data:`STAGE_SITES` sites
    from it (each the end of an approach from it towards a random draw, as in
    :func:`gait_candidates`; the end itself is one), sizes each site's areas by
    :func:`loop_effects` for the way left normal there, at most :data:`STAGE_LOOPS` loops
    of the site's radius (the rest is a later stage's), and ranks the sites by the knots
    per unit of the way they would close (the way to the site and back counted). The
    :data:`STAGE_TRIES` cheapest are walked (to the site, the loops, the approach of
    ``q_goal``), each with its areas and then with shares of them (:data:`STAGE_SHARES`),
    until one shortens the way left within the limits: that is the stage. Done when the way
    left is below :data:`RESIDUAL_TOL`; given up (the first approach leaving the limits
    too) after :data:`STAGE_FAILS` stages in a row that
    shorten nothing, beyond ``max_knots`` knots, or once ``spent()`` is true. ``say(str)``
    reports the outcome.

    ``realize(q, knots)``: ``knots`` (K + 1, n) rad a stage's, ``q`` = ``knots[0]`` where
    the last stage's law ended; returns ``(end, piece)``, the configuration (n,) rad the
    law along them ends at and what the gait keeps of it, or None where that law does not
    follow them (it leaves the limits). A stage is then taken where its law's end shortens
    the way left, and the next stage starts there.
    """
    q, knots = approach(path, path.q0.copy(), q_goal)
    lo, hi = path.bounds(CLEARANCE)
    fails, stages, pieces = 0, 0, []
    first_within = within(path, np.array(knots + [q]))  # each stage's own knots are checked
    if first_within and realize is not None and knots:
        realized = realize(path.q0, np.vstack([path.q0[None], *knots]))
        first_within = realized is not None
        if first_within:
            q = realized[0]
            pieces.append(realized[1])
    while first_within and len(knots) <= max_knots and not spent():
        r = q_goal - q
        left = float(np.linalg.norm(r))
        if left < RESIDUAL_TOL:
            if say is not None:
                say(f"capture loop gait in {stages} stages: found, {len(knots)} knots")
            return StagedGait(np.array(knots), stages, left, tuple(pieces))
        legs = [(q, [])] + [approach(path, q.copy(), _draw(path, rng, SITE_SPREAD))
                            for _ in range(STAGE_SITES)]
        legs = [(s, leg) for s, leg in legs if within(path, np.vstack([s[None], *leg]))]
        S = np.array([s for s, _ in legs])
        effects = loop_effects(path, S)
        radius = np.minimum(LOOP_RADIUS, 0.9 * np.min(np.minimum(S - lo, hi - S), axis=1))
        normal = normal_rows(path, S) @ r  # the way left, normal at each site
        ranked = []
        for i, (site, leg) in enumerate(legs):
            areas = np.linalg.pinv(effects[i], rcond=1e-6) @ normal[i]
            if not np.all(np.isfinite(areas)) or not np.any(areas) or radius[i] <= 0.0:
                continue
            share = min(1.0, STAGE_LOOPS * np.pi * radius[i] ** 2 / np.abs(areas).max())
            gait = Gait(site, q_goal, share * areas, float(radius[i]))
            ranked.append(((gait.knots_estimate() + 2 * len(leg)) / share, i, gait))
        ranked.sort(key=lambda c: c[0])
        for (_, i, gait), share in product(ranked[:STAGE_TRIES], STAGE_SHARES):
            areas = share * gait.areas
            end, looped = loop_at(path, gait.site, areas, gait.counts_for(areas))
            end, tail = approach(path, end, q_goal)
            stage = list(legs[i][1]) + looped + tail
            if not (np.linalg.norm(q_goal - end) < left and within(path, np.array(stage))):
                continue
            if realize is not None:
                realized = realize(q, np.vstack([q[None], *stage]))
                if realized is None or not np.linalg.norm(q_goal - realized[0]) < left:
                    continue
                end = realized[0]
                pieces.append(realized[1])
            knots, q, fails = knots + stage, end, 0
            break
        else:
            fails += 1
            if fails >= STAGE_FAILS:
                break
        stages += 1
    if say is not None:
        say(f"capture loop gait in stages: not found ({stages} stages, {len(knots)} knots, "
            f"{np.linalg.norm(q_goal - q):.2g} rad left)")
    return StagedGait(None, stages, float(np.linalg.norm(q_goal - q)))


def within(path, knots: np.ndarray) -> bool:
    """Whether every knot (K, n) rad keeps :data:`CLEARANCE` inside the path's limits.

    The path's limits are the joint limits less the plan's margin; the clearance leaves
    room for the law's corrections about the polished path (a plan stops at those limits).
    """
    lo, hi = path.bounds(CLEARANCE)
    return bool(np.all((knots > lo) & (knots < hi)))

