"""Cost of reactionless's closed-loop simulation next to MuJoCo's, on the same models.

Run from the repository root::

    python benchmarks/bench_core.py            # about a minute on 2 cores
    python benchmarks/bench_core.py --quick    # fewer repeats, for a smoke test

For paper-planar3 and satellite-7dof it times, in one run:

* one closed-loop right-hand-side evaluation, ``ForwardSystem.__call__`` (PD law + ABA +
  state derivative), next to one MuJoCo ``mj_forward`` on the same model with the PD law as
  MuJoCo actuators;
* one RK4 step (reactionless's fixed-step RK4, 4 evaluations) next to ``mj_step`` with
  MuJoCo's RK4 integrator, at the same step;
* a 20 s PD run: reactionless ``simulate`` with its default DOP853 (rtol = atol = 1e-10)
  and with RK4 at the fixed step, next to 20 s of ``mj_step`` RK4 (a Python loop over
  ``mj_step``; MuJoCo is given the initial state and set-point only);
* the accuracy of each run: its final state against the DOP853 run, and its momentum drift.

The PD law tracks a constant set-point (a step), so all engines integrate the same ODE:
MuJoCo holds ``ctrl`` over a step, which is exact for a constant set-point. The paper
robot uses the paper's gains (Kp = 49, Kd = 14); the 7-DOF arm, whose wrist links are
light, uses the same 7 rad/s critically damped law scaled by each joint's own inertia
(Kp_i = 49 H_m,ii, Kd_i = 14 H_m,ii at the start), which keeps RK4 at 1 ms stable.
Times are medians of repeats, from ``time.perf_counter``.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time

import numpy as np

from reactionless import builtin_model
from reactionless.control import PDController
from reactionless.dynamics import equations_of_motion, momentum
from reactionless.math import quat_to_matrix, rotation_angle
from reactionless.simulation import ForwardSystem, IntegratorSettings, simulate
from reactionless.validation import MujocoOracle, PDGains

DURATION = 20.0
STEP = 1e-3

SETUPS = {
    "paper-planar3": dict(q0=[-1.3, 2.9, 2.6], dq=[0.5, -0.4, 0.3]),
    "satellite-7dof": dict(q0=np.linspace(0.3, -0.4, 7), dq=np.linspace(0.5, -0.5, 7)),
}


def median_time(fn, repeats: int) -> float:
    """Median wall time (s) of ``fn()`` over ``repeats`` calls."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def state_error(a, b) -> dict:
    """Largest differences between two final states."""
    return {
        "q": float(np.max(np.abs(a.q - b.q))),
        "qd": float(np.max(np.abs(a.qd - b.qd))),
        "base_pos": float(np.max(np.abs(a.base_position - b.base_position))),
        "base_att": rotation_angle(quat_to_matrix(a.base_quaternion),
                                   quat_to_matrix(b.base_quaternion)),
    }


def momentum_drift(model, s0, s1) -> float:
    """Absolute momentum change between two states: max(|dP| kg m/s, |dL_G| kg m^2/s)."""
    P0, L0 = momentum(model, s0)
    P1, L1 = momentum(model, s1)
    return float(max(np.linalg.norm(P1 - P0), np.linalg.norm(L1 - L0)))


def pd_setup(name: str):
    """Model, start, set-point, gains and controller of the set-up (a set-point step).

    The paper's gains on the paper robot; on the 7-DOF arm the same 7 rad/s loop scaled by
    each joint's inertia at the start (``kp_i = 49 H_m,ii``, ``kd_i = 14 H_m,ii``).
    """
    model = builtin_model(name)
    setup = SETUPS[name]
    q0 = np.asarray(setup["q0"], float)
    goal = q0 + np.asarray(setup["dq"], float)
    s0 = model.state(q0)
    if model.kind == "planar":
        kp, kd = 49.0, 14.0
    else:
        inertia = np.diag(equations_of_motion(model, s0).H_m)
        kp, kd = 49.0 * inertia, 14.0 * inertia
    zeros = np.zeros(model.n)
    controller = PDController(lambda t: (goal, zeros), kp=kp, kd=kd)
    return model, s0, goal, kp, kd, controller


