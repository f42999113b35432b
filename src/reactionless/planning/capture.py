"""Strategy ``capture``: one reactionless joint path that ends with the end-effector on the target.

The reactionless joint rates at a configuration are the null space of ``H~bm`` (eq. 3, 8);
a path whose rates stay there never turns the base. On the paper's arm that distribution
is 2-D in a 3-D joint space and not integrable (eq. 9-11), so by Chow's theorem every
joint configuration can be reached with the base still; the same holds on the spatial arms
whose reactionless fields bracket-generate. A target is therefore capturable when some
arm configuration puts the end-effector there. This strategy searches for such a path
directly instead of growing it greedily (HDC) or along a straight line (task space):

* **Transcription.** The path is ``K`` (``knots``) equal steps of normalised time ``s``;
  the unknowns are the joint angles at the knots, and each step satisfies eq. (3) at its
  midpoint, ``H~bm(q_{k-1/2}) (q_k - q_{k-1}) = 0``, with the end-effector at the last knot
  on the target (zero momentum: CoM fixed, base attitude unchanged). Limited joints are
  written ``q = c + r sin z``, so that the path stays within the limits less
  ``limit_margin`` and a knot on a limit leaves it as readily as it came (see
  :class:`Transcription`). The end configuration is free: any arm configuration on the target.
* **Budget.** The search evaluates at most ``search_budget`` configurations (checked in
  every iteration): deterministic, the same plan on every machine for a seed.
* **Search.** Levenberg-Marquardt on those residuals (a sparse Jacobian by finite
  differences: one stack of configurations per iteration), from the straight line in
  joint space to the goal configuration nearest the start, then from seeded starts with
  loops (``restarts``), until the end-effector misses the target by less than
  ``capture_tolerance / 1000`` and eq. (3) holds to :data:`COUPLING_TOL` on every step.
  Straight lines are seldom reactionless; the iteration bends them into the loops that a
  non-integrable distribution needs (the Lie-bracket motions). A start the iteration
  leaves unsolved is polished again on its own steps and on :data:`RESCUE_FACTORS` times
  them (it often stalls a few iterations short, or needs finer steps for its loops). A
  solved path whose law (below) misses the target is solved again on
  :data:`REFINE_FACTOR` (or 2) times the steps from its own spline (mesh refinement, up to
  :data:`MAX_KNOTS` steps): what the midpoint rule leaves of eq. (3) between the knots
  falls with the square of the step. On an arm without self-motion a path with a
  :func:`jump` (one step far longer than the others: the midpoint rule holds across it, no
  continuous path is near) is not refined: its refinement keeps the jump (on a redundant arm
  the end-effector law needs no continuous joint path, and a refined one can get there).
* **Joint path.** A solved path can pass close to a singularity of ``J_g P`` (on an arm
  without self-motion, a 6-joint one, the end-effector then moves in two directions only),
  where neither law follows it: they end tenths of a metre off. Where no start's law gets
  there, the joints are run along the closest solved path itself (``PathLaw(exact=True)``,
  :meth:`_Search.exact`): the arm goes where the path goes, and the base turns by what the
  midpoint rule leaves of eq. (3) between the knots, which falls with the square of the
  step; the path is refined until that turn is within ``max_base_turn`` (metrics
  ``plan_law`` and ``planned_base_turn_rad`` of the first plan, ``plan_laws`` of every
  plan tracked, the re-plans' included).
* **Loop gaits.** Where no start gets there (the goal configurations lie off the
  reactionless leaf through the start, and the distribution is nearly integrable, so the
  iteration's loops stay too small), :mod:`reactionless.planning.gaits` builds the
  loops explicitly: approach a site where loops move the joints most, go round rings of
  null-space inputs whose areas Newton's method sizes to make the motion the null space
  lacks, approach the goal configuration; the knots, reactionless step by step, are
  polished into an exact transcription (up to :data:`GAIT_MAX_KNOTS` steps). Such paths
  are long: they trade duration for a base that stays still.
* **Continuation.** Where no start nor gait gets there, a path exact at every step is
  carried to an exact reactionless path to the target in steps, each solved from the one
  before, so that the loops a far target needs grow step by step instead of having to be
  found from a straight line in one go. First the residual homotopy
  (:meth:`_Search.homotopy`): the straight line in joint space to the goal configuration
  nearest the start reaches the target but turns the base; the coupling residuals of its
  steps are taken off a little at a time, its long steps split. Then the continuation in
  the target (:meth:`_Search.continued`): the path at rest (exact for the end-effector's
  start) while the goal moves along the straight line from the end-effector's start (then
  along the end-effector's path on that joint-space line), the steps refined where they
  grow long; one that stalls leaves its exact path so far as the closest.
* **Law.** The plan integrates rates in the reaction null space (eq. 13's projector, so
  they are exactly reactionless) that make the end-effector follow the path's own
  end-effector curve and the joints the path's cubic spline where the end-effector leaves
  them free, traversed with a quintic smoothstep, or on a long path a smooth trapezoid
  (rest, and zero acceleration, at both ends): :class:`PathLaw`. What the midpoint rule
  leaves of eq. (3) between the knots therefore does not add up to a miss at the end.
  Where that law misses all the same (a long path, along which the arm drifts in its
  self-motions), the law that holds the joints alone on the path is tried, and the closer
  of the two kept. Where neither ends on the target, the end-effector law is run in
  pieces of :data:`ANCHOR_STEPS` steps, the rest of the path polished exact again from
  where each piece ends (:class:`AnchoredLaw`): a reactionless path is unstable to follow
  (what a law leaves off it in the directions the null space lacks grows along its loops).
* **Approach.** On planar arms of three joints or more and spatial arms of six or more, ``J_g P``
  (the end-effector Jacobian on the reaction null space) has full row rank away from its
  singularities: small end-effector motions need no base rotation. A law that ends near
  the target, within :data:`APPROACH_RADIUS` of the reach, is followed by the approach of
  :func:`approach_law` (the straight line of eq. 15 and the quintic of eq. 17, in the null
  space), and the search takes the approach's miss as the plan's. When a tracked plan
  ends off the target (a long plan's tracking drifts in the joint directions that the
  reactionless feedback cannot correct), the approach is planned again from the tracked
  state, and run when its profile ends on the target.
* **Follow-up.** On arms without self-motion (a planar arm of three joints, a spatial one of
  six: ``J_g P`` square) a law cannot absorb what the midpoint rule leaves of eq. (3)
  between the knots, and a solved path's law can end centimetres off; where the straight
  approach meets a fold of the end-effector's reactionless map it cannot finish. A law
  that ends within :data:`FOLLOW_UP_RADIUS` of the reach is then followed by a search from
  its end (a short path, whose law drifts little; :data:`FOLLOW_UP_SHARE` of the budget),
  and the search takes that search's miss as the plan's; a law that drifts past the joint
  stops (its path runs along a limit) is first tried on its path polished
  :data:`CLEARANCE_FACTOR` times that excess farther from them.
* **Planning again.** A plan is an estimate of where the arm goes: a long path's law, and
  its tracking, drift. Where the tracked arm ends, at rest, off the target (the approach
  included), the run searches again from there (:func:`_replan_stages`): up to
  :data:`REPLANS` searches, each tracked when its plan would end within
  :data:`REPLAN_PROGRESS` of the distance it starts from, the next only when the last got
  that much closer.
* **Timing.** The path does not depend on how fast it is run: the duration ``T`` is the
  shortest that keeps every planned joint rate within ``max_joint_rate`` (and the model's
  rate limits), at least ``min_duration``, and the feedforward torques within
  :data:`TORQUE_SHARE` of the run's torque limits (URDF efforts or ``[control]
  max_torque``; in space they scale as ``1/T^2``: :func:`unit_time_torques`).
* **Stages.** A found plan whose law runs in pieces is tracked :data:`TRACK_STAGE_STEPS`
  steps of its path at a time (:func:`_staged`): the tracking drifts off a long path as a
  whole-path law does, so each stage is planned from the tracked state at rest, on the
  rest of the path polished exact from there (metric ``tracking_stages``).
* **Reference and tracking.** The law is integrated in ``s`` with the project's DOP853
  (:meth:`PathLaw.profile`: the end point and the peak rates; a path whose law needs more
  than :data:`PROFILE_STEPS_PER_KNOT` steps per knot is one it cannot follow, and its
  profile ends there, never good enough); that profile, rescaled to
  time, is the reference (:meth:`CapturePlan.reference`; a plan that meets a joint limit
  is integrated in time with its stop, :class:`~reactionless.planning.tracking.Plan`),
  tracked in full dynamics by the run's controller
  (:func:`~reactionless.planning.tracking.plan_and_track`). Computed torque keeps the
  base still there, its feedback reactionless too. Where the run does not capture (its
  approach and re-plans included) and the first plan's tracking drifted off its reference
  by more than :data:`TRACKING_DRIFT` (the feedback cannot pull the arm back across the
  null space), that plan is tracked again, and followed up as before, with the feedback
  on every joint, and kept where it captures or ends closer (metrics
  ``tracking_feedback``: ``reactionless`` or ``plain``; ``tracking_drift_rad``): the joints
  then follow the reference, and the base turns by what the tracking error and the
  reference's spline between its knots leave.

Statuses: ``captured``; ``stalled`` when no path reaching the target was found (the
closest one found is run, stopped at rest where it comes nearest the target within the
joint stops (:func:`closest_law`), its tracking bounded by :data:`STALLED_TRACKING_STEPS`
integrator steps, and reported); otherwise the tracking's own.

**Moving targets.** A target is a :class:`~reactionless.planning.targets.Target`: a
position and a velocity over time (a drift, relative orbital motion, a spinning grasp
handle: :class:`~reactionless.planning.targets.MovingTarget`). The plan intercepts it:
it aims at the target's position at the plan's end, the duration of the plan to the
previous aim deciding when that is (:data:`INTERCEPT_PLANS` searches at most), and the
approach from the tracked state does the same; the run is captured when the end-effector
is within the tolerance of the target's position at the same time. The arm arrives at
rest: the speed relative to the grasp point at capture (``capture_relative_speed_m_s``) is
the target's own, unless ``match_velocity``: then the plan stops short of the grasp point
(:class:`StandoffTarget`) and a reactionless stage meets it at its velocity
(:func:`plan_matching`). With ``target_inertia`` a spin off the body's principal axes
tumbles.

**Grasp impact.** With ``target_mass`` (and ``target_inertia``) the run reports the
plastic impact of grasping the free target at the capture sample (:func:`impact_metrics`,
:func:`~reactionless.dynamics.impact.grasp_impact`); with ``absorb_duration`` the gripper
then holds it (:func:`~reactionless.dynamics.impact.weld_impact`) and the arm absorbs its
momentum (:func:`absorption_stage`, :mod:`reactionless.planning.absorption`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import pydantic
import scipy.sparse as sp
from scipy.interpolate import CubicHermiteSpline, make_interp_spline
from scipy.optimize import least_squares
from scipy.sparse.linalg import factorized

from reactionless.control import PD, torque_limits
from reactionless.dynamics.eom import free_base_solve, pinocchio_mass_and_bias
from reactionless.dynamics.impact import grasp_impact, weld_impact
from reactionless.dynamics.kinematics import end_effector_position
from reactionless.dynamics.reactionless import null_space_projector
from reactionless.errors import PlanningError
from reactionless.math.rotations import normalised_quaternion, quat_rotate
from reactionless.metrics.core import attitude_change
from reactionless.model.robot import FloatingBaseModel, State
from reactionless.model.urdf import inertia_problem
from reactionless.planning.absorption import (
    ABSORPTION_METRICS,
    DEFAULT_ABSORB_FREQUENCY,
    absorb,
    absorption_metrics,
)
from reactionless.planning.base import RunContext, StrategyParams, register
from reactionless.planning.common import finish, independent_rows, joint_limit_event
from reactionless.planning.gaits import CLEARANCE as GAIT_CLEARANCE
from reactionless.planning.gaits import planes, steer
from reactionless.planning.kinematics import KinematicTerms, ZeroMomentumKinematics
from reactionless.planning.reference import Reference, integrate_reference, knot_times
from reactionless.planning.targets import (
    DEFAULT_CAPTURE_TOLERANCE,
    Target,
    as_target,
    body_motion,
    capture_sample,
    check_reachable,
    moves,
    moving_target,
    target_vector,
)
from reactionless.planning.tracking import Plan, plan_and_track
from reactionless.simulation import Q_REF, SimulationResult

DEFAULT_CAPTURE_RATE = 0.5  # rad/s, largest planned joint rate
# m^2, a target body's squared radius of gyration when its inertia is not given: a uniform
# sphere of 0.5 m radius (I = 2/5 m r^2)
DEFAULT_TARGET_GYRATION_SQ = 0.4 * 0.5**2
DEFAULT_KNOTS = 48
DEFAULT_SAMPLES = 200
DEFAULT_RESTARTS = 3
DEFAULT_ITERATIONS = 150
STALL_ITERATIONS = 15
COUPLING_TOL = 1e-10  # rad, largest scaled residual of eq. (3) on a step of the path
SMOOTHING = 1e-2  # weight of the penalty on bends in the search's first stage
PATH_GAIN = 10.0  # per unit s, pull of the law back onto the transcribed path
# Steps of a path per piece of an AnchoredLaw: where each ends, the rest of the path is
# solved again from where the law got to. On a UR5 on a bus (6 joints, a 530-step path of
# the residual homotopy, both whole-path laws 0.6-0.7 m off) 16 steps a piece ended
# 2.9e-6 m from the target (0.65 million configurations); with 48 the law had left the
# path by 4.4 rad where the seventh piece ended, and the rest did not polish from there
ANCHOR_STEPS = 16
# Levenberg-Marquardt iterations at most for the rest of such a path (it starts from the
# rest as it was, a configuration or so off: a few iterations where it solves)
ANCHOR_ITERATIONS = 50
# Steps of such a path per stage of its tracking (_staged): each stage is planned from the
# tracked state at rest, the rest of the path polished from there. The UR5's 768-step
# plan, tracked whole, drifted 1.27 m off; in stages of 32 steps each ended within
# 1e-8 .. 3e-6 rad of its plan, and the 24th captured (t = 165 s)
TRACK_STAGE_STEPS = 32
# rad, any joint at any sample: a tracked run whose joints leave their reference by more
# has drifted off it (the reactionless feedback tracks to ~1e-6 rad where it holds; on
# random6-s72 seed 71 case 0 a 768-step plan's run drifted 0.26 rad past a joint limit),
# and, where the run does not capture, is tracked again with the feedback on every joint
# (run_capture)
TRACKING_DRIFT = 1e-3
JOINT_PATH_GAIN = 50.0  # per unit s, the same for the law that holds the joints on the path
END_FADE = 0.1  # of the progress, over which that law fades the end-effector term in
DAMPING = 1e-3  # damped least squares of the law's end-effector rows, times the reach
SINGULAR_BAND = 0.05  # times the reach: below it, the law's damping grows
# the same for the approach: its line is short, and a wider band leaves the end-effector
# short of the target (measured: 2 mm of 3.7 mm left with 0.05, 3e-6 m with 0.005)
APPROACH_BAND = 0.005
DEFAULT_LIMIT_MARGIN = 0.05  # rad
# rad: the base turn a plan whose joints run along the solved path itself may make (where
# no reactionless law follows it); the midpoint rule's residual falls with the square of
# the step, so the path is refined until it is within (up to MAX_KNOTS steps)
DEFAULT_MAX_BASE_TURN = 1e-5
# and at most this share of what the straight joint line to the path's end turns the base
# (a motion that ignores eq. 3, as GJM's: on a target so near that the line turns the base
# by 1e-3 rad, 1e-5 rad would be only a hundredth of it)
JOINT_PATH_SHARE = 1e-3
# rad, kept by the searched path beyond the margin: the law strays from the path by up to
# a few 1e-4 rad, and would meet the plan's stop where the path runs along a limit
PATH_CLEARANCE = 0.005
# times the reach: a law ending this close to the target, not close enough, is followed by
# the reactionless approach from its end (the search's miss is then the approach's)
APPROACH_RADIUS = 0.05
FD_STEP = 1e-6
RATE_MARGIN = 1.03
# of each joint's torque limit, the plan's feedforward torques at most: the feedback and
# what the samples miss take the rest (a plan that saturates leaves its reference in the
# directions the reactionless feedback cannot correct)
TORQUE_SHARE = 0.5
# The peak feedforward torques are taken on the profile's cubic Hermite resampled this many
# times more densely (at most TORQUE_SAMPLES samples): on a 6-joint arm whose law passes
# near a fold of J_g P the accelerations peak between the profile's samples (random6-s41
# seed 41 case 0: 4.7x / 5.9x the samples' peak at 4x / 16x, and the run saturated)
TORQUE_RESAMPLING = 8
TORQUE_SAMPLES = 20_000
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
# Re-plans from the tracked state at most, after the first plan (and its approach) ended
# off the target; each is tracked only when it would end within REPLAN_PROGRESS of the
# distance it starts from, and the next only when the last tracked one got that much closer
# (a search that finds no path still shortens the way: on random 6-joint arms the closest
# plans ended 0.08-0.4 of the distance off)
REPLANS, REPLAN_PROGRESS = 4, 0.5
# rad: a plan that found no path stops this far inside the stops at least (closest_law)
STOP_CLEARANCE = 1e-3
GAIT_PROBES = 192  # probe rings of the loop gaits' sites: 192 / planes sites
GAIT_GOALS = 8  # goal configurations paired with them
#: rad, kept by the loop gaits' goal configurations inside the path's bounds: twice the
#: clearance every gait knot keeps (a goal on a bound makes every gait to it refused)
GAIT_GOAL_CLEARANCE = 2 * GAIT_CLEARANCE
# where the goal configuration's least squares from the start ends off the goal (a local
# minimum), it starts again from this many seeded draws within the limits
GOAL_DRAWS = 8
GOAL_DRAW_SEED = 0
DEFAULT_GAITS = 3  # loop gaits solved at most when no start reaches the target
DEFAULT_SEARCH_BUDGET = 2_000_000  # configurations evaluated by the search at most
DEFAULT_CONTINUATION_BUDGET = 15_000_000  # configurations the continuation evaluates at most
REFINE_FACTOR = 4  # a solved path whose law misses is solved again on this many times the steps
POLISH_ITERATIONS = 400  # at most, polishing a path on finer steps (it stops when it stalls)
RESCUE_FACTORS = (1, 2, 4)  # an unsolved start is polished again on these many times its steps
MAX_KNOTS = 768  # steps of the finest transcription
GAIT_MAX_KNOTS = 4096  # steps of the longest loop gait
RAMP_STEPS = 24  # steps of the path over which a long path's progress ramps up (and down)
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
CONTINUATION_REFINE_STEP = 0.2
# rad: a path with a longer step is refused (past MAX_KNOTS it cannot be refined, and the
# midpoint rule on such a step is no continuous path: on the Panda a 3.4 rad step, whose law
# then left the stops by 1.2-1.6 rad)
CONTINUATION_LONGEST_STEP = 2 * CONTINUATION_REFINE_STEP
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
# DOP853 on the law in s: its steps are set by the path's knots (the law's third
# derivative jumps at each) as much as by the tolerance. 1e-6 rad on joint angles is
# micrometres at the end-effector against the 1 mm a plan must end within; 1e-8 / 1e-9
# took 1.4-1.5x the time for the same captures (random7-s9 seed 29 case 0: 71.8 s against
# 50.8 s; satellite-7dof case 3: 18.6 s against 12.4 s)
PROFILE_RTOL, PROFILE_ATOL = 1e-6, 1e-7
# DOP853's steps on the law at most: per knot of the path, and besides. A followable path
# takes 12-25 right-hand sides (1-2 steps) a knot; a wild one can take millions of steps
PROFILE_STEPS_PER_KNOT, PROFILE_MIN_STEPS = 20, 2000
# The profiles of the laws with a strong joint feedback (the joint path, gain 50; the law
# that holds the joints, 50 and 100) step at most this over that gain per unit s (and the
# progress law's peak rate): the knots are DOP853's dense output, and between steps as long
# as its stability allows on a smooth path (the gain times the step near 6) they wander off
# the steps' own ends. The joint path along a path of no length: steps' ends 1.6e-6 rad
# off, knots 1.5e-3 rad off and 2.6e-5 rad of base turn; steps of at most 0.05 (this over
# 50): 1.6e-12 rad and 5e-14 rad, at twice the right-hand sides. The law that holds the
# joints there: knots 3.6e-3 rad off (2.0e-3 on satellite-7dof), 2.6e-14 bounded
PROFILE_STIFF_STEP = 2.5
# samples of the law's profile, and knots of the reference in time, a step of the path at
# least: tracked, a 192-step, 18 s satellite-7dof plan ended 6.8 cm off with 1 knot a step
# (and 200 samples), 9.3 cm with 4 knots and 200 samples, 2.6 mm with 4 knots and 8 samples
PROFILE_SAMPLES_PER_STEP, REFERENCE_KNOTS_PER_STEP = 8, 4
# DOP853 steps at most when tracking the closest path of a search that found none (a path
# the law cannot follow can make the closed loop take millions: 50 000 for 21 s of one);
# a capture takes about 330-4 600 (right-hand sides / 12: the paper robot's 13 s plan,
# satellite-7dof's 12 s one, a 143 s loop gait), and STALLED_STEPS_PER_KNOT more a knot of
# its reference: the integrator restarts at each (a 28 s, 192-step plan of random6-s1, 825
# knots, took more than 20 000 to t = 16 s and ended 11 cm off the target unbounded)
STALLED_TRACKING_STEPS, STALLED_STEPS_PER_KNOT = 20_000, 40
#: Searches at most to aim a plan at a moving target's position at the plan's end.
INTERCEPT_PLANS = 3
#: An intercept's next plan lasts this many times the last one at least (:func:`intercept_aim`).
INTERCEPT_SLACK = 1.25
#: With ``match_velocity``: the plan stops this many capture tolerances short of the moving
#: grasp point (on the side the end-effector comes from) ...
MATCH_STANDOFF = 5.0
#: ... and the matching stage closes that gap in this many times the time the grasp point
#: takes to cover it (at least ``min_duration``), ...
MATCH_TIME_FACTOR = 4.0
#: ... then follows the grasp point for this share of that time more.
MATCH_FOLLOW = 0.5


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
        Distance kept from the joint position limits, rad: the plan stops there (the
        searched path keeps :data:`PATH_CLEARANCE` more).
    gaits : int
        Loop gaits solved at most when no start reaches the target (0: none); see
        :mod:`reactionless.planning.gaits`.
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


def _bump(s):
    """``30 s^2 (1 - s)^2``: unit area, zero value and slope at both ends."""
    return 30.0 * s * s * (1.0 - s) ** 2


def smoothstep(s):
    """``10 s^3 - 15 s^4 + 6 s^5``: 0 to 1 with zero slope and curvature at both ends."""
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def _smoothstep_integral(x):
    """``int_0^x smoothstep``: ``2.5 x^4 - 3 x^5 + x^6``."""
    return x ** 4 * (2.5 + x * (-3.0 + x))


def progress(s, ramp: float = 0.5):
    """``sigma(s)`` and ``sigma'(s)``: the path's progress, 0 to 1, over ``s`` in [0, 1].

    ``ramp`` >= 0.5: :func:`smoothstep` (its rate peaks at 1.875). Below: the rate rises
    as ``smoothstep(s / ramp)`` over the first ``ramp`` of ``s``, stays constant, and falls
    symmetrically over the last (a smooth trapezoid, peak ``1 / (1 - ramp)``). Either way
    the path starts and ends at rest with zero acceleration. ``ramp`` 0: ``sigma = s`` (a
    path whose curve itself starts at rest and ends moving: :func:`plan_matching`).
    """
    s = np.asarray(s, dtype=float)
    if ramp <= 0.0:  # uniform: the path's own curve sets the rates at its ends
        return s.copy(), np.ones_like(s)
    if ramp >= 0.5:
        return smoothstep(s), _bump(s)
    c = 1.0 / (1.0 - ramp)
    up, down = np.clip(s / ramp, 0.0, 1.0), np.clip((1.0 - s) / ramp, 0.0, 1.0)
    rate = c * np.minimum(smoothstep(up), smoothstep(down))
    sigma = np.where(s < ramp, c * ramp * _smoothstep_integral(up),
                     np.where(s > 1.0 - ramp, 1.0 - c * ramp * _smoothstep_integral(down),
                              c * (s - 0.5 * ramp)))
    return sigma, rate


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
        return self.kin.terms(self._stack(Q), jacobian=False).Hbm

    def bounds(self, clearance: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Joint limits (n,) rad, margin applied, less ``clearance`` (+-inf where none)."""
        return (np.where(self.limited, self.centre - self.half + clearance, -np.inf),
                np.where(self.limited, self.centre + self.half - clearance, np.inf))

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
        """Jacobian of :meth:`residuals` (rows of it, K n), sparse (forward differences)."""
        K, n, m = self.knots, self.n, self.m
        Z = z.reshape(K, n)
        Q = self.joints(z)
        D = np.diff(Q, axis=0)
        M = 0.5 * (Q[1:] + Q[:-1])
        eye = FD_STEP * np.eye(n)
        H = self.coupling(np.concatenate([M[None], M[None] + eye[:, None, :]]).reshape(-1, n))
        H = H.reshape(n + 1, K, m, n)
        G = np.einsum("jkab,kb->kaj", (H[1:] - H[0]) / FD_STEP, D)  # d(H d)/d(midpoint)
        this, prev = (H[0] + 0.5 * G) * self.scale, (-H[0] + 0.5 * G) * self.scale
        dq = np.where(self.limited, self.half * np.cos(Z), 1.0)  # dq/dz (K, n)
        rows = np.arange(K * m).reshape(K, m)
        r_idx = np.broadcast_to(rows[:, :, None], (K, m, n))
        c_idx = np.broadcast_to((np.arange(K) * n)[:, None, None] + np.arange(n), (K, m, n))
        parts = [(r_idx, c_idx, this * dq[:, None, :]),
                 (r_idx[1:], c_idx[:-1], prev[1:] * dq[:-1, None, :])]
        qK = Q[-1]
        E = self.end_effector(np.vstack([qK, qK + eye]))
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

        Steps ``(G^T G + mu M) dz = -G^T g`` (sparse solve), ``mu`` adapted by the ratio
        of actual to predicted decrease; ``M`` the identity, or with ``smooth_steps`` the
        Gram matrix of the steps' differences (plus a little identity). With
        ``corrections``, each step is corrected up to that many times while that lowers the
        residual, ``dz += -(G^T G + mu M)^-1 G^T g(z + dz)`` (the same factorisation, one
        evaluation of the residuals, an eighth of the Jacobian's: the step brought back
        towards the curved solution set its linearisation overshoots). Stops when the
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
            while mu < 1e10:
                solve = factorized((A + mu * M).tocsc())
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


