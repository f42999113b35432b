"""Your own arm from a URDF on a free-floating satellite: inspect it, then move it reactionlessly.

``examples/scenarios/planar_arm.urdf`` is a 3-link arm (0.8 m, 0.8 m, 0.5 m; 8, 8, 4 kg)
on a 300 kg satellite "bus", below a dummy "world" root link. This script

1. mounts it on a free-floating base with ``FloatingBaseModel.from_urdf(..., base_link=
   "bus", end_effector="tool0")`` (planar: the base moves in x, y and yaw);
2. evaluates, at the start configuration, the coupling inertia ``H~bm`` (eq. 3), the
   reaction null space (joint rates that leave the base still), the Generalized Jacobian
   ``J_g`` (eq. 4), ``H~bh`` (eq. 5) and the singularity index ``S`` (eq. 18), and checks
   that a joint motion in the null space pushes no angular momentum into the base;
3. drives the end-effector to a target with reactionless task-space control (eq. 15-18) and
   with the GJM baseline, and compares how much each turns the satellite.

Outputs in OUT_DIR (default ``results/examples/own_urdf_arm``): ``task_space_overview.png``,
``task_space_vs_gjm.png`` and ``metrics.json``. A few seconds.

    python examples/own_urdf_arm.py [OUT_DIR]

Any URDF works the same way (serial or branched, ``kind="spatial"`` for a 6-DOF base);
``reactionless inspect arm.urdf --base-link bus --end-effector tool0`` prints step 2.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np

from reactionless import FloatingBaseModel
from reactionless.dynamics import (
    coupling_inertia,
    end_effector_position,
    generalized_jacobian,
    reaction_null_space,
    singularity_index,
    task_coupling,
)
from reactionless.planning import RunContext, run_strategy
from reactionless.plots import compare_results, save_figure

URDF = Path(__file__).resolve().parent / "scenarios" / "planar_arm.urdf"
DEFAULT_OUT = Path("results/examples/own_urdf_arm")
Q_START = [0.5, -1.0, 0.8]  # rad
TARGET = [2.2, -0.3]  # m, inertial frame


def main(argv: list[str]) -> int:
    out = Path(argv[0]) if argv else DEFAULT_OUT
    np.set_printoptions(precision=4, suppress=True)

    # 1. the model
    model = FloatingBaseModel.from_urdf(URDF, kind="planar", base_link="bus",
                                        end_effector="tool0")
    print(f"{model.name}: {model.kind}, joints {model.joint_names}, total mass "
          f"{model.total_mass:.1f} kg")
    print(f"n = {model.n} joints, m = {model.m} reactionless constraint(s), "
          f"degree of redundancy n - m = {model.degree_of_redundancy}")

    # 2. the reactionless quantities at the start (base at rest at the origin)
    state = model.state(Q_START)
    Hbm = coupling_inertia(model, state)  # (m, n), kg m^2
    Jg = generalized_jacobian(model, state)  # (3, n): [v_x, v_y, omega_z] per joint rate
    N = reaction_null_space(model, state)  # (n, n - m), orthonormal
    Hbh = task_coupling(model, state)  # (m, 3)
    S = singularity_index(Hbh[:, [2]])  # omega_z is the dependent task velocity
    print(f"end-effector at {end_effector_position(model, state)} m")
    print(f"H~bm (eq. 3) =\n{Hbm}")
    print(f"J_g (eq. 4) =\n{Jg}")
    print(f"reaction null space basis =\n{N}")
    print(f"H~bh (eq. 5) = {Hbh}, singularity index S (eq. 18) = {S:.4g}")
    qd = N @ np.ones(model.degree_of_redundancy)  # any mix of the basis, rad/s
    print(f"a null-space joint rate {qd} rad/s: H~bm qd = {Hbm @ qd} kg m^2/s "
          f"(nothing for the base), end-effector twist J_g qd = {Jg @ qd}")
    assert np.allclose(Hbm @ qd, 0.0, atol=1e-9 * np.abs(Hbm).max())

    # 3. reach a target without turning the base, and the GJM baseline for comparison
    ctx = RunContext(kp=49.0, kd=14.0, output_dt=0.02)
    runs = {
        "task_space": run_strategy(model, state, "task-space",
                                   {"target": TARGET, "duration": 15.0}, ctx),
        "gjm": run_strategy(model, state, "gjm", {"target": TARGET, "duration": 15.0}, ctx),
    }
    for key, result in runs.items():
        m = result.metrics
        print(f"{key:>10}: {result.status} ({result.message}); base turned "
              f"{math.degrees(m['base_attitude_change_rad']):.4f} deg, final error "
              f"{m['final_position_error_m']:.4f} m, max |torque| {m['max_abs_torque_nm']:.3f} N m")

    out.mkdir(parents=True, exist_ok=True)
    save_figure(runs["task_space"].plot("overview"), out / "task_space_overview.png")
    save_figure(compare_results(runs, title=f"{model.name}: task space vs GJM"),
                out / "task_space_vs_gjm.png")
    summary = {
        "model": {"name": model.name, "n": model.n, "m": model.m,
                  "degree_of_redundancy": model.degree_of_redundancy},
        "start": {"q_rad": Q_START, "H_bm": Hbm.tolist(), "J_g": Jg.tolist(),
                  "reaction_null_space": N.tolist(), "H_bh": Hbh.tolist(),
                  "singularity_index": S},
        "runs": {k: r.metrics for k, r in runs.items()},
    }
    (out / "metrics.json").write_text(json.dumps(summary, indent=2))
    print(f"outputs in {out.resolve()}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
