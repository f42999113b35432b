"""Targets, capture, and the metrics every target-reaching strategy reports.

A target is an object with a position and a velocity over time (:class:`Target`): a point
that stays where it is (:class:`FixedTarget`, what a bare ``(3,)`` array means everywhere
here), or the grasp point of a body that drifts or moves relative to the system on its
orbit and spins (:class:`MovingTarget`). Every position and velocity is in the inertial
(simulation) frame, m and m/s, at simulation time ``t`` in s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

from reactionless.dynamics.kinematics import center_of_mass, end_effector_velocity
from reactionless.errors import PlanningError, ShapeError
from reactionless.math import as_vector
from reactionless.math.rotations import quat_rate, quat_to_matrix, skew
from reactionless.model.robot import PLANAR, FloatingBaseModel, State
from reactionless.simulation import SimulationResult

DEFAULT_CAPTURE_TOLERANCE = 0.01  # m
#: A spin whose angular momentum is this close to parallel (relative) is about a principal
#: axis: the body does not tumble.
TUMBLE_TOL = 1e-12
#: A tumbling body's motion is integrated in chunks of this many seconds from t = 0 ...
TUMBLE_CHUNK_S = 100.0
#: ... to these tolerances (scipy's DOP853: quaternion, body angular velocity in rad/s).
TUMBLE_RTOL, TUMBLE_ATOL = 1e-11, 1e-13


class Target(Protocol):
    """A target: its position (3,) m and velocity (3,) m/s, inertial frame, at time t (s).

    Both accept an array of times (N,) too and then return (N, 3).
    """

    def position(self, t):
        """Position (3,) or (N, 3) m at time(s) ``t`` (s)."""

    def velocity(self, t):
        """Velocity (3,) or (N, 3) m/s at time(s) ``t`` (s)."""


@dataclass(frozen=True)
class FixedTarget:
    """A target point that does not move: ``point`` (3,) m, inertial frame."""

    point: np.ndarray

    moving = False

    def position(self, t):
        """Position (3,) m at time ``t`` (s); (N, 3) for times (N,)."""
        return np.broadcast_to(self.point, np.shape(t) + (3,)).copy()

    def velocity(self, t):
        """Velocity (3,) m/s at time ``t`` (s): zero; (N, 3) for times (N,)."""
        return np.zeros(np.shape(t) + (3,))


@dataclass(frozen=True)
class MovingTarget:
    """The grasp point of a target body that drifts, moves on its orbit, and spins.

    The body's centre moves relative to ``origin`` (the system's centre of mass, which a
    free-floating system keeps where it is) by the Clohessy-Wiltshire equations of a
    circular reference orbit of mean motion ``orbit_rate`` ``n`` (rad/s), in the Hill
    frame: x radial (away from the Earth), y along the orbit, z along the orbit's normal;
    its axes are the inertial ones at ``t = 0`` and turn at ``n`` about z (a planar arm's
    plane is then the orbit's). With ``n = 0`` the Hill frame is the inertial one and the
    centre drifts on a straight line. The body turns with angular velocity ``spin`` at
    ``t = 0``: at that constant rate when it has no ``inertia`` (or spins about one of its
    principal axes, or is a sphere), or else tumbling as a free rigid body does (Euler's
    equations, no torque: its angular momentum and kinetic energy stay, its angular
    velocity wanders; :meth:`attitude`, integrated with scipy's DOP853 in chunks of
    :data:`TUMBLE_CHUNK_S` from ``t = 0``, so that a time's answer never depends on the
    times asked before). The grasp point is ``handle`` from the centre at ``t = 0`` and
    turns with it. The gravity gradient on the arm's own system and on the target is
    neglected (it is free-floating): the model is for captures lasting a small part of an
    orbit.

    Attributes
    ----------
    point : ndarray (3,)
        The grasp point at ``t = 0``, m, inertial frame.
    velocity0 : ndarray (3,)
        The centre's velocity at ``t = 0`` relative to the Hill frame, m/s (with ``n = 0``
        the inertial velocity).
    orbit_rate : float
        Mean motion ``n`` of the reference orbit, rad/s (LEO: about 1.1e-3); 0 for a drift.
    handle : ndarray (3,)
        Grasp point less the body's centre at ``t = 0``, m.
    spin : ndarray (3,)
        The body's angular velocity, rad/s, inertial frame.
    origin : ndarray (3,)
        Origin of the Hill frame (the system's centre of mass), m.
    inertia : ndarray (3,) or None
        The body's principal moments of inertia, kg m^2, about the inertial axes at
        ``t = 0`` (only their ratios matter here); None: a body that turns at ``spin``.
    """

    point: np.ndarray
    velocity0: np.ndarray
    orbit_rate: float = 0.0
    handle: np.ndarray = field(default_factory=lambda: np.zeros(3))
    spin: np.ndarray = field(default_factory=lambda: np.zeros(3))
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray | None = None
    _chunks: list = field(default_factory=list, init=False, repr=False, compare=False)

    @property
    def tumbles(self) -> bool:
        """Whether the body's angular velocity changes (a spin off its principal axes)."""
        if self.inertia is None:
            return False
        w = np.asarray(self.spin, dtype=float)
        L = np.asarray(self.inertia, dtype=float) * w
        return bool(np.linalg.norm(np.cross(L, w))
                    > TUMBLE_TOL * np.linalg.norm(L) * np.linalg.norm(w))

    @property
    def moving(self) -> bool:
        """Whether the grasp point moves at all."""
        return bool(np.any(self.velocity0) or self.orbit_rate > 0.0
                    or np.any(np.cross(self.spin, self.handle)))

    def _hill(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The centre's position and velocity (N, 3) in the Hill frame, from ``origin``."""
        r0 = self.point - self.handle - self.origin
        v0 = self.velocity0
        n = self.orbit_rate
        if n == 0.0:
            return r0 + t[:, None] * v0, np.broadcast_to(v0, (len(t), 3)).copy()
        nt = n * t
        s, c = np.sin(nt), np.cos(nt)
        x0, y0, z0 = r0
        u0, w0, h0 = v0
        r = np.stack([(4 - 3 * c) * x0 + s / n * u0 + 2 * (1 - c) / n * w0,
                      6 * (s - nt) * x0 + y0 - 2 * (1 - c) / n * u0 + (4 * s - 3 * nt) / n * w0,
                      c * z0 + s / n * h0], axis=1)
        v = np.stack([3 * n * s * x0 + c * u0 + 2 * s * w0,
                      -6 * n * (1 - c) * x0 - 2 * s * u0 + (4 * c - 3) * w0,
                      -n * s * z0 + c * h0], axis=1)
        return r, v

    def attitude(self, t) -> tuple[np.ndarray, np.ndarray]:
        """The body's rotation from its axes at ``t = 0`` and its angular velocity.

        ``t`` (s), a float or (N,); returns (3, 3) and (3,) rad/s (inertial frame), or
        (N, 3, 3) and (N, 3). A constant spin turns by Rodrigues' formula; a tumbling body
        (:attr:`tumbles`) follows Euler's equations from ``t = 0`` (``t`` must not be
        negative then).
        """
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        if self.tumbles:
            R, w = self._tumble(ts)
        else:
            w = np.broadcast_to(np.asarray(self.spin, dtype=float), (len(ts), 3)).copy()
            rate = float(np.linalg.norm(self.spin))
            R = np.broadcast_to(np.eye(3), (len(ts), 3, 3)).copy()
            if rate > 0.0:  # Rodrigues' rotation matrix about the spin's axis
                K = skew(np.asarray(self.spin, dtype=float) / rate)
                a = rate * ts[:, None, None]
                R = R + np.sin(a) * K + (1.0 - np.cos(a)) * (K @ K)
        if np.ndim(t) == 0:
            return R[0], w[0]
        return R.reshape(np.shape(t) + (3, 3)), w.reshape(np.shape(t) + (3,))

    def _tumble(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Torque-free motion at times ``ts`` (N,) >= 0: rotations (N, 3, 3), rates (N, 3).

        The state ``[quaternion (scalar last), body angular velocity]`` is integrated from
        ``t = 0`` (body axes = inertial axes) chunk by chunk, each chunk's dense output
        kept.
        """
        if np.any(ts < 0.0):
            raise PlanningError("a tumbling target's motion is known from t = 0 on, not "
                                f"at t = {float(ts.min()):g} s")
        moments = np.asarray(self.inertia, dtype=float)

        def rhs(_, y):
            w = y[4:]
            return np.concatenate([quat_rate(y[:4], w, frame="body"),
                                   np.cross(moments * w, w) / moments])

        needed = int(np.floor(float(ts.max()) / TUMBLE_CHUNK_S)) + 1 if len(ts) else 0
        while len(self._chunks) < needed:
            k = len(self._chunks)
            y0 = (np.concatenate([[0.0, 0.0, 0.0, 1.0], self.spin]) if k == 0
                  else self._chunks[-1](k * TUMBLE_CHUNK_S))
            sol = solve_ivp(rhs, (k * TUMBLE_CHUNK_S, (k + 1) * TUMBLE_CHUNK_S), y0,
                            method="DOP853", rtol=TUMBLE_RTOL, atol=TUMBLE_ATOL,
                            dense_output=True)
            self._chunks.append(sol.sol)
        index = np.minimum((ts // TUMBLE_CHUNK_S).astype(int), max(needed - 1, 0))
        Y = np.empty((len(ts), 7))
        for k in np.unique(index):
            Y[index == k] = self._chunks[k](ts[index == k]).T
        R = quat_to_matrix(Y[:, :4] / np.linalg.norm(Y[:, :4], axis=1, keepdims=True))
        return R, np.einsum("kij,kj->ki", R, Y[:, 4:])

    def _turned_handle(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The grasp point less the centre (N, 3) and the angular velocity (N, 3) at ``t`` (N,)."""
        if not np.any(self.spin):
            return np.broadcast_to(self.handle, (len(t), 3)).copy(), np.zeros((len(t), 3))
        R, w = self.attitude(t)
        return R @ self.handle, w

    def _states(self, t) -> tuple[np.ndarray, np.ndarray, tuple]:
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        r, v = self._hill(ts)
        n = self.orbit_rate
        if n > 0.0:  # Hill axes to inertial ones: turned by n t about z
            v = v + n * np.stack([-r[:, 1], r[:, 0], np.zeros(len(ts))], axis=1)
            c, s = np.cos(n * ts), np.sin(n * ts)
            r = np.stack([c * r[:, 0] - s * r[:, 1], s * r[:, 0] + c * r[:, 1], r[:, 2]], axis=1)
            v = np.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1], v[:, 2]], axis=1)
        h, w = self._turned_handle(ts)
        return self.origin + r + h, v + np.cross(w, h), np.shape(t)

    def position(self, t):
        """The grasp point's position (3,) m at time ``t`` (s); (N, 3) for times (N,)."""
        p, _, shape = self._states(t)
        return p.reshape(shape + (3,))

    def velocity(self, t):
        """The grasp point's velocity (3,) m/s at time ``t`` (s); (N, 3) for times (N,)."""
        _, v, shape = self._states(t)
        return v.reshape(shape + (3,))

    def describe(self) -> dict:
        """The motion's settings, for a run's metrics."""
        return {"target_velocity_m_s": self.velocity0.tolist(),
                "target_orbit_rate_rad_s": self.orbit_rate,
                "target_handle_m": self.handle.tolist(), "target_spin_rad_s": self.spin.tolist(),
                "target_tumbles": self.tumbles}


