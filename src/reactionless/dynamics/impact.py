"""The grasp's impact: a free target body caught at the end-effector point.

At the grasp the end-effector point and the target's grasp point (its handle) come to move
together within an instant: a plastic impact through one point, the target free to turn
about it (a ball joint), no impulsive joint torques (the motors' torques are finite). With
``Lambda`` (3,) N s the impulse on the end-effector (the target receives ``-Lambda``), the
robot's mixed generalized velocity ``nu`` (:mod:`reactionless.model.robot`) and ``J`` the
end-effector point's linear-velocity Jacobian (eq. 1's ``J_h`` rows, mixed columns)::

    M (nu+ - nu) = J^T Lambda                    (eq. 1 integrated over the instant)
    m (v+ - v) = -Lambda,   I (w+ - w) = -r x Lambda
    J nu+ = v+ + w+ x r                          (the grasp holds)

so ``(J M^-1 J^T + E / m + [r]^T I^-1 [r]) Lambda = v + w x r - J nu``: the matrix is the
inverse of the effective mass the relative velocity sees. ``m``, ``I`` (about the target's
centre of mass), ``v``, ``w`` are the target's mass, inertia, centre velocity and angular
velocity, ``r`` the handle from its centre, all in the inertial frame. A planar model's
impact stays in its plane (the x-y rows; the target turns about z, ``I_zz``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from reactionless.dynamics.eom import equations_of_motion
from reactionless.dynamics.kinematics import end_effector_jacobian
from reactionless.errors import ShapeError
from reactionless.math import as_vector
from reactionless.math.rotations import skew
from reactionless.model.robot import PLANAR, FloatingBaseModel, State
from reactionless.model.urdf import inertia_problem


@dataclass(frozen=True)
class GraspImpact:
    """What the grasp's impact does (every vector in the inertial frame).

    Attributes
    ----------
    state : State
        The robot just after the impact: the same configuration, new velocities.
    target_velocity : ndarray (3,)
        The target's centre-of-mass velocity after, m/s.
    target_angular_velocity : ndarray (3,)
        The target's angular velocity after, rad/s.
    impulse : ndarray (3,)
        The impulse on the end-effector, N s (the target receives its opposite).
    relative_velocity : ndarray (3,)
        The grasp point's velocity relative to the end-effector point just before, m/s.
    energy_loss : float
        Kinetic energy the impact dissipates, J:
        ``relative_velocity^T K^-1 relative_velocity / 2`` (``K`` the matrix of the
        module docstring).
    """

    state: State
    target_velocity: np.ndarray
    target_angular_velocity: np.ndarray
    impulse: np.ndarray
    relative_velocity: np.ndarray
    energy_loss: float

    @property
    def base_angular_velocity(self) -> np.ndarray:
        """The base's angular velocity after the impact, rad/s (3,)."""
        return self.state.base_angular_velocity


