"""Forward kinematics: end-effector pose and velocity, system centre of mass."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from reactionless.dynamics.pipeline import kinematic_pass
from reactionless.model.robot import PLANAR, FloatingBaseModel, State

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def task_rows(model: FloatingBaseModel) -> np.ndarray:
    """Rows of a 6-vector ``[v; omega]`` that a model can move: (3,) planar, (6,) spatial.

    For a planar model these are ``vx, vy, omega_z`` (indices 0, 1, 5).
    """
    return np.array([0, 1, 5]) if model.kind == PLANAR else np.arange(6)


def dependent_rows(model: FloatingBaseModel) -> np.ndarray:
    """Dependent end-effector velocity components of eq. (15): the angular velocity.

    Indices into the rows of ``J_g`` (eq. 4): (1,) ``omega_z`` planar, (3,) spatial.
    """
    return np.array([2]) if model.kind == PLANAR else np.array([3, 4, 5])


def independent_rows(model: FloatingBaseModel) -> np.ndarray:
    """Independent components of eq. (15): the linear velocity, (2,) planar, (3,) spatial."""
    return np.array([0, 1]) if model.kind == PLANAR else np.array([0, 1, 2])


def end_effector_pose(model: FloatingBaseModel, state: State, *, data=None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """End-effector position ``W_p_E`` (3,) m and attitude ``W_R_E`` (3, 3)."""
    data = data or model.create_data()
    qp, _ = model.to_pinocchio(state)
    pin.framesForwardKinematics(model.pin_model, data, qp)
    oMf = data.oMf[model.ee_frame_id]
    return oMf.translation.copy(), oMf.rotation.copy()


def end_effector_position(model: FloatingBaseModel, state: State, *, data=None) -> np.ndarray:
    """End-effector position ``W_p_E`` (3,), m, inertial frame."""
    return end_effector_pose(model, state, data=data)[0]


def end_effector_velocity(model: FloatingBaseModel, state: State, *, data=None) -> np.ndarray:
    """End-effector point's linear velocity ``W_v_E`` (3,), m/s, inertial frame."""
    data = data or model.create_data()
    qp, vp = model.to_pinocchio(state)
    pin.forwardKinematics(model.pin_model, data, qp, vp)
    v = pin.getFrameVelocity(model.pin_model, data, model.ee_frame_id, _LWA)
    return np.array(v.linear)


def center_of_mass(model: FloatingBaseModel, state: State, *, data=None) -> np.ndarray:
    """System centre of mass ``W_p_G`` (3,), m, inertial frame."""
    data = data or model.create_data()
    qp, _ = model.to_pinocchio(state)
    return pin.centerOfMass(model.pin_model, data, qp).copy()


def end_effector_jacobian(model: FloatingBaseModel, state, *, data=None) -> np.ndarray:
    """Jacobian ``J_h`` (6, nb + n) of the end-effector twist w.r.t. the mixed velocity.

    The twist is ``[W_v_E; W_omega_E]``: the linear velocity of the end-effector point and
    the angular velocity, both in the inertial frame. Columns follow the mixed generalized
    velocity ``nu = [base twist; qd]`` (``J_b`` = first nb columns, ``J_m`` = the rest, as
    in eq. (1)). ``state``: a State, or Pinocchio configurations (nq,) or (K, nq) (then
    (K, 6, nb + n)), see :func:`~reactionless.dynamics.pipeline.kinematic_pass`.
    """
    return kinematic_pass(model, state, data=data).J
