"""HDC candidates evolved together: one integration of all the primitives of a window.

Algorithm 1 evolves every primitive from the same state over the same window. Evolved one
by one, each candidate pays Python's overhead per right-hand side (PD law, one Pinocchio
call, the state derivative) and per integrator step. Stacked into one ODE, the candidates
share one integrator step and one call per stage: the PD laws of all candidates are one
vectorised spline evaluation, and Pinocchio's ``abaInParallel`` runs all their
articulated-body passes in C++ (2.1 us per candidate on one thread, against about 11 us
for one :class:`~reactionless.simulation.ForwardSystem` call on the 7-DOF arm).

The stacked run is a *screen*: it ranks the candidates (closest approach ``t*`` of each);
the chosen candidate is then evolved alone by :func:`~reactionless.planning.hdc.
evolve_primitive`, so the recorded run is exactly the one the candidate-by-candidate path
records. Every candidate is integrated to the tolerance asked for: the step error is the
largest of the candidates' own error norms (``integrate(..., error_groups=B)``), so the
stacked run steps as its hardest candidate would alone.
"""

from __future__ import annotations

import math
from bisect import bisect_right

import numpy as np
import pinocchio as pin

from reactionless.model.robot import SPATIAL, FloatingBaseModel, State
from reactionless.simulation import IntegratorSettings, integrate, output_times
from reactionless.simulation.integrators import NonFiniteState
from reactionless.simulation.result import LazyResult, ee_positions

#: Fewest candidates worth stacking.
MIN_BATCH = 2


class BatchForwardSystem:
    """The closed-loop ODE of ``B`` candidates tracking their references with PD (14).

    The stacked state is ``B`` copies of :class:`ForwardSystem`'s vector, one after the
    other. All references must share their knot times (HDC's windows do).

    Parameters
    ----------
    model : FloatingBaseModel
    references : list of Reference
    kp, kd : float or ndarray (n,)
    threads : int
        Threads of ``abaInParallel``.
    """

    def __init__(self, model: FloatingBaseModel, references, kp, kd, *, threads: int = 1):
        self.model = model
        self.pm = model.pin_model
        self.B = len(references)
        self.nq, self.nv = self.pm.nq, self.pm.nv
        self.nx = self.nq + self.nv
        self.nb, self.nqb, self.n = model.nb, model.nq_base, model.n
        self.spatial = model.kind == SPATIAL
        self.kp = np.asarray(kp, dtype=float)
        self.kd = np.asarray(kd, dtype=float)
        knots = references[0].t
        if any(len(r.t) != len(knots) or not np.array_equal(r.t, knots) for r in references):
            raise ValueError("batched references must share their knot times")
        self.knots = knots.tolist()
        self.inv_h = (1.0 / np.diff(knots)).tolist() if len(knots) > 1 else []
        # (N - 1, B, 4, 2n): the candidates' spline coefficients interval by interval
        self.coefficients = (np.ascontiguousarray(
            np.stack([r._coefficients for r in references], axis=1))
            if len(knots) > 1 else None)
        na = references[0].kin.na
        self.start = np.concatenate([np.stack([r.y[0, na:] for r in references]),
                                     np.stack([r.yd[0, na:] for r in references])], axis=1)
        self.end = np.concatenate([np.stack([r.y[-1, na:] for r in references]),
                                   np.zeros((self.B, self.n))], axis=1)
        self.threads = threads
        self.pool = pin.ModelPool(self.pm, threads)
        self._f = np.zeros((self.nv, self.B))
        self._acc = np.zeros((self.nv, self.B))

    def references_at(self, t: float) -> np.ndarray:
        """``[q_d, qd_d]`` (B, 2n) of every candidate at ``t``, as :meth:`Reference.joint`."""
        knots = self.knots
        if t >= knots[-1]:
            return self.end
        if t <= knots[0]:
            return self.start
        k = bisect_right(knots, t) - 1
        s = (t - knots[k]) * self.inv_h[k]
        return np.array((1.0, s, s * s, s * s * s)) @ self.coefficients[k]

    def torques(self, t: float, Y: np.ndarray) -> np.ndarray:
        """PD torques (B, n) at ``t`` for stacked states ``Y`` (B, nx)."""
        n, nq, nqb, nb = self.n, self.nq, self.nqb, self.nb
        ref = self.references_at(t)
        return self.kp * (ref[:, :n] - Y[:, nqb:nq]) + self.kd * (ref[:, n:] - Y[:, nq + nb :])

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        """Stacked ``ydot`` (B * nx,)."""
        nq, nb = self.nq, self.nb
        Y = y.reshape(self.B, self.nx)
        Q = Y[:, :nq]
        V = Y[:, nq:]
        f = self._f
        f[nb:] = self.torques(t, Y).T
        if self.spatial:
            Q = Q.copy()
            Q[:, 3:7] /= np.sqrt(np.einsum("ij,ij->i", Q[:, 3:7], Q[:, 3:7]))[:, None]
        pin.abaInParallel(self.threads, self.pool, np.ascontiguousarray(Q.T),
                          np.ascontiguousarray(V.T), f, self._acc)
        out = np.empty_like(Y)
        out[:, nq:] = self._acc.T
        if self.spatial:
            x, qy, z, w = Q[:, 3], Q[:, 4], Q[:, 5], Q[:, 6]
            vx, vy, vz = V[:, 0], V[:, 1], V[:, 2]
            ox, oy, oz = V[:, 3], V[:, 4], V[:, 5]
            cx, cy, cz = qy * vz - z * vy, z * vx - x * vz, x * vy - qy * vx
            out[:, 0] = vx + 2.0 * (w * cx + qy * cz - z * cy)
            out[:, 1] = vy + 2.0 * (w * cy + z * cx - x * cz)
            out[:, 2] = vz + 2.0 * (w * cz + x * cy - qy * cx)
            out[:, 3] = 0.5 * (w * ox + qy * oz - z * oy)
            out[:, 4] = 0.5 * (w * oy + z * ox - x * oz)
            out[:, 5] = 0.5 * (w * oz + x * oy - qy * ox)
            out[:, 6] = -0.5 * (x * ox + qy * oy + z * oz)
            out[:, 7:nq] = V[:, 6:]
        else:
            out[:, :nq] = V
        out = out.reshape(-1)
        if not math.isfinite(out.sum()) and not np.all(np.isfinite(out)):
            raise NonFiniteState(f"non-finite state derivative at t = {t:.6g} s")
        return out

    def project(self, y: np.ndarray) -> np.ndarray:
        """Renormalise every candidate's base quaternion."""
        if not self.spatial:
            return y
        Y = y.reshape(self.B, self.nx).copy()
        Y[:, 3:7] /= np.linalg.norm(Y[:, 3:7], axis=1)[:, None]
        return Y.reshape(-1)


