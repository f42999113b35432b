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
  :data:`MAX_KNOTS` steps, each start within its share of the budget): what the midpoint
  rule leaves of eq. (3) between the knots falls with the square of the step. On an arm
  without self-motion a path with a :func:`jump` (one step far longer than the others: the
  midpoint rule holds across it, no continuous path is near) is not refined: its refinement
  keeps the jump (on a redundant arm the end-effector law needs no continuous joint path,
  and a refined one can get there).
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
  are long: they trade duration for a base that stays still. The last route is a gait
  closed in stages (:func:`~reactionless.planning.gaits.steer_in_stages`, up to
  ``staged_gait_steps`` steps and ``staged_gait_budget`` configurations): each stage
  loops at the cheapest site reached from where the last one ended, and is run by its
  law (the joints held on its knots, in the null space) from where the last stage's law
  ended, so that what is left is measured where the arm really is; the stages' laws end
  to end, at rest between stages, are the plan (:class:`StagedLaw`).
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
  and the search takes that search's miss as the plan's (once the law's refinements do not
  get there: a follow-up's estimate from far off is no plan that does); a law that drifts
  past the joint stops (its path runs along a limit) is first tried on its path polished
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
* **Stages.** A found plan whose law runs in pieces (:class:`AnchoredLaw`) is tracked
  :data:`TRACK_STAGE_STEPS` steps of its path at a time (:func:`_staged`): the tracking
  drifts off a long path as a whole-path law does, so each stage is planned from the
  tracked state at rest, on the rest of the path polished exact from there (metric
  ``tracking_stages``).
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

from reactionless.planning.capture.laws import PathLaw, approach_law, path_law, progress
from reactionless.planning.capture.params import CaptureParams
from reactionless.planning.capture.plans import (
    CapturePlan,
    StandoffTarget,
    plan_approach,
    plan_capture,
    plan_matching,
)
from reactionless.planning.capture.run import run_capture
from reactionless.planning.capture.search import search_path
from reactionless.planning.capture.transcription import Transcription

__all__ = [
    "CaptureParams",
    "CapturePlan",
    "PathLaw",
    "StandoffTarget",
    "Transcription",
    "approach_law",
    "path_law",
    "plan_approach",
    "plan_capture",
    "plan_matching",
    "progress",
    "run_capture",
    "search_path",
]
