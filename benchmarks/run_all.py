"""The speed targets (five of "Speed close to a compiled engine, at equal accuracy", and the
capture cost), in one run.

Run from the repository root::

    python benchmarks/run_all.py            # a few minutes on the 2-core dev machine
    python benchmarks/run_all.py --quick    # a reduced set: shorter runs, one repeat,
                                            # fewer candidates (a smoke test, ~10 s)
    python benchmarks/run_all.py --json bench.json   # also write the figures as JSON

It prints one table: each target, our figure, the peer's figure measured in the same run
(MuJoCo where there is one, else our own plain/serial path), the ratio, and the accuracy
each reached. The targets:

1. **Closed loop at equal accuracy.** A 20 s PD run (constant set-point, the bench_core
   set-up) of ``paper-planar3`` and of ``satellite-7dof``. The reference is our DOP853 at
   rtol = atol = 1e-13. The accuracy asked for is the issue's: final state within 1e-6 of
   the reference *and* momentum drift below 1e-9. MuJoCo: RK4 with the PD law as
   actuators, at the largest step of :data:`MJ_STEPS` that reaches both (bisection; its
   drift from its final state, as it returns no samples); the larger step that reaches
   the final-state error alone is timed too and printed below the table. Ours: the
   loosest DOP853 tolerance of :data:`TOLERANCES` that reaches both, the drift over 2001
   recorded samples (``metrics["momentum_drift_rel"]``). Both timings are whole calls:
   ``simulate()`` with its set-up and recording (of the final state, as MuJoCo returns;
   the figure with 2001 recorded samples is printed too), and
   ``MujocoOracle.simulate_pd`` with its set-up (the model compiled once, outside).
   ``--quick`` runs the same checks on 2 s runs (:data:`QUICK_DURATION`), timed once.
2. ``reactionless paper`` at default settings (the command, interpreter start-up
   included; the median of three runs), next to the same experiments in one process
   (``run_paper(workers=1)``), goal < 5 s; and its first run after installation
   ("cold", goal < 10 s): an empty matplotlib configuration folder (``MPLCONFIGDIR``:
   matplotlib builds its font cache) and no bytecode of the package (as after
   ``pip install -e .``, which compiles none of it). The bytecode's share is measured
   apart: the command with the package's bytecode cached (``PYTHONPYCACHEPREFIX``, one
   run to write it, then one timed) against the warm figure, which compiles the package
   on every run where ``PYTHONDONTWRITEBYTECODE`` is set (as on the development machine).
3. One HDC planning step of ``satellite-7dof`` (70 candidates, 5 s window, full
   dynamics, its per-joint default gains) as ``hdc_search`` takes it: the side-by-side
   screen of all candidates and the contenders evolved alone, next to the 70 candidates
   evolved one by one.
4. The closed-loop right-hand side of planar chains of 3, 7, 14 and 28 joints, next to
   MuJoCo's ``mj_forward`` on the same models; the growth exponent from 7 to 28 joints.
5. A campaign of independent runs on every core against one process: the speed-up (the
   median of three repeats, each running both ways one right after the other), next to
   the machine's own speed-up for as many CPU-bound numpy tasks of the same length
   (``machine_speedup``: what any program gets from the cores at that moment).
6. The cost of the ``capture`` strategy: its median wall time (``run_strategy`` at its
   defaults, the model's default gains) over the first :data:`CAPTURE_COUNT` cases of the
   seeded capture set (``capture_sets.cases``, seed :data:`CAPTURE_SEED`) of
   ``paper-planar3`` (goal < 5 s) and of ``satellite-7dof`` (goal < 20 s). Skipped with a
   note while no strategy ``capture`` is registered.

7. Sweep overhead (``reactionless sweep``): :data:`OVERHEAD_RUNS` short runs (a 1 s
   PD joint trajectory of ``paper-planar3`` each, :data:`OVERHEAD_SWEEP`) in one process,
   through the local pool of 2 workers and through a Dask ``LocalCluster`` of 2 workers
   (its start included), each the whole command in a fresh process (interpreter start,
   imports, validation, chunks, Parquet files, the merged table). Goals: the speed-up
   within 10 % (pool) and 20 % (Dask) of the machine's own two-process speed-up for a
   CPU-bound loop measured in the same run; each way runs :data:`OVERHEAD_ROUNDS` times,
   interleaved with the others and with the machine's figure (``machine_speedup``), and
   the medians are compared (:func:`sweep_overhead`); the per-run overhead is ``(wall -
   serial / machine speed-up) / runs``.
8. Sweep memory: :data:`MEMORY_RUNS` trivial runs (0.01 s each) through the local pool, in
   a fresh process: its peak resident memory (goal < 500 MB, the workers not counted) and
   the results table read back with pandas.

Times are medians of repeats (``time.perf_counter``); the machine is shared, so compare
the ratios of one run rather than absolute figures across runs.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_core import SETUPS, median_time, pd_setup, state_error  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from oracles.systems import forward_rhs, forward_run  # noqa: E402  (the plain oracles)

from reactionless import FloatingBaseModel, builtin_model  # noqa: E402
from reactionless.control import PDController  # noqa: E402
from reactionless.dynamics import momentum  # noqa: E402
from reactionless.errors import ReactionlessError  # noqa: E402
from reactionless.model import default_gains, planar_chain_urdf  # noqa: E402
from reactionless.simulation import ForwardSystem, IntegratorSettings, simulate  # noqa: E402
from reactionless.validation import MujocoOracle, PDGains  # noqa: E402

DURATION = 20.0
#: Target 1's simulated time in ``--quick`` mode, s (a smoke test of the same checks).
QUICK_DURATION = 2.0
ERROR_GOAL = 1e-6
DRIFT_GOAL = 1e-9
#: MuJoCo RK4 steps tried (each divides 20 s and 2 s), s.
MJ_STEPS = (1e-4, 1.25e-4, 2e-4, 2.5e-4, 4e-4, 5e-4, 8e-4, 1e-3, 1.25e-3, 2e-3, 2.5e-3, 4e-3,
            5e-3, 8e-3, 1e-2, 1.25e-2, 2e-2, 2.5e-2, 4e-2, 5e-2, 8e-2, 0.1)
#: DOP853 tolerances tried (rtol = atol), loosest first.
TOLERANCES = (1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 3e-9, 1e-9, 1e-10)
CHAINS = (3, 7, 14, 28)
#: Target 6: cases per model, the set's seed, and the goals (median wall time, s).
CAPTURE_COUNT, CAPTURE_SEED = 6, 0
CAPTURE_GOALS = {"paper-planar3": 5.0, "satellite-7dof": 20.0}


# ---------------------------------------------------------------------- target 1
def final_error(a, b) -> float:
    """Largest of the final-state differences of :func:`bench_core.state_error`."""
    return max(state_error(a, b).values())


def relative_drift(model, s0, s1, P_scale: float, L_scale: float) -> float:
    """Momentum change between two states relative to the run's momentum scales."""
    P0, L0 = momentum(model, s0)
    P1, L1 = momentum(model, s1)
    return float(max(np.linalg.norm(P1 - P0) / P_scale, np.linalg.norm(L1 - L0) / L_scale))


