"""Linear momentum and angular momentum about the system centre of mass."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from reactionless.dynamics.pipeline import kinematic_pass
from reactionless.model.robot import FloatingBaseModel, State


def centroidal_map(model: FloatingBaseModel, state, *, data=None) -> np.ndarray:
    """Centroidal momentum matrix ``A_G`` (6, nb + n) in the mixed convention.

    ``[P; L_G] = A_G @ nu`` with ``P`` the linear momentum (kg m/s) and ``L_G`` the angular
    momentum about the system CoM (kg m^2/s), both in the inertial frame. ``state``: a
    State, or Pinocchio configurations (nq,) or (K, nq) (then (K, 6, nb + n)).
    """
    return kinematic_pass(model, state, data=data, jacobian=False).Ag


def momentum(model: FloatingBaseModel, state: State, *, data=None) -> tuple[np.ndarray, np.ndarray]:
    """Linear momentum ``P`` (3,) kg m/s and angular momentum ``L_G`` (3,) kg m^2/s.

    Both in the inertial frame; ``L_G`` is taken about the system centre of mass.
    """
    data = data or model.create_data()
    qp, vp = model.to_pinocchio(state)
    h = pin.computeCentroidalMomentum(model.pin_model, data, qp, vp)
    return h.linear.copy(), h.angular.copy()
