"""examples/mount_published_arm.py: a published arm (the Panda of example-robot-data) on a bus.

The script reads the Panda's URDF from the installed package, wraps it into a satellite URDF
next to a copy of examples/scenarios/panda_on_satellite.toml, runs the scenario (reactionless
task-space control) and the GJM baseline, and writes the two runs and a summary. Checked:

* the wrapped URDF: root ``bus`` with the satellite's mass and inertia, a fixed joint to the
  arm's root, no meshes or visuals, the gripper frozen: 7 joints, m = 3, DOR = 4;
* the scenario's per-joint gains are the paper's loop scaled to each joint (49 I_i, 14 I_i);
* the reactionless run captures the target within the Panda's joint limits and turns the
  bus more than 100 times less than GJM; its kinematic law leaves the base still
  (< 1e-12 rad/s).
"""

import json
import runpy
import shutil
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from reactionless.dynamics import equations_of_motion, momentum_base_map
from reactionless.planning.kinematics import ZeroMomentumKinematics
from reactionless.planning.task_space import task_space_rates
from reactionless.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "examples" / "mount_published_arm.py"
SCENARIO = ROOT / "examples" / "scenarios" / "panda_on_satellite.toml"

try:
    metadata.distribution("example-robot-data")
    HAVE_ERD = True
except metadata.PackageNotFoundError:
    HAVE_ERD = False

pytestmark = pytest.mark.skipif(
    not HAVE_ERD, reason="the example-robot-data package (the published Panda URDF) is not "
    "installed; pip install -e '.[test]' brings it")


@pytest.fixture(scope="module")
def mounted(tmp_path_factory):
    """Run the script on a copy of the scenario; return (folder, output folder, stdout)."""
    folder = tmp_path_factory.mktemp("panda")
    scenario = folder / SCENARIO.name
    shutil.copy(SCENARIO, scenario)
    out = folder / "out"
    script = runpy.run_path(str(SCRIPT))
    assert script["main"]([str(out), "--scenario", str(scenario)]) == 0
    assert script["DEFAULT_OUT"] == Path("results/examples/mount_published_arm")
    return folder, out, script


def test_wrapped_urdf_is_a_satellite_with_the_arm(mounted):
    folder, _, script = mounted
    text = (folder / script["URDF_NAME"]).read_text()
    robot = ET.fromstring(text)
    links = {link.get("name"): link for link in robot.findall("link")}
    assert "bus" in links and "panda_hand_tcp" in links
    assert float(links["bus"].find("inertial/mass").get("value")) == 250.0
    assert float(links["bus"].find("inertial/inertia").get("ixx")) == pytest.approx(250 / 6)
    mount = [j for j in robot.findall("joint") if j.find("parent").get("link") == "bus"]
    assert len(mount) == 1 and mount[0].get("type") == "fixed"
    assert mount[0].find("child").get("link") == "panda_link0"
    assert not robot.findall(".//visual") and not robot.findall(".//collision")
    assert "<mesh" not in text and "package://" not in text
    moving = [j.get("name") for j in robot.findall("joint") if j.get("type") != "fixed"]
    assert moving == [f"panda_joint{k}" for k in range(1, 8)]
    model = Scenario.from_toml(folder / SCENARIO.name).model
    assert (model.kind, model.n, model.m, model.degree_of_redundancy) == ("spatial", 7, 3, 4)
    assert model.base_link == "bus" and model.ee_frame == "panda_hand_tcp"


def test_scenario_gains_scale_the_paper_loop_to_each_joint(mounted):
    folder, _, _ = mounted
    s = Scenario.from_toml(folder / SCENARIO.name)
    inertia = np.diag(equations_of_motion(s.model, s.initial).H_m)
    np.testing.assert_allclose(np.array(s.control.kp) / inertia, 49.0, rtol=5e-3)
    np.testing.assert_allclose(np.array(s.control.kd) / inertia, 14.0, rtol=5e-3)


def test_reactionless_run_captures_and_turns_the_bus_far_less_than_gjm(mounted):
    _, out, _ = mounted
    summary = json.loads((out / "summary.json").read_text())
    ts, gjm = summary["task_space"], summary["gjm"]
    assert ts["status"] == "captured" and gjm["status"] == "captured"
    assert ts["final_position_error_m"] <= 0.01 * (1 + 1e-9)
    assert ts["within_joint_limits"]
    assert ts["base_attitude_change_rad"] < 1e-4
    assert summary["attitude_ratio_gjm_over_task_space"] > 100.0
    metrics = json.loads((out / "task_space" / "metrics.json").read_text())
    assert metrics["settings"]["scenario"]["control"]["kp"][6] == pytest.approx(0.32732)


def test_task_space_law_leaves_the_bus_still(mounted):
    folder, _, _ = mounted
    s = Scenario.from_toml(folder / SCENARIO.name)
    kin = ZeroMomentumKinematics(s.model, s.initial)
    terms = kin.terms(kin.initial_vector(s.initial))
    qd, S = task_space_rates(s.model, terms, np.array([0.02, 0.04, 0.08]))
    assert S > 0.05
    base = momentum_base_map(s.model, s.initial.replace(qd=qd)) @ qd
    assert np.linalg.norm(base[3:6]) < 1e-12
