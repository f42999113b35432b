"""The ``capture`` strategy's parameters (:class:`CaptureParams`) and their defaults.

Lengths in m, angles in rad, times in s, in the inertial frame; see
:mod:`reactionless.planning.capture` for the method they steer.
"""

from __future__ import annotations

import numpy as np
import pydantic

from reactionless.model.urdf import inertia_problem
from reactionless.planning.absorption import DEFAULT_ABSORB_FREQUENCY
from reactionless.planning.base import StrategyParams
from reactionless.planning.targets import DEFAULT_CAPTURE_TOLERANCE

DEFAULT_CAPTURE_RATE = 0.5  # rad/s, largest planned joint rate
DEFAULT_KNOTS = 48
DEFAULT_SAMPLES = 200
DEFAULT_RESTARTS = 3
DEFAULT_LIMIT_MARGIN = 0.05  # rad
# rad: the base turn a plan whose joints run along the solved path itself may make (where
# no reactionless law follows it); the midpoint rule's residual falls with the square of
# the step, so the path is refined until it is within (up to MAX_KNOTS steps)
DEFAULT_MAX_BASE_TURN = 1e-5
# rad, kept by the searched path beyond the margin: the law strays from the path by up to
# a few 1e-4 rad, and would meet the plan's stop where the path runs along a limit
PATH_CLEARANCE = 0.005
DEFAULT_GAITS = 3  # loop gaits solved at most when no start reaches the target
DEFAULT_SEARCH_BUDGET = 2_000_000  # configurations evaluated by the search at most
DEFAULT_CONTINUATION_BUDGET = 30_000_000  # configurations the continuation evaluates at most
# steps of the longest loop gait closed in stages: a 6-joint arm's far target took 76 399
# (random6-s1601 seed 1601 case 0, 2.6 m; the gaits' estimate 28 088; 7.9 hours of motion)
DEFAULT_STAGED_GAIT_STEPS = 131_072
# configurations the gait closed in stages evaluates at most, apart from the search's: the
# Kinova's seed 0 far cases 1 and 2 close within 9 million (case 1: 105 stages, 42 115
# steps, 9.5 hours of motion), not within 3 million; stages that close the way too slowly
# to get there within it are given up past a third of it (search.STAGED_PROJECTION_SHARE)
DEFAULT_STAGED_GAIT_BUDGET = 9_000_000


