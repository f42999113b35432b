"""Limits on well-formed but absurd scenarios, checked before anything runs.

A scenario may be valid field by field and still ask for a run that cannot end in
reasonable time or memory. Three estimates, each compared with a documented bound:

* samples: ``duration / output_dt`` recorded samples, at most ``simulation.max_samples``
  (:data:`MAX_SAMPLES` by default);
* fixed steps: ``duration / step`` (``rk4``) or ``duration / max_step`` (adaptive, when
  ``max_step`` is finite), at most :data:`MAX_STEPS`;
* fast starts: :data:`STEPS_PER_RADIAN` times the largest start rate (joint or base,
  rad/s) times the duration, at most :data:`MAX_STEPS`;
* stiffness of the PD loop (14): ``lambda_max * duration`` at most :data:`MAX_STEPS`, with
  ``lambda_max`` (1/s) the fastest mode of the loop linearised about the start,
  :func:`pd_loop_fastest_mode`. An explicit integrator needs a step of order
  ``1 / lambda_max``, so this is the order of the step count.

The duration is ``simulation.duration`` if set, else the strategy's planned duration
(:meth:`~reactionless.planning.StrategyParams.planned_duration`). A strategy that knows its
duration only after planning (``capture``) is not checked here: its tracking is sampled
coarser where its plan is longer than ``max_samples`` samples
(:meth:`~reactionless.planning.RunContext.sample_interval`), and its steps are bounded
where no path was found.
"""

from __future__ import annotations

import numpy as np

from reactionless.dynamics import equations_of_motion
from reactionless.dynamics.eom import free_floating_joint_inertia
from reactionless.errors import ScenarioError
from reactionless.model import FloatingBaseModel, State
from reactionless.simulation import DEFAULT_MAX_SAMPLES

#: Default of the largest number of recorded samples (``duration / output_dt``) a scenario
#: may ask for (``simulation.max_samples``; see the constant's note).
MAX_SAMPLES = DEFAULT_MAX_SAMPLES

#: Largest estimated number of integration steps: fixed steps (``rk4``, a finite
#: ``max_step``) or the PD loop's fastest mode times the duration (DOP853 takes about 12
#: right-hand sides a step: 2 10^5 steps are minutes on one core).
MAX_STEPS = 2 * 10**5

#: Integration steps an accurate run takes per radian turned, at the least.
STEPS_PER_RADIAN = 10


def pd_loop_fastest_mode(model: FloatingBaseModel, state: State, kp, kd) -> float:
    """Largest eigenvalue modulus (1/s) of the PD loop (14) linearised about ``state``.

    The loop ``S e'' + Kd e' + Kp e = 0`` (``e`` the joint error (n,) rad, ``S`` (n, n)
    kg m^2 the free-floating joint-space inertia ``H_m - H_bm^T H_b^-1 H_bm`` of eq. (1),
    ``Kp`` N m/rad, ``Kd`` N m s/rad diagonal) as the first-order system
    ``[[0, I], [-S^-1 Kp, -S^-1 Kd]]`` (2n, 2n).
    """
    n = model.n
    S = free_floating_joint_inertia(equations_of_motion(model, state))
    Kp = np.diag(np.broadcast_to(np.asarray(kp, dtype=float), (n,)))
    Kd = np.diag(np.broadcast_to(np.asarray(kd, dtype=float), (n,)))
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -np.linalg.solve(S, Kp)
    A[n:, n:] = -np.linalg.solve(S, Kd)
    with np.errstate(all="ignore"):
        eig = np.linalg.eigvals(A)
    return float(np.max(np.abs(eig))) if np.isfinite(eig).all() else float("inf")


def check_budget(model: FloatingBaseModel, initial: State, *, duration: float | None,
                 output_dt: float, method: str, step: float, max_step: float,
                 law: str, kp, kd, max_samples: int = MAX_SAMPLES) -> None:
    """Raise :class:`ScenarioError` (one line, naming the fields) past a bound above.

    Parameters
    ----------
    duration : float or None
        Simulated time, s (None: unknown before planning; nothing is checked).
    output_dt : float
        Sampling interval, s.
    max_samples : int
        The most samples the run may record.
    method : str
        The integrator (``rk4`` has fixed steps of ``step`` s).
    step, max_step : float
        ``rk4``'s step and the adaptive integrators' largest step, s.
    law : str
        The tracking law; the stiffness check is for ``"pd"`` (computed torque has fixed
        acceleration gains).
    kp, kd : float or ndarray (n,)
        PD gains, N m/rad and N m s/rad.
    """
    if duration is None:
        return
    samples = duration / output_dt
    if not samples <= max_samples:
        raise ScenarioError(
            f"simulation.duration, output_dt: {duration:g} s sampled every {output_dt:g} s is "
            f"{samples:.3g} samples, past the limit of {max_samples:.0e} (simulation."
            "max_samples); sample less often or simulate less")
    fixed = step if method == "rk4" else max_step
    name = "step" if method == "rk4" else "max_step"
    if np.isfinite(fixed) and not duration / fixed <= MAX_STEPS:
        raise ScenarioError(
            f"simulation.{name}: {duration:g} s in steps of {fixed:g} s is "
            f"{duration / fixed:.3g} steps, past the limit of {MAX_STEPS:.0e}")
    speed = float(np.max(np.abs(np.concatenate([initial.qd, initial.base_angular_velocity]))))
    if not STEPS_PER_RADIAN * speed * duration <= MAX_STEPS:
        raise ScenarioError(
            f"initial.qd, base_angular_velocity: a start rate of {speed:.3g} rad/s over "
            f"{duration:g} s turns {speed * duration:.3g} rad, about "
            f"{STEPS_PER_RADIAN * speed * duration:.3g} integration steps, past the limit of "
            f"{MAX_STEPS:.0e}")
    if law != "pd":
        return
    rate = pd_loop_fastest_mode(model, initial, kp, kd)
    if not rate * duration <= MAX_STEPS:
        raise ScenarioError(
            f"control.kp, control.kd: the PD loop with kp = {_gain(kp)}, kd = {_gain(kd)} has "
            f"a mode at {rate:.3g} 1/s; over {duration:g} s that is about "
            f"{rate * duration:.3g} integration steps, past the limit of {MAX_STEPS:.0e} (a "
            "stiff loop): lower the gains, simulate less, or track with computed torque")


def _gain(value) -> str:
    """A gain (a number or one per joint) as short text."""
    values = np.atleast_1d(np.asarray(value, dtype=float))
    return f"{values[0]:g}" if values.size == 1 else "[" + ", ".join(f"{v:g}" for v in values) + "]"
