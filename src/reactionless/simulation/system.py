"""Right-hand sides of the floating-base ODE, in Pinocchio's coordinates.

The ODE state is ``y = [q_pin (nq), v_pin (nv)]``: Pinocchio's configuration (base position,
base quaternion scalar last for a spatial model, joints) and velocity (body-local base
twist for a spatial model, ``[vx, vy, omega_z]`` for a planar one). Conversions to the
mixed convention of the public API happen only when samples are recorded.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from reactionless.dynamics.eom import pinocchio_free_base_inverse_dynamics
from reactionless.dynamics.kinematics import _LWA
from reactionless.math import as_vector, quat_to_matrix
from reactionless.math.rotations import normalise_quaternion, pose_rate
from reactionless.model.robot import SPATIAL, FloatingBaseModel, State
from reactionless.simulation.integrators import NonFiniteState

#: A joint-space controller: ``(t, q (n,), qd (n,)) -> tau (n,)``, SI units. A controller
#: that needs the whole state (the base too) has instead a method
#: ``torques_at_state(t, qp (nq,), vp (nv,)) -> tau (n,)`` taking Pinocchio's configuration
#: (unit quaternion) and velocity; :class:`ForwardSystem` calls that one when present. A
#: controller that knows the motion its torques give (computed torque) may also have
#: ``accelerations_at_state(t, qp, vp) -> vdot (nv,) or None``, Pinocchio's acceleration
#: that ABA of its torques would return (None where it cannot tell: ABA is then run).
Controller = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


def renormalised(y: np.ndarray) -> np.ndarray:
    """A copy of ODE vectors (nx,) or (..., nx) whose base quaternions (3:7) have unit norm.

    Also a Pinocchio configuration (nq,) or (..., nq) of a spatial model, whose quaternion
    is at the same place.
    """
    y = y.copy()
    normalise_quaternion(y[..., 3:7])
    return y


def configuration_rate(Q: np.ndarray, V: np.ndarray, *, spatial: bool,
                       out: np.ndarray | None = None) -> np.ndarray:
    """Pinocchio's configuration rate ``qdot`` from its velocity (eq. 1-2's kinematics).

    Parameters
    ----------
    Q : ndarray (nq,) or (L, nq)
        Pinocchio configurations; a spatial model's base quaternion (3:7) must be unit.
    V : ndarray (nv,) or (L, nv)
        Pinocchio velocities: a spatial base's twist in the body frame (m/s, rad/s), then
        the joint rates; a planar base's ``[vx, vy, omega_z]`` (PX, PY, RZ), then the joints.
    spatial : bool
        Whether the base is Pinocchio's free-flyer.
    out : ndarray (..., nq) or wider, optional
        Written in its first ``nq`` entries of the last axis (an ODE vector's ``qdot``
        part), then returned.

    Returns
    -------
    ndarray (nq,) or (L, nq)
        Free-flyer: base position rate ``R v`` (inertial frame, m/s), quaternion rate from
        the body-local angular velocity (1/s, :func:`~reactionless.math.rotations.
        pose_rate`), joint rates; planar: ``V``.
    """
    nq = Q.shape[-1]
    if out is None:
        out = np.empty(V.shape[:-1] + (nq,))
    if spatial and Q.ndim == 1:
        pose_rate(Q[3:7], V[:6], out)
        out[7:nq] = V[6:]
    elif not spatial:
        out[..., :nq] = V
    else:
        pose_rate(Q[..., 3:7], V[..., :6], out)
        out[..., 7:nq] = V[..., 6:]
    return out


class _System:
    """What both right-hand sides hold of the model, and their quaternion projection."""

    def __init__(self, model: FloatingBaseModel):
        self.model = model
        self.pm = model.pin_model
        self.data = model.create_data()
        self.nb, self.nqb = model.nb, model.nq_base
        self.spatial = model.kind == SPATIAL

    def project(self, y: np.ndarray) -> np.ndarray:
        """Renormalise the base quaternion of an ODE vector (spatial models)."""
        return renormalised(y) if self.spatial else y


class ForwardSystem(_System):
    """Closed-loop dynamics ``y' = f(t, y)`` for a controller and constant external wrenches.

    Parameters
    ----------
    model : FloatingBaseModel
    controller : callable
        ``(t, q, qd) -> tau``, or an object with ``torques_at_state(t, qp, vp)``, see
        :data:`Controller`.
    base_wrench : array_like (nb,), optional
        Constant force and moment on the base origin, inertial frame.
    ee_wrench : array_like (6,), optional
        Constant force and moment at the end-effector point, inertial frame.
    """

    def __init__(self, model: FloatingBaseModel, controller: Controller, *, base_wrench=None,
                 ee_wrench=None):
        super().__init__(model)
        self.controller = controller
        self.full_state = getattr(controller, "torques_at_state", None)
        self.motion = getattr(controller, "accelerations_at_state", None)
        self.nq, self.nv = self.pm.nq, self.pm.nv
        self.base_wrench = None if base_wrench is None else as_vector(base_wrench, model.nb,
                                                                      "base_wrench")
        self.ee_wrench = None if ee_wrench is None else as_vector(ee_wrench, 6, "ee_wrench")
        self._f = np.zeros(self.nv)
        self.ext_free = self.base_wrench is None and self.ee_wrench is None

    def initial_vector(self, state: State) -> np.ndarray:
        """The ODE vector (nq + nv,) of a :class:`State`."""
        qp, vp = self.model.to_pinocchio(state)
        return np.concatenate([qp, vp])

    def torques(self, t: float, y: np.ndarray) -> np.ndarray:
        """The controller's joint torques (n,) at ``(t, y)``."""
        nq, nqb, nb = self.nq, self.nqb, self.nb
        if self.full_state is not None:
            qp = renormalised(y[:nq]) if self.spatial else y[:nq]
            return np.asarray(self.full_state(t, qp, y[nq:]), dtype=float)
        return np.asarray(self.controller(t, y[nqb:nq], y[nq + nb :]), dtype=float)

    def external_forces(self, qp: np.ndarray) -> np.ndarray | None:
        """Generalized forces (nv,) of the external wrenches in Pinocchio coordinates."""
        if self.ext_free:
            return None
        f = np.zeros(self.nv)
        if self.base_wrench is not None:
            if self.spatial:
                R = quat_to_matrix(qp[3:7])
                f[:3] = R.T @ self.base_wrench[:3]
                f[3:6] = R.T @ self.base_wrench[3:]
            else:
                f[:3] = self.base_wrench
        if self.ee_wrench is not None:
            J = pin.computeFrameJacobian(self.pm, self.data, qp, self.model.ee_frame_id, _LWA)
            f += J.T @ self.ee_wrench
        return f

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        """``ydot`` (nq + nv,) at time ``t`` (s): eq. (1) solved by Pinocchio's ABA.

        The controller's torques and the external wrenches' generalized forces into
        ``aba`` at the configuration with a unit quaternion; the configuration rate from
        :func:`configuration_rate`. Without external wrenches, a controller's own
        ``accelerations_at_state`` (:data:`Controller`) replaces ``aba`` where it answers.

        Raises
        ------
        NonFiniteState
            If the derivative has a non-finite entry.
        """
        nq, nb = self.nq, self.nb
        vp = y[nq:]
        f = self._f
        if self.spatial:
            qp = y[:nq].copy()
            normalise_quaternion(qp[3:7])
        else:
            qp = y[:nq]
        out = np.empty(nq + self.nv)
        a = self.motion(t, qp, vp) if self.motion is not None and self.ext_free else None
        if a is not None:
            out[nq:] = a
        else:
            if self.full_state is None:
                f[nb:] = self.controller(t, y[self.nqb : nq], y[nq + nb :])
            else:
                f[nb:] = self.full_state(t, qp, vp)
            if not self.ext_free:
                f = f + self.external_forces(qp)
            out[nq:] = pin.aba(self.pm, self.data, qp, vp, f)
        configuration_rate(qp, vp, spatial=self.spatial, out=out)
        if not math.isfinite(out.sum()) and not np.all(np.isfinite(out)):
            raise NonFiniteState(f"non-finite state derivative at t = {t:.6g} s")
        return out


