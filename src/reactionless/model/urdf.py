"""URDF pre-processing before Pinocchio parses it.

Pinocchio always roots a URDF model at the file's root link and maps ``continuous``
joints to a 2-coordinate (cos, sin) joint. Reactionless needs one coordinate per joint
and a base link chosen by name, so the XML is prepared here:

* the model keeps only the subtree below the chosen base link (links above it, such as a
  ``world`` dummy link, are dropped);
* ``continuous`` joints become ``revolute`` joints with unbounded limits;
* a revolute or prismatic joint without ``<limit>`` (or whose ``<limit>`` has
  ``lower == upper``, both 0 when absent) is unbounded, as MuJoCo reads it (urdfdom rejects
  the first and fixes the second at that value); each such joint gets a note
  (:attr:`PreparedUrdf.notes`);
* joints named in ``fixed_joints`` (a gripper's fingers, a mimic joint) are frozen: each
  becomes a fixed joint whose origin carries its motion at the given position;
* joint types other than revolute, continuous, prismatic and fixed are rejected, and so is
  a mimic joint that is not frozen;
* every ``<inertial>`` is checked (a finite mass >= 0, an inertia tensor that is positive
  definite, or zero for a point mass, and whose principal moments satisfy the triangle
  inequality ``I1 + I2 >= I3``), and every moving body (the child link of a revolute or
  prismatic joint with the links fixed to it) must have mass unless ``allow_massless``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from reactionless.errors import ModelError

_ALLOWED_JOINTS = {"revolute", "continuous", "prismatic", "fixed"}
_MOVING = {"revolute", "continuous", "prismatic"}

#: Relative tolerance (of the inertia's trace) of the positive-definiteness and triangle
#: inequality checks: round-off in a published tensor's digits is not an error.
INERTIA_RTOL = 1e-6


@dataclass(frozen=True)
class PreparedUrdf:
    """A URDF ready for Pinocchio.

    Attributes
    ----------
    xml : str
        The rewritten URDF text.
    base_link : str
        Name of the link carried by the floating base.
    leaf_link : str
        The last link of the longest chain from the base (default end-effector).
    link_names : tuple of str
        Every link of the kept subtree.
    notes : tuple of str
        What the loader read differently from urdfdom (a joint without limits made
        unbounded, a massless body allowed), one sentence each.
    """

    xml: str
    base_link: str
    leaf_link: str
    link_names: tuple[str, ...]
    notes: tuple[str, ...] = ()


def prepare_urdf(text: str, *, base_link: str | None = None, source: str = "URDF",
                 allow_massless: bool = False,
                 fixed_joints: Iterable[str] | Mapping[str, float] | None = None
                 ) -> PreparedUrdf:
    """Parse and rewrite URDF ``text`` so that ``base_link`` is the root.

    Parameters
    ----------
    text : str
        URDF XML.
    base_link : str, optional
        The satellite body. Defaults to the URDF's root link.
    source : str
        Name used in error messages (the file name).
    allow_massless : bool
        Accept a moving body without mass (noted) instead of refusing it.
    fixed_joints : iterable of str or mapping of str to float, optional
        Joints to freeze: names (frozen at 0), or names with their position (rad for a
        revolute or continuous joint, m for a prismatic one). Each is noted.

    Raises
    ------
    ModelError
        If the XML does not parse, is not a URDF, names an unknown base link, uses an
        unsupported joint type, has a bad ``<inertial>`` (negative or non-finite mass, an
        inertia that is not positive definite or violates the triangle inequality), or a
        moving body without mass (unless ``allow_massless``); the message names the link;
        or if ``fixed_joints`` names a joint the URDF does not move.
    """
    root = _parse_robot(text, source)
    links = {el.get("name"): el for el in root.findall("link")}
    if not links:
        raise ModelError(f"{source}: the URDF has no <link>")
    frozen = _freeze_joints(root.findall("joint"), fixed_joints, source)
    children, parents = _tree(links, root.findall("joint"), source)
    roots = [name for name in links if name not in parents]
    if len(roots) != 1:
        raise ModelError(f"{source}: expected one root link, found {len(roots)}: {roots}")
    if base_link is None:
        base_link = roots[0]
    if base_link not in links:
        raise ModelError(f"{source}: base link '{base_link}' not found; links are {sorted(links)}")
    kept_links, kept_joints, depth = _subtree(base_link, children, source)

    for name in kept_links:
        check_inertial(links[name], source)
    notes = frozen + _massless_bodies(links, kept_joints, children, source, allow_massless)
    out = ET.Element("robot", {"name": root.get("name", "robot")})
    for name in kept_links:
        out.append(links[name])
    for j in kept_joints:
        if j.get("type") == "continuous":
            _make_unbounded_revolute(j)
        elif j.get("type") in _MOVING and _unbounded(j):
            _make_unbounded(j)
            notes.append(f"joint '{j.get('name')}' has no position limits in the URDF: "
                         "unbounded (as MuJoCo reads it)")
        out.append(j)
    # Deepest link along actuated joints; ties go to the link listed last in the file.
    order = {name: i for i, name in enumerate(links)}
    leaf = max(kept_links, key=lambda name: (depth[name], order[name]))
    return PreparedUrdf(xml=ET.tostring(out, encoding="unicode"), base_link=base_link,
                        leaf_link=leaf, link_names=tuple(kept_links), notes=tuple(notes))


def _parse_robot(text: str, source: str) -> ET.Element:
    """The ``<robot>`` element of URDF ``text``; :class:`ModelError` if there is none."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"{source}: not valid XML ({exc})") from None
    if root.tag != "robot":
        raise ModelError(f"{source}: not a URDF (root element is <{root.tag}>, not <robot>)")
    return root


