"""Zero-momentum kinematics: the motion the planners reason about.

The paper's planners work on joint rates under momentum conservation with the system
starting at rest: the total momentum stays zero, the system CoM stays where it was, and
the base twist follows from the joint rates (``nu_b = B qd``, see
:func:`reactionless.dynamics.momentum_base_map`). A planner's reference state is therefore
only the joint angles and the base attitude; the end-effector position follows from the
fixed CoM, ``W_p_E = W_p_G(0) + (W_p_E - W_p_G)(q, attitude)``.

:class:`ZeroMomentumKinematics` evaluates, at one reference configuration or at a stack of
them, every quantity a planner needs with one pass of Pinocchio
(:func:`~reactionless.dynamics.pipeline.kinematic_pass`): ``H~bm`` (3), ``J_g`` (4), the
base map ``B``, and the end-effector position. The equations are the functions of
:mod:`reactionless.dynamics.reactionless`; this module only moves between the reference
vector and Pinocchio's configuration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reactionless.dynamics.kinematics import center_of_mass as _com
from reactionless.dynamics.pipeline import kinematic_pass
from reactionless.dynamics.reactionless import (
    coupling_derivative,
    coupling_inertia,
    generalized_jacobian,
    momentum_base_map,
)
from reactionless.math.rotations import normalised_quaternion, quat_rate
from reactionless.model.robot import PLANAR, FloatingBaseModel, State


@dataclass(frozen=True)
class KinematicTerms:
    """Planner quantities at one configuration (inertial frame, zero total momentum).

    For a stack of K configurations every field has a leading (K, ...) axis.

    Attributes
    ----------
    Hbm : ndarray (m, n)
        ``H~bm`` of eq. (3), kg m^2.
    Jg : ndarray (k, n) or None
        Generalized Jacobian of eq. (4); rows ``[vx, vy, omega_z]`` (planar) or
        ``[v; omega]`` (spatial). None if not asked for.
    B : ndarray (nb, n)
        Mixed base twist per unit joint rate.
    ee : ndarray (3,) or None
        End-effector position with the CoM held at its initial place, m. None with ``Jg``.
    """

    Hbm: np.ndarray
    Jg: np.ndarray | None
    B: np.ndarray
    ee: np.ndarray | None


class ZeroMomentumKinematics:
    """Evaluate :class:`KinematicTerms` along a planner's reference.

    The reference vector is ``y = [attitude, q]``: the base yaw (1,) for a planar model or
    the base quaternion (4,) scalar last for a spatial one (need not be unit), then the
    joint angles (n,).

    Parameters
    ----------
    model : FloatingBaseModel
    initial : State
        The state the motion starts from; its CoM is held fixed.
    """

    def __init__(self, model: FloatingBaseModel, initial: State):
        self.model, self.data = model, model.create_data()
        self.planar = model.kind == PLANAR
        self.na = 1 if self.planar else 4
        self.com0 = _com(model, initial)
        self._qp = np.zeros(model.pin_model.nq)
        if not self.planar:
            self._qp[6] = 1.0
        # where the attitude of y goes in Pinocchio's configuration
        self._att = slice(2, 3) if self.planar else slice(3, 7)

    def initial_vector(self, state: State) -> np.ndarray:
        """Reference vector ``[attitude, q]`` of a state."""
        return self.initial_vectors(state.base_quaternion[None, :], state.q[None, :])[0]

    def initial_vectors(self, base_quaternion: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Reference vectors (N, na + n) of sampled states, as :meth:`initial_vector` each.

        ``base_quaternion`` (N, 4) scalar last, ``q`` (N, n) rad.
        """
        quat = np.asarray(base_quaternion, dtype=float)
        att = 2.0 * np.arctan2(quat[:, 2], quat[:, 3])[:, None] if self.planar else quat
        return np.concatenate([att, np.asarray(q, dtype=float)], axis=1)

    def configuration(self, y: np.ndarray) -> np.ndarray:
        """Pinocchio configuration (nq,) or (K, nq) of reference vectors ``y``.

        The base at the origin (every planner quantity is invariant to a translation of the
        whole system); the quaternion as in ``y``.
        """
        if y.ndim == 1:
            qp = self._qp.copy()
        else:
            qp = np.empty((len(y), len(self._qp)))
            qp[:] = self._qp
        qp[..., self._att] = y[..., : self.na]
        qp[..., self.model.nq_base :] = y[..., self.na :]
        return qp

    def terms(self, y: np.ndarray, *, jacobian: bool = True) -> KinematicTerms:
        """All planner quantities at reference vector ``y`` (na + n,) or (K, na + n).

        With ``jacobian=False`` only ``H~bm`` and ``B`` (``Jg`` and ``ee`` None).
        """
        model = self.model
        p = kinematic_pass(model, self.configuration(y), data=self.data, jacobian=jacobian)
        B, Hbm = momentum_base_map(model, p), coupling_inertia(model, p)
        if not jacobian:
            return KinematicTerms(Hbm=Hbm, Jg=None, B=B, ee=None)
        ee = p.ee - p.com
        ee += self.com0
        return KinematicTerms(Hbm=Hbm, Jg=generalized_jacobian(model, p, B=B), B=B, ee=ee)

    def coupling(self, y: np.ndarray) -> np.ndarray:
        """``H~bm`` (3) (m, n) or (K, m, n) alone at reference vectors ``y`` (na + n,) or (K, .)."""
        return coupling_inertia(self.model, self.configuration(y), data=self.data)

    def coupling_derivative(self, y: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``d(H~bm qd) / dq`` (m, n) or (K, m, n) at ``y``, joint rates ``qd`` (n,) / (K, n) held.

        :func:`~reactionless.dynamics.reactionless.coupling_derivative` at the reference
        vectors ``y``.
        """
        return coupling_derivative(self.model, self.configuration(y), qd, data=self.data)

    def attitude_rate(self, y: np.ndarray, base_omega: np.ndarray) -> np.ndarray:
        """Derivative of the attitude part of ``y`` for an inertial base angular velocity.

        ``y`` (na + n,) or (K, na + n); ``base_omega`` (1,) / (K, 1) ``omega_z`` for a
        planar model, (3,) / (K, 3) for a spatial one, rad/s. Returns (na,) or (K, na).
        """
        if self.planar:
            return np.asarray(base_omega[..., -1:], dtype=float)
        return quat_rate(normalised_quaternion(y[..., :4]), base_omega, frame="world")

    def base_omega(self, qd: np.ndarray, terms: KinematicTerms) -> np.ndarray:
        """Inertial base angular velocity (1,) / (3,), or (K, .), for joint rates ``qd``."""
        w = terms.B @ qd if qd.ndim == 1 else np.einsum("kij,kj->ki", terms.B, qd)
        return w[..., -1:] if self.planar else w[..., 3:6]

    def rate(self, y: np.ndarray, qd: np.ndarray, terms: KinematicTerms) -> np.ndarray:
        """``ydot`` for joint rates ``qd`` (n,) or (K, n): attitude rate from ``B``, then ``qd``."""
        return np.concatenate([self.attitude_rate(y, self.base_omega(qd, terms)), qd], axis=-1)
