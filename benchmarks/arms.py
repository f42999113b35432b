"""The arms of the capture benchmark sets: four fixed ones and seeded random ones.

Every arm is an :class:`Arm`: a name, a :class:`~reactionless.FloatingBaseModel`, its
documented starts (joint angles, rad, the base at rest at the origin), the joint limits
the cases are drawn within, and the bus box (to keep targets out of the bus). Every URDF
is written here by Python, except the Panda's, which is read from the installed
``example-robot-data`` package and wrapped by :mod:`reactionless.model.published`.

``paper-planar3``
    The paper's robot (built-in); starts: the paper's ``[-1.3, 2.9, 2.6]`` and two more.
``satellite-7dof``
    The built-in 7-DOF arm; starts: the documented pair's ``q0`` and the gain pose.
``panda-bus``
    The Franka Panda (7 joints, published limits) on a 250 kg, 1 m cube, mounted as
    ``examples/mount_published_arm.py`` mounts it; start: Franka's "ready" pose.
``anthro6-850kg``
    A 6-joint anthropomorphic arm (yaw, pitch, pitch, roll, pitch, roll; 58 kg, 3.0 m
    reach) on an 800 kg bus with two 25 kg solar panels (:func:`anthro6_urdf`).
``xarm7-bus``, ``ur5-bus``, ``kinova6-bus``, ``z1-bus``, ``ur10-bus``, ``so101-bus``, ``baxter-bus``
    Other arms of ``example-robot-data`` (UFactory xArm 7, Universal Robots UR5 and UR10,
    Kinova Jaco 2 with 6 joints, Unitree Z1, the SO-101 with its gripper's jaw off the tool
    frame's chain, Rethink Baxter's left gripper with every other joint of the robot but
    its finger slides), each on the Panda's 250 kg, 1 m cube as published
    (:data:`PUBLISHED_ARMS`); start: the middle of each joint's range (within +-pi).
``random{n}-s{seed}`` (n = 5..7), ``planar{n}-s{seed}`` (n = 3..4)
    :func:`random_arm` and :func:`random_planar_arm`: arms the project has never seen.

    python benchmarks/arms.py [NAME ...]     # print each arm's summary
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from functools import cache

import numpy as np

from reactionless import FloatingBaseModel, builtin_model
from reactionless.errors import ModelError
from reactionless.experiments.paper import PAPER_SETUPS, PAPER_START
from reactionless.model.builtin import SATELLITE_7DOF_BASE, SATELLITE_7DOF_HOME
from reactionless.model.published import mount_on_satellite, published_urdf

#: A joint whose URDF limits are wider than this (rad) is sampled within +-pi.
UNBOUNDED = np.pi
#: The fixed arms, by name.
FIXED_ARMS = ("paper-planar3", "satellite-7dof", "panda-bus", "anthro6-850kg")
#: Patterns of the random arms' names.
RANDOM_PATTERN = re.compile(r"^random(\d+)-s(\d+)$")
PLANAR_PATTERN = re.compile(r"^planar(\d+)-s(\d+)$")
#: Joint counts the random generators accept.
RANDOM_JOINTS, PLANAR_JOINTS = range(5, 8), range(3, 5)


@dataclass(frozen=True, eq=False)
class Arm:
    """One arm of the benchmark sets.

    Attributes
    ----------
    name : str
    model : FloatingBaseModel
    starts : tuple of ndarray (n,)
        Documented start configurations, rad (the base at rest at the origin, identity
        attitude).
    limits : ndarray (n, 2)
        Joint position limits ``[lower, upper]``, rad, as in the URDF (Pinocchio's
        ``lowerPositionLimit`` / ``upperPositionLimit``; +-1e10 for an unlimited joint).
    bus_half_extents : ndarray (3,)
        Half sizes of the bus box, m, in the base frame about its origin.
    description : str
    target : ndarray (3,) or None
        The documented target from the first documented start, m, inertial frame (z = 0
        for a planar arm): the paper's and ``satellite-7dof``'s set-ups, the Panda
        example's; None where the arm has none.
    """

    name: str
    model: FloatingBaseModel
    starts: tuple[np.ndarray, ...]
    limits: np.ndarray
    bus_half_extents: np.ndarray
    description: str = ""
    target: np.ndarray | None = None

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.model.n

    @property
    def sampling_limits(self) -> np.ndarray:
        """Limits (n, 2) rad the cases are sampled within: the URDF's, clipped to +-pi."""
        return np.clip(self.limits, -UNBOUNDED, UNBOUNDED)


