"""URDFs as people write them: what MuJoCo loads loads here, what it refuses is one line.

Every arm URDF that ``example-robot-data`` ships is mounted on a satellite bus (as the Panda
example does) and loaded as published and with every ``<limit>`` removed (as space-robotics
URDFs are often written); MuJoCo, loading the same text, is the oracle for the joint count,
the total mass and which joints are limited.
"""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from reactionless import FloatingBaseModel, ModelError
from reactionless.cli import main
from reactionless.model import planar_chain_urdf
from reactionless.model.published import mount_on_satellite, published_urdf
from reactionless.scenario import Scenario

mujoco = pytest.importorskip("mujoco")

#: The arm URDFs of example-robot-data (below its robots folder). ur3.urdf has no links.
ARMS = [
    "panda_description/urdf/panda.urdf", "panda_description/urdf/panda_collision.urdf",
    "ur_description/urdf/ur3_robot.urdf", "ur_description/urdf/ur3_joint_limited_robot.urdf",
    "ur_description/urdf/ur3_gripper.urdf", "ur_description/urdf/ur5_robot.urdf",
    "ur_description/urdf/ur5_joint_limited_robot.urdf", "ur_description/urdf/ur5_gripper.urdf",
    "ur_description/urdf/ur10_robot.urdf", "ur_description/urdf/ur10_joint_limited_robot.urdf",
    "kinova_description/robots/kinova.urdf", "xarm_description/urdf/xarm7.urdf",
    "z1_description/urdf/z1.urdf", "so_arm_description/urdf/so100.urdf",
    "so_arm_description/urdf/so101.urdf", "asr_twodof_description/urdf/TwoDofs.urdf",
    "double_pendulum_description/urdf/double_pendulum.urdf",
    "double_pendulum_description/urdf/double_pendulum_simple.urdf",
    "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
    "baxter_description/urdf/baxter.urdf",
]


def _mounted(relative: str, strip_limits: bool = False) -> str:
    try:
        text = published_urdf(relative).read_text()
    except FileNotFoundError:
        pytest.skip("example-robot-data is not installed")
    robot = ET.fromstring(text)
    children = {j.find("child").get("link") for j in robot.findall("joint")}
    (root,) = [link.get("name") for link in robot.findall("link")
               if link.get("name") not in children]
    if strip_limits:
        for joint in robot.findall("joint"):
            for limit in joint.findall("limit"):
                joint.remove(limit)
        text = ET.tostring(robot, encoding="unicode")
    return mount_on_satellite(text, root_link=root, mount_xyz=(0.0, 0.0, 0.5),
                              bus_mass=250.0, bus_edge=1.0, source=relative)


def _mujoco(text: str):
    """MuJoCo's reading of URDF ``text`` (fixed links kept apart, ``world`` renamed)."""
    robot = ET.fromstring(text.replace('"world"', '"arm_world"'))
    robot.insert(0, ET.fromstring('<mujoco><compiler fusestatic="false" '
                                  'discardvisual="true"/></mujoco>'))
    return mujoco.MjModel.from_xml_string(ET.tostring(robot, encoding="unicode"))


@pytest.mark.parametrize("strip_limits", [False, True], ids=["as-published", "no-limits"])
@pytest.mark.parametrize("relative", ARMS, ids=[a.rsplit("/", 1)[1] for a in ARMS])
def test_published_arm_loads_as_mujoco_reads_it(relative, strip_limits):
    text = _mounted(relative, strip_limits)
    model = FloatingBaseModel.from_urdf(text)
    mj = _mujoco(text)
    assert mj.nv == model.n  # MuJoCo: the bus is welded to the world, the joints are the arm's
    assert model.total_mass == pytest.approx(mj.body_mass.sum(), rel=1e-9)
    lower, upper = model.joint_limits
    bounded = np.isfinite(lower) | np.isfinite(upper)
    np.testing.assert_array_equal(bounded, mj.jnt_limited.astype(bool))
    assert (model.joint_rate_limits > 0).all()
    if strip_limits:
        assert not bounded.any()
        continuous = text.count('type="continuous"')
        assert len(model.notes) == model.n - continuous
        assert all("no position limits" in note for note in model.notes)


def test_a_published_inertia_mujoco_refuses_is_one_line_naming_the_link():
    text = _mounted("finger_edu_description/robots/finger_edu.urdf")
    with pytest.raises(ModelError, match="link 'finger_lower_link'.*not positive definite"):
        FloatingBaseModel.from_urdf(text)


