"""Plain reference implementations of the reactionless quantities (test oracles).

The obvious, one-configuration-at-a-time way to compute what
:mod:`reactionless.dynamics.reactionless` and
:class:`~reactionless.planning.kinematics.ZeroMomentumKinematics` compute batched: Pinocchio
called on its own for every quantity, the base columns turned into the mixed convention by
the base rotation matrix, every linear system solved by ``numpy.linalg``, every minor of a
null direction taken one by one. ``tests/test_core_oracles.py`` checks the library against
these.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from reactionless.dynamics import dependent_rows, task_rows
from reactionless.math import quat_to_matrix
from reactionless.planning.kinematics import KinematicTerms, ZeroMomentumKinematics

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def configuration(kin: ZeroMomentumKinematics, y: np.ndarray) -> np.ndarray:
    """Pinocchio configuration (nq,) of reference vector ``y``: base at the origin, unit."""
    model = kin.model
    qp = pin.neutral(model.pin_model)
    qp[: model.nq_base] = 0.0
    if kin.planar:
        qp[2] = y[0]
    else:
        qp[3:7] = y[:4] / np.linalg.norm(y[:4])
    qp[model.nq_base :] = y[kin.na :]
    return qp


def plain_terms(kin: ZeroMomentumKinematics, y: np.ndarray) -> KinematicTerms:
    """``H~bm`` (3), ``J_g`` (4), ``B`` and the end-effector position at ``y``, plainly."""
    model = kin.model
    pm, data = model.pin_model, model.create_data()
    nb = model.nb
    qp = configuration(kin, y)
    Ag = pin.computeCentroidalMap(pm, data, qp).copy()
    pin.computeJointJacobians(pm, data, qp)
    J = pin.getFrameJacobian(pm, data, model.ee_frame_id, _LWA).copy()
    if not kin.planar:  # body-local base columns -> mixed (inertial) columns
        R = quat_to_matrix(qp[3:7])
        for M in (Ag, J):
            M[:, :3] = M[:, :3] @ R.T
            M[:, 3:6] = M[:, 3:6] @ R.T
    pin.framesForwardKinematics(pm, data, qp)
    com = pin.centerOfMass(pm, data, qp)
    rows = task_rows(model)
    Ag_r, Jr = Ag[rows], J[rows]
    B = -np.linalg.solve(Ag_r[:, :nb], Ag_r[:, nb:])
    Jg = Jr[:, nb:] + Jr[:, :nb] @ B
    ee = kin.com0 + data.oMf[model.ee_frame_id].translation - com
    return KinematicTerms(Hbm=Ag[model.angular_rows, nb:], Jg=Jg, B=B, ee=ee)


def plain_attitude_rate(kin: ZeroMomentumKinematics, y: np.ndarray,
                        base_omega: np.ndarray) -> np.ndarray:
    """Attitude rate of ``y`` for an inertial base angular velocity: body rate, then 0.5 q * w."""
    if kin.planar:
        return np.asarray(base_omega[-1:], dtype=float)
    quat = y[:4] / np.linalg.norm(y[:4])
    ox, oy, oz = quat_to_matrix(quat).T @ base_omega
    x, qy, z, w = quat
    return 0.5 * np.array([w * ox + qy * oz - z * oy, w * oy + z * ox - x * oz,
                           w * oz + x * oy - qy * ox, -x * ox - qy * oy - z * oz])


def plain_null_direction(Ha: np.ndarray) -> np.ndarray:
    """Generalized cross product (m + 1,) of the rows of ``Ha`` (m, m + 1), minor by minor."""
    m1 = Ha.shape[1]
    c = np.empty(m1)
    for i in range(m1):
        minor = np.delete(Ha, i, axis=1)
        c[i] = (-1) ** i * (np.linalg.det(minor) if minor.size else 1.0)
    return c


def plain_primitive_rates(Hbm: np.ndarray, joints, sign: float, speed: float,
                          degenerate: float = 1e-9) -> np.ndarray:
    """A primitive's joint rates (n,): ``sign speed c / |c|`` on ``joints``, 0 elsewhere."""
    idx = list(joints)
    c = plain_null_direction(Hbm[:, idx])
    qd = np.zeros(Hbm.shape[1])
    if np.linalg.norm(c) > degenerate:
        qd[idx] = sign * speed * c / np.linalg.norm(c)
    return qd


def plain_task_coupling(terms: KinematicTerms) -> np.ndarray | None:
    """``H~bh = H~bm J_g^{-1}`` (pseudo-inverse if not square); None if ``J_g`` is singular."""
    Jg = terms.Jg
    if Jg.shape[0] == Jg.shape[1]:
        try:
            return np.linalg.solve(Jg.T, terms.Hbm.T).T
        except np.linalg.LinAlgError:
            return None
    return terms.Hbm @ np.linalg.pinv(Jg)


def plain_singularity(model, terms: KinematicTerms) -> float:
    """``S`` of eq. (18) at ``terms`` (0 where ``J_g`` is singular)."""
    Hbh = plain_task_coupling(terms)
    if Hbh is None or not np.all(np.isfinite(Hbh)):
        return 0.0
    Hd = Hbh[:, dependent_rows(model)]
    return float(np.sqrt(max(np.linalg.det(Hd @ Hd.T), 0.0)))


def plain_singularity_series(model, result) -> np.ndarray:
    """``S`` (N,) of eq. (18) at the samples of a run, sample by sample."""
    kin = ZeroMomentumKinematics(model, result.state(0))
    Y = kin.initial_vectors(result.base_quaternion, result.q)
    return np.array([plain_singularity(model, plain_terms(kin, y)) for y in Y])
