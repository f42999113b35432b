"""Published arms on a satellite bus: URDFs of the installed ``example-robot-data`` package.

Nothing of a published URDF is copied into this repository: :func:`published_urdf` finds
the file in the installed package at run time and :func:`mount_on_satellite` wraps its
text into a satellite URDF (a new root link ``bus``, a fixed mount joint, meshes and
joint dynamics stripped, a gripper's prismatic fingers frozen).
``examples/mount_published_arm.py`` and ``benchmarks/arms.py`` both build their Panda
this way.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

from reactionless.errors import ModelError
from reactionless.model.urdf import _parse_robot, freeze_joint


def published_urdf(relative: str) -> Path:
    """Path of a URDF shipped by the installed ``example-robot-data`` package.

    ``relative`` is the path below the package's ``robots`` folder (for instance
    ``panda_description/urdf/panda.urdf``). The pip wheel installs its robots under
    ``cmeel.prefix/share/example-robot-data/robots`` (no Python module); older releases had
    an ``example_robot_data`` module with the model folder.

    Raises
    ------
    FileNotFoundError
        When the package or the file is not there.
    """
    candidates = []
    try:
        dist = metadata.distribution("example-robot-data")
        candidates.append(Path(dist.locate_file(
            "cmeel.prefix/share/example-robot-data/robots")) / relative)
    except metadata.PackageNotFoundError:
        pass
    try:
        from example_robot_data.path import EXAMPLE_ROBOT_DATA_MODEL_DIR
        candidates.append(Path(EXAMPLE_ROBOT_DATA_MODEL_DIR) / relative)
    except ImportError:
        pass
    for path in candidates:
        if path.is_file():
            return path
    raise FileNotFoundError(
        f"{relative} not found: install the package example-robot-data "
        "(pip install example-robot-data)"
    )


def mount_on_satellite(arm_urdf: str, *, root_link: str, mount_xyz, bus_mass: float,
                       bus_edge: float, source: str = "a published URDF") -> str:
    """Wrap an arm's URDF text into a satellite URDF: root link ``bus`` + fixed mount joint.

    The bus is a uniform cube of ``bus_mass`` kg and edge ``bus_edge`` m (inertia
    ``m a^2 / 6`` kg m^2 on each axis about its centre, the bus frame's origin); the fixed
    joint ``bus_to_<arm>`` puts ``root_link`` at ``mount_xyz`` (3,) m in the bus frame, axes
    aligned. Visual and collision elements, joint ``dynamics``, ``safety_controller``,
    ``calibration`` and ``mimic`` elements are removed; prismatic joints (a gripper's
    fingers) become fixed; transmissions, materials and simulator tags are dropped.
    Inertial data, joint axes, origins and limits stay as published. ``source`` names the
    original in the header comment.

    Raises
    ------
    ModelError
        If the text is not a URDF or has no link ``root_link``.
    """
    robot = _parse_robot(arm_urdf, source)
    if root_link not in {link.get("name") for link in robot.findall("link")}:
        raise ModelError(f"{source}: the arm has no link '{root_link}'")
    for link in robot.findall("link"):
        for child in link.findall("visual") + link.findall("collision"):
            link.remove(child)
    for joint in robot.findall("joint"):
        for tag in ("dynamics", "safety_controller", "calibration", "mimic"):
            for child in joint.findall(tag):
                joint.remove(child)
        if joint.get("type") == "prismatic":
            freeze_joint(joint, 0.0, source)
    for child in list(robot):
        if child.tag not in ("link", "joint"):  # transmissions, gazebo tags, materials
            robot.remove(child)
    arm_name = robot.get("name", "arm")
    inertia = bus_mass * bus_edge**2 / 6.0
    bus = ET.Element("link", name="bus")
    inertial = ET.SubElement(bus, "inertial")
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=f"{bus_mass}")
    ET.SubElement(inertial, "inertia", ixx=f"{inertia}", iyy=f"{inertia}", izz=f"{inertia}",
                  ixy="0", ixz="0", iyz="0")
    mount = ET.Element("joint", name=f"bus_to_{arm_name}", type="fixed")
    ET.SubElement(mount, "parent", link="bus")
    ET.SubElement(mount, "child", link=root_link)
    ET.SubElement(mount, "origin", xyz=" ".join(f"{v}" for v in mount_xyz), rpy="0 0 0")
    robot.insert(0, mount)
    robot.insert(0, bus)
    robot.set("name", f"{arm_name}_on_satellite")
    ET.indent(robot)
    header = (f"<!-- Written by reactionless.model.published from {source}: a {bus_mass:g} kg "
              "bus, meshes and joint dynamics stripped. -->")
    return header + "\n" + ET.tostring(robot, encoding="unicode") + "\n"
