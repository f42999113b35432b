"""Strategy ``capture``: a searched reactionless path, tracked with the base still."""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import BSpline

from reactionless.dynamics.kinematics import end_effector_position
from reactionless.dynamics.pipeline import kinematic_pass
from reactionless.dynamics.reactionless import coupling_inertia, null_space_projector
from reactionless.experiments import PAPER_SETUPS
from reactionless.metrics import attitude_change
from reactionless.model import builtin_model
from reactionless.planning import parse_params, run_strategy
from reactionless.planning.base import RunContext
from reactionless.planning.capture.laws import (
    ANCHOR_STEPS,
    APPROACH_BAND,
    END_FADE,
    PROFILE_RTOL,
    PROFILE_SAMPLES_PER_STEP,
    REFERENCE_KNOTS_PER_STEP,
    AnchoredLaw,
    approach_law,
    line_turn,
    path_law,
    profile_miss,
    profile_turn,
    progress,
    smoothstep,
)
from reactionless.planning.capture.params import PATH_CLEARANCE
from reactionless.planning.capture.plans import (
    TORQUE_SHARE,
    CapturePlan,
    closest_law,
    joint_bounds,
    plan_approach,
    plan_capture,
    timed_plan,
    unit_time_torques,
)
from reactionless.planning.capture.run import (
    REPLAN_PROGRESS,
    REPLANS,
    TRACK_STAGE_STEPS,
    TRACKING_DRIFT,
    _outrun,
    _replan_stages,
    _staged,
    run_capture,
    tracking_drift,
)
from reactionless.planning.capture.search import (
    CONTINUATION_COUPLING,
    CONTINUATION_MISS,
    JOINT_PATH_SHARE,
    _Search,
    search_path,
)
from reactionless.planning.capture.transcription import (
    CONTINUATION_REFINE_STEP,
    COUPLING_TOL,
    Transcription,
    gait_goal,
    initial_paths,
    jump,
)
from reactionless.planning.common import independent_rows
from reactionless.planning.kinematics import ZeroMomentumKinematics
from reactionless.planning.targets import FixedTarget
from reactionless.planning.tracking import plan_and_track

PAPER_START = np.array([-1.3, 2.9, 2.6])


@pytest.fixture(scope="module")
def paper():
    return builtin_model("paper-planar3")


def reachable_target(model, start, q_goal):
    """The zero-momentum end-effector position at ``q_goal`` with the base attitude kept."""
    kin = ZeroMomentumKinematics(model, start)
    y = kin.initial_vector(start)
    y[kin.na:] = q_goal
    return kin.terms(y).ee


def test_smoothstep_rests_at_both_ends():
    assert smoothstep(0.0) == 0.0 and smoothstep(1.0) == 1.0
    eps = 1e-6  # zero slope at the ends: the plan starts and stops without a rate step
    assert smoothstep(eps) / eps < 1e-9 and (1 - smoothstep(1 - eps)) / eps < 1e-9


@pytest.mark.parametrize("ramp", [0.5, 0.2, 0.03])
def test_progress_is_smooth_and_cruises_at_its_mean_rate(ramp):
    s = np.linspace(0.0, 1.0, 200_001)
    sigma, rate = progress(s, ramp)
    assert sigma[0] == 0.0 and sigma[-1] == pytest.approx(1.0, abs=1e-15)
    assert np.all(np.diff(sigma) >= 0)
    h = s[1] - s[0]  # the rate is the progress' derivative, with no jump anywhere
    assert np.abs(np.gradient(sigma, h)[1:-1] - rate[1:-1]).max() < 1e-6
    assert np.abs(np.diff(rate)).max() < 1e-3
    assert rate[0] == 0.0 and rate[-1] == 0.0  # rest at both ends
    assert abs(rate[1] - rate[0]) / h < 1e-3 and abs(rate[-2] - rate[-1]) / h < 1e-3
    peak = 1.875 if ramp >= 0.5 else 1.0 / (1.0 - ramp)
    assert rate.max() == pytest.approx(peak, rel=1e-6)
    if ramp >= 0.5:
        assert np.array_equal(sigma, smoothstep(s))


def _limited_paper_path(paper, half_range, knots):
    """The paper robot limited to ``PAPER_START +- half_range`` (rad): (model, its start,
    a transcription on ``knots`` steps, its bounds less the 0.05 rad margin)."""
    model = paper.with_limits(joint_limits=[[q - half_range, q + half_range]
                                            for q in PAPER_START])
    start = model.state(PAPER_START)
    kin = ZeroMomentumKinematics(model, start)
    lower, upper = joint_bounds(model, 0.05)
    path = Transcription(kin, kin.initial_vector(start), independent_rows(model), lower,
                         upper, knots=knots)
    return model, start, path, lower, upper


def test_transcription_jacobian_matches_its_residuals(paper):
    """The sparse Jacobian against central differences of the residuals (limits on)."""
    model, start, path, lower, upper = _limited_paper_path(paper, 2.0, 6)
    rng = np.random.default_rng(3)
    z = path.unknowns(PAPER_START + rng.normal(0, 0.5, (6, 3)))
    goal = np.array([1.0, 2.0, 0.0])
    for smoothing in (0.0, 0.1):
        J = path.jacobian(z, smoothing).toarray()
        h = 1e-6
        num = np.column_stack([(path.residuals(z + h * e, goal, smoothing)
                                - path.residuals(z - h * e, goal, smoothing)) / (2 * h)
                               for e in np.eye(len(z))])
        assert np.abs(J - num).max() < 1e-4 * max(1.0, np.abs(num).max())
    # every knot within the limits less the margin, whatever the unknowns
    Q = path.joints(rng.normal(0, 30, len(z)))
    assert (Q >= lower - 1e-12).all() and (Q <= upper + 1e-12).all()


def test_the_banded_normal_solve_is_the_sparse_solve():
    """Levenberg-Marquardt's ``(A + mu M) x = b`` by banded Cholesky equals the sparse LU
    solve on a transcription's own normal matrix (the bend penalty's band, three knots);
    a matrix that is not positive definite is solved by the LU instead."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve

    from reactionless.planning.capture.transcription import _Banded, _BandForm

    paper = builtin_model("paper-planar3")
    model, start, path, lower, upper = _limited_paper_path(paper, 2.0, 12)
    rng = np.random.default_rng(8)
    z = path.unknowns(PAPER_START + rng.normal(0, 0.3, (12, 3)))
    G = path.jacobian(z, 0.1)
    A = (G.T @ G).tocsc()
    M = sp.identity(A.shape[0], format="csc")
    b = rng.normal(size=A.shape[0])
    for mu in (1e-6, 1e-2, 10.0):
        for damping in (M, _BandForm.of(M)):  # M's band form made here, or given (padded)
            banded = _Banded(A, damping)
            assert banded.u == 2 * 3  # the bend penalty: a joint at knots two apart
            np.testing.assert_allclose(banded.solver(mu)(b),
                                       spsolve((A + mu * M).tocsc(), b), rtol=1e-8,
                                       atol=1e-10)
    indefinite = sp.diags(np.r_[1.0, -2.0, 3.0, 1.5]).tocsc()
    x = _Banded(indefinite, 0 * indefinite).solver(0.0)(np.ones(4))
    np.testing.assert_allclose(x, [1.0, -0.5, 1 / 3, 1 / 1.5])


@pytest.mark.parametrize("joint, side", [(0, "lower"), (0, "upper"), (1, "upper"),
                                         (2, "upper")])
def test_knots_pressed_on_a_limit_leave_it(paper, joint, side):
    """A path with one joint on a limit at every knot, aimed where that joint is far from it.

    The goal configuration has the joint halfway from the start to the other limit; the
    exact stage takes every knot off the limit and solves the path (``q = c + r sin z``:
    a knot on a limit is a finite step from anywhere, where through ``tanh`` its ``z``
    runs off and ``dq/dz`` vanishes).
    """
    model, start, path, lower, upper = _limited_paper_path(paper, 1.0, 8)
    far, pressed = (lower, upper) if side == "lower" else (upper, lower)
    q_goal = PAPER_START.copy()
    q_goal[joint] += 0.5 * (far[joint] - PAPER_START[joint])
    Q0 = np.tile(PAPER_START, (8, 1))
    Q0[:, joint] = pressed[joint]
    goal = reachable_target(model, start, q_goal)
    z = path.descend(path.unknowns(Q0), goal, tol=1e-9, iterations=60, smooth_steps=True)
    Q, miss, coupling = path._outcome(z, goal)
    assert miss < 1e-9 and coupling < 1e-9
    assert abs(Q[-1, joint] - pressed[joint]) > 0.3
    assert (Q >= lower - 1e-12).all() and (Q <= upper + 1e-12).all()


def _spline_base_turn(kin, y0, Q):
    """int |omega_base| ds (rad) along the cubic spline through knot angles Q (K + 1, n)."""
    from scipy.interpolate import make_interp_spline

    spline = make_interp_spline(np.linspace(0, 1, len(Q)), Q, k=3)
    s = np.linspace(0, 1, 2001)
    Y = np.tile(y0, (len(s), 1))
    Y[:, kin.na:] = spline(s)
    B = kin.terms(Y, jacobian=False).B[:, -1, :]  # planar: base yaw rate per joint rate
    return np.trapezoid(np.abs(np.einsum("ki,ki->k", B, spline.derivative()(s))), s)


def test_a_refined_transcription_is_reactionless_to_second_order(paper):
    """Solved again on 4x the steps from its own spline, the path stays solved, and the
    base turn that the spline between the knots leaves falls as the step squared."""
    start = paper.state(PAPER_START)
    kin = ZeroMomentumKinematics(paper, start)
    y0 = kin.initial_vector(start)
    goal = reachable_target(paper, start, np.array([2.6, 1.0, -2.2]))
    lower, upper = joint_bounds(paper, 0.05)
    path = Transcription(kin, y0, independent_rows(paper), lower, upper, knots=6)
    Q, miss, coupling = path.solve(goal, initial_paths(path, goal, np.random.default_rng(0), 0),
                                   tol=1e-6)
    assert miss < 1e-6 and coupling < 1e-10
    turns = [_spline_base_turn(kin, y0, Q)]
    for knots in (24, 96):
        fine = path.refined(knots)
        Q, miss, coupling = fine.polish(goal, fine.resample(Q), tol=1e-6)
        assert miss < 1e-6 and coupling < 1e-10 and len(Q) == knots + 1
        turns.append(_spline_base_turn(kin, y0, Q))
    assert turns[0] > 8 * turns[1] > 64 * turns[2]


def _paper_path(paper, knots):
    start = paper.state(PAPER_START)
    kin = ZeroMomentumKinematics(paper, start)
    y0 = kin.initial_vector(start)
    goal = reachable_target(paper, start, np.array([2.6, 1.0, -2.2]))
    lower, upper = joint_bounds(paper, 0.05)
    path = Transcription(kin, y0, independent_rows(paper), lower, upper, knots=knots)
    params = parse_params("capture", {"target": goal[:2].tolist()})
    return path, goal, params


def _solved_on(path, goal, steps):
    """The paper path solved on its steps, then polished on ``steps``: (transcription,
    knots, miss, coupling residual)."""
    Q, miss, coupling = path.solve(goal, initial_paths(path, goal, np.random.default_rng(0), 0),
                                   tol=1e-6)
    fine = path.refined(steps)
    return (fine, *fine.polish(goal, fine.resample(Q), tol=1e-6))


def test_an_unsolved_start_is_solved_again_on_its_steps_or_finer_ones(paper):
    """A start the iteration left short of a solution is polished (its own steps, then 2x,
    4x): the search gets a solved path and counts what that cost."""
    path, goal, params = _paper_path(paper, 6)
    search = _Search(path, goal, params)
    Q, miss, coupling = path.solve(goal, initial_paths(path, goal, search.rng, 0),
                                   tol=search.tol, iterations=2)
    assert not (miss < search.tol and coupling < COUPLING_TOL)  # left unsolved
    before = search.evaluated()
    current, Qr, miss_r, coupling_r = search.rescue(Q, miss, coupling)
    assert miss_r < search.tol and coupling_r < COUPLING_TOL
    assert current.knots in (6, 12, 24) and len(Qr) == current.knots + 1
    assert np.array_equal(Qr[0], PAPER_START)
    end = path.end_effector(Qr[-1:])[0]
    assert np.linalg.norm((end - goal)[path.rows]) < search.tol
    assert search.evaluated() > before


def test_a_jump_is_one_step_far_longer_than_the_others():
    """A step of 3.6 rad among steps of 0.09 is a jump; a path whose steps are all long is
    coarse, not broken."""
    smooth = np.cumsum(np.full((49, 3), 0.05), axis=0)
    assert jump(smooth) == 0.0
    broken = smooth.copy()
    broken[30:] += 2.0
    assert jump(broken) == pytest.approx(np.linalg.norm(broken[30] - broken[29]))
    assert jump(np.cumsum(np.full((7, 3), 0.6), axis=0)) == 0.0


@pytest.mark.parametrize("name, expected", [("paper-planar3", False), ("satellite-7dof", True)])
def test_self_motion_is_a_null_space_wider_than_the_end_effector_rows(name, expected):
    """The paper's arm: a 2-D null space, 2 rows; the 7-joint arm: 4-D, 3 rows."""
    model = builtin_model(name)
    start = model.state(np.full(model.n, 0.3))
    kin = ZeroMomentumKinematics(model, start)
    lower, upper = joint_bounds(model, 0.05)
    path = Transcription(kin, kin.initial_vector(start), independent_rows(model), lower, upper)
    assert path.n - path.m - len(path.rows) == (1 if expected else 0)
    assert path.self_motion is expected


