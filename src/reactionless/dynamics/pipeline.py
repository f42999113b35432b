"""The one Pinocchio pass per configuration that every reactionless quantity starts from.

As in SPART's pipeline (kinematics, then the inertias, then the maps built from them),
:func:`kinematic_pass` evaluates at a configuration, or at a stack of K configurations,
everything the equations of Sec. III need: the centroidal momentum map, the end-effector
Jacobian, the end-effector position and the system centre of mass. The functions of
:mod:`reactionless.dynamics.reactionless` turn its :class:`KinematicPass` into ``H~bm``,
``B``, ``J_g``, ``H~bh`` and ``S``.

Pinocchio gives the free-flyer's velocity columns in the base frame; the pass turns them
into the API's mixed convention (base twist in the inertial frame) with the base rotation
Pinocchio has just computed (``oMi`` of the root joint).

:func:`centroidal_joint_map` is the part of the pass that eq. (3) needs alone, and
:func:`momentum_joint_derivative` the pass's derivative: how the centroidal momentum of
given joint rates (the base at rest) changes with the joint angles, from Pinocchio's
centroidal dynamics derivatives.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from reactionless.math.rotations import normalised_quaternion
from reactionless.model.robot import PLANAR, FloatingBaseModel, State

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class KinematicPass(NamedTuple):
    """Pinocchio's quantities at one configuration (or a leading axis of K of them).

    Mixed convention: generalized velocity ``nu = [base twist; qd]`` with the base twist
    ``[W_v_B; W_omega_B]`` in the inertial frame (``[vx, vy, omega_z]`` for a planar model).

    Attributes
    ----------
    Ag : ndarray (6, nb + n) or (K, 6, nb + n)
        Centroidal momentum map: ``[P; L_G] = Ag @ nu``, kg m/s and kg m^2/s, inertial frame.
    J : ndarray (6, nb + n) or (K, 6, nb + n), or None
        End-effector Jacobian: ``[W_v_E; W_omega_E] = J @ nu`` (None if not asked for).
    ee : ndarray (3,) or (K, 3), or None
        End-effector position ``W_p_E``, m (None if the Jacobian was not asked for).
    com : ndarray (3,) or (K, 3)
        System centre of mass ``W_p_G``, m.
    """

    Ag: np.ndarray
    J: np.ndarray | None
    ee: np.ndarray | None
    com: np.ndarray


def configurations(model: FloatingBaseModel, state) -> np.ndarray:
    """Pinocchio configuration (nq,) of a :class:`State`; an array passes through as floats.

    An array is a configuration (nq,) or a stack of them (K, nq).
    """
    if isinstance(state, State):
        return model.to_pinocchio(state)[0]
    return np.asarray(state, dtype=float)


def _unit_configurations(model: FloatingBaseModel, configuration) -> np.ndarray:
    """:func:`configurations` with a spatial base's quaternion normalised (a copy)."""
    qp = configurations(model, configuration)
    if model.kind != PLANAR:
        qp = qp.copy()
        qp[..., 3:7] = normalised_quaternion(qp[..., 3:7])
    return qp


def kinematic_pass(model: FloatingBaseModel, configuration, *, data=None, jacobian: bool = True
                   ) -> KinematicPass:
    """One Pinocchio pass: centroidal map, end-effector Jacobian and position, CoM.

    Parameters
    ----------
    configuration : State or ndarray (nq,) or (K, nq)
        A state, or Pinocchio configurations ``[base position, base attitude, q]`` (the
        base quaternion scalar last, need not be unit: it is normalised here; a planar
        base is ``[x, y, yaw]``), m and rad.
    data : pinocchio.Data, optional
        Workspace reused between calls.
    jacobian : bool
        Also evaluate the end-effector Jacobian and position (else ``J``, ``ee`` are None).

    Returns
    -------
    KinematicPass
        Without a leading axis for one configuration, with (K, ...) for a stack.
    """
    qp = _unit_configurations(model, configuration)
    data = data or model.create_data()
    spatial = model.kind != PLANAR
    if qp.ndim == 1:
        return _pass_at(model, data, qp, jacobian, spatial)
    pm, fid = model.pin_model, model.ee_frame_id
    K, nv = len(qp), pm.nv
    out = KinematicPass(Ag=np.empty((K, 6, nv)), J=np.empty((K, 6, nv)) if jacobian else None,
                        ee=np.empty((K, 3)) if jacobian else None, com=np.empty((K, 3)))
    Rt = np.empty((K, 3, 3)) if spatial else None
    for k, qk in enumerate(qp):  # the Pinocchio calls of _pass_at, written into the stack
        out.Ag[k] = pin.computeCentroidalMap(pm, data, qk)
        out.com[k] = data.com[0]
        if jacobian:
            pin.computeJointJacobians(pm, data, qk)
            out.J[k] = pin.getFrameJacobian(pm, data, fid, _LWA)
            out.ee[k] = pin.updateFramePlacement(pm, data, fid).translation
        if spatial:
            Rt[k] = data.oMi[1].rotation.T
    if spatial:
        _to_mixed(out.Ag, Rt[:, None])
        if jacobian:
            _to_mixed(out.J, Rt[:, None])
    return out


