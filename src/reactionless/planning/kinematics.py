"""Zero-momentum kinematics: the motion the planners reason about.

The paper's planners work on joint rates under momentum conservation with the system
starting at rest: the total momentum stays zero, the system CoM stays where it was, and
the base twist follows from the joint rates (``nu_b = B qd``, see
:func:`reactionless.dynamics.momentum_base_map`). A planner's reference state is therefore
only the joint angles and the base attitude; the end-effector position follows from the
fixed CoM, ``W_p_E = W_p_G(0) + (W_p_E - W_p_G)(q, attitude)``.

:class:`ZeroMomentumKinematics` evaluates, at one reference configuration, every quantity
a planner needs with one pass of Pinocchio: ``H~bm`` (3), ``J_g`` (4), the base map ``B``,
and the end-effector position.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dgesv as _gesv

from reactionless.dynamics.kinematics import _LWA, task_rows
from reactionless.dynamics.kinematics import center_of_mass as _com
from reactionless.math import quat_to_matrix
from reactionless.model.robot import PLANAR, FloatingBaseModel, State
from reactionless.simulation.paths import plain
from reactionless.simulation.system import quaternion_rate


@dataclass(frozen=True)
class KinematicTerms:
    """Planner quantities at one configuration (inertial frame, zero total momentum).

    Attributes
    ----------
    Hbm : ndarray (m, n)
        ``H~bm`` of eq. (3), kg m^2.
    Jg : ndarray (k, n)
        Generalized Jacobian of eq. (4); rows ``[vx, vy, omega_z]`` (planar) or
        ``[v; omega]`` (spatial).
    B : ndarray (nb, n)
        Mixed base twist per unit joint rate.
    ee : ndarray (3,)
        End-effector position with the CoM held at its initial place, m.
    """

    Hbm: np.ndarray
    Jg: np.ndarray
    B: np.ndarray
    ee: np.ndarray


class ZeroMomentumKinematics:
    """Evaluate :class:`KinematicTerms` along a planner's reference.

    The reference vector is ``y = [attitude, q]``: the base yaw (1,) for a planar model or
    the base quaternion (4,) scalar last for a spatial one, then the joint angles (n,).

    Parameters
    ----------
    model : FloatingBaseModel
    initial : State
        The state the motion starts from; its CoM is held fixed.
    """

    def __init__(self, model: FloatingBaseModel, initial: State):
        self.model = model
        self.pm = model.pin_model
        self.data = model.create_data()
        self.planar = model.kind == PLANAR
        self.na = 1 if self.planar else 4
        self.com0 = _com(model, initial)
        self.rows = task_rows(model)
        self.ang = model.angular_rows
        self._qp = np.zeros(self.pm.nq)
        if not self.planar:
            self._qp[6] = 1.0

    def initial_vector(self, state: State) -> np.ndarray:
        """Reference vector ``[attitude, q]`` of a state."""
        return self.initial_vectors(state.base_quaternion[None, :], state.q[None, :])[0]

    def initial_vectors(self, base_quaternion: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Reference vectors (N, na + n) of sampled states, as :meth:`initial_vector` each.

        ``base_quaternion`` (N, 4) scalar last, ``q`` (N, n) rad.
        """
        quat = np.asarray(base_quaternion, dtype=float)
        if self.planar:
            att = 2.0 * np.arctan2(quat[:, 2], quat[:, 3])[:, None]
        else:
            att = quat
        return np.concatenate([att, np.asarray(q, dtype=float)], axis=1)

    def terms(self, y: np.ndarray) -> KinematicTerms:
        """All planner quantities at reference vector ``y``.

        The lean path of :meth:`terms_plain` (same Pinocchio calls; the base rotation from
        the quaternion's scalars, LAPACK's ``gesv`` called directly): equal to round-off.
        """
        if plain():
            return self.terms_plain(y)
        model, pm, data = self.model, self.pm, self.data
        nb, na = model.nb, self.na
        qp = self._qp
        if self.planar:
            qp[2] = y[0]
        else:
            x, qy, z, w = y[:4].tolist()
            inv = 1.0 / math.sqrt(x * x + qy * qy + z * z + w * w)
            x, qy, z, w = x * inv, qy * inv, z * inv, w * inv
            qp[3:7] = (x, qy, z, w)
        qp[model.nq_base :] = y[na:]
        Ag = pin.computeCentroidalMap(pm, data, qp)
        pin.computeJointJacobians(pm, data, qp)
        ee = self.com0 + pin.updateFramePlacement(pm, data, model.ee_frame_id).translation
        ee -= data.com[0]
        J = pin.getFrameJacobian(pm, data, model.ee_frame_id, _LWA)
        if not self.planar:  # body-local base columns -> mixed (inertial) columns
            Rt = _rotation_t(x, qy, z, w)
            Ag = Ag.copy()
            Ag[:, :6] = (Ag[:, :6].reshape(6, 2, 3) @ Rt).reshape(6, 6)
            J = J.copy()
            J[:, :6] = (J[:, :6].reshape(6, 2, 3) @ Rt).reshape(6, 6)
            Ag_r, Jr = Ag, J
        else:
            Ag_r, Jr = Ag[self.rows], J[self.rows]
        _, _, B, info = _gesv(Ag_r[:, :nb], Ag_r[:, nb:])
        if info != 0:
            raise np.linalg.LinAlgError("Singular matrix")
        B = -B
        Jg = Jr[:, nb:] + Jr[:, :nb] @ B
        return KinematicTerms(Hbm=Ag[self.ang, nb:], Jg=Jg, B=B, ee=ee)

    def base_maps(self, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``H~bm`` and ``B`` of :meth:`terms` at many reference vectors at once.

        Parameters
        ----------
        Y : ndarray (K, na + n)
            Reference vectors ``[attitude, q]`` (quaternions need not be unit).

        Returns
        -------
        Hbm : ndarray (K, m, n)
            ``H~bm`` of eq. (3), kg m^2, one per row of ``Y``.
        B : ndarray (K, nb, n)
            Mixed base twist per unit joint rate.

        One Pinocchio centroidal map per configuration; the frame change and the solve for
        ``B`` are stacked numpy operations (equal to :meth:`terms` to round-off).
        """
        Hbm, B, _ = self._stacked(Y, jacobians=False)
        return Hbm, B

    def coupling_terms(self, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``H~bm`` (K, m, n) and ``J_g`` (K, k, n) of :meth:`terms` at many vectors.

        ``Y`` (K, na + n) as :meth:`base_maps`; ``H~bm`` in kg m^2. What the singularity
        index (18) needs, one Pinocchio pass per configuration, the rest stacked.
        """
        Hbm, _, Jg = self._stacked(Y, jacobians=True)
        return Hbm, Jg

    def _stacked(self, Y, *, jacobians: bool):
        model, pm, data = self.model, self.pm, self.data
        nb, na, nqb = model.nb, self.na, model.nq_base
        Y = np.asarray(Y, dtype=float)
        K = len(Y)
        Ag = np.empty((K, 6, pm.nv))
        J = np.empty((K, 6, pm.nv)) if jacobians else None
        Qp = np.empty((K, pm.nq))
        Qp[:] = self._qp
        Qp[:, nqb:] = Y[:, na:]
        if self.planar:
            Qp[:, 2] = Y[:, 0]
        else:
            quats = Y[:, :4] / np.sqrt(np.einsum("ij,ij->i", Y[:, :4], Y[:, :4]))[:, None]
            Qp[:, 3:7] = quats
        centroidal_map = pin.computeCentroidalMap
        if jacobians:
            joint_jacobians, frame_jacobian = pin.computeJointJacobians, pin.getFrameJacobian
            fid = model.ee_frame_id
            for k, qp in enumerate(Qp):
                Ag[k] = centroidal_map(pm, data, qp)
                joint_jacobians(pm, data, qp)
                J[k] = frame_jacobian(pm, data, fid, _LWA)
        else:
            for k, qp in enumerate(Qp):
                Ag[k] = centroidal_map(pm, data, qp)
        if self.planar:
            Ag_r = Ag[:, self.rows]
            Jr = J[:, self.rows] if jacobians else None
        else:
            Rt = np.swapaxes(quat_to_matrix(quats), 1, 2)[:, None]  # body-local -> mixed
            Ag[:, :, :6] = (Ag[:, :, :6].reshape(K, 6, 2, 3) @ Rt).reshape(K, 6, 6)
            Ag_r = Ag
            if jacobians:
                J[:, :, :6] = (J[:, :, :6].reshape(K, 6, 2, 3) @ Rt).reshape(K, 6, 6)
            Jr = J
        B = -np.linalg.solve(Ag_r[:, :, :nb], Ag_r[:, :, nb:])
        Jg = Jr[:, :, nb:] + Jr[:, :, :nb] @ B if jacobians else None
        return Ag[:, self.ang, nb:], B, Jg

    def terms_plain(self, y: np.ndarray) -> KinematicTerms:
        """All planner quantities at reference vector ``y`` (the plain reference path)."""
        model, pm, data = self.model, self.pm, self.data
        nb, na = model.nb, self.na
        qp = self._qp
        if self.planar:
            qp[2] = y[0]
            R = None
        else:
            quat = y[:4] / np.linalg.norm(y[:4])
            qp[3:7] = quat
            R = quat_to_matrix(quat)
        qp[model.nq_base :] = y[na:]
        Ag = pin.computeCentroidalMap(pm, data, qp)
        pin.computeJointJacobians(pm, data, qp)
        pin.updateFramePlacements(pm, data)
        J = pin.getFrameJacobian(pm, data, model.ee_frame_id, _LWA)
        if R is not None:  # body-local base columns -> mixed (inertial) columns
            Ag = Ag.copy()
            J = J.copy()
            for M in (Ag, J):
                M[:, :3] = M[:, :3] @ R.T
                M[:, 3:6] = M[:, 3:6] @ R.T
        Ag_r = Ag[self.rows]
        B = -np.linalg.solve(Ag_r[:, :nb], Ag_r[:, nb:])
        Jr = J[self.rows]
        Jg = Jr[:, nb:] + Jr[:, :nb] @ B
        ee = self.com0 + data.oMf[model.ee_frame_id].translation - data.com[0]
        return KinematicTerms(Hbm=Ag[self.ang, nb:], Jg=Jg, B=B, ee=ee)

    def attitude_rate(self, y: np.ndarray, base_omega: np.ndarray) -> np.ndarray:
        """Derivative of the attitude part of ``y`` for an inertial base angular velocity.

        ``base_omega`` is (1,) ``omega_z`` for a planar model, (3,) for a spatial one.
        """
        if self.planar:
            return np.asarray(base_omega[-1:], dtype=float)
        if plain():
            quat = y[:4] / np.linalg.norm(y[:4])
            return quaternion_rate(quat, quat_to_matrix(quat).T @ base_omega)
        x, qy, z, w = y[:4].tolist()
        inv = 1.0 / math.sqrt(x * x + qy * qy + z * z + w * w)
        x, qy, z, w = x * inv, qy * inv, z * inv, w * inv
        # For a unit quaternion, d quat / dt = 0.5 [omega_inertial; 0] * quat.
        ox, oy, oz = base_omega.tolist()
        return 0.5 * np.array([ox * w + oy * z - oz * qy, oy * w + oz * x - ox * z,
                               oz * w + ox * qy - oy * x, -(ox * x + oy * qy + oz * z)])

    def attitude_rates(self, Y: np.ndarray, base_omega: np.ndarray) -> np.ndarray:
        """:meth:`attitude_rate` of many reference vectors ``Y`` (K, na + n) at once.

        ``base_omega`` is (K, 1) ``omega_z`` (planar) or (K, 3) inertial (spatial), rad/s;
        returns (K, na).
        """
        if self.planar:
            return np.asarray(base_omega[:, -1:], dtype=float)
        quats = Y[:, :4] / np.sqrt(np.einsum("ij,ij->i", Y[:, :4], Y[:, :4]))[:, None]
        x, qy, z, w = quats.T
        ox, oy, oz = base_omega.T
        return 0.5 * np.stack([ox * w + oy * z - oz * qy, oy * w + oz * x - ox * z,
                               oz * w + ox * qy - oy * x, -(ox * x + oy * qy + oz * z)],
                              axis=1)

    def rate(self, y: np.ndarray, qd: np.ndarray, terms: KinematicTerms) -> np.ndarray:
        """``ydot`` for joint rates ``qd`` (n,): attitude rate from ``B``, then ``qd``."""
        omega = (terms.B @ qd)[-1:] if self.planar else (terms.B @ qd)[3:6]
        return np.concatenate([self.attitude_rate(y, omega), qd])


def _rotation_t(x: float, y: float, z: float, w: float) -> np.ndarray:
    """``R.T`` (3, 3) of a unit scalar-last quaternion given by its scalars."""
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w)],
        [2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w)],
        [2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)],
    ])