def test_a_solved_path_that_jumps_is_not_refined(paper, monkeypatch):
    """A solved path whose law misses is polished again on finer steps from its spline,
    unless it jumps on an arm without self-motion (the polish would keep the jump on the
    finer steps)."""
    path, goal, params = _paper_path(paper, 12)
    assert not path.self_motion
    # it misses
    monkeypatch.setattr(_Search, "profile",
                        lambda self, law, solved=False, follow=True: (law, 1.0, None))
    smooth = np.linspace(path.q0, path.q0 + 0.3, 13)
    broken = smooth.copy()
    broken[7:] += np.array([1.5, -1.5, 1.5])
    polished = []
    polish = Transcription.polish
    monkeypatch.setattr(Transcription, "polish", lambda self, *a, **k: (
        polished.append(self.knots), polish(self, *a, **k))[1])
    for Q, refined in ((smooth, [48]), (broken, [])):
        polished.clear()
        *_, steps = _Search(path, goal, params, follow_up=False).settle(path, Q, True)
        assert polished[:1] == refined
        assert refined or steps == 12
    # nor once the search has evaluated a start's share of the budget
    polished.clear()
    search = _Search(path, goal, params, follow_up=False)
    *_, steps = search.settle(path, smooth, True, until=search.evaluated())
    assert polished == [] and steps == 12


def test_a_law_that_misses_is_refined_before_a_follow_up_stands_in(paper, monkeypatch):
    """A solved path whose law misses is refined first, each refinement judged by its
    law's own plan; only where the finest law still misses does the follow-up's estimate
    from its end become the miss (a follow-up from far off is no plan that gets there)."""
    path, goal, params = _paper_path(paper, 12)
    smooth = np.linspace(path.q0, path.q0 + 0.3, 13)
    followed = []

    def follow_up(self, law, miss, ref, lower, upper):
        followed.append(len(law.spline.c) - 1)
        return law, 0.0, ref

    monkeypatch.setattr(_Search, "followed_up", follow_up)
    for fine_miss, steps_kept, calls in ((0.0, 48, []), (1.0, 12, [12])):
        # the law's own plan: 1 m off on 12 steps, `fine_miss` on the refined ones
        monkeypatch.setattr(_Search, "profile", lambda self, law, solved=False, follow=True,
                            fine_miss=fine_miss: (law, 1.0 if len(law.spline.c) <= 13
                                                  else fine_miss, "profile"))
        followed.clear()
        _, law, miss, _, steps = _Search(path, goal, params).settle(path, smooth, True)
        assert (steps, followed) == (steps_kept, calls)
        assert miss == 0.0


def test_the_joint_path_is_not_run_on_a_solved_path_that_jumps(paper, monkeypatch):
    """Where no start's law gets there the closest solved path is run along its joints
    (:meth:`_Search.exact`), unless it jumps on an arm without self-motion (its spline
    across the jump leaves eq. (3) however refined): then it is not tried, and the log
    says why."""
    path, goal, params = _paper_path(paper, 12)
    tried = []
    monkeypatch.setattr(_Search, "exact", lambda self, current, Q: tried.append(len(Q)))
    smooth = np.linspace(path.q0, path.q0 + 0.3, 13)
    broken = smooth.copy()
    broken[7:] += np.array([1.5, -1.5, 1.5])
    for Q, runs in ((smooth, [13]), (broken, [])):
        tried.clear()
        said = []
        search = _Search(path, goal, params)
        search.keep(Q, path_law(path, Q), 0.5, None, True)
        search.fall_back(RunContext(log=said.append))
        assert tried == runs
        assert runs or any("jumps" in line and "not run" in line for line in said)


def test_a_carried_path_is_refined_within_the_continuation_budget(paper, monkeypatch):
    """A path whose law misses is refined while its budget lasts: a start's within the
    search's (spent here: not refined), a path the homotopy or the continuation carried
    there within theirs (refined, the cost counted there and not in the search's)."""
    path, goal, params = _paper_path(paper, 12)
    params = params.model_copy(update={"search_budget": 1})
    monkeypatch.setattr(_Search, "profile",
                        lambda self, law, solved=False, follow=True: (law, 1.0, None))
    polished = []
    polish = Transcription.polish
    monkeypatch.setattr(Transcription, "polish", lambda self, *a, **k: (
        polished.append(self.knots), polish(self, *a, **k))[1])
    Q = np.linspace(path.q0, path.q0 + 0.3, 13)
    search = _Search(path, goal, params, follow_up=False)
    search.evaluations = 1
    assert search.spent() and not search.continuation_spent()
    search.settle(path, Q, True)
    assert polished == [] and search.continuation_evaluations == 0
    search.settle(path, Q, True, continued=True)
    assert polished[:1] == [48]
    assert search.continuation_evaluations > 0 and search.evaluations == 1


def test_the_law_holding_the_joints_follows_the_path_and_the_closer_law_is_kept(paper,
                                                                               monkeypatch):
    """The law that holds the joints on the path is reactionless, blind to the end-effector
    curve until its last END_FADE, and ends where the path ends. The search keeps the
    end-effector law where it is good enough (one integration), else the closer of the
    two (here both aim at an end-effector curve 5 cm off the path's end; no approach, no
    follow-up)."""
    monkeypatch.setattr("reactionless.planning.capture.laws.APPROACH_RADIUS", 0.0)
    path, goal, params = _paper_path(paper, 6)
    fine, Q, miss, coupling = _solved_on(path, goal, 96)
    assert miss < 1e-6 and coupling < COUPLING_TOL
    law = path_law(fine, Q)
    search = _Search(path, goal, params, follow_up=False)
    used, miss_used, _ = search.profile(law)
    assert not used.hold_joints and miss_used < search.enough
    kin = path.kin
    hold = replace(law, hold_joints=True)
    ref = hold.profile(kin, path.y0, 200)
    q, terms = ref.y[:, kin.na:], kin.terms(ref.y)
    assert np.linalg.norm((terms.ee[-1] - goal)[path.rows]) < search.enough
    assert np.abs(q - law.spline(progress(ref.t, law.ramp)[0])).max() < 5e-3  # rad
    assert np.abs(ref.y[:, 0] - ref.y[0, 0]).max() < 1e-12  # the base does not turn
    qd = hold.rates(terms, q, ref.t)
    assert np.abs(np.einsum("kij,kj->ki", terms.Hbm, qd)).max() < 1e-10
    shifted = BSpline(law.ee.t, law.ee.c + [0.05, 0.0], law.ee.k)
    blind = progress(ref.t, law.ramp)[0] < 1.0 - END_FADE
    qd_off = replace(hold, ee=shifted).rates(terms, q, ref.t)
    assert np.array_equal(qd_off[blind], qd[blind]) and not np.allclose(qd_off, qd)
    off = replace(law, ee=shifted)
    misses = [np.linalg.norm((kin.terms(v.profile(kin, path.y0, 200).y[-1]).ee - goal)[path.rows])
              for v in (off, replace(off, hold_joints=True))]
    used, miss_used, _ = search.profile(off)
    assert miss_used == pytest.approx(min(misses), rel=1e-12) and miss_used > search.enough
    assert used.hold_joints == (misses[1] < misses[0])