def _tree(links: dict[str, ET.Element], joints: list[ET.Element], source: str
          ) -> tuple[dict[str, list[ET.Element]], dict[str, str]]:
    """The joints below each link and the parent link of each child link.

    Raises :class:`ModelError` for a joint without parent or child, with an unknown link,
    or for a link with two parent joints.
    """
    children: dict[str, list[ET.Element]] = {name: [] for name in links}
    parents: dict[str, str] = {}
    for j in joints:
        jname = j.get("name")
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            raise ModelError(f"{source}: joint '{jname}' lacks <parent> or <child>")
        p, c = parent.get("link"), child.get("link")
        if p not in links or c not in links:
            raise ModelError(f"{source}: joint '{jname}' refers to an unknown link")
        if c in parents:
            raise ModelError(f"{source}: link '{c}' has two parent joints (not a tree)")
        children[p].append(j)
        parents[c] = p
    return children, parents


def _subtree(base_link: str, children: dict[str, list[ET.Element]], source: str
             ) -> tuple[list[str], list[ET.Element], dict[str, int]]:
    """The links and joints below ``base_link`` (depth first), and each link's depth.

    A link's depth counts the non-fixed joints between it and ``base_link``. Raises
    :class:`ModelError` for an unsupported joint type or a mimic joint.
    """
    kept_links: list[str] = []
    kept_joints: list[ET.Element] = []
    depth: dict[str, int] = {base_link: 0}
    stack = [base_link]
    while stack:
        name = stack.pop()
        kept_links.append(name)
        for j in children[name]:
            _check_joint(j, source)
            kept_joints.append(j)
            child = j.find("child").get("link")
            depth[child] = depth[name] + (j.get("type") != "fixed")
            stack.append(child)
    return kept_links, kept_joints, depth


def _check_joint(joint: ET.Element, source: str) -> None:
    """Raise :class:`ModelError` for an unsupported ``joint``.

    An unsupported type, a mimic joint, or a moving joint whose axis is zero, not finite or
    not three numbers.
    """
    jtype = joint.get("type")
    if jtype not in _ALLOWED_JOINTS:
        raise ModelError(
            f"{source}: joint '{joint.get('name')}' has type '{jtype}'; supported types "
            f"are {sorted(_ALLOWED_JOINTS)}"
        )
    if joint.find("mimic") is not None:
        raise ModelError(f"{source}: joint '{joint.get('name')}' is a mimic joint (unsupported; "
                         "freeze it with fixed_joints)")
    if jtype in _MOVING:
        _unit_axis(joint, source)


def _unit_axis(joint: ET.Element, source: str) -> np.ndarray:
    """The unit axis (3,) of a moving ``joint`` (``1 0 0`` where absent).

    :class:`ModelError` for an axis that is not three finite numbers or is zero.
    """
    axis = _vector(joint.find("axis"), "xyz", "1 0 0", joint, source)
    if not np.all(np.isfinite(axis)) or not np.linalg.norm(axis) > 1e-9:
        raise ModelError(f"{source}: joint '{joint.get('name')}' has axis "
                         f"{axis.tolist()}: a joint axis must be a finite, non-zero vector")
    return axis / np.linalg.norm(axis)


