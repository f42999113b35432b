"""The paper's hybrid strategy and the GJM baseline, from the Python API.

Runs, on the paper's robot (satellite 500 kg, three 1 m links of 10 kg) from
q = [-1.3, 2.9, 2.6] rad to the target [2.8, -0.5] m with Kp = 49, Kd = 14:

* the hybrid (Sec. IV): holonomic distribution control for 10 s, then task-space control
  for 10 s;
* the conventional Generalized-Jacobian resolved motion rate control (not reactionless).

It prints the metrics that the paper's claims 3 and 4 are about and writes, into OUT_DIR
(default ``results/examples/paper_from_api``): ``hybrid_vs_gjm.png`` (the comparison),
``hybrid_path.png`` and ``metrics.json``. About 5-10 s.

    python examples/paper_from_api.py [OUT_DIR]

``reactionless paper --out DIR`` runs all four strategies of the paper with its figures.
"""

import json
import math
import sys
from pathlib import Path

from reactionless import builtin_model
from reactionless.experiments import OUR_PARAMETERS, PAPER_START, PAPER_TARGET
from reactionless.planning import RunContext, run_strategy
from reactionless.plots import compare_results, save_figure

DEFAULT_OUT = Path("results/examples/paper_from_api")


def main(argv: list[str]) -> int:
    out = Path(argv[0]) if argv else DEFAULT_OUT
    model = builtin_model("paper-planar3")
    start = model.state(PAPER_START)  # base at rest at the origin
    ctx = RunContext(kp=49.0, kd=14.0, tracking="pd", output_dt=0.01)  # the paper's eq. (14)
    ours = OUR_PARAMETERS  # what the paper leaves out: primitive speed, tolerances ...
    common = {"target": PAPER_TARGET, "capture_tolerance": ours["capture_tolerance"],
              "position_gain": ours["position_gain"], "settle_time": ours["settle_time"]}

    runs = {
        "hybrid": run_strategy(model, start, "hybrid", {
            **common, "hdc_duration": 10.0, "task_space_duration": 10.0, "window": 5.0,
            "primitive_speed": ours["primitive_speed"],
            "singularity_measure": ours["singularity_measure"],
            "singularity_threshold": ours["singularity_threshold"],
            "max_joint_rate": ours["max_joint_rate"],
        }, ctx),
        "gjm": run_strategy(model, start, "gjm",
                            {**common, "duration": ours["gjm_duration"]}, ctx),
    }

    print(f"{'':34}{'hybrid':>12}{'gjm':>12}")
    rows = [
        ("status", "status", str),
        ("capture time [s]", "capture_time_s", lambda v: f"{v:.2f}"),
        ("final error [m]", "final_position_error_m", lambda v: f"{v:.4f}"),
        ("base attitude change [deg]", "base_attitude_change_rad",
         lambda v: f"{math.degrees(v):.3f}"),
        ("max base ang. vel. change [deg/s]", "max_base_angular_velocity_change_rad_s",
         lambda v: f"{math.degrees(v):.3f}"),
        ("max |torque| [N m]", "max_abs_torque_nm", lambda v: f"{v:.3f}"),
        ("min singularity index S", "min_singularity_index", lambda v: f"{v:.3g}"),
    ]
    for label, key, fmt in rows:
        cells = [runs[k].metrics.get(key) for k in runs]
        print(f"{label:34}" + "".join(f"{'-' if v is None else fmt(v):>12}" for v in cells))
    ratio = (runs["gjm"].metrics["base_attitude_change_rad"]
             / runs["hybrid"].metrics["base_attitude_change_rad"])
    print(f"GJM turns the base {ratio:.0f}x more than the hybrid.")

    out.mkdir(parents=True, exist_ok=True)
    save_figure(compare_results(runs, title="Hybrid (reactionless) vs GJM"),
                out / "hybrid_vs_gjm.png")
    save_figure(runs["hybrid"].plot("path"), out / "hybrid_path.png")
    (out / "metrics.json").write_text(
        json.dumps({k: r.metrics for k, r in runs.items()}, indent=2))
    print(f"outputs in {out.resolve()}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
