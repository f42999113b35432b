"""Plain test oracles for the ODE right-hand sides, the reference spline and whole runs.

The obvious implementations, written once and slowly, that the package's right-hand sides
(:class:`~reactionless.simulation.ForwardSystem`,
:class:`~reactionless.simulation.PrescribedSystem`,
:class:`~reactionless.planning.batch.BatchForwardSystem`), its reference spline and its
recording are checked against (tests/test_system_oracles.py): a rotation matrix from
Pinocchio, the quaternion rate written out, the cubic Hermite formula, a sample-by-sample
recording, and scipy's public ``solve_ivp`` (DOP853) for whole runs.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

from reactionless.dynamics.kinematics import _LWA, task_rows
from reactionless.math import cubic_hermite
from reactionless.model.robot import SPATIAL, FloatingBaseModel
from reactionless.simulation import IntegratorSettings, SimulationResult, integrate
from reactionless.simulation.integrators import NonFiniteState
from reactionless.simulation.result import SERIES
from reactionless.simulation.simulate import output_times


def quaternion_rate(quat: np.ndarray, omega_local: np.ndarray) -> np.ndarray:
    """``0.5 quat * [omega; 0]`` (4,) of a scalar-last quaternion, body-local omega (3,)."""
    x, y, z, w = quat
    ox, oy, oz = omega_local
    return 0.5 * np.array([
        w * ox + y * oz - z * oy,
        w * oy + z * ox - x * oz,
        w * oz + x * oy - y * ox,
        -x * ox - y * oy - z * oz,
    ])


def unit_configuration(model: FloatingBaseModel, qp: np.ndarray) -> np.ndarray:
    """A copy of a Pinocchio configuration (nq,) with a unit base quaternion."""
    qp = np.array(qp, dtype=float)
    if model.kind == SPATIAL:
        qp[3:7] /= np.linalg.norm(qp[3:7])
    return qp


def configuration_rate(model: FloatingBaseModel, qp: np.ndarray, vp: np.ndarray
                       ) -> np.ndarray:
    """``qdot`` (nq,) from ``vp`` (nv,): ``R v``, the quaternion rate, the joint rates."""
    if model.kind != SPATIAL:
        return np.array(vp, dtype=float)
    R = pin.Quaternion(qp[3:7]).matrix()
    return np.concatenate([R @ vp[:3], quaternion_rate(qp[3:7], vp[3:6]), vp[6:]])


def external_forces(system, qp: np.ndarray) -> np.ndarray:
    """Generalized forces (nv,) of a ForwardSystem's constant wrenches at ``qp``."""
    model = system.model
    f = np.zeros(model.pin_model.nv)
    if system.base_wrench is not None:
        if model.kind == SPATIAL:
            R = pin.Quaternion(qp[3:7]).matrix()
            f[:6] = np.concatenate([R.T @ system.base_wrench[:3], R.T @ system.base_wrench[3:]])
        else:
            f[:3] = system.base_wrench
    if system.ee_wrench is not None:
        J = pin.computeFrameJacobian(model.pin_model, system.data, qp, model.ee_frame_id,
                                     _LWA)
        f += J.T @ system.ee_wrench
    return f


def forward_rhs(system, t: float, y: np.ndarray) -> np.ndarray:
    """``ydot`` (nq + nv,) of a :class:`ForwardSystem`: its controller, eq. (1) by ABA."""
    model = system.model
    nq, nb = model.pin_model.nq, model.nb
    qp = unit_configuration(model, y[:nq])
    vp = y[nq:]
    f = np.zeros(model.pin_model.nv)
    f[nb:] = system.controller(t, y[model.nq_base : nq], y[nq + nb :])
    f = f + external_forces(system, qp)
    a = pin.aba(model.pin_model, system.data, qp, vp, f)
    out = np.concatenate([configuration_rate(model, qp, vp), a])
    if not np.all(np.isfinite(out)):
        raise NonFiniteState(f"non-finite state derivative at t = {t:.6g} s")
    return out


def prescribed_accelerations(model: FloatingBaseModel, profile, t: float, y: np.ndarray):
    """Pinocchio ``(qp, vp)`` and the base acceleration (nb,), torques (n,) of eq. (1)'s
    base rows with no base wrench, for the joints following ``profile`` at ``t``."""
    nqb, nb = model.nq_base, model.nb
    q, qd, qdd = profile(t)
    qp = unit_configuration(model, np.concatenate([y[:nqb], q]))
    vp = np.concatenate([y[nqb:], qd])
    data = model.create_data()
    M = pin.crba(model.pin_model, data, qp)
    M = np.triu(M) + np.triu(M, 1).T
    c = pin.nonLinearEffects(model.pin_model, data, qp, vp)
    a_b = np.linalg.solve(M[:nb, :nb], -(M[:nb, nb:] @ qdd + c[:nb]))
    tau = M[nb:, :nb] @ a_b + M[nb:, nb:] @ qdd + c[nb:]
    return qp, vp, a_b, tau