def model_limits(model: FloatingBaseModel) -> np.ndarray:
    """Joint position limits (n, 2) of a model, rad: ``model.joint_limits`` as columns."""
    lower, upper = model.joint_limits
    return np.column_stack([lower, upper])


def _arm(name, model, starts, half, description, target=None) -> Arm:
    starts = tuple(np.asarray(s, dtype=float) for s in starts)
    if target is not None:
        target = np.pad(np.asarray(target, dtype=float), (0, 3 - len(target)))
    return Arm(name, model, starts, model_limits(model), np.asarray(half, dtype=float),
               description, target)


# ---------------------------------------------------------------------- URDF pieces
def _inertial(mass: float, com, diag) -> str:
    return (f'<inertial><origin xyz="{com[0]:.6g} {com[1]:.6g} {com[2]:.6g}" rpy="0 0 0"/>'
            f'<mass value="{mass:.6g}"/><inertia ixx="{diag[0]:.6g}" iyy="{diag[1]:.6g}" '
            f'izz="{diag[2]:.6g}" ixy="0" ixz="0" iyz="0"/></inertial>')


def _joint(name, jtype, parent, child, xyz, rpy=(0, 0, 0), axis=(0, 0, 1), limit=None) -> str:
    """A joint; ``limit`` = (lower, upper, effort, velocity) for a revolute one."""
    body = (f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}" '
            f'rpy="{rpy[0]:.6g} {rpy[1]:.6g} {rpy[2]:.6g}"/>')
    if jtype != "fixed":
        body += f'<axis xyz="{axis[0]:g} {axis[1]:g} {axis[2]:g}"/>'
        lo, hi, effort, velocity = limit
        body += (f'<limit lower="{lo:.6g}" upper="{hi:.6g}" effort="{effort:.6g}" '
                 f'velocity="{velocity:.6g}"/>')
    return body + "</joint>"


def box_inertia(mass: float, size) -> tuple[float, float, float]:
    """Principal inertia (3,) kg m^2 of a uniform box of ``size`` (3,) m about its centre."""
    a, b, c = size
    return (mass * (b * b + c * c) / 12, mass * (a * a + c * c) / 12,
            mass * (a * a + b * b) / 12)


def cylinder_inertia(mass: float, length: float, radius: float) -> tuple[float, float, float]:
    """Principal inertia (3,) kg m^2 of a solid cylinder along z about its centre."""
    side = mass * (3 * radius**2 + length**2) / 12
    return (side, side, mass * radius**2 / 2)


AXES = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}


def _serial_urdf(name: str, bus: str, mount_xyz, mount_rpy, segments, ee_xyz) -> str:
    """A serial arm along the links' z axes on a bus link ``bus`` (given as URDF).

    ``segments``: (axis, length m, mass kg, radius m, com fraction, limit) per joint; joint
    k + 1 sits ``length`` along link k's z axis; the end-effector ``ee`` at ``ee_xyz`` in
    the last link's frame.
    """
    parts = [f'<robot name="{name}">', bus]
    parent = "bus"
    for k, (axis, length, mass, radius, frac, limit) in enumerate(segments, start=1):
        if k == 1:
            xyz, rpy = mount_xyz, mount_rpy
        else:
            xyz, rpy = (0, 0, segments[k - 2][1]), (0, 0, 0)
        parts.append(_joint(f"joint{k}", "revolute", parent, f"link{k}", xyz, rpy, AXES[axis],
                            limit))
        inertial = _inertial(mass, (0, 0, frac * length), cylinder_inertia(mass, length, radius))
        parts.append(f'<link name="link{k}">{inertial}</link>')
        parent = f"link{k}"
    parts.append(_joint("ee_joint", "fixed", parent, "ee", ee_xyz))
    parts.append('<link name="ee"/></robot>')
    return "".join(parts)


