"""Run a closed-loop or prescribed-motion simulation and record a :class:`SimulationResult`."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from reactionless.errors import ReactionlessError
from reactionless.model.robot import FloatingBaseModel, State
from reactionless.simulation.integrators import IntegratorSettings, integrate
from reactionless.simulation.result import SimulationResult
from reactionless.simulation.system import (
    Controller,
    ForwardSystem,
    PrescribedSystem,
    renormalised,
)

#: A joint motion: ``t -> (q (n,), qd (n,), qdd (n,))``.
JointMotion = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]
#: A stopping condition: ``(t, state) -> float``; the run stops where it changes sign.
StopCondition = Callable[[float, State], float]

DEFAULT_OUTPUT_DT = 0.01


def output_times(t0: float, duration: float, output_dt: float) -> np.ndarray:
    """Sample times from ``t0`` to ``t0 + duration`` every ``output_dt`` (end included), s."""
    if not duration > 0:
        raise ReactionlessError(f"simulation duration must be positive, got {duration}")
    if not output_dt > 0:
        raise ReactionlessError(f"output_dt must be positive, got {output_dt}")
    k = int(np.floor(duration / output_dt + 1e-9))
    t = t0 + output_dt * np.arange(k + 1)
    if t[-1] < t0 + duration - 1e-9 * output_dt:
        t = np.append(t, t0 + duration)
    return t


def simulate(
    model: FloatingBaseModel,
    initial: State,
    *,
    duration: float,
    controller: Controller | None = None,
    prescribed: JointMotion | None = None,
    integrator: IntegratorSettings | None = None,
    output_dt: float = DEFAULT_OUTPUT_DT,
    t0: float = 0.0,
    base_wrench=None,
    ee_wrench=None,
    stop_conditions: Sequence[StopCondition] = (),
    stop_statuses: Sequence[str] = (),
    breakpoints: Sequence[float] = (),
    settings: dict | None = None,
) -> SimulationResult:
    """Simulate the floating-base robot from ``initial`` for ``duration`` seconds.

    Exactly one of ``controller`` (forward dynamics, eq. 1 solved for the accelerations)
    and ``prescribed`` (the joints follow a given motion, the base floats; torques from
    the free-base inverse dynamics) must be given.

    Parameters
    ----------
    model : FloatingBaseModel
    initial : State
        Initial state (mixed base velocity, inertial frame). In prescribed mode its joint
        part is replaced by the motion at ``t0``.
    duration : float
        Simulated time, s.
    controller : callable, optional
        ``(t, q, qd) -> tau`` joint torques, N m.
    prescribed : callable, optional
        ``t -> (q, qd, qdd)``.
    integrator : IntegratorSettings, optional
        Defaults to DOP853 with rtol = atol = 1e-10.
    output_dt : float
        Sampling interval of the recorded series, s.
    t0 : float
        Start time, s.
    base_wrench, ee_wrench : array_like, optional
        Constant external wrenches (see :class:`ForwardSystem`); forward mode only.
    stop_conditions : sequence of callables
        ``(t, state) -> float``; the run ends where one changes sign. A condition with an
        ``of_configuration(t, q_pinocchio)`` attribute (the same function of the Pinocchio
        configuration) is evaluated through it in forward mode.
    stop_statuses : sequence of str
        The status to report for each stop condition (default ``"stopped"``).
    breakpoints : sequence of float
        Times where the controller or motion is not smooth (for example where a profile
        ends); the integrator restarts there for accuracy.
    settings : dict, optional
        Provenance merged into ``result.settings``.

    Returns
    -------
    SimulationResult
    """
    if (controller is None) == (prescribed is None):
        raise ReactionlessError("give exactly one of controller and prescribed")
    integrator = integrator or IntegratorSettings()
    t_out = output_times(t0, duration, output_dt)
    if controller is not None:
        system = ForwardSystem(model, controller, base_wrench=base_wrench, ee_wrench=ee_wrench)
        y0 = system.initial_vector(initial)

        def to_state(y):
            return model.from_pinocchio(y[: system.nq], y[system.nq :])

        def torques(t, y):
            return system.torques(t, y)

    else:
        system = PrescribedSystem(model, prescribed)
        q0, qd0, _ = prescribed(t0)
        start = initial.replace(q=np.asarray(q0, float), qd=np.asarray(qd0, float))
        qp, vp = model.to_pinocchio(start)
        y0 = np.concatenate([qp[: model.nq_base], vp[: model.nb]])

        def to_state(y):
            qp, vp, _ = system.full(t_now[0], y)
            return model.from_pinocchio(qp, vp)

        def torques(t, y):
            return system.base_acceleration_and_torques(t, y)[1]

    t_now = [t0]

    def state_at(t, y):
        t_now[0] = t
        return to_state(y)

    events = [lambda t, y, c=c: c(t, state_at(t, y)) for c in stop_conditions]
    if controller is not None:
        # A condition that can read a Pinocchio configuration skips the State conversion.
        nq, spatial = system.nq, system.spatial

        def configuration(y):
            return renormalised(y[:nq]) if spatial else y[:nq]

        events = [(lambda t, y, c=c: c.of_configuration(t, configuration(y)))
                  if hasattr(c, "of_configuration") else ev
                  for c, ev in zip(stop_conditions, events, strict=True)]
    start_clock = time.perf_counter()
    traj = integrate(system, y0, t_out, integrator, events=events, project=system.project,
                     breakpoints=breakpoints)
    wall = time.perf_counter() - start_clock

    if controller is not None:
        Q, V = traj.y[:, : system.nq], traj.y[:, system.nq :]
    else:
        full = [system.full(t, y)[:2] for t, y in zip(traj.t, traj.y, strict=True)]
        Q = np.array([qv[0] for qv in full])
        V = np.array([qv[1] for qv in full])
    taus = np.array([torques(t, y) for t, y in zip(traj.t, traj.y, strict=True)])
    status = traj.status
    if status == "event":
        labels = list(stop_statuses) + ["stopped"] * len(stop_conditions)
        status = labels[traj.event_index]
    run_settings = {
        "model": model.name,
        "mode": "prescribed" if prescribed is not None else "forward",
        "integrator": integrator.describe(),
        "output_dt_s": output_dt,
    }
    run_settings.update(settings or {})
    return SimulationResult(model, traj.t, Q, V, taus, status=status, message=traj.message,
                            settings=run_settings, wall_time_s=wall, n_rhs=traj.n_rhs)
