"""Floating-base equations of motion, eq. (1)-(2) of the paper.

All matrices and vectors are in the **mixed** base-velocity convention of
:mod:`reactionless.model.robot`: ``nu = [W_v_B, W_omega_B, qd]`` (spatial) or
``[vx, vy, omega_z, qd]`` (planar). Base generalized forces are the force and moment at
the base-frame origin, in the inertial frame. Pinocchio computes everything in its own
body-local free-flyer coordinates; this module converts at the boundary.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dposv

from reactionless.dynamics.kinematics import _LWA
from reactionless.math import as_vector
from reactionless.model.robot import SPATIAL, FloatingBaseModel, State


@dataclass(frozen=True)
class EquationsOfMotion:
    """Blocks of eq. (1): ``[[H_b, H_bm], [H_bm^T, H_m]] [xdd_b; qdd] + [c_b; c_m] = ...``.

    Attributes
    ----------
    H_b : ndarray (nb, nb)
        Base inertia (eq. 2), kg and kg m (mixed convention).
    H_bm : ndarray (nb, n)
        Coupling inertia; its rows are ``[J_T; H_wm]`` of eq. (2).
    H_m : ndarray (n, n)
        Manipulator inertia.
    c_b : ndarray (nb,)
        Base velocity-dependent terms, N and N m, inertial frame.
    c_m : ndarray (n,)
        Joint velocity-dependent terms, N m.
    """

    H_b: np.ndarray
    H_bm: np.ndarray
    H_m: np.ndarray
    c_b: np.ndarray
    c_m: np.ndarray

    @property
    def mass_matrix(self) -> np.ndarray:
        """The full generalized inertia matrix (nb + n, nb + n)."""
        return np.block([[self.H_b, self.H_bm], [self.H_bm.T, self.H_m]])

    @property
    def bias(self) -> np.ndarray:
        """The full bias vector ``[c_b; c_m]`` (nb + n,)."""
        return np.concatenate([self.c_b, self.c_m])


def _base_velocity_derivative_term(model: FloatingBaseModel, state: State) -> np.ndarray:
    """``Tdot @ v_pin`` (nv,): the part of the mixed acceleration due to the moving frame.

    For a spatial base, ``d/dt (R v_local) = R vdot_local + omega x v`` (inertial frame);
    the angular part and the joints have none. Zero for a planar base.
    """
    out = np.zeros(model.nb + model.n)
    if model.kind == SPATIAL:
        out[:3] = np.cross(state.base_angular_velocity, state.base_linear_velocity)
    return out


@lru_cache(maxsize=16)
def _lower(nv: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the strictly lower triangle of an (nv, nv) matrix."""
    return np.tril_indices(nv, -1)


def _mass_and_bias(model: FloatingBaseModel, qp, vp, data) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio's full (symmetric) mass matrix and bias vector, body-local base coordinates.

    CRBA fills the upper triangle; the lower one is copied from it.
    """
    M = pin.crba(model.pin_model, data, qp).copy()
    lower = _lower(M.shape[0])
    M[lower] = M.T[lower]
    return M, pin.nonLinearEffects(model.pin_model, data, qp, vp).copy()


def pinocchio_mass_and_bias(model: FloatingBaseModel, qp: np.ndarray, vp: np.ndarray, *,
                            data) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (1)'s full mass matrix (nv, nv) and bias (nv,) in Pinocchio's coordinates.

    ``qp`` (nq,) with a unit quaternion, ``vp`` (nv,) (body-local base twist for a spatial
    base); ``data`` from ``model.create_data()``. CRBA (symmetrised) and
    ``nonLinearEffects``. For a stack of K states, ``qp`` (K, nq) and ``vp`` (K, nv), the
    matrices (K, nv, nv) and biases (K, nv).
    """
    if qp.ndim == 1:
        return _mass_and_bias(model, qp, vp, data)
    pm, nv = model.pin_model, vp.shape[-1]
    M, c = np.empty((len(qp), nv, nv)), np.empty((len(qp), nv))
    for k, (qk, vk) in enumerate(zip(qp, vp, strict=True)):
        M[k] = pin.crba(pm, data, qk)
        c[k] = pin.nonLinearEffects(pm, data, qk, vk)
    lower = _lower(nv)
    M[:, lower[0], lower[1]] = M[:, lower[1], lower[0]]
    return M, c


