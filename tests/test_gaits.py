"""Loop gaits: reactionless steps, rings, the Lie bracket they realise, and steering with them."""

import numpy as np
import pytest
from oracles.sets import benchmark_case

from reactionless.dynamics.reactionless import null_space_projector
from reactionless.model import builtin_model
from reactionless.planning.capture.laws import StagedLaw, path_law, profile_turn, within_stops
from reactionless.planning.capture.params import (
    DEFAULT_STAGED_GAIT_STEPS,
    PATH_CLEARANCE,
    CaptureParams,
)
from reactionless.planning.capture.plans import joint_bounds
from reactionless.planning.capture.search import GAIT_MAX_KNOTS, _Search, staged_projection
from reactionless.planning.capture.transcription import (
    GAIT_GOAL_CLEARANCE,
    Transcription,
    gait_goal,
    goal_configuration,
)
from reactionless.planning.common import independent_rows
from reactionless.planning.gaits import (
    CLEARANCE,
    STEP,
    Gait,
    approach,
    coupling,
    gait_candidates,
    loop_effects,
    loops,
    missing_motion,
    normal_rows,
    null_basis,
    reactionless_steps,
    ring,
    ring_steps,
    solve_cheapest,
    steer,
    steer_in_stages,
    walk,
    within,
)
from reactionless.planning.kinematics import ZeroMomentumKinematics

PAPER_START = np.array([-1.3, 2.9, 2.6])


def transcription(model, q0, knots=8):
    start = model.state(q0)
    kin = ZeroMomentumKinematics(model, start)
    lower, upper = joint_bounds(model, 0.05)
    return Transcription(kin, kin.initial_vector(start), independent_rows(model), lower,
                         upper, knots)


@pytest.fixture(scope="module")
def paper_path():
    return transcription(builtin_model("paper-planar3"), PAPER_START)


@pytest.mark.parametrize("radius,sign,count", [(0.3, 1.0, 1), (1.0, -1.0, 3), (0.05, 1.0, 2)])
def test_a_ring_is_closed_and_encloses_count_circles(radius, sign, count):
    U = ring(radius, sign, count)
    assert len(U) - 1 == ring_steps(radius, count)
    assert np.array_equal(U[0], [0.0, 0.0]) and np.allclose(U[-1], 0.0, atol=1e-15)
    assert np.linalg.norm(np.diff(U, axis=0), axis=1).max() <= STEP * (1 + 1e-12)
    x, y = U[:, 0], U[:, 1]  # shoelace: the signed area of the polygon
    area = 0.5 * np.sum(x[:-1] * y[1:] - x[1:] * y[:-1])
    sides = max(12, np.ceil(2 * np.pi * radius / STEP))  # of the inscribed regular polygon
    polygon = 0.5 * sides * radius ** 2 * np.sin(2 * np.pi / sides)
    assert area == pytest.approx(sign * count * polygon, rel=1e-12)
    assert polygon == pytest.approx(np.pi * radius ** 2, rel=0.05)


def test_reactionless_steps_satisfy_eq3_at_their_midpoints(paper_path):
    rng = np.random.default_rng(1)
    Q = PAPER_START + rng.normal(0, 1.0, (20, 3))
    D = rng.normal(0, 1.0, (20, 3))
    D *= STEP / np.linalg.norm(D, axis=1, keepdims=True)
    X = reactionless_steps(paper_path, Q, D)
    H = coupling(paper_path, Q + 0.5 * X)
    residual = np.abs(np.einsum("kij,kj->ki", H, X)).max()
    assert residual < 1e-6 * np.abs(H).max() * STEP
    # far below the plain projection at the step's start
    plain = np.einsum("kij,kj->ki", null_space_projector(coupling(paper_path, Q)), D)
    midway = coupling(paper_path, Q + 0.5 * plain)
    assert residual < 1e-3 * np.abs(np.einsum("kij,kj->ki", midway, plain)).max()
    # and each step is the projection of the asked one at its own midpoint
    P = null_space_projector(H)
    assert np.abs(X - np.einsum("kij,kj->ki", P, D)).max() < 1e-6 * STEP


