"""The reactionless constraint and the Generalized Jacobian: eq. (3)-(8), (12)-(13), (15)-(18).

Besides ``S`` of eq. (18) (kg m^2 for the planar robot, so its scale is the arm's), the
scale-free :func:`normalised_singularity_index` (in [0, 1]) measures the same thing on any
arm.

Every function here assumes what the paper assumes: the system starts at rest, so the
total linear and angular momentum are zero, and the base velocity is the one momentum
conservation imposes on the joint rates. Base velocities are mixed (inertial frame).

Each equation has one function, and each function takes one configuration or a leading
batch axis of K of them (K configurations in, results with a leading (K, ...) axis out).
The functions of a configuration (``model, at``) accept ``at`` as a
:class:`~reactionless.model.State`, Pinocchio configurations (nq,) or (K, nq), or a
:class:`~reactionless.dynamics.pipeline.KinematicPass` already evaluated there (so a caller
that needs several quantities pays for one Pinocchio pass). The others take matrices.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np
from scipy.linalg.lapack import dgesv as _gesv

from reactionless.dynamics.kinematics import dependent_rows, independent_rows
from reactionless.dynamics.pipeline import (
    KinematicPass,
    centroidal_joint_map,
    kinematic_pass,
    momentum_joint_derivative,
)
from reactionless.model.robot import PLANAR, FloatingBaseModel

#: :func:`task_rows` of a planar model: vx, vy, omega_z.
_PLANAR_TASK_ROWS = np.array([0, 1, 5])


def _rows(M: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Rows ``rows`` of a matrix (r, c) or of a stack of them (K, r, c)."""
    return M[rows] if M.ndim == 2 else M[:, rows]


def _pass(model: FloatingBaseModel, at, data, *, jacobian: bool) -> KinematicPass:
    if isinstance(at, KinematicPass):
        if jacobian and at.J is None:
            raise ValueError("this quantity needs a KinematicPass with the Jacobian")
        return at
    return kinematic_pass(model, at, data=data, jacobian=jacobian)


def coupling_inertia(model: FloatingBaseModel, at, *, data=None) -> np.ndarray:
    """``H~bm`` (m, n) or (K, m, n) of eq. (3): the reactionless constraint ``H~bm qd = 0``.

    The coupling inertia of the angular momentum about the system CoM with respect to the
    joint rates, at zero linear momentum: ``H~bm = H_wm - [r_0g]x J_T`` with the blocks of
    eq. (2). Equal to the joint columns of the angular rows of the centroidal map. ``m`` is 1
    for a planar model (z row) and 3 for a spatial one; the rows are in the inertial frame,
    kg m^2. ``at``: a State, configurations or a KinematicPass (module docstring).
    """
    rows = slice(5, 6) if model.kind == PLANAR else slice(3, 6)  # model.angular_rows
    if isinstance(at, KinematicPass):
        return at.Ag[..., rows, model.nb :]
    return centroidal_joint_map(model, at, data=data)[..., rows, :]


def coupling_derivative(model: FloatingBaseModel, at, qd: np.ndarray, *, data=None
                        ) -> np.ndarray:
    """``d(H~bm(q) qd) / dq`` (m, n) or (K, m, n): eq. (3)'s residual's change with the joints.

    For joint rates (or steps) ``qd`` (n,) or (K, n) held, the derivative of the angular
    momentum ``H~bm(q) qd`` (eq. 3, rows as :func:`coupling_inertia`'s: kg m^2 per rad)
    with respect to the joint angles, at ``at`` (a State or configurations; not a
    KinematicPass: it is a pass of its own, :func:`momentum_joint_derivative`).
    """
    rows = slice(5, 6) if model.kind == PLANAR else slice(3, 6)  # model.angular_rows
    return momentum_joint_derivative(model, at, qd, data=data)[..., rows, :]