@dataclass
class PathLaw:
    """The reactionless joint-rate law along a transcribed path.

    With ``sigma = sigma(s)`` (:func:`progress`: rest, and zero acceleration, at both
    ends), ``S`` the cubic spline through the knots and ``p(sigma)`` the end-effector
    along it, the law asks the end-effector (position rows) for
    ``v = sigma'(s) (p'(sigma) + k_p (p(sigma) - p_E))`` and the joints for
    ``w = sigma'(s) (S'(sigma) + k_q (S(sigma) - q))``, both within the
    reaction null space (eq. 13's projector ``P``)::

        dq/ds = P w + (J_g P)^T (J_g P (J_g P)^T + lambda^2 E)^-1 (v - J_g P w)

    (``J_g`` of eq. 4; damped least squares, ``lambda`` = :data:`DAMPING` x reach, growing
    to ``band`` (:data:`SINGULAR_BAND`) x reach where the smallest singular value of
    ``J_g P`` falls below that band). Every
    rate is reactionless (``(J_g P)^T = P J_g^T``); the end-effector follows the path's own
    end-effector curve, so that what the midpoint rule leaves of eq. (3) along the path
    does not add up to a miss at the end; the joints follow the path where the end-effector
    leaves them free. ``k_p``, ``k_q`` = :data:`PATH_GAIN` per unit ``s``.

    With ``hold_joints``, the joints follow the path alone, ``dq/ds = P w`` with ``k_q`` =
    :data:`JOINT_PATH_GAIN`, until the last :data:`END_FADE` of the progress, over which
    the end-effector term fades in (a smoothstep weight on the second term, ``k_p`` =
    :data:`PATH_GAIN` / :data:`END_FADE`: its time constant a tenth of that window). On a long
    path, nearly reactionless between its knots, the end-effector law lets the arm drift
    along its self-motions (where ``J_g P`` has a small singular value, the damping gives
    way) and can miss by centimetres, while the joints, held on the path, end near where it
    ends, and the end-effector term takes up the rest; the search takes the law whose end
    is closer (``_Search.profile``).

    With ``exact``, the joints run along the path itself, unprojected,
    ``dq/ds = sigma'(s) (S'(sigma) + k_q (S(sigma) - q))`` (``k_q`` =
    :data:`JOINT_PATH_GAIN`): where the path passes a singularity of ``J_g P`` (the end-effector law
    cannot follow it there, and the joints' law drifts off it in the directions the null
    space lacks), the arm still goes where the path goes, and the base turns by what the
    midpoint rule leaves of eq. (3) along it, which falls with the square of the step
    (:meth:`_Search.exact`; metric ``planned_base_turn_rad``).

    Attributes
    ----------
    spline : scipy.interpolate.BSpline
        ``S(sigma)`` (n,) rad through the knot angles.
    ee : scipy.interpolate.BSpline
        ``p(sigma)`` (rows,) m, the end-effector along ``S``.
    reach : float
        Length scale of the damping, m.
    ramp : float
        The progress law's ramp (:func:`progress`): 0.5 and above, the quintic smoothstep.
    hold_joints : bool
        Hold the joints on the path, the end-effector term only at the end.
    band : float
        Times the reach: where the smallest singular value of ``J_g P`` falls below it,
        the damping grows (:data:`SINGULAR_BAND`; the approach's :data:`APPROACH_BAND`).
    end : float
        The progress ``sigma`` at ``s = 1``, in (0, 1]: below 1 the law comes to rest part
        of the way along its path (:func:`closest_law`). Every term of the law is
        proportional to ``sigma'(s)``, so that the joints follow the same curve in
        ``sigma`` whatever the progress law: the law with ``end`` < 1 is the whole law's
        motion up to ``sigma = end``, timed to stop there.
    start : float
        The progress ``sigma`` in [0, 1) at which the splines begin: they are in
        ``u = (sigma - start) / (1 - start)`` (a piece of an :class:`AnchoredLaw`, whose
        path from there on was solved again from where the law got to; 0 for a whole path).
    exact : bool
        The joints on the path itself, unprojected (not reactionless to round-off).
    """

    spline: object
    ee: object
    reach: float
    ramp: float = 0.5
    hold_joints: bool = False
    band: float = SINGULAR_BAND
    end: float = 1.0
    start: float = 0.0
    exact: bool = False

    def __post_init__(self):
        self.tangent, self.ee_tangent = self.spline.derivative(), self.ee.derivative()

    def rates(self, terms, q: np.ndarray, s) -> np.ndarray:
        """``dq/ds`` (L, n) at ``s`` (a float, or (L,)) for joint angles ``q`` (L, n).

        ``terms``: the :class:`~reactionless.planning.kinematics.KinematicTerms` of the L
        configurations (``Hbm`` (L, m, n), ``Jg``, ``ee`` (L, 3)).
        """
        s = np.asarray(s, dtype=float)
        sigma, ds = progress(s, self.ramp)
        sigma, ds = self.end * sigma, np.reshape(self.end * ds, (-1, 1))
        u, ds = (sigma - self.start) / (1.0 - self.start), ds / (1.0 - self.start)
        if self.exact:
            return ds * (self.tangent(u) + JOINT_PATH_GAIN * (self.spline(u) - q))
        P = null_space_projector(terms.Hbm)
        gain, ee_gain, weight = PATH_GAIN, PATH_GAIN, 1.0
        if self.hold_joints:  # the end-effector task fades in over the last END_FADE
            gain, ee_gain = JOINT_PATH_GAIN, PATH_GAIN / END_FADE
            fade = np.clip((np.atleast_1d(sigma) - 1.0 + END_FADE) / END_FADE, 0.0, 1.0)
            weight = np.reshape(smoothstep(fade), (-1, 1, 1))
        nr = self.ee.c.shape[-1]
        rows = slice(0, nr)
        w = (P @ (ds * (self.tangent(u) + gain * (self.spline(u) - q)))[..., None])
        v = ds * (self.ee_tangent(u) + ee_gain * (self.ee(u) - terms.ee[:, rows]))
        A = terms.Jg[:, rows, :] @ P
        At = np.swapaxes(A, 1, 2)
        # damping grows where J_g P nears a singularity (smallest singular value below
        # SINGULAR_BAND x reach): the correction stays bounded there
        low, V = np.linalg.eigh(A @ At)
        band = (self.band * self.reach) ** 2
        damping = (DAMPING * self.reach) ** 2 + np.maximum(band - low[:, :1], 0.0)
        Vt = np.swapaxes(V, 1, 2)
        correction = V @ ((Vt @ (v[..., None] - A @ w)) / (low + damping)[..., None])
        return (w + weight * (At @ correction))[..., 0]

    def profile(self, kin: ZeroMomentumKinematics, y0: np.ndarray, samples: int
                ) -> Reference:
        """The law integrated in ``s`` over [0, 1] from ``y0``: the project's DOP853.

        A :class:`~reactionless.planning.reference.Reference` whose "time" is ``s``, with
        ``samples`` + 1 even knots, at least :data:`PROFILE_SAMPLES_PER_STEP` a step of the
        path (the reference in time interpolates them). At most
        :data:`PROFILE_STEPS_PER_KNOT` steps per knot of the path (and
        :data:`PROFILE_MIN_STEPS`): a path the law cannot follow ends early, status
        ``failed``.
        """
        steps = PROFILE_MIN_STEPS + PROFILE_STEPS_PER_KNOT * len(self.spline.c)
        samples = max(samples, PROFILE_SAMPLES_PER_STEP * (len(self.spline.c) - 1))
        return integrate_reference(kin, y0, self.law(0.0, 1.0), 0.0, 1.0,
                                   knot_dt=1.0 / samples, rtol=PROFILE_RTOL,
                                   atol=PROFILE_ATOL, stacked_law=self.stacked_law,
                                   max_steps=steps, max_step=self.max_step)

    @property
    def max_step(self) -> float:
        """The profile's longest step in ``s`` (inf: DOP853's own choice).

        For the laws with the strong joint feedback (``exact``, ``hold_joints``):
        :data:`PROFILE_STIFF_STEP` over their largest gain times the progress law's peak
        rate (:func:`progress`, scaled by ``end`` and ``start``).
        """
        if self.exact:
            gain = JOINT_PATH_GAIN
        elif self.hold_joints:
            gain = max(JOINT_PATH_GAIN, PATH_GAIN / END_FADE)
        else:
            return np.inf
        peak = float(np.max(progress(np.linspace(0.0, 1.0, 201), self.ramp)[1]))
        return PROFILE_STIFF_STEP / (gain * peak * self.end / (1.0 - self.start))

    def stacked_law(self, s: np.ndarray, y: np.ndarray, terms) -> np.ndarray:
        """:meth:`rates` on N states at once: ``dq/ds`` (N, n).

        ``s`` (N,); ``y`` (N, na + n) reference vectors; ``terms`` their stacked terms.
        """
        return self.rates(terms, y[:, -self.spline.c.shape[-1]:], s)

    def in_time(self, profile: Reference, t0: float, T: float, t1: float, knot_dt: float
                ) -> Reference:
        """The plan's reference in time from its :meth:`profile` (no second integration).

        Knots every ``knot_dt`` s at most over ``[t0, t1]``; at each, ``y`` is the
        profile's cubic Hermite interpolant at ``s = (t - t0) / T``
        (:meth:`~reactionless.planning.reference.Reference.vectors`, held at ``s = 1``
        after ``t0 + T``) and ``yd`` the law's rate there, ``(dq/ds) / T``: the reference
        :meth:`law` integrated in time would give, to the profile's tolerance.
        """
        kin = profile.kin
        t = knot_times(t0, t1, knot_dt)
        end = float(profile.t[-1])  # 1, or where a profile that ended early stops
        s = np.clip((t - t0) / T, 0.0, end)
        Y = profile.vectors(s)
        terms = kin.terms(Y)
        # held at rest after the end (the law's rates are zero there at s = 1)
        qd = self.rates(terms, Y[:, kin.na:], s) / T * ((t - t0) / T < end)[:, None]
        return Reference(kin, t, Y, kin.rate(Y, qd, terms), profile.status, profile.message)

    def law(self, t0: float, T: float):
        """The plan's law in time, ``s = (t - t0) / T``: ``qd = (dq/ds) / T`` (n,) rad/s."""

        def law(t, y, terms):
            s = min(max((t - t0) / T, 0.0), 1.0)
            stacked = KinematicTerms(Hbm=terms.Hbm[None], Jg=terms.Jg[None], B=terms.B[None],
                                     ee=terms.ee[None])
            return self.rates(stacked, y[None, -self.spline.c.shape[-1]:], s)[0] / T

        return law