def body_motion(target, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The target body's motion at time ``t`` (s), inertial frame.

    Its centre's velocity (3,) m/s, angular velocity (3,) rad/s, handle (3,) m (the grasp
    point less the centre) and rotation (3, 3) from its axes at ``t = 0``. A
    :class:`MovingTarget` turns as :meth:`MovingTarget.attitude` says; any other target is
    a body that does not turn, its grasp point at its centre.
    """
    if not isinstance(target, MovingTarget):
        target = as_target(target)
        return (np.asarray(target.velocity(t), dtype=float), np.zeros(3), np.zeros(3),
                np.eye(3))
    R, w = target.attitude(float(t))
    h = R @ target.handle
    return target.velocity(float(t)) - np.cross(w, h), w, h, R


def moves(target) -> bool:
    """Whether ``target`` moves (a :class:`Target` or a point (3,) m).

    A :class:`FixedTarget` or a bare point does not, a :class:`MovingTarget` says, and any
    other object with ``position(t)`` is taken to: it is evaluated at every time.
    """
    return bool(getattr(as_target(target), "moving", True))


def as_target(target) -> Target:
    """A :class:`Target` as it is, or a point (3,) m as a :class:`FixedTarget`."""
    if hasattr(target, "position"):
        return target
    return FixedTarget(np.asarray(target, dtype=float))


def moving_target(model: FloatingBaseModel, initial: State, point: np.ndarray, *,
                  velocity=None, orbit_rate: float = 0.0, handle=None, spin=None,
                  inertia=None, name: str = "strategy") -> Target:
    """The target of a scenario: ``point`` (3,) m at ``t = 0``, moving as given.

    ``velocity``, ``handle`` (``[x, y]`` on a planar model), ``spin`` (3,) and ``inertia``
    (3,) as the attributes of :class:`MovingTarget`; the Hill frame's origin is
    ``initial``'s centre of mass. Without any motion a :class:`FixedTarget`.

    Raises
    ------
    ShapeError
        A wrong size or a non-finite value.
    PlanningError
        A planar model's target motion that leaves its plane.
    """
    v = np.zeros(3) if velocity is None else target_vector(model, velocity,
                                                            name=f"{name}.target_velocity")
    h = np.zeros(3) if handle is None else target_vector(model, handle,
                                                          name=f"{name}.target_handle")
    w = np.zeros(3) if spin is None else as_vector(spin, 3, f"{name}.target_spin")
    if not np.isfinite(orbit_rate) or orbit_rate < 0:
        raise ShapeError(f"{name}.target_orbit_rate: must be finite and >= 0, not {orbit_rate}")
    if model.kind == PLANAR and np.any(w[:2]):
        raise PlanningError(f"{name}.target_spin: a planar model's target spins about z only")
    moments = None if inertia is None else as_vector(inertia, 3, f"{name}.target_inertia")
    target = MovingTarget(point, v, float(orbit_rate), h, w, center_of_mass(model, initial),
                          moments)
    return target if target.moving else FixedTarget(point)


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

    The reach is :meth:`~reactionless.model.FloatingBaseModel.reach_bound` (the distances
    between consecutive joint origins and the end-effector along the chain from the first
    joint, and any prismatic joint's travel: an upper bound) from the first joint where
    the arm starts.
    """
    points = model.chain_points(initial)
    if not len(points):
        return
    reach = model.reach_bound(initial)
    dist = float(np.linalg.norm(target - points[0]))
    if dist > reach + 1e-9:
        raise PlanningError(f"target {np.round(target, 4).tolist()} m is {dist:.3f} m from the "
                            f"first joint, beyond the arm's reach of {reach:.3f} m")