def _paper_law_in_pieces(paper):
    """The paper path on 96 steps whose laws aim 5 cm off its end, run in pieces by the
    search (no approach, no follow-up): (path, goal, params, search, the law aimed off,
    the law the search took, its miss, its profile)."""
    path, goal, params = _paper_path(paper, 6)
    fine, Q, miss, coupling = _solved_on(path, goal, 96)
    law = path_law(fine, Q)
    off = replace(law, ee=BSpline(law.ee.t, law.ee.c + [0.05, 0.0], law.ee.k))
    search = _Search(path, goal, params, follow_up=False)
    return (path, goal, params, search, off, *search.profile(off, solved=True))


def test_a_law_that_misses_is_run_in_pieces_each_from_where_the_last_ended(paper,
                                                                           monkeypatch):
    """Both laws of a path aim at an end-effector curve 5 cm off its end (no approach, no
    follow-up): the law run in pieces (AnchoredLaw), the rest of the (solved) path solved
    again where each ends, gets there. Its profile is the pieces' end to end, reactionless
    throughout (the base still, eq. 3 on its rates) and within the stops, and its rates are
    each piece's on its own stretch of s. An unsolved path's law is not run in pieces."""
    monkeypatch.setattr("reactionless.planning.capture.laws.APPROACH_RADIUS", 0.0)
    path, goal, params, search, off, used, miss_used, ref = _paper_law_in_pieces(paper)
    assert isinstance(used, AnchoredLaw) and miss_used < search.enough
    assert len(used.pieces) == 96 // ANCHOR_STEPS and np.all(np.diff(used.cuts) > 0)
    kin = path.kin
    assert np.linalg.norm((kin.terms(ref.y[-1]).ee - goal)[path.rows]) < search.enough
    assert np.abs(ref.y[:, 0] - ref.y[0, 0]).max() < 1e-12  # the base does not turn
    terms = kin.terms(ref.y)
    qd = used.rates(terms, ref.y[:, kin.na:], ref.t)
    assert np.abs(np.einsum("kij,kj->ki", terms.Hbm, qd)).max() < 1e-10
    k = 2  # a sample in the third piece: that piece's own rates there
    at = (ref.t > used.cuts[k]) & (ref.t < used.cuts[k + 1])
    one = used.pieces[k].rates(kin.terms(ref.y[at]), ref.y[at, kin.na:], ref.t[at])
    assert np.array_equal(one, qd[at])
    lower, upper = path.bounds(-PATH_CLEARANCE)
    assert np.all(ref.y[:, kin.na:] >= lower) and np.all(ref.y[:, kin.na:] <= upper)
    assert not isinstance(search.profile(off)[0], AnchoredLaw)


def test_a_plan_in_pieces_is_tracked_stage_by_stage_with_the_base_still(paper, monkeypatch):
    """A found plan whose law runs in pieces is tracked TRACK_STAGE_STEPS steps of its path
    at a time in full dynamics, each stage planned from the tracked state at rest: the
    96-step path in 3 stages, captured, the base still."""
    monkeypatch.setattr("reactionless.planning.capture.laws.APPROACH_RADIUS", 0.0)
    path, goal, params, _, _, anchored, miss, ref = _paper_law_in_pieces(paper)
    assert isinstance(anchored, AnchoredLaw)
    start = paper.state(PAPER_START)
    plan, T = timed_plan(paper, path.kin, path.y0, anchored, ref, params, t0=0.0)
    knots = anchored.spline(np.linspace(0.0, 1.0, len(anchored.spline.c)))
    found = CapturePlan(plan, knots, miss, True, T, 1, 0, anchored, ref, goal=goal)
    result = _staged(paper, start, found, FixedTarget(goal), params,
                     RunContext.for_model(paper))
    assert result.status == "captured"
    assert result.info["tracking_stages"] == 1 + (96 - 1) // TRACK_STAGE_STEPS
    assert attitude_change(result.base_quaternion) < 1e-9


@settings(max_examples=20, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=3, max_size=3),
       st.lists(st.floats(-2, 2), min_size=3, max_size=3))
def test_reactionless_rates_lie_in_the_null_space(q, w):
    model = builtin_model("paper-planar3")
    Hbm = coupling_inertia(model, kinematic_pass(model, model.state(q)))
    qd = null_space_projector(Hbm) @ np.array(w)  # eq. (13), as the capture law projects
    assert np.abs(Hbm @ qd).max() < 1e-12 * max(1.0, np.abs(Hbm).max() * np.abs(w).max())
    # and it is the closest such rate: w - qd is orthogonal to the null space
    assert abs((np.array(w) - qd) @ qd) < 1e-10


def test_plan_ends_on_the_target_and_is_reactionless(paper):
    start = paper.state(PAPER_START)
    goal = reachable_target(paper, start, np.array([0.4, -1.9, 1.2]))
    params = parse_params("capture", {"target": goal[:2].tolist()})
    found = plan_capture(paper, start, FixedTarget(goal), params)
    assert found.found and found.miss_m < params.capture_tolerance / 100
    ref = found.plan.reference(knot_dt=0.05)
    end = found.plan.kin.terms(ref.y[-1]).ee
    assert np.linalg.norm(end - goal) < params.capture_tolerance / 100
    # the reference's base attitude (integrated from B qd) does not move
    assert np.abs(ref.y[:, 0] - ref.y[0, 0]).max() < 1e-9
    # the planned rates never exceed the bound that set the duration
    assert np.abs(ref.yd[:, 1:]).max() <= params.max_joint_rate
    # the reference the run tracks, from the profile in s without a second integration,
    # is the plan integrated in time (to the profile's tolerance)
    fast = found.reference(knot_dt=0.05)
    assert np.allclose(fast.t, ref.t, rtol=0, atol=1e-12)
    assert np.abs(fast.y - ref.y).max() < 50 * PROFILE_RTOL
    assert np.abs(fast.yd - ref.yd).max() < 50 * PROFILE_RTOL
    assert np.abs(fast.y[:, 0] - fast.y[0, 0]).max() < 1e-12
    # a pure function of its inputs and seed
    again = plan_capture(paper, start, FixedTarget(goal), params)
    assert np.array_equal(again.knots, found.knots)


@pytest.mark.parametrize("q_goal", [[0.4, -1.9, 1.2], [2.6, 1.0, -2.2]])
def test_capture_in_full_dynamics_keeps_the_base_still(paper, q_goal):
    start = paper.state(PAPER_START)
    goal = reachable_target(paper, start, np.array(q_goal))
    result = run_strategy(paper, start, "capture", {"target": goal[:2].tolist()})
    gjm = run_strategy(paper, start, "gjm", {"target": goal[:2].tolist()})
    m, g = result.metrics, gjm.metrics
    assert result.status == "captured" and m["captured"]
    assert m["base_attitude_change_rad"] < 1e-6
    if g["captured"]:
        assert m["base_attitude_change_rad"] * 100 < g["base_attitude_change_rad"]
    assert m["path_found"] and m["planned_miss_m"] < 1e-4
    # momentum is conserved relative to what the joints carry, though their sum (the
    # coupling momentum, the scale of a motion that turns the base) is round-off here
    assert m["peak_coupling_momentum_nms"] < 1e-6
    assert m["momentum_drift_rel"] < 1e-7 and g["momentum_drift_rel"] < 1e-7


def _search(model, start, goal, **settings):
    """A :class:`_Search` of ``capture`` from ``start`` to ``goal``, as ``plan_capture`` does."""
    params = parse_params("capture", {"target": list(goal[:2]), **settings})
    kin = ZeroMomentumKinematics(model, start)
    lower, upper = joint_bounds(model, params.limit_margin)
    path = Transcription(kin, kin.initial_vector(start), independent_rows(model),
                         lower + PATH_CLEARANCE, upper - PATH_CLEARANCE, params.knots)
    return _Search(path, goal, params), path


def _stalled_homotopy(self, q_goal):
    """A homotopy that stalls at once, evaluating nothing (the routes after it run)."""
    return self.path.refined(self.path.knots), None, 0.0


def test_the_homotopy_makes_the_joint_space_line_reactionless(paper):
    """The straight line in joint space to a goal configuration turns the base (its steps'
    coupling residuals); taken off in steps, the path ends exact: eq. (3) at every step,
    the end-effector on the target, within the bounds, from the start."""
    start = paper.state(PAPER_START)
    goal = reachable_target(paper, start, np.array([0.4, -1.9, 1.2]))
    search, path = _search(paper, start, goal)
    q_goal = gait_goal(path, goal, path.q0, search.tol)
    line = np.linspace(path.q0, q_goal, path.knots + 1)
    turned = np.abs(path.residuals(path.unknowns(line[1:]), goal)[: path.knots * path.m]).max()
    current, Q, reached = search.homotopy(q_goal)
    assert reached == 1.0 and current.offset is None and len(Q) == current.knots + 1
    _, miss, coupling = current._outcome(current.unknowns(Q[1:]), goal)
    assert miss < CONTINUATION_MISS and coupling < CONTINUATION_COUPLING < 1e-3 * turned
    assert np.array_equal(Q[0], path.q0)
    lo, hi = current.bounds()
    assert np.all((Q[1:] >= lo) & (Q[1:] <= hi))
    assert current.evaluations + search.continuation_evaluations > 0
    # on 4 steps the line's are 0.6 rad long, past CONTINUATION_LONGEST_STEP: it starts on
    # steps of CONTINUATION_REFINE_STEP at most
    coarse, _ = _search(paper, start, goal, knots=4)
    current, Q, reached = coarse.homotopy(q_goal)
    distance = np.linalg.norm(q_goal - path.q0)
    assert reached == 1.0 and current.knots >= distance / CONTINUATION_REFINE_STEP > 4
    _, miss, coupling = current._outcome(current.unknowns(Q[1:]), goal)
    assert miss < CONTINUATION_MISS and coupling < CONTINUATION_COUPLING