def _freeze_joints(joints: list[ET.Element],
                   fixed_joints: Iterable[str] | Mapping[str, float] | None,
                   source: str) -> list[str]:
    """Freeze the joints named in ``fixed_joints`` (in place); a note for each.

    Raises :class:`ModelError` for a name that is not a revolute, continuous or prismatic
    joint of the URDF, or a position that is not a finite number.
    """
    if not fixed_joints:
        return []
    values = (dict(fixed_joints) if isinstance(fixed_joints, Mapping)
              else dict.fromkeys(fixed_joints, 0.0))
    moving = {j.get("name"): j for j in joints if j.get("type") in _MOVING}
    notes = []
    for name, value in values.items():
        if name not in moving:
            raise ModelError(f"{source}: fixed_joints: '{name}' is not a moving joint of the "
                             f"URDF; its moving joints are {sorted(moving)}")
        try:
            value = float(value)
        except (TypeError, ValueError):
            value = math.nan
        if not math.isfinite(value):
            raise ModelError(f"{source}: fixed_joints: '{name}' needs a finite position, "
                             f"not {values[name]!r}")
        freeze_joint(moving[name], value, source)
        notes.append(f"joint '{name}' frozen at {value:g} (fixed_joints)")
    return notes


def freeze_joint(joint: ET.Element, value: float = 0.0, source: str = "URDF") -> None:
    """Make a revolute, continuous or prismatic ``joint`` fixed at position ``value`` (in place).

    ``value``: rad for a revolute or continuous joint, m for a prismatic one. The joint's
    ``<origin>`` then carries its motion at ``value`` (a turn about, or a slide along, its
    axis in the joint frame), and its ``<axis>``, ``<limit>``, ``<mimic>``, ``<dynamics>``,
    ``<safety_controller>`` and ``<calibration>`` go.
    """
    jtype = joint.get("type")
    if value != 0.0:
        from scipy.spatial.transform import Rotation  # here: the CLI starts without scipy

        axis = _unit_axis(joint, source)
        origin = joint.find("origin")
        if origin is None:
            origin = ET.SubElement(joint, "origin")
        xyz = _vector(origin, "xyz", "0 0 0", joint, source)
        turn = Rotation.from_euler("xyz", _vector(origin, "rpy", "0 0 0", joint, source))
        if jtype == "prismatic":
            xyz = xyz + turn.apply(value * axis)
        else:
            turn = turn * Rotation.from_rotvec(value * axis)
        origin.set("xyz", " ".join(f"{v:.17g}" for v in xyz))
        origin.set("rpy", " ".join(f"{v:.17g}" for v in turn.as_euler("xyz")))
    joint.set("type", "fixed")
    for tag in ("axis", "limit", "mimic", "dynamics", "safety_controller", "calibration"):
        for child in joint.findall(tag):
            joint.remove(child)


def _vector(element: ET.Element | None, key: str, default: str, joint: ET.Element,
            source: str) -> np.ndarray:
    """Attribute ``key`` of ``element`` (3,) floats (``default`` where absent)."""
    text = default if element is None else element.get(key, default)
    try:
        vector = np.array([float(v) for v in text.split()])
    except ValueError:
        vector = np.array([])
    if vector.shape != (3,):
        raise ModelError(f"{source}: joint '{joint.get('name')}': {key}='{text}' is not three "
                         "numbers")
    return vector


def _unbounded(joint: ET.Element) -> bool:
    """Whether a revolute or prismatic ``joint`` gives no position range.

    No ``<limit>``, one without ``lower`` and ``upper``, or ``lower == upper`` (urdfdom
    would fix the joint there; MuJoCo leaves it unlimited).
    """
    limit = joint.find("limit")
    if limit is None:
        return True
    lower, upper = limit.get("lower", "0"), limit.get("upper", "0")
    try:
        return float(lower) == float(upper)
    except ValueError:
        return False  # Pinocchio reports the bad number


def _make_unbounded_revolute(joint: ET.Element) -> None:
    """Turn a ``continuous`` joint into a ``revolute`` one with limits of +-1e10 (in place)."""
    joint.set("type", "revolute")
    _make_unbounded(joint)


def _make_unbounded(joint: ET.Element) -> None:
    """Give ``joint`` position limits of +-1e10 and, where absent, effort and velocity 1e10."""
    limit = joint.find("limit")
    if limit is None:
        limit = ET.SubElement(joint, "limit")
    limit.set("lower", "-1e10")
    limit.set("upper", "1e10")
    for key in ("effort", "velocity"):
        limit.set(key, limit.get(key, "1e10"))


# ---------------------------------------------------------------------- inertial data
def _number(element: ET.Element, key: str, link: str, source: str) -> float:
    """Attribute ``key`` of ``element`` as a float (0 if absent); :class:`ModelError` else."""
    text = element.get(key, "0")
    try:
        return float(text)
    except ValueError:
        raise ModelError(f"{source}: link '{link}': <{element.tag}> {key}='{text}' is not a "
                         "number") from None


