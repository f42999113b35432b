"""What a robot model is, and what the reactionless quantities are at one configuration.

:func:`inspect_model` gathers, for a :class:`~reactionless.model.FloatingBaseModel`, the
mass properties of every body, the sizes of Sec. III-A (``n``, ``m``, ``n - m``), the HDC
primitives (Sec. III-B), the arm's reach and, at one configuration with the base at rest
at the origin, ``H~bm`` (eq. 3), the reaction null space (eq. 8), ``J_g`` (eq. 4), ``H~bh``
(eq. 5) and ``S`` (eq. 18). The result, :class:`ModelSummary`, prints as text or as a
JSON-ready dict; ``reactionless inspect`` shows either. :func:`resolve_model` turns a
built-in name or a URDF path into a model.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from reactionless.dynamics import (
    NO_REACH,
    UNEVEN_REACH,
    coupling_inertia,
    coupling_to_task,
    end_effector_position,
    generalized_jacobian,
    kinematic_pass,
    momentum_base_map,
    reaction_null_space,
    reactionless_reach,
    task_normalised_singularity_index,
    task_singularity_index,
)
from reactionless.errors import ModelError
from reactionless.math import jsonable
from reactionless.model import BUILTIN_MODELS, FloatingBaseModel, State, builtin_model
from reactionless.model.builtin import SATELLITE_7DOF_HOME
from reactionless.planning.primitives import primitive_rates, primitives

#: Configurations shown by default, rad: the paper's start for its planar robot.
DEFAULT_CONFIGURATIONS: dict[str, tuple[float, ...]] = {
    "paper-planar3": (-1.3, 2.9, 2.6),
    "satellite-7dof": SATELLITE_7DOF_HOME,
}

#: Names of the rows of ``x_h`` (the end-effector twist of eq. 4), planar and spatial.
TASK_ROW_NAMES = {
    "planar": ("v_x", "v_y", "omega_z"),
    "spatial": ("v_x", "v_y", "v_z", "omega_x", "omega_y", "omega_z"),
}


# ---------------------------------------------------------------------- model look-up
def resolve_model(
    spec: str | Path,
    *,
    kind: str | None = None,
    base_link: str | None = None,
    end_effector: str | None = None,
    allow_massless: bool = False,
    fixed_joints: Sequence[str] | Mapping[str, float] | None = None,
) -> FloatingBaseModel:
    """Return the model a user names: a built-in model name or a URDF file path.

    Parameters
    ----------
    spec : str or Path
        A key of :data:`reactionless.model.BUILTIN_MODELS`, or the path of a URDF file.
    kind : {"planar", "spatial"}, optional
        For a URDF: how the base moves (default ``"spatial"``).
    base_link, end_effector : str, optional
        For a URDF: the satellite link and the end-effector link or frame (defaults: the
        URDF root, the last link of the longest chain).
    allow_massless : bool
        For a URDF: accept a moving link without mass (noted).
    fixed_joints : sequence of str or mapping of str to float, optional
        For a URDF: joints frozen (at 0, or at the mapped position, rad or m).

    Raises
    ------
    ModelError
        If ``spec`` is neither a built-in name nor an existing file, if the URDF cannot be
        built, or if URDF-only options are given with a built-in model.
    """
    text = str(spec)
    if text in BUILTIN_MODELS:
        for option, value in (("kind", kind), ("base-link", base_link),
                              ("end-effector", end_effector), ("fixed-joints", fixed_joints)):
            if value is not None:
                raise ModelError(
                    f"--{option} is for a URDF model; the built-in model '{text}' fixes it"
                )
        return builtin_model(text)
    path = Path(text).expanduser()
    if not path.is_file():
        names = ", ".join(sorted(BUILTIN_MODELS))
        what = "is a directory" if path.is_dir() else "is neither a built-in model nor a file"
        raise ModelError(f"{text}: {what}; give a URDF file or one of: {names}")
    return FloatingBaseModel.from_urdf(
        path, kind=kind or "spatial", base_link=base_link, end_effector=end_effector,
        allow_massless=allow_massless, fixed_joints=fixed_joints,
    )


def default_configuration(model: FloatingBaseModel) -> np.ndarray:
    """Joint angles (n,) rad shown when none are given: the paper's start, else zeros."""
    q = DEFAULT_CONFIGURATIONS.get(model.name)
    if q is not None and len(q) == model.n:
        return np.array(q, dtype=float)
    return np.zeros(model.n)


