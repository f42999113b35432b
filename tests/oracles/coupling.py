"""The reactionless quantities from MuJoCo alone: a slow, independent oracle for tests.

Everything comes from MuJoCo's mass matrix (``mj_fullM``, converted to the mixed base
velocity by :class:`reactionless.validation.MujocoOracle`) and its body Jacobian
(``mj_jacBody``). The base rows of ``M nu`` are the linear momentum and the angular
momentum about the base origin, so zero total momentum is ``M[:nb] nu = 0``.
"""

import numpy as np


def base_rows(model):
    """Rows of the base twist: (linear, angular) index arrays in the mixed convention."""
    if model.nb == 3:  # planar [vx, vy, omega_z]
        return np.array([0, 1]), np.array([2])
    return np.arange(3), np.arange(3, 6)


def mujoco_momentum_base_map(oracle, state):
    """``B`` (nb, n): base twist = ``B qd`` at zero total momentum, from MuJoCo's M."""
    M = oracle.mass_matrix(state)
    nb = oracle.model.nb
    return -np.linalg.solve(M[:nb, :nb], M[:nb, nb:])


def mujoco_coupling_inertia(oracle, state):
    """``H~bm`` (m, n) of eq. (3) from MuJoCo's M.

    The angular momentum (about the CoM, equal to the one about the base origin when the
    linear momentum is zero) per joint rate, with the base angular velocity zero and the
    base linear velocity the one that zeroes the linear momentum.
    """
    M = oracle.mass_matrix(state)
    nb = oracle.model.nb
    lin, ang = base_rows(oracle.model)
    v_per_qd = -np.linalg.solve(M[np.ix_(lin, lin)], M[lin, nb:])
    return M[ang, nb:] + M[np.ix_(ang, lin)] @ v_per_qd


def mujoco_generalized_jacobian(oracle, state):
    """``J_g`` (k, n) of eq. (4): end-effector twist per joint rate at zero momentum.

    The end-effector frame must be a URDF link (a MuJoCo body whose origin is the
    end-effector point). Rows ``[vx, vy, omega_z]`` (planar) or ``[v; omega]`` (spatial),
    inertial frame.
    """
    mj = oracle.mujoco
    model = oracle.model
    B = mujoco_momentum_base_map(oracle, state)  # runs mj_forward on the oracle's data
    data = oracle.mj_data
    body = mj.mj_name2id(oracle.mj_model, mj.mjtObj.mjOBJ_BODY, model.ee_frame)
    jacp = np.zeros((3, oracle.mj_model.nv))
    jacr = np.zeros((3, oracle.mj_model.nv))
    mj.mj_jacBody(oracle.mj_model, data, jacp, jacr, body)
    J = np.vstack([jacp, jacr])[:, oracle.dof_index]
    if model.nb == 6:  # MuJoCo's free joint takes the body-frame angular velocity
        J[:, 3:6] = J[:, 3:6] @ state.base_rotation.T
    rows = np.array([0, 1, 5]) if model.nb == 3 else np.arange(6)
    J = J[rows]
    return J[:, model.nb :] + J[:, : model.nb] @ B
