"""The reactionless constraint and the Generalized Jacobian: eq. (3)-(5), (8), (13), (18).

Every function here assumes what the paper assumes: the system starts at rest, so the
total linear and angular momentum are zero, and the base velocity is the one momentum
conservation imposes on the joint rates. Base velocities are mixed (inertial frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from reactionless.dynamics.kinematics import end_effector_jacobian, task_rows
from reactionless.dynamics.momentum import centroidal_map
from reactionless.model.robot import FloatingBaseModel, State


def coupling_inertia(model: FloatingBaseModel, state: State, *, data=None) -> np.ndarray:
    """``H~bm`` (m, n) of eq. (3): the reactionless constraint ``H~bm qd = 0``.

    The coupling inertia of the angular momentum about the system CoM with respect to the
    joint rates, at zero linear momentum: ``H~bm = H_wm - [r_0g]x J_T`` with the blocks of
    eq. (2). Equal to the joint columns of the angular rows of the centroidal map. ``m`` is 1
    for a planar model (z row) and 3 for a spatial one; the rows are in the inertial frame,
    kg m^2.
    """
    Ag = centroidal_map(model, state, data=data)
    return Ag[model.angular_rows, model.nb :]


def momentum_base_map(model: FloatingBaseModel, state: State, *, data=None) -> np.ndarray:
    """Map ``B`` (nb, n): base twist ``= B @ qd`` when the total momentum is zero.

    From ``A_Gb nu_b + A_Gm qd = 0`` (rows the model can move). Mixed base twist, inertial
    frame.
    """
    Ag = centroidal_map(model, state, data=data)[task_rows(model)]
    return -np.linalg.solve(Ag[:, : model.nb], Ag[:, model.nb :])


def generalized_jacobian(model: FloatingBaseModel, state: State, *, data=None) -> np.ndarray:
    """Generalized Jacobian ``J_g`` (k, n) of eq. (4): ``x_h_dot = J_g qd``.

    ``x_h_dot`` is the end-effector twist ``[W_v_E; W_omega_E]`` in the inertial frame,
    (6,) for a spatial model and ``[vx, vy, omega_z]`` (3,) for a planar one, with the base
    moving as zero total momentum requires: ``J_g = J_m + J_b B`` (see
    :func:`momentum_base_map`).
    """
    data = data or model.create_data()
    J = end_effector_jacobian(model, state, data=data)[task_rows(model)]
    B = momentum_base_map(model, state, data=data)
    return J[:, model.nb :] + J[:, : model.nb] @ B


def task_coupling(model: FloatingBaseModel, state: State, *, data=None) -> np.ndarray:
    """``H~bh`` (m, k) of eq. (5): ``H~bh x_h_dot = 0`` is the task-level constraint.

    ``H~bh = H~bm J_g^{-1}``; a pseudo-inverse is used when ``J_g`` is not square
    (redundant arm), as the paper allows.
    """
    data = data or model.create_data()
    Hbm = coupling_inertia(model, state, data=data)
    Jg = generalized_jacobian(model, state, data=data)
    if Jg.shape[0] == Jg.shape[1]:
        return np.linalg.solve(Jg.T, Hbm.T).T
    return Hbm @ np.linalg.pinv(Jg)


def reaction_null_space(model: FloatingBaseModel, state: State, *, data=None) -> np.ndarray:
    """Orthonormal basis (n, n - m) of the reaction null space: ``H~bm @ basis == 0``.

    Its columns are the vector fields ``g_j`` of eq. (8) (one orthonormal choice).
    """
    return scipy.linalg.null_space(coupling_inertia(model, state, data=data))


def null_space_projector(Hbm: np.ndarray) -> np.ndarray:
    """``E - H^+ H`` (k, k): the projector onto the null space of ``Hbm`` (m, k), eq. (13)."""
    return np.eye(Hbm.shape[1]) - np.linalg.pinv(Hbm) @ Hbm


def singularity_index(Hbh_d: np.ndarray) -> float:
    """Singularity index ``S = sqrt(det(H~bh^d H~bh^d^T))`` of eq. (18).

    For the planar robot ``H~bh^d`` is the (1, 1) block of the dependent velocity (omega), so
    ``S = |H~bh^d|``.
    """
    d = float(np.linalg.det(Hbh_d @ Hbh_d.T))
    return float(np.sqrt(max(d, 0.0)))


@dataclass(frozen=True)
class Partition:
    """Index sets of a coordinate partitioning, eq. (6) / (15)."""

    dependent: np.ndarray
    independent: np.ndarray


def partitioned_rates(H: np.ndarray, part: Partition, independent_rates) -> np.ndarray:
    """Solve ``H x = 0`` for the dependent entries, eq. (7) / (16).

    ``x_d = -H_d^{-1} H_i x_i``. Returns the full vector ``x`` (k,).

    Raises
    ------
    numpy.linalg.LinAlgError
        If ``H_d`` is singular.
    """
    x = np.zeros(H.shape[1])
    xi = np.asarray(independent_rates, dtype=float)
    x[part.independent] = xi
    x[part.dependent] = -np.linalg.solve(H[:, part.dependent], H[:, part.independent] @ xi)
    return x