def line_turn(path: Transcription, q_end: np.ndarray, samples: int) -> float:
    """Largest base rotation (rad) along the straight joint line from the start to ``q_end``.

    ``q_end`` (n,) rad; the joints run along the line (:class:`PathLaw` ``exact``): what a
    motion that ignores eq. (3) turns the base by on the way (:func:`profile_turn`).
    """
    line = np.linspace(path.q0, q_end, path.knots + 1)
    law = replace(path_law(path, line), exact=True)
    return profile_turn(path.kin, law.profile(path.kin, path.y0, samples))


def path_law(path: Transcription, knots: np.ndarray) -> PathLaw:
    """The :class:`PathLaw` of knot angles (K + 1, n) rad of ``path``.

    Its progress ramps over :data:`RAMP_STEPS` steps of the path (the smoothstep on
    paths of up to twice that): a long path cruises, at about its mean rate, instead of
    peaking at 1.875 times it, and its duration is shorter by up to 45 %.
    """
    s = np.linspace(0.0, 1.0, len(knots))
    spline = make_interp_spline(s, knots, k=3)
    fine = np.linspace(0.0, 1.0, 4 * (len(knots) - 1) + 1)
    ee = path.end_effector(spline(fine))[:, path.rows]
    ramp = min(0.5, RAMP_STEPS / (len(knots) - 1))
    return PathLaw(spline, make_interp_spline(fine, ee, k=3), path.reach, ramp)