def test_a_stalled_homotopy_leaves_no_candidate(paper, monkeypatch):
    """Stopped part of the way (its budget spent), the homotopy's path is exact only for
    its offsets (it turns the base): not kept as the closest; the other routes made to
    stall too, the search has none."""
    start = paper.state(PAPER_START)
    goal = reachable_target(paper, start, np.array([0.4, -1.9, 1.2]))
    search, _ = _search(paper, start, goal, continuation_budget=4000)
    homotopies = []
    real = _Search.homotopy
    monkeypatch.setattr(_Search, "homotopy", lambda self, q: homotopies.append(
        real(self, q)) or homotopies[-1])
    monkeypatch.setattr(_Search, "continued", lambda self, aim: (self.path, None, 0.0))
    search.continuation(None)
    assert len(homotopies) == 1 and 0.0 < homotopies[0][2] < 1.0
    assert search.best is None and search.tried == 0


def test_the_continuation_carries_the_resting_path_to_the_target(paper):
    """From every knot at the start, the target moved there in steps: each path is exact
    (eq. 3 by the midpoint rule at every step), within the bounds, and the last ends on it;
    its evaluations are counted apart from the search's budget."""
    start = paper.state(PAPER_START)
    goal = reachable_target(paper, start, np.array([0.4, -1.9, 1.2]))
    search, path = _search(paper, start, goal)
    p0 = path.end_effector(path.q0[None])[0]
    before = search.evaluated()
    current, Q, reached = search.continued(lambda share: p0 + share * (goal - p0))
    assert reached == 1.0
    assert np.array_equal(Q[0], PAPER_START) and len(Q) == current.knots + 1
    g = current.residuals(current.unknowns(Q[1:]), goal)
    K, m = current.knots, current.m
    assert np.abs(g[: K * m]).max() < CONTINUATION_COUPLING
    assert np.linalg.norm((current.end_effector(Q[-1:])[0] - goal)[:2]) < CONTINUATION_MISS
    lo, hi = current.bounds()
    assert np.all(Q >= lo) and np.all(Q <= hi)
    # the path moves (it is no rest), in steps the refinement keeps short
    steps = np.linalg.norm(np.diff(Q, axis=0), axis=1)
    assert steps.sum() > 1.0 and steps.max() <= 0.2 * 1.5
    assert current.evaluations > 0 and search.evaluated() == before


def test_a_continuation_whose_plain_steps_do_not_solve_goes_on_with_corrected_ones(
        paper, monkeypatch):
    """Plain steps made to fail (no iterations): the way halves below its least step, and
    the corrected steps carry the path to the target from a first step again; with those
    made to fail as well the continuation stays at the start."""
    start = paper.state(PAPER_START)
    goal = reachable_target(paper, start, np.array([0.4, -1.9, 1.2]))
    search, path = _search(paper, start, goal)
    p0 = path.end_effector(path.q0[None])[0]
    monkeypatch.setattr("reactionless.planning.capture.search.CONTINUATION_PLAIN", (0, 0))
    current, Q, reached = search.continued(lambda share: p0 + share * (goal - p0))
    assert reached == 1.0
    assert np.linalg.norm((current.end_effector(Q[-1:])[0] - goal)[:2]) < CONTINUATION_MISS
    monkeypatch.setattr("reactionless.planning.capture.search.CONTINUATION_CORRECTED", (0, 0))
    _, Q, reached = search.continued(lambda share: p0 + share * (goal - p0))
    assert reached == 0.0 and np.array_equal(Q[-1], PAPER_START)


def test_corrected_steps_converge_in_fewer_iterations(paper):
    """The continuation's first step (the resting path, the aim a fifth of the way): three
    Levenberg-Marquardt iterations whose steps are corrected (the same factorisation, the
    residuals at the trial point) solve it to round-off, where plain ones are still short."""
    start = paper.state(PAPER_START)
    for towards in ([0.4, -1.9, 1.2], [1.0, -1.0, 0.5]):
        goal = reachable_target(paper, start, np.array(towards))
        _, path = _search(paper, start, goal)
        p0 = path.end_effector(path.q0[None])[0]
        aim, z0 = p0 + 0.2 * (goal - p0), path.unknowns(np.tile(path.q0, (path.knots, 1)))
        f = {}
        for corrections in (0, 6):
            z = path.descend(z0, aim, tol=1e-12, iterations=3, smooth_steps=True,
                             coupling_tol=1e-14, corrections=corrections)
            g = path.residuals(z, aim)
            f[corrections] = g @ g
        assert f[6] < 1e-24 and f[0] > 1e-6


def test_a_continuation_refined_on_its_last_step_returns_knots_of_its_steps(paper,
                                                                            monkeypatch):
    """The target reached in one step, then refined (every step counts as long here): the
    knots returned are the refined transcription's, and polish to an exact path."""
    monkeypatch.setattr("reactionless.planning.capture.search.CONTINUATION_STEP", 1.0)
    monkeypatch.setattr("reactionless.planning.capture.search.CONTINUATION_REFINE_STEP", 0.0)
    start = paper.state(PAPER_START)
    goal = reachable_target(paper, start, np.array([0.4, -1.9, 1.2]))
    search, path = _search(paper, start, goal)
    p0 = path.end_effector(path.q0[None])[0]
    current, Q, reached = search.continued(lambda share: p0 + share * (goal - p0))
    assert reached == 1.0 and current.knots == 2 * path.knots and len(Q) == current.knots + 1
    current.spent = None
    _, miss, coupling = current.polish(goal, Q[1:], tol=1e-7)
    assert miss < 1e-7 and coupling < COUPLING_TOL


def test_a_continuation_stopped_part_of_the_way_keeps_its_exact_path(paper, monkeypatch):
    """Its budget spent part of the way, the continuation's path (exact, and ending nearer
    the target than the start) is the search's best, as one that does not reach the goal:
    its plan, tracked, gets closer. A best whose plan ends closer is kept instead."""
    start = paper.state(PAPER_START)
    goal = reachable_target(paper, start, np.array([0.4, -1.9, 1.2]))
    search, path = _search(paper, start, goal, continuation_budget=4000)
    monkeypatch.setattr(_Search, "homotopy", _stalled_homotopy)
    search.continuation(None)
    assert search.best is not None and search.tried == 0  # no path to the target
    (unsolved, _), Q, law, miss, ref = search.best
    distance = np.linalg.norm((path.end_effector(path.q0[None])[0] - goal)[:2])
    assert unsolved and 0.0 < miss < 0.95 * distance and not search.found
    na = ref.kin.na
    assert np.abs(ref.y[:, :na] - ref.y[0, :na]).max() < 1e-12
    nearer = ((True, 0.5 * miss), Q, law, 0.5 * miss, ref)
    search.best = nearer
    search.closer(Q, law, miss, ref)
    assert search.best is nearer


def test_a_stalled_straight_line_is_followed_by_the_joint_space_route(paper, monkeypatch):
    """The continuation's routes: the straight line from the end-effector's start, then
    (made to stall here) the end-effector along the joint-space line to the goal
    configuration nearest the start: both from the start to the goal, apart in between;
    the second gets there."""
    start = paper.state(PAPER_START)
    goal = reachable_target(paper, start, np.array([0.4, -1.9, 1.2]))
    search, path = _search(paper, start, goal)
    routes, real = [], _Search.continued

    def first_stalls(self, aim):
        routes.append(np.array([aim(0.0), aim(0.5), aim(1.0)]))
        current, Q, reached = real(self, aim)
        return (current, Q, 0.0) if len(routes) == 1 else (current, Q, reached)

    monkeypatch.setattr(_Search, "continued", first_stalls)
    monkeypatch.setattr(_Search, "homotopy", _stalled_homotopy)
    search.continuation(None)
    assert len(routes) == 2 and search.found and search.tried == 1
    p0 = path.end_effector(path.q0[None])[0]
    for route in routes:
        assert np.allclose(route[0], p0, atol=1e-9) and np.allclose(route[2], goal, atol=1e-5)
    assert np.linalg.norm(routes[0][1] - routes[1][1]) > 0.05


@pytest.mark.parametrize("name,order", [
    ("paper-planar3", ["joint path", "gait", "continuation"]),
    ("satellite-7dof", ["continuation", "joint path", "gait"])])
def test_the_continuation_comes_before_the_gaits_on_arms_with_self_motion(name, order,
                                                                          monkeypatch):
    """Where no start gets there: the joint path and the gaits first on an arm without
    self-motion, the homotopy and continuation first on one with it (the joint path, on
    the starts' closest path, then)."""
    model = builtin_model(name)
    start = model.state(PAPER_SETUPS[name].start)
    goal = np.array(PAPER_SETUPS[name].target + (0.0,) * (3 - len(PAPER_SETUPS[name].target)))
    monkeypatch.setattr(Transcription, "solve", lambda self, goal, Q0, **_: (
        np.vstack([self.q0, Q0]), np.inf, np.inf))
    monkeypatch.setattr(_Search, "rescue", lambda self, Q, miss, coupling: (
        self.path, Q, miss, coupling))
    calls = []
    monkeypatch.setattr(_Search, "fall_back", lambda self, ctx, best=None: calls.append(
        "joint path"))
    monkeypatch.setattr(_Search, "gait", lambda self, ctx: calls.append("gait"))
    monkeypatch.setattr(_Search, "continuation", lambda self, ctx: calls.append("continuation"))
    params = parse_params("capture", {"target": goal[:len(PAPER_SETUPS[name].target)].tolist(),
                                      "restarts": 0})
    kin = ZeroMomentumKinematics(model, start)
    lower, upper = joint_bounds(model, params.limit_margin)
    path = Transcription(kin, kin.initial_vector(start), independent_rows(model),
                         lower + PATH_CLEARANCE, upper - PATH_CLEARANCE, params.knots)
    assert path.self_motion == (order[0] == "continuation")
    search_path(path, goal, params, follow_up=False)  # (a follow-up is a search of its own)
    assert calls == order