# ---------------------------------------------------------------------- summary types
@dataclass(frozen=True)
class BodyInertia:
    """Mass properties of one rigid body, as Pinocchio holds them after merging fixed links.

    Attributes
    ----------
    link : str
        Name of the body's (first) URDF link.
    joint : str
        The joint that moves it (``root_joint`` for the base).
    mass : float
        kg.
    com : ndarray (3,)
        Centre of mass in the joint's frame, m.
    inertia : ndarray (3, 3)
        Rotational inertia about the centre of mass, in the joint's frame, kg m^2.
    """

    link: str
    joint: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True)
class PrimitiveSummary:
    """One HDC primitive and the joint-rate direction it has at the configuration.

    Attributes
    ----------
    label : str
        Paper-style label, e.g. ``"P+1"``.
    joints : tuple of int
        Actuated joints, 1-based.
    joint_names : tuple of str
        Their names.
    direction : ndarray (n,)
        Joint rates at unit speed (rad/s per rad/s of ``zeta_dot``); zero when the
        primitive is unavailable at the configuration.
    """

    label: str
    joints: tuple[int, ...]
    joint_names: tuple[str, ...]
    direction: np.ndarray

    @property
    def available(self) -> bool:
        """Whether the primitive can move at the configuration (its ``H~bm^a`` has full rank)."""
        return bool(np.any(self.direction != 0.0))


