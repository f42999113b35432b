"""Several strategies on the same target, side by side.

From the paper's start (q = [-1.3, 2.9, 2.6] rad) on its robot, to another target,
[1.5, -1.8] m, this script runs

* ``hdc``: holonomic distribution control, Algorithm 1 (reactionless primitives);
* ``task-space``: task-space control with the quintic of eq. (17) (reactionless);
* ``hybrid``: HDC for 10 s, then task space;
* ``gjm``: Generalized-Jacobian resolved motion rate control (turns the base);

prints a table of their metrics and writes, into OUT_DIR (default
``results/examples/compare_strategies``), ``comparison.png`` (``compare_results``: paths,
base angular velocity, base attitude change, torques) and ``metrics.json``. About 10 s.

    python examples/compare_strategies.py [OUT_DIR]
"""

import json
import math
import sys
from pathlib import Path

from reactionless import builtin_model
from reactionless.planning import RunContext, run_strategy
from reactionless.plots import compare_results, save_figure

DEFAULT_OUT = Path("results/examples/compare_strategies")
START = [-1.3, 2.9, 2.6]  # rad
TARGET = [1.5, -1.8]  # m
#: strategy kind -> its parameters besides the target (the rest are the defaults).
STRATEGIES = {
    "hdc": {"window": 5.0, "primitive_speed": 0.4, "max_time": 40.0},
    "task-space": {"duration": 30.0},
    "hybrid": {"hdc_duration": 10.0, "task_space_duration": 10.0},
    "gjm": {"duration": 20.0},
}


def main(argv: list[str]) -> int:
    out = Path(argv[0]) if argv else DEFAULT_OUT
    model = builtin_model("paper-planar3")
    start = model.state(START)
    # the paper's PD (14); coarser sampling than the paper's
    ctx = RunContext(kp=49.0, kd=14.0, tracking="pd", output_dt=0.02)
    runs = {}
    for kind, params in STRATEGIES.items():
        runs[kind.replace("-", "_")] = run_strategy(
            model, start, kind, {"target": TARGET, "capture_tolerance": 0.01, **params}, ctx)

    print(f"{'strategy':<12}{'status':<11}{'error [m]':>10}{'base turn [deg]':>17}"
          f"{'max |tau| [N m]':>17}{'wall [s]':>10}")
    for key, result in runs.items():
        m = result.metrics
        print(f"{key:<12}{result.status:<11}{m['final_position_error_m']:>10.4f}"
              f"{math.degrees(m['base_attitude_change_rad']):>17.4f}"
              f"{m['max_abs_torque_nm']:>17.3f}{m['wall_time_s']:>10.2f}")

    out.mkdir(parents=True, exist_ok=True)
    fig = compare_results(runs, title=f"Four strategies to the target {TARGET} m")
    save_figure(fig, out / "comparison.png")
    (out / "metrics.json").write_text(
        json.dumps({k: r.metrics for k, r in runs.items()}, indent=2))
    print(f"outputs in {out.resolve()}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