def centroidal_joint_map(model: FloatingBaseModel, configuration, *, data=None
                         ) -> np.ndarray:
    """The joint columns (6, n) or (K, 6, n) of the centroidal momentum map alone.

    ``[P; L_G]`` per unit joint rate with the base at rest (kg m/s, kg m^2/s per rad/s,
    inertial frame): :func:`kinematic_pass`'s ``Ag[:, nb:]``, which no base-velocity
    convention changes, without the base columns, the Jacobian or the CoM (half the
    cost of a pass where only eq. (3) is asked for). ``configuration`` as there.
    """
    qp = _unit_configurations(model, configuration)
    data = data or model.create_data()
    pm, nb = model.pin_model, model.nb
    if qp.ndim == 1:
        return pin.computeCentroidalMap(pm, data, qp)[:, nb:].copy()
    out = np.empty((len(qp), 6, model.n))
    for k, qk in enumerate(qp):
        out[k] = pin.computeCentroidalMap(pm, data, qk)[:, nb:]
    return out


def _to_mixed(M: np.ndarray, Rt: np.ndarray) -> None:
    """Body-local base columns of ``M`` (..., 6, nv) to the mixed convention, in place.

    ``M[:, :3] R^T`` and ``M[:, 3:6] R^T``, with ``Rt`` (..., 3, 3) the transposed base
    rotation ``R``.
    """
    lead = M.shape[:-2]
    M[..., :6] = (M[..., :6].reshape(*lead, 6, 2, 3) @ Rt).reshape(*lead, 6, 6)


def _pass_at(model, data, qp, jacobian: bool, spatial: bool) -> KinematicPass:
    """:func:`kinematic_pass` at one configuration, its quaternion already unit."""
    pm, fid = model.pin_model, model.ee_frame_id
    Ag = pin.computeCentroidalMap(pm, data, qp).copy()
    J = ee = None
    if jacobian:
        pin.computeJointJacobians(pm, data, qp)
        J = pin.getFrameJacobian(pm, data, fid, _LWA)
        ee = pin.updateFramePlacement(pm, data, fid).translation.copy()
    com = data.com[0].copy()
    if spatial:
        Rt = data.oMi[1].rotation.T
        _to_mixed(Ag, Rt)
        if jacobian:
            _to_mixed(J, Rt)
    return KinematicPass(Ag=Ag, J=J, ee=ee, com=com)


def momentum_joint_derivative(model: FloatingBaseModel, configuration, qd: np.ndarray, *,
                              data=None) -> np.ndarray:
    """``d(Ag(q) [0; qd]) / dq`` (6, n) or (K, 6, n): the momentum's change with the joints.

    The centroidal momentum ``[P; L_G]`` (kg m/s, kg m^2/s, inertial frame) of joint rates
    ``qd`` with the base at rest, differentiated with respect to the joint angles at
    ``qd`` held (per rad, or per m of a prismatic joint); ``L_G``'s rows are ``H~bm qd``'s
    derivative (eq. 3). From ``pinocchio.computeCentroidalDynamicsDerivatives`` (its
    ``dh_dq``, the joint columns), exact where finite differences of
    :func:`kinematic_pass` carry their step's error.

    Parameters
    ----------
    configuration : State or ndarray (nq,) or (K, nq)
        As for :func:`kinematic_pass` (the base pose enters through its attitude).
    qd : ndarray (n,) or (K, n)
        Joint rates, rad/s (m/s), one row per configuration.
    data : pinocchio.Data, optional
        Workspace reused between calls.
    """
    qp = _unit_configurations(model, configuration)
    data = data or model.create_data()
    pm, nb = model.pin_model, model.nb
    single = qp.ndim == 1
    qp, qd = np.atleast_2d(qp), np.atleast_2d(np.asarray(qd, dtype=float))
    v, a = np.zeros(pm.nv), np.zeros(pm.nv)
    out = np.empty((len(qp), 6, model.n))
    for k, qk in enumerate(qp):
        v[nb:] = qd[k]
        out[k] = pin.computeCentroidalDynamicsDerivatives(pm, data, qk, v, a)[0][:, nb:]
    return out[0] if single else out
