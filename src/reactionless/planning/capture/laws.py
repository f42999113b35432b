"""Reactionless laws that follow a solved path, and what their profiles are measured by.

A law (:class:`PathLaw`, :class:`AnchoredLaw`, :func:`approach_law`) integrates joint rates
in the reaction null space (eq. 13's projector) along the path's progress ``sigma(s)``
(:func:`progress`); its profile (DOP853 in ``s``) is what a plan becomes once timed.
:func:`profile_miss`, :func:`profile_turn` and :func:`profile_followed` measure a profile:
its plan's end-effector miss (m), the base turn (rad) and whether it keeps within the stops
(:func:`closest_sample`: where a plan that leaves them is stopped).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.interpolate import make_interp_spline

from reactionless.dynamics.reactionless import null_space_projector
from reactionless.math.rotations import normalised_quaternion
from reactionless.metrics.core import attitude_change
from reactionless.planning.capture.transcription import (
    Transcription,
    unrefined_jump,
)
from reactionless.planning.common import LIMIT_SLACK
from reactionless.planning.kinematics import KinematicTerms, ZeroMomentumKinematics
from reactionless.planning.reference import Reference, integrate_reference, knot_times

PATH_GAIN = 10.0  # per unit s, pull of the law back onto the transcribed path
# Steps of a path per piece of an AnchoredLaw: where each ends, the rest of the path is
# solved again from where the law got to. On a UR5 on a bus (6 joints, a 530-step path of
# the residual homotopy, both whole-path laws 0.6-0.7 m off) 16 steps a piece ended
# 2.9e-6 m from the target (0.65 million configurations); with 48 the law had left the
# path by 4.4 rad where the seventh piece ended, and the rest did not polish from there
ANCHOR_STEPS = 16
JOINT_PATH_GAIN = 50.0  # per unit s, the same for the law that holds the joints on the path
END_FADE = 0.1  # of the progress, over which that law fades the end-effector term in
DAMPING = 1e-3  # damped least squares of the law's end-effector rows, times the reach
SINGULAR_BAND = 0.05  # times the reach: below it, the law's damping grows
# the same for the approach: its line is short, and a wider band leaves the end-effector
# short of the target (measured: 2 mm of 3.7 mm left with 0.05, 3e-6 m with 0.005)
APPROACH_BAND = 0.005
# times the reach: a law ending this close to the target, not close enough, is followed by
# the reactionless approach from its end (the search's miss is then the approach's)
APPROACH_RADIUS = 0.05
RAMP_STEPS = 24  # steps of the path over which a long path's progress ramps up (and down)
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
# rad: a plan that found no path stops this far inside the stops at least (closest_sample)
STOP_CLEARANCE = 1e-3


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
    peaking at 1.875 times it, and its duration is shorter by up to 45 %. A path of fewer
    than three steps (a loop gait's last stage can be one) is taken on three, along its
    polyline: a cubic needs four knots.
    """
    if len(knots) < 4:
        s = np.linspace(0.0, 1.0, len(knots))
        knots = np.column_stack([np.interp(np.linspace(0.0, 1.0, 4), s, joint)
                                 for joint in np.asarray(knots).T])
    s = np.linspace(0.0, 1.0, len(knots))
    spline = make_interp_spline(s, knots, k=3)
    fine = np.linspace(0.0, 1.0, 4 * (len(knots) - 1) + 1)
    ee = path.end_effector(spline(fine))[:, path.rows]
    ramp = min(0.5, RAMP_STEPS / (len(knots) - 1))
    return PathLaw(spline, make_interp_spline(fine, ee, k=3), path.reach, ramp)


