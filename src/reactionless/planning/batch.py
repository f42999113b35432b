"""HDC candidates evolved side by side: all the primitives of a window in one run.

Algorithm 1 evolves every primitive from the same state over the same window. As the lanes
of :func:`~reactionless.simulation.lanes.integrate_lanes`, the candidates share one call per
stage (one vectorised spline evaluation for the PD laws, one ``abaInParallel`` for the
articulated-body passes) while each lane keeps its own step size.

The kinematic references of the primitives are integrated the same way
(:func:`stacked_references`). The stacked run is a *screen*: it ranks the candidates
(closest approach ``t*`` of each); the contenders are then evolved alone by
:meth:`~reactionless.planning.hdc.Window.evolve`, so the recorded run is exactly the one
the candidate-by-candidate path records.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from reactionless.control import pd_torques, saturate
from reactionless.dynamics import equations_of_motion, primitive_joint_rates
from reactionless.dynamics.eom import free_floating_joint_inertia
from reactionless.model.robot import SPATIAL, FloatingBaseModel, State
from reactionless.planning.common import joint_limit_event
from reactionless.planning.kinematics import ZeroMomentumKinematics
from reactionless.planning.primitives import (
    AT_REST,
    BLEND_TIME,
    Primitive,
    blend_breakpoints,
    blend_weight,
    degenerate_margins,
    primitive_reference,
)
from reactionless.planning.reference import (
    REFERENCE_ATOL,
    REFERENCE_RTOL,
    Reference,
    knot_times,
    spline_values,
)
from reactionless.simulation import IntegratorSettings, SimulationResult, output_times
from reactionless.simulation.integrators import NonFiniteState
from reactionless.simulation.lanes import LaneStepTooSmall, integrate_lanes, integrate_lanes_stiff
from reactionless.simulation.system import configuration_rate, renormalised

#: Fewest candidates worth stacking.
MIN_BATCH = 2
#: A side-by-side reference lane stops where its primitive's null direction ``|c|`` falls
#: to this fraction of its size at the start (its lone reference, with the stop event at
#: :data:`~reactionless.planning.primitives.DEGENERATE_FRACTION`, then takes it on): near
#: a degeneracy a lane needs several times the steps of all the others together.
EARLY_DEGENERATE_FRACTION = 0.1
#: Threads of ``abaInParallel`` for the side-by-side candidates (benchmarks/PROFILES.md).
LANE_THREADS = 1


#: A screen integrates its lanes with BDF (:func:`~reactionless.simulation.lanes.
#: integrate_lanes_stiff`) when the PD loop's fastest decay rate times the window exceeds
#: this; below, with DOP853 side by side: its steps are held by stability at about 5 / rate,
#: about 2.4 * rate * window evaluations per lane against a few hundred for BDF.
STIFF_SPAN = 500.0


def fastest_pd_rate(model: FloatingBaseModel, state: State, kd) -> float:
    """Largest decay rate (1/s) of the PD loop (14) about ``state``, base free.

    The eigenvalues of ``S^-1 Kd``, with ``S = H_m - H_bm^T H_b^-1 H_bm`` (n, n) the
    joint-space inertia of the free-floating system (eq. 1) and ``Kd`` (N m s/rad) the
    derivative gains: the fast, overdamped modes of the linearised closed loop.
    """
    S = free_floating_joint_inertia(equations_of_motion(model, state))
    Kd = np.diag(np.broadcast_to(np.asarray(kd, dtype=float), (model.n,)))
    return float(np.max(np.abs(np.linalg.eigvals(np.linalg.solve(S, Kd)))))


class BatchForwardSystem:
    """The closed-loop ODE of ``B`` candidates tracking their references with PD (14).

    Lane ``b`` is :class:`ForwardSystem`'s vector ``[q, v]`` (Pinocchio coordinates) of
    candidate ``b``. All references must share their knot times (HDC's windows do).

    Parameters
    ----------
    model : FloatingBaseModel
    references : list of Reference
    kp, kd : float or ndarray (n,)
    threads : int
        Threads of ``abaInParallel``.
    max_torque : ndarray (n,) or None
        Torque limits, N m, as the lone runs' (:class:`~reactionless.control.PDController`).
    """

    def __init__(self, model: FloatingBaseModel, references, kp, kd, *, threads: int = 1,
                 max_torque: np.ndarray | None = None):
        self.model, self.pm, self.B = model, model.pin_model, len(references)
        self.nq, self.nv = self.pm.nq, self.pm.nv
        self.nx = self.nq + self.nv
        self.nb, self.nqb, self.n = model.nb, model.nq_base, model.n
        self.spatial = model.kind == SPATIAL
        self.kp, self.kd = np.asarray(kp, dtype=float), np.asarray(kd, dtype=float)
        self.max_torque = max_torque
        knots = max((r.t for r in references), key=len)
        if len(knots) < 2:
            raise ValueError("batched references need two knots or more")
        N = len(knots)
        self.knot_array = np.asarray(knots, dtype=float)
        # Lane b's spline: coefficients[b] (N - 1, 4, 2n) on the shared knots. A reference
        # that ended early (a degenerate primitive) has the shared knots up to its end, then
        # its own last knot (its last interval's cubic starts at a shared knot); it is held
        # from its end on (t_end).
        self.t_end = np.empty(self.B)
        self.coefficients = np.zeros((self.B, N - 1, 4, 2 * model.n))
        for b, r in enumerate(references):
            m = len(r.t)
            if not (np.array_equal(r.t[:-1], knots[: m - 1]) and r.t[-1] <= knots[m - 1]):
                raise ValueError("batched references must share their knot times")
            self.t_end[b] = r.t[-1]
            if m >= 2:
                self.coefficients[b, : m - 1] = r.coefficients
        self.start = np.stack([r.hold_start for r in references])
        self.end = np.stack([r.hold_end for r in references])
        self.threads = threads
        self.pool = pin.ModelPool(self.pm, threads)

    def references_at(self, t: np.ndarray, lanes: np.ndarray) -> np.ndarray:
        """``[q_d, qd_d]`` (L, 2n) of candidates ``lanes`` (L,) at their times ``t`` (L,) s.

        :meth:`Reference.joint` of each lane's reference (:func:`spline_values`).
        """
        return spline_values(self.knot_array, self.coefficients, t, start=self.start,
                             end=self.end, t_end=self.t_end, lanes=lanes)

    def torques(self, t: np.ndarray, Y: np.ndarray, lanes: np.ndarray) -> np.ndarray:
        """PD torques (14), (L, n), of candidates ``lanes`` at times ``t`` (L,), states (L, nx)."""
        return self.tracking_torques(self.references_at(t, lanes), Y)

    def tracking_torques(self, ref: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """PD torques (14), (..., n), for references ``[q_d, qd_d]`` (..., 2n), states (..., nx)."""
        n, nq, nqb, nb = self.n, self.nq, self.nqb, self.nb
        return saturate(pd_torques(self.kp, self.kd, ref[..., :n], ref[..., n:],
                                   Y[..., nqb:nq], Y[..., nq + nb :]), self.max_torque)

    def __call__(self, t: np.ndarray, Y: np.ndarray, lanes: np.ndarray) -> np.ndarray:
        """``Ydot`` (L, nx) of candidates ``lanes`` (L,) at times ``t`` (L,), states (L, nx).

        :class:`ForwardSystem`'s right-hand side lane by lane (the signature of
        :func:`~reactionless.simulation.lanes.integrate_lanes`).
        """
        nq, nb = self.nq, self.nb
        Q = renormalised(Y[:, :nq]) if self.spatial else Y[:, :nq]
        V = Y[:, nq:]
        f = np.zeros((self.nv, len(lanes)))
        f[nb:] = self.torques(t, Y, lanes).T
        acc = np.zeros((self.nv, len(lanes)))
        pin.abaInParallel(self.threads, self.pool, np.ascontiguousarray(Q.T),
                          np.ascontiguousarray(V.T), f, acc)
        out = np.empty_like(Y)
        out[:, nq:] = acc.T
        configuration_rate(Q, V, spatial=self.spatial, out=out)
        if not math.isfinite(out.sum()) and not np.all(np.isfinite(out)):
            raise NonFiniteState(f"non-finite state derivative at t = {float(t.max()):.6g} s")
        return out


class StackedPrimitiveLaw:
    """The zero-momentum reference ODE of many primitives, side by side (eq. 3, 12-13).

    Lane ``k`` moves along ``prims[k]``: ``ydot = [attitude rate, primitive_rates(H~bm, p,
    speed)]``, the law of :func:`~reactionless.planning.hdc.primitive_reference`, for every
    lane at once (the signature of :func:`~reactionless.simulation.lanes.integrate_lanes`;
    the law does not depend on time).
    """

    def __init__(self, kin: ZeroMomentumKinematics, prims: list[Primitive], speed: float,
                 *, blend_from: Primitive | None = None, t0: float = 0.0,
                 limit=None):
        self.kin = kin
        self.limit = limit  # a joint_limit_event's function, or None
        self.P = len(prims)
        self.joints = np.array([p.joints for p in prims], dtype=int)
        self.signs = np.array([p.sign for p in prims], dtype=float)
        self.speed = speed
        self.blend_from, self.t0 = blend_from, t0
        self.start_size = None  # |c| of each lane at the start, for margins' early stop
        if blend_from is not None:  # lanes of the previous primitive itself do not blend
            self.blending = np.array([p != blend_from for p in prims])

    def __call__(self, t: np.ndarray, Y: np.ndarray, lanes: np.ndarray) -> np.ndarray:
        """``Ydot`` (L, na + n) at reference vectors ``Y`` (L, na + n) of lanes (L,).

        With ``blend_from``: the rates of :func:`~reactionless.planning.primitives.
        primitive_reference`'s blend, lane by lane.
        """
        kin = self.kin
        terms = kin.terms(Y, jacobian=False)
        qd = primitive_joint_rates(terms.Hbm, self.joints[lanes], self.signs[lanes], self.speed)
        prev = self.blend_from
        if prev is not None and float(np.min(t)) < self.t0 + BLEND_TIME:
            L = len(lanes)
            w = np.where(self.blending[lanes], blend_weight(t, self.t0, BLEND_TIME), 1.0)
            qd0 = (np.zeros_like(qd) if prev == AT_REST else
                   primitive_joint_rates(terms.Hbm, np.tile(prev.joints, (L, 1)),
                                         np.full(L, float(prev.sign)), self.speed))
            qd = w[:, None] * qd + (1.0 - w)[:, None] * qd0
        out = kin.rate(Y, qd, terms)
        if not math.isfinite(out.sum()):
            raise NonFiniteState("non-finite reference rate")
        return out

    def margins(self, t: np.ndarray, Y: np.ndarray, lanes: np.ndarray) -> np.ndarray:
        """:func:`~reactionless.planning.primitives.degenerate_margin` (L,) of the lanes.

        Or, where smaller (only the sign matters), ``|c|`` less
        :data:`EARLY_DEGENERATE_FRACTION` of its size at the start (a lane is stopped well
        before its primitive degenerates, where its steps start to shrink: the lone run
        with its stop event that follows takes it to the end anyway), or the distance to a
        joint limit, rad.
        """
        Hbm = self.kin.coupling(Y)
        joints = self.joints[lanes]
        out = degenerate_margins(Hbm, joints)
        if self.start_size is not None:
            early = (degenerate_margins(Hbm, joints, fraction=0.0)
                     - EARLY_DEGENERATE_FRACTION * self.start_size[lanes])
            out = np.minimum(out, early)
        if self.limit is not None:
            out = np.minimum(out, self.limit(0.0, Y, None))
        return out


def stacked_references(kin: ZeroMomentumKinematics, state: State, t0: float, t1: float,
                       prims: list[Primitive], *, speed: float, knot_dt: float,
                       rtol: float = REFERENCE_RTOL, atol: float = REFERENCE_ATOL,
                       blend_from: Primitive | None = None) -> list[Reference] | None:
    """Every primitive's zero-momentum reference from ``state`` over [t0, t1], side by side.

    The references :func:`~reactionless.planning.primitives.primitive_reference` integrates
    one by one (same knots, same law, the law's rates at the knots), each integrated with
    its own steps by :func:`~reactionless.simulation.lanes.integrate_lanes`: equal to the
    lone references to the integration tolerance. A lane whose primitive degenerates is
    stopped there and integrated alone, with the lone reference's stop event. None if the
    run fails (a singular base block, a non-finite rate); the caller then integrates them
    one by one. ``blend_from``: the previous primitive, blended from as in
    :func:`~reactionless.planning.primitives.primitive_reference`. A lane that reaches a
    joint limit is stopped and integrated alone too.
    """
    limit = joint_limit_event(kin.model, state.q, kin.na)
    law = StackedPrimitiveLaw(kin, prims, speed, blend_from=blend_from, t0=t0,
                              limit=None if limit is None else limit[0])
    y0 = kin.initial_vector(state)
    Hbm0 = kin.coupling(y0)
    law.start_size = degenerate_margins(np.tile(Hbm0, (law.P, 1, 1)), law.joints, fraction=0.0)
    knots = knot_times(t0, t1, knot_dt)
    settings = IntegratorSettings(method="dop853", rtol=rtol, atol=atol)
    try:
        traj = integrate_lanes(law, np.tile(y0, (law.P, 1)), knots, settings, stop=law.margins,
                               breakpoints=blend_breakpoints(t0, blend_from))
        N, P, na_n = traj.Y.shape
        whole = np.nonzero(~traj.stopped)[0]
        Yd = np.full_like(traj.Y, np.nan)
        if len(whole):
            Yd[:, whole] = law(np.repeat(knots, len(whole)),
                               traj.Y[:, whole].reshape(-1, na_n),
                               np.tile(whole, N)).reshape(N, len(whole), na_n)
    except (np.linalg.LinAlgError, NonFiniteState, LaneStepTooSmall):
        return None
    return [Reference(kin, knots.copy(), traj.Y[:, k].copy(), Yd[:, k].copy(), "completed",
                      "reference reached its end") if not traj.stopped[k]
            else primitive_reference(kin.model, state, t0, t1, prims[k], speed=speed,
                                     knot_dt=knot_dt, kin=kin, rtol=rtol, atol=atol,
                                     blend_from=blend_from)
            for k in range(P)]


def screen_candidates(model: FloatingBaseModel, state: State, t0: float, t1: float,
                      references: list, *, kp, kd, integrator: IntegratorSettings,
                      max_torque: np.ndarray | None = None,
                      output_dt: float, target: np.ndarray, tolerance: float,
                      stiff: bool | None = None) -> list[SimulationResult]:
    """Evolve every reference's PD tracking from ``state`` over [t0, t1] in one run.

    Returns one :class:`SimulationResult` per candidate, sampled every ``output_dt`` like
    :func:`simulate` and ended at the first sample within ``tolerance`` of ``target``
    (status ``captured``): the stacked run has no per-candidate stop event, so a capture is
    seen at the samples (the chosen candidate is re-run alone, with its event).

    ``stiff`` chooses the integrator: BDF on all lanes (True), DOP853 lane by lane (False:
    each lane's samples are then its lone run's), or by :data:`STIFF_SPAN` (None).
    """
    system = BatchForwardSystem(model, references, kp, kd, threads=LANE_THREADS,
                                max_torque=max_torque)
    qp, vp = model.to_pinocchio(state)
    Y0 = np.tile(np.concatenate([qp, vp]), (system.B, 1))
    settings = IntegratorSettings(method="dop853", rtol=integrator.rtol, atol=integrator.atol,
                                  max_step=integrator.max_step)
    t_out = output_times(t0, t1 - t0, output_dt)
    if stiff is None:
        stiff = fastest_pd_rate(model, state, kd) * (t1 - t0) > STIFF_SPAN
    try:
        traj = (integrate_lanes_stiff if stiff else integrate_lanes)(system, Y0, t_out, settings)
    except LaneStepTooSmall as exc:
        raise NonFiniteState(str(exc)) from None
    Y = renormalised(traj.Y) if system.spatial else traj.Y  # (N, B, nx)
    N = len(t_out)
    lanes = np.tile(np.arange(system.B), N)
    refs = system.references_at(np.repeat(t_out, system.B), lanes).reshape(N, system.B, -1)
    taus = system.tracking_torques(refs, Y)
    nq = system.nq
    out = []
    for b in range(system.B):
        run = SimulationResult(model, t_out, Y[:, b, :nq], Y[:, b, nq:], taus[:, b],
                               message="screened in a batch", n_rhs=int(traj.lane_rhs[b]))
        d = np.linalg.norm(run.ee_position - target, axis=1)
        inside = np.nonzero(d <= tolerance)[0]
        if len(inside):
            run = run.head(int(inside[0])).with_(status="captured")
        out.append(run)
    return out