def link_mass_inertia(link: ET.Element, source: str = "URDF") -> tuple[float, np.ndarray] | None:
    """Mass (kg) and inertia tensor (3, 3) kg m^2 about the CoM of a ``<link>``, or None.

    None when the link has no ``<inertial>``; a missing ``<mass>`` or ``<inertia>`` reads
    as zero (as urdfdom does).
    """
    inertial = link.find("inertial")
    if inertial is None:
        return None
    name = link.get("name")
    mass_el = inertial.find("mass")
    mass = 0.0 if mass_el is None else _number(mass_el, "value", name, source)
    el = inertial.find("inertia")
    if el is None:
        return mass, np.zeros((3, 3))
    v = {k: _number(el, k, name, source) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
    tensor = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]],
                       [v["ixz"], v["iyz"], v["izz"]]])
    return mass, tensor


def check_inertial(link: ET.Element, source: str = "URDF") -> None:
    """Raise :class:`ModelError` naming ``link`` if its ``<inertial>`` is not physical.

    Refused: a negative or non-finite mass or inertia entry; an inertia tensor (3, 3)
    kg m^2 that is not positive definite (a zero tensor, a point mass, is accepted); one
    whose principal moments violate the triangle inequality ``I1 + I2 >= I3``. Both
    inequalities allow :data:`INERTIA_RTOL` of the trace.
    """
    read = link_mass_inertia(link, source)
    if read is None:
        return
    mass, tensor = read
    where = f"{source}: link '{link.get('name')}'"
    if not (math.isfinite(mass) and np.isfinite(tensor).all()):
        raise ModelError(f"{where}: the mass and inertia must be finite numbers")
    if mass < 0:
        raise ModelError(f"{where}: negative mass {mass:g} kg")
    if not tensor.any():
        return
    problem = inertia_problem(tensor)
    if problem is not None:
        raise ModelError(f"{where}: {problem}")


def inertia_problem(tensor: np.ndarray) -> str | None:
    """Why a rigid body's inertia tensor (3, 3) kg m^2 is not physical, or None.

    Not symmetric, not positive definite, or principal moments that violate the triangle
    inequality ``I1 + I2 >= I3``; both inequalities allow :data:`INERTIA_RTOL` of the trace.
    """
    tensor = np.asarray(tensor, dtype=float)
    if tensor.shape != (3, 3) or not np.isfinite(tensor).all():
        return f"the inertia must be a finite (3, 3) matrix, got shape {tensor.shape}"
    if not np.allclose(tensor, tensor.T):
        return "the inertia tensor is not symmetric"
    moments = np.linalg.eigvalsh(tensor)
    tol = INERTIA_RTOL * abs(float(np.trace(tensor)))
    listed = ", ".join(f"{m:.4g}" for m in moments)
    if moments[0] <= tol:
        return f"the inertia tensor is not positive definite (principal moments {listed} kg m^2)"
    if moments[0] + moments[1] < moments[2] - tol:
        return (f"the inertia violates the triangle inequality (principal moments {listed} "
                f"kg m^2: {moments[0]:.4g} + {moments[1]:.4g} < {moments[2]:.4g})")
    return None


def _massless_bodies(links: dict[str, ET.Element], kept_joints: list[ET.Element],
                     children: dict[str, list[ET.Element]], source: str,
                     allow_massless: bool) -> list[str]:
    """Notes for the moving bodies without mass; :class:`ModelError` for the first one.

    A moving body is the child link of a revolute, continuous or prismatic joint together
    with every link fixed to it. With ``allow_massless`` each massless one is a note.
    """
    notes = []
    for joint in kept_joints:
        if joint.get("type") not in _MOVING:
            continue
        child = joint.find("child").get("link")
        body, stack = [], [child]
        while stack:
            name = stack.pop()
            body.append(name)
            stack += [j.find("child").get("link") for j in children[name]
                      if j.get("type") == "fixed"]
        mass = sum((link_mass_inertia(links[name], source) or (0.0, None))[0] for name in body)
        if mass > 0:
            continue
        what = (f"link '{child}' (moved by joint '{joint.get('name')}') has no <inertial> "
                "mass")
        if not allow_massless:
            raise ModelError(f"{source}: {what}; give it an <inertial> or allow a massless "
                             "link explicitly (allow_massless)")
        notes.append(f"{what}: massless (allow_massless)")
    return notes
