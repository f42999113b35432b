"""Mutation check: each mutation breaks the code in one known way; the named tests must fail.

For every row of MUTATIONS the script copies ``src/``, ``tests/`` and ``pyproject.toml``
into a temporary directory, replaces the row's exact ``old`` snippet (it must occur exactly
once in its file) by ``new``, and runs the row's tests there with ``pytest -x -q -n 0``, with
PYTHONPATH pointing at the copy. A mutation is *caught* when pytest fails, *survived*
when it passes. One table is printed; the exit code is 1 if a mutation survived, a
snippet was not found exactly once, or a run timed out.

    python benchmarks/mutation_check.py            # all mutations
    python benchmarks/mutation_check.py 1 4        # only mutations 1 and 4
    python benchmarks/mutation_check.py --list     # the table, nothing run

When code moves, update ``path`` and ``old`` here (tests/test_mutation_specs.py checks
that every snippet is still found exactly once).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TIMEOUT_S = 900


@dataclass(frozen=True)
class Mutation:
    path: str  # relative to the repository root
    old: str
    new: str
    tests: tuple[str, ...]  # test files or node ids, relative to the repository root
    description: str


MUTATIONS = [
    Mutation(
        "src/reactionless/dynamics/reactionless.py",
        "x[..., part.dependent] = -np.linalg.solve(H[..., part.dependent], b)[..., 0]",
        "x[..., part.dependent] = np.linalg.solve(H[..., part.dependent], b)[..., 0]",
        ("tests/test_joint_space.py",),
        "partitioned_rates (eq. 7): sign of the dependent rates flipped",
    ),
    Mutation(
        "src/reactionless/planning/hybrid.py",
        "continue_motion=params.smooth_transition,",
        "continue_motion=False,",
        ("tests/test_hybrid_transition.py",),
        "hybrid: smooth transition switched off",
    ),
    Mutation(
        "src/reactionless/control/pd.py",
        "return kp * (q_d - q) + kd * (qd_d - qd)",
        "return kp * (q_d - q) + kd * (0.0 * qd_d - qd)",
        ("tests/test_mujoco_oracle.py::test_pd_run_with_a_moving_reference_matches_reactionless_rk4",),
        "PD (14): feed-forward qd_d dropped",
    ),
    Mutation(
        "src/reactionless/dynamics/reactionless.py",
        "return centroidal_joint_map(model, at, data=data)[..., rows, :]",
        "return -centroidal_joint_map(model, at, data=data)[..., rows, :]",
        ("tests/test_coupling_oracle.py", "tests/test_inspect.py"),
        "coupling_inertia (eq. 3) returns -H~bm",
    ),
    Mutation(
        "src/reactionless/dynamics/reactionless.py",
        "return at.Ag[..., rows, model.nb :]",
        "return -at.Ag[..., rows, model.nb :]",
        ("tests/test_core_oracles.py",),
        "coupling_inertia (eq. 3) of a KinematicPass returns -H~bm",
    ),
    Mutation(
        "src/reactionless/dynamics/pipeline.py",
        "out[k] = pin.computeCentroidalDynamicsDerivatives(pm, data, qk, v, a)[0][:, nb:]",
        "out[k] = 0.5 * pin.computeCentroidalDynamicsDerivatives(pm, data, qk, v, a)[0][:, nb:]",
        ("tests/test_physics.py::test_coupling_derivative_against_central_differences",
         "tests/test_capture.py::test_transcription_jacobian_matches_its_residuals"),
        "the derivative of eq. (3)'s momentum halved",
    ),
    Mutation(
        "src/reactionless/dynamics/reactionless.py",
        "        return -B\n    return -np.linalg.solve(Ag[..., :nb], Ag[..., nb:])",
        "        return B\n    return np.linalg.solve(Ag[..., :nb], Ag[..., nb:])",
        ("tests/test_coupling_oracle.py::test_momentum_base_map_equals_mujocos",),
        "momentum_base_map: sign of B flipped",
    ),
    Mutation(
        "src/reactionless/dynamics/reactionless.py",
        "return np.eye(H.shape[-1]) - Ht @ X",
        "return np.eye(H.shape[-1]) + Ht @ X",
        ("tests/test_joint_space.py::test_pseudo_inverse_reference_is_reactionless",),
        "null_space_projector (eq. 13): E + H^+ H instead of E - H^+ H",
    ),
    Mutation(
        "src/reactionless/dynamics/reactionless.py",
        "return float(np.sqrt(d)) if d > 0.0 else 0.0",
        "return float(d) if d > 0.0 else 0.0",
        ("tests/test_inspect.py",),
        "singularity_index (eq. 18): square root dropped",
    ),
    Mutation(
        "src/reactionless/control/profiles.py",
        "c = -15 * v + (8 * vI + 7 * vF)",
        "c = -15 * v + (7 * vI + 7 * vF)",
        ("tests/test_quintic.py",),
        "quintic (17): coefficient of xdot_I in c changed 8 -> 7",
    ),
    Mutation(
        "src/reactionless/dynamics/eom.py",
        "M = T @ M_l @ T.T",
        "M = T @ M_l @ T",
        ("tests/test_physics.py::test_mass_matrix_is_symmetric_positive_definite",),
        "equations_of_motion: M to the mixed convention with T instead of T^T on the right",
    ),
    Mutation(
        "src/reactionless/dynamics/impact.py",
        "nu_after = np.linalg.solve(M_after, M @ nu + SJ.T @ G @ V)",
        "nu_after = np.linalg.solve(M_after, M @ nu)",
        ("tests/test_absorption.py",),
        "weld_impact: the target's own momentum left out",
    ),
    Mutation(
        "src/reactionless/model/robot.py",
        "pin.Inertia(mass, c, inertia), frame.placement)",
        "pin.Inertia(mass, c, inertia), pin.SE3.Identity())",
        ("tests/test_absorption.py",),
        "with_payload: the body placed at the joint instead of the end-effector frame",
    ),
    Mutation(
        "src/reactionless/planning/absorption.py",
        "kd=2.0 * frequency,",
        "kd=frequency,",
        ("tests/test_absorption.py",),
        "absorb: the hold under-damped",
    ),
    Mutation(
        "src/reactionless/planning/targets.py",
        "np.cross(moments * w, w) / moments])",
        "np.cross(w, moments * w) / moments])",
        ("tests/test_targets.py",),
        "a tumbling target: Euler's equations with the gyroscopic term's sign flipped",
    ),
    Mutation(
        "src/reactionless/planning/gaits.py",
        "            areas = share * gait.areas\n",
        "            areas = -share * gait.areas\n",
        ("tests/test_gaits.py::test_a_gait_closed_in_stages_gets_where_loops_at_one_site_fall_short",),
        "a stage of a gait closed in stages loops the wrong way round",
    ),
]


def snippet_count(m: Mutation, root: Path = ROOT) -> int:
    """How often ``m.old`` occurs in its file under ``root`` (0 if the file is missing)."""
    path = root / m.path
    return path.read_text().count(m.old) if path.is_file() else 0


def run_one(m: Mutation) -> tuple[str, float, str]:
    """Apply ``m`` in a temporary copy and run its tests: (result, seconds, last line)."""
    if snippet_count(m) != 1:
        return "snippet-not-unique", 0.0, f"found {snippet_count(m)} times"
    with tempfile.TemporaryDirectory(prefix="mutation-") as tmp:
        work = Path(tmp)
        ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".pytest_cache",
                                        ".hypothesis")
        for name in ("src", "tests"):
            shutil.copytree(ROOT / name, work / name, ignore=ignore)
        shutil.copy2(ROOT / "pyproject.toml", work / "pyproject.toml")
        target = work / m.path
        target.write_text(target.read_text().replace(m.old, m.new))
        env = {**os.environ, "PYTHONPATH": str(work / "src"), "PYTHONDONTWRITEBYTECODE": "1"}
        where = subprocess.run(
            [sys.executable, "-c", "import reactionless; print(reactionless.__file__)"],
            cwd=work, env=env, capture_output=True, text=True)
        if not where.stdout.strip().startswith(str(work)):
            return "wrong-import", 0.0, where.stdout.strip() or where.stderr.strip()[-200:]
        start = time.perf_counter()
        try:
            proc = subprocess.run(
                # one process (-n 0): under pytest-xdist, -x ends a failing run with exit 2
                [sys.executable, "-m", "pytest", "-x", "-q", "-n", "0", "-p", "no:cacheprovider",
                 *m.tests],
                cwd=work, env=env, capture_output=True, text=True, timeout=TIMEOUT_S)
        except subprocess.TimeoutExpired:
            return "timeout", time.perf_counter() - start, f"over {TIMEOUT_S} s"
        seconds = time.perf_counter() - start
        lines = [ln for ln in proc.stdout.splitlines() if ln.strip()]
        last = lines[-1] if lines else proc.stderr.strip()[-200:]
        if proc.returncode == 0:
            return "SURVIVED", seconds, last
        if proc.returncode == 1:
            return "caught", seconds, last
        return f"error (pytest exit {proc.returncode})", seconds, last


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("numbers", nargs="*", type=int, help="1-based mutation numbers")
    parser.add_argument("--list", action="store_true", help="print the table, run nothing")
    args = parser.parse_args(argv)
    chosen = args.numbers or list(range(1, len(MUTATIONS) + 1))
    rows, bad = [], False
    for k in chosen:
        m = MUTATIONS[k - 1]
        if args.list:
            result, seconds, last = f"snippet x{snippet_count(m)}", 0.0, ""
        else:
            result, seconds, last = run_one(m)
            print(f"[{k}] {result} ({seconds:.0f} s): {m.description}", file=sys.stderr,
                  flush=True)
        bad |= result not in ("caught", "snippet x1")
        rows.append((k, m, result, seconds, last))
    print("| # | mutation | file | tests | result | s | pytest's last line |")
    print("|---|---|---|---|---|---|---|")
    for k, m, result, seconds, last in rows:
        tests = ", ".join(t.removeprefix("tests/") for t in m.tests)
        print(f"| {k} | {m.description} | {m.path.removeprefix('src/reactionless/')} | "
              f"{tests} | {result} | {seconds:.0f} | {last} |")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
