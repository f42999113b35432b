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
import pinocchio as pin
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

    Every array may have a leading axis of K systems (``a_des`` (K, n), ``G`` (K, m, n),
    ...; the result (K, n)).
    """
    if G.ndim == 3:  # K systems
        r = np.einsum("kij,kj->ki", G, a_des) + g + k_w * w_b
        x = np.linalg.solve(G @ G.transpose(0, 2, 1), r[..., None])
        return a_des - (G.transpose(0, 2, 1) @ x)[..., 0]
    if G.shape[0] == 1:  # planar: one row, the rest in floats
        row = G[0]
        r = float(row @ a_des) + float(g[0]) + k_w * float(w_b[0])
        return a_des - row * (r / float(row @ row))
    r = G @ a_des + g + k_w * w_b
    _, x, _ = dposv(G @ G.T, r, overwrite_b=True)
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
        self._pm = model.pin_model
        self._nqb, self._nb, self._n = model.nq_base, model.nb, model.n
        self._ang = slice(3, 6) if model.kind == SPATIAL else slice(2, 3)

    def _joint_accelerations(self, t: float, qp: np.ndarray, vp: np.ndarray, M: np.ndarray,
                             c: np.ndarray) -> tuple[np.ndarray, tuple]:
        """Steps 1-2: the joint accelerations (n,) rad/s^2 and the base map ``(A, b)``.

        ``M`` (nv, nv) needs only its upper triangle (CRBA's), ``c`` (nv,) the bias.
        """
        nb = self._nb
        if isinstance(t, float | int):
            q_r, qd_r, qdd_r = self.reference(t)
        else:
            q_r, qd_r, qdd_r = (np.array(x) for x in zip(*map(self.reference, t), strict=True))
        a = qdd_r + self.kd * (qd_r - vp[..., nb:]) + self.kp * (q_r - qp[..., self._nqb:])
        A, b = free_base_acceleration_map(M, c, nb)
        if self.reactionless:
            ang = self._ang
            a = reactionless_accelerations(a, A[..., ang, :], b[..., ang], vp[..., ang],
                                           self.k_w)
        return a, (A, b)

    def torques_at_state(self, t: float, qp: np.ndarray, vp: np.ndarray) -> np.ndarray:
        """Joint torques (n,) N m at time ``t`` (s), Pinocchio state ``qp`` (nq,), ``vp`` (nv,).

        ``qp`` must have a unit quaternion (spatial base).
        """
        M, c = pinocchio_mass_and_bias(self.model, qp, vp, data=self.data)
        a, base_map = self._joint_accelerations(t, qp, vp, M, c)
        return saturate(free_base_solve(M, c, a, self._nb, base_map=base_map)[1],
                        self.max_torque)

    def torques_at_states(self, t: np.ndarray, qp: np.ndarray, vp: np.ndarray) -> np.ndarray:
        """:meth:`torques_at_state` at K states at once (the samples of a run).

        ``t`` (K,) s, ``qp`` (K, nq) with unit quaternions, ``vp`` (K, nv); torques (K, n)
        N m.
        """
        M, c = pinocchio_mass_and_bias(self.model, qp, vp, data=self.data)
        a, base_map = self._joint_accelerations(np.asarray(t, dtype=float), qp, vp, M, c)
        return saturate(free_base_solve(M, c, a, self._nb, base_map=base_map)[1],
                        self.max_torque)

    def accelerations_at_state(self, t: float, qp: np.ndarray, vp: np.ndarray
                               ) -> np.ndarray | None:
        """Pinocchio's acceleration (nv,) under this law at ``(t, qp, vp)``, or None.

        What forward dynamics (ABA) of :meth:`torques_at_state`'s torques returns, without
        the torques: the joint accelerations of step 2 and the base's that eq. (1)'s base
        rows give for them (``A a + b``, :func:`~reactionless.dynamics.eom.
        free_base_acceleration_map`; base body-local for a spatial model), rad/s^2 and
        m/s^2. None where a torque limit clips the torques: then only ABA of the clipped
        torques tells the motion.
        """
        nb = self._nb
        out = np.empty(nb + self._n)
        if self.max_torque is None:  # the torques are not needed: CRBA's upper triangle
            M = pin.crba(self._pm, self.data, qp)  # is all the base map reads
            c = pin.nonLinearEffects(self._pm, self.data, qp, vp)
            out[nb:], (A, b) = self._joint_accelerations(t, qp, vp, M, c)
            out[:nb] = A @ out[nb:] + b
            return out
        M, c = pinocchio_mass_and_bias(self.model, qp, vp, data=self.data)
        out[nb:], base_map = self._joint_accelerations(t, qp, vp, M, c)
        out[:nb], tau = free_base_solve(M, c, out[nb:], nb, base_map=base_map)
        return None if np.any(np.abs(tau) > self.max_torque) else out