# ---------------------------------------------------------------------- hand-made cases
def _chain(**link3) -> str:
    """planar_chain_urdf(3) with link3's <inertial> replaced (``None``: removed)."""
    robot = ET.fromstring(planar_chain_urdf(3))
    link = next(el for el in robot.findall("link") if el.get("name") == "link3")
    inertial = link.find("inertial")
    if link3.get("remove"):
        link.remove(inertial)
    if "mass" in link3:
        inertial.find("mass").set("value", str(link3["mass"]))
    for key, value in link3.get("inertia", {}).items():
        inertial.find("inertia").set(key, str(value))
    return ET.tostring(robot, encoding="unicode")


@pytest.mark.parametrize("case, link3, message", [
    ("negative mass", {"mass": -10.0}, "link 'link3': negative mass -10 kg"),
    ("nan mass", {"mass": "nan"}, "link 'link3': the mass and inertia must be finite"),
    ("not positive definite", {"inertia": {"ixy": 2.0}}, "link 'link3': the inertia tensor "
                                                        "is not positive definite"),
    ("triangle inequality", {"inertia": {"izz": 5.0}}, "link 'link3': the inertia violates "
                                                      "the triangle inequality"),
    ("no inertial", {"remove": True}, "link 'link3' (moved by joint 'joint3') has no "
                                      "<inertial> mass"),
])
def test_unphysical_inertial_is_one_line_naming_the_link(case, link3, message):
    with pytest.raises(ModelError) as err:
        FloatingBaseModel.from_urdf(_chain(**link3), kind="planar")
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_a_massless_link_loads_when_allowed_and_says_so():
    text = _chain(remove=True)
    model = FloatingBaseModel.from_urdf(text, kind="planar", allow_massless=True)
    assert model.n == 3
    assert any("link 'link3'" in note and "allow_massless" in note for note in model.notes)


def test_a_massless_link_fixed_to_a_massive_one_is_not_massless():
    robot = ET.fromstring(_chain(remove=True))
    extra = ET.fromstring('<link name="weight"><inertial><mass value="2"/><inertia ixx="0.1" '
                          'iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>')
    weld = ET.fromstring('<joint name="weld" type="fixed"><parent link="link3"/>'
                         '<child link="weight"/></joint>')
    robot.extend([extra, weld])
    model = FloatingBaseModel.from_urdf(ET.tostring(robot, encoding="unicode"), kind="planar")
    assert model.notes == ()


def _tilted(axis: str) -> str:
    return planar_chain_urdf(3).replace('<axis xyz="0 0 1"/>', f'<axis xyz="{axis}"/>', 1)


def test_planar_kind_refuses_a_joint_not_about_z():
    with pytest.raises(ModelError, match="kind 'planar': joint 'joint1' moves the arm out of"):
        FloatingBaseModel.from_urdf(_tilted("0 1 0"), kind="planar")
    assert FloatingBaseModel.from_urdf(_tilted("0 1 0"), kind="spatial").n == 3
    assert FloatingBaseModel.from_urdf(_tilted("0 0 -1"), kind="planar").n == 3


# ---------------------------------------------------------------------- through the CLI
def test_inspect_and_run_note_an_unbounded_joint(tmp_path, capsys):
    text = planar_chain_urdf(3).replace(
        '<limit lower="-1e10" upper="1e10" effort="1e10" velocity="1e10"/>', "")
    (tmp_path / "arm.urdf").write_text(text)
    assert main(["inspect", str(tmp_path / "arm.urdf"), "--kind", "planar"]) == 0
    out = capsys.readouterr().out
    assert out.count("note: joint '") == 3 and "no position limits" in out
    scenario = Scenario.from_dict({
        "model": {"urdf": "arm.urdf", "kind": "planar"}, "initial": {"q": [0.1, 0.2, 0.3]},
        "strategy": {"kind": "joint-trajectory", "q_final": [0.2, 0.3, 0.4], "duration": 0.2}},
        base_dir=tmp_path)
    result = scenario.run()
    assert len(result.settings["model_notes"]) == 3
    assert np.isinf(scenario.model.joint_limits[0]).all()


def test_inspect_of_a_massless_link_is_one_line_and_allow_massless_passes(tmp_path, capsys):
    (tmp_path / "arm.urdf").write_text(_chain(remove=True))
    assert main(["inspect", str(tmp_path / "arm.urdf"), "--kind", "planar"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "link 'link3'" in err
    assert main(["inspect", str(tmp_path / "arm.urdf"), "--kind", "planar",
                 "--allow-massless"]) == 0
    assert "massless (allow_massless)" in capsys.readouterr().out