def test_a_small_loop_moves_the_joints_by_the_lie_bracket(paper_path):
    """Round a ring of area A in the inputs, the joints move by A [X_a, X_b] + O(A^1.5):
    the direction the null space does not contain, with every step reactionless."""
    q = np.array([0.5, 2.0, 1.0])
    E = null_basis(paper_path, q[None])[0]

    def field(x, j):
        return null_space_projector(coupling(paper_path, x[None])[0]) @ E[:, j]

    h = 1e-6
    D = [np.column_stack([(field(q + h * e, j) - field(q - h * e, j)) / (2 * h)
                          for e in np.eye(3)]) for j in (0, 1)]
    bracket = D[1] @ field(q, 0) - D[0] @ field(q, 1)
    R = normal_rows(paper_path, q[None])[0]
    assert np.linalg.norm(R @ bracket) > 0.05  # the paper robot's distribution is not integrable
    errors = []
    for radius in (0.04, 0.08):
        U = ring(radius, 1.0, 1, step=radius / 8)
        area = 0.5 * np.sum(U[:-1, 0] * U[1:, 1] - U[1:, 0] * U[:-1, 1])
        moved = (loops(paper_path, q[None], E[None], (0, 1), U)[-1, 0] - q) / area
        errors.append(np.linalg.norm(R @ (moved - bracket)))
    assert errors[0] < 0.02 * np.linalg.norm(R @ bracket)
    assert errors[1] > 1.5 * errors[0]  # first order in the radius
    # loop_effects measures the same, once per plane
    effect = loop_effects(paper_path, q[None])[0][:, 0]
    assert np.linalg.norm(effect - R @ bracket) < 0.1 * np.linalg.norm(R @ bracket)


def test_the_way_left_by_an_approach_is_normal_to_the_distribution_where_it_ends(paper_path):
    """The approach ends where what is left of the way has no reactionless part: the way
    left is the whole distance to the goal, and the distribution cannot shorten it."""
    path = paper_path
    for q_goal in ([2.2, -0.6, 1.7], [-0.4, 2.0, 1.0]):
        q_goal = np.array(q_goal)
        left = missing_motion(path, q_goal)
        end, knots = approach(path, path.q0.copy(), q_goal)
        assert np.allclose(left, q_goal - end)
        P = null_space_projector(coupling(path, end)[0])
        assert np.linalg.norm(P @ left) < 1e-5 * max(1.0, np.linalg.norm(left))
        steps = np.diff(np.vstack([path.q0, knots]), axis=0)
        assert np.linalg.norm(steps, axis=1).max() < 1.1 * STEP  # about STEP at most


def test_a_gait_reaches_a_goal_configuration_off_the_start_leaf(paper_path):
    """Steered by loops, the joints reach a goal configuration with the base still: the
    knots polish into an exact reactionless path whose law ends on the target."""
    path, kin = paper_path, paper_path.kin
    q_goal = np.array([2.2, -0.6, 1.7])
    y = path.y0.copy()
    y[kin.na:] = q_goal
    goal = kin.terms(y).ee
    # the null space alone does not get there: approached directly, the joints stop with
    # a large missing motion
    end, _ = approach(path, path.q0.copy(), q_goal)
    assert np.linalg.norm(normal_rows(path, q_goal[None])[0] @ (q_goal - end)) > 0.1
    knots = steer(path, np.random.default_rng(0), lambda q: goal_configuration(path, goal, q),
                  sites=8, goals=2, tries=2, max_knots=1500)
    assert knots is not None
    steps = np.diff(np.vstack([path.q0, knots]), axis=0)
    mid = np.vstack([path.q0, knots])[:-1] + 0.5 * steps
    H = coupling(path, mid)
    assert np.abs(np.einsum("kij,kj->ki", H, steps)).max() < 1e-6 * np.abs(H).max()
    # polished on the gait's steps, then on 2x and 4x as many from its spline: each is an
    # exact transcription, and its law's miss at the end falls as the step squared
    misses = []
    for factor in (1, 2, 4):
        fine = path.refined(factor * len(knots))
        start = knots if factor == 1 else fine.resample(np.vstack([path.q0, knots]))
        Q, miss, residual = fine.polish(goal, start, tol=1e-6)
        assert miss < 1e-6 and residual < 1e-10
        ref = path_law(fine, Q).profile(kin, path.y0, 400)
        misses.append(np.linalg.norm((kin.terms(ref.y[-1]).ee - goal)[path.rows]))
        assert np.abs(ref.y[:, 0] - ref.y[0, 0]).max() < 1e-9  # the base attitude never moves
    assert misses[0] > 3 * misses[1] > 9 * misses[2] and misses[2] < 1e-3