# ---------------------------------------------------------------------- fixed arms
#: The bus of ``anthro6-850kg``: body mass kg, box size m; each of the two solar panels:
#: mass kg, size m (a wing along +-y, hinged at the bus's +-y faces).
ANTHRO6_BUS = (800.0, (1.8, 1.6, 1.6))
ANTHRO6_PANEL = (25.0, (1.4, 3.0, 0.04))
#: Segments of ``anthro6-850kg``: (axis, length m, mass kg, radius m, CoM fraction,
#: (lower, upper rad, effort N m, velocity rad/s)).
ANTHRO6_SEGMENTS = (
    ("z", 0.35, 12.0, 0.10, 0.5, (-3.05, 3.05, 250.0, 1.0)),   # shoulder yaw (column)
    ("y", 1.20, 18.0, 0.08, 0.45, (-2.0, 2.0, 250.0, 1.0)),    # shoulder pitch, upper arm
    ("y", 0.55, 9.0, 0.07, 0.45, (-2.6, 2.6, 150.0, 1.2)),     # elbow pitch, forearm 1st half
    ("z", 0.55, 8.0, 0.06, 0.5, (-3.05, 3.05, 60.0, 1.5)),     # forearm roll, 2nd half
    ("y", 0.15, 5.0, 0.06, 0.5, (-2.0, 2.0, 60.0, 1.5)),       # wrist pitch
    ("z", 0.15, 6.0, 0.07, 0.6, (-3.05, 3.05, 30.0, 2.0)),     # wrist roll, flange + tool
)
#: The tool point of ``anthro6-850kg`` in the flange frame: a probe 0.08 m off the roll axis.
ANTHRO6_TOOL_POINT = (0.08, 0.0, 0.2)
ANTHRO6_START = (0.0, 0.6, 1.4, 0.0, 0.9, 0.0)


def anthro6_urdf() -> str:
    """URDF of ``anthro6-850kg``: a 6-joint anthropomorphic arm on an 850 kg-class bus.

    Bus: an 800 kg, 1.8 x 1.6 x 1.6 m uniform box (x, y, z) with two 25 kg solar panels
    (1.4 x 3.0 x 0.04 m, rigid, fixed) on its +-y faces: 850 kg; the base frame at the box
    centre. The arm stands on the +z face, 0.5 m along x from the centre: joint 1 yaw
    about the face normal, then shoulder pitch, elbow pitch, forearm roll, wrist pitch,
    wrist roll (:data:`ANTHRO6_SEGMENTS`, 58 kg, 3.0 m reach: lengths
    0.35 / 1.2 / 0.55 + 0.55 / 0.15 / 0.15 m, masses 12 / 18 / 9 / 8 / 5 / 6 kg, solid
    cylinders), the tool point 0.2 m beyond the
    last joint and 0.08 m off its axis. Every joint carries position, effort (N m) and
    velocity (rad/s) limits.
    """
    mass, size = ANTHRO6_BUS
    p_mass, p_size = ANTHRO6_PANEL
    bus = f'<link name="bus">{_inertial(mass, (0, 0, 0), box_inertia(mass, size))}</link>'
    for side, sign in (("left", 1), ("right", -1)):
        y = sign * (size[1] / 2 + p_size[1] / 2 + 0.05)  # a 5 cm yoke
        bus += _joint(f"panel_{side}_mount", "fixed", "bus", f"panel_{side}", (0, y, 0))
        bus += (f'<link name="panel_{side}">'
                f'{_inertial(p_mass, (0, 0, 0), box_inertia(p_mass, p_size))}</link>')
    mount = (0.5, 0.0, size[2] / 2)
    return _serial_urdf("anthro6-850kg", bus, mount, (0, 0, 0), ANTHRO6_SEGMENTS,
                        ANTHRO6_TOOL_POINT)


#: The Panda on its bus: example-robot-data's URDF, the link bolted on, the mount (m), the
#: bus (kg, m) -- as in ``examples/mount_published_arm.py``.
PANDA = {"urdf": "panda_description/urdf/panda.urdf", "root_link": "panda_link0",
         "mount_xyz": (0.0, 0.0, 0.5), "bus_mass": 250.0, "bus_edge": 1.0}