def momentum_base_map(model: FloatingBaseModel, at, *, data=None) -> np.ndarray:
    """Map ``B`` (nb, n) or (K, nb, n): base twist ``= B @ qd`` when the total momentum is 0.

    From ``A_Gb nu_b + A_Gm qd = 0`` (the rows the model can move). Mixed base twist,
    inertial frame. ``at``: a State, configurations or a KinematicPass.

    Raises
    ------
    numpy.linalg.LinAlgError
        If a base block ``A_Gb`` is singular.
    """
    Ag = _pass(model, at, data, jacobian=False).Ag
    nb = model.nb
    if model.kind == PLANAR:
        Ag = _rows(Ag, _PLANAR_TASK_ROWS)
    if Ag.ndim == 2:  # LAPACK's gesv directly: the reference integration's hot path
        _, _, B, info = _gesv(Ag[:, :nb], Ag[:, nb:])
        if info != 0:
            raise np.linalg.LinAlgError("Singular matrix")
        return -B
    return -np.linalg.solve(Ag[..., :nb], Ag[..., nb:])


def generalized_jacobian(model: FloatingBaseModel, at, *, data=None, B=None) -> np.ndarray:
    """Generalized Jacobian ``J_g`` (k, n) or (K, k, n) of eq. (4): ``x_h_dot = J_g qd``.

    ``x_h_dot`` is the end-effector twist ``[W_v_E; W_omega_E]`` in the inertial frame,
    (6,) for a spatial model and ``[vx, vy, omega_z]`` (3,) for a planar one, with the base
    moving as zero total momentum requires: ``J_g = J_m + J_b B``. ``B`` is
    :func:`momentum_base_map` at ``at`` (evaluated here if not given).
    """
    p = _pass(model, at, data, jacobian=True)
    if B is None:
        B = momentum_base_map(model, p)
    J = p.J if model.kind != PLANAR else _rows(p.J, _PLANAR_TASK_ROWS)
    nb = model.nb
    return J[..., nb:] + J[..., :nb] @ B


def coupling_to_task(Hbm: np.ndarray, Jg: np.ndarray) -> np.ndarray:
    """``H~bh = H~bm J_g^{-1}`` (m, k) or (K, m, k) of eq. (5) from ``H~bm`` and ``J_g``.

    ``H~bh x_h_dot = 0`` is the task-level constraint. A pseudo-inverse is used when
    ``J_g`` is not square (redundant arm), as the paper allows. Where a square ``J_g`` is
    exactly singular, ``H~bh`` is all NaN (for a stack: in that configuration only).

    Parameters
    ----------
    Hbm : ndarray (m, n) or (K, m, n)
        ``H~bm`` of eq. (3), kg m^2.
    Jg : ndarray (k, n) or (K, k, n)
        ``J_g`` of eq. (4).
    """
    if Jg.shape[-2] != Jg.shape[-1]:
        return Hbm @ np.linalg.pinv(Jg)
    try:
        return np.linalg.solve(np.swapaxes(Jg, -1, -2), np.swapaxes(Hbm, -1, -2)).swapaxes(-1, -2)
    except np.linalg.LinAlgError:
        if Jg.ndim == 2:
            return np.full(Hbm.shape, np.nan)
    return np.stack([coupling_to_task(H, J) for H, J in zip(Hbm, Jg, strict=True)])


def task_coupling(model: FloatingBaseModel, at, *, data=None) -> np.ndarray:
    """``H~bh`` (m, k) or (K, m, k) of eq. (5) at ``at`` (see :func:`coupling_to_task`).

    ``at``: a State, configurations or a KinematicPass. NaN where ``J_g`` is singular.
    """
    p = _pass(model, at, data, jacobian=True)
    return coupling_to_task(coupling_inertia(model, p), generalized_jacobian(model, p))