def test_a_gait_makes_each_area_with_loops_within_its_radius():
    """However large an area, its loops keep the site's radius: more loops, not wider ones
    (wider loops drift into the joint limits)."""
    gait = Gait(np.zeros(3), np.zeros(3), np.array([5.0, -0.3, 0.0]), radius=0.5)
    counts = gait.counts
    assert counts == [7, 1, 0]  # 5 / (pi 0.25) = 6.4 loops
    for area, count in zip(gait.areas, counts, strict=True):
        if count:
            assert np.sqrt(abs(area) / count / np.pi) <= 0.5 + 1e-12
    assert gait.knots_estimate() == ring_steps(np.sqrt(5.0 / 7 / np.pi), 7) + ring_steps(
        np.sqrt(0.3 / np.pi), 1)
    assert gait.counts_for(np.array([10.0, 0.0, 0.0]))[0] == 13  # twice the area: 13 loops
    assert gait.knots_estimate(np.array([10.0, 0.0, 0.0])) > gait.knots_estimate()


def test_steer_leaves_out_goal_configurations_that_were_not_found(paper_path):
    path, kin = paper_path, paper_path.kin
    y = path.y0.copy()
    y[kin.na:] = [2.2, -0.6, 1.7]
    goal = kin.terms(y).ee
    said = []
    assert steer(path, np.random.default_rng(0), lambda q: None, sites=8, goals=2, tries=2,
                 max_knots=1500, say=said.append) is None
    assert said == ["capture loop gaits: no goal configuration found"]
    calls = []

    def every_other(q):
        calls.append(q)
        return None if len(calls) % 2 else goal_configuration(path, goal, q)

    knots = steer(path, np.random.default_rng(0), every_other, sites=8, goals=4, tries=2,
                  max_knots=1500)
    assert knots is not None and len(calls) == 4
    assert np.linalg.norm(path.end_effector(knots[-1:])[0] - goal) < 1e-4


def test_gaits_beyond_the_cap_are_ranked_not_solved(paper_path):
    """The ranking is cheapest first; under a cap below the cheapest, none is solved and
    the report names the cheapest's estimate; under a cap above it, one is."""
    path, kin = paper_path, paper_path.kin
    y = path.y0.copy()
    y[kin.na:] = [2.2, -0.6, 1.7]
    goal = kin.terms(y).ee

    def candidates():
        return gait_candidates(path, np.random.default_rng(0),
                               lambda q: goal_configuration(path, goal, q), sites=8, goals=2)

    ranked = candidates()
    estimates = [e for e, _ in ranked]
    assert ranked and estimates == sorted(estimates)
    said = []
    cap = estimates[0] - 1
    assert solve_cheapest(ranked, path, tries=2, max_knots=cap, say=said.append) is None
    assert said == [f"capture loop gaits: none within {cap} knots (the cheapest about "
                    f"{estimates[0]} knots)"]
    knots = solve_cheapest(candidates(), path, tries=2, max_knots=1500)
    assert knots is not None
    assert np.linalg.norm(path.end_effector(knots[-1:])[0] - goal) < 1e-4