def test_a_search_whose_starts_fail_takes_the_continuations_path(paper, monkeypatch):
    """No start solves (the start made the path at rest, the iteration made to fail, its
    rescue skipped), no gaits: the path found is the continuation's, polished exact, and
    its plan keeps the base still; without the continuation the search finds none."""
    start = paper.state(PAPER_START)
    goal = reachable_target(paper, start, np.array([0.4, -1.9, 1.2]))
    monkeypatch.setattr("reactionless.planning.capture.search.initial_paths",
                        lambda path, goal, rng, attempt, tol=0.0: np.tile(path.q0, (path.knots, 1)))
    monkeypatch.setattr(Transcription, "solve", lambda self, goal, Q0, **_: (
        np.vstack([self.q0, Q0]), np.inf, np.inf))
    monkeypatch.setattr(_Search, "rescue", lambda self, Q, miss, coupling: (
        self.path, Q, miss, coupling))

    def plan(**more):
        params = parse_params("capture", {"target": goal[:2].tolist(), "restarts": 0,
                                          "gaits": 0, **more})
        return plan_capture(paper, start, FixedTarget(goal), params), params

    without, _ = plan(continuation_budget=0)
    assert not without.found and without.continuation_evaluations == 0
    found, params = plan()
    assert found.found and found.miss_m < params.capture_tolerance / 10
    assert found.starts_tried == 2 and found.continuation_evaluations > 0
    # the starts' budget spent by the first: the continuation (its own budget) still runs
    spent, _ = plan(restarts=2, search_budget=1)
    assert spent.found and spent.starts_tried == 2 and spent.continuation_evaluations > 0
    y = found.profile.y
    assert np.abs(y[:, :found.profile.kin.na] - y[0, :found.profile.kin.na]).max() < 1e-12


def test_a_target_outside_the_limits_reach_is_stalled_within_the_limits(paper, monkeypatch):
    start = paper.state(PAPER_START)
    # every joint within 0.3 rad of the start: the target, 2 rad away in every joint, cannot
    # be reached (the arm can still reach it without limits, so it is not refused upfront)
    tight = paper.with_limits(joint_limits=[[q - 0.3, q + 0.3] for q in PAPER_START])
    goal = reachable_target(paper, start, PAPER_START - 2.0)
    result = run_strategy(tight, tight.state(PAPER_START), "capture",
                          {"target": goal[:2].tolist(), "restarts": 2})
    m = result.metrics
    assert result.status == "stalled" and "no reactionless path" in result.message
    assert not m["path_found"] and not m["captured"]
    assert not m["joint_limits_violated"] and m["joint_limit_margin_rad"] > 0
    assert m["base_attitude_change_rad"] < 1e-6
    assert m["search_starts"] == 3 and not m["search_budget_spent"]
    # no goal configuration within the limits: no loop gait closed in stages to try
    assert m["staged_gait_left_rad"] is None and "stages" not in result.message
    # a budget spent by the first start: no other start is begun, and the status says why;
    # the closest path's tracking is bounded in steps (and says so)
    monkeypatch.setattr("reactionless.planning.capture.run.STALLED_TRACKING_STEPS", 5)
    monkeypatch.setattr("reactionless.planning.capture.run.STALLED_STEPS_PER_KNOT", 0)
    budget = run_strategy(tight, tight.state(PAPER_START), "capture",
                          {"target": goal[:2].tolist(), "restarts": 2, "search_budget": 1})
    b = budget.metrics
    assert budget.status == "stalled" and "search_budget" in budget.message
    assert b["search_starts"] == 1 and b["search_budget_spent"]
    assert b["staged_gait_left_rad"] is None and "stages" not in budget.message
    assert "more than 5 steps" in budget.message and budget.t[-1] < result.t[-1]
    assert b["search_evaluations"] < m["search_evaluations"]
    # the reactionless reach at the start: even on the paper robot (no word of it), named
    # in the message where it is uneven
    assert m["reactionless_reach_ratio"] > 0.1 and "J_g P" not in result.message
    monkeypatch.setattr("reactionless.planning.capture.run.UNEVEN_REACH", 1.0)
    uneven = run_strategy(tight, tight.state(PAPER_START), "capture",
                          {"target": goal[:2].tolist(), "restarts": 2, "search_budget": 1})
    assert "times less in one direction than in another (J_g P's singular values" in (
        uneven.message)


@settings(max_examples=3, deadline=None, derandomize=True)
@given(st.lists(st.floats(-0.6, 0.6), min_size=3, max_size=3))
def test_capture_plans_stay_within_the_limits(dq):
    model = builtin_model("paper-planar3").with_limits(
        joint_limits=[[q - 0.8, q + 0.8] for q in PAPER_START])
    start = model.state(PAPER_START)
    goal = reachable_target(model, start, PAPER_START + np.array(dq))
    if np.linalg.norm(goal - reachable_target(model, start, PAPER_START)) < 0.05:
        return
    params = parse_params("capture", {"target": goal[:2].tolist(), "restarts": 3})
    found = plan_capture(model, start, FixedTarget(goal), params)
    ref = found.plan.reference(knot_dt=0.05)
    lower, upper = model.joint_limits
    q = ref.y[:, 1:]
    assert (q >= lower - 1e-9).all() and (q <= upper + 1e-9).all()


@pytest.mark.parametrize("dq", [[0.2, -0.2, 0.3], [-0.3, 0.2, 0.4]])
def test_a_start_on_a_limit_is_planned_from_as_from_inside(paper, dq):
    """The paper robot with its third joint's lower limit at the start: the first start's
    plan, which moves that joint inwards, is judged as reaching the target (the start on its
    stop to round-off) and captures, the joints within their limits."""
    limits = [[q - 3.0, q + 3.0] for q in PAPER_START]
    limits[2] = [PAPER_START[2], PAPER_START[2] + 3.0]
    model = paper.with_limits(joint_limits=limits)
    goal = reachable_target(paper, paper.state(PAPER_START), PAPER_START + np.array(dq))
    result = run_strategy(model, model.state(PAPER_START), "capture",
                          {"target": goal[:2].tolist()})
    m = result.metrics
    assert result.status == "captured" and m["search_starts"] == 1
    assert not m["joint_limits_violated"] and result.q[:, 2].min() >= PAPER_START[2]
    assert m["base_attitude_change_rad"] < 1e-12


def test_joint_bounds_leave_half_of_a_short_range():
    model = builtin_model("satellite-7dof")
    limits = [[-3.0, 3.0]] * 6 + [[0.0, 0.04]]  # a range under four margins: a finger's
    lower, upper = joint_bounds(model.with_limits(joint_limits=limits), 0.05)
    assert np.allclose(lower, [-2.95] * 6 + [0.01]) and np.allclose(upper, [2.95] * 6 + [0.03])
    lower, upper = joint_bounds(model, 0.05)  # no limits: none
    assert np.all(np.isinf(lower)) and np.all(np.isinf(upper))


@pytest.mark.parametrize("offset", [[0.1, 0.05, -0.05], [-0.08, 0.1, 0.05]])
@pytest.mark.parametrize("below", [0.01, 0.0])
def test_a_capture_from_a_start_on_the_margin_of_a_short_range_stays_within_it(offset, below):
    """satellite-7dof with its last joint's range 0.04 rad, the start ``below`` rad above its
    lower limit (on the shrunk bound, or on the limit itself): the plan leaves that joint
    room for the law's strays and captures within the limits, the base still."""
    model = builtin_model("satellite-7dof")
    q0 = np.array(PAPER_SETUPS["satellite-7dof"].start)
    limits = [[q - 3.0, q + 3.0] for q in q0[:6]] + [[q0[6] - below, q0[6] + 0.04 - below]]
    narrow = model.with_limits(joint_limits=limits)
    start = narrow.state(q0)
    goal = end_effector_position(narrow, start) + np.array(offset)
    result = run_strategy(narrow, start, "capture", {"target": goal.tolist()})
    assert result.status == "captured", result.message
    lower, upper = narrow.joint_limits
    assert (result.q >= lower).all() and (result.q <= upper).all()
    assert result.metrics["base_attitude_change_rad"] < 1e-12


@pytest.mark.parametrize("name", ["paper-planar3", "satellite-7dof"])
def test_the_approach_takes_the_end_effector_to_a_near_target_with_the_base_still(name):
    """From rest, a target 4 cm off the end-effector: the approach's profile ends on it with
    reactionless rates (the base's attitude unchanged), within the rate bound, and its
    tracking in full dynamics captures with the base still."""
    model = builtin_model(name)
    start = model.state(np.array(PAPER_SETUPS[name].start))
    kin = ZeroMomentumKinematics(model, start)
    y0 = kin.initial_vector(start)
    rows = independent_rows(model)
    offset = np.zeros(3)
    offset[rows] = 0.04 / np.sqrt(len(rows))
    goal = kin.terms(y0).ee + offset
    params = parse_params("capture", {"target": goal[rows].tolist()})
    approach = plan_approach(model, start, goal, params, t0=1.0)
    assert approach.found and approach.miss_m < 1e-5
    prof = approach.profile
    assert np.abs(prof.y[:, : kin.na] - y0[: kin.na]).max() < 1e-12  # the base does not turn
    line = prof.y[-1, kin.na:] - prof.y[0, kin.na:]
    assert 1e-3 < np.abs(line).max() and approach.plan.t0 == 1.0
    assert approach.duration_s >= params.min_duration
    ref = approach.reference(0.2)
    assert np.abs(ref.yd[:, kin.na:]).max() <= params.max_joint_rate
    result = plan_and_track(model, start, approach.plan, RunContext.for_model(model),
                            target=goal, tolerance=params.capture_tolerance, reference=ref)
    assert result.status == "captured"
    assert attitude_change(result.base_quaternion) < 1e-6