@dataclass(frozen=True)
class ModelSummary:
    """Everything :func:`inspect_model` reports (SI units, inertial frame).

    Attributes
    ----------
    name, kind, source, base_link, ee_frame : str
        As on :class:`~reactionless.model.FloatingBaseModel`.
    joint_names : tuple of str
        Arm joints, in coordinate order.
    n, m, degree_of_redundancy : int
        DOF, reactionless constraints (eq. 3) and ``n - m``.
    total_mass : float
        kg.
    base : BodyInertia
        The satellite.
    links : tuple of BodyInertia
        Every body moved by an arm joint, in joint order.
    primitives : tuple of PrimitiveSummary
        ``2 C(n, m + 1)`` primitives; empty when ``n <= m``.
    reach : float
        Sum of the segment lengths from the first joint to the end-effector, m.
    q : ndarray (n,)
        The configuration of the quantities below, rad; base at rest at the origin.
    ee_position : ndarray (3,)
        End-effector position at ``q``, m.
    task_rows : tuple of str
        Names of the rows of ``J_g`` and the columns of ``H~bh``.
    Hbm : ndarray (m, n)
        ``H~bm`` of eq. (3), kg m^2.
    null_space : ndarray (n, n - m)
        Orthonormal basis of the reaction null space (the ``g_j`` of eq. 8).
    Jg : ndarray (k, n)
        Generalized Jacobian of eq. (4).
    Hbh : ndarray (m, k) or None
        ``H~bh`` of eq. (5); None where ``J_g`` is singular.
    singularity_index : float
        ``S`` of eq. (18) (0 where ``J_g`` is singular).
    joint_limits : ndarray (n, 2)
        Position limits ``[lower, upper]`` per joint, rad, m for a prismatic joint
        (``-inf`` / ``inf``: unbounded).
    joint_rate_limits : ndarray (n,)
        Rate limits, rad/s, m/s for a prismatic joint (``inf``: none).
    singularity_measure : float
        The scale-free singularity measure in [0, 1] (0 where ``S`` is 0).
    reactionless_reach : ndarray (rows,)
        Singular values of ``J_g P`` at ``q``, m/rad, largest first
        (:func:`~reactionless.dynamics.reactionless_reach`): how far the end-effector moves
        per radian of reactionless joint motion, direction by direction.
    """

    name: str
    kind: str
    source: str
    base_link: str
    ee_frame: str
    joint_names: tuple[str, ...]
    n: int
    m: int
    degree_of_redundancy: int
    total_mass: float
    base: BodyInertia
    links: tuple[BodyInertia, ...]
    primitives: tuple[PrimitiveSummary, ...]
    reach: float
    q: np.ndarray
    ee_position: np.ndarray
    task_rows: tuple[str, ...]
    Hbm: np.ndarray
    null_space: np.ndarray
    Jg: np.ndarray
    Hbh: np.ndarray | None
    singularity_index: float
    joint_limits: np.ndarray = None
    joint_rate_limits: np.ndarray = None
    singularity_measure: float = 0.0
    notes: tuple[str, ...] = ()
    prismatic: tuple[bool, ...] = ()  # per joint: a slide (m, m/s)
    reactionless_reach: np.ndarray = None

    # ------------------------------------------------------------------ views
    def to_dict(self) -> dict:
        """A JSON-ready dict: arrays as (nested) lists, non-finite numbers as None."""

        def body(b: BodyInertia) -> dict:
            return {"link": b.link, "joint": b.joint, "mass_kg": b.mass,
                    "com_m": b.com, "inertia_kgm2": b.inertia}

        out = {
            "name": self.name, "kind": self.kind, "source": self.source,
            "base_link": self.base_link, "end_effector": self.ee_frame,
            "joint_names": list(self.joint_names), "n": self.n, "m": self.m,
            "degree_of_redundancy": self.degree_of_redundancy, "total_mass_kg": self.total_mass,
            "base": body(self.base), "links": [body(b) for b in self.links],
            "primitives": [
                {"label": p.label, "joints": list(p.joints), "joint_names": list(p.joint_names),
                 "available": p.available, "direction": p.direction}
                for p in self.primitives
            ],
            "reach_m": self.reach,
            "joint_limits_rad": self.joint_limits,  # unbounded sides as None
            "joint_rate_limits_rad_s": self.joint_rate_limits,
            "prismatic_joints": [n for n, p in zip(self.joint_names, self.prismatic,
                                                   strict=False) if p],
            "notes": list(self.notes),
            "configuration": {
                "q_rad": self.q, "base": "at rest at the origin",
                "ee_position_m": self.ee_position, "task_rows": list(self.task_rows),
                "Hbm": self.Hbm, "reaction_null_space": self.null_space, "Jg": self.Jg,
                "Hbh": self.Hbh, "singularity_index": self.singularity_index,
                "singularity_measure": self.singularity_measure,
                "reactionless_reach_m_per_rad": self.reactionless_reach,
            },
        }
        return jsonable(out)

    def to_text(self) -> str:
        """A readable multi-line report (what ``reactionless inspect`` prints)."""
        lines = [
            f"model {self.name} ({self.kind}), from {self.source}",
            f"  base link {self.base_link}, end-effector {self.ee_frame}",
            f"  joints {', '.join(self.joint_names)}",
            f"DOF n = {self.n}, reactionless constraints m = {self.m}, "
            f"degree of redundancy n - m = {self.degree_of_redundancy}",
            f"reach {_num(self.reach)} m (segment lengths from the first joint to the "
            "end-effector)",
            f"total mass {_num(self.total_mass)} kg",
            *_limit_lines(self.joint_names, self.joint_limits, self.joint_rate_limits,
                          self.prismatic),
            *(f"note: {note}" for note in self.notes),
            "",
            "bodies: mass kg, CoM m and inertia about the CoM kg m^2 (in the joint frame)",
        ]
        width = max(len(b.link) for b in (self.base, *self.links))
        for b in (self.base, *self.links):
            products = b.inertia[[0, 0, 1], [1, 2, 2]]
            line = (
                f"  {b.link:<{width}}  mass {_num(b.mass):>8}  com {_vec(b.com)}  "
                f"Ixx Iyy Izz {_vec(np.diag(b.inertia))}"
            )
            if np.any(np.abs(products) > 1e-12):
                line += f"  Ixy Ixz Iyz {_vec(products)}"
            lines.append(line)
        lines.append("")
        if self.primitives:
            lines.append(
                f"HDC primitives ({len(self.primitives)}): each actuates m + 1 = {self.m + 1} "
                "joints and locks the others; direction = joint rates at unit speed at q"
            )
            for p in self.primitives:
                joints = ", ".join(str(j) for j in p.joints)
                state = _vec(p.direction) if p.available else "unavailable (H~bm^a rank-deficient)"
                lines.append(f"  {p.label:<5} joints {joints:<{3 * (self.m + 1)}} {state}")
        else:
            lines.append("HDC primitives: none (they need n > m)")
        lines += [
            "",
            f"at q = {_vec(self.q)} rad, base at rest at the origin",
            f"  end-effector {_vec(self.ee_position)} m",
            f"  H~bm ({_shape(self.Hbm)}) kg m^2, eq. (3):",
            _matrix(self.Hbm),
            f"  reaction null space basis ({_shape(self.null_space)}), columns g_j of eq. (8):",
            _matrix(self.null_space),
            f"  J_g ({_shape(self.Jg)}), rows {', '.join(self.task_rows)}, eq. (4):",
            _matrix(self.Jg),
        ]
        if self.Hbh is None:
            lines.append("  H~bh: undefined (J_g is singular)")
        else:
            lines += [
                f"  H~bh ({_shape(self.Hbh)}), columns {', '.join(self.task_rows)}, eq. (5):",
                _matrix(self.Hbh),
            ]
        lines.append(f"  singularity index S = {_num(self.singularity_index)}, eq. (18)")
        lines.append(f"  normalised singularity measure = {_num(self.singularity_measure)} "
                     "(scale-free, in [0, 1])")
        lines += _reach_lines(self.reactionless_reach)
        return "\n".join(lines)