def prescribed_rhs(model: FloatingBaseModel, profile, t: float, y: np.ndarray) -> np.ndarray:
    """``ydot`` of a :class:`PrescribedSystem`'s base state ``[q_base, v_base]``."""
    qp, vp, a_b, _ = prescribed_accelerations(model, profile, t, y)
    return np.concatenate([configuration_rate(model, qp, vp)[: model.nq_base], a_b])


def reference_joint(ref, t: float) -> tuple[np.ndarray, np.ndarray]:
    """``(q_d, qd_d)`` of a Reference at ``t``: the cubic Hermite formula, held outside.

    At the last knot itself its angles and rates; at rest only after it.
    """
    na, knots = ref.kin.na, ref.t
    if t > knots[-1]:
        return ref.y[-1, na:].copy(), np.zeros(ref.y.shape[1] - na)
    if t <= knots[0]:
        return ref.y[0, na:].copy(), ref.yd[0, na:].copy()
    k = min(int(np.searchsorted(knots, t, side="right")), len(knots) - 1) - 1
    y, yd = ref.y, ref.yd
    return cubic_hermite(knots[k], y[k, na:], yd[k, na:], knots[k + 1], y[k + 1, na:],
                         yd[k + 1, na:], t)


def terminal_events(events) -> list:
    """``solve_ivp`` event functions of ``(t, y) -> float`` callables, each terminal."""
    wrapped = []
    for ev in events:
        def f(t, y, ev=ev):
            return ev(t, y)
        f.terminal = True
        wrapped.append(f)
    return wrapped


def dop853(rhs, y0, t_out, *, rtol, atol, events=(), breakpoints=()):
    """``solve_ivp(method="DOP853")`` sampled at ``t_out``, restarted at ``breakpoints``.

    Returns ``(t, Y, event)``: times (N,), states (N, dim), the index of the terminal event
    that fired (its time is the last sample) or None.
    """
    wrapped = terminal_events(events)
    edges = [t_out[0], *sorted(b for b in breakpoints if t_out[0] < b < t_out[-1]),
             t_out[-1]]
    ts, ys, y = [t_out[:1]], [np.asarray(y0, float)[None]], np.asarray(y0, float)
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        inner = t_out[(t_out > a) & (t_out <= b)]
        sol = solve_ivp(rhs, (a, b), y, method="DOP853", t_eval=np.concatenate([[a], inner]),
                        rtol=rtol, atol=atol, events=wrapped or None)
        ts.append(sol.t[1:])
        ys.append(sol.y.T[1:])
        if sol.status == 1:
            k = next(i for i, te in enumerate(sol.t_events) if len(te))
            ts.append(sol.t_events[k][:1])
            ys.append(sol.y_events[k][:1])
            return np.concatenate(ts), np.concatenate(ys), k
        assert sol.status == 0, sol.message
        y = sol.y[:, -1]
    return np.concatenate(ts), np.concatenate(ys), None