def reaction_null_space(model: FloatingBaseModel, at, *, data=None) -> np.ndarray:
    """Orthonormal basis (n, n - m) or (K, n, n - m) of the reaction null space, eq. (8).

    ``H~bm @ basis == 0``; its columns are the vector fields ``g_j`` of eq. (8) (one
    orthonormal choice: the last ``n - m`` right singular vectors of ``H~bm``). ``at``: a
    State, configurations or a KinematicPass.
    """
    Hbm = coupling_inertia(model, at, data=data)
    Vt = np.linalg.svd(Hbm, full_matrices=True)[2]
    return np.swapaxes(Vt[..., Hbm.shape[-2] :, :], -1, -2)


#: Below this ratio of ``J_g P``'s smallest to largest singular value at the start, a
#: capture's ``stalled`` message and ``reactionless inspect`` name it. At the benchmark
#: arms' documented starts: 0.17-0.36 on the paper robot, ``satellite-7dof`` and the
#: Panda, 0.015 on the UR5, 0.0019 on the Z1, 2e-4 on the UR10, round-off on a 5-joint arm
#: (``J_g P`` of rank 2)
UNEVEN_REACH = 1e-2
#: Below this ratio ``J_g P`` is rank-deficient: no reactionless motion in that direction
NO_REACH = 1e-9


def reactionless_reach(model: FloatingBaseModel, at, *, data=None) -> np.ndarray:
    """Singular values (rows,) of ``J_g P``, largest first: m/rad (rad/rad).

    ``J_g`` (eq. 4) restricted to the end-effector's position rows (2 planar, 3 spatial),
    ``P`` eq. (13)'s projector onto the reaction null space: how far the end-effector
    moves per radian of reactionless joint motion, direction by direction, at zero
    momentum. A smallest value far below the largest (a light wrist taking up the null
    space, a fold of the arm) means reactionless motions barely move the end-effector in
    one direction: targets off it need loops. ``at``: a State or a KinematicPass.
    """
    p = _pass(model, at, data, jacobian=True)
    JP = (generalized_jacobian(model, p)[independent_rows(model)]
          @ null_space_projector(coupling_inertia(model, p)))
    return np.linalg.svd(JP, compute_uv=False)


def null_space_projector(Hbm: np.ndarray) -> np.ndarray:
    """``E - H^+ H`` (k, k) or (K, k, k): the projector onto the null space of ``Hbm``, eq. (13).

    ``Hbm`` (m, k) or (K, m, k); ``(E - H^+ H) zeta_dot`` is eq. (13)'s joint rate.
    """
    H = np.asarray(Hbm, dtype=float)
    Ht = np.swapaxes(H, -1, -2)
    try:  # full row rank (every configuration off the coupling's own singularities):
        # H^+ = H^T (H H^T)^-1, one small solve instead of an SVD
        X = np.linalg.solve(H @ Ht, H)
    except np.linalg.LinAlgError:
        return np.eye(H.shape[-1]) - np.linalg.pinv(H) @ H
    if not np.all(np.isfinite(X)):
        return np.eye(H.shape[-1]) - np.linalg.pinv(H) @ H
    return np.eye(H.shape[-1]) - Ht @ X


@cache
def _minor_columns(m1: int) -> tuple[np.ndarray, np.ndarray]:
    cols = np.array([[j for j in range(m1) if j != i] for i in range(m1)], dtype=int)
    return cols.reshape(m1, m1 - 1), np.array([(-1.0) ** i for i in range(m1)])


def null_direction(Ha: np.ndarray) -> np.ndarray:
    """Generalized cross product of the rows of ``Ha``: ``Ha @ c == 0``, eq. (12)-(13).

    Entry ``i`` is ``(-1)^i det(Ha without column i)``: a vector of the one-dimensional
    null space of ``Ha`` that is a smooth function of ``Ha`` (it vanishes where ``Ha``
    loses rank), the direction of a primitive.

    Parameters
    ----------
    Ha : ndarray (m, m + 1) or (K, m, m + 1)
        ``H~bm^a``: the actuated columns of ``H~bm``, kg m^2.

    Returns
    -------
    ndarray (m + 1,) or (K, m + 1)
        All minors in one stacked determinant, (kg m^2)^m.
    """
    cols, signs = _minor_columns(Ha.shape[-1])
    return signs * np.linalg.det(np.swapaxes(Ha[..., cols], -3, -2))