def loosest_tolerance(name, model, s0, controller, ref, duration: float = DURATION) -> tuple:
    """Our loosest DOP853 tolerance that reaches both accuracy goals of target 1.

    ``duration`` is the simulated time, s.

    Returns ``(tol, settings, final error, drift, RHS evaluations of the final-only run)``.
    """
    for tol in TOLERANCES:
        # The drift over the whole run, from 2001 recorded samples (the final state and
        # the steps are the same with or without the samples: only the output differs).
        settings = IntegratorSettings(rtol=tol, atol=tol)
        run = simulate(model, s0, duration=duration, controller=controller, integrator=settings,
                       output_dt=duration / 2000)
        err = final_error(run.final_state, ref)
        drift = run.metrics["momentum_drift_rel"]
        if err <= ERROR_GOAL and drift <= DRIFT_GOAL:
            final_only = simulate(model, s0, duration=duration, controller=controller,
                                  integrator=settings, output_dt=duration)
            return tol, settings, err, drift, final_only.n_rhs
    raise RuntimeError(f"{name}: no tolerance in the list reaches {ERROR_GOAL}")


def closed_loop(name: str, repeats: int, duration: float = DURATION) -> dict:
    """Target 1 for one model: MuJoCo's and our fastest settings at 1e-6, timed.

    ``duration`` is the simulated time, s (:data:`DURATION`; ``--quick``:
    :data:`QUICK_DURATION`).
    """
    model, s0, goal, kp, kd, controller = pd_setup(name)
    tight = IntegratorSettings(rtol=1e-13, atol=1e-13)
    ref_run = simulate(model, s0, duration=duration, controller=controller, integrator=tight,
                       output_dt=duration / 2000)
    ref = ref_run.final_state
    P_scale = max(float(np.max(np.linalg.norm(ref_run.joint_linear_momentum, axis=1))), 1e-12)
    L_scale = max(float(np.max(np.linalg.norm(ref_run.coupling_momentum, axis=1))), 1e-12)

    oracles: dict[float, MujocoOracle] = {}

    def mujoco_run(h):
        # The model is compiled once per step, outside the timing (ours is built once too).
        if h not in oracles:
            oracles[h] = MujocoOracle(model, timestep=h, pd_gains=PDGains(kp, kd))
        return oracles[h].simulate_pd(s0, duration=duration, q_goal=goal)

    errors: dict[float, float] = {}
    drifts: dict[float, float] = {}
    finals: dict[float, object] = {}

    def mj_measure(i):
        h = MJ_STEPS[i]
        if h not in errors:
            try:
                final = mujoco_run(h).final_state
                errors[h] = final_error(final, ref)
                drifts[h] = relative_drift(model, s0, final, P_scale, L_scale)
                finals[h] = final
            except ReactionlessError:  # diverged
                errors[h] = drifts[h] = math.inf
        return errors[h], drifts[h]

    def largest_step(passes) -> int:
        lo, hi = -1, len(MJ_STEPS)  # invariant: lo passes (or -1), hi fails (or len)
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if passes(*mj_measure(mid)):
                lo = mid
            else:
                hi = mid
        if lo < 0:
            raise RuntimeError(f"{name}: no MuJoCo step in the list passes")
        return lo

    # The accuracy: final state within 1e-6 *and* momentum drift below 1e-9 (for
    # MuJoCo from its final state). The step that reaches the final-state error alone is
    # measured too, to show what the drift goal costs each engine.
    lo = largest_step(lambda err, drift: err <= ERROR_GOAL and drift <= DRIFT_GOAL)
    lo_err = largest_step(lambda err, drift: err <= ERROR_GOAL)
    h, h_err = MJ_STEPS[lo], MJ_STEPS[lo_err]
    mj_holder = {}

    def time_mujoco():
        mj_holder["run"] = mujoco_run(h)

    def time_mujoco_err():
        mujoco_run(h_err)

    t_mj = median_time(time_mujoco, repeats)
    t_mj_err = median_time(time_mujoco_err, repeats)

    ours = loosest_tolerance(name, model, s0, controller, ref, duration)
    tol, settings, err, drift, n_rhs = ours

    def time_ours():
        simulate(model, s0, duration=duration, controller=controller, integrator=settings,
                 output_dt=duration)

    def time_ours_recorded():
        simulate(model, s0, duration=duration, controller=controller, integrator=settings,
                 output_dt=duration / 2000)

    def time_plain():  # the test oracle: plain RHS, scipy's solve_ivp, per-sample recording
        forward_run(model, s0, controller, duration=duration, integrator=settings,
                    output_dt=duration)

    t_ours = median_time(time_ours, repeats)
    t_rec = median_time(time_ours_recorded, max(1, repeats // 2))
    t_plain = median_time(time_plain, max(1, repeats // 2))
    return {
        "model": name,
        "duration_s": duration,
        "mujoco_step_s": h,
        "mujoco_error": errors[h],
        "mujoco_drift": drifts[h],
        "mujoco_next_step_error": errors.get(MJ_STEPS[lo + 1]) if lo + 1 < len(MJ_STEPS)
        else None,
        "mujoco_next_step_drift": drifts.get(MJ_STEPS[lo + 1]) if lo + 1 < len(MJ_STEPS)
        else None,
        "mujoco_s": t_mj,
        "mujoco_error_only_step_s": h_err,
        "mujoco_error_only_drift": drifts[h_err],
        "mujoco_error_only_s": t_mj_err,
        "ours_tolerance": tol,
        "ours_error": err,
        "ours_drift": drift,
        "ours_rhs": n_rhs,
        "ours_s": t_ours,
        "ours_recorded_s": t_rec,
        "ours_plain_s": t_plain,
    }


# ---------------------------------------------------------------------- target 2
def _paper_command(out: str, env: dict | None = None) -> float:
    """Wall time (s) of one ``reactionless paper --out OUT --quiet``."""
    start = time.perf_counter()
    subprocess.run(["reactionless", "paper", "--out", out, "--quiet"], check=True,
                   env=None if env is None else {**os.environ, **env})
    return time.perf_counter() - start


def paper(quick: bool) -> dict:
    """Target 2: ``reactionless paper`` warm (median of 3) and cold, next to one process."""
    with tempfile.TemporaryDirectory() as tmp:
        # cold first: a fresh font cache, the package's bytecode not cached
        cold = _paper_command(f"{tmp}/cold", {"MPLCONFIGDIR": f"{tmp}/mpl",
                                              "PYTHONDONTWRITEBYTECODE": "1"})
        times = [_paper_command(f"{tmp}/par{k}") for k in range(1 if quick else 3)]
        cached = {"PYTHONPYCACHEPREFIX": f"{tmp}/pyc", "PYTHONDONTWRITEBYTECODE": ""}
        bytecode = None
        if not quick:
            _paper_command(f"{tmp}/pyc0", cached)  # writes the bytecode
            bytecode = _paper_command(f"{tmp}/pyc1", cached)
        code = ("from reactionless.experiments import run_paper; "
                f"run_paper({tmp + '/ser'!r}, workers=1)")
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True)
        t_serial = time.perf_counter() - start

        def table(folder):
            text = Path(folder, "summary.md").read_text()
            return [line for line in text.splitlines()
                    if "wall time" not in line and not line.startswith("Total wall time")]

        same = table(f"{tmp}/par0") == table(f"{tmp}/ser")
    return {"command_s": float(np.median(times)), "command_runs_s": times,
            "cold_s": cold, "bytecode_cached_s": bytecode,
            "serial_s": t_serial, "summary_identical": same}


# ---------------------------------------------------------------------- target 3
_HDC: dict = {}


def _window():
    from reactionless.planning.hdc import Window

    g = _HDC
    return Window(g["model"], g["state"], 0.0, g["window"], target=g["target"],
                  speed=g["speed"], tolerance=0.01, ctx=g["ctx"])


def _evolve(k: int):
    c = _window().evolve(_HDC["prims"][k])
    return k, c.best_distance, c.best_index, c.result.n_rhs


def _step(ks):
    """One HDC planning step over the primitives ``ks``, as ``hdc_search`` takes it: the
    side-by-side screen of all candidates, then the contenders evolved alone
    (``Window.confirm``: the recorded run)."""
    g = _HDC
    win = _window()
    cands = win.evolve_all([g["prims"][k] for k in ks])
    screened = min(cands, key=lambda c: c.best_distance)
    best = win.confirm(cands)
    return g["prims"].index(best.primitive), best.best_distance, screened.best_distance


def hdc_step(count: int) -> dict:
    """Target 3: one planning step over ``count`` of the 70 candidates, in full dynamics."""
    from reactionless.planning import RunContext
    from reactionless.planning.primitives import primitives

    model = builtin_model("satellite-7dof")
    kp, kd = map(np.array, default_gains("satellite-7dof"))
    _HDC.update(model=model, state=model.state([0.3, 0.7, -0.4, 1.3, 0.5, 0.8, 0.2]),
                target=np.array([1.194, 0.163, -1.328]), window=5.0, speed=0.2,
                ctx=RunContext(kp=kp, kd=kd), prims=primitives(7, 3))
    ks = list(range(count))
    start = time.perf_counter()
    best_k, lone_distance, screened_distance = _step(ks)
    t_step = time.perf_counter() - start
    start = time.perf_counter()
    one_by_one = [_evolve(k) for k in ks]
    t_one = time.perf_counter() - start
    plain_best = min(one_by_one, key=lambda r: r[1])
    return {
        "candidates": count, "scale_to_70": 70 / count, "step_s": t_step,
        "one_by_one_s": t_one, "best": _HDC["prims"][best_k].label,
        "same_choice": plain_best[0] == best_k,
        "distance_gap_m": abs(plain_best[1] - lone_distance),
        "screen_gap_m": abs(screened_distance - lone_distance),
        "rhs_per_candidate": float(np.mean([r[3] for r in one_by_one])),
    }


# ---------------------------------------------------------------------- target 4
def chains(repeats: int, calls: int) -> dict:
    """Target 4: RHS cost against the number of joints, ours and MuJoCo's."""
    out = {}
    for n in CHAINS:
        model = FloatingBaseModel.from_urdf(planar_chain_urdf(n), kind="planar",
                                            name=f"planar{n}")
        rng = np.random.default_rng(n)
        q0 = rng.uniform(-1.0, 1.0, n)
        s0 = model.state(q0, qd=rng.standard_normal(n) * 0.1)
        goal, zeros = q0 + 0.2, np.zeros(n)
        controller = PDController(lambda t, g=goal, z=zeros: (g, z), 49.0, 14.0)
        system = ForwardSystem(model, controller)
        y = system.initial_vector(s0)

        def ours(system=system, y=y):
            for _ in range(calls):
                system(0.0, y)

        def plain(system=system, y=y):
            for _ in range(calls):
                forward_rhs(system, 0.0, y)

        oracle = MujocoOracle(model, pd_gains=PDGains(49.0, 14.0))
        mj, m = oracle.mujoco, oracle.pd_model
        d = oracle.load(s0, mj.MjData(m))
        d.ctrl[:] = goal

        def peer(mj=mj, m=m, d=d):
            for _ in range(calls):
                mj.mj_forward(m, d)

        out[n] = {"ours_us": median_time(ours, repeats) / calls * 1e6,
                  "plain_us": median_time(plain, repeats) / calls * 1e6,
                  "mujoco_us": median_time(peer, repeats) / calls * 1e6}
    return out


def exponent(costs: dict, key: str, a: int = 7, b: int = 28) -> float:
    """Growth exponent of ``costs[n][key]`` from ``a`` to ``b`` joints."""
    return math.log(costs[b][key] / costs[a][key]) / math.log(b / a)


# ---------------------------------------------------------------------- target 5
CAMPAIGN_SCENARIO = """
[model]
builtin = "paper-planar3"
[initial]
q = [-1.3, 2.9, 2.6]
[strategy]
kind = "gjm"
target = [{x}, -0.5]
duration = {T}
"""


def _spin(n: int) -> float:
    """A CPU-bound task of small numpy calls, the shape of our runs' work (no I/O)."""
    a, s = np.ones(12), 0.0
    for _ in range(n):
        s += float(a.dot(a))
    return s


def machine_speedup(count: int, seconds_each: float) -> float:
    """The machine's own speed-up for ``count`` independent CPU-bound tasks on every core."""
    import multiprocessing

    n = 200_000
    start = time.perf_counter()
    _spin(n)
    n = max(int(n * seconds_each / (time.perf_counter() - start)), 1)
    start = time.perf_counter()
    for _ in range(count):
        _spin(n)
    serial = time.perf_counter() - start
    context = multiprocessing.get_context("fork")
    with context.Pool(os.cpu_count()) as pool:
        start = time.perf_counter()
        pool.map(_spin, [n] * count)
        pooled = time.perf_counter() - start
    return serial / pooled


def campaign(count: int, repeats: int = 3) -> dict:
    """Target 5: ``count`` independent runs, one process against every core.

    Each repeat runs the campaign both ways, one right after the other; the figures are
    the medians over the repeats (the speed-up is the median of the repeats' ratios).
    """
    from reactionless.experiments import run_campaign

    serial_s, pooled_s, ratios, same, failures, workers = [], [], [], True, 0, 1
    machine: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        files = []
        for k in range(count):
            path = Path(tmp, f"gjm{k}.toml")
            path.write_text(CAMPAIGN_SCENARIO.format(x=2.6 + 0.05 * k, T=16.0 + k % 3))
            files.append(path)
        for r in range(repeats):
            serial = run_campaign(files, f"{tmp}/serial{r}", workers=1)
            pooled = run_campaign(files, f"{tmp}/pooled{r}")
            serial_s.append(serial.wall_time_s)
            pooled_s.append(pooled.wall_time_s)
            ratios.append(serial.wall_time_s / pooled.wall_time_s)
            machine.append(machine_speedup(count, serial.wall_time_s / count))
            workers = pooled.workers
            failures += len(serial.failures) + len(pooled.failures)
            same = same and all(
                Path(tmp, f"serial{r}", e.name, "trajectory.csv").read_bytes()
                == Path(tmp, f"pooled{r}", e.name, "trajectory.csv").read_bytes()
                for e in serial.entries)
    return {"runs": count, "serial_s": float(np.median(serial_s)),
            "pooled_s": float(np.median(pooled_s)), "speedup": float(np.median(ratios)),
            "speedups": ratios, "machine_speedup": float(np.median(machine)),
            "machine_speedups": machine, "workers": workers, "identical_outputs": same,
            "failures": failures}


# ---------------------------------------------------------------------- target 6
def capture_cost(count: int) -> dict:
    """Target 6: median wall time of ``capture`` on the seeded sets (or why it is skipped)."""
    from capture_sets import cases, run_case

    from reactionless.planning import STRATEGIES

    if "capture" not in STRATEGIES:
        return {"skipped": "no strategy 'capture' is registered in this tree"}
    out = {}
    for name, goal in CAPTURE_GOALS.items():
        rows = [run_case(c, "capture") for c in cases(name, seed=CAPTURE_SEED, count=count)]
        walls = [r["wall_time_s"] for r in rows if r["status"] != "error"]
        out[name] = {"median_s": float(np.median(walls)) if walls else None,
                     "max_s": float(max(walls)) if walls else None, "goal_s": goal,
                     "runs": len(rows), "captured": sum(r["captured"] for r in rows),
                     "errors": [r["message"] for r in rows if r["status"] == "error"]}
    return out


# ---------------------------------------------------------------------- targets 7, 8
OVERHEAD_RUNS = 2000
#: Rounds of target 7 (each way once per round, the order rotated).
OVERHEAD_ROUNDS = 3
MEMORY_RUNS = 100_000
#: A sweep of short runs: ``{runs}`` PD joint trajectories of 1 s (``{duration}``) from the
#: paper's start, to a final first joint drawn uniformly.
OVERHEAD_SWEEP = """
name = "overhead"
seed = 1
samples = {runs}
chunk_runs = {chunk}
[scenario.model]
builtin = "paper-planar3"
[scenario.initial]
q = [-1.3, 2.9, 2.6]
[scenario.strategy]
kind = "joint-trajectory"
q_final = [-1.2, 2.8, 2.5]
duration = {duration}
tracking = "{tracking}"
[scenario.simulation]
duration = {duration}
output_dt = {output_dt}
{integrator}
[[axis]]
key = "strategy.q_final[0]"
distribution = "uniform"
low = -1.5
high = -1.0
"""


def _sweep_command(path: Path, out: Path, options: list[str]) -> tuple[float, float]:
    """Wall and CPU time (s) of one ``reactionless sweep PATH --out OUT --quiet OPTIONS``.

    A fresh interpreter each time (its start and imports included, as a user runs it); the
    CPU time is the command's and that of every process it waited for (pool workers, Dask
    workers and their nannies), from ``RUSAGE_CHILDREN``.
    """
    import resource

    code = "import sys; from reactionless.cli import main; sys.exit(main())"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", code, "sweep", str(path), "--out", str(out),
                    "--quiet", *options], check=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    return wall, cpu


def sweep_overhead(runs: int, rounds: int = OVERHEAD_ROUNDS) -> dict:
    """Target 7: the same sweep in one process, on the local pool and on Dask's LocalCluster.

    Each way is the ``reactionless sweep`` command in a fresh process (:func:`_sweep_command`),
    so that the one-process baseline pays the same start and imports as the others. The
    three ways run in ``rounds`` rounds, in a rotated order (the load of a shared machine
    drifts over the minutes they take); the machine's 2-process speed-up is measured before
    each round and after the last, and a round's reference is the mean of the figures on
    either side of it. A way's speed-up is the median over the rounds of the round's
    one-process time over its own, its goal the fraction of the median reference; the
    times reported are medians too (``*_rounds``: every round's figures).
    """
    import pyarrow.parquet as pq

    ways = (("serial", ["--workers", "1"]), ("pool", ["--workers", "2"]),
            ("dask", ["--workers", "2", "--scheduler", "local"]))
    out = {"runs": runs, "rounds": rounds}
    times = {name: [] for name, _ in ways}
    cpus = {name: [] for name, _ in ways}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp, "overhead.toml")
        path.write_text(OVERHEAD_SWEEP.format(runs=runs, chunk=max(1, runs // 40), duration=1.0,
                                              tracking="pd", output_dt=0.01, integrator=""))
        seconds_each = 3.0 if runs >= 1000 else 0.5
        machine = [machine_speedup(8, seconds_each)]
        tables = {}
        for r in range(rounds):
            for name, options in ways[r % 3:] + ways[: r % 3]:
                folder = Path(tmp, f"{name}-{r}")
                wall, cpu = _sweep_command(path, folder, options)
                times[name].append(wall)
                cpus[name].append(cpu)
                out[f"{name}_chunks"] = len(list((folder / "chunks").glob("*.parquet")))
                assert pq.read_metadata(folder / "results.parquet").num_rows == runs
                tables[f"{name}-{r}"] = pd_rows(folder)
                shutil.rmtree(folder / "chunks")
            machine.append(machine_speedup(8, seconds_each))
        first = tables["serial-0"]
        out["identical_rows"] = all(t.equals(first) for t in tables.values())
    references = [(a + b) / 2 for a, b in zip(machine[:-1], machine[1:], strict=True)]
    out["machine_speedups"] = machine
    out["machine_speedup"] = float(np.median(references))
    out["machine_speedup_low"], out["machine_speedup_high"] = min(machine), max(machine)
    for name, _ in ways:
        out[f"{name}_s"] = float(np.median(times[name]))
        out[f"{name}_cpu_s"] = float(np.median(cpus[name]))
        out[f"{name}_rounds_s"] = times[name]
    for name, goal in (("pool", 0.9), ("dask", 0.8)):
        speedups = [a / b for a, b in zip(times["serial"], times[name], strict=True)]
        out[f"{name}_speedups"] = speedups
        out[f"{name}_speedup"] = float(np.median(speedups))
        out[f"{name}_goal"] = goal * out["machine_speedup"]
        ideal = out["serial_s"] / out["machine_speedup"]
        out[f"{name}_overhead_ms"] = (out[f"{name}_s"] - ideal) / runs * 1e3
    out["serial_per_run_ms"] = out["serial_s"] / runs * 1e3
    return out


def pd_rows(folder: Path):
    """The results table without its wall-time columns (these differ run to run)."""
    import pandas as pd

    df = pd.read_parquet(folder / "results.parquet")
    return df.drop(columns=["wall_time_s", "sim_wall_time_s"])


MEMORY_SCRIPT = """
import resource, sys, time
from pathlib import Path
from reactionless.experiments.sweep import run_sweep
from reactionless.scenario.sweep import Sweep
start = time.perf_counter()
done = run_sweep(Sweep.from_toml(sys.argv[1]), sys.argv[2], workers=2)
wall = time.perf_counter() - start
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
import pandas as pd
df = pd.read_parquet(Path(sys.argv[2]) / "results.parquet")
print(peak, wall, len(df), int(df["run_id"].is_unique), int((df["status"] == "completed").sum()),
      done.chunks)
"""


def sweep_memory(runs: int) -> dict:
    """Target 8: a sweep of ``runs`` trivial runs; the parent's peak memory, in a fresh process."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp, "memory.toml")
        path.write_text(OVERHEAD_SWEEP.format(
            runs=runs, chunk=max(1, runs // 200), duration=0.01, tracking="prescribed",
            output_dt=0.01, integrator='integrator = "rk4"\nstep = 0.01'))
        done = subprocess.run([sys.executable, "-c", MEMORY_SCRIPT, str(path),
                               str(Path(tmp, "out"))], check=True, capture_output=True,
                              text=True)
    peak, wall, rows, unique, completed, chunks = done.stdout.split()[-6:]
    return {"runs": runs, "peak_mb": float(peak), "wall_s": float(wall), "rows": int(rows),
            "unique_ids": bool(int(unique)), "completed": int(completed), "chunks": int(chunks)}


# ---------------------------------------------------------------------- the table
def table(res: dict) -> str:
    rows = [("target", "goal", "ours", "peer", "ratio", "accuracy, ours", "accuracy, peer",
             "met")]
    for r in res["closed_loop"]:
        ratio = r["ours_s"] / r["mujoco_s"]
        rows.append((
            f"1. {r['duration_s']:g} s PD run, {r['model']}, final state to 1e-6",
            "<= 2x MuJoCo",
            f"{r['ours_s'] * 1e3:.1f} ms (DOP853 tol {r['ours_tolerance']:g}, "
            f"{r['ours_rhs']} RHS)",
            f"{r['mujoco_s'] * 1e3:.1f} ms (MuJoCo RK4 h = {r['mujoco_step_s'] * 1e3:g} ms)",
            f"{ratio:.2f}x",
            f"err {r['ours_error']:.1e}, drift {r['ours_drift']:.1e} (all samples)",
            f"err {r['mujoco_error']:.1e}, drift {r['mujoco_drift']:.1e} (final state)",
            "yes" if ratio <= 2.0 else "no"))
    p = res["paper"]
    runs = "/".join(f"{x:.1f}" for x in p["command_runs_s"])
    rows.append(("2. `reactionless paper`, default settings", "< 5 s",
                 f"{p['command_s']:.2f} s (command, median of {runs} s)",
                 f"{p['serial_s']:.2f} s (one process)",
                 f"{p['command_s'] / p['serial_s']:.2f}x",
                 "summary.md " + ("identical" if p["summary_identical"] else "DIFFERS"),
                 "(the reference)", "yes" if p["command_s"] < 5 else "no"))
    cached = ("-" if p.get("bytecode_cached_s") is None
              else f"{p['bytecode_cached_s']:.2f} s with the package's bytecode cached")
    rows.append(("2. `reactionless paper`, first run after install (cold)", "< 10 s",
                 f"{p['cold_s']:.2f} s (fresh font cache, no bytecode)", cached,
                 f"{p['cold_s'] / p['command_s']:.2f}x warm", "-", "-",
                 "yes" if p["cold_s"] < 10 else "no"))
    h = res["hdc"]
    scale = h["scale_to_70"]
    est = "" if scale == 1 else f" (x{scale:g} of {h['candidates']})"
    rows.append(("3. HDC step, satellite-7dof, 70 candidates x 5 s", "< 2 s",
                 f"{h['step_s'] * scale:.2f} s (side-by-side screen + contenders alone){est}",
                 f"{h['one_by_one_s'] * scale:.2f} s (one by one)",
                 f"{h['step_s'] / h['one_by_one_s']:.2f}x",
                 f"same choice ({h['best']}): {h['same_choice']}, "
                 f"gap {h['distance_gap_m']:.0e} m",
                 f"{h['rhs_per_candidate']:.0f} RHS per candidate",
                 "yes" if h["step_s"] * scale < 2 else "no"))
    c = res["chains"]
    e_ours, e_mj = exponent(c, "ours_us"), exponent(c, "mujoco_us")
    costs = ", ".join(f"{n}: {c[n]['ours_us']:.1f}" for n in CHAINS)
    peer = ", ".join(f"{n}: {c[n]['mujoco_us']:.1f}" for n in CHAINS)
    rows.append(("4. RHS cost vs joints (3/7/14/28), exponent 7 -> 28", "<= n^1.2",
                 f"n^{e_ours:.2f} ({costs} us)", f"n^{e_mj:.2f} ({peer} us, mj_forward)",
                 f"{c[28]['ours_us'] / c[28]['mujoco_us']:.1f}x at 28",
                 "same RHS as the plain path (tests)", "-",
                 "yes" if e_ours <= 1.2 else "no"))
    k = res["campaign"]
    speedup = k["speedup"]
    rows.append((f"5. campaign, {k['runs']} runs on {k['workers']} cores", ">= 1.6x",
                 f"{k['pooled_s']:.2f} s", f"{k['serial_s']:.2f} s (one process)",
                 f"{speedup:.2f}x speed-up (median of "
                 + "/".join(f"{x:.2f}" for x in k["speedups"]) + ")",
                 "outputs " + ("byte-identical" if k["identical_outputs"] else "DIFFER"),
                 f"the machine's own speed-up for as many CPU-bound tasks of the same length: "
                 f"{k['machine_speedup']:.2f}x",
                 "yes" if speedup >= 1.6 else "no"))
    rows.extend(capture_rows(res.get("capture")))
    rows.extend(sweep_rows(res))
    widths = [max(len(str(row[i])) for row in rows) for i in range(len(rows[0]))]
    lines = []
    for j, row in enumerate(rows):
        lines.append("| " + " | ".join(str(x).ljust(w) for x, w in zip(row, widths,
                                                                       strict=True)) + " |")
        if j == 0:
            lines.append("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    return "\n".join(lines)


def capture_rows(c: dict | None) -> list[tuple]:
    """Table rows of target 6 (none when it was not run)."""
    if c is None:
        return []
    if "skipped" in c:
        return [("6. capture cost (paper-planar3, satellite-7dof)", "< 5 s, < 20 s",
                 f"skipped: {c['skipped']}", "-", "-", "-", "-", "-")]
    rows = []
    for name, r in c.items():
        median = "-" if r["median_s"] is None else f"{r['median_s']:.2f} s"
        met = "-" if r["median_s"] is None else ("yes" if r["median_s"] < r["goal_s"] else "no")
        rows.append((f"6. capture cost, {name}, {r['runs']} seeded cases", f"< {r['goal_s']:g} s",
                     f"{median} median (max {r['max_s'] or float('nan'):.2f} s)", "-", "-",
                     f"{r['captured']}/{r['runs']} captured, {len(r['errors'])} errors", "-",
                     met))
    return rows


def sweep_rows(res: dict) -> list[tuple]:
    """Table rows of targets 7 and 8 (those that ran)."""
    rows = []
    o = res.get("sweep_overhead")
    if o is not None:
        for name, what, margin in (("pool", "local pool", "10 %"),
                                   ("dask", "Dask LocalCluster", "20 %")):
            rows.append((
                f"7. sweep, {o['runs']} 1 s runs, {what} of 2 workers",
                f"within {margin} of the machine's 2-process speed-up",
                f"{o[name + '_s']:.1f} s, {o[name + '_speedup']:.2f}x",
                f"{o['serial_s']:.1f} s in one process ({o['serial_per_run_ms']:.1f} ms/run)",
                f"{o[name + '_overhead_ms']:.2f} ms/run overhead, {o[name + '_cpu_s']:.1f} s CPU "
                f"(one process {o['serial_cpu_s']:.1f} s)",
                "rows " + ("identical" if o["identical_rows"] else "DIFFER"),
                f"machine's own speed-up {o['machine_speedup']:.2f}x (median of "
                f"{o['rounds']} rounds; {o['machine_speedup_low']:.2f}-"
                f"{o['machine_speedup_high']:.2f}x), speed-ups "
                + "/".join(f"{x:.2f}" for x in o[name + "_speedups"]),
                "yes" if o[name + "_speedup"] >= o[name + "_goal"] else "no"))
    m = res.get("sweep_memory")
    if m is not None:
        rows.append((f"8. sweep memory, {m['runs']} trivial runs, local pool", "< 500 MB",
                     f"{m['peak_mb']:.0f} MB peak (parent)", f"{m['wall_s']:.0f} s",
                     "-", f"{m['rows']} rows read by pandas, ids unique: {m['unique_ids']}",
                     f"{m['chunks']} chunks", "yes" if m["peak_mb"] < 500 else "no"))
    return rows


def notes(res: dict) -> str:
    out = []
    for r in res["closed_loop"]:
        out.append(
            f"- {r['model']}: with 2001 recorded samples (output_dt = "
            f"{r['duration_s'] / 2000:g} s) our run takes "
            f"{r['ours_recorded_s'] * 1e3:.1f} ms; the tests' plain oracle (plain RHS, "
            f"scipy's solve_ivp) "
            f"{r['ours_plain_s'] * 1e3:.1f} ms at the same tolerance; MuJoCo's next larger "
            f"step gives error {r['mujoco_next_step_error'] or float('nan'):.1e}, drift "
            f"{r['mujoco_next_step_drift'] or float('nan'):.1e}. For the final-state error "
            f"alone MuJoCo could step h = {r['mujoco_error_only_step_s'] * 1e3:g} ms "
            f"({r['mujoco_error_only_s'] * 1e3:.1f} ms, drift "
            f"{r['mujoco_error_only_drift']:.1e}): "
            f"{r['ours_s'] / r['mujoco_error_only_s']:.2f}x.")
    c = res["chains"]
    out.append("- RHS, the tests' plain oracle: " + ", ".join(
        f"{n}: {c[n]['plain_us']:.1f} us" for n in CHAINS))
    return "\n".join(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats and candidates")
    parser.add_argument("--json", type=Path, help="also write the figures to this file")
    parser.add_argument("--skip", nargs="*", default=[],
                        choices=["closed_loop", "paper", "hdc", "chains", "campaign",
                                 "capture", "sweep_overhead", "sweep_memory"])
    args = parser.parse_args(argv)
    repeats, calls = (3, 300) if args.quick else (7, 2000)
    import mujoco
    import pinocchio

    print(f"python {platform.python_version()}, pinocchio {pinocchio.__version__}, "
          f"mujoco {mujoco.__version__}, numpy {np.__version__}, {os.cpu_count()} CPUs, "
          f"{platform.processor() or platform.machine()}; load average "
          f"{os.getloadavg()[0]:.2f}", flush=True)
    res = {}
    steps = {
        "closed_loop": lambda: [closed_loop(name, 1, QUICK_DURATION) if args.quick
                                else closed_loop(name, repeats) for name in SETUPS],
        "paper": lambda: paper(args.quick),
        "hdc": lambda: hdc_step(6 if args.quick else 70),
        "chains": lambda: chains(repeats, calls),
        "campaign": lambda: campaign(4, 1) if args.quick else campaign(8),
        "capture": lambda: capture_cost(2 if args.quick else CAPTURE_COUNT),
        "sweep_overhead": lambda: sweep_overhead(200 if args.quick else OVERHEAD_RUNS),
        "sweep_memory": lambda: sweep_memory(2000 if args.quick else MEMORY_RUNS),
    }
    for key, step in steps.items():
        if key in args.skip:
            continue
        start = time.perf_counter()
        res[key] = step()
        print(f"  {key}: {time.perf_counter() - start:.1f} s", file=sys.stderr, flush=True)
    if all(key in res for key in ("closed_loop", "paper", "hdc", "chains", "campaign")):
        print()
        print(table(res))
        print()
        print(notes(res))
    else:
        rows = capture_rows(res.get("capture")) + sweep_rows(res)
        if rows:
            print("\n" + "\n".join(" | ".join(row) for row in rows))
    if args.json:
        args.json.write_text(json.dumps(res, indent=2, default=float))
    print(f"\nload average at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