@pytest.fixture(scope="module")
def planar3_s41_case0():
    """A random planar arm's case whose goal configurations from random draws end on the
    bounds (benchmarks/capture_sets.py, seed 41, case 0)."""
    arm, case = benchmark_case("planar3-s41", 41, 0)
    path = transcription(arm.model, np.array(case.start_q))
    return path, np.array(case.target)


def test_a_gait_to_goals_on_the_bounds_is_found_clear_of_them(planar3_s41_case0):
    """With the goal configurations of random draws on the joint bounds (or off the
    target: least squares stuck on a bound), every gait to them was refused; the gaits'
    goals kept inside (:func:`gait_goal`) give one, within the limits, reactionless step
    by step, on the target."""
    path, goal = planar3_s41_case0
    knots = steer(path, np.random.default_rng(1), lambda q: gait_goal(path, goal, q, 1e-5),
                  sites=192, goals=8, tries=3, max_knots=GAIT_MAX_KNOTS)
    assert knots is not None
    assert within(path, knots)
    steps = np.diff(np.vstack([path.q0, knots]), axis=0)
    mid = np.vstack([path.q0, knots])[:-1] + 0.5 * steps
    H = coupling(path, mid)
    assert np.abs(np.einsum("kij,kj->ki", H, steps)).max() < 1e-6 * np.abs(H).max()
    assert np.linalg.norm(path.end_effector(knots[-1:])[0] - goal) < 1e-4
    lo, hi = path.bounds(CLEARANCE)
    assert np.all((knots > lo) & (knots < hi))


def test_a_gait_goal_keeps_clear_of_the_bounds_where_it_can(planar3_s41_case0):
    """The goal configuration nearest a start beyond a bound lies on it; a gait's goal is
    moved inside (a gait's knots keep clear of the bounds), still on the target; a target
    out of reach has none."""
    path = planar3_s41_case0[0]
    lo, hi = path.bounds()
    assert np.all(np.isfinite(lo) & np.isfinite(hi))
    q_true = np.array([0.3, 1.0, hi[2] - 0.01])
    goal = path.end_effector(q_true[None])[0]
    q_start = q_true + np.array([0.0, 0.0, 1.0])  # beyond the upper bound of joint 3
    on_bound = goal_configuration(path, goal, q_start)
    assert hi[2] - on_bound[2] < 1e-3
    q_goal = gait_goal(path, goal, q_start, 1e-6)
    assert q_goal is not None
    assert np.min(np.minimum(q_goal - lo, hi - q_goal)) >= GAIT_GOAL_CLEARANCE - 1e-9
    assert np.linalg.norm(path.end_effector(q_goal[None])[0] - goal) < 1e-6
    assert gait_goal(path, goal + np.array([50.0, 0.0, 0.0]), q_start, 1e-6) is None


def test_an_area_split_into_more_loops_moves_the_joints_about_as_much(paper_path):
    """To first order a plane's loops move the joints by their total area times the
    bracket, however many loops make it: a walk with one more loop (the count Newton's
    finite differences keep fixed) changes the way left far less than the area does."""
    path, kin = paper_path, paper_path.kin
    y = path.y0.copy()
    y[kin.na:] = [2.2, -0.6, 1.7]
    site, _ = approach(path, path.q0.copy(), np.array([0.5, 1.5, 1.0]))
    gait = Gait(site, np.array([2.2, -0.6, 1.7]), np.array([0.4]), radius=1.0)
    assert gait.counts == [1]
    knots1, left1 = walk(path, gait, gait.areas)
    knots2, left2 = walk(path, gait, gait.areas, counts=[2])
    _, left0 = walk(path, gait, np.array([0.0]))
    assert len(knots2) > len(knots1)
    moved = np.linalg.norm(left1 - left0)
    assert moved > 1e-3  # the loops do move the joints
    assert np.linalg.norm(left2 - left1) < 0.2 * moved


