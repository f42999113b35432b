"""Built-in robots, generated as URDF text.

They load through the same path as a user's URDF (and can be handed to MuJoCo unchanged).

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

from reactionless.errors import ModelError
from reactionless.model.robot import PLANAR, SPATIAL, FloatingBaseModel


def _inertial(mass: float, com: Sequence[float], diag: Sequence[float]) -> str:
    return (
        f'<inertial><origin xyz="{com[0]} {com[1]} {com[2]}" rpy="0 0 0"/>'
        f'<mass value="{mass}"/><inertia ixx="{diag[0]}" iyy="{diag[1]}" izz="{diag[2]}" '
        'ixy="0" ixz="0" iyz="0"/></inertial>'
    )


def _joint(name, jtype, parent, child, xyz, rpy=(0, 0, 0), axis=(0, 0, 1)) -> str:
    axis_el = "" if jtype == "fixed" else f'<axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>'
    limit = (
        '<limit lower="-1e10" upper="1e10" effort="1e10" velocity="1e10"/>'
        if jtype == "revolute"
        else ""
    )
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="{rpy[0]} {rpy[1]} {rpy[2]}"/>'
        f"{axis_el}{limit}</joint>"
    )


def planar_chain_urdf(
    n: int = 3,
    *,
    base_mass: float = 500.0,
    base_izz: float = 83.61,
    mount_x: float = 0.5,
    link_length: float = 1.0,
    link_mass: float = 10.0,
    link_izz: float = 1.05,
    link_ixx: float = 0.01,
) -> str:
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


def satellite_7dof_urdf() -> str:
    """URDF of ``satellite-7dof``: a 7-DOF S-R-S arm on a 400 kg, 1.2 m cube satellite.

    Geometry (m): the arm is mounted on the base's +x face, 0.6 m from the base CoM, its
    first axis along base x. Segment lengths: shoulder 0.3, upper arm 2 x 0.5, forearm
    2 x 0.5, wrist 0.2 to the tool point ``ee``. Axes alternate roll-pitch (z-y-z-y-z-y-z in
    the arm's frames). Link masses 8, 8, 6, 6, 4, 3, 2 kg (37 kg), slender-rod inertias.
    Base inertia 96 kg m^2 on each axis (a uniform 1.2 m cube of 400 kg).
    """
    segments = [
        # (axis, length to next joint along the link's z, mass)
        ("z", 0.3, 8.0),
        ("y", 0.5, 8.0),
        ("z", 0.5, 6.0),
        ("y", 0.5, 6.0),
        ("z", 0.5, 4.0),
        ("y", 0.1, 3.0),
        ("z", 0.1, 2.0),
    ]
    parts = ['<robot name="satellite-7dof">']
    parts.append(f'<link name="base">{_inertial(400.0, (0, 0, 0), (96.0, 96.0, 96.0))}</link>')
    parent = "base"
    for k, (ax, length, mass) in enumerate(segments, start=1):
        axis = (0, 0, 1) if ax == "z" else (0, 1, 0)
        if k == 1:
            xyz, rpy = (0.6, 0, 0), (0, 1.5707963267948966, 0)
        else:
            xyz, rpy = (0, 0, segments[k - 2][1]), (0, 0, 0)
        parts.append(_joint(f"joint{k}", "revolute", parent, f"link{k}", xyz, rpy, axis))
        i_rod = mass * length**2 / 12.0 + 1e-3
        parts.append(
            f'<link name="link{k}">'
            f"{_inertial(mass, (0, 0, length / 2), (i_rod, i_rod, 0.01 * mass * 0.05**2 + 1e-3))}"
            "</link>"
        )
        parent = f"link{k}"
    parts.append(_joint("ee_joint", "fixed", parent, "ee", (0, 0, segments[-1][1])))
    parts.append('<link name="ee"/></robot>')
    return "".join(parts)


@dataclass(frozen=True)
class BuiltinEntry:
    """A registered built-in model."""

    name: str
    kind: str
    description: str
    urdf: Callable[[], str]


BUILTIN_MODELS: dict[str, BuiltinEntry] = {
    "paper-planar3": BuiltinEntry(
        "paper-planar3",
        PLANAR,
        "the paper's 3-link planar arm (links 1 m, 10 kg) on a 500 kg satellite",
        planar_chain_urdf,
    ),
    "satellite-7dof": BuiltinEntry(
        "satellite-7dof",
        SPATIAL,
        "a 7-DOF redundant arm (37 kg, 2.4 m reach) on a 400 kg satellite",
        satellite_7dof_urdf,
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
            f"unknown model '{name}'; built-in models are: {', '.join(sorted(BUILTIN_MODELS))}"
        )
    if name not in _CACHE:
        entry = BUILTIN_MODELS[name]
        _CACHE[name] = FloatingBaseModel.from_urdf(
            entry.urdf(), kind=entry.kind, end_effector="ee", name=name
        )
    return _CACHE[name]
