"""Run a closed-loop or prescribed-motion simulation and record a :class:`SimulationResult`."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from reactionless.errors import ReactionlessError
from reactionless.model.robot import FloatingBaseModel, State
from reactionless.simulation.integrators import IntegratorSettings, integrate
from reactionless.simulation.result import SimulationResult
from reactionless.simulation.system import Controller, ForwardSystem, PrescribedSystem, renormalised

#: A joint motion: ``t -> (q (n,), qd (n,), qdd (n,))``.
JointMotion = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]
#: A stopping condition: ``(t, state) -> float``; the run stops where it changes sign.
StopCondition = Callable[[float, State], float]

DEFAULT_OUTPUT_DT = 0.01
#: Most samples a run records by default (``[simulation] max_samples``): recording, metrics
#: and CSV cost about 0.4 ms and 5 kB a sample on the paper's arm (10^5 samples: 40 s and
#: 0.5 GB; 10^7 ran out of memory).
DEFAULT_MAX_SAMPLES = 2 * 10**5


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
    progress: Callable[[float], None] | None = None,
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
    progress : callable, optional
        ``progress(fraction)``: the share of ``duration`` simulated so far, reported at
        the breakpoints (:func:`~reactionless.simulation.integrators.integrate`).

    Returns
    -------
    SimulationResult
    """
    if (controller is None) == (prescribed is None):
        raise ReactionlessError("give exactly one of controller and prescribed")
    integrator = integrator or IntegratorSettings()
    t_out = output_times(t0, duration, output_dt)
    if controller is not None:
        case = _ForwardCase(model, initial, controller, stop_conditions,
                            base_wrench=base_wrench, ee_wrench=ee_wrench)
    else:
        case = _PrescribedCase(model, initial, prescribed, stop_conditions, t0=t0)
    start_clock = time.perf_counter()
    traj = integrate(case.system, case.y0, t_out, integrator, events=case.events,
                     project=case.system.project, breakpoints=breakpoints, progress=progress)
    wall = time.perf_counter() - start_clock
    Q, V, taus = case.samples(traj.t, traj.y)
    status = traj.status
    if status == "event":
        labels = list(stop_statuses) + ["stopped"] * len(stop_conditions)
        status = labels[traj.event_index]
    run_settings = {"model": model.name, "mode": case.mode, "integrator": integrator.describe(),
                    "output_dt_s": output_dt, **(settings or {})}
    return SimulationResult(model, traj.t, Q, V, taus, status=status, message=traj.message,
                            settings=run_settings, wall_time_s=wall, n_rhs=traj.n_rhs)


class _ForwardCase:
    """Forward dynamics (eq. 1 solved for the accelerations) under a joint controller.

    The ODE vector is ``[q_pin, v_pin]``; stop conditions with ``of_configuration`` read
    the Pinocchio configuration directly (no :class:`State` conversion).
    """

    mode = "forward"

    def __init__(self, model, initial, controller, stop_conditions, *, base_wrench, ee_wrench):
        self.system = ForwardSystem(model, controller, base_wrench=base_wrench,
                                    ee_wrench=ee_wrench)
        self.y0 = self.system.initial_vector(initial)
        nq, spatial = self.system.nq, self.system.spatial

        def configuration(y):
            return renormalised(y[:nq]) if spatial else y[:nq]

        def state(y):
            return model.from_pinocchio(y[:nq], y[nq:])

        self.events = [(lambda t, y, c=c: c.of_configuration(t, configuration(y)))
                       if hasattr(c, "of_configuration") else
                       (lambda t, y, c=c: c(t, state(y))) for c in stop_conditions]

    def samples(self, t, Y):
        """Pinocchio configurations (N, nq), velocities (N, nv) and torques (N, n)."""
        nq = self.system.nq
        stacked = getattr(self.system.controller, "torques_at_states", None)
        if stacked is not None and len(t):
            Q = renormalised(Y[:, :nq]) if self.system.spatial else Y[:, :nq]
            return Y[:, :nq], Y[:, nq:], np.asarray(stacked(t, Q, Y[:, nq:]), dtype=float)
        taus = np.array([self.system.torques(tk, y) for tk, y in zip(t, Y, strict=True)])
        return Y[:, :nq], Y[:, nq:], taus


class _PrescribedCase:
    """Prescribed joint motion, the base floating (ReDySim's inverse dynamics).

    The joints follow the motion exactly; the ODE vector is the base's
    ``[q_pin_base, v_pin_base]``.
    """

    mode = "prescribed"

    def __init__(self, model, initial, motion, stop_conditions, *, t0):
        self.system = system = PrescribedSystem(model, motion)
        q0, qd0, _ = motion(t0)
        start = initial.replace(q=np.asarray(q0, float), qd=np.asarray(qd0, float))
        qp, vp = model.to_pinocchio(start)
        self.y0 = np.concatenate([qp[: model.nq_base], vp[: model.nb]])

        def state(t, y):
            qp, vp, _ = system.full(t, y)
            return model.from_pinocchio(qp, vp)

        self.events = [lambda t, y, c=c: c(t, state(t, y)) for c in stop_conditions]

    def samples(self, t, Y):
        """Pinocchio configurations (N, nq), velocities (N, nv) and torques (N, n)."""
        full = [self.system.full(tk, y)[:2] for tk, y in zip(t, Y, strict=True)]
        taus = [self.system.base_acceleration_and_torques(tk, y)[1]
                for tk, y in zip(t, Y, strict=True)]
        return (np.array([qv[0] for qv in full]), np.array([qv[1] for qv in full]),
                np.array(taus))