def test_a_law_ending_near_the_target_is_finished_by_the_approach(paper, monkeypatch):
    """The search takes the approach's miss where the law ends near the target; a tracked
    plan ending off the target is finished by the approach from the tracked state."""
    path, goal, params = _paper_path(paper, 6)
    fine, Q, miss, coupling = _solved_on(path, goal, 96)
    law = path_law(fine, Q)
    off = replace(law, ee=BSpline(law.ee.t, law.ee.c + [0.03, 0.0], law.ee.k))
    search = _Search(path, goal, params, follow_up=False)
    _, with_approach, _ = search.profile(off)
    monkeypatch.setattr("reactionless.planning.capture.laws.APPROACH_RADIUS", 0.0)
    _, law_alone, _ = search.profile(off)
    monkeypatch.undo()
    assert law_alone > 0.02 and with_approach < search.enough
    # soft PD gains leave the tracked arm behind its plan: the approach from where it
    # stopped takes it on to the target
    start = paper.state(PAPER_START)
    target = reachable_target(paper, start, np.array([0.4, -1.9, 1.2]))[:2].tolist()
    soft = RunContext.for_model(paper, tracking="pd", kp=4.0, kd=4.0)
    result = run_strategy(paper, start, "capture", {"target": target, "settle_time": 0.5},
                          ctx=soft)
    m = result.metrics
    assert m["path_found"] and m["approach_time_s"] is not None
    assert m["approach_start_error_m"] > params.capture_tolerance
    assert result.t[-1] > m["approach_time_s"] == pytest.approx(m["plan_duration_s"] + 0.5)
    assert m["approach_planned_miss_m"] < params.capture_tolerance / 10
    assert result.status == "captured" and m["capture_time_s"] > m["approach_time_s"]
    # an approach that would not end on the target (damped from far above the singular
    # values of J_g P, it hardly moves) is not run, and the message says where it would end
    monkeypatch.setattr("reactionless.planning.capture.laws.APPROACH_BAND", 50.0)
    monkeypatch.setattr("reactionless.planning.capture.run.REPLANS", 0)  # no plan from there
    damped = run_strategy(paper, start, "capture", {"target": target, "settle_time": 0.5},
                          ctx=soft)
    d = damped.metrics
    assert damped.status == "timeout" and d["approach_time_s"] is None
    assert d["approach_planned_miss_m"] > params.capture_tolerance / 10
    assert "would end" in damped.message and "not run" in damped.message
    assert damped.t[-1] == pytest.approx(m["approach_time_s"])


def test_a_law_ending_off_the_target_is_followed_up_by_a_search_from_its_end(paper,
                                                                            monkeypatch):
    """Where neither law nor approach ends on the target, a search from the law's end does:
    the search takes its miss (and counts its configurations); without follow-ups, or
    from farther than FOLLOW_UP_RADIUS, the law's own miss stands."""
    monkeypatch.setattr("reactionless.planning.capture.laws.APPROACH_RADIUS", 0.0)
    path, goal, params = _paper_path(paper, 6)
    fine, Q, miss, coupling = _solved_on(path, goal, 96)
    off = replace(path_law(fine, Q), ee=BSpline(path_law(fine, Q).ee.t,
                                                path_law(fine, Q).ee.c + [0.05, -0.03], 3))
    alone = _Search(path, goal, params, follow_up=False)
    _, law_miss, ref = alone.profile(off)
    assert law_miss > 0.03
    search = _Search(path, goal, params)
    before = search.evaluated()
    _, followed, ref_f = search.profile(off)
    assert followed < search.enough
    assert np.array_equal(ref_f.y, ref.y)  # the plan's law is the same; the follow-up is after it
    assert search.evaluated() > before
    monkeypatch.setattr("reactionless.planning.capture.search.FOLLOW_UP_RADIUS", 0.01)
    assert _Search(path, goal, params).profile(off)[1] == law_miss


def test_a_tracked_plan_ending_off_the_target_is_planned_again_in_full_dynamics(paper,
                                                                              monkeypatch):
    """A run that ended 6 cm off the target (beyond the approach's radius on a short arm):
    the plan from the tracked state captures, the base still, and says when; a plan that
    would not get close enough is not run."""
    start = paper.state(PAPER_START)
    goal = reachable_target(paper, start, np.array([0.4, -1.9, 1.2]))
    near = goal + np.array([0.05, -0.035, 0.0])
    params = parse_params("capture", {"target": goal[:2].tolist()})
    ctx = RunContext.for_model(paper)
    first = plan_capture(paper, start, FixedTarget(near), params)
    assert first.found
    result = plan_and_track(paper, start, first.plan, ctx, target=goal,
                            tolerance=params.capture_tolerance,
                            reference=first.reference(ctx.knot_dt))
    assert result.status == "timeout"
    info = {}
    monkeypatch.setattr("reactionless.planning.capture.laws.APPROACH_RADIUS", 0.0)
    followed = _replan_stages(paper, result, FixedTarget(goal), params, ctx, info)
    assert followed.status == "captured"
    assert info["replans"] == 1 and info["plan_laws"] == ["reactionless"]
    assert info["follow_up_time_s"] == pytest.approx(result.t[-1])
    assert info["follow_up_start_error_m"] == pytest.approx(0.061, abs=0.002)
    assert info["follow_up_planned_miss_m"] < params.capture_tolerance / 10
    assert attitude_change(followed.base_quaternion) < 1e-9
    assert followed.t[-1] > result.t[-1]
    monkeypatch.setattr("reactionless.planning.capture.run.REPLAN_PROGRESS", 1e-9)
    info = {}
    assert _replan_stages(paper, result, FixedTarget(goal), params, ctx, info) is result
    assert info["follow_up_start_error_m"] == pytest.approx(0.061, abs=0.002)
    assert info["replans"] == 0 and "follow_up_time_s" not in info


def test_the_run_plans_again_while_each_stage_gets_half_as_close(paper, monkeypatch):
    """With soft PD gains (kp = kd = 2) each tracked plan lags and ends off the target (no
    approach here): the first plan from the tracked state gets more than half as close;
    the second, simulated, would end farther off than it starts (the soft loop
    overshoots), so it is not run, and the run stops planning there, before its REPLANS,
    where the first re-plan left the arm."""
    start = paper.state(PAPER_START)
    target = reachable_target(paper, start, np.array([0.4, -1.9, 1.2]))[:2].tolist()
    said = []
    soft = RunContext.for_model(paper, tracking="pd", kp=2.0, kd=2.0, log=said.append)
    monkeypatch.setattr("reactionless.planning.capture.laws.APPROACH_RADIUS", 0.0)
    spec = {"target": target, "settle_time": 0.5}
    run = run_strategy(paper, start, "capture", spec, ctx=soft)
    m = run.metrics
    assert run.status == "timeout" and m["replans"] == 1 < REPLANS
    assert m["plan_law"] == "reactionless" and m["plan_laws"] == ["reactionless"] * 2
    assert any("tracked, would end" in line and "not run" in line for line in said)
    monkeypatch.setattr("reactionless.planning.capture.run.REPLANS", 1)
    once = run_strategy(paper, start, "capture", spec, ctx=soft)
    first = once.metrics["final_position_error_m"]
    assert once.metrics["replans"] == 1 and once.t[-1] == pytest.approx(run.t[-1])
    assert first < REPLAN_PROGRESS * m["follow_up_start_error_m"]
    assert m["final_position_error_m"] == pytest.approx(first)