class CaptureParams(StrategyParams):
    """Parameters of ``capture``.

    Attributes
    ----------
    target : list of float
        End-effector goal, m, inertial frame ([x, y] for a planar model): the grasp point
        at ``t = 0``.
    target_velocity : list of float or None
        The target body's velocity at ``t = 0``, m/s, relative to the Hill frame (the
        inertial frame when ``target_orbit_rate`` is 0): see
        :class:`~reactionless.planning.targets.MovingTarget`.
    target_orbit_rate : float
        Mean motion of the reference orbit, rad/s: the target moves relative to the
        system by the Clohessy-Wiltshire equations (0: a straight drift).
    target_handle : list of float or None
        The grasp point less the target body's centre at ``t = 0``, m.
    target_spin : list of float or None
        The target body's angular velocity (3,), rad/s, inertial frame (about z on a
        planar model).
    target_mass : float or None
        The target body's mass, kg: with it, the run reports the grasp's impact at capture
        (:func:`~reactionless.dynamics.impact.grasp_impact`; metrics ``impact_*``).
    target_inertia : list of float or None
        The target body's principal moments of inertia about its centre (3,), kg m^2,
        along the inertial axes at ``t = 0`` (turning with it); default that of a uniform
        sphere of 0.5 m radius of ``target_mass``. Given, a ``target_spin`` off the
        principal axes tumbles (:class:`~reactionless.planning.targets.MovingTarget`).
    absorb_duration : float or None
        With ``target_mass``: after a capture, the gripper holds the target rigidly
        (:func:`~reactionless.dynamics.impact.weld_impact`) and the arm absorbs its
        momentum for this long, s (:func:`~reactionless.planning.absorption.absorb`;
        metrics ``weld_*`` and ``absorb_*``, the run's :attr:`absorption`). None: no such
        phase.
    absorb_frequency : float
        The hold's natural frequency, rad/s (critically damped).
    match_velocity : bool
        For a moving target: arrive moving with the grasp point instead of at rest. The
        plan stops :data:`MATCH_STANDOFF` capture tolerances short of it, and a reactionless
        stage (:func:`plan_matching`) then brings the end-effector onto it with its
        velocity: the speed relative to the grasp point at capture, and the grasp's
        impact, shrink (metrics ``match_*``).
    capture_tolerance : float
        Capture radius, m.
    max_joint_rate : float
        Largest planned joint rate, rad/s: it sets the duration.
    min_duration : float
        Shortest plan, s.
    settle_time : float
        Time tracked after the plan ends, s.
    knots : int
        Steps of the path's transcription.
    samples : int
        Samples of ``s`` at which the planned rates are checked against
        ``max_joint_rate``.
    restarts : int
        Starts of the search after the first (the straight line to the nearest goal
        configuration).
    seed : int
        Seed of the random starts (the search is deterministic for a seed).
    limit_margin : float
        Distance kept from the joint position limits, rad (m on a prismatic joint), or a
        quarter of a shorter joint's range: the plan stops there (the searched path keeps
        :data:`PATH_CLEARANCE` more; see :func:`~reactionless.planning.capture.plans.joint_bounds`).
    gaits : int
        Loop gaits at one site solved at most when no start reaches the target, and, where
        nothing else gets there, one gait closed in stages (0: none of either); see
        :mod:`reactionless.planning.gaits`.
    staged_gait_steps : int
        Steps (of at most 0.08 rad) of the longest loop gait closed in stages, the last
        resort (not tried where the gaits' estimate is longer). Far targets of arms whose
        loops move the joints little take tens of thousands: plans of hours, tracked in
        minutes. Lower it for shorter plans and quicker stalls.
    staged_gait_budget : int
        Configurations the gait closed in stages evaluates at most (its stages' walks and
        their laws' samples), counted apart from ``search_budget``: it runs where the
        other routes spent theirs. A stage of a 6-joint arm's far target costs 30-60
        thousand. Past a third of it the stages are given up where the way they have
        closed so far projects beyond it. Raise it where the stages stop short for want
        of it (the stall message says so), lower it for quicker stalls.
    continuation_budget : int
        Where no start or loop gait reaches the target, an exact path is carried to one
        that does in steps, each solved from the last (the joint-space line's residual
        homotopy, :meth:`_Search.homotopy`, then the resting path's continuation in the
        target, :meth:`_Search.continued`), evaluating at most this many configurations
        (counted as ``search_budget`` counts them, apart from it; 0: neither).
    max_base_turn : float
        Where no law that keeps the base still to round-off follows a solved path (it
        passes a singularity of ``J_g P``), the joints may run along the path itself
        (:meth:`_Search.exact`): the base then turns by what the transcription leaves of
        eq. (3), rad; such a plan is kept only when that is at most this (the path refined
        until it is), and at most :data:`JOINT_PATH_SHARE` of the base turn of the
        straight joint line to the path's end. 0: only laws reactionless to round-off.
    search_budget : int
        Configurations whose kinematic terms the search evaluates at most (one
        configuration of one transcription step, or of one gait step, is one). Past it,
        no start or gait is begun and the best path so far is kept. It bounds the
        search's time deterministically (the same result on every machine): 5-10
        thousand configurations a second on one core, so the default is a few minutes.
    """

    target: list[float]
    target_velocity: list[float] | None = None
    target_orbit_rate: float = pydantic.Field(0.0, ge=0)
    target_handle: list[float] | None = None
    target_spin: list[float] | None = None
    target_mass: float | None = pydantic.Field(None, gt=0)
    target_inertia: list[pydantic.PositiveFloat] | None = pydantic.Field(
        None, min_length=3, max_length=3)
    absorb_duration: float | None = pydantic.Field(None, gt=0)
    absorb_frequency: float = pydantic.Field(DEFAULT_ABSORB_FREQUENCY, gt=0)
    match_velocity: bool = False
    capture_tolerance: float = pydantic.Field(DEFAULT_CAPTURE_TOLERANCE, gt=0)
    max_joint_rate: float = pydantic.Field(DEFAULT_CAPTURE_RATE, gt=0)
    min_duration: float = pydantic.Field(5.0, gt=0)
    settle_time: float = pydantic.Field(2.0, ge=0)
    knots: int = pydantic.Field(DEFAULT_KNOTS, ge=4, le=1000)
    samples: int = pydantic.Field(DEFAULT_SAMPLES, ge=10, le=100_000)
    restarts: int = pydantic.Field(DEFAULT_RESTARTS, ge=0, le=100)
    seed: int = 0
    limit_margin: float = pydantic.Field(DEFAULT_LIMIT_MARGIN, ge=0)
    gaits: int = pydantic.Field(DEFAULT_GAITS, ge=0, le=100)
    staged_gait_steps: int = pydantic.Field(DEFAULT_STAGED_GAIT_STEPS, ge=0)
    staged_gait_budget: int = pydantic.Field(DEFAULT_STAGED_GAIT_BUDGET, ge=0)
    continuation_budget: int = pydantic.Field(DEFAULT_CONTINUATION_BUDGET, ge=0)
    search_budget: int = pydantic.Field(DEFAULT_SEARCH_BUDGET, ge=1)
    max_base_turn: float = pydantic.Field(DEFAULT_MAX_BASE_TURN, ge=0)

    @pydantic.model_validator(mode="after")
    def _a_physical_target(self):
        if self.absorb_duration is not None and self.target_mass is None:
            raise ValueError("absorb_duration needs target_mass (the body the arm holds)")
        if self.target_inertia is not None:
            problem = inertia_problem(np.diag(self.target_inertia))
            if problem is not None:
                raise ValueError(f"target_inertia: {problem}")
        return self