def equations_of_motion(model: FloatingBaseModel, state: State, *, data=None) -> EquationsOfMotion:
    """The blocks of eq. (1) at ``state`` (mixed base-velocity convention).

    ``data``: an optional work space from ``model.create_data()``.
    """
    qp, vp = model.to_pinocchio(state)
    M_l, c_l = _mass_and_bias(model, qp, vp, data or model.create_data())
    T = model.velocity_map(qp)
    M = T @ M_l @ T.T
    c = T @ c_l - M @ _base_velocity_derivative_term(model, state)
    nb = model.nb
    return EquationsOfMotion(H_b=M[:nb, :nb], H_bm=M[:nb, nb:], H_m=M[nb:, nb:], c_b=c[:nb],
                             c_m=c[nb:])


def generalized_forces(model: FloatingBaseModel, state: State, tau, *, base_wrench=None,
                       ee_wrench=None, data=None) -> np.ndarray:
    """Right-hand side of eq. (1) in Pinocchio's coordinates: ``[F_b; tau] + J^T F_h``.

    Parameters
    ----------
    tau : array_like (n,)
        Joint torques, N m (forces, N, for prismatic joints).
    base_wrench : array_like (nb,), optional
        ``F_b``: force and moment at the base-frame origin, inertial frame; (6,) spatial
        ``[f; n]``, (3,) planar ``[fx, fy, nz]``.
    ee_wrench : array_like (6,), optional
        ``F_h``: force and moment applied at the end-effector point, inertial frame.

    Returns
    -------
    ndarray (nv,)
        Generalized forces for Pinocchio's ``aba`` (body-local base coordinates).
    """
    qp, _ = model.to_pinocchio(state)
    f = np.zeros(model.pin_model.nv)
    f[model.nb :] = as_vector(tau, model.n, "tau")
    if base_wrench is not None:
        f[: model.nb] = as_vector(base_wrench, model.nb, "base_wrench")
    T = model.velocity_map(qp)
    f = T.T @ f
    if ee_wrench is not None:
        data = data or model.create_data()
        J = pin.computeFrameJacobian(model.pin_model, data, qp, model.ee_frame_id, _LWA)
        f = f + J.T @ as_vector(ee_wrench, 6, "ee_wrench")
    return f