def test_a_gait_closed_in_stages_gets_where_loops_at_one_site_fall_short():
    """A far target of a random planar arm (seed 307, case 1, 2.9 m away): the loops at the
    cheapest site close a small part of the way whatever their area (four times the first
    estimate leaves more than half of it); closed stage by stage, at sites drawn about
    where each approach ends, the gait gets there, within the limits, reactionless step by
    step, its last knot on the target."""
    arm, case = benchmark_case("planar3-s307", 307, 1)
    path, goal = transcription(arm.model, np.array(case.start_q)), np.array(case.target)
    q_goal = gait_goal(path, goal, path.q0, 1e-5)
    candidates = gait_candidates(path, np.random.default_rng(0),
                                 lambda q: gait_goal(path, goal, q, 1e-5), sites=64, goals=2)
    gait = candidates[0][1]
    unlooped = np.linalg.norm(walk(path, gait, 0.0 * gait.areas)[1])
    assert np.linalg.norm(walk(path, gait, 4.0 * gait.areas)[1]) > 0.5 * unlooped
    staged = steer_in_stages(path, np.random.default_rng(0), q_goal,
                             max_knots=DEFAULT_STAGED_GAIT_STEPS)
    knots = staged.knots
    assert knots is not None and len(knots) <= DEFAULT_STAGED_GAIT_STEPS
    assert staged.stages > 1 and staged.left < 1e-5
    assert within(path, knots)
    assert np.linalg.norm(knots[-1] - q_goal) < 1e-5
    steps = np.diff(np.vstack([path.q0, knots]), axis=0)
    mid = np.vstack([path.q0, knots])[:-1] + 0.5 * steps
    H = coupling(path, mid)
    assert np.abs(np.einsum("kij,kj->ki", H, steps)).max() < 1e-6 * np.abs(H).max()
    y = path.y0.copy()
    y[path.kin.na:] = knots[-1]
    assert np.linalg.norm((path.kin.terms(y).ee - goal)[path.rows]) < 1e-4


def test_a_gait_in_stages_stops_once_the_budget_is_spent(paper_path):
    """The paper robot's off-leaf goal, which the stages close with the budget open, gives
    None once ``spent()`` is true after the first approach's evaluations."""
    path = paper_path
    q_goal = np.array([2.2, -0.6, 1.7])
    assert steer_in_stages(path, np.random.default_rng(0), q_goal,
                           max_knots=DEFAULT_STAGED_GAIT_STEPS).knots is not None
    before = path.evaluations
    stopped = steer_in_stages(path, np.random.default_rng(0), q_goal,
                              max_knots=DEFAULT_STAGED_GAIT_STEPS,
                              spent=lambda: path.evaluations > before)
    assert stopped.knots is None and stopped.stages == 0
    end, _ = approach(path, path.q0.copy(), q_goal)  # where the first approach ended
    assert stopped.left == pytest.approx(np.linalg.norm(q_goal - end), rel=1e-12)


def test_a_gait_in_stages_run_by_its_laws_ends_on_the_target_with_the_base_still(paper_path):
    """The paper robot's off-leaf target closed stage by stage, each stage's law run from
    where the last one's ended (the plan's own motion, not the knots' midpoint rule): the
    stages' laws end to end keep the base still to round-off, rest where each stage ends,
    stay within the plan's stops and end on the target, where the way left is measured."""
    path = paper_path
    q_goal = np.array([2.2, -0.6, 1.7])
    y = path.y0.copy()
    y[path.kin.na:] = q_goal
    goal = path.kin.terms(y).ee
    search = _Search(path, goal, CaptureParams(target=goal[:2].tolist()))
    search.staged_gait(None)
    _, _, law, miss, ref = search.best
    assert isinstance(law, StagedLaw) and len(law.pieces) > 1
    assert miss < 1e-5 and search.found
    assert profile_turn(path.kin, ref) < 1e-12
    assert np.all(np.diff(ref.t) > 0) and ref.t[0] == 0.0 and ref.t[-1] == 1.0
    assert np.linalg.norm((path.kin.terms(ref.y[-1]).ee - goal)[path.rows]) < 1e-5
    at_cuts = np.isin(ref.t, law.cuts)
    assert at_cuts.sum() == len(law.cuts)
    assert np.abs(ref.yd[at_cuts]).max() < 1e-9  # at rest between stages
    assert within_stops(ref.y[:, path.kin.na:], *path.bounds(-PATH_CLEARANCE)).all()
    # the law's own rates reproduce the stored profile's, stage by stage
    terms = path.kin.terms(ref.y)
    rates = law.rates(terms, ref.y[:, path.kin.na:], ref.t)
    assert np.allclose(rates, ref.yd[:, path.kin.na:], atol=1e-9 * np.abs(ref.yd).max())


