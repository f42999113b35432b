"""Targets, capture, and the metrics every target-reaching strategy reports."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from reactionless.errors import PlanningError
from reactionless.math import as_vector
from reactionless.model.robot import PLANAR, FloatingBaseModel, State
from reactionless.simulation import SimulationResult

DEFAULT_CAPTURE_TOLERANCE = 0.01  # m


def target_vector(model: FloatingBaseModel, target, *, name: str = "strategy.target") -> np.ndarray:
    """A target point (3,) m in the inertial frame; planar models accept ``[x, y]``.

    Raises
    ------
    ShapeError
        On a wrong size or NaN.
    PlanningError
        If a planar model's target leaves the plane.
    """
    if model.kind == PLANAR:
        arr = np.asarray(target, dtype=float).ravel()
        if arr.shape == (2,):
            arr = np.append(arr, 0.0)
        arr = as_vector(arr, 3, name)
        if abs(arr[2]) > 1e-12:
            raise PlanningError(f"{name}: a planar model's target must have z = 0")
        return arr
    return as_vector(target, 3, name)


def check_reachable(model: FloatingBaseModel, initial: State, target: np.ndarray) -> None:
    """Raise :class:`PlanningError` if ``target`` is beyond the arm's reach.

    The reach is the sum of the distances between consecutive joint origins and the
    end-effector along the chain from the first joint (an upper bound); the base is taken
    where it starts.
    """
    pm, data = model.pin_model, model.create_data()
    qp, _ = model.to_pinocchio(initial)
    pin.framesForwardKinematics(pm, data, qp)
    chain, j = [], pm.frames[model.ee_frame_id].parentJoint
    while j > 1:
        chain.append(j)
        j = pm.parents[j]
    if not chain:
        return
    points = [data.oMi[j].translation for j in reversed(chain)]
    points.append(data.oMf[model.ee_frame_id].translation)
    reach = sum(np.linalg.norm(b - a) for a, b in zip(points[:-1], points[1:], strict=True))
    dist = float(np.linalg.norm(target - points[0]))
    if dist > reach + 1e-9:
        raise PlanningError(f"target {np.round(target, 4).tolist()} m is {dist:.3f} m from the "
                            f"first joint, beyond the arm's reach of {reach:.3f} m")


def ee_distance(result: SimulationResult, target: np.ndarray) -> np.ndarray:
    """Distance (N,) m from the end-effector to ``target`` at every sample."""
    return np.linalg.norm(result.ee_position - target, axis=1)


def target_metrics(result: SimulationResult, target: np.ndarray, tolerance: float) -> dict:
    """``captured``, ``capture_time_s``, ``final_position_error_m``, ``min_position_error_m``."""
    d = ee_distance(result, target)
    inside = np.nonzero(d <= tolerance * (1 + 1e-9))[0]
    return {"captured": bool(len(inside)),
            "capture_time_s": float(result.t[inside[0]]) if len(inside) else None,
            "final_position_error_m": float(d[-1]), "min_position_error_m": float(d.min()),
            "capture_tolerance_m": tolerance, "target_m": target.tolist()}


def capture_condition(model: FloatingBaseModel, target: np.ndarray, tolerance: float):
    """Stop condition ``(t, state) -> distance - tolerance`` for :func:`simulate`."""
    pm, data, fid = model.pin_model, model.create_data(), model.ee_frame_id

    def of_configuration(t: float, qp: np.ndarray) -> float:
        """The same on a Pinocchio configuration (unit quaternion): no State on the way."""
        pin.framesForwardKinematics(pm, data, qp)
        return float(np.linalg.norm(data.oMf[fid].translation - target)) - tolerance

    def condition(t: float, state: State) -> float:
        return of_configuration(t, model.to_pinocchio(state)[0])

    condition.of_configuration = of_configuration  # simulate's fast path for events
    return condition