# ---------------------------------------------------------------------- computation
def inspect_model(model: FloatingBaseModel, q=None) -> ModelSummary:
    """Summarize ``model`` and evaluate the reactionless quantities at ``q``.

    Parameters
    ----------
    model : FloatingBaseModel
        The robot.
    q : array_like (n,), optional
        Joint angles, rad (default :func:`default_configuration`). The base is at rest at
        the origin with identity attitude.

    Returns
    -------
    ModelSummary

    Raises
    ------
    ShapeError
        If ``q`` has the wrong size or is not finite.
    """
    q = default_configuration(model) if q is None else q
    state = model.state(q)
    data = model.create_data()
    base, links = _bodies(model)

    at = kinematic_pass(model, state, data=data)
    Hbm = coupling_inertia(model, at)
    Jg = generalized_jacobian(model, at, B=momentum_base_map(model, at))
    Hbh = coupling_to_task(Hbm, Jg)
    if not np.all(np.isfinite(Hbh)):
        Hbh = None
    S = task_singularity_index(model, Hbm, Jg)
    N = task_normalised_singularity_index(model, Hbm, Jg)

    summaries = [
        PrimitiveSummary(prim.label, tuple(j + 1 for j in prim.joints),
                         tuple(model.joint_names[j] for j in prim.joints),
                         primitive_rates(Hbm, prim, 1.0))
        for prim in (primitives(model.n, model.m) if model.n > model.m else ())
    ]
    builtin = model.name in BUILTIN_MODELS and model.source == "URDF text"
    return ModelSummary(
        name=model.name, kind=model.kind, source="built-in" if builtin else model.source,
        base_link=model.base_link, ee_frame=model.ee_frame, joint_names=model.joint_names,
        n=model.n, m=model.m, degree_of_redundancy=model.degree_of_redundancy,
        total_mass=model.total_mass, base=base, links=links, primitives=tuple(summaries),
        reach=arm_reach(model, state), q=np.array(state.q),
        ee_position=end_effector_position(model, state, data=data),
        task_rows=TASK_ROW_NAMES[model.kind], Hbm=Hbm,
        null_space=reaction_null_space(model, at), Jg=Jg, Hbh=Hbh,
        singularity_index=float(S), joint_limits=np.stack(model.joint_limits, axis=1),
        joint_rate_limits=np.array(model.joint_rate_limits), singularity_measure=float(N),
        notes=tuple(model.notes), prismatic=tuple(bool(p) for p in model.prismatic),
        reactionless_reach=reactionless_reach(model, at),
    )