def record(model: FloatingBaseModel, t, Q, V, tau, **kw) -> SimulationResult:
    """The per-sample recording of Pinocchio samples (N, nq), (N, nv), the plain way.

    Every series is computed state by state (``from_pinocchio``, forward kinematics and
    the centroidal map per sample) and put in the result's caches, so the result's series
    and metrics are the plain ones.
    """
    Q = np.asarray(Q, dtype=float).reshape(len(t), -1)
    V = np.asarray(V, dtype=float).reshape(len(t), -1)
    run = SimulationResult(model, np.asarray(t, dtype=float), Q, V, np.asarray(tau), **kw)
    pm, data, nb = model.pin_model, model.create_data(), model.nb
    rows = model.angular_rows
    mixed = {name: [] for name in ("base_position", "base_quaternion", "base_linear_velocity",
                                   "base_angular_velocity", "q", "qd")}
    derived = {name: [] for name in ("ee_position", "linear_momentum", "angular_momentum",
                                     "coupling_momentum", "joint_linear_momentum")}
    for qp, vp in zip(Q, V, strict=True):
        s = model.from_pinocchio(unit_configuration(model, qp), vp)
        for name in mixed:
            mixed[name].append(getattr(s, name))
        qn, vn = model.to_pinocchio(s)
        pin.forwardKinematics(pm, data, qn, vn)
        pin.updateFramePlacements(pm, data)
        Ag = pin.computeCentroidalMap(pm, data, qn) @ model.velocity_map(qn).T
        twist = np.concatenate([s.base_linear_velocity, s.base_angular_velocity])
        h = Ag @ np.concatenate([twist[task_rows(model)], s.qd])
        coupling = np.zeros(3)
        coupling[rows - 3] = Ag[rows, nb:] @ s.qd
        derived["ee_position"].append(data.oMf[model.ee_frame_id].translation.copy())
        derived["linear_momentum"].append(h[:3])
        derived["angular_momentum"].append(h[3:])
        derived["coupling_momentum"].append(coupling)
        derived["joint_linear_momentum"].append(Ag[:3, nb:] @ s.qd)
    N = len(Q)
    run.__dict__["_mixed"] = {k: np.array(v).reshape(N, -1) for k, v in mixed.items()}
    run.__dict__["_derived"] = {k: np.array(v).reshape(N, -1) for k, v in derived.items()}
    return run


def forward_run(model: FloatingBaseModel, initial, controller, *, duration: float,
                integrator: IntegratorSettings | None = None, output_dt: float = 0.01,
                t0: float = 0.0, stop_conditions=(), stop_statuses=()) -> SimulationResult:
    """A closed-loop run the plain way: :func:`forward_rhs`, events on :class:`State`s,
    DOP853 by ``solve_ivp`` (RK4 by the package's fixed-step loop), per-sample recording."""
    from reactionless.simulation import ForwardSystem

    integrator = integrator or IntegratorSettings()
    system = ForwardSystem(model, controller)
    nq = model.pin_model.nq
    qp, vp = model.to_pinocchio(initial)
    y0 = np.concatenate([qp, vp])
    t_out = output_times(t0, duration, output_dt)

    def rhs(t, y):
        return forward_rhs(system, t, y)

    events = [lambda t, y, c=c: c(t, model.from_pinocchio(unit_configuration(model, y[:nq]),
                                                          y[nq:]))
              for c in stop_conditions]
    status = "completed"
    if integrator.method == "rk4":
        traj = integrate(rhs, y0, t_out, integrator, events=events,
                         project=lambda y: np.concatenate([unit_configuration(model, y[:nq]),
                                                           y[nq:]]))
        t, Y = traj.t, traj.y
        if traj.status == "event":
            status = list(stop_statuses)[traj.event_index]
    else:
        t, Y, event = dop853(rhs, y0, t_out, rtol=integrator.rtol, atol=integrator.atol,
                             events=events)
        if event is not None:
            status = list(stop_statuses)[event]
    tau = [controller(tk, y[model.nq_base : nq], y[nq + model.nb :])
           for tk, y in zip(t, Y, strict=True)]
    return record(model, t, Y[:, :nq], Y[:, nq:], tau, status=status)


def prescribed_run(model: FloatingBaseModel, initial, profile, *, duration: float,
                   rtol: float = 1e-10, atol: float = 1e-10, output_dt: float = 0.01,
                   breakpoints=()) -> SimulationResult:
    """A prescribed-motion run the plain way (:func:`prescribed_rhs`, ``solve_ivp``)."""
    q0, qd0, _ = profile(0.0)
    qp, vp = model.to_pinocchio(initial.replace(q=np.asarray(q0, float),
                                                qd=np.asarray(qd0, float)))
    y0 = np.concatenate([qp[: model.nq_base], vp[: model.nb]])
    t, Y, _ = dop853(lambda t, y: prescribed_rhs(model, profile, t, y), y0,
                     output_times(0.0, duration, output_dt), rtol=rtol, atol=atol,
                     breakpoints=breakpoints)
    parts = [prescribed_accelerations(model, profile, tk, y) for tk, y in zip(t, Y, strict=True)]
    return record(model, t, [p[0] for p in parts], [p[1] for p in parts],
                  [p[3] for p in parts])


def series_gap(a, b) -> float:
    """Largest absolute difference over every recorded series, relative to its scale."""
    worst = 0.0
    for name in ("t", *SERIES):
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        scale = max(1.0, float(np.max(np.abs(y)))) if y.size else 1.0
        worst = max(worst, float(np.max(np.abs(x - y))) / scale if y.size else 0.0)
    return worst