def test_a_law_that_comes_closest_part_way_stops_there_at_rest(paper):
    """closest_law: a law whose path passes the goal and goes on is stopped, at rest, at
    the closest point within the stops; up to there it moves as the whole law does (every
    term scales with the progress rate), and a law ending at its closest is kept."""
    start = paper.state(PAPER_START)
    kin = ZeroMomentumKinematics(paper, start)
    y0 = kin.initial_vector(start)
    path = Transcription(kin, y0, independent_rows(paper), *joint_bounds(paper, 0.05), 16)
    far = reachable_target(paper, start, np.array([0.4, -1.9, 1.2]))
    Q, _, coupling = path.solve(far, initial_paths(path, far, np.random.default_rng(0), 0),
                                tol=1e-6)
    assert coupling < COUPLING_TOL
    law = path_law(path, Q)
    whole = law.profile(kin, y0, 200)
    ee = kin.terms(whole.y).ee
    goal = ee[len(ee) // 3].copy()  # passed a third of the way along
    lower, upper = joint_bounds(paper, 0.0)
    cut, profile = closest_law(kin, law, whole, goal, path.rows, lower, upper)
    assert 0.0 < cut.end < 1.0
    assert np.linalg.norm(kin.terms(profile.y[-1]).ee[:2] - goal[:2]) < 1e-6
    assert np.allclose(profile.yd[-1], 0.0, atol=1e-12)  # at rest at the end
    # the same curve: the cut profile's points lie on the whole law's, and so does the cut
    # law integrated afresh (its rates, which the reference in time uses, move along it)
    sigma_whole = progress(whole.t, law.ramp)[0]
    fresh = cut.profile(kin, y0, 200)
    for run in (profile, fresh):
        sigma_cut = cut.end * progress(run.t, cut.ramp)[0]
        for k in (len(run.t) // 4, len(run.t) // 2, len(run.t) - 1):
            q_whole = np.array([np.interp(sigma_cut[k], sigma_whole, whole.y[:, j])
                                for j in range(whole.y.shape[1])])
            assert np.allclose(run.y[k], q_whole, atol=2e-4)
    # a stop that the path meets before a third of the way: it stops before it
    q = whole.y[:, kin.na:]
    i = len(q) // 6
    j = int(np.argmax(np.abs(q[i] - q[0])))
    low, top = lower.copy(), upper.copy()
    if q[i, j] > q[0, j]:
        top[j] = q[i, j]
    else:
        low[j] = q[i, j]
    early, early_profile = closest_law(kin, law, whole, goal, path.rows, low, top)
    assert early.end < cut.end
    qe = early_profile.y[:, kin.na:]
    assert np.all(qe[:, j] >= low[j] - 1e-3) and np.all(qe[:, j] <= top[j] + 1e-3)
    # the search's miss of a law that leaves the stops is that of the plan stopped so, not
    # the distance from where the law ends
    stopped = float(np.linalg.norm((kin.terms(early_profile.y[-1]).ee - goal)[path.rows]))
    beyond = float(np.linalg.norm((kin.terms(whole.y[-1]).ee - goal)[path.rows]))
    assert stopped > 1e-3 and abs(stopped - beyond) > 1e-3
    assert profile_miss(kin, whole, goal, path.rows, low, top, 1e-3) == pytest.approx(stopped)
    assert profile_miss(kin, whole, goal, path.rows, lower, upper, 1e-3) == pytest.approx(beyond)
    end = kin.terms(whole.y[-1]).ee
    assert closest_law(kin, law, whole, end, path.rows, lower, upper)[0] is law


@settings(max_examples=15, deadline=None)
@given(st.lists(st.floats(-2.5, 2.5), min_size=3, max_size=3), st.floats(0.0, 2 * np.pi),
       st.floats(0.01, 0.1))
def test_the_approach_is_reactionless_and_reaches_a_near_target_away_from_singularities(
        q, heading, distance):
    """Paper robot, any start at rest, a target ``distance`` m off the end-effector: the
    approach's rates are reactionless (the base's yaw unchanged to round-off), and where
    ``J_g P`` keeps a smallest singular value above twice the approach's band on the way
    the end-effector ends on the target (``J_g P`` of full row rank: locally
    controllable)."""
    model = builtin_model("paper-planar3")
    start = model.state(np.array(q))
    kin = ZeroMomentumKinematics(model, start)
    y0 = kin.initial_vector(start)
    rows = independent_rows(model)
    goal = kin.terms(y0).ee + distance * np.array([np.cos(heading), np.sin(heading), 0.0])
    reach = model.reach()
    law = approach_law(kin, y0, goal, rows, reach)
    prof = law.profile(kin, y0, 200)
    assert np.abs(prof.y[:, 0] - y0[0]).max() < 1e-12
    terms = kin.terms(prof.y)
    A = terms.Jg[:, rows, :] @ null_space_projector(terms.Hbm)
    smallest = np.linalg.svd(A, compute_uv=False)[:, -1].min()
    if prof.status != "failed" and smallest > 2 * APPROACH_BAND * reach:
        # within what a found plan needs (a tenth of the default capture tolerance); the
        # damping's lag grows as the singular value nears the band (7e-5 m at 0.06 m/rad)
        assert np.linalg.norm((terms.ee[-1] - goal)[rows]) < 1e-3


def test_a_long_paths_reference_has_knots_finer_than_its_steps(paper):
    """A 96-step path's reference keeps REFERENCE_KNOTS_PER_STEP knots a step (and its
    profile PROFILE_SAMPLES_PER_STEP samples), and computed torque tracks it to 2e-6 rad
    (measured 5.9e-7; with knots 0.19 s apart, two steps each, 1.4e-5 rad: a cubic over
    several steps leaves the path, and on a long path the arm drifts off it)."""
    path, goal, params = _paper_path(paper, 6)
    fine, Q, miss, coupling = _solved_on(path, goal, 96)
    law = path_law(fine, Q)
    profile = law.profile(path.kin, path.y0, 200)
    assert len(profile.t) == PROFILE_SAMPLES_PER_STEP * 96 + 1
    start = paper.state(PAPER_START)
    plan, T = timed_plan(paper, path.kin, path.y0, law, profile, params, t0=0.0)
    found = CapturePlan(plan, Q, miss, True, T, 1, 0, law, profile)
    ref = found.reference(0.2)
    assert np.diff(ref.t[ref.t < T]).max() <= T / (REFERENCE_KNOTS_PER_STEP * 96) + 1e-9
    run = plan_and_track(paper, start, plan, RunContext.for_model(paper), reference=ref)
    assert np.abs(run.q - ref.joint_angles(run.t)).max() < 2e-6
    assert attitude_change(run.base_quaternion) < 1e-9


def test_a_plan_that_stops_part_of_the_way_has_knots_per_step_it_runs(paper):
    """A law that runs a quarter of its 96-step path (``end`` 0.25: a tracking stage, a
    closest law) has REFERENCE_KNOTS_PER_STEP knots per step it runs, not per step of the
    whole path (four times as many knots, each a restart of the integrator under computed
    torque); the stage is still tracked to 2e-6 rad with the base still."""
    from dataclasses import replace

    path, goal, params = _paper_path(paper, 6)
    fine, Q, miss, coupling = _solved_on(path, goal, 96)
    law = replace(path_law(fine, Q), end=0.25)
    profile = law.profile(path.kin, path.y0, 200)
    plan, T = timed_plan(paper, path.kin, path.y0, law, profile, params, t0=0.0)
    ref = CapturePlan(plan, Q, miss, False, T, 1, 0, law, profile).reference(0.2)
    gaps = np.diff(ref.t[ref.t < T])
    assert gaps.max() <= T / (REFERENCE_KNOTS_PER_STEP * 24) + 1e-9
    assert gaps.min() > 0.9 * T / (REFERENCE_KNOTS_PER_STEP * 24)
    run = plan_and_track(paper, paper.state(PAPER_START), plan, RunContext.for_model(paper),
                         reference=ref)
    assert np.abs(run.q - ref.joint_angles(run.t)).max() < 2e-6
    assert attitude_change(run.base_quaternion) < 1e-9


def test_a_plan_is_timed_within_the_torque_limits(paper):
    """The feedforward torques of a law's profile (free-floating inverse dynamics, scaled
    by 1/T^2) are the torques computed torque applies along the plan; with a torque limit
    below them the plan takes longer, so that the run never saturates and the base stays
    still."""
    start = paper.state(PAPER_START)
    goal = reachable_target(paper, start, np.array([0.4, -1.9, 1.2]))
    params = parse_params("capture", {"target": goal[:2].tolist()})
    free = plan_capture(paper, start, FixedTarget(goal), params)
    predicted = unit_time_torques(paper, free.plan.kin, free.profile) / free.duration_s ** 2
    ctx = RunContext.for_model(paper)
    tracked = run_strategy(paper, start, "capture", {"target": goal[:2].tolist()}, ctx=ctx)
    np.testing.assert_allclose(np.abs(tracked.tau).max(axis=0), predicted, rtol=0.02)
    limit = 0.4 * predicted.max()
    limited = RunContext.for_model(paper, max_torque=limit)
    slow = plan_capture(paper, start, FixedTarget(goal), params, ctx=limited)
    assert slow.duration_s > free.duration_s
    peak = unit_time_torques(paper, slow.plan.kin, slow.profile) / slow.duration_s ** 2
    assert peak.max() == pytest.approx(TORQUE_SHARE * limit, rel=1e-6)
    run = run_strategy(paper, start, "capture", {"target": goal[:2].tolist()}, ctx=limited)
    m = run.metrics
    assert run.status == "captured" and m["saturated_time_s"] == 0.0
    assert np.abs(run.tau).max() <= limit and m["base_attitude_change_rad"] < 1e-6


def test_the_peak_torques_are_taken_between_the_profiles_samples(paper):
    """A profile sampled six times per period of its motion: the inverse dynamics along
    its interpolant find the peak torques of the motion itself (the profile sampled a
    thousand times as densely), where the samples and their rates' differences alone come
    22-30 % short (and a plan timed on them saturates)."""
    start = paper.state(PAPER_START)
    kin = ZeroMomentumKinematics(paper, start)
    y0, na = kin.initial_vector(start), kin.na
    shape = np.array([1.0, -0.5, 0.8])

    def profile(samples, amplitude=0.3, cycles=3.0):
        s = np.linspace(0.0, 1.0, samples)
        w = 2.0 * np.pi * cycles
        q = y0[na:] + amplitude * np.outer(np.sin(w * s), shape)
        qs = amplitude * w * np.outer(np.cos(w * s), shape)
        return SimpleNamespace(t=s, y=np.hstack([np.tile(y0[:na], (samples, 1)), q]),
                               yd=np.hstack([np.zeros((samples, na)), qs]))

    motion = unit_time_torques(paper, kin, profile(6001))
    np.testing.assert_allclose(unit_time_torques(paper, kin, profile(19)), motion, rtol=0.06)


def test_a_run_whose_tracking_drifts_off_its_plan_is_tracked_again_on_every_joint(
        paper, monkeypatch):
    """The plan made 0.02 rad away from where the arm starts: the reactionless feedback
    keeps the base still but cannot bring the arm onto the plan across the reaction null
    space, and the run ends off the target. Without an approach or re-plans to finish it,
    the plan is tracked again with the feedback on every joint, and captures."""
    start = paper.state(PAPER_START)
    goal = reachable_target(paper, start, np.array([0.4, -1.9, 1.2]))
    params = parse_params("capture", {"target": goal[:2].tolist()})
    ctx, tol = RunContext.for_model(paper), params.capture_tolerance
    off = paper.state(PAPER_START + 0.02 * np.array([1.0, -1.0, 1.0]) / np.sqrt(3.0))
    planned = plan_capture(paper, off, FixedTarget(goal), params)
    held = plan_and_track(paper, start, planned.plan, ctx, target=goal, tolerance=tol,
                          reference=planned.reference(ctx.knot_dt))
    assert held.status != "captured" and tracking_drift(held) > TRACKING_DRIFT
    assert attitude_change(held.base_quaternion) < 1e-12  # it kept the base still
    monkeypatch.setattr("reactionless.planning.capture.run.plan_capture", lambda *a, **k: planned)
    monkeypatch.setattr("reactionless.planning.capture.run.REPLANS", 0)
    monkeypatch.setattr("reactionless.planning.capture.laws.APPROACH_RADIUS", 0.0)
    run = run_capture(paper, start, params, ctx)
    m = run.metrics
    assert run.status == "captured" and m["tracking_feedback"] == "plain"
    assert m["tracking_drift_rad"] == pytest.approx(tracking_drift(held))
    assert 0 < m["base_attitude_change_rad"] < 0.01
    # the approach finishes the drifted run reactionlessly: no second tracking
    monkeypatch.setattr("reactionless.planning.capture.laws.APPROACH_RADIUS", 0.05)
    run = run_capture(paper, start, params, ctx)
    assert run.status == "captured" and run.metrics["tracking_feedback"] == "reactionless"
    assert run.metrics["base_attitude_change_rad"] < 1e-12
    # on its own plan the arm does not drift
    found = plan_capture(paper, start, FixedTarget(goal), params)
    on = plan_and_track(paper, start, found.plan, ctx, target=goal, tolerance=tol,
                        reference=found.reference(ctx.knot_dt))
    assert on.status == "captured" and tracking_drift(on) < TRACKING_DRIFT / 100


def test_the_joint_path_turns_the_base_a_share_of_the_straight_lines_turn_at_most(
        paper, monkeypatch):
    """The joint path's bound is the smaller of ``max_base_turn`` and a thousandth of what
    the straight joint line to its end turns the base (more on a longer line)."""
    start = paper.state(PAPER_START)
    q_goal = np.array([0.4, -1.9, 1.2])
    goal = reachable_target(paper, start, q_goal)
    search, path = _search(paper, start, goal)
    line = np.linspace(path.q0, q_goal, path.knots + 1)
    turn = line_turn(path, q_goal, 200)
    assert line_turn(path, 0.5 * (path.q0 + q_goal), 200) < turn
    kin = path.kin
    y = kin.initial_vector(start)
    assert turn >= abs(float(_line_yaw(kin, y, line)[-1]))
    Q, miss, coupling = path.solve(goal, line[1:], tol=search.tol)
    assert miss < search.tol and coupling < COUPLING_TOL  # this case solves on 48 steps
    found = search.exact(path, Q)
    assert found is not None
    kept = profile_turn(kin, found[-1])
    assert kept <= min(search.params.max_base_turn, JOINT_PATH_SHARE * turn)
    monkeypatch.setattr("reactionless.planning.capture.search.line_turn", lambda *a: 0.1 * kept)
    # a bound ten thousand times below what the path turns: no refinement gets there
    assert search.exact(path, Q) is None


def _line_yaw(kin, y0, line):
    """The base yaw (rad) at the end of each step of ``line`` (K + 1, n), midpoint rule."""
    yaw, out = 0.0, [0.0]
    for a, b in zip(line[:-1], line[1:], strict=True):
        y = y0.copy()
        y[kin.na:] = 0.5 * (a + b)
        yaw += float(kin.base_omega(b - a, kin.terms(y))[-1])
        out.append(yaw)
    return np.array(out)


def test_the_joint_paths_profile_keeps_to_its_path_between_long_steps(paper):
    """The joints' law run along a path of no length: DOP853 takes steps as long as its
    stability allows, and its dense output between them (the profile's knots) wandered
    1.5e-3 rad off the path, a base turn of 2.6e-5 rad; with the profile's step bounded
    the knots stay on the path and the base still."""
    start = paper.state(PAPER_START)
    search, path = _search(paper, start, reachable_target(paper, start, PAPER_START + 0.3))
    law = replace(path_law(path, np.tile(path.q0, (path.knots + 1, 1))), exact=True)
    ref = law.profile(path.kin, path.y0, 200)
    assert np.abs(ref.y[:, path.kin.na:] - path.q0).max() < 1e-9
    assert profile_turn(path.kin, ref) < 1e-12
    assert law.max_step < np.inf and replace(law, exact=False).max_step == np.inf
    held = replace(law, exact=False, hold_joints=True)
    assert held.max_step < law.max_step  # its end-effector term's gain is 100
    ref = held.profile(path.kin, path.y0, 200)
    assert np.abs(ref.y[:, path.kin.na:] - path.q0).max() < 1e-9


def test_a_stalled_message_says_where_the_gaits_stopped():
    """The one-site gaits' estimate beyond their cap and the stages' way left are named;
    a gait in stages not tried (None) or closed (0) is not."""
    from types import SimpleNamespace

    from reactionless.planning.capture.params import CaptureParams
    from reactionless.planning.capture.run import _stalled_message
    from reactionless.planning.capture.search import GAIT_MAX_KNOTS

    params = CaptureParams(target=[1.0, 0.0])
    info = {"search_budget_spent": False, "reactionless_reach_ratio": 0.5}
    reach = np.array([0.4, 0.2])
    stopped = SimpleNamespace(miss_m=0.25, gait_knots=GAIT_MAX_KNOTS + 1000, staged_left=0.17,
                              staged_budget_spent=False, staged_projection=None)
    message = _stalled_message(stopped, info, params, reach)
    assert "misses it by 0.25 m" in message
    assert f"about {GAIT_MAX_KNOTS + 1000} steps" in message
    assert message.endswith("loops closed in stages stopped 0.17 rad short of a goal configuration")
    assert "staged_gait_budget" not in message
    starved = SimpleNamespace(**{**vars(stopped), "staged_budget_spent": True})
    assert (f"stopped 0.17 rad short of a goal configuration at their budget of "
            f"{params.staged_gait_budget} configurations ([strategy] staged_gait_budget)"
            in _stalled_message(starved, info, params, reach))
    foreseen = SimpleNamespace(**{**vars(starved), "staged_projection": 2.6e7})
    assert (f"stopped 0.17 rad short of a goal configuration: at the rate they closed it the "
            f"whole way would take about 2.6e+07 configurations, beyond their budget of "
            f"{params.staged_gait_budget} configurations"
            in _stalled_message(foreseen, info, params, reach))
    for left in (None, 0.0):
        plain = SimpleNamespace(miss_m=0.25, gait_knots=None, staged_left=left,
                                staged_budget_spent=False, staged_projection=None)
        assert "stages" not in _stalled_message(plain, info, params, reach)


def test_an_approach_within_half_the_tolerance_is_tracked_where_the_run_ended_farther_off():
    """A 4.8 m target of a random 7-joint arm (benchmarks/capture_sets.py seed 801, case 0):
    the plan, 2.3e-5 m off as planned, is tracked to 10.3 mm off, just past the 10 mm
    tolerance; the reactionless approach from there is planned 2 mm off (not within a
    tenth of the tolerance, but within half of it and closer): it is tracked, and captures
    with the base still."""
    from oracles.sets import benchmark_case

    from reactionless.planning.capture.run import APPROACH_SHARE

    arm, case = benchmark_case("random7-s802", 801, 0)
    run = run_strategy(arm.model, arm.model.state(case.start_q), "capture",
                       {"target": list(case.target)})
    m = run.metrics
    assert run.status == "captured" and m["approach_time_s"] is not None
    assert m["approach_start_error_m"] > 0.01  # the plan as tracked missed
    planned = m["approach_planned_miss_m"]
    assert 0.001 < planned <= APPROACH_SHARE * 0.01
    assert m["base_attitude_change_rad"] < 1e-12 and not m["joint_limits_violated"]


def test_bound_held_counts_the_knots_near_a_bound():
    """The share of knots with any joint within BOUND_HELD_RAD of its bounds."""
    from reactionless.planning.capture.search import BOUND_HELD_RAD, bound_held

    path = SimpleNamespace(lower=np.array([-1.0, -2.0]), upper=np.array([1.0, 2.0]))
    Q = np.zeros((10, 2))
    Q[2, 0] = 1.0 - 0.5 * BOUND_HELD_RAD  # near the upper bound
    Q[5, 1] = -2.0 + 0.5 * BOUND_HELD_RAD  # near the lower bound
    Q[7] = [1.0 - 2.0 * BOUND_HELD_RAD, -2.0 + 2.0 * BOUND_HELD_RAD]  # not near either
    assert bound_held(path, Q) == pytest.approx(0.2)
    assert bound_held(path, np.zeros((4, 2))) == 0.0


def test_a_start_held_by_the_bounds_is_refined_after_the_carried_paths(monkeypatch):
    """On an arm with self-motion a solved start whose path is held by the joint bounds is
    not refined with the starts: here every start is taken as held (satellite-7dof, seed
    11's far set, case 4, whose 48-step law misses by 0.2 m and whose 192-step one gets
    there), the carried paths are off, and the search still captures, by the start refined
    afterwards."""
    from oracles.sets import benchmark_case

    import reactionless.planning.capture.search as search
    from reactionless.planning.capture.params import CaptureParams

    monkeypatch.setattr(search, "bound_held", lambda path, Q: 1.0)
    arm, case = benchmark_case("satellite-7dof", 11, 4)
    params = CaptureParams(target=list(case.target), continuation_budget=0)
    said = []
    found = plan_capture(arm.model, arm.model.state(case.start_q), FixedTarget(case.target),
                         params, ctx=RunContext(log=said.append))
    held = [k for k, line in enumerate(said) if "held by the joint bounds on 100%" in line]
    refined = [k for k, line in enumerate(said) if "a start held by the joint bounds, refined"
               in line]
    assert held and refined and max(held) < min(refined)
    assert found.found and found.miss_m < params.capture_tolerance / 10


def test_a_target_that_outruns_the_intercepts_is_named_in_the_message(paper):
    """A target drifting 0.1 m/s away from the paper robot: the one intercept plan it gets
    ends 2.55 m behind it, beyond the arm's reach by then, and the message says so; where
    the target stays within reach the message points at max_joint_rate instead."""
    start = paper.state(PAPER_START)
    result = run_strategy(paper, start, "capture",
                          {"target": [2.8, -0.5], "target_velocity": [0.1, 0.0]})
    m = result.metrics
    assert result.status == "timeout" and m["intercept_miss_m"] > 2.0
    assert (f"the target moves {m['intercept_miss_m']:.3g} m past the plan's goal while the "
            "plan runs") in result.message
    assert result.message.endswith("by then it is beyond the arm's reach")
    params = parse_params("capture", {"target": [2.8, -0.5], "max_joint_rate": 0.3})
    found = SimpleNamespace(intercept_plans=3, intercept_miss_m=0.2, duration_s=40.0,
                            plan=SimpleNamespace(t0=0.0))
    text = _outrun(paper, start, FixedTarget(np.array([2.8, -0.5, 0.0])), found, params)
    assert text == ("; the target moves 0.2 m past the plan's goal while the plan runs (40 s, "
                    "after 3 intercept plans): a higher max_joint_rate (now 0.3 rad/s) makes "
                    "the plans shorter")