def _body_inputs(mass: float, inertia, velocity, angular_velocity, point, point_name: str
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A free body's velocity, angular velocity and point (3,) each, and its inertia array.

    Raises ShapeError on a vector of the wrong size or a NaN (named as given), or a mass
    that is not positive; the inertia's own checks are the caller's.
    """
    v, w, p = (as_vector(x, 3, name) for x, name in
               ((velocity, "velocity"), (angular_velocity, "angular_velocity"),
                (point, point_name)))
    inertia = np.asarray(inertia, dtype=float)
    if not (np.isfinite(mass) and mass > 0.0):
        raise ShapeError(f"mass must be positive, got {mass}")
    return v, w, p, inertia


def grasp_impact(model: FloatingBaseModel, state: State, *, mass: float, inertia,
                 velocity, angular_velocity=(0.0, 0.0, 0.0), handle=(0.0, 0.0, 0.0)
                 ) -> GraspImpact:
    """The plastic impact of grasping a free target at the end-effector point (module docstring).

    Parameters
    ----------
    model : FloatingBaseModel
    state : State
        The robot just before the grasp (its end-effector on the grasp point).
    mass : float
        The target's mass, kg (> 0).
    inertia : array_like (3, 3)
        The target's inertia about its centre of mass, inertial frame, kg m^2 (symmetric
        positive definite; a planar model uses ``I_zz`` only).
    velocity : array_like (3,)
        The target's centre-of-mass velocity, m/s.
    angular_velocity : array_like (3,)
        The target's angular velocity, rad/s.
    handle : array_like (3,)
        The grasp point less the target's centre of mass, m.

    Returns
    -------
    GraspImpact

    Raises
    ------
    ShapeError
        On a wrong size, a NaN, a mass that is not positive, an inertia that is not
        positive definite, or (planar model) a target moving out of the plane.
    """
    v, w, r, inertia = _body_inputs(mass, inertia, velocity, angular_velocity, handle,
                                    "handle")
    if inertia.shape != (3, 3) or not np.isfinite(inertia).all():
        raise ShapeError(f"inertia must be a finite (3, 3) matrix, got shape {inertia.shape}")
    planar = model.kind == PLANAR
    rows = np.array([0, 1]) if planar else np.arange(3)
    if planar:
        if not inertia[2, 2] > 0.0:
            raise ShapeError(f"inertia's I_zz must be positive, got {inertia[2, 2]}")
        if v[2] != 0.0 or r[2] != 0.0 or w[0] != 0.0 or w[1] != 0.0:
            raise ShapeError("a planar model's target moves in x, y and turns about z only")
        inverse = np.zeros((3, 3))
        inverse[2, 2] = 1.0 / inertia[2, 2]
    else:
        if not np.allclose(inertia, inertia.T) or np.linalg.eigvalsh(inertia).min() <= 0.0:
            raise ShapeError("inertia must be symmetric positive definite")
        inverse = np.linalg.inv(inertia)
    qp, vp = model.to_pinocchio(state)
    T = model.velocity_map(qp)
    nu = T @ vp
    M = equations_of_motion(model, state).mass_matrix
    J = end_effector_jacobian(model, qp)[rows]
    R = skew(r)
    MinvJt = np.linalg.solve(M, J.T)
    K = J @ MinvJt + np.eye(len(rows)) / mass + (R.T @ inverse @ R)[np.ix_(rows, rows)]
    relative = np.zeros(3)
    relative[rows] = (v + np.cross(w, r))[rows] - J @ nu
    impulse = np.zeros(3)
    impulse[rows] = np.linalg.solve(K, relative[rows])
    after = model.from_pinocchio(qp, np.linalg.solve(T, nu + MinvJt @ impulse[rows]))
    return GraspImpact(state=after, target_velocity=v - impulse / mass,
                       target_angular_velocity=w - inverse @ np.cross(r, impulse),
                       impulse=impulse, relative_velocity=relative,
                       energy_loss=0.5 * float(relative[rows] @ impulse[rows]))


@dataclass(frozen=True)
class WeldImpact:
    """What a rigid grasp does (:func:`weld_impact`; vectors in the inertial frame).

    Attributes
    ----------
    model : FloatingBaseModel
        The robot with the target welded to its end-effector
        (:meth:`~reactionless.model.robot.FloatingBaseModel.with_payload`).
    state : State
        The combined system just after the impact (``model``'s state: the robot's
        configuration, new velocities).
    impulse : ndarray (3,)
        The force impulse on the target, N s (the end-effector receives its opposite).
    moment_impulse : ndarray (3,)
        The moment impulse on the target about its centre of mass, N m s.
    relative_twist : ndarray (6,)
        The target's centre twist ``[v; w]`` less the end-effector body's at that point,
        just before, m/s and rad/s.
    energy_loss : float
        Kinetic energy the impact dissipates, J (never negative).
    payload_centre : ndarray (3,)
        The target's centre in the end-effector frame, m (what ``model`` was built with).
    payload_inertia : ndarray (3, 3)
        Its inertia about the centre, end-effector frame axes, kg m^2.
    """

    model: FloatingBaseModel
    state: State
    impulse: np.ndarray
    moment_impulse: np.ndarray
    relative_twist: np.ndarray
    energy_loss: float
    payload_centre: np.ndarray
    payload_inertia: np.ndarray

    @property
    def base_angular_velocity(self) -> np.ndarray:
        """The base's angular velocity after the impact, rad/s (3,)."""
        return self.state.base_angular_velocity


