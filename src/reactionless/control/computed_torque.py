"""Computed-torque tracking that keeps the base still: the default tracking law.

The PD law (14) tracks a reactionless reference only as well as its tracking error lets
it, and that error turns the base. This law instead chooses the joint accelerations:

1. desired joint accelerations of a critically damped error loop (acceleration gains)::

       a_des = qdd_r + Kd (qd_r - qd) + Kp (q_r - q)        (Kp 1/s^2, Kd 1/s)

2. kept reactionless at the *actual* state: with the base free and no base wrench, the base
   rows of eq. (1) make the base angular acceleration affine in the joint accelerations,
   ``wd_b = G a + g`` (the angular rows of ``xdd_b = -H_b^-1 (H_bm a + c_b)``,
   :func:`~reactionless.dynamics.eom.free_base_acceleration_map`). The smallest change of
   ``a_des`` (Euclidean norm) that makes ``wd_b = -k_w w_b``::

       a = a_des - G^+ (G a_des + g + k_w w_b)

   On a reactionless reference with ``w_b = 0`` the base angular velocity stays zero
   (to the integrator's tolerance), whatever the tracking error; a non-zero one decays at
   the rate ``k_w``.
3. the joint torques that realise ``a`` with the base free, eq. (1)
   (:func:`~reactionless.dynamics.eom.free_base_solve`), then clipped to the torque limits.

Everything is evaluated in Pinocchio's coordinates. For a spatial base the angular rows
are body-local; ``d/dt (R w_local) = R wd_local``, so ``wd_local = -k_w w_local`` is the
same condition in the inertial frame. External wrenches are not compensated.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg.lapack import dposv

from reactionless.control.saturation import saturate
from reactionless.dynamics.eom import (
    free_base_acceleration_map,
    free_base_solve,
    pinocchio_mass_and_bias,
)
from reactionless.model.robot import SPATIAL, FloatingBaseModel

#: Acceleration gains of the error loop: 7 rad/s, critically damped, on every joint.
DEFAULT_CT_KP = 49.0  # 1/s^2
DEFAULT_CT_KD = 14.0  # 1/s
#: Decay rate of a base angular velocity, 1/s.
DEFAULT_BASE_RATE_GAIN = 7.0

#: A joint reference with accelerations: t (s) -> (q_r, qd_r, qdd_r), each (n,).
JointMotionReference = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]


def reactionless_accelerations(a_des: np.ndarray, G: np.ndarray, g: np.ndarray,
                               w_b: np.ndarray, k_w: float) -> np.ndarray:
    """The joint accelerations (n,) closest to ``a_des`` that turn the base as ``-k_w w_b``.

    The base angular acceleration ``G a + g`` is made ``-k_w w_b``.

    ``a = a_des - G^+ (G a_des + g + k_w w_b)``, ``G^+ = G^T (G G^T)^-1`` (``G`` full row
    rank).

    Parameters
    ----------
    a_des : ndarray (n,)
        Desired joint accelerations, rad/s^2.
    G : ndarray (m, n)
        Base angular acceleration per joint acceleration (1 spatial: 3 rows; planar: 1).
    g : ndarray (m,)
        Base angular acceleration at zero joint acceleration, rad/s^2.
    w_b : ndarray (m,)
        Base angular velocity, rad/s, in the same frame as ``G``'s rows.
    k_w : float
        Decay rate, 1/s.
    """
    r = G @ a_des + g + k_w * w_b
    if G.shape[0] == 1:  # planar: one row
        return a_des - G[0] * (r[0] / (G[0] @ G[0]))
    _, x, _ = dposv(G @ G.T, r)
    return a_des - G.T @ x


@dataclass
class ComputedTorqueController:
    """The computed-torque law of this module, tracking one reference.

    A full-state controller of :class:`~reactionless.simulation.system.ForwardSystem`:
    :meth:`torques_at_state` takes Pinocchio's ``(t, qp, vp)``.

    Attributes
    ----------
    model : FloatingBaseModel
    reference : callable
        ``t -> (q_r, qd_r, qdd_r)`` (n,) rad, rad/s, rad/s^2.
    kp, kd : float or ndarray (n,)
        Acceleration gains, 1/s^2 and 1/s.
    k_w : float
        Base angular velocity decay rate, 1/s.
    max_torque : ndarray (n,) or None
        Torque limits, N m (None: unlimited).
    reactionless : bool
        Keep the base still (step 2). False for a reference that is not reactionless
        (GJM's plan, a joint profile): plain computed torque, the base reacting as the
        reference's motion makes it.
    """

    model: FloatingBaseModel
    reference: JointMotionReference
    kp: float | np.ndarray = DEFAULT_CT_KP
    kd: float | np.ndarray = DEFAULT_CT_KD
    k_w: float = DEFAULT_BASE_RATE_GAIN
    max_torque: np.ndarray | None = None
    reactionless: bool = True
    data: object = field(default=None, repr=False)

    def __post_init__(self):
        model = self.model
        self.data = self.data or model.create_data()
        self._nqb, self._nb, self._n = model.nq_base, model.nb, model.n
        self._ang = slice(3, 6) if model.kind == SPATIAL else slice(2, 3)

    def torques_at_state(self, t: float, qp: np.ndarray, vp: np.ndarray) -> np.ndarray:
        """Joint torques (n,) N m at time ``t`` (s), Pinocchio state ``qp`` (nq,), ``vp`` (nv,).

        ``qp`` must have a unit quaternion (spatial base).
        """
        nqb, nb = self._nqb, self._nb
        q_r, qd_r, qdd_r = self.reference(t)
        a_des = qdd_r + self.kd * (qd_r - vp[nb:]) + self.kp * (q_r - qp[nqb:])
        M, c = pinocchio_mass_and_bias(self.model, qp, vp, data=self.data)
        A, b = free_base_acceleration_map(M, c, nb)
        if self.reactionless:
            ang = self._ang
            a_des = reactionless_accelerations(a_des, A[ang], b[ang], vp[ang], self.k_w)
        return saturate(free_base_solve(M, c, a_des, nb, base_map=(A, b))[1], self.max_torque)