def screen_candidates(
    model: FloatingBaseModel,
    state: State,
    t0: float,
    t1: float,
    references: list,
    *,
    kp,
    kd,
    integrator: IntegratorSettings,
    output_dt: float,
    target: np.ndarray,
    tolerance: float,
    threads: int = 1,
) -> list[LazyResult]:
    """Evolve every reference's PD tracking from ``state`` over [t0, t1] in one run.

    Returns one :class:`LazyResult` per candidate, sampled every ``output_dt`` like
    :func:`simulate` and ended at the first sample within ``tolerance`` of ``target``
    (status ``captured``): the stacked run has no per-candidate stop event, so a capture is
    seen at the samples (the chosen candidate is re-run alone, with its event).
    """
    system = BatchForwardSystem(model, references, kp, kd, threads=threads)
    qp, vp = model.to_pinocchio(state)
    y0 = np.tile(np.concatenate([qp, vp]), system.B)
    settings = IntegratorSettings(method="dop853", rtol=integrator.rtol, atol=integrator.atol,
                                  max_step=integrator.max_step)
    t_out = output_times(t0, t1 - t0, output_dt)
    traj = integrate(system, y0, t_out, settings, project=system.project,
                     error_groups=system.B)
    if traj.status == "failed":
        raise NonFiniteState(traj.message)
    Y = traj.y.reshape(len(traj.t), system.B, system.nx)
    refs = np.array([system.references_at(t) for t in traj.t])  # (N, B, 2n)
    n, nq, nqb, nb = model.n, system.nq, system.nqb, system.nb
    taus = (system.kp * (refs[:, :, :n] - Y[:, :, nqb:nq])
            + system.kd * (refs[:, :, n:] - Y[:, :, nq + nb :]))
    out = []
    for b in range(system.B):
        Q, V = Y[:, b, :nq], Y[:, b, nq:]
        ee = ee_positions(model, Q)
        d = np.linalg.norm(ee - target, axis=1)
        inside = np.nonzero(d <= tolerance)[0]
        end = int(inside[0]) + 1 if len(inside) else len(traj.t)
        res = LazyResult(model, traj.t[:end], Q[:end], V[:end], taus[:end, b],
                         status="captured" if len(inside) else "completed",
                         message="screened in a batch", n_rhs=traj.n_rhs // system.B)
        res._ee = ee[:end]
        out.append(res)
    return out