@dataclass
class AnchoredLaw(PathLaw):
    """A path's law run in pieces, the rest of the path solved again where each piece ends.

    Following a long reactionless path is unstable: what the law leaves off the path in
    the directions the reaction null space lacks cannot be corrected, and grows (on a
    6-joint arm's 530-step path, e-fold every 3 steps; both :class:`PathLaw` variants
    ended 0.6-0.7 m off). Here the law runs :data:`ANCHOR_STEPS` steps of the path at a
    time; where a piece ends, the rest of the path is polished exact again from the
    configuration the law got to (:func:`anchored_law`), and the next piece follows that.
    Every piece is a :class:`PathLaw` on its own splines (``start`` its progress), so the
    plan is reactionless throughout; the progress law ``sigma(s)`` is the whole path's.

    ``spline`` and ``ee`` are those of the path as run (each piece's knots up to where the
    next begins). Attributes besides :class:`PathLaw`'s:

    pieces : tuple of PathLaw
        The laws of the pieces, in order.
    cuts : ndarray (len(pieces),)
        ``s`` at which each piece begins (0 first).
    stored : Reference
        The law's profile in ``s`` (the pieces' profiles end to end): :meth:`profile`.
    """

    pieces: tuple = ()
    cuts: np.ndarray | None = None
    stored: Reference | None = None

    def rates(self, terms, q: np.ndarray, s) -> np.ndarray:
        """``dq/ds`` (L, n) as :meth:`PathLaw.rates`, each ``s`` by the piece it falls in."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        which = np.clip(np.searchsorted(self.cuts, s, side="right") - 1, 0,
                        len(self.pieces) - 1)
        if which.min() == which.max():  # one piece (every right-hand side of the ODE)
            return self.pieces[which[0]].rates(terms, q, s)
        out = np.empty(q.shape)
        for k in np.unique(which):
            at = which == k
            part = KinematicTerms(Hbm=terms.Hbm[at], Jg=terms.Jg[at], B=terms.B[at],
                                  ee=terms.ee[at])
            out[at] = self.pieces[k].rates(part, q[at], s[at])
        return out

    def profile(self, kin: ZeroMomentumKinematics, y0: np.ndarray, samples: int
                ) -> Reference:
        """The profile the pieces made (computed once, by :func:`anchored_law`)."""
        return self.stored


def anchored_law(path: Transcription, law: PathLaw, goal: np.ndarray, samples: int,
                 tol: float) -> tuple[AnchoredLaw | None, int]:
    """``law`` (a whole path's :class:`PathLaw`) run as an :class:`AnchoredLaw`.

    The path's knots are those of ``law.spline`` on ``path``'s start; a path of fewer than
    twice :data:`ANCHOR_STEPS` steps, or with an :func:`unrefined_jump` (no continuous
    path is near it to follow), is not cut (None). Each piece is integrated as
    :meth:`PathLaw.profile` integrates a law, from where the last ended, up to the
    progress of its last knot; the rest of the path is then polished exact
    (:meth:`Transcription.polish`, to ``tol`` m and :data:`COUPLING_TOL`) from its knots,
    with the configuration reached as its start. None where a piece ends early or the rest
    does not polish. Returns the law (or None) and the configurations evaluated.
    """
    kin = path.kin
    Q = law.spline(np.linspace(0.0, 1.0, len(law.spline.c)))
    K = len(Q) - 1
    if K < 2 * ANCHOR_STEPS or unrefined_jump(path, Q):
        return None, 0
    samples = max(samples, PROFILE_SAMPLES_PER_STEP * K)
    grid = np.linspace(0.0, 1.0, 20 * samples + 1)
    sigma_grid = progress(grid, law.ramp)[0]
    y, rest, i, evaluations = np.asarray(path.y0, dtype=float), Q, 0, 0
    pieces, cuts, refs, run = [], [0.0], [], []
    while True:
        j = i + ANCHOR_STEPS
        j = K if K - j < ANCHOR_STEPS // 2 else j
        piece_path = Transcription(kin, y, path.rows, path.lower, path.upper, K - i)
        piece = replace(path_law(piece_path, rest), ramp=law.ramp, band=law.band,
                        hold_joints=law.hold_joints, start=i / K)
        evaluations += piece_path.evaluations
        s_end = 1.0 if j == K else float(np.interp(j / K, sigma_grid, grid))
        steps = PROFILE_MIN_STEPS + PROFILE_STEPS_PER_KNOT * (K - i + 1)  # as the piece's own
        ref = integrate_reference(kin, y, piece.law(0.0, 1.0), cuts[-1], s_end,
                                  knot_dt=1.0 / samples, rtol=PROFILE_RTOL, atol=PROFILE_ATOL,
                                  stacked_law=piece.stacked_law, max_steps=steps,
                                  max_step=piece.max_step)
        if ref.status != "completed":
            return None, evaluations
        pieces.append(piece)
        refs.append(ref)
        y = ref.y[-1]
        if j == K:
            run.append(rest)
            break
        run.append(rest[: j - i])
        cuts.append(s_end)
        after = Transcription(kin, y, path.rows, path.lower, path.upper, K - j)
        R = after.resolved(goal, rest[j - i + 1:], tol)
        evaluations += after.evaluations
        if R is None:
            return None, evaluations
        rest, i = R, j
    whole = path_law(path, np.vstack(run))
    profile = Reference(kin, np.concatenate([r.t[:-1] for r in refs[:-1]] + [refs[-1].t]),
                        np.vstack([r.y[:-1] for r in refs[:-1]] + [refs[-1].y]),
                        np.vstack([r.yd[:-1] for r in refs[:-1]] + [refs[-1].yd]))
    return AnchoredLaw(whole.spline, whole.ee, law.reach, law.ramp, law.hold_joints, law.band,
                       pieces=tuple(pieces), cuts=np.array(cuts), stored=profile), evaluations


def approach_law(kin: ZeroMomentumKinematics, y: np.ndarray, goal: np.ndarray,
                 rows: np.ndarray, reach: float) -> PathLaw:
    """The reactionless approach from reference vector ``y`` to ``goal`` (3,) m: a :class:`PathLaw`.

    The end-effector (``rows``) is asked to move along the straight line from where it is
    at ``y`` to the goal with the quintic smoothstep (the task-space plan of eq. 15 and
    17), within the reaction null space, while the joints are held where they are in the
    directions the end-effector leaves free. Where ``J_g P`` has full row rank (a planar
    arm of three joints or more, a spatial one of six or more: a null space of ``n - m``
    dimensions, ``n - m`` at least the rows) the end-effector is locally controllable without
    turning the base, so a path that ends near the target, or a tracked run that drifted
    off its plan, can be finished this way; the law's damping keeps it bounded where the
    line passes near a singularity of ``J_g P`` (and its profile then misses), from
    :data:`APPROACH_BAND` of the reach.
    """
    q = np.asarray(y[kin.na:], dtype=float)
    p = kin.terms(y).ee[rows]
    s = np.array([0.0, 1.0])
    return PathLaw(make_interp_spline(s, np.array([q, q]), k=1),
                   make_interp_spline(s, np.array([p, np.asarray(goal, dtype=float)[rows]]), k=1),
                   reach, band=APPROACH_BAND)


@dataclass(frozen=True)
class CapturePlan:
    """The outcome of the search: the plan and what it took.

    Attributes
    ----------
    plan : Plan
    knots : ndarray (K + 1, n)
        The transcribed path's joint angles, rad, the start first.
    miss_m : float
        Distance of the plan's end-effector at its end from the target, m: at the end of
        the law, or of the approach that follows it where the law ends near the target
        (:meth:`_Search.profile`).
    found : bool
        Whether the plan ends within ``capture_tolerance / 10`` of the target.
    duration_s : float
    starts_tried : int
    paths_evaluated : int
        Configurations at which ``H~bm`` or the end-effector were evaluated.
    law : PathLaw
    profile : Reference
        The law integrated in ``s`` (:meth:`PathLaw.profile`).
    path_miss_m : float or None
        Distance of the law's end from the target, m (the approach's start).
    goal : ndarray (3,) or None
        The point the plan aims at, m: a moving target's position at the plan's end.
    intercept_plans : int
        Plans searched to aim at a moving target (1 for a fixed one).
    intercept_miss_m : float
        Distance from ``goal`` to the target's position at the plan's end, m (0 for a fixed
        target).
    continuation_evaluations : int
        Configurations the search's continuation evaluated (apart from
        ``paths_evaluated``: :meth:`_Search.continued`).
    """

    plan: Plan
    knots: np.ndarray
    miss_m: float
    found: bool
    duration_s: float
    starts_tried: int
    paths_evaluated: int
    law: PathLaw
    profile: Reference
    path_miss_m: float | None = None
    goal: np.ndarray | None = None
    intercept_plans: int = 1
    intercept_miss_m: float = 0.0
    continuation_evaluations: int = 0

    def reference(self, knot_dt: float) -> Reference:
        """The plan's reference in time, knots at most ``knot_dt`` s apart.

        And at least :data:`REFERENCE_KNOTS_PER_STEP` knots a step of the path: a long
        path's loops are finer than a run's usual spacing, and a cubic between knots
        several steps apart leaves the path, so that its tracking drifts in the directions
        that the reactionless correction leaves alone.

        From the profile (:meth:`PathLaw.in_time`, no second integration) when the profile
        meets none of the plan's stops (a joint limit); otherwise the plan integrated in
        time with its stops (:meth:`~reactionless.planning.tracking.Plan.reference`).
        """
        plan, profile = self.plan, self.profile
        knot_dt = min(knot_dt, self.duration_s / (REFERENCE_KNOTS_PER_STEP
                                                  * max(len(self.knots) - 1, 1)))
        t, terms = plan.t0 + self.duration_s * profile.t, profile.kin.terms(profile.y)
        if all(np.all(stop(t, profile.y, terms) > 0) for stop, *_ in plan.events):
            return self.law.in_time(self.profile, plan.t0, self.duration_s, plan.t1, knot_dt)
        return plan.reference(knot_dt=knot_dt)


def joint_bounds(model: FloatingBaseModel, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Joint position limits (n,) rad shrunk by ``margin``; +-inf where the model has none."""
    lower, upper = model.joint_limits
    return lower + margin, upper - margin


def joint_rate_bounds(model: FloatingBaseModel, rate: float) -> np.ndarray:
    """Per-joint rate bound (n,) rad/s: ``rate``, or the model's rate limit where lower."""
    return np.minimum(np.full(model.n, float(rate)), model.joint_rate_limits)


def replan_params(params: CaptureParams, share: float) -> CaptureParams:
    """A later search's parameters: ``share`` of the budget, no loop gaits, no continuation.

    The share is kept within [:data:`FOLLOW_UP_SHARE`, 1].
    """
    share = min(max(share, FOLLOW_UP_SHARE), 1.0)
    return params.model_copy(update={
        "search_budget": max(1, int(share * params.search_budget)), "gaits": 0,
        "continuation_budget": 0})


def follow_up_params(params: CaptureParams) -> CaptureParams:
    """A follow-up search's parameters: :data:`FOLLOW_UP_SHARE` of the budget, as a re-plan's."""
    return replan_params(params, FOLLOW_UP_SHARE)


