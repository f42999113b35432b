"""The spare freedom of a redundant arm in task-space control (Sec. III-C, eq. 15-18).

Task-space control fixes the end-effector's linear velocity ``v`` (k = 3 coordinates for a
spatial model, 2 for a planar one) and keeps the base still (``H~bm qd = 0``, m rows). An
arm with more joints than that, ``n > m + k``, keeps ``r = n - m - k`` free directions: the
null space ``N`` (n, r) of

    A = [J_g,v; H~bm]                                                      (k + m, n)

Joint rates along ``N`` change neither ``v`` nor the base attitude, so adding them to the
rates of eq. (16) keeps the motion exactly reactionless and on its path. The option adds a
gradient step that increases a measure ``mu`` of the distance to the singularity of eq. (16):

    qd = qd_16 + w(t) gain sum_j (d ln mu / d alpha_j) N_j

with ``alpha_j`` the coordinate along column ``j`` of ``N``; each derivative is a central
difference of ``ln mu`` along ``N_j`` (the joints moved by +-``step`` = 1e-3 rad, the base
attitude held). The logarithm makes ``gain`` (rad/s) independent of the arm's scale: a
gain of 1 moves the joints at 1 rad/s where ``mu`` changes by 100 % per radian. In
task-space control ``w(t)`` is the quintic's speed shape (:func:`quintic_weight`): 0 at
the start and the end of the plan, 1 half way, so the option neither jerks the arm out of
rest nor keeps it moving at the target. Measures (:data:`REDUNDANCY_MEASURES`):

``singularity-index``
    ``S`` of eq. (18), the quantity the singularity watch stops on.
``smallest-singular-value``
    The smallest singular value of ``H~bh^d``. ``S`` is the product of ``H~bh^d``'s
    singular values and can stay large while one of them vanishes (and eq. 16 with it);
    this measure sees that.

(The smallest singular value of ``J_g``, the distance to the singularity of the
pseudo-inverse in ``qd = J_g^+ x_h``, was tried too: on satellite-7dof it avoided fewer
singular stops than these two and caused one; README, "Using the redundancy".)

For ``satellite-7dof`` (r = 1) the free direction is mostly a counter-rotation of the
forearm and wrist roll joints (the heavy joints cannot move much without turning the base),
so it changes these measures by 1-50 % per radian (README, "Using the redundancy").

Near a singularity of ``J_g`` these measures (both built on ``J_g^+``) vary sharply
along the free direction, and a gradient flow onto such a ridge is stiff: the adaptive
integrator of the plan creeps. The plan therefore stops (status ``stalled``) when the
option has been evaluated more than :data:`STALL_CALLS_PER_S` times per planned second
(at least :data:`STALL_CALLS_MIN`), which the smooth plans seen reach less than half of.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.linalg

from reactionless.dynamics.kinematics import dependent_rows, independent_rows
from reactionless.dynamics.reactionless import coupling_to_task
from reactionless.errors import ScenarioError
from reactionless.model.robot import FloatingBaseModel
from reactionless.planning.common import singularity_of
from reactionless.planning.kinematics import KinematicTerms, ZeroMomentumKinematics

NONE = "none"
DEFAULT_REDUNDANCY_GAIN = 1.0  # rad/s
#: Central-difference step along a free direction, rad. Not smaller: the measures come out of
#: pseudo-inverses and determinants with a relative round-off near 1e-11, and a gradient
#: noisier than about 1e-8 rad/s makes the plan's integrator (rtol 1e-10) creep.
DEFAULT_STEP = 1e-3
#: Evaluations of the option per planned second beyond which a plan counts as stalled (a
#: smooth 25 s plan of satellite-7dof takes about 20 per second; see :class:`SpareMotion`).
STALL_CALLS_PER_S = 400
STALL_CALLS_MIN = 4000

Measure = Callable[[FloatingBaseModel, KinematicTerms], float]


def _smallest_singular_value(model: FloatingBaseModel, terms: KinematicTerms) -> float:
    Hbh = coupling_to_task(terms.Hbm, terms.Jg)
    if not np.all(np.isfinite(Hbh)):
        return 0.0
    return float(np.linalg.svd(Hbh[:, dependent_rows(model)], compute_uv=False)[-1])


#: The measures the option can increase: name -> ``mu(model, terms)`` (> 0 away from the
#: singularity it measures).
REDUNDANCY_MEASURES: dict[str, Measure] = {"singularity-index": singularity_of,
                                           "smallest-singular-value": _smallest_singular_value}
#: Values of a strategy's ``redundancy`` parameter.
REDUNDANCY_CHOICES = (NONE, *REDUNDANCY_MEASURES)


def spare_count(model: FloatingBaseModel) -> int:
    """``r = n - m - k``: free directions left by the reactionless and position constraints."""
    return model.n - model.m - len(independent_rows(model))


def check_redundancy(model: FloatingBaseModel, redundancy: str) -> None:
    """Refuse ``redundancy`` other than ``"none"`` for an arm without a free direction.

    Raises
    ------
    ScenarioError
        Unknown measure, or ``r = 0`` (the paper robot: n = 3, m = 1, k = 2).
    """
    if redundancy == NONE:
        return
    if redundancy not in REDUNDANCY_MEASURES:
        raise ScenarioError(f"strategy.redundancy: unknown '{redundancy}'; "
                            f"known: {', '.join(REDUNDANCY_CHOICES)}")
    k = len(independent_rows(model))
    if spare_count(model) < 1:
        raise ScenarioError(f"strategy.redundancy: '{model.name}' has no free direction to use "
                            f"(n = {model.n} joints, m = {model.m} reactionless constraints, "
                            f"{k} position coordinates)")


def spare_directions(model: FloatingBaseModel, terms: KinematicTerms) -> np.ndarray:
    """Orthonormal basis ``N`` (n, r) of the null space of ``[J_g,v; H~bm]`` at ``terms``.

    Joint rates along ``N`` leave the end-effector's linear velocity and the base attitude
    unchanged (zero total momentum).
    """
    A = np.vstack([terms.Jg[independent_rows(model)], terms.Hbm])
    return scipy.linalg.null_space(A)


def measure_gradient(model: FloatingBaseModel, kin: ZeroMomentumKinematics, y: np.ndarray,
                     N: np.ndarray, measure: Measure, *, step: float = DEFAULT_STEP
                     ) -> np.ndarray:
    """``d ln mu / d alpha`` (r,) along the columns of ``N`` at reference vector ``y``.

    Central differences: the joints of ``y`` moved by ``+-step * N_j`` rad, the attitude
    held (every measure here is invariant to a rotation of the whole system). A component
    is 0 where ``mu`` is not positive on both sides.
    """
    grad = np.zeros(N.shape[1])
    dy = np.zeros_like(y)
    for j in range(N.shape[1]):
        dy[kin.na :] = step * N[:, j]
        hi = measure(model, kin.terms(y + dy))
        lo = measure(model, kin.terms(y - dy))
        if hi > 0.0 and lo > 0.0:
            grad[j] = (np.log(hi) - np.log(lo)) / (2.0 * step)
    return grad


def quintic_weight(t0: float, T: float) -> Callable[[float], float]:
    """``w(t) = 16 tau^2 (1 - tau)^2``, ``tau = (t - t0) / T``: the quintic's speed shape.

    0 at the start and the end of the plan (and after it), 1 half way: the option moves the
    arm while the task does, starts from rest without a jump in the planned rates, and
    leaves the arm still at the target.
    """

    def weight(t: float) -> float:
        tau = (t - t0) / T
        return 16.0 * tau * tau * (1.0 - tau) * (1.0 - tau) if 0.0 < tau < 1.0 else 0.0

    return weight


class SpareMotion:
    """The option's extra joint rates: ``motion(t, y, terms) -> w(t) gain N grad ln mu`` (n,).

    Parameters
    ----------
    model : FloatingBaseModel
    kin : ZeroMomentumKinematics
        The plan's kinematics (its ``terms`` are evaluated at the shifted joints).
    measure : callable
        ``mu(model, terms)``, one of :data:`REDUNDANCY_MEASURES`.
    gain : float
        rad/s per unit of ``d ln mu / d alpha``.
    weight : callable, optional
        ``w(t)`` in [0, 1] scaling the gain over time (default 1), for instance
        :func:`quintic_weight`.
    step : float
        Central-difference step, rad.
    """

    def __init__(self, model: FloatingBaseModel, kin: ZeroMomentumKinematics,
                 measure: Measure, gain: float, *,
                 weight: Callable[[float], float] | None = None, step: float = DEFAULT_STEP):
        self.model, self.kin, self.measure, self.gain, self.step = model, kin, measure, gain, step
        self.weight, self.calls = weight, 0
        self.t_stall: float | None = None

    def __call__(self, t: float, y: np.ndarray, terms: KinematicTerms) -> np.ndarray:
        """Extra joint rates (n,) rad/s at time ``t`` and reference vector ``y``."""
        w = 1.0 if self.weight is None else self.weight(t)
        if w == 0.0:
            return np.zeros(self.model.n)
        self.calls += 1
        N = spare_directions(self.model, terms)
        grad = measure_gradient(self.model, self.kin, y, N, self.measure, step=self.step)
        return (w * self.gain) * (N @ grad)

    def stall_event(self, t0: float) -> tuple:
        """A reference stop event: the plan has evaluated the option too often since ``t0``.

        More than ``max(STALL_CALLS_MIN, STALL_CALLS_PER_S * (t - t0))`` evaluations: the
        gradient flow has turned stiff near a singular configuration (status ``stalled``).
        """

        def stalled(t, y, terms):
            # Once over budget, the event is ``t_stall - t``: a root at the time it was
            # seen, so the integrator's root search finds a consistent sign change.
            budget = max(STALL_CALLS_MIN, STALL_CALLS_PER_S * (t - t0))
            if self.t_stall is None and self.calls > budget:
                self.t_stall = t
            return 1.0 if self.t_stall is None else self.t_stall - t

        return (stalled, "stalled",
                "the redundancy step stalled the plan near a singular configuration")


def spare_motion(model: FloatingBaseModel, kin: ZeroMomentumKinematics, redundancy: str,
                 gain: float, *, weight: Callable[[float], float] | None = None,
                 step: float = DEFAULT_STEP) -> SpareMotion | None:
    """The option's :class:`SpareMotion` for ``redundancy``.

    None for ``redundancy = "none"`` or a zero gain (the plain eq. 16).
    """
    if redundancy == NONE or gain == 0.0:
        return None
    check_redundancy(model, redundancy)
    return SpareMotion(model, kin, REDUNDANCY_MEASURES[redundancy], gain, weight=weight,
                       step=step)