def weld_impact(model: FloatingBaseModel, state: State, *, mass: float, inertia, centre,
                velocity, angular_velocity=(0.0, 0.0, 0.0)) -> WeldImpact:
    """The plastic impact of a rigid grasp of a free target (module docstring).

    Parameters
    ----------
    model : FloatingBaseModel
    state : State
        The robot just before the grasp.
    mass : float
        The target's mass, kg (> 0).
    inertia : array_like (3, 3)
        The target's inertia about its centre of mass, inertial frame, kg m^2 (a rigid
        body's, :func:`~reactionless.model.urdf.inertia_problem`; a planar model's
        dynamics see ``I_zz`` only).
    centre : array_like (3,)
        The target's centre of mass, inertial frame, m (a planar model's: in the
        end-effector's plane, its z ignored).
    velocity : array_like (3,)
        The centre's velocity, m/s.
    angular_velocity : array_like (3,)
        The target's angular velocity, rad/s.

    Returns
    -------
    WeldImpact

    Raises
    ------
    ShapeError
        On a wrong size, a NaN, a mass that is not positive, an inertia no rigid body
        has, or (planar model) a target moving out of the plane.
    """
    v, w, centre, inertia = _body_inputs(mass, inertia, velocity, angular_velocity, centre,
                                         "centre")
    problem = inertia_problem(inertia)
    if problem is not None:
        raise ShapeError(problem)
    planar = model.kind == PLANAR
    qp, vp = model.to_pinocchio(state)
    data = model.create_data()
    pin.framesForwardKinematics(model.pin_model, data, qp)
    ee = data.oMf[model.ee_frame_id]
    c = centre - ee.translation
    if planar:
        if v[2] != 0.0 or w[0] != 0.0 or w[1] != 0.0:
            raise ShapeError("a planar model's target moves in x, y and turns about z only")
        c[2] = 0.0  # in the arm's plane
    R = ee.rotation
    local_c, local_inertia = R.T @ c, R.T @ inertia @ R
    combined = model.with_payload(mass, local_c, local_inertia)
    # the target centre's twist [v_c; w] = S J nu, with v_c = v_E - c x w_E
    S = np.eye(6)
    S[:3, 3:] = -skew(c)
    SJ = S @ end_effector_jacobian(model, qp)
    G = np.zeros((6, 6))
    G[:3, :3] = mass * np.eye(3)
    G[3:, 3:] = inertia
    rows = np.array([0, 1, 5]) if planar else np.arange(6)
    SJ, G = SJ[rows], G[np.ix_(rows, rows)]
    V = np.concatenate([v, w])[rows]
    T = model.velocity_map(qp)
    nu = T @ vp
    M = equations_of_motion(model, state).mass_matrix
    M_after = M + SJ.T @ G @ SJ
    nu_after = np.linalg.solve(M_after, M @ nu + SJ.T @ G @ V)
    after = combined.from_pinocchio(qp, T.T @ nu_after)
    dh = np.zeros(6)
    dh[rows] = G @ (SJ @ nu_after - V)
    relative = np.zeros(6)
    relative[rows] = V - SJ @ nu
    energy = 0.5 * (nu @ M @ nu + V @ G @ V - nu_after @ M_after @ nu_after)
    return WeldImpact(model=combined, state=after, impulse=dh[:3], moment_impulse=dh[3:],
                      relative_twist=relative, energy_loss=float(max(energy, 0.0)),
                      payload_centre=local_c, payload_inertia=local_inertia)