PANDA_READY = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)
#: The Panda example scenario's target (examples/scenarios/panda_on_satellite.toml), m.
PANDA_TARGET = (0.357, 0.1, 1.187)


#: Published arms mounted like the Panda: name -> (URDF below example-robot-data's robots
#: folder, root link, end-effector frame).
PUBLISHED_ARMS = {
    "xarm7-bus": ("xarm_description/urdf/xarm7.urdf", "world", "link_eef"),
    "ur5-bus": ("ur_description/urdf/ur5_robot.urdf", "world", "tool0"),
    "kinova6-bus": ("kinova_description/robots/kinova.urdf", "base",
                    "j2s6s200_end_effector"),
    "z1-bus": ("z1_description/urdf/z1.urdf", "world", "gripperMover"),
    "ur10-bus": ("ur_description/urdf/ur10_robot.urdf", "world", "tool0"),
    "so101-bus": ("so_arm_description/urdf/so101.urdf", "base_link", "gripper_frame_link"),
    "baxter-bus": ("baxter_description/urdf/baxter.urdf", "base", "left_gripper"),
}


def published_arm_urdf(relative: str, root_link: str) -> str:
    """A published arm of ``example-robot-data`` on the Panda's bus (:data:`PANDA`)."""
    source = published_urdf(relative)
    return mount_on_satellite(source.read_text(), root_link=root_link,
                              mount_xyz=PANDA["mount_xyz"], bus_mass=PANDA["bus_mass"],
                              bus_edge=PANDA["bus_edge"],
                              source=f"example-robot-data's {relative}")


def panda_urdf() -> str:
    """The Panda of ``example-robot-data`` on a 250 kg, 1 m cube (see :data:`PANDA`).

    Raises ``FileNotFoundError`` when the package is not installed.
    """
    source = published_urdf(PANDA["urdf"])
    return mount_on_satellite(source.read_text(), root_link=PANDA["root_link"],
                              mount_xyz=PANDA["mount_xyz"], bus_mass=PANDA["bus_mass"],
                              bus_edge=PANDA["bus_edge"],
                              source=f"example-robot-data's {PANDA['urdf']}")


