"""Built-in robots, generated as URDF text.

They load through the same path as a user's URDF (and can be handed to MuJoCo unchanged).
Both are unbounded (no joint position or rate limits): NOTES.md gives the paper robot
none, and ``satellite-7dof``'s documented results were measured without them; give limits
with :meth:`~reactionless.model.FloatingBaseModel.with_limits` or ``[model] joint_limits``.

``paper-planar3``
    The paper's 3-link planar arm on a 500 kg satellite (parameters from the ReDySim
    "3-link planar floating-base" example, see ``NOTES.md``): base 500 kg with
    Izz = 83.61 kg m^2 about its CoM (the base frame origin); joint 1 at 0.5 m along the
    base x axis; links 1 m long, 10 kg, CoM at mid-length, Izz = 1.05 kg m^2 about the link
    CoM; the end-effector ``ee`` at the tip of link 3. Joint angles are relative.
``satellite-7dof``
    A 7-DOF redundant arm (axes z-y-z-y-z-y-z, a spherical shoulder and wrist) on a
    400 kg satellite; see :func:`satellite_7dof_urdf`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from reactionless.errors import ModelError, did_you_mean
from reactionless.model.robot import PLANAR, SPATIAL, FloatingBaseModel


def _inertial(mass: float, com: Sequence[float], diag: Sequence[float]) -> str:
    return (
        f'<inertial><origin xyz="{com[0]} {com[1]} {com[2]}" rpy="0 0 0"/>'
        f'<mass value="{mass}"/><inertia ixx="{diag[0]}" iyy="{diag[1]}" izz="{diag[2]}" '
        'ixy="0" ixz="0" iyz="0"/></inertial>'
    )


def _joint(name, jtype, parent, child, xyz, rpy=(0, 0, 0), axis=(0, 0, 1)) -> str:
    axis_el = "" if jtype == "fixed" else f'<axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>'
    limit = '<limit lower="-1e10" upper="1e10" effort="1e10" velocity="1e10"/>'
    limit = limit if jtype == "revolute" else ""
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="{rpy[0]} {rpy[1]} {rpy[2]}"/>'
        f"{axis_el}{limit}</joint>"
    )


def planar_chain_urdf(n: int = 3, *, base_mass: float = 500.0, base_izz: float = 83.61,
                      mount_x: float = 0.5, link_length: float = 1.0, link_mass: float = 10.0,
                      link_izz: float = 1.05, link_ixx: float = 0.01) -> str:
    """URDF of an n-link planar chain (joints about z) on a square satellite.

    Defaults give the paper's robot. Lengths in m, masses in kg, inertias in kg m^2
    about the body CoM; the base inertia is isotropic (``base_izz`` on every axis).
    """
    parts = [f'<robot name="planar{n}">']
    parts.append(f'<link name="base">{_inertial(base_mass, (0, 0, 0), (base_izz,) * 3)}</link>')
    parent = "base"
    for k in range(1, n + 1):
        xyz = (mount_x, 0, 0) if k == 1 else (link_length, 0, 0)
        parts.append(_joint(f"joint{k}", "revolute", parent, f"link{k}", xyz))
        parts.append(
            f'<link name="link{k}">'
            f"{_inertial(link_mass, (link_length / 2, 0, 0), (link_ixx, link_izz, link_izz))}"
            "</link>"
        )
        parent = f"link{k}"
    parts.append(_joint("ee_joint", "fixed", parent, "ee", (link_length, 0, 0)))
    parts.append('<link name="ee"/></robot>')
    return "".join(parts)


#: Segments of ``satellite-7dof``: (joint axis, length to the next joint along the link's
#: z axis m, link mass kg (structure and the next joint's motor), link radius m).
SATELLITE_7DOF_SEGMENTS = (
    ("z", 0.30, 6.0, 0.09),  # shoulder roll, carries the shoulder pitch motor
    ("y", 0.50, 7.0, 0.08),  # shoulder pitch: upper-arm boom, first half
    ("z", 0.50, 7.0, 0.08),  # upper-arm roll: upper-arm boom, second half, elbow motor
    ("y", 0.50, 6.0, 0.07),  # elbow pitch: forearm boom, first half
    ("z", 0.50, 6.0, 0.07),  # forearm roll: forearm boom, second half, wrist motors
    ("y", 0.15, 3.0, 0.06),  # wrist pitch
    ("z", 0.15, 2.0, 0.06),  # wrist roll: flange
)
#: The capture tool on the wrist flange: mass kg, CoM beyond joint 7 m, radius m.
SATELLITE_7DOF_TOOL = (4.0, 0.10, 0.08)
#: The tool point ``ee`` in the flange (link 7) frame, m: 0.15 m out and 0.1 m off the wrist
#: roll axis (a side-mounted capture probe). Off the axis, the arm's one redundant degree
#: of freedom (7 joints - 3 reactionless constraints - 3 position coordinates) reshapes
#: the arm; on the axis it would only spin the wrist roll.
SATELLITE_7DOF_TOOL_POINT = (0.1, 0.0, 0.15)
#: Base of ``satellite-7dof``: mass kg and edge m of a uniform cube.
SATELLITE_7DOF_BASE = (400.0, 1.2)
#: The configuration the per-joint PD gains are scaled at (rad): an elbow-bent pose.
SATELLITE_7DOF_HOME = (0.0, 0.6, 0.0, 1.2, 0.0, 0.6, 0.0)


def _cylinder(mass: float, length: float, radius: float) -> tuple[float, float, float]:
    """Inertia (Ixx, Iyy, Izz) kg m^2 of a solid cylinder along z about its CoM."""
    side = mass * (3.0 * radius**2 + length**2) / 12.0
    return (side, side, 0.5 * mass * radius**2)


def satellite_7dof_urdf() -> str:
    """URDF of ``satellite-7dof``: a 7-DOF S-R-S arm (41 kg) on a 400 kg, 1.2 m cube satellite.

    Geometry (m): the arm is mounted on the base's +x face, 0.6 m from the base CoM, its
    first axis along base x. Joint axes alternate roll-pitch (z-y-z-y-z-y-z in the arm's
    frames); segment lengths 0.3 (shoulder), 2 x 0.5 (upper arm), 2 x 0.5 (forearm),
    0.15 + 0.15 (wrist), then the tool point ``ee`` 0.15 beyond joint 7 (reach 2.45 m
    from joint 1). Masses (kg): links 6, 7, 7, 6, 6, 3, 2 (each link's structure and the
    motor of the next joint) and a 4 kg capture tool (CoM 0.1 m beyond joint 7), 41 kg in
    all. Every body is a solid cylinder along its link (radii 0.09 ... 0.06 m), so its
    inertia is ``m (3 r^2 + L^2) / 12`` across and ``m r^2 / 2`` along the link: joint 7
    turns about 0.016 kg m^2, joint 2 about 52 kg m^2 at the home pose (see
    :data:`SATELLITE_7DOF_SEGMENTS`). Base inertia 96 kg m^2 on each axis (a uniform 1.2 m
    cube of 400 kg). With inertias this far apart no single pair of PD gains suits every
    joint: :func:`default_gains` scales the paper's 7 rad/s, critically damped law to each
    joint.
    """
    segments = SATELLITE_7DOF_SEGMENTS
    base_mass, edge = SATELLITE_7DOF_BASE
    i_base = base_mass * edge**2 / 6.0
    parts = ['<robot name="satellite-7dof">']
    parts.append(f'<link name="base">{_inertial(base_mass, (0, 0, 0), (i_base,) * 3)}</link>')
    parent = "base"
    for k, (ax, length, mass, radius) in enumerate(segments, start=1):
        axis = (0, 0, 1) if ax == "z" else (0, 1, 0)
        if k == 1:
            xyz, rpy = (edge / 2, 0, 0), (0, 1.5707963267948966, 0)
        else:
            xyz, rpy = (0, 0, segments[k - 2][1]), (0, 0, 0)
        parts.append(_joint(f"joint{k}", "revolute", parent, f"link{k}", xyz, rpy, axis))
        com, inertia = (0, 0, length / 2), _cylinder(mass, length, radius)
        if k == len(segments):  # the flange and the tool are one rigid body
            t_mass, t_com, t_radius = SATELLITE_7DOF_TOOL
            total = mass + t_mass
            z = (mass * length / 2 + t_mass * t_com) / total
            t_in = _cylinder(t_mass, 0.1, t_radius)  # a 0.1 m long tool body
            across = (inertia[0] + mass * (length / 2 - z) ** 2
                      + t_in[0] + t_mass * (t_com - z) ** 2)
            com, mass, inertia = (0, 0, z), total, (across, across, inertia[2] + t_in[2])
        parts.append(f'<link name="link{k}">{_inertial(mass, com, inertia)}</link>')
        parent = f"link{k}"
    parts.append(_joint("ee_joint", "fixed", parent, "ee", SATELLITE_7DOF_TOOL_POINT))
    parts.append('<link name="ee"/></robot>')
    return "".join(parts)


@dataclass(frozen=True)
class BuiltinEntry:
    """A registered built-in model."""

    name: str
    kind: str
    description: str
    urdf: Callable[[], str]
    #: Joint angles (rad) at which per-joint PD gains are scaled; None: the paper's gains.
    gain_pose: tuple[float, ...] | None = None


BUILTIN_MODELS: dict[str, BuiltinEntry] = {
    "paper-planar3": BuiltinEntry(
        "paper-planar3", PLANAR,
        "the paper's 3-link planar arm (links 1 m, 10 kg) on a 500 kg satellite", planar_chain_urdf,
    ),
    "satellite-7dof": BuiltinEntry(
        "satellite-7dof", SPATIAL,
        "a 7-DOF redundant arm (41 kg, 2.45 m reach) on a 400 kg satellite", satellite_7dof_urdf,
        gain_pose=SATELLITE_7DOF_HOME,
    ),
}

_CACHE: dict[str, FloatingBaseModel] = {}


def builtin_model(name: str) -> FloatingBaseModel:
    """Return the built-in model ``name`` (see :data:`BUILTIN_MODELS`).

    Raises
    ------
    ModelError
        If ``name`` is not a built-in model.
    """
    if name not in BUILTIN_MODELS:
        raise ModelError(
            f"unknown model '{name}'{did_you_mean(name, BUILTIN_MODELS)}; built-in models "
            f"are: {', '.join(sorted(BUILTIN_MODELS))}"
        )
    if name not in _CACHE:
        entry = BUILTIN_MODELS[name]
        _CACHE[name] = FloatingBaseModel.from_urdf(entry.urdf(), kind=entry.kind,
                                                   end_effector="ee", name=name)
    return _CACHE[name]


#: The paper's PD gains of eq. (14), N m/rad and N m s/rad.
PAPER_KP, PAPER_KD = 49.0, 14.0
#: ``(kp, kd)``: one number each, or one per joint.
_Gains = tuple[float | list[float], float | list[float]]


def default_gains(name: str) -> _Gains:
    """Default PD gains ``(kp, kd)`` of eq. (14) for the built-in model ``name``.

    The paper's ``Kp = 49``, ``Kd = 14`` for the paper robot. For a model registered with a
    ``gain_pose`` (``satellite-7dof``) the same law, a 7 rad/s critically damped loop, is
    scaled to each joint: ``kp_i = 49 I_i``, ``kd_i = 14 I_i`` with ``I_i`` the diagonal of
    the joint-space inertia ``H_m`` at that pose (kg m^2), rounded to 3 significant digits.
    Uniform gains of 49 / 14 on that arm's 0.016 kg m^2 wrist would give ``Kd / I`` near
    1e3 1/s, which no explicit integrator follows at a useful step.

    Raises
    ------
    ModelError
        If ``name`` is not a built-in model.
    """
    model = builtin_model(name)
    pose = BUILTIN_MODELS[name].gain_pose
    if pose is None:
        return PAPER_KP, PAPER_KD
    qp = np.concatenate([pin.neutral(model.pin_model)[: model.nq_base], pose])
    inertia = np.diag(pin.crba(model.pin_model, model.create_data(), qp))[model.nb :]
    inertia = np.array([float(f"{x:.3g}") for x in inertia])
    return (PAPER_KP * inertia).round(6).tolist(), (PAPER_KD * inertia).round(6).tolist()


def model_default_gains(model: FloatingBaseModel) -> _Gains:
    """Default PD gains ``(kp, kd)`` of a model object.

    :func:`default_gains` for a built-in model (the object :func:`builtin_model` returns),
    the paper's 49 / 14 for any other model. A copy of a built-in model with other joint
    limits (:meth:`~reactionless.model.FloatingBaseModel.with_limits`) keeps its gains.
    """
    cached = _CACHE.get(model.name)
    if cached is model or (cached is not None and cached.urdf == model.urdf
                           and cached.kind == model.kind):  # also a copy with other limits
        return default_gains(model.name)
    return PAPER_KP, PAPER_KD
