"""After the grasp: the arm absorbs the captured target's momentum.

The target is welded to the end-effector (:func:`~reactionless.dynamics.impact.weld_impact`:
the gripper holds it rigidly), and the system of satellite, arm and target is free: its
linear momentum and its angular momentum ``L_G`` about its centre of mass are what the
satellite and the target brought, and no internal torque changes them. The arm cannot
make them vanish; what it can do is stop moving relative to the base, so that the three
bodies turn as one. Then the stack's angular velocity is fixed by the momentum alone::

    omega_lock = I_G(q)^-1 L_G                    (I_G the composite inertia about the CoM)

(:func:`locked_angular_velocity`; about z with ``I_zz`` on a planar model). Where the arm
comes to rest decides ``I_G``, and so how fast the stack turns.

The law (:func:`absorb`) holds the joints at the configuration of the grasp with the
computed-torque law of :mod:`reactionless.control.computed_torque` in its plain form (the
base free, not kept still: the momentum has to go somewhere): joint accelerations
``-Kd qd - Kp (q - q_grasp)`` with ``Kp = w^2``, ``Kd = 2 w`` (critically damped at
``w`` = ``frequency`` rad/s), so that without torque limits each joint's motion after the
grasp is the closed form ``q(t) - q_grasp = qd+ t exp(-w t)`` (``qd+`` the joint rates just
after the impact). A gentler ``w`` asks for smaller torques and lets the arm swing farther.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from reactionless.control.computed_torque import ComputedTorqueController
from reactionless.control.saturation import saturation_summary
from reactionless.metrics.core import attitude_change
from reactionless.model.robot import PLANAR, FloatingBaseModel, State
from reactionless.simulation import IntegratorSettings, SimulationResult, simulate

#: Natural frequency of the joints' critically damped hold, rad/s.
DEFAULT_ABSORB_FREQUENCY = 2.0
#: Joint rate below which the arm has come to rest relative to the base, rad/s.
SETTLED_RATE = 1e-3
#: The keys of :func:`absorption_metrics`.
ABSORPTION_METRICS = (
    "absorb_status", "absorb_duration_s", "absorb_settle_time_s",
    "absorb_final_joint_rate_rad_s", "absorb_max_torque_nm", "absorb_base_attitude_change_rad",
    "absorb_base_angular_velocity_rad_s", "locked_angular_velocity_rad_s",
    "absorb_torque_saturated", "absorb_saturated_time_s")


def locked_angular_velocity(model: FloatingBaseModel, state: State) -> np.ndarray:
    """``I_G^-1 L_G`` (3,) rad/s, inertial frame: the stack's spin once its joints stop.

    ``I_G`` is the composite rigid-body inertia about the system's centre of mass at
    ``state``'s configuration, ``L_G`` the angular momentum about it (Pinocchio's
    ``ccrba``). A planar model turns about z: ``[0, 0, L_z / I_zz]``.
    """
    qp, vp = model.to_pinocchio(state)
    data = model.create_data()
    pin.ccrba(model.pin_model, data, qp, vp)
    inertia, L = data.Ig.inertia, data.hg.angular
    if model.kind == PLANAR:
        return np.array([0.0, 0.0, L[2] / inertia[2, 2]])
    return np.linalg.solve(inertia, L)


def absorb(model: FloatingBaseModel, state: State, *, duration: float,
           frequency: float = DEFAULT_ABSORB_FREQUENCY, t0: float = 0.0,
           output_dt: float = 0.01, max_torque: np.ndarray | None = None,
           integrator: IntegratorSettings | None = None) -> SimulationResult:
    """Hold the joints where they are in ``state`` while the system's momentum settles.

    Parameters
    ----------
    model : FloatingBaseModel
        The robot with the target welded on (:attr:`WeldImpact.model
        <reactionless.dynamics.impact.WeldImpact.model>`).
    state : State
        The state just after the grasp (any momentum), at ``t0`` (s).
    duration : float
        Simulated time, s.
    frequency : float
        ``w`` of the module docstring, rad/s (> 0).
    output_dt : float
        Sampling interval, s.
    max_torque : ndarray (n,), optional
        Torque limits, N m (the torques are clipped to them; the closed form then holds
        only while none is reached).
    integrator : IntegratorSettings, optional

    Returns
    -------
    SimulationResult
        Of ``model``, its settings naming the law and ``frequency``.
    """
    hold, rest = np.array(state.q, dtype=float), np.zeros(model.n)

    def reference(t):
        return hold, rest, rest

    limits = None if max_torque is None else np.asarray(max_torque, dtype=float)
    law = ComputedTorqueController(model, reference, kp=frequency ** 2, kd=2.0 * frequency,
                                   max_torque=limits, reactionless=False)
    return simulate(model, state, duration=duration, controller=law, t0=t0,
                    output_dt=output_dt, integrator=integrator,
                    settings={"absorption": {
                        "law": "computed-torque hold", "frequency_rad_s": float(frequency),
                        "max_torque_nm": None if limits is None else limits.tolist()}})


def absorption_metrics(result: SimulationResult) -> dict:
    """What the hold of :func:`absorb` did, from its run ``result``.

    ``absorb_settle_time_s``: time from the run's start until every joint rate stays below
    :data:`SETTLED_RATE` (None if it does not by the end); ``absorb_final_joint_rate_rad_s``
    (largest at the end); ``absorb_max_torque_nm``; ``absorb_base_attitude_change_rad`` (the
    base's largest turn during the run); ``absorb_base_angular_velocity_rad_s`` (norm at the
    end) and ``locked_angular_velocity_rad_s`` (norm of :func:`locked_angular_velocity` at
    the end, what the base's tends to); ``absorb_status``.
    """
    rates = np.abs(result.qd).max(axis=1)
    moving = np.nonzero(rates >= SETTLED_RATE)[0]
    if len(moving) == 0:
        settle = 0.0
    elif moving[-1] == len(rates) - 1:
        settle = None
    else:
        settle = float(result.t[moving[-1] + 1] - result.t[0])
    final = result.final_state
    limits = result.settings.get("absorption", {}).get("max_torque_nm")
    saturation = saturation_summary(result.t, result.tau,
                                    None if limits is None else np.asarray(limits))
    return {
        "absorb_status": result.status,
        "absorb_duration_s": float(result.t[-1] - result.t[0]),
        "absorb_settle_time_s": settle,
        "absorb_final_joint_rate_rad_s": float(rates[-1]),
        "absorb_max_torque_nm": float(np.abs(result.tau).max()) if result.tau.size else 0.0,
        "absorb_base_attitude_change_rad": attitude_change(result.base_quaternion),
        "absorb_base_angular_velocity_rad_s": float(
            np.linalg.norm(final.base_angular_velocity)),
        "locked_angular_velocity_rad_s": float(
            np.linalg.norm(locked_angular_velocity(result.model, final))),
        "absorb_torque_saturated": saturation["torque_saturated"],
        "absorb_saturated_time_s": saturation["saturated_time_s"],
    }
