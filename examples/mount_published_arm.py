"""A published arm on a satellite: Franka Emika Panda (from ``example-robot-data``) on a bus.

The Panda's URDF (7 revolute joints, 18 kg, Apache-2.0, shipped by the ``example-robot-data``
package) is read from the installed package at run time -- nothing of it is copied into this
repository. This script

1. finds ``panda_description/urdf/panda.urdf`` in the installed package;
2. wraps it into a satellite URDF: a new root link ``bus`` (a uniform 1 m cube of 250 kg,
   inertia 41.7 kg m^2 on each axis about its CoM) and a fixed joint ``bus_to_panda`` that
   puts the arm's root ``panda_link0`` on the cube's +z face; visuals, collision meshes,
   joint dynamics and safety controllers are stripped (no mesh files are needed, no joint
   friction in free space), and the two gripper fingers are frozen (their prismatic joints
   become fixed: a closed gripper), so the model has the arm's 7 joints;
3. writes it as ``panda_on_satellite.urdf`` next to the scenario
   ``examples/scenarios/panda_on_satellite.toml`` (the scenario names it by that relative
   path), loads the scenario and runs it: reactionless task-space control (eq. 15-18) of
   the tool centre point ``panda_hand_tcp`` to a target 0.25 m away, with per-joint PD
   gains ``49 I_i``, ``14 I_i`` (the paper's 7 rad/s loop scaled to each joint's inertia,
   written in the scenario's ``[control]``);
4. runs the GJM baseline to the same target from the same start and prints both runs'
   metrics, and whether the joints stayed within the Panda's published joint limits.

    python examples/mount_published_arm.py [OUT_DIR] [--scenario TOML]

OUT_DIR (default ``results/examples/mount_published_arm``) receives ``task_space/`` and
``gjm/`` run folders (as ``reactionless run`` writes them) and ``summary.json``.
``--scenario`` (default ``examples/scenarios/panda_on_satellite.toml``): the URDF is written
next to it. Afterwards
``reactionless run examples/scenarios/panda_on_satellite.toml --out DIR`` runs the same
scenario from the command line. A few seconds.

To mount another arm, change :data:`ARM`: the URDF inside the package, the link to bolt
onto the bus, and where. The wrapping is :mod:`reactionless.model.published`
(``published_urdf``, ``mount_on_satellite``), which ``benchmarks/arms.py`` uses too.
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from reactionless.dynamics import equations_of_motion
from reactionless.model.published import (
    mount_on_satellite,
    published_urdf,
)
from reactionless.scenario import Scenario, write_run

HERE = Path(__file__).resolve().parent
SCENARIO = HERE / "scenarios" / "panda_on_satellite.toml"
URDF_NAME = "panda_on_satellite.urdf"
DEFAULT_OUT = Path("results/examples/mount_published_arm")

#: The published arm: its URDF inside example-robot-data, the link bolted onto the bus, and
#: the mount point on the bus (m, in the bus frame, at its CoM).
ARM = {
    "urdf": "panda_description/urdf/panda.urdf",
    "root_link": "panda_link0",
    "mount_xyz": (0.0, 0.0, 0.5),
}
#: The satellite bus: a uniform cube, mass kg and edge m.
BUS_MASS, BUS_EDGE = 250.0, 1.0


def suggested_gains(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """``49 I_i``, ``14 I_i`` at the start: the paper's 7 rad/s loop scaled to each joint."""
    inertia = np.diag(equations_of_motion(scenario.model, scenario.initial).H_m)
    return 49.0 * inertia, 14.0 * inertia


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--scenario", type=Path, default=SCENARIO)
    args = parser.parse_args(argv)

    source = published_urdf(ARM["urdf"])
    print(f"published arm: {source}")
    text = mount_on_satellite(source.read_text(), root_link=ARM["root_link"],
                              mount_xyz=ARM["mount_xyz"], bus_mass=BUS_MASS, bus_edge=BUS_EDGE,
                              source=f"example-robot-data's {ARM['urdf']}")
    urdf_path = args.scenario.resolve().parent / URDF_NAME
    urdf_path.write_text(text)
    print(f"satellite URDF: {urdf_path}")

    scenario = Scenario.from_toml(args.scenario)
    model = scenario.model
    masses = [inertia.mass for inertia in model.pin_model.inertias[1:]]
    print(f"model {model.name}: n = {model.n}, m = {model.m}, DOR = "
          f"{model.degree_of_redundancy}; base body {masses[0]:.2f} kg (the bus and the arm's "
          f"fixed root link), moving links {sum(masses[1:]):.2f} kg")
    kp, kd = suggested_gains(scenario)
    print("per-joint gains 49 I_i at the start:", np.array2string(kp, precision=3))
    print("                the scenario's kp:  ", np.array2string(
        np.broadcast_to(scenario.control.kp, (model.n,)), precision=3))

    runs = {"task_space": scenario,
            "gjm": scenario.with_strategy("gjm", {
                "target": scenario.resolved()["strategy"]["target"],
                "duration": scenario.resolved()["strategy"]["duration"]})}
    summary = {}
    for key, sc in runs.items():
        result = sc.run()
        write_run(result, sc, args.out / key)
        m = result.metrics
        inside = not m["joint_limits_violated"]  # the URDF's limits, on the model
        summary[key] = {k: m.get(k) for k in (
            "status", "captured", "capture_time_s", "final_position_error_m",
            "base_attitude_change_rad", "max_base_angular_velocity_rad_s",
            "max_abs_torque_nm", "min_singularity_index", "min_singularity_measure",
            "joint_limit_margin_rad")}
        summary[key]["within_joint_limits"] = inside
    summary["attitude_ratio_gjm_over_task_space"] = (
        summary["gjm"]["base_attitude_change_rad"]
        / summary["task_space"]["base_attitude_change_rad"])
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2))

    print(f"\n{'':<34}{'task space':>14}{'GJM':>14}")
    rows = [("status", "status", "{}"), ("capture time [s]", "capture_time_s", "{:.2f}"),
            ("final error [m]", "final_position_error_m", "{:.4f}"),
            ("base attitude change [rad]", "base_attitude_change_rad", "{:.3g}"),
            ("max base angular velocity [rad/s]", "max_base_angular_velocity_rad_s", "{:.3g}"),
            ("max |torque| [N m]", "max_abs_torque_nm", "{:.3g}"),
            ("min singularity index S", "min_singularity_index", "{:.3g}"),
            ("within the Panda's joint limits", "within_joint_limits", "{}")]
    for label, key, fmt in rows:
        cells = ["-" if summary[k][key] is None else fmt.format(summary[k][key])
                 for k in ("task_space", "gjm")]
        print(f"{label:<34}{cells[0]:>14}{cells[1]:>14}")
    print(f"\nGJM turns the bus {summary['attitude_ratio_gjm_over_task_space']:.2g} times more "
          f"than reactionless task-space control; outputs in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