def primitive_joint_rates(Hbm: np.ndarray, joints, sign, speed: float, *,
                          degenerate: float = 1e-9) -> np.ndarray:
    """Joint rates (n,) or (K, n), rad/s, of a primitive: eq. (13) on the actuated joints.

    The actuated joints move with ``speed`` (the norm of ``zeta_dot``, rad/s) along
    ``sign`` times the unit :func:`null_direction` of ``H~bm^a``; the locked joints have
    zero rate. Where the null direction degenerates (norm at most ``degenerate``,
    ``H~bm^a`` loses rank) the primitive is unavailable and the rates are zero.

    Parameters
    ----------
    Hbm : ndarray (m, n) or (K, m, n)
        ``H~bm`` of eq. (3), kg m^2.
    joints : sequence of int (m + 1,) or ndarray of int (K, m + 1)
        Actuated joints (0-based), per configuration for a stack.
    sign : float or ndarray (K,)
        +1 or -1, per configuration for a stack.
    speed : float
        ``|zeta_dot|``, rad/s.
    """
    if Hbm.ndim == 2:
        idx = list(joints)
        c = null_direction(Hbm[:, idx])
        norm = float(np.linalg.norm(c))
        qd = np.zeros(Hbm.shape[1])
        if norm > degenerate:
            qd[idx] = sign * speed * c / norm
        return qd
    K, _, n = Hbm.shape
    rows = np.arange(K)[:, None]
    c = null_direction(np.swapaxes(Hbm[rows, :, joints], 1, 2))
    norm = np.sqrt(np.einsum("ij,ij->i", c, c))
    scale = np.divide(np.asarray(sign, dtype=float) * speed, norm, out=np.zeros(K),
                      where=norm > degenerate)
    qd = np.zeros((K, n))
    qd[rows, joints] = c * scale[:, None]
    return qd


def singularity_index(Hbh_d: np.ndarray):
    """Singularity index ``S = sqrt(det(H~bh^d H~bh^d^T))`` of eq. (18).

    ``Hbh_d`` (m, d) or (K, m, d) is the dependent-velocity block of ``H~bh`` (eq. 5, 15);
    for the planar robot it is the (1, 1) block of omega, so ``S = |H~bh^d|``. Of the
    dependent block ``H~bm^d`` of eq. (6)-(7) it is the joint-space analogue, ``|det H~bm^d|``
    for a square block. Returns a float, or (K,); 0 where ``Hbh_d`` is not finite (``J_g``
    singular, see :func:`coupling_to_task`).
    """
    if Hbh_d.ndim == 2:
        if not math.isfinite(Hbh_d.sum()):
            return 0.0
        d = np.linalg.det(Hbh_d @ Hbh_d.T)
        return float(np.sqrt(d)) if d > 0.0 else 0.0
    finite = np.isfinite(Hbh_d).all(axis=(-2, -1))
    Hd = np.where(finite[:, None, None], Hbh_d, 0.0)
    S = np.sqrt(np.maximum(np.linalg.det(Hd @ np.swapaxes(Hd, -1, -2)), 0.0))
    S[~(finite & np.isfinite(S))] = 0.0
    return S


def task_singularity_index(model: FloatingBaseModel, Hbm: np.ndarray, Jg: np.ndarray):
    """``S`` of eq. (18) from ``H~bm`` (m, n) / (K, m, n) and ``J_g`` (k, n) / (K, k, n).

    :func:`singularity_index` of the dependent (angular) columns of
    :func:`coupling_to_task`: a float, or (K,); 0 where ``J_g`` is singular.
    """
    return singularity_index(coupling_to_task(Hbm, Jg)[..., dependent_rows(model)])