class PrescribedSystem(_System):
    """Free-floating base driven by a prescribed joint motion (ReDySim's inverse dynamics).

    The ODE state is the base only, ``[q_pin_base (nqb), v_pin_base (nb)]``; the joints
    follow ``profile(t) -> (q, qd, qdd)`` exactly. The base acceleration follows from the
    base rows of eq. (1) with no base wrench.
    """

    def __init__(self, model: FloatingBaseModel, profile):
        super().__init__(model)
        self.profile = profile

    def full(self, t: float, y: np.ndarray):
        """Pinocchio ``(q, v, a_joints)`` at ``(t, y)`` (unit quaternion)."""
        q, qd, qdd = self.profile(t)
        qp = np.concatenate([y[: self.nqb], q])
        vp = np.concatenate([y[self.nqb :], qd])
        if self.spatial:
            qp = renormalised(qp)
        return qp, vp, qdd

    def base_acceleration_and_torques(self, t: float, y: np.ndarray):
        """Pinocchio base acceleration (nb,) and joint torques (n,) at ``(t, y)``.

        The base rows of eq. (1) with no base wrench
        (:func:`~reactionless.dynamics.eom.pinocchio_free_base_inverse_dynamics`).
        """
        qp, vp, qdd = self.full(t, y)
        return pinocchio_free_base_inverse_dynamics(self.model, qp, vp, qdd, data=self.data)

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        """``ydot`` of the base state: its configuration rate and the base acceleration."""
        qp, vp, qdd = self.full(t, y)
        a_b, _ = pinocchio_free_base_inverse_dynamics(self.model, qp, vp, qdd, data=self.data)
        nqb = self.nqb
        out = np.empty(nqb + self.nb)
        out[nqb:] = a_b
        configuration_rate(qp[:nqb], vp[: self.nb], spatial=self.spatial, out=out)
        if not np.all(np.isfinite(out)):
            raise NonFiniteState(f"non-finite base derivative at t = {t:.6g} s")
        return out
