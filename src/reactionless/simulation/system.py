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

from reactionless.dynamics.kinematics import _LWA
from reactionless.math import as_vector, quat_to_matrix
from reactionless.model.robot import SPATIAL, FloatingBaseModel, State
from reactionless.simulation.integrators import NonFiniteState

#: A joint-space controller: ``(t, q (n,), qd (n,)) -> tau (n,)``, SI units.
Controller = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


def quaternion_rate(quat: np.ndarray, omega_local: np.ndarray) -> np.ndarray:
    """Derivative (4,) of a scalar-last quaternion for a body-local angular velocity (3,)."""
    x, y, z, w = quat
    ox, oy, oz = omega_local
    return 0.5 * np.array(
        [
            w * ox + y * oz - z * oy,
            w * oy + z * ox - x * oz,
            w * oz + x * oy - y * ox,
            -x * ox - y * oy - z * oz,
        ]
    )


def renormalised(y: np.ndarray) -> np.ndarray:
    """A copy of ODE vectors (nx,) or (..., nx) whose base quaternions (3:7) have unit norm."""
    y = y.copy()
    if y.ndim == 1:
        y[3:7] /= np.linalg.norm(y[3:7])
    else:
        y[..., 3:7] /= np.linalg.norm(y[..., 3:7], axis=-1)[..., None]
    return y


class ForwardSystem:
    """Closed-loop dynamics ``y' = f(t, y)`` for a controller and constant external wrenches.

    Parameters
    ----------
    model : FloatingBaseModel
    controller : callable
        ``(t, q, qd) -> tau``, see :data:`Controller`.
    base_wrench : array_like (nb,), optional
        Constant force and moment on the base origin, inertial frame.
    ee_wrench : array_like (6,), optional
        Constant force and moment at the end-effector point, inertial frame.
    """

    def __init__(self, model: FloatingBaseModel, controller: Controller, *, base_wrench=None,
                 ee_wrench=None):
        self.model = model
        self.pm = model.pin_model
        self.data = model.create_data()
        self.controller = controller
        self.nq, self.nv = self.pm.nq, self.pm.nv
        self.nb, self.nqb = model.nb, model.nq_base
        self.spatial = model.kind == SPATIAL
        self.base_wrench = (
            None if base_wrench is None else as_vector(base_wrench, model.nb, "base_wrench")
        )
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
        return np.asarray(self.controller(t, y[nqb:nq], y[nq + nb :]), dtype=float)

    def external_forces(self, qp: np.ndarray) -> np.ndarray | None:
        """Generalized forces (nv,) of the external wrenches in Pinocchio coordinates."""
        if self.base_wrench is None and self.ee_wrench is None:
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
        """``ydot`` (nq + nv,) at time ``t`` (s).

        The lean path of :meth:`call_plain`: no per-call allocation but the output, the
        base rotation from the quaternion's scalars, one finiteness test on a sum. Equal to
        round-off.
        """
        nq, nb = self.nq, self.nb
        vp = y[nq:]
        f = self._f
        f[nb:] = self.controller(t, y[self.nqb : nq], y[nq + nb :])
        if self.ext_free and not self.spatial:
            a = pin.aba(self.pm, self.data, y[:nq], vp, f)
            out = np.concatenate((vp, a))
        else:
            qp = y[:nq]
            if self.spatial:
                qp = qp.copy()
                x, qy, z, w = qp[3:7].tolist()
                inv = 1.0 / math.sqrt(x * x + qy * qy + z * z + w * w)
                x, qy, z, w = x * inv, qy * inv, z * inv, w * inv
                qp[3:7] = (x, qy, z, w)
            if not self.ext_free:
                ext = self.external_forces(qp)
                f = f + ext
            a = pin.aba(self.pm, self.data, qp, vp, f)
            out = np.empty(nq + self.nv)
            out[nq:] = a
            if self.spatial:
                vx, vy, vz, ox, oy, oz = vp[:6].tolist()
                # Rotate the body-local linear velocity: v + 2 w (u x v) + 2 u x (u x v).
                cx, cy, cz = qy * vz - z * vy, z * vx - x * vz, x * vy - qy * vx
                out[0] = vx + 2.0 * (w * cx + qy * cz - z * cy)
                out[1] = vy + 2.0 * (w * cy + z * cx - x * cz)
                out[2] = vz + 2.0 * (w * cz + x * cy - qy * cx)
                out[3] = 0.5 * (w * ox + qy * oz - z * oy)
                out[4] = 0.5 * (w * oy + z * ox - x * oz)
                out[5] = 0.5 * (w * oz + x * oy - qy * ox)
                out[6] = -0.5 * (x * ox + qy * oy + z * oz)
                out[7:nq] = vp[6:]
            else:
                out[:nq] = vp
        if not math.isfinite(out.sum()) and not np.all(np.isfinite(out)):
            raise NonFiniteState(f"non-finite state derivative at t = {t:.6g} s")
        return out

    def call_plain(self, t: float, y: np.ndarray) -> np.ndarray:
        """``ydot`` (nq + nv,) at time ``t`` (s): the plain reference path of ``__call__``."""
        nq = self.nq
        qp, vp = y[:nq], y[nq:]
        if self.spatial:
            qp = qp.copy()
            qp[3:7] /= np.sqrt(qp[3] ** 2 + qp[4] ** 2 + qp[5] ** 2 + qp[6] ** 2)
        f = np.zeros(self.nv)
        f[self.nb :] = self.torques(t, y)
        ext = self.external_forces(qp)
        if ext is not None:
            f = f + ext
        a = pin.aba(self.pm, self.data, qp, vp, f)
        out = np.empty(nq + self.nv)
        out[nq:] = a
        if self.spatial:
            # The base attitude from the (normalised, scalar-last) quaternion itself:
            # Pinocchio's ``aba`` (LOCAL convention) does not update ``data.oMi``.
            R = pin.Quaternion(qp[3:7]).matrix()
            out[:3] = R @ vp[:3]
            out[3:7] = quaternion_rate(qp[3:7], vp[3:6])
            out[7:nq] = vp[6:]
        else:
            out[:nq] = vp
        if not np.all(np.isfinite(out)):
            raise NonFiniteState(f"non-finite state derivative at t = {t:.6g} s")
        return out

    def project(self, y: np.ndarray) -> np.ndarray:
        """Renormalise the base quaternion of an ODE vector (spatial models)."""
        return renormalised(y) if self.spatial else y