def normalised_singularity_index(Hbh: np.ndarray, dependent: np.ndarray, length: float):
    """Scale-free singularity measure of ``H~bh`` (eq. 5), in [0, 1]: a float, or (K,).

    ``M = [H~bh^d, L H~bh^i]`` (m, k): the independent (linear-velocity) columns of
    ``H~bh`` (kg m) weighted by the arm's characteristic length ``L`` (m,
    :attr:`~reactionless.model.FloatingBaseModel.characteristic_length`), so that every
    entry is in kg m^2. The measure is

        ``( sqrt(det(H~bh^d H~bh^d^T)) / prod_i ||row_i(M)|| ) ^ (1 / m)``,

    ``S`` of eq. (18) (:func:`singularity_index`) over the product of ``M``'s row norms,
    at most 1 by Hadamard's inequality, and its m-th root so that it is a factor per
    reactionless constraint (one for a planar arm, three for a spatial one: without the
    root a spatial arm's value would be about the cube of a planar one's). Scaling every
    mass and inertia by ``a`` and every length by ``b`` scales ``M`` by ``a b^2`` as a
    whole, so the measure does not change; it is 0 exactly where ``S`` is 0 (and where
    ``J_g`` is singular). For one constraint it is ``1 / sqrt(1 + (L w / v)^2)`` with
    ``w / v`` the largest end-effector angular rate (16) a unit linear speed demands.

    Parameters
    ----------
    Hbh : ndarray (m, k) or (K, m, k)
        ``H~bh`` of :func:`coupling_to_task` (NaN where ``J_g`` is singular).
    dependent : ndarray of int (m,)
        Its dependent (angular-velocity) columns; the others are independent.
    length : float
        ``L``, m (> 0).
    """
    dependent = np.asarray(dependent)
    m = Hbh.shape[-2]
    S = singularity_index(Hbh[..., dependent])
    weights = np.full(Hbh.shape[-1], float(length))
    weights[dependent] = 1.0
    rows = np.sqrt(np.einsum("...ij,...ij->...i", Hbh, Hbh * weights**2))
    scale = np.prod(rows, axis=-1)
    if Hbh.ndim == 2:
        ok = S > 0.0 and math.isfinite(scale)
        return float(min(S / scale, 1.0) ** (1.0 / m)) if ok else 0.0
    ratio = np.zeros(len(S))
    np.divide(S, scale, out=ratio, where=(S > 0.0) & np.isfinite(scale))
    return np.minimum(ratio, 1.0) ** (1.0 / m)


def task_normalised_singularity_index(model: FloatingBaseModel, Hbm: np.ndarray,
                                      Jg: np.ndarray):
    """:func:`normalised_singularity_index` from ``H~bm`` (m, n) / (K, m, n) and ``J_g``.

    ``L`` is the model's :attr:`~reactionless.model.FloatingBaseModel.characteristic_length`.
    A float in [0, 1], or (K,); 0 where ``S`` of eq. (18) is 0.
    """
    return normalised_singularity_index(coupling_to_task(Hbm, Jg), dependent_rows(model),
                                        model.characteristic_length)


@dataclass(frozen=True)
class Partition:
    """Index sets of a coordinate partitioning, eq. (6) / (15)."""

    dependent: np.ndarray
    independent: np.ndarray


def partitioned_rates(H: np.ndarray, part: Partition, independent_rates) -> np.ndarray:
    """Solve ``H x = 0`` for the dependent entries, eq. (7) / (16).

    ``x_d = -H_d^{-1} H_i x_i``. ``H`` (m, k) or (K, m, k), ``independent_rates`` (k_i,) or
    (K, k_i). Returns the full vector ``x`` (k,) or (K, k).

    Raises
    ------
    numpy.linalg.LinAlgError
        If ``H_d`` is singular.
    """
    xi = np.asarray(independent_rates, dtype=float)
    x = np.zeros(H.shape[:-2] + (H.shape[-1],))
    x[..., part.independent] = xi
    b = H[..., part.independent] @ xi[..., None]
    x[..., part.dependent] = -np.linalg.solve(H[..., part.dependent], b)[..., 0]
    return x