def forward_dynamics(model: FloatingBaseModel, state: State, tau, **external
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Solve eq. (1) for the accelerations (Pinocchio's ABA).

    Parameters
    ----------
    tau : array_like (n,)
        Joint torques, N m.
    **external
        ``base_wrench``, ``ee_wrench`` and ``data``, as in :func:`generalized_forces`.

    Returns
    -------
    base_acceleration : ndarray (nb,)
        Time derivative of the mixed base twist, m/s^2 and rad/s^2, inertial frame.
    qdd : ndarray (n,)
        Joint accelerations, rad/s^2.
    """
    data = external.pop("data", None) or model.create_data()
    qp, vp = model.to_pinocchio(state)
    f = generalized_forces(model, state, tau, data=data, **external)
    a_l = pin.aba(model.pin_model, data, qp, vp, f)
    a = model.velocity_map(qp) @ a_l + _base_velocity_derivative_term(model, state)
    return a[: model.nb].copy(), a[model.nb :].copy()


def free_base_solve(M: np.ndarray, c: np.ndarray, qdd: np.ndarray, nb: int, *,
                    base_map: tuple[np.ndarray, np.ndarray] | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The base rows of eq. (1) with no base wrench, solved for a given ``qdd``.

    ``xdd_b = -H_b^{-1} (H_bm qdd + c_b)``, then ``tau = H_bm^T xdd_b + H_m qdd + c_m``.
    Valid in any base coordinates in which ``M`` and ``c`` are written (mixed, or
    Pinocchio's body-local ones): the joint rows do not depend on them.

    Parameters
    ----------
    M : ndarray (nb + n, nb + n)
        Generalized inertia matrix, symmetric.
    c : ndarray (nb + n,)
        Velocity-dependent terms.
    qdd : ndarray (n,)
        Joint accelerations, rad/s^2.
    nb : int
        Number of base coordinates.
    base_map : (ndarray (nb, n), ndarray (nb,)), optional
        :func:`free_base_acceleration_map` of ``M``, ``c`` when the caller has it already.

    Returns
    -------
    base_acceleration : ndarray (nb,)
        In the coordinates of ``M`` and ``c``.
    tau : ndarray (n,)
        Joint torques that realise ``qdd``, N m.

    Every array may have a leading axis of K systems (``M`` (K, nv, nv), ``c`` (K, nv),
    ``qdd`` (K, n); the results (K, nb), (K, n)).
    """
    A, b = base_map if base_map is not None else free_base_acceleration_map(M, c, nb)
    if M.ndim == 2:
        a_b = A @ qdd + b
        return a_b, M[nb:, :nb] @ a_b + M[nb:, nb:] @ qdd + c[nb:]
    a_b = np.einsum("kij,kj->ki", A, qdd) + b
    tau = (np.einsum("kij,kj->ki", M[:, nb:, :nb], a_b)
           + np.einsum("kij,kj->ki", M[:, nb:, nb:], qdd) + c[:, nb:])
    return a_b, tau


def free_base_acceleration_map(M: np.ndarray, c: np.ndarray, nb: int
                               ) -> tuple[np.ndarray, np.ndarray]:
    """The base rows of eq. (1) with no base wrench as an affine map of ``qdd``.

    ``xdd_b = A qdd + b`` with ``A = -H_b^{-1} H_bm`` (nb, n) and ``b = -H_b^{-1} c_b``
    (nb,), in the base coordinates of ``M`` (nb + n, nb + n) and ``c`` (nb + n,) (see
    :func:`free_base_solve`, which evaluates it). Only the upper triangle of ``M`` is read
    (CRBA's output as it is). ``A`` and ``b`` are views of one (nb, n + 1) array. For K
    systems, ``M`` (K, nv, nv) symmetric and ``c`` (K, nv): ``A`` (K, nb, n), ``b`` (K, nb).
    """
    if M.ndim == 3:  # K systems: one stacked solve (their M symmetric)
        rhs = np.concatenate([M[:, :nb, nb:], c[:, :nb, None]], axis=2)
        X = -np.linalg.solve(M[:, :nb, :nb], rhs)
        return X[..., :-1], X[..., -1]
    rhs = np.empty((nb, M.shape[0] - nb + 1))
    np.negative(M[:nb, nb:], out=rhs[:, :-1])
    np.negative(c[:nb], out=rhs[:, -1])
    # H_b is symmetric positive definite; dposv reads its upper triangle (CRBA's) only
    _, X, info = dposv(M[:nb, :nb], rhs, overwrite_b=True)
    if info != 0:
        raise np.linalg.LinAlgError(f"the base inertia H_b is not positive definite ({info})")
    return X[:, :-1], X[:, -1]


def free_base_inverse_dynamics(model: FloatingBaseModel, state: State, qdd, *, data=None
                               ) -> tuple[np.ndarray, np.ndarray]:
    """Inverse dynamics with a free base: joint accelerations given, base wrench zero.

    :func:`free_base_solve` of eq. (1)'s blocks (:func:`equations_of_motion`), mixed
    convention. This is ReDySim's floating-base inverse dynamics.

    ``qdd`` (n,) are the prescribed joint accelerations, rad/s^2. Returns the mixed base
    acceleration (nb,), inertial frame, and the joint torques (n,) that realise ``qdd``, N m.
    """
    qdd = as_vector(qdd, model.n, "qdd")
    eom = equations_of_motion(model, state, data=data)
    return free_base_solve(eom.mass_matrix, eom.bias, qdd, model.nb)


def pinocchio_free_base_inverse_dynamics(model: FloatingBaseModel, qp: np.ndarray, vp: np.ndarray,
                                         qdd: np.ndarray, *, data) -> tuple[np.ndarray, np.ndarray]:
    """:func:`free_base_inverse_dynamics` in Pinocchio's coordinates.

    Parameters
    ----------
    qp : ndarray (nq,)
        Pinocchio configuration (unit quaternion for a spatial base).
    vp : ndarray (nv,)
        Pinocchio velocity (body-local base twist for a spatial base).
    qdd : ndarray (n,)
        Prescribed joint accelerations, rad/s^2.
    data : pinocchio.Data
        Work space from ``model.create_data()``.

    Returns
    -------
    base_acceleration, tau : ndarray (nb,), ndarray (n,)
        Pinocchio base acceleration (body-local for a spatial base); joint torques, N m.
    """
    return free_base_solve(*_mass_and_bias(model, qp, vp, data), qdd, model.nb)


def free_floating_joint_inertia(eom: EquationsOfMotion) -> np.ndarray:
    """``S = H_m - H_bm^T H_b^-1 H_bm`` (n, n), kg m^2: the joints' inertia, base free.

    The inertia the joint torques see when the base floats (the Schur complement of
    ``H_b`` in eq. 1): with no base wrench, ``tau = S qdd + ...``.
    """
    return eom.H_m - eom.H_bm.T @ np.linalg.solve(eom.H_b, eom.H_bm)