class PrescribedSystem:
    """Free-floating base driven by a prescribed joint motion (ReDySim's inverse dynamics).

    The ODE state is the base only, ``[q_pin_base (nqb), v_pin_base (nb)]``; the joints
    follow ``profile(t) -> (q, qd, qdd)`` exactly. The base acceleration follows from the
    base rows of eq. (1) with no base wrench.
    """

    def __init__(self, model: FloatingBaseModel, profile):
        self.model = model
        self.pm = model.pin_model
        self.data = model.create_data()
        self.profile = profile
        self.nb, self.nqb = model.nb, model.nq_base
        self.spatial = model.kind == SPATIAL

    def full(self, t: float, y: np.ndarray):
        """Pinocchio ``(q, v, a_joints)`` at ``(t, y)``."""
        q, qd, qdd = self.profile(t)
        qp = np.concatenate([y[: self.nqb], q])
        vp = np.concatenate([y[self.nqb :], qd])
        if self.spatial:
            qp[3:7] /= np.linalg.norm(qp[3:7])
        return qp, vp, qdd

    def base_acceleration_and_torques(self, t: float, y: np.ndarray):
        """Pinocchio base acceleration (nb,) and joint torques (n,) at ``(t, y)``."""
        nb = self.nb
        qp, vp, qdd = self.full(t, y)
        M = pin.crba(self.pm, self.data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        c = pin.nonLinearEffects(self.pm, self.data, qp, vp)
        a_b = -np.linalg.solve(M[:nb, :nb], M[:nb, nb:] @ qdd + c[:nb])
        tau = M[nb:, :nb] @ a_b + M[nb:, nb:] @ qdd + c[nb:]
        return a_b, tau

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        """``ydot`` of the base state."""
        a_b, _ = self.base_acceleration_and_torques(t, y)
        vb = y[self.nqb :]
        out = np.empty_like(y)
        out[self.nqb :] = a_b
        if self.spatial:
            quat = y[3:7] / np.linalg.norm(y[3:7])
            out[:3] = quat_to_matrix(quat) @ vb[:3]
            out[3:7] = quaternion_rate(quat, vb[3:6])
        else:
            out[: self.nqb] = vb
        if not np.all(np.isfinite(out)):
            raise NonFiniteState(f"non-finite base derivative at t = {t:.6g} s")
        return out

    def project(self, y: np.ndarray) -> np.ndarray:
        """Renormalise the base quaternion of an ODE vector (spatial models)."""
        return renormalised(y) if self.spatial else y