def arm_reach(model: FloatingBaseModel, state: State | None = None) -> float:
    """Sum of the segment lengths (m) from the first joint to the end-effector.

    :meth:`~reactionless.model.FloatingBaseModel.reach`.
    """
    return model.reach(state)


def _reach_lines(reach) -> list[str]:
    """``J_g P``'s singular values for :meth:`ModelSummary.to_text`, and what they mean."""
    if reach is None or not len(reach):
        return []
    ratio = reach[-1] / max(reach[0], 1e-300)
    lines = [f"  reactionless reach (J_g P's singular values) = {_vec(reach)} m/rad, smallest "
             f"over largest {ratio:.2g}"]
    if ratio < NO_REACH:
        lines.append("    no reactionless joint motion moves the end-effector in one direction: "
                     "targets need loops of the joints (capture's gaits)")
    elif ratio < UNEVEN_REACH:
        lines.append("    reactionless joint motions barely move the end-effector in one "
                     "direction: targets far off it need long loops of the joints, or stall")
    return lines


def _limit_lines(names, limits, rates, prismatic=()) -> list[str]:
    """The joint limits of :meth:`ModelSummary.to_text`, one line per joint."""
    if limits is None:
        return []
    if not np.isfinite(limits).any() and not np.isfinite(rates).any():
        return ["joint limits: none (every joint unbounded)"]
    lines = ["joint limits: position rad [lower, upper], rate rad/s (m, m/s: prismatic)"]
    width = max(len(name) for name in names)
    for i, (name, (lo, hi), rate) in enumerate(zip(names, limits, rates, strict=True)):
        unit = "  (prismatic: m, m/s)" if i < len(prismatic) and prismatic[i] else ""
        lines.append(f"  {name:<{width}}  [{_num(lo)}, {_num(hi)}]  rate {_num(rate)}{unit}")
    return lines


def _bodies(model: FloatingBaseModel) -> tuple[BodyInertia, tuple[BodyInertia, ...]]:
    """The base and the bodies moved by each arm joint, with their link names."""
    pm = model.pin_model
    link_of: dict[int, str] = {}
    for frame in pm.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint not in link_of:
            link_of[frame.parentJoint] = frame.name
    bodies = [
        BodyInertia(model.base_link if j == 1 else link_of.get(j, pm.names[j]), pm.names[j],
                    float(pm.inertias[j].mass), np.array(pm.inertias[j].lever),
                    np.array(pm.inertias[j].inertia))
        for j in range(1, pm.njoints)
    ]
    return bodies[0], tuple(bodies[1:])


# ---------------------------------------------------------------------- formatting
def _num(x: float) -> str:
    return f"{x:.6g}"


def _vec(v) -> str:
    return "[" + ", ".join(f"{float(x):.4g}" for x in np.ravel(v)) + "]"


def _shape(a: np.ndarray) -> str:
    return " x ".join(str(s) for s in a.shape)


def _matrix(a: np.ndarray, indent: str = "    ") -> str:
    a = np.where(np.abs(a) < 1e-12, 0.0, a)
    text = np.array2string(a, precision=5, suppress_small=False, max_line_width=120,
                           floatmode="maxprec")
    return "\n".join(indent + line for line in text.splitlines())


__all__ = [
    "DEFAULT_CONFIGURATIONS", "TASK_ROW_NAMES", "BodyInertia", "ModelSummary",
    "PrimitiveSummary", "arm_reach", "default_configuration", "inspect_model", "resolve_model",
]