def test_a_gait_in_stages_keeps_within_staged_gait_steps(paper_path):
    """``staged_gait_steps`` bounds the stages' knots (a gait that needs more is not kept,
    and the way left is reported); where the gaits' estimate is beyond it, or it is 0, the
    stages are not tried at all."""
    path = paper_path
    y = path.y0.copy()
    y[path.kin.na:] = [2.2, -0.6, 1.7]
    goal = path.kin.terms(y).ee
    params = CaptureParams(target=goal[:2].tolist(), staged_gait_steps=20)
    search = _Search(path, goal, params)
    search.staged_gait(None)
    assert search.best is None and not search.found and search.staged_left > 1e-3
    for estimate, steps in ((21, 20), (None, 0)):
        search = _Search(path, goal, CaptureParams(target=goal[:2].tolist(),
                                                   staged_gait_steps=steps))
        search.gait_knots = estimate
        search.staged_gait(None)
        assert search.best is None and search.staged_left is None


def test_a_gait_in_stages_keeps_within_staged_gait_budget(paper_path):
    """``staged_gait_budget`` bounds the stages' evaluations: a small one stops them short
    (and says so), 0 does not try them."""
    path = paper_path
    y = path.y0.copy()
    y[path.kin.na:] = [2.2, -0.6, 1.7]
    goal = path.kin.terms(y).ee

    def staged(**params):  # the search and the configurations it evaluated
        search = _Search(path, goal, CaptureParams(target=goal[:2].tolist(), **params))
        begun = search.evaluated()  # the fixture's path counts every search's
        search.staged_gait(None)
        return search, search.evaluated() - begun

    whole, used = staged()
    assert whole.found and not whole.staged_budget_spent
    short, spent = staged(staged_gait_budget=used // 4)
    assert not short.found and short.staged_budget_spent and short.staged_left > 1e-3
    assert used // 4 <= spent < used
    none, nothing = staged(staged_gait_budget=0)
    assert none.best is None and none.staged_left is None and nothing == 0
    # past a third of a budget the whole way projects beyond, the stages are given up
    small = int(0.3 * used)
    foreseen, _ = staged(staged_gait_budget=small)
    assert not foreseen.found and foreseen.staged_budget_spent
    assert foreseen.staged_projection is not None and foreseen.staged_projection > small
    assert short.staged_projection is None  # that one spent its budget


def test_the_stages_projection_is_the_whole_way_at_the_rate_so_far():
    assert staged_projection(1e6, 2.0, 1.5) == pytest.approx(4e6)
    assert staged_projection(1e6, 2.0, 0.0) == pytest.approx(1e6)
    assert staged_projection(1e6, 2.0, 2.0) == float("inf")


def test_a_stage_of_one_step_has_a_law(paper_path):
    """A loop gait's last stage can be one step long: its law (on the polyline taken on
    three steps) runs from its start to its end, reactionless."""
    path = paper_path
    q = path.q0
    step = reactionless_steps(path, q[None], np.array([[0.05, -0.02, 0.03]]))[0]
    law = path_law(path, np.vstack([q, q + step]))
    ref = law.profile(path.kin, path.y0, 50)
    assert ref.status == "completed"
    assert np.linalg.norm(ref.y[-1][path.kin.na:] - (q + step)) < 1e-3 * np.linalg.norm(step)
    assert profile_turn(path.kin, ref) < 1e-12
