"""URDF pre-processing before Pinocchio parses it.

Pinocchio always roots a URDF model at the file's root link and maps ``continuous``
joints to a 2-coordinate (cos, sin) joint. Reactionless needs one coordinate per joint
and a base link chosen by name, so the XML is prepared here:

* the model keeps only the subtree below the chosen base link (links above it, such as a
  ``world`` dummy link, are dropped);
* ``continuous`` joints become ``revolute`` joints with unbounded limits;
* joint types other than revolute, continuous, prismatic and fixed are rejected.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

from reactionless.errors import ModelError

_ALLOWED_JOINTS = {"revolute", "continuous", "prismatic", "fixed"}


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
    """

    xml: str
    base_link: str
    leaf_link: str
    link_names: tuple[str, ...]


def prepare_urdf(text: str, *, base_link: str | None = None, source: str = "URDF") -> PreparedUrdf:
    """Parse and rewrite URDF ``text`` so that ``base_link`` is the root.

    Parameters
    ----------
    text : str
        URDF XML.
    base_link : str, optional
        The satellite body. Defaults to the URDF's root link.
    source : str
        Name used in error messages (the file name).

    Raises
    ------
    ModelError
        If the XML does not parse, is not a URDF, names an unknown base link, or uses an
        unsupported joint type.
    """
    root = _parse_robot(text, source)
    links = {el.get("name"): el for el in root.findall("link")}
    if not links:
        raise ModelError(f"{source}: the URDF has no <link>")
    children, parents = _tree(links, root.findall("joint"), source)
    roots = [name for name in links if name not in parents]
    if len(roots) != 1:
        raise ModelError(f"{source}: expected one root link, found {len(roots)}: {roots}")
    if base_link is None:
        base_link = roots[0]
    if base_link not in links:
        raise ModelError(f"{source}: base link '{base_link}' not found; links are {sorted(links)}")
    kept_links, kept_joints, depth = _subtree(base_link, children, source)

    out = ET.Element("robot", {"name": root.get("name", "robot")})
    for name in kept_links:
        out.append(links[name])
    for j in kept_joints:
        if j.get("type") == "continuous":
            _make_unbounded_revolute(j)
        out.append(j)
    # Deepest link along actuated joints; ties go to the link listed last in the file.
    order = {name: i for i, name in enumerate(links)}
    leaf = max(kept_links, key=lambda name: (depth[name], order[name]))
    return PreparedUrdf(xml=ET.tostring(out, encoding="unicode"), base_link=base_link,
                        leaf_link=leaf, link_names=tuple(kept_links))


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
    """Raise :class:`ModelError` if ``joint`` has an unsupported type or is a mimic joint."""
    jtype = joint.get("type")
    if jtype not in _ALLOWED_JOINTS:
        raise ModelError(
            f"{source}: joint '{joint.get('name')}' has type '{jtype}'; supported types "
            f"are {sorted(_ALLOWED_JOINTS)}"
        )
    if joint.find("mimic") is not None:
        raise ModelError(f"{source}: joint '{joint.get('name')}' is a mimic joint (unsupported)")


def _make_unbounded_revolute(joint: ET.Element) -> None:
    """Turn a ``continuous`` joint into a ``revolute`` one with limits of +-1e10 (in place)."""
    joint.set("type", "revolute")
    limit = joint.find("limit")
    if limit is None:
        limit = ET.SubElement(joint, "limit")
    limit.set("lower", "-1e10")
    limit.set("upper", "1e10")
    for key in ("effort", "velocity"):
        limit.set(key, limit.get(key, "1e10"))