def bench_model(name: str, repeats: int, calls: int) -> dict:
    model, s0, goal, kp, kd, controller = pd_setup(name)

    # one right-hand side
    system = ForwardSystem(model, controller)
    y0 = system.initial_vector(s0)

    def rhs_calls():
        for _ in range(calls):
            system(0.0, y0)

    t_rhs = median_time(rhs_calls, repeats) / calls

    oracle = MujocoOracle(model, timestep=STEP, pd_gains=PDGains(kp, kd))
    mj = oracle.mujoco
    m = oracle.pd_model
    d = oracle.load(s0, mj.MjData(m))
    d.ctrl[:] = goal

    def forward_calls():
        for _ in range(calls):
            mj.mj_forward(m, d)

    t_forward = median_time(forward_calls, repeats) / calls

    def step_calls():
        oracle.load(s0, d)
        for _ in range(calls):
            mj.mj_step(m, d)

    t_step = median_time(step_calls, repeats) / calls

    # 20 s runs
    runs = {}

    def run_dop853():
        runs["dop853"] = simulate(model, s0, duration=DURATION, controller=controller)

    def run_rk4():
        runs["rk4"] = simulate(model, s0, duration=DURATION, controller=controller,
                               integrator=IntegratorSettings(method="rk4", step=STEP))

    def run_mujoco():
        runs["mujoco"] = oracle.simulate_pd(s0, duration=DURATION, q_goal=goal)

    t_dop = median_time(run_dop853, max(1, repeats // 2))
    t_rk4 = median_time(run_rk4, max(1, repeats // 2))
    t_mj = median_time(run_mujoco, repeats)
    ref = runs["dop853"].final_state
    steps = int(round(DURATION / STEP))
    return {
        "model": name,
        "nv": model.nb + model.n,
        "rhs": t_rhs,
        "mj_forward": t_forward,
        "rk4_step": t_rk4 / steps,  # includes recording 2001 samples; see "rk4_integrate"
        "rk4_integrate_step": runs["rk4"].wall_time_s / steps,
        "mj_step": t_step,
        "run_dop853": t_dop,
        "run_dop853_integrate": runs["dop853"].wall_time_s,
        "dop853_rhs": runs["dop853"].n_rhs,
        "run_rk4": t_rk4,
        "run_mujoco": t_mj,
        "err_rk4": state_error(runs["rk4"].final_state, ref),
        "err_mujoco": state_error(runs["mujoco"].final_state, ref),
        "err_mujoco_vs_rk4": state_error(runs["mujoco"].final_state, runs["rk4"].final_state),
        "drift": {
            "dop853": runs["dop853"].metrics["momentum_drift_rel"],
            "rk4": runs["rk4"].metrics["momentum_drift_rel"],
            "mujoco_final_abs": momentum_drift(model, s0, runs["mujoco"].final_state),
            "dop853_final_abs": momentum_drift(model, s0, ref),
        },
    }


def us(seconds: float) -> str:
    return f"{seconds * 1e6:9.1f} us"


def report(results: list[dict]) -> None:
    print()
    print(f"Cost (median of repeats), step h = {STEP:g} s, run = {DURATION:g} s of PD control")
    header = f"{'':34s}" + "".join(f"{r['model']:>22s}" for r in results)
    print(header)
    print("-" * len(header))

    def row(label, fmt):
        print(f"{label:34s}" + "".join(f"{fmt(r):>22s}" for r in results))

    row("reactionless RHS (1 evaluation)", lambda r: us(r["rhs"]))
    row("MuJoCo mj_forward (1 evaluation)", lambda r: us(r["mj_forward"]))
    row("  ratio reactionless / MuJoCo", lambda r: f"{r['rhs'] / r['mj_forward']:9.1f} x")
    row("reactionless RK4 step (integrate)", lambda r: us(r["rk4_integrate_step"]))
    row("MuJoCo mj_step RK4", lambda r: us(r["mj_step"]))
    row("  ratio reactionless / MuJoCo",
        lambda r: f"{r['rk4_integrate_step'] / r['mj_step']:9.1f} x")
    row("20 s run, reactionless DOP853", lambda r: f"{r['run_dop853']:9.3f} s ")
    row("  of which integration", lambda r: f"{r['run_dop853_integrate']:9.3f} s ")
    row("  RHS evaluations", lambda r: f"{r['dop853_rhs']:9d}   ")
    row("20 s run, reactionless RK4", lambda r: f"{r['run_rk4']:9.3f} s ")
    row("20 s run, MuJoCo RK4 (mj_step loop)", lambda r: f"{r['run_mujoco']:9.3f} s ")
    row("  ratio DOP853 / MuJoCo", lambda r: f"{r['run_dop853'] / r['run_mujoco']:9.1f} x")
    row("  ratio RK4 / MuJoCo", lambda r: f"{r['run_rk4'] / r['run_mujoco']:9.1f} x")
    print()
    print("Accuracy at t = 20 s, max |difference| against the reactionless DOP853 run")
    print(header)
    print("-" * len(header))
    for key, label in (("err_rk4", "reactionless RK4"), ("err_mujoco", "MuJoCo RK4"),
                       ("err_mujoco_vs_rk4", "MuJoCo RK4 vs reactionless RK4")):
        print(label)
        for comp, unit in (("q", "rad"), ("qd", "rad/s"), ("base_pos", "m"),
                           ("base_att", "rad")):
            row(f"  {comp} ({unit})", lambda r, key=key, comp=comp: f"{r[key][comp]:12.2e}")
    print("Momentum drift")
    row("  DOP853, relative (metrics)", lambda r: f"{r['drift']['dop853']:12.2e}")
    row("  RK4, relative (metrics)", lambda r: f"{r['drift']['rk4']:12.2e}")
    row("  DOP853, |h(20 s) - h(0)| (SI)", lambda r: f"{r['drift']['dop853_final_abs']:12.2e}")
    row("  MuJoCo, |h(20 s) - h(0)| (SI)", lambda r: f"{r['drift']['mujoco_final_abs']:12.2e}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats and calls")
    parser.add_argument("--models", nargs="+", default=list(SETUPS), choices=list(SETUPS))
    args = parser.parse_args(argv)
    repeats, calls = (2, 200) if args.quick else (7, 2000)
    import mujoco
    import pinocchio

    print(f"python {platform.python_version()}, pinocchio {pinocchio.__version__}, "
          f"mujoco {mujoco.__version__}, numpy {np.__version__}, "
          f"{os.cpu_count()} CPUs, {platform.processor() or platform.machine()}")
    results = [bench_model(name, repeats, calls) for name in args.models]
    report(results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