def search_path(path: Transcription, goal: np.ndarray, params: CaptureParams,
                ctx: RunContext | None = None, *, follow_up: bool = True
                ) -> tuple[np.ndarray, PathLaw, float, Reference, int, int]:
    """A reactionless path to ``goal``.

    Levenberg-Marquardt (:meth:`Transcription.solve`) from the starts of
    :func:`initial_paths` in turn (seeded by ``params.seed``), a start it leaves unsolved
    polished again on its own and finer steps (:meth:`_Search.rescue`); a solved
    transcription's law is integrated in ``s`` (:meth:`_Search.profile`: the end-effector
    law, or the joints' law where that one misses). Where that law misses the goal by
    ``capture_tolerance / 10`` or more (the midpoint rule's residual between the knots adds
    up along a long path), the path is solved again on :data:`REFINE_FACTOR` times the
    steps, from its own spline (:meth:`Transcription.polish`), up to :data:`MAX_KNOTS`
    steps. When no start gives a law within ``capture_tolerance / 10``, the joints run
    along the closest solved path within ``max_base_turn`` (:meth:`_Search.fall_back`);
    where that does not get there either, loop gaits
    (:func:`reactionless.planning.gaits.steer`, ``params.gaits`` of them at most) give
    knots that :meth:`Transcription.polish` makes exact: the loops make the motion the
    null space does not contain. Where those do not get there either, the joint-space
    line's residual homotopy and the resting path's continuation in the target
    (:meth:`_Search.continuation`, within ``continuation_budget``) give a path polished
    exact (on an arm with self-motion, :attr:`Transcription.self_motion`, these come
    before the gaits). A law that ends off the goal, near it,
    where the approach does not get there, is followed by a search from its end
    (:meth:`_Search.followed_up`, with ``follow_up``), whose miss is then the plan's: the
    run plans again from the tracked state (:func:`_replan_stages`). The first path whose
    plan ends within ``capture_tolerance / 10`` is kept; the closest otherwise.

    Returns the knot angles (K + 1, n) rad, the law, its miss (m), its profile (the
    :class:`~reactionless.planning.reference.Reference` in ``s``), the starts tried (gaits
    and a continuation that got there included), the configurations evaluated (counted
    against ``search_budget``) and those the continuation evaluated.
    """
    search = _Search(path, goal, params, follow_up)
    for attempt in range(params.restarts + 1):
        if attempt > 0 and search.spent():
            break  # the first start always runs
        search.tried += 1
        Q, miss, coupling = path.solve(goal, initial_paths(path, goal, search.rng, attempt,
                                                           search.tol),
                                       tol=search.tol)
        solved = miss < search.tol and coupling < COUPLING_TOL
        current, rescued = path, ""
        if not solved and not search.spent():
            current, Q, miss, coupling = search.rescue(Q, miss, coupling)
            solved = miss < search.tol and coupling < COUPLING_TOL
            rescued = f" on {current.knots} steps" if solved else ""
        Q, law, law_miss, ref, steps = search.settle(current, Q, solved)
        if ctx is not None:
            ctx.say(f"capture search start {attempt}: transcription "
                    f"{'solved' + rescued if solved else 'not solved'} (coupling residual "
                    f"{coupling:.1e} rad)"
                    + (f", its plan ({steps} steps, the approach included) ends {law_miss:.2e} m "
                       "from the target"
                       if solved else f", {miss:.2e} m from the target")
                    + (f"; it jumps {unrefined_jump(current, Q):.2f} rad in one step, "
                       "not refined"
                       if solved and law_miss >= search.enough and unrefined_jump(current, Q)
                       else ""))
            ctx.report(0.5 * (attempt + 1) / (params.restarts + 1), "searching a path")
        if search.keep(Q, law, law_miss if solved else miss, ref, solved):
            break
    if not search.found:
        search.fall_back(ctx)

    def gaits() -> None:
        if params.gaits > 0 and not search.found and not search.spent():
            search.gait(ctx)

    def carried() -> None:
        if params.continuation_budget > 0 and not search.found:
            search.continuation(ctx)  # its own budget: run where the starts spent theirs

    # on arms with self-motion the homotopy and the continuation come first: there they
    # get where the gaits' Newton does not close (benchmarks/PROFILES.md)
    for route in (carried, gaits) if path.self_motion else (gaits, carried):
        route()
    if search.spent() and ctx is not None:
        ctx.say(f"capture search: its budget of {params.search_budget} configurations is "
                f"spent ({search.evaluated()} evaluated)")
    _, Q, law, miss, ref = search.best
    if ref is None:  # no start solved: the closest law, run as it is
        law, miss, ref = search.profile(law)
    Q = law.spline(np.linspace(0.0, 1.0, len(law.spline.c)))  # a cleared path's knots
    return Q, law, miss, ref, search.tried, search.evaluated(), search.continuation_evaluations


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

    def profile(self, law: PathLaw, solved: bool = False) -> tuple[PathLaw, float, Reference]:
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
        does; else a follow-up (:meth:`followed_up`).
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
        if solved and best[1] >= self.enough and not isinstance(law, AnchoredLaw):
            anchored, evaluations = anchored_law(self.path, law, self.goal, self.params.samples,
                                                 self.tol)
            self.evaluations += evaluations
            if anchored is not None and (miss := judged(anchored.stored)) < self.enough:
                return anchored, miss, anchored.stored
        if self.follow_up and best[1] >= self.enough:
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
        *_, after_miss, _, _, evaluations, _ = search_path(
            after, self.goal, follow_up_params(self.params), follow_up=False)
        self.evaluations += evaluations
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
        if (self.enough <= miss < APPROACH_RADIUS * reach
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
               continued: bool = False):
        """The law of knots ``Q`` of ``current``, refined while its law misses.

        ``gait``: ``Q`` is a loop gait's path (:func:`refinement`). No refinement is begun
        once the budget is spent (with ``continued``, a path the homotopy or the
        continuation carried there, theirs: the refinements counted in
        ``continuation_evaluations``), nor on a path with an :func:`unrefined_jump`.

        Returns the knots, the law, its miss (m; inf if not solved), its profile (None if
        not solved) and the steps of the transcription it came from.
        """
        law, miss, ref = path_law(current, Q), np.inf, None
        spent = self.continuation_spent if continued else self.spent
        if solved:
            law, miss, ref = self.profile(law, solved=True)
        while (solved and miss >= self.enough and refinement(current.knots, gait) > 1
               and not spent() and not unrefined_jump(current, Q)):
            fine = current.refined(current.knots * refinement(current.knots, gait))
            Qf, miss_f, coupling_f = fine.polish(self.goal, fine.resample(Q), tol=self.tol,
                                                 iterations=POLISH_ITERATIONS)
            self.charge(fine, continued)
            if not (miss_f < self.tol and coupling_f < COUPLING_TOL):
                break
            law_f = path_law(fine, Qf)
            law_f, miss_f, ref_f = self.profile(law_f, solved=True)
            if miss_f >= miss:
                break
            current, Q, law, miss, ref = fine, Qf, law_f, miss_f, ref_f
        return Q, law, miss, ref, current.knots

    def fall_back(self, ctx: RunContext | None) -> None:
        """Where no start's law gets there: the closest solved path, its joints run along it.

        :meth:`exact` on the best solved path so far (none where no start solved, nor
        where it jumps: :func:`unrefined_jump`, whose spline across the jump leaves eq. (3)
        on every refinement), kept as a start is when it ends closer.
        """
        if self.best is None or self.best[0][0]:
            return
        Q = self.best[1]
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
        """Try the loop gaits of :func:`reactionless.planning.gaits.steer`."""
        path, goal = self.path, self.goal
        if ctx is not None:
            ctx.report(0.55, "searching a loop gait")
        sites = max(8, GAIT_PROBES // max(1, len(planes(path.n - path.m))))
        knots = steer(path, self.rng, lambda q: gait_goal(path, goal, q, self.tol),
                      sites=sites, goals=GAIT_GOALS, tries=self.params.gaits,
                      max_knots=GAIT_MAX_KNOTS, say=None if ctx is None else ctx.say,
                      spent=self.spent)
        if knots is None:
            return
        self.tried += 1
        self.polished(path.refined(len(knots)), knots, ctx, "loop gait", gait=True)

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


def plan_capture(model: FloatingBaseModel, initial: State, target: Target | np.ndarray,
                 params: CaptureParams, *, t0: float = 0.0,
                 ctx: RunContext | None = None) -> CapturePlan:
    """Search a reactionless path from ``initial`` to ``target`` (see the module docstring).

    ``target`` is a :class:`~reactionless.planning.targets.Target` (or a point (3,) m,
    inertial frame); ``initial`` must be at rest (zero momentum). A moving target is
    intercepted: the plan aims at the target's position at the plan's end, ``t0 + T``,
    with ``T`` the duration of the plan to the previous aim (at most
    :data:`INTERCEPT_PLANS` searches; they stop when the aim moves less than
    ``capture_tolerance / 10``, or leaves the arm's reach). Returns the
    :class:`CapturePlan` whose ``plan`` ends at rest with the end-effector on its ``goal``
    (``found``) or as close as the search came.
    """
    target = as_target(target)
    goal, aim = np.asarray(target.position(t0), dtype=float), 0.0
    best = None
    for k in range(1, INTERCEPT_PLANS + 1):
        found = _plan_to(model, initial, goal, params, t0, ctx, at_least=aim)
        moved = float(np.linalg.norm(target.position(t0 + found.duration_s) - goal))
        found = replace(found, goal=goal, intercept_plans=k, intercept_miss_m=moved)
        if best is None or (found.found, -moved) >= (best.found, -best.intercept_miss_m):
            best = found
        if moved <= params.capture_tolerance / 10.0 or k == INTERCEPT_PLANS:
            break
        aim, goal = intercept_aim(target, t0, found.duration_s)
        try:
            check_reachable(model, initial, goal)
        except PlanningError:
            break
    return replace(best, intercept_plans=k)


def intercept_aim(target: Target, t0: float, duration: float) -> tuple[float, np.ndarray]:
    """The next aim at a moving target, after a plan of ``duration`` s from ``t0`` (s).

    A plan may run slower than it must (its path does not depend on its timing): the next
    plan lasts :data:`INTERCEPT_SLACK` times ``duration`` at least and aims at the target's
    position then, so that a path to the new aim about as fast as the last one arrives
    exactly when the target does. Returns that duration (s) and position (3,) m.
    """
    aim = INTERCEPT_SLACK * duration
    return aim, np.asarray(target.position(t0 + aim), dtype=float)


def _plan_to(model: FloatingBaseModel, initial: State, goal: np.ndarray,
             params: CaptureParams, t0: float, ctx: RunContext | None, *,
             at_least: float = 0.0) -> CapturePlan:
    """:func:`plan_capture`'s search for one fixed ``goal`` (3,) m, lasting ``at_least`` s."""
    kin = ZeroMomentumKinematics(model, initial)
    y0 = kin.initial_vector(initial)
    lower, upper = joint_bounds(model, params.limit_margin)
    path = Transcription(kin, y0, independent_rows(model), lower + PATH_CLEARANCE,
                         upper - PATH_CLEARANCE, params.knots)
    knots, law, miss, profile, tried, evaluations, continued = search_path(path, goal, params,
                                                                            ctx)
    if miss >= params.capture_tolerance / 10.0:  # none found: stop where the closest comes nearest
        cut, cut_profile = closest_law(kin, law, profile, goal, path.rows,
                                       *joint_bounds(model, params.limit_margin))
        if cut is not law:
            law, profile = cut, cut_profile
            miss = float(np.linalg.norm((kin.terms(profile.y[-1]).ee - goal)[path.rows]))
    plan, T = timed_plan(model, kin, y0, law, profile, params, t0=t0,
                         torque_limits=run_torque_limits(model, ctx), at_least=at_least)
    found = bool(miss < params.capture_tolerance / 10.0)
    path_miss = float(np.linalg.norm((kin.terms(profile.y[-1]).ee - goal)[path.rows]))
    return CapturePlan(plan, knots, miss, found, T, tried, evaluations, law, profile,
                       path_miss, goal, continuation_evaluations=continued)


def unit_time_torques(model: FloatingBaseModel, kin: ZeroMomentumKinematics,
                      profile: Reference) -> np.ndarray:
    """Peak feedforward joint torques (n,) N m of a law's profile run in ``T`` = 1 s.

    The free-floating inverse dynamics of eq. (1) with no base wrench
    (:func:`~reactionless.dynamics.eom.free_base_solve`) along the profile's cubic Hermite
    interpolant (where its reference in time takes its knots' positions), sampled
    :data:`TORQUE_RESAMPLING` times more densely than the profile (at most
    :data:`TORQUE_SAMPLES` samples): its joint rates ``dq/ds`` and accelerations
    ``d2q/ds2`` taken as per second, the base moving as zero momentum makes it. In space
    there is no gravity: run over ``T`` seconds, the same motion needs these torques
    divided by ``T^2``.
    """
    na, t = kin.na, profile.t
    if len(t) < 2:
        return np.zeros(len(profile.y[0]) - na)
    count = max(len(t), min(TORQUE_RESAMPLING * (len(t) - 1) + 1, TORQUE_SAMPLES))
    s = np.linspace(t[0], t[-1], count)
    curve = CubicHermiteSpline(t, profile.y, profile.yd)
    y = curve(s)
    qs, qss = curve(s, 1)[:, na:], curve(s, 2)[:, na:]
    twist = np.einsum("kij,kj->ki", kin.terms(y, jacobian=False).B, qs)  # mixed, inertial
    qp = kin.configuration(y)
    if not kin.planar:  # Pinocchio's base twist is body-local: R^T (velocity_map's transpose)
        quat = normalised_quaternion(y[:, :4])
        qp[:, 3:7] = quat
        inverse = quat * np.array([-1.0, -1.0, -1.0, 1.0])
        twist = np.concatenate([quat_rotate(inverse, twist[:, :3]),
                                quat_rotate(inverse, twist[:, 3:6])], axis=1)
    M, c = pinocchio_mass_and_bias(model, qp, np.concatenate([twist, qs], axis=1),
                                   data=kin.data)
    tau = free_base_solve(M, c, qss, model.nb)[1]
    return np.abs(tau).max(axis=0)


def run_torque_limits(model: FloatingBaseModel, ctx: RunContext | None) -> np.ndarray | None:
    """The joint torque limits (n,) N m a plan is timed for: the run's, or the URDF's."""
    return torque_limits(model) if ctx is None else ctx.torque_limits(model)


def timed_plan(model: FloatingBaseModel, kin: ZeroMomentumKinematics, y0: np.ndarray,
               law: PathLaw, profile: Reference, params: CaptureParams, *, t0: float,
               torque_limits: np.ndarray | None = None,
               at_least: float = 0.0) -> tuple[Plan, float]:
    """The plan running ``law`` from ``y0`` at ``t0`` (s), and its duration ``T`` (s).

    ``T`` is the shortest that keeps the profile's peak joint rates within
    ``max_joint_rate`` (and the model's rate limits), at least ``min_duration`` and
    ``at_least`` (s: an intercept's), and, with
    ``torque_limits`` (n,) N m, its feedforward torques within :data:`TORQUE_SHARE` of them
    (:func:`unit_time_torques`: ``T^2`` at least their peak over that share of the limit);
    the plan runs ``settle_time`` on, and stops at the joint limits less ``limit_margin``.
    """
    peak = np.abs(profile.yd[:, kin.na:]).max(axis=0)
    # the samples miss the peaks that fall between them: 3 % covers it
    T = float(max(params.min_duration, at_least, RATE_MARGIN * np.max(
        peak / joint_rate_bounds(model, params.max_joint_rate))))
    if torque_limits is not None:
        torques = unit_time_torques(model, kin, profile)
        T = max(T, float(np.sqrt(np.max(torques / (TORQUE_SHARE * torque_limits)))))
    return stopped_plan(model, kin, y0, law, params, t0=t0, T=T,
                        end=t0 + T + params.settle_time), T


def stopped_plan(model: FloatingBaseModel, kin: ZeroMomentumKinematics, y0: np.ndarray,
                 law: PathLaw, params: CaptureParams, *, t0: float, T: float, end: float
                 ) -> Plan:
    """The plan running ``law`` over ``[t0, t0 + T]`` (s), to ``end``, with its stops.

    A plan stops at the joint limits less ``limit_margin``: the tracked arm, braking from
    the plan's rate, stays within the limits themselves; a tracked arm that drifts off the
    plan onto a limit stops there (``joint_limit``).
    """
    lower, upper = joint_bounds(model, params.limit_margin)
    inner = model.has_joint_limits and bool(np.all(lower < upper))
    limit = joint_limit_event(model.with_limits(joint_limits=np.column_stack([lower, upper]))
                              if inner else model, y0[kin.na:], kin.na)
    # a joint path's reference turns the base a little: computed torque then tracks it
    # plainly (keeping the base still would hold the joints off the path)
    return Plan(kin, y0, law.law(t0, T), t0, end, () if limit is None else (limit,),
                reactionless=not law.exact, stop_at_limits=True, max_step=law.max_step * T)


def profile_miss(kin: ZeroMomentumKinematics, profile: Reference, goal: np.ndarray,
                 rows: np.ndarray, lower: np.ndarray, upper: np.ndarray, enough: float
                 ) -> float:
    """Distance (m) of a law's profile's end from ``goal`` in ``rows``.

    At least ``enough`` (never good enough) where the profile ended early
    (:meth:`PathLaw.profile`) or leaves the joint bounds ``lower``, ``upper`` (n,) rad.
    """
    miss = float(np.linalg.norm((kin.terms(profile.y[-1]).ee - goal)[rows]))
    return miss if profile_followed(kin, profile, lower, upper) else max(miss, enough)


def law_name(law: PathLaw) -> str:
    """The name of a plan's law in the metrics ``plan_law`` and ``plan_laws``.

    ``"joint-path"`` for one that runs the joints along its path (it turns the base within
    ``max_base_turn``), else ``"reactionless"``.
    """
    return "joint-path" if law.exact else "reactionless"


def profile_turn(kin: ZeroMomentumKinematics, profile: Reference) -> float:
    """Largest rotation (rad) of the base along a profile from its first attitude."""
    attitude = profile.y[:, : kin.na]
    if kin.planar:
        return float(np.max(np.abs(attitude[:, 0] - attitude[0, 0])))
    return attitude_change(normalised_quaternion(attitude))


def profile_followed(kin: ZeroMomentumKinematics, profile: Reference, lower: np.ndarray,
                     upper: np.ndarray) -> bool:
    """Whether a law's profile ran to its end within the joint bounds (n,) rad."""
    q = profile.y[:, kin.na:]
    return profile.status != "failed" and not (q < lower).any() and not (q > upper).any()


def closest_law(kin: ZeroMomentumKinematics, law: PathLaw, profile: Reference,
                goal: np.ndarray, rows: np.ndarray, lower: np.ndarray, upper: np.ndarray
                ) -> tuple[PathLaw, Reference]:
    """``law`` stopped, at rest, where its profile comes closest to ``goal`` (3,) m.

    Among the profile's samples before it first comes within :data:`STOP_CLEARANCE` of the
    stops ``lower``, ``upper`` (n,) rad (the plan in time, integrated to its own tolerance,
    must not meet them: it would stop there at speed), or ends early
    (:meth:`PathLaw.profile`), the closest to the goal in ``rows``; the law with its
    :attr:`PathLaw.end` there (the same motion up to that point) and its profile: the
    given profile's prefix, retimed (its cubic Hermite at the same progress, the law's
    rates there), not integrated again (a wild law's integration errors grow, and a second
    profile can leave the stops before the first did). ``(law, profile)`` as given where
    that is the profile's end (or its start). A plan that finds no path then ends at rest,
    within the stops, as near as its path comes: where a re-plan from the tracked state
    can take over (:func:`_replan_stages`).
    """
    q = profile.y[:, kin.na:]
    inner = np.all((q >= lower + STOP_CLEARANCE) & (q <= upper - STOP_CLEARANCE), axis=1)
    within = np.cumprod(inner).astype(bool)
    distance = np.linalg.norm((kin.terms(profile.y).ee - goal)[:, rows], axis=1)
    i = int(np.argmin(np.where(within, distance, np.inf)))
    if i == 0 or (i == len(distance) - 1 and profile.status != "failed"):
        return law, profile
    cut = replace(law, end=law.end * float(progress(profile.t[i], law.ramp)[0]))
    s = profile.t
    sigma = cut.end * progress(s, cut.ramp)[0]
    Y = profile.vectors(np.interp(sigma, law.end * progress(s, law.ramp)[0], s))
    terms = kin.terms(Y)
    qd = cut.rates(terms, Y[:, kin.na:], s)
    return cut, Reference(kin, s, Y, kin.rate(Y, qd, terms), "completed",
                          f"the law stopped at progress {cut.end:.4g}")


def plan_approach(model: FloatingBaseModel, state: State, goal: np.ndarray,
                  params: CaptureParams, *, t0: float,
                  ctx: RunContext | None = None, at_least: float = 0.0) -> CapturePlan:
    """The reactionless approach (:func:`approach_law`) from ``state`` at ``t0`` (s) to ``goal``.

    ``state``: zero momentum (a run from rest), e.g. where a tracked plan ended. Its
    ``found`` says whether the approach's profile ends within ``capture_tolerance / 10``
    of ``goal`` (3,) m within the joint limits less the margin.
    """
    kin = ZeroMomentumKinematics(model, state)
    y0 = kin.initial_vector(state)
    rows = independent_rows(model)
    law = approach_law(kin, y0, goal, rows, max(model.reach(), 0.1))
    profile = law.profile(kin, y0, params.samples)
    enough = params.capture_tolerance / 10.0
    miss = profile_miss(kin, profile, goal, rows, *joint_bounds(model, params.limit_margin),
                        enough)
    plan, T = timed_plan(model, kin, y0, law, profile, params, t0=t0,
                         torque_limits=run_torque_limits(model, ctx), at_least=at_least)
    return CapturePlan(plan, np.array([state.q, state.q]), miss, bool(miss < enough), T, 0, 0,
                       law, profile, goal=np.asarray(goal, dtype=float))


@dataclass(frozen=True)
class StandoffTarget:
    """A point ``distance`` (m) short of a moving target's grasp point, towards ``side``.

    What a ``match_velocity`` plan aims at (the end-effector stops short of the grasp point
    on the side it comes from; :func:`plan_matching` takes it from there). ``side`` (3,) m:
    the end-effector at the run's start.
    """

    target: object
    distance: float
    side: np.ndarray

    moving = True

    def position(self, t):
        """Position (3,) m at time ``t`` (s); (N, 3) for times (N,)."""
        p = np.asarray(self.target.position(t), dtype=float)
        towards = self.side - p
        norm = np.linalg.norm(towards, axis=-1, keepdims=True)
        return p + self.distance * np.where(norm > 1e-12, towards / np.maximum(norm, 1e-300),
                                            0.0)

    def velocity(self, t):
        """The grasp point's velocity (3,) m/s (the offset's own rate is left out)."""
        return self.target.velocity(t)


def plan_matching(model: FloatingBaseModel, state: State, target: Target,
                  params: CaptureParams, *, t0: float) -> CapturePlan:
    """A reactionless stage from ``state`` at ``t0`` (s) onto a moving grasp point, at its speed.

    With ``p_0`` the end-effector at ``t0``, ``p_h(t)`` the grasp point and
    ``g = smoothstep((t - t0) / T_m)``, the end-effector is asked to follow
    ``p(t) = (1 - g) p_0 + g p_h(t)``: at rest at ``t0``, on the grasp point and moving with
    it from ``t0 + T_m`` on (for :data:`MATCH_FOLLOW` ``T_m`` more), within the reaction
    null space (:class:`PathLaw` with uniform progress, the joints held where the
    end-effector leaves them free). ``T_m`` is :data:`MATCH_TIME_FACTOR` times the time
    the grasp point takes to cover the gap at its speed, at least ``min_duration``: not
    rescaled by the rates (the target keeps its own time). ``miss_m`` is how close the
    profile comes to the grasp point (at the same time) before it leaves the joint limits
    less the margin or its rates exceed ``max_joint_rate``, ``goal`` the grasp point then;
    ``found`` where that is within ``capture_tolerance / 10`` (the tracked run is captured
    there; following the grasp point on may run into a fold of ``J_g P``).
    """
    kin = ZeroMomentumKinematics(model, state)
    y0 = kin.initial_vector(state)
    rows = independent_rows(model)
    p0 = kin.terms(y0).ee
    gap = float(np.linalg.norm((np.asarray(target.position(t0)) - p0)[rows]))
    speed = float(np.linalg.norm(np.asarray(target.velocity(t0))[rows]))
    T_m = max(params.min_duration, MATCH_TIME_FACTOR * gap / max(speed, 1e-9))
    T = (1.0 + MATCH_FOLLOW) * T_m
    s = np.linspace(0.0, 1.0, max(params.samples, 100) + 1)
    g = smoothstep(np.clip(s * T / T_m, 0.0, 1.0))[:, None]
    curve = (1.0 - g) * p0 + g * np.asarray(target.position(t0 + s * T), dtype=float)
    q = np.asarray(y0[kin.na:], dtype=float)
    # the joints held on as many knots as the curve has: the profile's step budget and its
    # sampling follow the knots (PathLaw.profile)
    law = PathLaw(make_interp_spline(s, np.repeat(q[None], len(s), axis=0), k=1),
                  make_interp_spline(s, curve[:, rows], k=3), max(model.reach(), 0.1),
                  ramp=0.0, band=APPROACH_BAND)
    profile = law.profile(kin, y0, params.samples)
    # the run is captured where the end-effector first meets the grasp point: how close the
    # profile comes, within the stops, before its rates exceed the bounds
    lower, upper = joint_bounds(model, params.limit_margin)
    qs = profile.y[:, kin.na:]
    rates = np.abs(profile.yd[:, kin.na:]) / T
    fine = np.cumprod(np.all((qs >= lower) & (qs <= upper), axis=1)
                      & np.all(rates <= RATE_MARGIN * joint_rate_bounds(
                          model, params.max_joint_rate), axis=1)).astype(bool)
    times = t0 + profile.t * T
    gaps = np.linalg.norm((kin.terms(profile.y).ee - target.position(times))[:, rows], axis=1)
    k = int(np.argmin(np.where(fine, gaps, np.inf))) if fine.any() else 0
    miss = float(gaps[k])
    plan = stopped_plan(model, kin, y0, law, params, t0=t0, T=T, end=t0 + T)
    return CapturePlan(plan, np.array([q, q]), miss, bool(miss < params.capture_tolerance / 10),
                       T, 0, 0, law, profile, goal=np.asarray(target.position(times[k]),
                                                              dtype=float))


def _matching_stage(model: FloatingBaseModel, result: SimulationResult, target: Target,
                    params: CaptureParams, ctx: RunContext, info: dict) -> SimulationResult:
    """The tracked run ``result`` with the matching stage from its end (:func:`plan_matching`).

    Planned where the run ended within :data:`APPROACH_RADIUS` (times the reach) of the
    grasp point, tracked where its profile gets there (``found``). Fills ``info``'s
    ``match_*`` entries.
    """
    t1 = float(result.t[-1])
    rows = independent_rows(model)
    error = float(np.linalg.norm((result.ee_position[-1]
                                  - np.asarray(target.position(t1)))[rows]))
    info["match_start_error_m"] = error
    if error >= APPROACH_RADIUS * max(model.reach(), 0.1):
        return result
    matching = plan_matching(model, result.final_state, target, params, t0=t1)
    info["match_planned_miss_m"] = matching.miss_m
    second = _tracked(model, result, matching, matching.found, target, params, ctx, info,
                      "match", f"no reactionless stage that matches the target's velocity "
                      f"from there (it would end {matching.miss_m:.3g} m away)",
                      f"matching the target's velocity over {matching.duration_s:.2f} s")
    return result if second is None else SimulationResult.concatenate([result, second])


def _approach_stage(model: FloatingBaseModel, result: SimulationResult, target: Target,
                    params: CaptureParams, ctx: RunContext, info: dict) -> SimulationResult:
    """The tracked run ``result`` with the approach from its end (:func:`plan_approach`).

    The approach is planned from the tracked state where the plan ended (the run's drift
    off its plan, and the plan's own miss, both taken out); it is tracked only when its
    profile ends on the target (``found``), and planned only when the run ended within
    :data:`APPROACH_RADIUS` (times the reach) of it. A moving target is intercepted as in
    :func:`plan_capture`: the approach aims at its position at the approach's end.
    Fills ``info``'s ``approach_*`` entries.
    """
    t1 = float(result.t[-1])
    start = result.final_state
    rows = independent_rows(model)
    point = np.asarray(target.position(t1), dtype=float)
    error = float(np.linalg.norm((result.ee_position[-1] - point)[rows]))
    info["approach_start_error_m"] = error
    if error >= APPROACH_RADIUS * max(model.reach(), 0.1):
        return result
    goal, aim, tol = point, 0.0, params.capture_tolerance / 10.0
    for _ in range(INTERCEPT_PLANS):
        approach = plan_approach(model, start, goal, params, t0=t1, ctx=ctx, at_least=aim)
        moved = float(np.linalg.norm(target.position(t1 + approach.duration_s) - goal))
        if moved <= tol:
            break
        aim, goal = intercept_aim(target, t1, approach.duration_s)
    info["approach_planned_miss_m"] = approach.miss_m + moved
    second = _tracked(model, result, approach, approach.found and moved <= tol, target, params,
                      ctx, info, "approach",
                      f"no reactionless approach from there (it would end "
                      f"{info['approach_planned_miss_m']:.3g} m away)",
                      f"approaching it reactionlessly over {approach.duration_s:.2f} s")
    return result if second is None else SimulationResult.concatenate([result, second])


def tracking_drift(run: SimulationResult) -> float:
    """Largest distance (rad) of a tracked run's joints from its reference, any joint and sample."""
    return float(np.max(np.abs(run.q - run.series[Q_REF])))


def _drifted(run: SimulationResult, plan: Plan, ctx: RunContext) -> bool:
    """Whether computed torque kept ``plan``'s base still and the arm drifted off it.

    More than :data:`TRACKING_DRIFT` from the reference (each stage's own, for a run
    tracked in stages).
    """
    return (plan.reactionless and ctx.tracking != PD and Q_REF in run.series
            and run.status != "failed" and tracking_drift(run) > TRACKING_DRIFT)


def _distance(model: FloatingBaseModel, run: SimulationResult, target: Target, i: int = -1
              ) -> float:
    """The end-effector's distance from the target at ``run``'s sample ``i`` (the end), m.

    In the model's independent rows.
    """
    rows = independent_rows(model)
    return float(np.linalg.norm((run.ee_position[i] - target.position(run.t[i]))[rows]))


def _finished(model: FloatingBaseModel, result: SimulationResult, target: Target,
              params: CaptureParams, ctx: RunContext, run_ctx: RunContext, info: dict,
              matching: bool) -> SimulationResult:
    """The tracked plan ``result`` with the stages that follow where it ends off the target.

    The matching stage (``matching``), the approach, the re-plans
    (:func:`_matching_stage`, :func:`_approach_stage`, :func:`_replan_stages`); fills
    ``info``.
    """
    if matching and result.status == "timeout":  # stopped short of the moving grasp point
        result = _matching_stage(model, result, target, params, run_ctx, info)
    if result.status == "timeout":  # the plan ran to its end and left the arm off the target
        result = _approach_stage(model, result, target, params, run_ctx, info)
    if result.status == "timeout":  # and the approach did not get there
        result = _replan_stages(model, result, target, params, ctx, info)
    return result


def _tracked(model: FloatingBaseModel, result: SimulationResult, plan: CapturePlan, run: bool,
             target: Target, params: CaptureParams, ctx: RunContext, info: dict, stage: str,
             skipped: str, running: str) -> SimulationResult | None:
    """``plan``, made from where the tracked run ``result`` ended, tracked to capture.

    Only when ``run``; the log says where the run ended and ``running`` or ``skipped``.
    Sets ``info``'s ``{stage}_time_s`` and ``{stage}_duration_s``. None where not run. A
    plan not ``found`` is tracked with its steps bounded (:func:`_bounded`).
    """
    t1 = float(result.t[-1])
    ctx.say(f"t = {t1:.2f} s: {info[f'{stage}_start_error_m']:.3g} m off the target; "
            + (running if run else skipped))
    if not run:
        return None
    info[f"{stage}_time_s"], info[f"{stage}_duration_s"] = t1, plan.duration_s
    reference = plan.reference(ctx.knot_dt)
    return plan_and_track(model, result.final_state, plan.plan,
                          _bounded(ctx, plan.found, len(reference.t)), target=target,
                          tolerance=params.capture_tolerance, reference=reference)


def _staged(model: FloatingBaseModel, initial: State, found: CapturePlan, target: Target,
            params: CaptureParams, ctx: RunContext) -> SimulationResult | None:
    """A found plan whose law runs in pieces (:class:`AnchoredLaw`), tracked stage by stage.

    The tracking drifts off a long reactionless path as a whole-path law does (its
    feedback, reactionless too, cannot correct the directions the null space lacks). So
    the path is run :data:`TRACK_STAGE_STEPS` steps at a time: each stage polishes the rest
    of the path exact from the tracked state at rest (:meth:`Transcription.polish`, at most
    :data:`ANCHOR_ITERATIONS`), plans its law up to that many steps on (``end``,
    :class:`PathLaw`; the last stage to the path's end), timed as a plan is
    (:func:`timed_plan`), and tracks it (:func:`~reactionless.planning.tracking.plan_and_track`)
    to rest. Returns the stages end to end (info ``tracking_stages``), or None where a
    stage's path does not polish, its law's profile leaves the stops (the joint limits
    less the margin) or its tracking stops otherwise than at rest or on the target: the
    caller then tracks the plan whole, as if there were no stages.
    """
    goal, rows = found.goal, independent_rows(model)
    lower, upper = joint_bounds(model, params.limit_margin)
    torques, tol = run_torque_limits(model, ctx), params.capture_tolerance / 1000.0
    Q, state, t, runs = found.knots, initial, found.plan.t0, []
    while True:
        kin = ZeroMomentumKinematics(model, state)
        y0 = kin.initial_vector(state)
        K = len(Q) - 1
        path = Transcription(kin, y0, rows, lower + PATH_CLEARANCE, upper - PATH_CLEARANCE, K)
        R = path.resolved(goal, Q[1:], tol)
        if R is None:
            return None
        last = K <= 1.5 * TRACK_STAGE_STEPS
        law = path_law(path, R)
        law = law if last else replace(law, end=TRACK_STAGE_STEPS / K)
        profile = law.profile(kin, y0, params.samples)
        if not profile_followed(kin, profile, lower, upper):
            return None
        plan, T = timed_plan(model, kin, y0, law, profile, params, t0=t, torque_limits=torques)
        ends = float(np.linalg.norm((kin.terms(profile.y[-1]).ee - goal)[rows]))
        stage = CapturePlan(plan, R, ends, True, T, 0, 0, law, profile, goal=goal)
        runs.append(plan_and_track(model, state, plan, ctx, target=target,
                                   tolerance=params.capture_tolerance,
                                   reference=stage.reference(ctx.knot_dt)))
        if runs[-1].status not in ("timeout", "captured"):
            return None
        if runs[-1].status == "captured" or last:
            break
        state, t = runs[-1].final_state, float(runs[-1].t[-1])
        Q = np.vstack([state.q, R[TRACK_STAGE_STEPS + 1:]])
    done = runs[0] if len(runs) == 1 else SimulationResult.concatenate(runs)
    return done.with_(info={**done.info, "tracking_stages": len(runs)})


def _replan_stages(model: FloatingBaseModel, result: SimulationResult, target: Target,
                   params: CaptureParams, ctx: RunContext, info: dict) -> SimulationResult:
    """The tracked run ``result``, planned again from where it ends while that gets closer.

    Each stage is a search from the tracked state at the run's end (:func:`plan_capture`
    with :func:`replan_params`: the distance left over the run's first distance of the
    budget, at least :data:`FOLLOW_UP_SHARE`; no loop gaits), tracked when its plan would
    end within :data:`REPLAN_PROGRESS` of the distance it starts from, found or not (a plan
    that finds no path stops, at rest, where its path comes closest: :func:`closest_law`),
    then finished by the approach where its tracking ends near the target. A plan is only
    an estimate of where the arm goes (a long path's law, and its tracking, drift), and
    each stage starts from where the arm is: at most :data:`REPLANS` stages, while each
    tracked one ends at rest (``timeout``) :data:`REPLAN_PROGRESS` closer than the last.
    A stage is simulated before it is run: one whose tracking (and approach) would leave
    the arm farther from the target than where it starts, uncaptured, is not run (a long
    plan's tracking drifts; a plan that finds no path can meet a stop), and the run ends
    where the last stage did (``follow_up_tracked_error_m``: where the first stage would
    have ended, when it is the one left out). Fills ``info``'s ``follow_up_*`` entries (the
    first stage), ``replans`` (the stages tracked) and ``plan_laws`` (their laws'
    :func:`law_name`, appended).
    """
    def distance(run: SimulationResult, i: int) -> float:
        return _distance(model, run, target, i)

    runs, first, previous = [result], distance(result, 0), np.inf
    info["replans"] = 0
    for stage in range(REPLANS):
        error = distance(result, -1)
        if result.status != "timeout" or error > REPLAN_PROGRESS * previous:
            break
        previous = error
        plan = plan_capture(model, result.final_state, target,
                            replan_params(params, error / max(first, error)),
                            t0=float(result.t[-1]), ctx=ctx)
        notes = info if stage == 0 else {}
        notes["follow_up_start_error_m"], notes["follow_up_planned_miss_m"] = error, plan.miss_m
        second = _tracked(model, result, plan, plan.miss_m < REPLAN_PROGRESS * error, target,
                          params, ctx, notes, "follow_up",
                          f"no plan from there that gets closer (the closest would end "
                          f"{plan.miss_m:.3g} m away)",
                          f"planning again: a plan of {plan.duration_s:.2f} s"
                          + ("" if plan.found else f" to within {plan.miss_m:.3g} m"))
        if second is None:
            break
        if second.status == "timeout":
            second = _approach_stage(model, second, target, params, ctx, {})
        tracked = distance(second, -1)
        if second.status != "captured" and tracked > error:
            # simulated before it is run: a stage that would leave the arm farther off
            # (a long plan's tracking drifting, a plan meeting a stop) is not run
            ctx.say(f"t = {result.t[-1]:.2f} s: that plan, tracked, would end {tracked:.3g} m "
                    f"off, farther than {error:.3g} m: not run")
            notes["follow_up_time_s"] = notes["follow_up_duration_s"] = None
            notes["follow_up_tracked_error_m"] = tracked
            break
        info["replans"] += 1
        info.setdefault("plan_laws", []).append(law_name(plan.law))
        runs.append(second)
        result = second
    return runs[0] if len(runs) == 1 else SimulationResult.concatenate(runs)


def _bounded(ctx: RunContext, found: bool, knots: int) -> RunContext:
    """``ctx``, its DOP853 bounded for a plan not ``found`` whose reference has ``knots``.

    :data:`STALLED_TRACKING_STEPS` and :data:`STALLED_STEPS_PER_KNOT` for each knot (a
    closest path that the law cannot follow would take the closed loop millions).
    """
    if found or ctx.integrator.method != "dop853" or ctx.integrator.max_steps is not None:
        return ctx
    steps = STALLED_TRACKING_STEPS + STALLED_STEPS_PER_KNOT * knots
    return replace(ctx, integrator=replace(ctx.integrator, max_steps=steps))


def capture_target(model: FloatingBaseModel, initial: State, params: CaptureParams) -> Target:
    """The target of a ``capture`` run: ``params.target`` at ``t = 0``, moving as set.

    The ``target_*`` settings, as :func:`~reactionless.planning.targets.moving_target`
    takes them (``target_inertia``: a body spinning off its principal axes tumbles).
    """
    point = target_vector(model, params.target)
    return moving_target(model, initial, point, velocity=params.target_velocity,
                         orbit_rate=params.target_orbit_rate, handle=params.target_handle,
                         spin=params.target_spin, inertia=params.target_inertia)


@register("capture", CaptureParams,
          "reactionless capture: a searched reactionless path ending on the target")
def run_capture(model, initial, params: CaptureParams, ctx: RunContext):
    """Run ``capture`` (see module docstring)."""
    target = capture_target(model, initial, params)
    check_reachable(model, initial, target.position(0.0))
    matching = params.match_velocity and moves(target)
    aim = (StandoffTarget(target, MATCH_STANDOFF * params.capture_tolerance,
                          end_effector_position(model, initial)) if matching else target)
    found = plan_capture(model, initial, aim, params, ctx=ctx)
    tol = params.capture_tolerance
    reference = found.reference(ctx.knot_dt)
    run_ctx = _bounded(ctx, found.found, len(reference.t))
    result = None
    if found.found and isinstance(found.law, AnchoredLaw) and not moves(target):
        result = _staged(model, initial, found, target, params, run_ctx)
    if result is None:
        result = plan_and_track(model, initial, found.plan, run_ctx, target=target,
                                tolerance=tol, reference=reference)
    info = {"planned_miss_m": found.miss_m, "path_miss_m": found.path_miss_m,
            "path_found": found.found,
            "plan_duration_s": found.duration_s, "search_starts": found.starts_tried,
            "search_evaluations": found.paths_evaluated, "knots": params.knots,
            "path_steps": len(found.knots) - 1,
            "plan_law": law_name(found.law),
            "plan_laws": [law_name(found.law)],
            "planned_base_turn_rad": profile_turn(found.profile.kin, found.profile),
            "search_budget_spent": found.paths_evaluated >= params.search_budget,
            "continuation_evaluations": found.continuation_evaluations,
            "max_joint_rate_rad_s": params.max_joint_rate,
            "approach_start_error_m": None, "approach_planned_miss_m": None,
            "approach_time_s": None, "approach_duration_s": None,
            "intercept_plans": found.intercept_plans,
            "intercept_miss_m": found.intercept_miss_m,
            "follow_up_start_error_m": None, "follow_up_planned_miss_m": None,
            "follow_up_tracked_error_m": None,
            "follow_up_time_s": None, "follow_up_duration_s": None, "replans": 0,
            "match_velocity": params.match_velocity, "match_start_error_m": None,
            "match_planned_miss_m": None, "match_time_s": None, "match_duration_s": None,
            "tracking_stages": result.info.get("tracking_stages", 1),
            "tracking_feedback": "reactionless", "tracking_drift_rad": None}
    first, base_info = result, dict(info)
    result = _finished(model, result, target, params, ctx, run_ctx, info, matching)
    if result.status != "captured" and _drifted(first, found.plan, ctx):
        info["tracking_drift_rad"] = drift = tracking_drift(first)
        ctx.say(f"the tracked arm drifted {drift:.3g} rad off its plan and the run ended "
                f"{_distance(model, result, target):.3g} m off: tracking the plan again with "
                "the feedback on every joint")
        again = plan_and_track(model, initial, replace(found.plan, reactionless=False),
                               run_ctx, target=target, tolerance=tol, reference=reference)
        plain = {**base_info, "tracking_feedback": "plain", "tracking_drift_rad": drift}
        again = _finished(model, again, target, params, ctx, run_ctx, plain, matching)
        if again.status != "failed" and (
                again.status == "captured"
                or _distance(model, again, target) < _distance(model, result, target)):
            result, info = again, plain
    status = message = None
    if not found.found and result.status != "captured":
        status = "stalled"
        message = (f"no reactionless path to the target found: the closest planned end point "
                   f"misses it by {found.miss_m:.3g} m")
        if info["search_budget_spent"]:
            message += (f"; the search stopped at its budget of {params.search_budget} "
                        "configurations ([strategy] search_budget)")
        if result.status == "failed":
            message += (f" (its tracking in full dynamics stopped at t = {result.t[-1]:.2f} s: "
                        f"{result.message})")
        if result.status == "joint_limit":
            message += f" (and that plan stops at a joint limit at t = {result.t[-1]:.2f} s)"
    if info["follow_up_planned_miss_m"] is not None and info["follow_up_time_s"] is None:
        tracked = info.get("follow_up_tracked_error_m")
        message = ((message or result.message)
                   + f"; the plan from where the tracked plan ended "
                   f"({info['follow_up_start_error_m']:.3g} m off) would end "
                   f"{info['follow_up_planned_miss_m']:.3g} m away"
                   + ("" if tracked is None else f" ({tracked:.3g} m as tracked)")
                   + ", and was not run")
    if (info["approach_planned_miss_m"] is not None and info["approach_time_s"] is None
            and info["follow_up_time_s"] is None):
        message = ((message or result.message)
                   + f"; the reactionless approach from where the tracked plan ended "
                   f"({info['approach_start_error_m']:.3g} m off) would end "
                   f"{info['approach_planned_miss_m']:.3g} m away, and was not run")
    ctx.report(1.0, "capture done")
    done = finish(result, target=target, tolerance=tol, info=info, status=status,
                  message=message)
    if params.target_mass is None:
        return done
    done = done.with_(info={**done.info, **impact_metrics(done, target, params)})
    if params.absorb_duration is None:
        return done
    return absorption_stage(done, target, params, ctx)


def target_body(target: Target, params: CaptureParams, t: float) -> dict:
    """The target body of ``params`` at ``t`` (s), inertial frame.

    ``mass`` kg, ``moments`` (3,) and ``inertia`` (3, 3) kg m^2 about its centre (inertial
    axes), the centre's ``velocity`` m/s, ``angular_velocity`` rad/s and the ``handle`` (the
    grasp point less the centre, m).
    """
    mass = float(params.target_mass)
    moments = (np.full(3, mass * DEFAULT_TARGET_GYRATION_SQ) if params.target_inertia is None
               else np.asarray(params.target_inertia, dtype=float))
    v, w, handle, R = body_motion(target, t)
    return {"mass": mass, "moments": moments, "inertia": R @ np.diag(moments) @ R.T,
            "velocity": v, "angular_velocity": w, "handle": handle}


def absorption_stage(result: SimulationResult, target: Target, params: CaptureParams,
                     ctx: RunContext) -> SimulationResult:
    """``result`` with the target held after its capture (``absorb_duration``).

    At the capture sample the target is welded to the end-effector
    (:func:`~reactionless.dynamics.impact.weld_impact`, its centre where the target's is
    then) and the combined system is run for ``absorb_duration`` s under the hold of
    :func:`~reactionless.planning.absorption.absorb` (the run's integrator, sampling and
    torque limits). Adds ``weld_impulse_ns``, ``weld_moment_impulse_nms``,
    ``weld_energy_loss_j``, ``weld_base_angular_velocity_rad_s``, the welded body's
    ``payload_centre_m`` (3,) and ``payload_inertia_kg_m2`` (3, 3) in the end-effector
    frame (what rebuilds the held model: :func:`~reactionless.scenario.run_dir.load_run`), and
    :func:`~reactionless.planning.absorption.absorption_metrics` (None where the run did not
    capture) to its info, and that run as :attr:`absorption`.
    """
    keys = ("weld_impulse_ns", "weld_moment_impulse_nms", "weld_energy_loss_j",
            "weld_base_angular_velocity_rad_s", "payload_centre_m", "payload_inertia_kg_m2",
            *ABSORPTION_METRICS)
    info = {**result.info, **dict.fromkeys(keys),
            "absorb_frequency_rad_s": params.absorb_frequency}
    k = capture_sample(result, target, params.capture_tolerance)
    if k is None:
        return result.with_(info=info)
    t = float(result.t[k])
    body = target_body(target, params, t)
    weld = weld_impact(result.model, result.state(k), mass=body["mass"],
                       inertia=body["inertia"],
                       centre=np.asarray(target.position(t), dtype=float) - body["handle"],
                       velocity=body["velocity"], angular_velocity=body["angular_velocity"])
    ctx.say(f"capture: the target held from t = {t:.3f} s, its momentum absorbed for "
            f"{params.absorb_duration:g} s")
    held = absorb(weld.model, weld.state, duration=params.absorb_duration,
                  frequency=params.absorb_frequency, t0=t, output_dt=ctx.output_dt,
                  max_torque=ctx.torque_limits(result.model), integrator=ctx.integrator)
    info.update(weld_impulse_ns=float(np.linalg.norm(weld.impulse)),
                weld_moment_impulse_nms=float(np.linalg.norm(weld.moment_impulse)),
                weld_energy_loss_j=weld.energy_loss,
                weld_base_angular_velocity_rad_s=float(np.linalg.norm(weld.base_angular_velocity)),
                payload_centre_m=weld.payload_centre.tolist(),
                payload_inertia_kg_m2=weld.payload_inertia.tolist(), **absorption_metrics(held))
    return result.with_(info=info, absorption=held)


def impact_metrics(result: SimulationResult, target: Target, params: CaptureParams) -> dict:
    """The grasp's impact at capture, with the target body of ``params`` (``target_mass``).

    :func:`~reactionless.dynamics.impact.grasp_impact` at the first sample within the
    capture tolerance (the end-effector taken as on the grasp point): ``impact_impulse_ns``
    (its norm, N s), ``impact_relative_speed_m_s``, ``impact_energy_loss_j``, and the
    base's angular velocity after it, ``impact_base_angular_velocity_rad_s`` (norm) (all
    None where the run did not capture); ``target_mass_kg``, ``target_inertia_kg_m2``.
    """
    body = target_body(target, params, 0.0)
    out = {"target_mass_kg": body["mass"], "target_inertia_kg_m2": body["moments"].tolist(),
           "impact_impulse_ns": None, "impact_relative_speed_m_s": None,
           "impact_energy_loss_j": None, "impact_base_angular_velocity_rad_s": None}
    k = capture_sample(result, target, params.capture_tolerance)
    if k is None:
        return out
    body = target_body(target, params, float(result.t[k]))
    impact = grasp_impact(result.model, result.state(k), mass=body["mass"],
                          inertia=body["inertia"], velocity=body["velocity"],
                          angular_velocity=body["angular_velocity"], handle=body["handle"])
    out.update(impact_impulse_ns=float(np.linalg.norm(impact.impulse)),
               impact_relative_speed_m_s=float(np.linalg.norm(impact.relative_velocity)),
               impact_energy_loss_j=impact.energy_loss,
               impact_base_angular_velocity_rad_s=float(
                   np.linalg.norm(impact.base_angular_velocity)))
    return out