@dataclass
class PiecewiseLaw(PathLaw):
    """A law made of pieces, each a :class:`PathLaw`, run one after the other in ``s``.

    Attributes besides :class:`PathLaw`'s (whose ``spline`` and ``ee`` are those of the
    path as run, the pieces' knots end to end):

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
            return self.piece_rates(which[0], terms, q, s)
        out = np.empty(q.shape)
        for k in np.unique(which):
            at = which == k
            part = KinematicTerms(Hbm=terms.Hbm[at], Jg=terms.Jg[at], B=terms.B[at],
                                  ee=terms.ee[at])
            out[at] = self.piece_rates(k, part, q[at], s[at])
        return out

    def piece_rates(self, k: int, terms, q: np.ndarray, s: np.ndarray) -> np.ndarray:
        """``dq/ds`` (L, n) of piece ``k`` at ``s`` (L,) (its splines in the whole path's ``s``)."""
        return self.pieces[k].rates(terms, q, s)

    def profile(self, kin: ZeroMomentumKinematics, y0: np.ndarray, samples: int
                ) -> Reference:
        """The profile the pieces made (computed once, when the law was made)."""
        return self.stored


@dataclass
class AnchoredLaw(PiecewiseLaw):
    """A path's law run in pieces, the rest of the path solved again where each piece ends.

    Following a long reactionless path is unstable: what the law leaves off the path in
    the directions the reaction null space lacks cannot be corrected, and grows (on a
    6-joint arm's 530-step path, e-fold every 3 steps; both :class:`PathLaw` variants
    ended 0.6-0.7 m off). Here the law runs :data:`ANCHOR_STEPS` steps of the path at a
    time; where a piece ends, the rest of the path is polished exact again from the
    configuration the law got to (:func:`anchored_law`), and the next piece follows that.
    Every piece is a :class:`PathLaw` on its own splines (``start`` its progress), so the
    plan is reactionless throughout; the progress law ``sigma(s)`` is the whole path's.
    """


@dataclass
class StagedLaw(PiecewiseLaw):
    """A loop gait closed in stages, each stage's own law run end to end (:func:`staged_law`).

    Piece ``k`` (a :class:`PathLaw` with ``hold_joints``, on the stage's knots from where the
    last piece ended) runs over ``s`` in ``[cuts[k], cuts[k + 1]]`` (the last to 1) as over
    its own ``[0, 1]``: the arm comes to rest where each stage ends, and every rate is
    reactionless. Each stage's share of ``s`` is its share of the knots. ``spline`` and
    ``ee`` are those of the stages' knots end to end.
    """

    def __post_init__(self):
        super().__post_init__()
        self.widths = np.diff(np.append(self.cuts, 1.0))  # each stage's share of s

    def piece_rates(self, k: int, terms, q: np.ndarray, s: np.ndarray) -> np.ndarray:
        """``dq/ds`` (L, n) of stage ``k`` at ``s`` (L,): its own law at its own progress."""
        width = self.widths[k]
        return self.pieces[k].rates(terms, q, np.clip((s - self.cuts[k]) / width, 0.0, 1.0)
                                    ) / width

    @property
    def max_step(self) -> float:
        """The profile's longest step in ``s``: the shortest of the stages' own, scaled."""
        return float(min(piece.max_step * w for piece, w in zip(self.pieces, self.widths,
                                                                    strict=True)))


def staged_law(path: Transcription, stages) -> StagedLaw:
    """The :class:`StagedLaw` of ``stages``: ``(law, profile)`` pairs, one a stage.

    ``law`` a :class:`PathLaw` on the stage's knots, ``profile`` its own ``s``'s
    :meth:`PathLaw.profile` from where the last stage's ended. The stored profile is theirs
    end to end in the whole law's ``s`` (rates divided by each stage's share).
    """
    knots = [law.spline(np.linspace(0.0, 1.0, len(law.spline.c))) for law, _ in stages]
    counts = np.array([len(k) - 1 for k in knots], dtype=float)
    widths = counts / counts.sum()
    cuts = np.concatenate([[0.0], np.cumsum(widths)[:-1]])
    last = len(stages) - 1
    parts = [(c + w * ref.t, ref.y, ref.yd / w) if k == last else
             (c + w * ref.t[:-1], ref.y[:-1], ref.yd[:-1] / w)
             for k, ((_, ref), c, w) in enumerate(zip(stages, cuts, widths, strict=True))]
    profile = Reference(path.kin, *(np.concatenate([part[i] for part in parts])
                                    for i in range(3)))
    whole = path_law(path, np.vstack([knots[0]] + [k[1:] for k in knots[1:]]))
    return StagedLaw(whole.spline, whole.ee, whole.reach, whole.ramp, hold_joints=True,
                     pieces=tuple(law for law, _ in stages), cuts=cuts, stored=profile)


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


def approach_radius(reach: float) -> float:
    """Distance from the target (m) within which a law's end is followed by the approach.

    :data:`APPROACH_RADIUS` times ``reach`` (m; at least 0.1 m, as the transcription's).
    """
    return APPROACH_RADIUS * max(reach, 0.1)


def closest_sample(kin: ZeroMomentumKinematics, profile: Reference, goal: np.ndarray,
                   rows: np.ndarray, lower: np.ndarray, upper: np.ndarray
                   ) -> tuple[int, float]:
    """The sample of a law's profile where a plan stopped short of the stops comes closest.

    Among the samples before the profile first comes within :data:`STOP_CLEARANCE` of the
    joint bounds ``lower``, ``upper`` (n,) rad (a plan integrated to its own tolerance must
    not meet them: it would stop there at speed), the one whose end-effector is closest to
    ``goal`` (3,) m in ``rows``. Returns its index and that distance (m): the start's where
    even the start is not within them.
    """
    q = profile.y[:, kin.na:]
    # a joint that starts nearer a bound than that (a start on its stop) keeps its start's
    # distance instead
    below = np.clip(np.minimum(STOP_CLEARANCE, q[0] - lower), 0.0, None)
    above = np.clip(np.minimum(STOP_CLEARANCE, upper - q[0]), 0.0, None)
    inner = within_stops(q, lower + below, upper - above)
    within = np.cumprod(inner).astype(bool)
    within[0] = True
    distance = np.linalg.norm((kin.terms(profile.y).ee - goal)[:, rows], axis=1)
    i = int(np.argmin(np.where(within, distance, np.inf)))
    return i, float(distance[i])


def profile_miss(kin: ZeroMomentumKinematics, profile: Reference, goal: np.ndarray,
                 rows: np.ndarray, lower: np.ndarray, upper: np.ndarray, enough: float
                 ) -> float:
    """Distance (m) from ``goal`` in ``rows`` of the plan a law's profile makes.

    The profile's end where it runs to its end within the joint bounds ``lower``,
    ``upper`` (n,) rad; where it ended early (:meth:`PathLaw.profile`) or leaves them, the
    plan is stopped where it comes closest before that (:func:`closest_sample`), and the
    miss is that distance, at least ``enough`` (never good enough).
    """
    if profile_followed(kin, profile, lower, upper):
        return float(np.linalg.norm((kin.terms(profile.y[-1]).ee - goal)[rows]))
    return max(closest_sample(kin, profile, goal, rows, lower, upper)[1], enough)


def profile_turn(kin: ZeroMomentumKinematics, profile: Reference) -> float:
    """Largest rotation (rad) of the base along a profile from its first attitude."""
    attitude = profile.y[:, : kin.na]
    if kin.planar:
        return float(np.max(np.abs(attitude[:, 0] - attitude[0, 0])))
    return attitude_change(normalised_quaternion(attitude))


def profile_followed(kin: ZeroMomentumKinematics, profile: Reference, lower: np.ndarray,
                     upper: np.ndarray) -> bool:
    """Whether a law's profile ran to its end within the joint bounds (n,) rad.

    Within them to :data:`~reactionless.planning.common.LIMIT_SLACK`, as a plan's stop is
    (a start on a bound is on it to round-off).
    """
    return profile.status != "failed" and bool(within_stops(profile.y[:, kin.na:], lower,
                                                            upper).all())


def within_stops(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Whether joint angles ``q`` (K, n) rad lie within ``lower``, ``upper`` (n,): (K,) bool.

    To :data:`~reactionless.planning.common.LIMIT_SLACK`, as a plan's stop event is (a
    start on a bound is on it to round-off).
    """
    return np.all((q >= lower - LIMIT_SLACK) & (q <= upper + LIMIT_SLACK), axis=-1)
