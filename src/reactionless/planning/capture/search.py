"""The search for a reactionless path to the target (:func:`search_path`, :class:`_Search`).

Routes, in order, each within the search's (or the continuation's) budget of evaluated
configurations: the seeded starts solved and refined, the joint path along a solved path,
loop gaits (:mod:`reactionless.planning.gaits`), the residual homotopy of the joint-space
line and the continuation in the target; a law that ends near the target is followed by
the approach or by a follow-up search from its end. The closest path found is kept where
none gets there.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.interpolate import make_interp_spline

from reactionless.planning.base import RunContext
from reactionless.planning.capture.laws import (
    PathLaw,
    PiecewiseLaw,
    anchored_law,
    approach_law,
    approach_radius,
    line_turn,
    path_law,
    profile_followed,
    profile_miss,
    profile_turn,
    staged_law,
)
from reactionless.planning.capture.params import (
    PATH_CLEARANCE,
    CaptureParams,
)
from reactionless.planning.capture.transcription import (
    CONTINUATION_LONGEST_STEP,
    CONTINUATION_REFINE_STEP,
    COUPLING_TOL,
    DEFAULT_ITERATIONS,
    Transcription,
    gait_goal,
    initial_paths,
    unrefined_jump,
)
from reactionless.planning.gaits import gait_candidates, planes, solve_cheapest, steer_in_stages
from reactionless.planning.reference import Reference

# and at most this share of what the straight joint line to the path's end turns the base
# (a motion that ignores eq. 3, as GJM's: on a target so near that the line turns the base
# by 1e-3 rad, 1e-5 rad would be only a hundredth of it)
JOINT_PATH_SHARE = 1e-3
# A law that ends off the target within FOLLOW_UP_RADIUS (times the reach), where the
# approach does not get there, is followed by a search from its end (a follow-up) with
# FOLLOW_UP_SHARE of the search's budget: on 6-joint arms a solved 192-step path's law
# drifted 6.8 cm (no self-motion to absorb what the midpoint rule leaves between the
# knots), and a short path from where it ended planned to 0.9 mm
FOLLOW_UP_RADIUS, FOLLOW_UP_SHARE = 0.25, 0.1
# a law that leaves the stops by e (drifting off a path along a limit) is tried on its
# path polished again CLEARANCE_FACTOR e farther from them (the 6.8 cm law above left
# them by 0.040 rad; with its path 0.095 rad farther in it stayed 0.026 rad inside)
CLEARANCE_FACTOR = 2.5
GAIT_PROBES = 192  # probe rings of the loop gaits' sites: 192 / planes sites
GAIT_GOALS = 8  # goal configurations paired with them
REFINE_FACTOR = 4  # a solved path whose law misses is solved again on this many times the steps
POLISH_ITERATIONS = 400  # at most, polishing a path on finer steps (it stops when it stalls)
RESCUE_FACTORS = (1, 2, 4)  # an unsolved start is polished again on these many times its steps
MAX_KNOTS = 768  # steps of the finest transcription
# A start's solved path that runs within BOUND_HELD_RAD of a joint's bounds on more than
# BOUND_HELD_SHARE of its knots is held by the bounds, not by the reactionless flow: its law,
# which does not see them, leaves it at once, and finer steps keep the contact. On an arm with
# self-motion such a start is refined only after the homotopy and the continuation. Logged on
# seeded far sets (benchmarks/PROFILES.md): on the Panda and the xArm 7 on a bus such starts
# (0.33-0.73 of their knots held, 1-5 joints) were refined to 768 steps in 12-34 s each and
# their laws stayed 0.4-0.74 m off, where the homotopy then captured; the refinements that
# got there (satellite-7dof, random 7-joint arms) started from paths held on 0-0.27
BOUND_HELD_RAD, BOUND_HELD_SHARE = 0.01, 0.3
GAIT_MAX_KNOTS = 4096  # steps of the longest loop gait
# share of staged_gait_budget after which the stages are given up where the way they closed
# so far projects beyond it: every gait that closed with the 3 million of before still
# closes before the rule applies (the 6-joint far gait of random6-s1601 within 1.4
# million), the Kinova's seed 0 far gaits close within 9 million past it, and stalls whose
# way projects beyond (anthro6-850kg's seed 0 far case 3: 1.4e7) stop at 3 million
STAGED_PROJECTION_SHARE = 1 / 3
# A law is run in pieces (anchored_law) on at most this many steps: each piece polishes the
# whole rest of the path, so the cost grows as the steps squared (about 170 s on 6 860)
MAX_ANCHORED_STEPS = GAIT_MAX_KNOTS
# The target's continuation (_Search.continued): the resting path is carried to the target
# in steps of the way (a first step of CONTINUATION_STEP, grown by CONTINUATION_GROWTH after
# each solved one up to CONTINUATION_MAX_STEP, halved after a failed one, given up below
# CONTINUATION_MIN_STEP, once with plain steps, then with corrected ones: see
# CONTINUATION_PLAIN), each solved by Levenberg-Marquardt from the last, to
# CONTINUATION_MISS m and a coupling residual of
# CONTINUATION_COUPLING rad; a path with a step longer than CONTINUATION_REFINE_STEP rad
# goes on from its spline on twice the steps (up to MAX_KNOTS). On random 7-joint arms it
# reached targets that no start or gait did (a 31 rad path on 768 steps, its law 0.7 mm
# off), and stalled at 0.02-0.7 of the way on 6-joint arms (benchmarks/PROFILES.md). Its
# steps take 25-30 iterations where they solve; at 30 a step that needed a few more was
# halved and solved again, and on long paths the way crept on in steps of a thousandth;
# 120 (the iteration stops earlier where it stalls, STALL_ITERATIONS) reached a 7-joint
# target in 63 s where 30 stalled at 73 % of the way after its 15 million configurations
CONTINUATION_STEP, CONTINUATION_GROWTH, CONTINUATION_MAX_STEP = 0.05, 1.5, 0.2
# The least step of the way, a thousandth: with corrected steps, those that solve on the
# long paths that reach their targets are 0.006 of the way or more, while a path stuck at a
# fold goes on in steps of 1e-4 .. 5e-4 until its budget is spent
CONTINUATION_MIN_STEP = 1e-3
# (iterations, corrections) of a step: plain first, corrected once plain steps fall below
# CONTINUATION_MIN_STEP. Corrections of each Levenberg-Marquardt step (Transcription.descend):
# the long paths' steps creep at a damping the curved solution set holds up; on a 7-joint
# case 6 corrections reached 85 % of the way where none reached 62 %, with as many
# configurations evaluated, and halved the time of a case that got there (63 -> 34 s). The
# plain steps first: where they get there their paths differ, and on the UR5 their law
# ended on the target where the corrected steps' ended 0.17 m off
CONTINUATION_PLAIN, CONTINUATION_CORRECTED = (30, 0), (120, 6)
CONTINUATION_MISS, CONTINUATION_COUPLING = 1e-6, 1e-9
# rad: the residual homotopy (_Search.homotopy) splits its longer steps in two. Its paths
# need knots where they move, first near the start: on the Panda, doubling every step took
# the way to 64 % (the first steps 0.4 rad, the median 0.004), splitting to 78 %, and on a
# random 6-joint arm 94 % -> 99 % with the same 15 million configurations
HOMOTOPY_SPLIT_STEP = 0.5 * CONTINUATION_REFINE_STEP
# Steps of the residual homotopy's finest path. Its loops grow as lambda goes to 1 (a Panda
# case's path 67 rad long on 732 steps at 78 % of the way, 102 rad at the target): at
# MAX_KNOTS its steps solved (coupling 1e-16) but came out longer than
# CONTINUATION_LONGEST_STEP and were refused, and the homotopy stopped there; with twice
# the steps it got there (21 million configurations), and a 7-joint case the continuation
# in the target took 141 s to capture came out on 867 steps in 10 million
HOMOTOPY_MAX_KNOTS = 2 * MAX_KNOTS


def replan_params(params: CaptureParams, share: float) -> CaptureParams:
    """A later search's parameters: ``share`` of the budget, no loop gaits, no continuation.

    The share is kept within [:data:`FOLLOW_UP_SHARE`, 1].
    """
    share = min(max(share, FOLLOW_UP_SHARE), 1.0)
    return params.model_copy(update={
        "search_budget": max(1, int(share * params.search_budget)), "gaits": 0,
        "continuation_budget": 0})


@dataclass(frozen=True)
class SearchOutcome:
    """What :func:`search_path` found.

    Attributes
    ----------
    knots : ndarray (K + 1, n)
        The path's knot angles, rad, the start first.
    law : PathLaw
    miss : float
        Distance of the law's end (or its approach's) from the goal, m.
    profile : Reference
        The law integrated in ``s`` (:meth:`PathLaw.profile`).
    starts_tried : int
        Starts tried, gaits and a continuation that got there included.
    evaluations : int
        Configurations evaluated, counted against ``search_budget``.
    continuation_evaluations : int
        Configurations the continuation evaluated (against ``continuation_budget``).
    gait_knots : int or None
        The cheapest loop gait's estimated steps, where gaits were ranked (None: none was):
        beyond :data:`GAIT_MAX_KNOTS` none is solved.
    staged_left : float or None
        The way left to the goal configuration, rad, where the loop gait closed in stages
        stopped (below :data:`~reactionless.planning.gaits.RESIDUAL_TOL` where it
        closed; None where it was not tried).
    staged_budget_spent : bool
        Whether the loop gait closed in stages stopped short for want of
        ``staged_gait_budget``.
    staged_projection : float or None
        Where that was foreseen (:func:`staged_projection`): the configurations the whole
        way would have taken at the rate the stages closed it.
    """

    knots: np.ndarray
    law: PathLaw
    miss: float
    profile: Reference
    starts_tried: int
    evaluations: int
    continuation_evaluations: int
    gait_knots: int | None = None
    staged_left: float | None = None
    staged_budget_spent: bool = False
    staged_projection: float | None = None


def follow_up_params(params: CaptureParams) -> CaptureParams:
    """A follow-up search's parameters: :data:`FOLLOW_UP_SHARE` of the budget, as a re-plan's."""
    return replan_params(params, FOLLOW_UP_SHARE)


def search_path(path: Transcription, goal: np.ndarray, params: CaptureParams,
                ctx: RunContext | None = None, *, follow_up: bool = True
                ) -> SearchOutcome:
    """A reactionless path to ``goal``.

    Levenberg-Marquardt (:meth:`Transcription.solve`) from the starts of
    :func:`initial_paths` in turn (seeded by ``params.seed``), a start it leaves unsolved
    polished again on its own and finer steps (:meth:`_Search.rescue`); a solved
    transcription's law is integrated in ``s`` (:meth:`_Search.profile`: the end-effector
    law, or the joints' law where that one misses). Where that law misses the goal by
    ``capture_tolerance / 10`` or more (the midpoint rule's residual between the knots adds
    up along a long path), the path is solved again on :data:`REFINE_FACTOR` times the
    steps, from its own spline (:meth:`Transcription.polish`), up to :data:`MAX_KNOTS`
    steps, each start within its share of ``search_budget`` (:meth:`_Search.settle`).
    When no start gives a law within ``capture_tolerance / 10``, the joints run
    along the closest solved path within ``max_base_turn`` (:meth:`_Search.fall_back`;
    on an arm with self-motion after the homotopy and the continuation below);
    where that does not get there either, loop gaits
    (:func:`reactionless.planning.gaits.steer`, ``params.gaits`` of them at most) give
    knots that :meth:`Transcription.polish` makes exact: the loops make the motion the
    null space does not contain. Where those do not get there either, the joint-space
    line's residual homotopy and the resting path's continuation in the target
    (:meth:`_Search.continuation`, within ``continuation_budget``) give a path polished
    exact (on an arm with self-motion, :attr:`Transcription.self_motion`, these come
    before the gaits, and a start whose path is held by the joint bounds, :func:`bound_held`,
    is refined only after them: :meth:`_Search.refine_deferred`). Where none of those gets
    there, a loop gait closed in stages (:meth:`_Search.staged_gait`, up to
    ``staged_gait_steps`` steps) is the last resort. A law that ends off the goal, near it,
    where the approach does not get there, is followed by a search from its end
    (:meth:`_Search.followed_up`, with ``follow_up``; once its refinements do not get
    there), whose miss is then the plan's: the
    run plans again from the tracked state (:func:`_replan_stages`). The first path whose
    plan ends within ``capture_tolerance / 10`` is kept; the closest otherwise.

    Returns a :class:`SearchOutcome`.
    """
    search = _Search(path, goal, params, follow_up)
    for attempt in range(params.restarts + 1):
        if attempt > 0 and search.spent():
            break  # the first start always runs
        if search.start(attempt, ctx):
            break

    started = search.best  # the starts' closest, before a carried path can replace it

    def joint_path() -> None:
        if not search.found:
            search.fall_back(ctx, started)

    def held_starts() -> None:
        nonlocal started
        refined = search.refine_deferred(ctx)
        if refined is not None and (started is None or refined[0] < started[0]):
            started = refined

    def gaits() -> None:
        if params.gaits > 0 and not search.found and not search.spent():
            search.gait(ctx)

    def carried() -> None:
        if params.continuation_budget > 0 and not search.found:
            search.continuation(ctx)  # its own budget: run where the starts spent theirs

    # on arms with self-motion the homotopy and the continuation come first: there they
    # get where the gaits' Newton does not close, and where the joint path, which turns the
    # base, seldom gets there (benchmarks/PROFILES.md)
    for route in ((carried, held_starts, joint_path, gaits) if path.self_motion
                  else (joint_path, gaits, carried)):
        route()
    search.staged_gait(ctx)  # the last resort: long, but it closes where the others stall
    if search.spent() and ctx is not None:
        ctx.say(f"capture search: its budget of {params.search_budget} configurations is "
                f"spent ({search.evaluated()} evaluated)")
    _, Q, law, miss, ref = search.best
    if ref is None:  # no start solved: the closest law, run as it is
        law, miss, ref = search.profile(law)
    Q = law.spline(np.linspace(0.0, 1.0, len(law.spline.c)))  # a cleared path's knots
    return SearchOutcome(Q, law, miss, ref, search.tried, search.evaluated(),
                         search.continuation_evaluations, search.gait_knots,
                         search.staged_left, search.staged_budget_spent,
                         search.staged_projection)


def staged_projection(used: float, first: float, left: float) -> float:
    """Configurations a gait in stages would take in all at the rate it has closed the way.

    ``used`` configurations so far closed the way left from ``first`` (rad, where the
    first approach ended) to ``left``: the whole way at that rate is ``used * first /
    (first - left)`` (inf where it closed nothing).
    """
    closed = first - left
    return used * first / closed if closed > 0 else float("inf")


def bound_held(path: Transcription, Q: np.ndarray) -> float:
    """Share of the knots ``Q`` (K + 1, n) rad within :data:`BOUND_HELD_RAD` of ``path``'s bounds.

    A knot counts where any joint is that close to its lower or upper bound.
    """
    gap = np.minimum(Q - path.lower, path.upper - Q)
    return float((gap < BOUND_HELD_RAD).any(axis=1).mean())


def refinement(knots: int, gait: bool = False) -> int:
    """How many times the steps of a path on ``knots`` steps are refined: 1 for none.

    :data:`REFINE_FACTOR`, or 2, up to :data:`MAX_KNOTS` steps; beyond, a loop gait's path
    (``gait``) is refined twice up to twice :data:`GAIT_MAX_KNOTS`, a transcription's not
    at all (its law already had :data:`MAX_KNOTS` steps to follow).
    """
    if knots * REFINE_FACTOR <= MAX_KNOTS:
        return REFINE_FACTOR
    if knots * 2 <= MAX_KNOTS:
        return 2
    return 2 if gait and knots * 2 <= 2 * GAIT_MAX_KNOTS else 1


class _Search:
    """The state of :func:`search_path`: the best path so far and what it took."""

    def __init__(self, path: Transcription, goal: np.ndarray, params: CaptureParams,
                 follow_up: bool = True):
        self.path, self.goal, self.params, self.follow_up = path, goal, params, follow_up
        self.rng = np.random.default_rng(params.seed)
        self.tol = params.capture_tolerance / 1000.0
        self.enough = params.capture_tolerance / 10.0
        self.best, self.evaluations, self.tried = None, 0, 0
        self.gait_knots: int | None = None  # the cheapest loop gait's estimated knots
        self.staged_left: float | None = None  # rad, where the gait in stages stopped
        self.staged_budget_spent = False  # it stopped for want of staged_gait_budget
        # configurations the stages would have taken at the rate they closed the way, where
        # that projection (beyond the budget) stopped them
        self.staged_projection: float | None = None
        # starts held by the joint bounds, refined after the carried paths: (transcription,
        # knots, (law, miss, profile) of their unrefined path)
        self.deferred: list[tuple] = []
        self.found = False  # a solved path whose plan ends within `enough` is kept
        self.continuation_evaluations = 0  # the continuation's, apart from the budget's count
        path.spent = self.spent

    def evaluated(self) -> int:
        """Configurations evaluated so far: the base transcription's and its refinements'."""
        return self.path.evaluations + self.evaluations

    def spent(self, active: Transcription | None = None) -> bool:
        """Whether the search has evaluated its ``search_budget`` of configurations.

        ``active``: a refined transcription being solved (its evaluations not yet added).
        """
        extra = active.evaluations if active is not None and active is not self.path else 0
        return self.evaluated() + extra >= self.params.search_budget

    def profile(self, law: PathLaw, solved: bool = False, follow: bool = True
                ) -> tuple[PathLaw, float, Reference]:
        """The law in ``s``, the miss (m) of the plan it makes and its profile.

        The law that follows the end-effector first; where it misses by
        ``capture_tolerance / 10`` or more, the one that holds the joints on the path
        (``hold_joints``, :class:`PathLaw`), and the closer of the two. A miss is at least
        ``capture_tolerance / 10`` (never good enough) where the profile ended early
        (:meth:`PathLaw.profile`) or crosses the plan's stops (the joint limits less the
        margin: the path's bounds widened by :data:`PATH_CLEARANCE`). Where the closer law
        ends within :data:`APPROACH_RADIUS` (times the reach) but not within
        ``capture_tolerance / 10``, the miss is that of the approach from its end
        (:func:`approach_law`) when it comes closer: the plan's end-effector is taken the
        rest of the way there without turning the base. Where neither gets there and the
        law's path is ``solved`` (exact, on the target), the end-effector law run in pieces
        (:func:`anchored_law`, its configurations counted in the search's) is taken if it
        does (on at most :data:`MAX_ANCHORED_STEPS` steps); else, with ``follow``, a
        follow-up (:meth:`followed_up`).
        """
        best, kin = None, self.path.kin
        lower, upper = self.path.bounds(-PATH_CLEARANCE)
        judged = self.judged
        for variant in (law, replace(law, hold_joints=True)):
            ref = variant.profile(kin, self.path.y0, self.params.samples)
            miss = judged(ref)
            if best is None or miss < best[1]:
                best = (variant, miss, ref)
            if miss < self.enough:
                break
        if (solved and best[1] >= self.enough and not isinstance(law, PiecewiseLaw)
                and len(law.spline.c) - 1 <= MAX_ANCHORED_STEPS):
            anchored, evaluations = anchored_law(self.path, law, self.goal, self.params.samples,
                                                 self.tol)
            self.evaluations += evaluations
            if anchored is not None and (miss := judged(anchored.stored)) < self.enough:
                return anchored, miss, anchored.stored
        if follow and self.follow_up and best[1] >= self.enough:
            best = self.followed_up(*best, lower, upper)
        return best

    def followed_up(self, law: PathLaw, miss: float, ref: Reference, lower: np.ndarray,
                    upper: np.ndarray) -> tuple[PathLaw, float, Reference]:
        """The law, with the miss (m) of a follow-up search from its end where that is closer.

        A law whose profile ``ref`` leaves the stops (``lower``, ``upper`` (n,) rad) is
        replaced by the law of its path kept farther from them (:meth:`cleared`). Tried
        where the law ends within :data:`FOLLOW_UP_RADIUS` (times the reach) of the
        target: a search of the same kind from there (no loop gaits, no follow-up of its
        own) with :data:`FOLLOW_UP_SHARE` of the budget, its configurations counted in this
        one's. Returns ``(law, miss, ref)`` as given where it does not get closer.
        """
        path, kept = self.path, (law, miss, ref)
        if not profile_followed(path.kin, ref, lower, upper):
            law, ref = self.cleared(law, ref, lower, upper)
            if law is None:
                return kept
        end = ref.y[-1]
        error = float(np.linalg.norm((path.kin.terms(end).ee - self.goal)[path.rows]))
        if error >= FOLLOW_UP_RADIUS * path.reach or self.spent():
            return kept
        after = Transcription(path.kin, end, path.rows, path.lower, path.upper, path.knots)
        followed = search_path(after, self.goal, follow_up_params(self.params),
                               follow_up=False)
        after_miss = followed.miss
        self.evaluations += followed.evaluations
        return (law, after_miss, ref) if after_miss < miss else kept

    def cleared(self, law: PathLaw, ref: Reference, lower: np.ndarray, upper: np.ndarray
                ) -> tuple[PathLaw | None, Reference | None]:
        """The law of the path kept :data:`CLEARANCE_FACTOR` times farther from the stops.

        ``ref``, the profile of ``law``, leaves the stops by ``e`` rad at most (the law
        drifts off a path that runs along a limit); the path is polished again from its
        knots with its bounds ``CLEARANCE_FACTOR e`` farther in, and the better of its two
        laws that stays within the stops kept, with its profile. ``(None, None)`` where
        none does (or the bounds would cross).
        """
        path, kin = self.path, self.path.kin
        q = ref.y[:, kin.na:]
        extra = CLEARANCE_FACTOR * float(np.max(np.maximum(lower - q, q - upper)))
        # a profile that ended early within the stops has no excess to clear
        if extra <= 0.0 or not np.all(path.lower + extra < path.upper - extra) or self.spent():
            return None, None
        steps = len(law.spline.c) - 1
        clear = Transcription(kin, path.y0, path.rows, path.lower + extra, path.upper - extra,
                              steps)
        Q, miss, coupling = clear.polish(self.goal, law.spline(np.linspace(0, 1, steps + 1))[1:],
                                         tol=self.tol, iterations=POLISH_ITERATIONS)
        self.evaluations += clear.evaluations
        if not (miss < self.tol and coupling < COUPLING_TOL):
            return None, None
        best = (None, None, np.inf)
        for variant in (path_law(clear, Q), replace(path_law(clear, Q), hold_joints=True)):
            profile = variant.profile(kin, path.y0, self.params.samples)
            if profile_followed(kin, profile, lower, upper):
                miss = float(np.linalg.norm((kin.terms(profile.y[-1]).ee - self.goal)[path.rows]))
                if miss < best[2]:
                    best = (variant, profile, miss)
        return best[0], best[1]

    def start(self, attempt: int, ctx: RunContext | None) -> bool:
        """Start ``attempt`` of :func:`initial_paths`: solved, rescued, settled and kept.

        Each start refines its path within its share of the budget, the unspent shares of
        those before it included (on the Panda a start refined to 768 steps spent the whole
        budget, and the start after it that solves on 48 was never tried). On an arm with
        self-motion a path held by the joint bounds (:func:`bound_held`) is refined only
        after the carried paths (:attr:`deferred`). Returns whether its plan gets there.
        """
        path, goal, params = self.path, self.goal, self.params
        self.tried += 1
        Q, miss, coupling = path.solve(goal, initial_paths(path, goal, self.rng, attempt,
                                                           self.tol),
                                       tol=self.tol)
        solved = miss < self.tol and coupling < COUPLING_TOL
        current, rescued = path, ""
        if not solved and not self.spent():
            current, Q, miss, coupling = self.rescue(Q, miss, coupling)
            solved = miss < self.tol and coupling < COUPLING_TOL
            rescued = f" on {current.knots} steps" if solved else ""
        held = bound_held(current, Q) if solved and path.self_motion else 0.0
        Q, law, law_miss, ref, steps = self.settle(
            current, Q, solved,
            until=params.search_budget * (attempt + 1) / (params.restarts + 1),
            refine=held <= BOUND_HELD_SHARE)
        deferred = held > BOUND_HELD_SHARE and law_miss >= self.enough
        if deferred:
            self.deferred.append((current, Q, (law, law_miss, ref)))
        if ctx is not None:
            jump = unrefined_jump(current, Q) if solved and law_miss >= self.enough else 0.0
            ctx.say(f"capture search start {attempt}: transcription "
                    f"{'solved' + rescued if solved else 'not solved'} (coupling residual "
                    f"{coupling:.1e} rad)"
                    + (f", its plan ({steps} steps, the approach included) ends {law_miss:.2e} m "
                       "from the target"
                       if solved else f", {miss:.2e} m from the target")
                    + (f"; it jumps {jump:.2f} rad in one step, not refined" if jump else "")
                    + (f"; its path is held by the joint bounds on {held:.0%} of its knots: "
                       "refined after the homotopy and the continuation" if deferred else ""))
            ctx.report(0.5 * (attempt + 1) / (params.restarts + 1), "searching a path")
        return self.keep(Q, law, law_miss if solved else miss, ref, solved)

    def rescue(self, Q: np.ndarray, miss: float, coupling: float
               ) -> tuple[Transcription, np.ndarray, float, float]:
        """A start that :meth:`Transcription.solve` left unsolved, solved again.

        The exact stage alone (:meth:`Transcription.polish`) from the start's knots ``Q``
        (K + 1, n), on its own steps and on :data:`RESCUE_FACTORS` times them (up to
        :data:`MAX_KNOTS`): the iteration often stalls a few steps short of a solution that
        more iterations, or finer steps (more room for the loops), reach. Returns the
        transcription, knots (K' + 1, n), miss (m) and coupling residual (rad) of the
        first that solves it, or of ``Q`` itself when none does.
        """
        path = self.path
        for factor in RESCUE_FACTORS:
            if path.knots * factor > MAX_KNOTS or self.spent():
                break
            fine = path if factor == 1 else path.refined(path.knots * factor)
            Qf, miss_f, coupling_f = fine.polish(
                self.goal, Q[1:] if factor == 1 else fine.resample(Q), tol=self.tol,
                iterations=POLISH_ITERATIONS)
            if fine is not path:  # the path's own evaluations are counted already
                self.evaluations += fine.evaluations
            if miss_f < self.tol and coupling_f < COUPLING_TOL:
                return fine, Qf, miss_f, coupling_f
        return path, Q, miss, coupling

    def judged(self, ref: Reference) -> float:
        """The miss (m) of the plan a law's profile ``ref`` makes, the approach included.

        :func:`profile_miss` within the plan's stops; where the profile ends within
        :data:`APPROACH_RADIUS` (times the reach) but not within ``capture_tolerance / 10``,
        the miss of the approach from its end (:func:`approach_law`) when that is closer.
        """
        kin, rows, reach = self.path.kin, self.path.rows, self.path.reach
        lower, upper = self.path.bounds(-PATH_CLEARANCE)
        miss = profile_miss(kin, ref, self.goal, rows, lower, upper, self.enough)
        if (self.enough <= miss < approach_radius(reach)
                and profile_followed(kin, ref, lower, upper)):
            end = ref.y[-1]
            approach = approach_law(kin, end, self.goal, rows, reach)
            miss = min(miss, profile_miss(kin, approach.profile(kin, end, self.params.samples),
                                          self.goal, rows, lower, upper, self.enough))
        return miss

    def exact(self, current: Transcription, Q: np.ndarray
              ) -> tuple[Transcription, np.ndarray, PathLaw, float, Reference] | None:
        """The joints run along the solved path ``Q`` (K + 1, n) rad of ``current`` itself.

        Where no reactionless law follows a solved path (it passes a singularity of
        ``J_g P``), the plan can still follow the path: ``PathLaw(exact=True)``, whose base
        turns by what the midpoint rule leaves of eq. (3) (largest base rotation along its
        profile, :func:`profile_turn`). That falls with the square of the step: the path is
        polished again on :func:`refinement` times the steps (from its own spline) until
        its turn is at most ``max_base_turn`` and :data:`JOINT_PATH_SHARE` of the straight
        joint line's to the path's end (:func:`line_turn`), or :data:`MAX_KNOTS`, or the
        budgets: the search's while it lasts, then the continuation's, which runs where
        this does not get there. Returns ``(transcription, knots, law, miss, profile)`` of
        the path that is, None where none is (or 0 disables it).
        """
        limit, kin = self.params.max_base_turn, self.path.kin
        if limit > 0:
            limit = min(limit, JOINT_PATH_SHARE * line_turn(current, Q[-1], self.params.samples))
        while limit > 0:
            law = replace(path_law(current, Q), exact=True)
            ref = law.profile(kin, current.y0, self.params.samples)
            turn = profile_turn(kin, ref)
            if turn <= limit:
                return current, Q, law, self.judged(ref), ref
            continued = self.spent()  # the search's budget spent: the continuation's
            if refinement(current.knots) == 1 or (continued and self.continuation_spent()):
                return None
            fine = current.refined(current.knots * refinement(current.knots))
            fine.spent = self.continuation_spent if continued else self.spent
            # the residual of eq. (3) on the knots need not be round-off: the turn it adds
            # up to is judged, and what the steps leave between the knots dominates it
            Q, miss, _ = fine.polish(self.goal, fine.resample(Q), tol=self.tol,
                                     iterations=POLISH_ITERATIONS,
                                     coupling_tol=max(COUPLING_TOL, 0.1 * limit / fine.knots))
            self.charge(fine, continued)
            if not miss < self.tol:
                return None
            current = fine
        return None

    def charge(self, solved: Transcription, continued: bool) -> None:
        """Count the configurations ``solved`` evaluated against a budget.

        The continuation's with ``continued``, else the search's.
        """
        if continued:
            self.continuation_evaluations += solved.evaluations
        else:
            self.evaluations += solved.evaluations

    def settle(self, current: Transcription, Q: np.ndarray, solved: bool, gait: bool = False,
               continued: bool = False, until: float | None = None, refine: bool = True,
               first: tuple | None = None):
        """The law of knots ``Q`` of ``current``, refined while its law misses.

        The refinements are judged by the law's own plan; where the finest still misses,
        the miss is a follow-up's where that is closer (:meth:`followed_up`: an estimate,
        the run plans again from the tracked state), from the finest law's end first and
        then, while the budget lasts, from the coarser ones', so that a follow-up from a law
        that ends far off does not stand in for a refinement whose law gets there (on
        ``satellite-7dof`` a 48-step law ended 0.65 m off, the follow-up's estimate 4e-6 m,
        and its tracking 0.56 m off). ``gait``: ``Q`` is a loop gait's path
        (:func:`refinement`). No refinement is begun once the budget is spent (with
        ``continued``, a path the homotopy or the continuation carried there, theirs: the
        refinements counted in ``continuation_evaluations``), nor on a path with an
        :func:`unrefined_jump`, nor once the search has evaluated ``until`` configurations
        (a start's share of the budget: the starts after it get theirs), nor without
        ``refine`` (the follow-ups then wait too). ``first``: the unrefined path's
        ``(law, miss, profile)``, where they are known already.

        Returns the knots, the law, its miss (m; inf if not solved), its profile (None if
        not solved) and the steps of the transcription it came from.
        """
        law, miss, ref = path_law(current, Q), np.inf, None
        spent = self.continuation_spent if continued else self.spent
        if first is not None:
            law, miss, ref = first
        elif solved:
            law, miss, ref = self.profile(law, solved=True, follow=False)
        if not refine:
            return Q, law, miss, ref, current.knots
        levels = [(current, Q, law, miss, ref)]
        while (solved and miss >= self.enough and refinement(current.knots, gait) > 1
               and not spent() and not unrefined_jump(current, Q)
               and (until is None or self.evaluated() < until)):
            fine = current.refined(current.knots * refinement(current.knots, gait))
            Qf, miss_f, coupling_f = fine.polish(self.goal, fine.resample(Q), tol=self.tol,
                                                 iterations=POLISH_ITERATIONS)
            self.charge(fine, continued)
            if not (miss_f < self.tol and coupling_f < COUPLING_TOL):
                break
            law_f = path_law(fine, Qf)
            law_f, miss_f, ref_f = self.profile(law_f, solved=True, follow=False)
            if miss_f >= miss:
                break
            current, Q, law, miss, ref = fine, Qf, law_f, miss_f, ref_f
            levels.append((current, Q, law, miss, ref))
        if solved and miss >= self.enough and self.follow_up:
            # the follow-ups' estimates only once the law itself, refined, does not get
            # there: from the finest law's end first, then the coarser ones'
            bounds = self.path.bounds(-PATH_CLEARANCE)
            for level, (current_k, Q_k, law_k, miss_k, ref_k) in enumerate(reversed(levels)):
                if level > 0 and self.spent():
                    break
                law_k, followed, ref_k = self.followed_up(law_k, miss_k, ref_k, *bounds)
                if followed < miss:
                    current, Q, law, miss, ref = current_k, Q_k, law_k, followed, ref_k
                if miss < self.enough:
                    break
        return Q, law, miss, ref, current.knots

    def refine_deferred(self, ctx: RunContext | None) -> tuple | None:
        """The starts held by the joint bounds (:data:`BOUND_HELD_SHARE`), settled now.

        :meth:`settle` with its refinements and follow-ups, in turn while nothing got there
        and the budget lasts, each kept as a start is. Returns the closest as an entry of
        :attr:`best` (None where none was settled).
        """
        closest = None
        for current, Q, first in self.deferred:
            if self.found or self.spent():
                break
            Q, law, miss, ref, steps = self.settle(current, Q, True, first=first)
            if ctx is not None:
                ctx.say(f"capture search: a start held by the joint bounds, refined to {steps} "
                        f"steps: its plan ends {miss:.2e} m from the target")
            entry = ((False, miss), Q, law, miss, ref)
            if closest is None or entry[0] < closest[0]:
                closest = entry
            self.keep(Q, law, miss, ref, True)
        self.deferred = []
        return closest

    def fall_back(self, ctx: RunContext | None, best: tuple | None = None) -> None:
        """Where no start's law gets there: the closest solved path, its joints run along it.

        :meth:`exact` on ``best`` (an entry as :attr:`best` holds; default the best so far)
        where it is a solved path (not where no start solved, nor where it jumps:
        :func:`unrefined_jump`, whose spline across the jump leaves eq. (3) on every
        refinement), kept as a start is when it ends closer.
        """
        best = self.best if best is None else best
        if best is None or best[0][0]:
            return
        Q = best[1]
        current = self.path.refined(len(Q) - 1)
        if unrefined_jump(current, Q):
            if ctx is not None:
                ctx.say(f"capture joint path: the closest solved path jumps "
                        f"{unrefined_jump(current, Q):.2f} rad in one step, not run")
            return
        exact = self.exact(current, Q)
        if exact is None:
            if ctx is not None:
                ctx.say("capture joint path: not within max_base_turn "
                        f"({self.params.max_base_turn:.1e} rad) "
                        + ("before the budgets were spent"
                           if self.spent() and self.continuation_spent()
                           else "on the finest steps the polish solved"))
            return
        current, Q, law, miss, ref = exact
        if ctx is not None:
            ctx.say(f"capture joint path on {current.knots} steps (the joints along the "
                    f"closest solved path, the base turning {profile_turn(self.path.kin, ref):.1e}"
                    f" rad): its plan ends {miss:.2e} m from the target")
        self.keep(Q, law, miss, ref, True)

    def keep(self, Q, law, miss, ref, solved) -> bool:
        """Keep the path if it is the best so far; whether it is good enough to stop."""
        score = (not solved, miss)
        if self.best is None or score < self.best[0]:
            self.best = (score, Q, law, miss, ref)
        self.found = self.found or (solved and miss < self.enough)
        return solved and miss < self.enough

    def gait(self, ctx: RunContext | None) -> None:
        """Try the loop gaits, keeping the cheapest one's estimated knots in ``gait_knots``.

        :func:`reactionless.planning.gaits.gait_candidates` ranks them, and
        :func:`~reactionless.planning.gaits.solve_cheapest` solves the cheapest within
        :data:`GAIT_MAX_KNOTS`.
        """
        path, goal = self.path, self.goal
        if ctx is not None:
            ctx.report(0.55, "searching a loop gait")
        sites = max(8, GAIT_PROBES // max(1, len(planes(path.n - path.m))))
        say = None if ctx is None else ctx.say
        candidates = gait_candidates(path, self.rng, lambda q: gait_goal(path, goal, q, self.tol),
                                     sites=sites, goals=GAIT_GOALS, say=say)
        if candidates:
            self.gait_knots = candidates[0][0]
        knots = solve_cheapest(candidates, path, self.params.gaits, GAIT_MAX_KNOTS, say,
                               self.spent)
        if knots is None:
            return
        self.tried += 1
        self.polished(path.refined(len(knots)), knots, ctx, "loop gait", gait=True)

    def staged_gait(self, ctx: RunContext | None) -> None:
        """A loop gait closed in stages, each stage's law run from where the last ended.

        :func:`~reactionless.planning.gaits.steer_in_stages` to the goal configuration
        nearest the start, within ``staged_gait_steps`` steps and ``staged_gait_budget``
        configurations (its own budget: it runs where the other routes spent theirs; the
        planar arms' far gaits closed within 30 000 to 100 000, the 6-joint far gait of
        ``random6-s1601`` within 1.4 million, the Kinova's far gaits within 9 million);
        past :data:`STAGED_PROJECTION_SHARE` of it, given up once the way they have closed
        so far projects beyond it (:func:`staged_projection`); each
        stage realized by its law (:meth:`realized`); the stages' laws end to end
        (:func:`staged_law`) are kept as a start's law is. Tried while nothing got there
        and ``gaits`` is not 0, nor where the gaits' estimate (:attr:`gait_knots`) is longer.
        """
        path, most, budget = (self.path, self.params.staged_gait_steps,
                              self.params.staged_gait_budget)
        if self.params.gaits == 0 or self.found or most == 0 or budget == 0:
            return
        if self.gait_knots is not None and self.gait_knots > most:
            if ctx is not None:
                ctx.say(f"capture loop gait in stages: not tried (the gaits' estimate, "
                        f"{self.gait_knots} steps, is beyond staged_gait_steps = {most})")
            return
        q_goal = gait_goal(path, self.goal, path.q0, self.tol)
        if q_goal is None:
            return
        if ctx is not None:
            ctx.report(0.65, "closing a loop gait in stages")
        begun = self.evaluated()
        realized, way = [], []  # steps of each stage run; the way left where each law ended

        def spent() -> bool:
            used = self.evaluated() - begun
            if used >= budget:
                self.staged_budget_spent = True  # what stops the stages
                return True
            if used < STAGED_PROJECTION_SHARE * budget or len(way) < 2:
                return False
            projection = staged_projection(used, way[0], min(way))
            if projection <= budget:
                return False
            self.staged_budget_spent, self.staged_projection = True, projection
            return True

        def realize(q: np.ndarray, knots: np.ndarray) -> tuple | None:
            out = self.realized(q, knots)
            if out is not None:
                realized.append(len(knots) - 1)
                way.append(float(np.linalg.norm(q_goal - out[0])))
                if ctx is not None:
                    ctx.report(0.65, f"closing a loop gait in stages: {len(realized)} run, "
                                     f"{sum(realized)} steps")
            return out

        staged = steer_in_stages(path, self.rng, q_goal, max_knots=most,
                                 spent=spent, say=None if ctx is None else ctx.say,
                                 realize=realize)
        self.staged_left = staged.left
        if staged.knots is not None and staged.pieces:
            self.keep_staged(staged, ctx)

    def keep_staged(self, staged, ctx: RunContext | None) -> None:
        """The stages' laws end to end (:func:`staged_law`), kept as a start's law is."""
        path = self.path
        self.tried += 1
        law = staged_law(path, staged.pieces)
        miss = self.judged(law.stored)
        if ctx is not None:
            ctx.say(f"capture loop gait in {len(staged.pieces)} stages run by their laws: "
                    f"its plan ends {miss:.2e} m from the target")
        if miss < self.enough:
            self.keep(law.spline(np.linspace(0.0, 1.0, len(law.spline.c))), law, miss,
                      law.stored, True)

    def realized(self, q: np.ndarray, knots: np.ndarray) -> tuple | None:
        """A stage of a loop gait run by its law: ``(end, (law, profile))``, or None.

        ``knots`` (K + 1, n) rad from ``q`` = ``knots[0]``, where the last stage's law
        ended; the law holds the joints on them (:class:`PathLaw` ``hold_joints``), its
        profile from ``q`` (the base attitude kept), ``end`` (n,) rad where it ends. None
        where it ends early or leaves the plan's stops. Its profile's samples are counted
        in the search's evaluations.
        """
        kin, na = self.path.kin, self.path.kin.na
        law = replace(path_law(self.path, knots), hold_joints=True)
        ref = law.profile(kin, np.concatenate([self.path.y0[:na], q]), self.params.samples)
        self.evaluations += len(ref.t)
        if ref.status != "completed" or not profile_followed(kin, ref, *self.path.bounds(
                -PATH_CLEARANCE)):
            return None
        return ref.y[-1][na:], (law, ref)

    def polished(self, current: Transcription, knots: np.ndarray, ctx: RunContext | None,
                 what: str, *, iterations: int = DEFAULT_ITERATIONS, gait: bool = False,
                 continued: bool = False) -> None:
        """``knots`` (K, n) rad polished exact on ``current``, settled and kept as a start is.

        :meth:`Transcription.polish` (at most ``iterations``; its evaluations counted in the
        search's, or with ``continued`` in the continuation's, before the settling), then
        :meth:`settle` (``gait`` as there) and :meth:`keep`; the log names the path ``what``.
        """
        Q, miss, coupling = current.polish(self.goal, knots, tol=self.tol, iterations=iterations)
        self.charge(current, continued)
        solved = miss < self.tol and coupling < COUPLING_TOL
        Q, law, law_miss, ref, steps = self.settle(current, Q, solved, gait=gait,
                                                   continued=continued)
        if ctx is not None:
            ctx.say(f"capture {what} on {steps} steps: "
                    + (f"its plan ends {law_miss:.2e} m from the target" if solved
                       else f"not solved ({miss:.2e} m, coupling {coupling:.1e} rad)"))
        self.keep(Q, law, law_miss if solved else miss, ref, solved)

    def continuation(self, ctx: RunContext | None) -> None:
        """Try the paths :meth:`homotopy` and :meth:`continued` give, polished exact, as a start is.

        Three routes, in turn while the budget lasts and none got there: the residual
        homotopy of the straight line in joint space to the goal configuration nearest the
        start (:func:`gait_goal`); the continuation in the target along the straight line
        from the end-effector's start to the goal; the same along the end-effector's path
        on that joint-space line. A continuation in the target that stalls part of the way
        leaves its exact path as a candidate for the closest (:meth:`closer`); a stalled
        homotopy's path is exact for its offsets only (it turns the base), and none.
        """
        path, goal = self.path, self.goal
        if ctx is not None:
            ctx.report(0.6, "continuing a path to the target")
        start = path.end_effector(path.q0[None])[0]
        q_goal = gait_goal(path, goal, path.q0, self.tol)
        routes = []
        if q_goal is not None:
            routes.append(("homotopy of the joint-space line", lambda: self.homotopy(q_goal),
                           False))
        routes.append(("continuation along the straight line",
                       lambda: self.continued(lambda share: start + share * (goal - start)),
                       True))
        if q_goal is not None:
            end = path.end_effector(q_goal[None])[0]

            def joint_line(share: float) -> np.ndarray:
                q = path.q0 + share * (q_goal - path.q0)
                return path.end_effector(q[None])[0] + share * (goal - end)

            routes.append(("continuation along the joint-space line",
                           lambda: self.continued(joint_line), True))
        # (name, the route, whether a path part of the way is reactionless)
        for name, run, exact_part in routes:
            if self.found or self.continuation_spent():
                return
            current, Q, reached = run()
            if reached < 1.0:
                self.continuation_evaluations += current.evaluations
                if ctx is not None:
                    ctx.say(f"capture {name}: stalled at {reached:.0%} of the way "
                            f"({current.knots} steps)")
                if reached > 0.0 and exact_part:
                    # an exact path part of the way: where its plan ends nearer the target
                    # than the best so far, a follow-up (or the run's re-plan) goes on there
                    self.closer(Q, *self.profile(path_law(current, Q)))
                continue
            self.tried += 1
            current.spent = None  # the polish of a path that got there: bounded in iterations
            self.polished(current, Q[1:], ctx, name, iterations=POLISH_ITERATIONS,
                          continued=True)

    def closer(self, Q: np.ndarray, law: PathLaw, miss: float, ref: Reference) -> None:
        """Keep a path that does not reach the goal where its plan ends closer than the best's.

        ``miss`` (m) is where the plan of ``law`` ends; the best so far, a start that did
        not solve, is profiled first (:meth:`profile`) so that both are plans' misses.
        The path kept counts as not solved.
        """
        if self.best is not None and self.best[4] is None:
            (unsolved, _), best_Q, best_law, _, _ = self.best
            best_law, best_miss, best_ref = self.profile(best_law)
            self.best = ((unsolved, best_miss), best_Q, best_law, best_miss, best_ref)
        if self.best is None or miss < self.best[3]:
            self.best = ((True, miss), Q, law, miss, ref)

    def continuation_spent(self, active: Transcription | None = None) -> bool:
        """Whether the continuation has evaluated its ``continuation_budget``.

        ``active``: a transcription being solved (its evaluations not yet added).
        """
        extra = 0 if active is None else active.evaluations
        return self.continuation_evaluations + extra >= self.params.continuation_budget

    def continued(self, aim) -> tuple[Transcription, np.ndarray, float]:
        """The resting path carried to the goal by continuation in the target.

        The path at rest (every knot at the start) is exact for the end-effector's start
        ``aim(0)``; the aim then moves along the route ``aim(lambda)`` ((3,) m, ``aim(1)``
        the goal) in steps of ``lambda`` (:meth:`_carried`). Each step changes the path a
        little, so the iteration grows the loops the target needs out of a path that is
        exact all along, where one started from a straight line (far from any reactionless
        path) stalls. A path with a step longer than :data:`CONTINUATION_REFINE_STEP` goes
        on on twice the steps (its spline, up to :data:`MAX_KNOTS`): the midpoint rule
        stays close to the continuous path.

        Returns the transcription (its evaluations not yet counted), its knots (K + 1, n)
        rad and the share of the way reached (``lambda``, 1 at the goal).
        """
        path = self.path
        current = Transcription(path.kin, path.y0, path.rows, path.lower, path.upper,
                                path.knots, spent=self.continuation_spent)

        def problem(current: Transcription, share: float) -> np.ndarray:
            return self.goal if share == 1.0 else aim(share)

        def refine(current: Transcription, Q: np.ndarray, steps: np.ndarray):
            if steps.max() <= CONTINUATION_REFINE_STEP or 2 * current.knots > MAX_KNOTS:
                return current, Q
            finer = current.refined(2 * current.knots)
            return finer, np.vstack([path.q0, finer.resample(Q)])  # the knots of its steps

        return self._carried(current, np.tile(path.q0, (path.knots + 1, 1)), problem, refine)

    def homotopy(self, q_goal: np.ndarray) -> tuple[Transcription, np.ndarray, float]:
        """The joint-space line to ``q_goal`` (n,) rad made reactionless by residual homotopy.

        The straight line from the start to a goal configuration reaches the target but
        turns the base: its steps leave coupling residuals ``c0`` (eq. 3, the midpoint
        rule). The transcription asks for ``(1 - lambda) c0`` instead of zero
        (:attr:`Transcription.offset`), the end-effector on the goal throughout, and
        ``lambda`` goes from 0 (the line itself, exact) to 1 (a reactionless path) in steps
        (:meth:`_carried`): the base turn the line would make is taken off a little at a
        time, and the loops that cancel it grow out of a path that is on the target all
        along. Steps longer than :data:`HOMOTOPY_SPLIT_STEP` are split in two (midpoints
        on the knots' spline, in the line's own parameter, whose offsets are the line's on
        the new steps; up to :data:`HOMOTOPY_MAX_KNOTS` steps): the path needs its knots
        where it moves, at first near the start. The line starts on the path's steps, or on as many
        more as keep its steps within :data:`CONTINUATION_REFINE_STEP`.

        Returns as :meth:`continued`.
        """
        path = self.path
        # the line on steps of CONTINUATION_REFINE_STEP at most (the path's steps at least)
        knots = int(np.ceil(np.linalg.norm(q_goal - path.q0) / CONTINUATION_REFINE_STEP))
        knots = min(max(path.knots, knots), MAX_KNOTS)
        along = np.linspace(0.0, 1.0, knots + 1)  # the knots' parameter on the line

        def line(s: np.ndarray) -> np.ndarray:
            return path.q0 + np.outer(s, q_goal - path.q0)

        def start(current: Transcription) -> np.ndarray:  # the line's coupling residuals
            current.offset = None
            return current.residuals(current.unknowns(line(along)[1:]),
                                     self.goal)[: current.knots * current.m]

        current = Transcription(path.kin, path.y0, path.rows, path.lower, path.upper, knots,
                                spent=self.continuation_spent)
        c0 = start(current)

        def problem(current: Transcription, share: float) -> np.ndarray:
            current.offset = (1.0 - share) * c0
            return self.goal

        def refine(current: Transcription, Q: np.ndarray, steps: np.ndarray):
            nonlocal along, c0
            long = steps > HOMOTOPY_SPLIT_STEP
            if not long.any() or current.knots + int(long.sum()) > HOMOTOPY_MAX_KNOTS:
                return current, Q
            spline = make_interp_spline(along, Q, k=3)
            along = np.sort(np.concatenate([along, 0.5 * (along[1:] + along[:-1])[long]]))
            finer = Transcription(path.kin, path.y0, path.rows, path.lower, path.upper,
                                  len(along) - 1, spent=self.continuation_spent)
            c0 = start(finer)
            return finer, np.vstack([path.q0, spline(along[1:])])

        current, Q, done = self._carried(current, line(along), problem, refine)
        current.offset = None
        return current, Q, done

    def _carried(self, current: Transcription, Q: np.ndarray, problem, refine
                 ) -> tuple[Transcription, np.ndarray, float]:
        """The continuation's steps, from knots ``Q`` (K + 1, n) rad exact at ``lambda = 0``.

        ``problem(current, lambda)`` sets the problem at ``lambda`` up and returns the
        end-effector's aim (3,) m; ``refine(current, Q, steps)`` returns the transcription
        and knots to go on with after a solved step (``steps`` (K,) rad its lengths).
        ``lambda`` goes up in steps (:data:`CONTINUATION_STEP`, grown by
        :data:`CONTINUATION_GROWTH` after a step that solves, at most
        :data:`CONTINUATION_MAX_STEP`, halved after one that does not), each solved by
        :meth:`Transcription.descend` (the exact stage) from the last path to
        :data:`CONTINUATION_MISS` and :data:`CONTINUATION_COUPLING`: plain steps
        (:data:`CONTINUATION_PLAIN`) until their steps of the way fall below
        :data:`CONTINUATION_MIN_STEP`, then corrected ones (:data:`CONTINUATION_CORRECTED`:
        more iterations, each step corrected) from a first step again; a step whose path
        has one longer than :data:`CONTINUATION_LONGEST_STEP` counts as failed. Stops at 1,
        below :data:`CONTINUATION_MIN_STEP` with corrected steps, or when the continuation
        has evaluated ``continuation_budget`` configurations (:meth:`continuation_spent`,
        its own count, apart from the search's). Returns as :meth:`continued`.
        """
        z = current.unknowns(Q[1:])
        done, step, (iterations, corrections) = 0.0, CONTINUATION_STEP, CONTINUATION_PLAIN
        while not (done >= 1.0 or self.continuation_spent(current)):
            if step < CONTINUATION_MIN_STEP:
                if (iterations, corrections) == CONTINUATION_CORRECTED:
                    break
                # plain steps no longer get on: corrected ones from here, from a step again
                step, (iterations, corrections) = CONTINUATION_STEP, CONTINUATION_CORRECTED
            trial = min(1.0, done + step)
            target = problem(current, trial)
            z_trial = current.descend(z, target, tol=0.1 * CONTINUATION_MISS,
                                      iterations=iterations, smooth_steps=True,
                                      coupling_tol=CONTINUATION_COUPLING,
                                      corrections=corrections)
            Q_trial, miss, coupling = current._outcome(z_trial, target)
            steps = np.linalg.norm(np.diff(Q_trial, axis=0), axis=1)
            if not (miss < CONTINUATION_MISS and coupling < CONTINUATION_COUPLING
                    and steps.max() <= CONTINUATION_LONGEST_STEP):
                step *= 0.5
                continue
            done, z, Q = trial, z_trial, Q_trial
            step = min(step * CONTINUATION_GROWTH, CONTINUATION_MAX_STEP)
            finer, Q = refine(current, Q, steps)
            if finer is not current:
                self.continuation_evaluations += current.evaluations
                current = finer
                z = current.unknowns(Q[1:])
        return current, Q, done