def ee_distance(result: SimulationResult, target) -> np.ndarray:
    """Distance (N,) m from the end-effector to ``target`` at every sample, at its time.

    ``target``: a :class:`Target` or a point (3,) m.
    """
    return np.linalg.norm(result.ee_position - as_target(target).position(result.t), axis=1)


def capture_sample(result: SimulationResult, target, tolerance: float, *,
                   distance: np.ndarray | None = None) -> int | None:
    """The first sample of ``result`` within ``tolerance`` m of ``target``, or None.

    ``distance``: :func:`ee_distance` of the two when the caller has it.
    """
    d = ee_distance(result, target) if distance is None else distance
    inside = np.nonzero(d <= tolerance * (1 + 1e-9))[0]
    return int(inside[0]) if len(inside) else None


def target_metrics(result: SimulationResult, target, tolerance: float) -> dict:
    """``captured``, ``capture_time_s``, ``final_position_error_m``, ``min_position_error_m``.

    ``target_m`` is the target's position at the run's start (the target point for a
    fixed one). A moving target adds ``target_moving``, ``target_final_m`` (its position
    at the run's last sample), ``target_at_capture_m`` and ``capture_relative_speed_m_s``
    (the end-effector's speed relative to the grasp point at capture: what the grasp must
    absorb), and its motion's settings (:meth:`MovingTarget.describe`).
    """
    target = as_target(target)
    d = ee_distance(result, target)
    first = capture_sample(result, target, tolerance, distance=d)
    out = {"captured": first is not None,
           "capture_time_s": float(result.t[first]) if first is not None else None,
           "final_position_error_m": float(d[-1]), "min_position_error_m": float(d.min()),
           "capture_tolerance_m": tolerance,
           "target_m": target.position(float(result.t[0])).tolist()}
    if moves(target):
        out.update(target_moving=True, **getattr(target, "describe", dict)(),
                   target_final_m=target.position(float(result.t[-1])).tolist(),
                   target_at_capture_m=None, capture_relative_speed_m_s=None)
        if first is not None:
            k = first
            t = float(result.t[k])
            v = end_effector_velocity(result.model, result.state(k)) - target.velocity(t)
            out.update(target_at_capture_m=target.position(t).tolist(),
                       capture_relative_speed_m_s=float(np.linalg.norm(v)))
    return out


def capture_condition(model: FloatingBaseModel, target, tolerance: float):
    """Stop condition ``(t, state) -> distance - tolerance`` for :func:`simulate`.

    ``target``: a :class:`Target` (its position at each time) or a point (3,) m.
    """
    pm, data, fid = model.pin_model, model.create_data(), model.ee_frame_id
    target = as_target(target)
    point = None if moves(target) else target.position(0.0)

    def of_configuration(t: float, qp: np.ndarray) -> float:
        """The same on a Pinocchio configuration (unit quaternion): no State on the way."""
        pin.framesForwardKinematics(pm, data, qp)
        goal = point if point is not None else target.position(t)
        return float(np.linalg.norm(data.oMf[fid].translation - goal)) - tolerance

    def condition(t: float, state: State) -> float:
        return of_configuration(t, model.to_pinocchio(state)[0])

    condition.of_configuration = of_configuration  # simulate's fast path for events
    return condition