# ---------------------------------------------------------------------- random arms
def _rng(seed: int, n: int, family: int) -> np.random.Generator:
    """The generator of one random arm: ``SeedSequence(seed)`` spawned at (family, n)."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(family, n)))


def _random_bus(rng: np.random.Generator):
    """A bus of 100-2000 kg, density 150-600 kg/m^3, side ratios 0.8-1.25: (mass, size)."""
    mass = rng.uniform(100.0, 2000.0)
    edge = (mass / rng.uniform(150.0, 600.0)) ** (1 / 3)
    return mass, edge * rng.uniform(0.8, 1.25, size=3)


def _random_limit(rng: np.random.Generator, k: int, n: int) -> tuple[float, float, float, float]:
    """(lower, upper, effort, velocity) of joint k of n: +-(1.6-3.0) rad, effort falling
    along the chain."""
    lower, upper = -rng.uniform(1.6, 3.0), rng.uniform(1.6, 3.0)
    effort = rng.uniform(80.0, 300.0) * (1.0 - 0.7 * (k - 1) / max(n - 1, 1))
    return lower, upper, effort, rng.uniform(0.8, 3.0)


def _random_link(rng: np.random.Generator) -> tuple[float, float, float, float]:
    """(length 0.2-1.0 m, mass ``L * (8-25 kg/m) + (0.5-4 kg)``, cylinder radius
    0.03-0.1 m, CoM at 30-70 % of the length) of one random link."""
    length = rng.uniform(0.2, 1.0)
    mass = length * rng.uniform(8.0, 25.0) + rng.uniform(0.5, 4.0)
    return length, mass, rng.uniform(0.03, 0.1), rng.uniform(0.3, 0.7)


def _random_axes(rng: np.random.Generator, n: int) -> list[str]:
    """Joint axes in the link frames (links along z): yaw first, never two rolls in a row
    (two rolls about one line would be one joint)."""
    axes = ["z"]
    for _ in range(n - 1):
        choices = ["x", "y"] if axes[-1] == "z" else ["x", "y", "z"]
        axes.append(str(rng.choice(choices)))
    return axes


def random_arm_urdf(seed: int, n: int) -> tuple[str, np.ndarray]:
    """URDF of the random spatial arm ``random{n}-s{seed}`` and its bus size (3,) m.

    Bus: :func:`_random_bus` (a uniform box). The arm is mounted on the bus's +x or +z face
    (off centre by up to 30 % of the face); joint 1 turns about the face normal, the next
    axes are x, y or z of the link frames (:func:`_random_axes`); link lengths 0.2-1.0 m
    along z, masses ``L * (8-25 kg/m) + (0.5-4 kg)`` (structure and motor), solid
    cylinders of radius 0.03-0.1 m with the CoM at 30-70 % of the link; limits by
    :func:`_random_limit`; the tool point ``ee`` at the last link's end, up to 0.1 m off its
    axis.
    """
    if n not in RANDOM_JOINTS:
        raise ModelError(f"random_arm: n must be in 5..7, not {n}")
    rng = _rng(seed, n, 1)
    mass, size = _random_bus(rng)
    bus = f'<link name="bus">{_inertial(mass, (0, 0, 0), box_inertia(mass, size))}</link>'
    offset = rng.uniform(-0.3, 0.3, size=2)
    if rng.random() < 0.5:  # on the +x face, joint 1 along x
        mount, rpy = (size[0] / 2, offset[0] * size[1], offset[1] * size[2]), (0, np.pi / 2, 0)
    else:  # on the +z face
        mount, rpy = (offset[0] * size[0], offset[1] * size[1], size[2] / 2), (0, 0, 0)
    segments = []
    for k, axis in enumerate(_random_axes(rng, n), start=1):
        segments.append((axis, *_random_link(rng), _random_limit(rng, k, n)))
    ee = (rng.uniform(0.0, 0.1), 0.0, segments[-1][1])
    return _serial_urdf(f"random{n}-s{seed}", bus, mount, rpy, segments, ee), size


def random_planar_arm_urdf(seed: int, n: int) -> tuple[str, np.ndarray]:
    """URDF of the random planar arm ``planar{n}-s{seed}`` (all axes z) and its bus size.

    Bus: :func:`_random_bus`; joint 1 on the +x face (off centre by up to 30 % of the
    face along y); links along x, 0.2-1.0 m, masses as :func:`random_arm_urdf`, solid
    cylinders along x; limits +-(1.6-3.0) rad; ``ee`` at the last link's tip.
    """
    if n not in PLANAR_JOINTS:
        raise ModelError(f"random_planar_arm: n must be 3 or 4, not {n}")
    rng = _rng(seed, n, 2)
    mass, size = _random_bus(rng)
    parts = [f'<robot name="planar{n}-s{seed}">',
             f'<link name="bus">{_inertial(mass, (0, 0, 0), box_inertia(mass, size))}</link>']
    parent, xyz = "bus", (size[0] / 2, rng.uniform(-0.3, 0.3) * size[1], 0.0)
    for k in range(1, n + 1):
        length, link_mass, radius, frac = _random_link(rng)
        along, side, _ = cylinder_inertia(link_mass, length, radius)
        parts.append(_joint(f"joint{k}", "revolute", parent, f"link{k}", xyz,
                            limit=_random_limit(rng, k, n)))
        parts.append(f'<link name="link{k}">'
                     f'{_inertial(link_mass, (frac * length, 0, 0), (side, along, along))}'
                     "</link>")
        parent, xyz = f"link{k}", (length, 0.0, 0.0)
    parts.append(_joint("ee_joint", "fixed", parent, "ee", xyz))
    parts.append('<link name="ee"/></robot>')
    return "".join(parts), size


def _random_starts(limits: np.ndarray, seed: int, n: int, family: int):
    """Two documented starts of a random arm: within the middle half of its limits."""
    rng = _rng(seed, n, family + 10)
    mid, half = limits.mean(axis=1), 0.25 * (limits[:, 1] - limits[:, 0])
    return [mid + half * rng.uniform(-1, 1, size=n) for _ in range(2)]


def _random(kind: str, name: str, urdf: tuple[str, np.ndarray], seed: int, n: int,
            family: int) -> Arm:
    text, size = urdf
    model = FloatingBaseModel.from_urdf(text, kind=kind, base_link="bus", end_effector="ee",
                                        name=name)
    starts = _random_starts(model_limits(model), seed, n, family)
    return _arm(name, model, starts, size / 2, f"random {n}-joint {kind} arm, seed {seed}")


def random_arm(seed: int, n: int) -> Arm:
    """The random spatial arm ``random{n}-s{seed}``, n = 5..7 (see :func:`random_arm_urdf`)."""
    return _random("spatial", f"random{n}-s{seed}", random_arm_urdf(seed, n), seed, n, 1)


def random_planar_arm(seed: int, n: int) -> Arm:
    """The random planar arm ``planar{n}-s{seed}``, n = 3..4 (see
    :func:`random_planar_arm_urdf`)."""
    return _random("planar", f"planar{n}-s{seed}", random_planar_arm_urdf(seed, n), seed, n, 2)


# ---------------------------------------------------------------------- registry
@cache
def arm(name: str) -> Arm:
    """The arm called ``name`` (one of :data:`FIXED_ARMS`, ``random{n}-s{seed}`` or
    ``planar{n}-s{seed}``), built once per process.

    Raises
    ------
    ModelError
        For an unknown name (or the Panda without ``example-robot-data``:
        ``FileNotFoundError``).
    """
    if name == "paper-planar3":
        return _arm(name, builtin_model(name),
                    [PAPER_START, (0.4, 1.6, 1.2), (-0.6, -1.4, -1.9)], (0.5, 0.5, 0.5),
                    "the paper's robot (built-in)", PAPER_SETUPS[name].target)
    if name == "satellite-7dof":
        edge = SATELLITE_7DOF_BASE[1]
        return _arm(name, builtin_model(name),
                    [PAPER_SETUPS[name].start, SATELLITE_7DOF_HOME], (edge / 2,) * 3,
                    "the built-in 7-DOF arm", PAPER_SETUPS[name].target)
    if name == "panda-bus":
        model = FloatingBaseModel.from_urdf(panda_urdf(), kind="spatial", base_link="bus",
                                            end_effector="panda_hand_tcp", name=name)
        return _arm(name, model, [PANDA_READY], (PANDA["bus_edge"] / 2,) * 3,
                    "Franka Panda (example-robot-data) on a 250 kg bus", PANDA_TARGET)
    if name == "anthro6-850kg":
        model = FloatingBaseModel.from_urdf(anthro6_urdf(), kind="spatial", base_link="bus",
                                            end_effector="ee", name=name)
        return _arm(name, model, [ANTHRO6_START], np.array(ANTHRO6_BUS[1]) / 2,
                    "6-joint anthropomorphic arm on an 850 kg bus with solar panels")
    if name in PUBLISHED_ARMS:
        relative, root, tip = PUBLISHED_ARMS[name]
        model = FloatingBaseModel.from_urdf(published_arm_urdf(relative, root),
                                            kind="spatial", base_link="bus",
                                            end_effector=tip, name=name)
        limits = np.clip(model_limits(model), -UNBOUNDED, UNBOUNDED)
        return _arm(name, model, [limits.mean(axis=1)], (PANDA["bus_edge"] / 2,) * 3,
                    f"{relative} (example-robot-data) on a 250 kg bus")
    for pattern, make in ((RANDOM_PATTERN, random_arm), (PLANAR_PATTERN, random_planar_arm)):
        match = pattern.match(name)
        if match:
            return make(int(match.group(2)), int(match.group(1)))
    raise ModelError(f"unknown arm '{name}'; arms are {', '.join(FIXED_ARMS)}, "
                     f"{', '.join(PUBLISHED_ARMS)}, "
                     "random{5..7}-s{seed}, planar{3..4}-s{seed}")


def main(argv=None) -> int:
    names = (sys.argv[1:] if argv is None else argv) or list(FIXED_ARMS)
    for name in names:
        a = arm(name)
        masses = [inertia.mass for inertia in a.model.pin_model.inertias[1:]]
        print(f"{a.name}: {a.model.kind}, n = {a.n}, base body {masses[0]:.1f} kg, moving "
              f"links {sum(masses[1:]):.1f} kg; {len(a.starts)} start(s); {a.description}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
