"""A robot arm on a free-floating base, built on Pinocchio.

Conventions (used across the whole API)
---------------------------------------
* Inertial frame ``W``; base frame ``B`` attached to the base link's URDF frame (for the
  built-in robots, at the base centre of mass).
* Configuration: base position ``W_p_B`` (3,) m, base attitude ``W_quat_B`` (4,) scalar
  last, joint coordinates ``q`` (n,) rad or m.
* **Base velocity is "mixed"**: the linear velocity of the base-frame origin and the
  angular velocity of the base, both expressed in the inertial frame. This is the
  convention of the paper's eq. (1)-(2) (and of SpaceDyn). The generalized velocity is
  ``nu = [W_v_B, W_omega_B, qd]`` for a spatial model (6 + n) and
  ``nu = [vx, vy, omega_z, qd]`` for a planar one (3 + n).
* Pinocchio's own free-flyer velocity is body-local; conversion happens only inside this
  module (:meth:`FloatingBaseModel.to_pinocchio`, :meth:`FloatingBaseModel.velocity_map`).
* A planar model moves in the inertial x-y plane: its base is a Pinocchio composite joint
  (translate x, translate y, rotate z), whose velocity is already in the mixed convention.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin

from reactionless.errors import ModelError
from reactionless.math import as_vector, quat_from_yaw, quat_to_matrix
from reactionless.model.urdf import inertia_problem, prepare_urdf

PLANAR = "planar"
SPATIAL = "spatial"

#: A URDF position or rate bound this large (or larger) is no bound (continuous joints
#: are prepared with +-1e10).
_UNBOUNDED = 1e9


@dataclass(frozen=True)
class State:
    """The state of a floating-base robot, in the mixed base-velocity convention.

    Attributes
    ----------
    base_position : ndarray (3,)
        ``W_p_B``, base-frame origin in the inertial frame, m.
    base_quaternion : ndarray (4,)
        ``W_quat_B``, base attitude, scalar last ``(qx, qy, qz, qw)``.
    q : ndarray (n,)
        Joint coordinates, rad (revolute) or m (prismatic).
    base_linear_velocity : ndarray (3,)
        ``W_v_B``, velocity of the base-frame origin in the inertial frame, m/s.
    base_angular_velocity : ndarray (3,)
        ``W_omega_B``, base angular velocity in the inertial frame, rad/s.
    qd : ndarray (n,)
        Joint rates, rad/s or m/s.
    """

    base_position: np.ndarray
    base_quaternion: np.ndarray
    q: np.ndarray
    base_linear_velocity: np.ndarray
    base_angular_velocity: np.ndarray
    qd: np.ndarray

    @property
    def base_rotation(self) -> np.ndarray:
        """``W_R_B`` (3, 3), the base attitude as a rotation matrix."""
        return quat_to_matrix(self.base_quaternion)

    def replace(self, **changes) -> State:
        """Return a copy with some fields replaced."""
        return replace(self, **changes)


@dataclass(frozen=True, eq=False)
class FloatingBaseModel:
    """An n-joint arm on a free-floating base (immutable; share it freely).

    Build one with :meth:`from_urdf` or :func:`reactionless.model.builtin_model`. The
    Pinocchio model inside is treated as read-only; algorithms take a ``data`` object from
    :meth:`create_data` (one per thread).

    Attributes
    ----------
    name : str
        Model name (built-in name or URDF file name).
    kind : str
        ``"planar"`` (base moves in x, y, yaw) or ``"spatial"`` (6-DOF base).
    pin_model : pinocchio.Model
        The Pinocchio model, with zero gravity.
    ee_frame : str
        Name of the end-effector frame.
    base_link : str
        Name of the base (satellite) link.
    urdf : str
        The URDF text the model was built from (after pre-processing).
    limits : tuple or None
        Joint position limits ``((lo, hi), ...)`` rad (n pairs) replacing the URDF's, or
        None (see :attr:`joint_limits`, :meth:`with_limits`).
    rate_limits : tuple or None
        Joint rate limits (n,) rad/s replacing the URDF's, or None.
    notes : tuple of str
        What the URDF loader read differently from urdfdom (joints without limits made
        unbounded, massless bodies allowed); shown by ``inspect`` and in a run's settings.
    """

    name: str
    kind: str
    pin_model: pin.Model = field(repr=False)
    ee_frame: str
    base_link: str
    urdf: str = field(repr=False)
    source: str = ""
    limits: tuple | None = field(default=None, repr=False)
    rate_limits: tuple | None = field(default=None, repr=False)
    notes: tuple[str, ...] = field(default=(), repr=False)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_urdf(cls, path_or_text: str | Path, *, kind: str = SPATIAL,
                  base_link: str | None = None, end_effector: str | None = None,
                  name: str | None = None, allow_massless: bool = False,
                  fixed_joints: Iterable[str] | Mapping[str, float] | None = None
                  ) -> FloatingBaseModel:
        """Build a model from a URDF file (or URDF text) on a free-floating base.

        Parameters
        ----------
        path_or_text : str or Path
            A URDF file path, or the URDF XML itself (a string starting with ``<``).
        kind : {"spatial", "planar"}
            ``"spatial"`` gives the base 6 DOF; ``"planar"`` restricts it to x, y and yaw
            (the arm's joints should then rotate about z).
        base_link : str, optional
            The satellite link; defaults to the URDF root.
        end_effector : str, optional
            A link or frame name; defaults to the last link of the longest chain.
        name : str, optional
            Model name used in results; defaults to the file name.
        allow_massless : bool
            Accept a moving link without ``<inertial>`` (noted in :attr:`notes`).
        fixed_joints : iterable of str or mapping of str to float, optional
            Joints frozen before the model is built (a gripper's fingers, mimic joints):
            names, frozen at 0, or names with their positions (rad, m for a prismatic
            joint); noted in :attr:`notes`. The model's joints are the others.

        Raises
        ------
        ModelError
            If the file is missing or malformed, a named link/frame does not exist, a
            link's inertial data is not physical or a moving link has no mass (see
            :func:`~reactionless.model.urdf.prepare_urdf`), the end-effector is fixed to
            the base link, or a planar model has a joint that does not move the arm in the
            base's x-y plane.
        """
        text, source = _read_urdf(path_or_text)
        if kind not in (PLANAR, SPATIAL):
            raise ModelError(f"model kind must be 'planar' or 'spatial', not '{kind}'")
        prepared = prepare_urdf(text, base_link=base_link, source=source,
                                allow_massless=allow_massless, fixed_joints=fixed_joints)
        if kind == PLANAR:
            root_joint = pin.JointModelComposite()
            root_joint.addJoint(pin.JointModelPX())
            root_joint.addJoint(pin.JointModelPY())
            root_joint.addJoint(pin.JointModelRZ())
        else:
            root_joint = pin.JointModelFreeFlyer()
        try:
            pmodel = pin.buildModelFromXML(prepared.xml, root_joint)
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"{source}: Pinocchio cannot build the model ({exc})") from None
        pmodel.gravity.linear[:] = 0.0
        ee = end_effector or prepared.leaf_link
        if not pmodel.existFrame(ee):
            frames = sorted({f.name for f in pmodel.frames if f.name != "universe"})
            raise ModelError(f"{source}: end-effector '{ee}' not found; frames are {frames}")
        model = cls(name=name or source, kind=kind, pin_model=pmodel, ee_frame=ee,
                    base_link=prepared.base_link, urdf=prepared.xml, source=source,
                    notes=prepared.notes)
        if model.n == 0:
            raise ModelError(f"{source}: the arm has no movable joint")
        if not len(model.chain_points()):
            raise ModelError(f"{source}: end-effector '{ee}' is fixed to the base link "
                             f"'{model.base_link}': no joint moves it; name a link or frame "
                             "of the arm")
        if kind == PLANAR:
            _check_planar(model, source)
        return model

    def create_data(self) -> pin.Data:
        """A fresh Pinocchio data object for this model (one per thread)."""
        return self.pin_model.createData()

    # ------------------------------------------------------------------ sizes
    @cached_property
    def nb(self) -> int:
        """Number of base velocity coordinates: 3 (planar) or 6 (spatial)."""
        return 3 if self.kind == PLANAR else 6

    @cached_property
    def nq_base(self) -> int:
        """Number of Pinocchio configuration entries of the base: 3 (planar) or 7."""
        return 3 if self.kind == PLANAR else 7

    @cached_property
    def n(self) -> int:
        """Number of arm joints (degrees of freedom of the manipulator)."""
        return self.pin_model.nv - self.nb

    @cached_property
    def m(self) -> int:
        """Number of reactionless constraints of eq. (3): 1 (planar) or 3 (spatial)."""
        return 1 if self.kind == PLANAR else 3

    @property
    def degree_of_redundancy(self) -> int:
        """DOR = n - m of the reaction null space (Sec. III-A)."""
        return self.n - self.m

    @cached_property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the arm joints, in coordinate order."""
        return tuple(self.pin_model.names[2:])

    @cached_property
    def ee_frame_id(self) -> int:
        """Pinocchio id of the end-effector frame."""
        return self.pin_model.getFrameId(self.ee_frame)

    @cached_property
    def total_mass(self) -> float:
        """Mass of the whole system, kg."""
        return float(sum(inertia.mass for inertia in self.pin_model.inertias))

    @cached_property
    def angular_rows(self) -> np.ndarray:
        """Indices (m,) of the constrained angular-momentum components in a 6-vector."""
        return np.array([5]) if self.kind == PLANAR else np.array([3, 4, 5])

    @cached_property
    def prismatic(self) -> np.ndarray:
        """Whether each arm joint (n,) bool slides (its angle, limits and rates in m, m/s)."""
        joints = list(self.pin_model.joints)[2:]  # after the universe and the base joint
        return np.array([j.shortname().startswith("JointModelP") for j in joints], dtype=bool)

    # ------------------------------------------------------------------ limits, size
    @cached_property
    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint position limits ``(lower, upper)``, each (n,) rad (m for prismatic).

        From :attr:`limits` when set, else the URDF's (Pinocchio's
        ``lowerPositionLimit`` / ``upperPositionLimit``); ``-inf`` / ``+inf`` where a joint
        is unbounded (a ``continuous`` joint, or a bound of magnitude 1e9 or more). Read-only.
        """
        if self.limits is not None:
            lower, upper = (np.array(v, dtype=float) for v in zip(*self.limits, strict=True))
        else:
            pm, nqb = self.pin_model, self.nq_base
            lower = np.array(pm.lowerPositionLimit[nqb:], dtype=float)
            upper = np.array(pm.upperPositionLimit[nqb:], dtype=float)
            lower[~(lower > -_UNBOUNDED)] = -np.inf
            upper[~(upper < _UNBOUNDED)] = np.inf
        lower.flags.writeable = upper.flags.writeable = False
        return lower, upper

    @cached_property
    def joint_rate_limits(self) -> np.ndarray:
        """Joint rate limits (n,) rad/s (m/s), ``inf`` where none.

        :attr:`rate_limits`, else the URDF's ``velocity`` (Pinocchio's ``velocityLimit``;
        0, as some published URDFs write, is no limit, as MuJoCo reads it). Read-only.
        """
        if self.rate_limits is not None:
            out = np.array(self.rate_limits, dtype=float)
        else:
            out = np.array(self.pin_model.velocityLimit[self.nb :], dtype=float)
            out[~((out > 0) & (out < _UNBOUNDED))] = np.inf  # a URDF velocity of 0: none
        out.flags.writeable = False
        return out

    @property
    def has_joint_limits(self) -> bool:
        """Whether any joint has a finite position limit."""
        lower, upper = self.joint_limits
        return bool(np.isfinite(lower).any() or np.isfinite(upper).any())

    def with_limits(self, joint_limits=None, joint_rate_limits=None) -> FloatingBaseModel:
        """A copy with other position and/or rate limits.

        ``joint_limits``: ``[[lo, hi], ...]`` (n pairs, rad); ``joint_rate_limits``: (n,)
        rad/s; each replaces the URDF's (None: keep the current ones).

        Raises
        ------
        ModelError
            Not one pair per joint, a NaN, ``lo >= hi``, or a rate limit not > 0.
        """
        changes = {}
        if joint_limits is not None:
            pairs = np.asarray(joint_limits, dtype=float)
            if pairs.shape != (self.n, 2) or np.isnan(pairs).any():
                raise ModelError(f"joint_limits: expected {self.n} pairs [lower, upper] (one "
                                 f"per joint), got {np.shape(joint_limits)}")
            bad = np.nonzero(~(pairs[:, 0] < pairs[:, 1]))[0]
            if len(bad):
                raise ModelError(f"joint_limits[{bad[0]}]: lower {pairs[bad[0], 0]} must be "
                                 f"below upper {pairs[bad[0], 1]}")
            changes["limits"] = tuple((float(lo), float(hi)) for lo, hi in pairs)
        if joint_rate_limits is not None:
            rates = np.asarray(joint_rate_limits, dtype=float)
            if rates.shape != (self.n,) or not (rates > 0).all():
                raise ModelError(f"joint_rate_limits: expected {self.n} numbers > 0 (one per "
                                 f"joint), got {np.asarray(joint_rate_limits).tolist()}")
            changes["rate_limits"] = tuple(float(r) for r in rates)
        return replace(self, **changes) if changes else self

    def with_payload(self, mass: float, centre, inertia) -> FloatingBaseModel:
        """A copy with a rigid body welded to the end-effector: a grasped target.

        Parameters
        ----------
        mass : float
            The body's mass, kg (> 0).
        centre : array_like (3,)
            Its centre of mass in the end-effector frame, m.
        inertia : array_like (3, 3)
            Its inertia about that centre, end-effector frame axes, kg m^2 (a rigid
            body's: :func:`~reactionless.model.urdf.inertia_problem`).

        The body is added to the end-effector link's inertia (Pinocchio's
        ``appendBodyToJoint``): the joints, limits and frames are the robot's, its
        :attr:`urdf` the robot's without the body; :attr:`name` gains ``+payload`` and
        :attr:`notes` the body's mass.

        Raises
        ------
        ModelError
            A mass that is not positive and finite, a centre that is not 3 finite numbers,
            an inertia that no rigid body has.
        """
        mass = float(mass)
        if not (np.isfinite(mass) and mass > 0.0):
            raise ModelError(f"payload mass must be positive, got {mass}")
        try:
            c = as_vector(centre, 3, "centre")
        except ValueError as exc:
            raise ModelError(f"payload {exc}") from None
        inertia = np.asarray(inertia, dtype=float)
        problem = inertia_problem(inertia)
        if problem is not None:
            raise ModelError(f"payload: {problem}")
        pm = pin.Model(self.pin_model)
        frame = pm.frames[self.ee_frame_id]
        pm.appendBodyToJoint(frame.parentJoint, pin.Inertia(mass, c, inertia), frame.placement)
        return replace(self, pin_model=pm, name=f"{self.name}+payload",
                       notes=(*self.notes, f"a payload of {mass:g} kg welded to the "
                                           "end-effector"))

    def chain_points(self, state: State | None = None) -> np.ndarray:
        """Origins of the joints that carry the end-effector, then the end-effector (k + 1, 3).

        In m, inertial frame, at ``state`` (default: the neutral state), first joint first;
        empty (0, 3) when no joint carries it.
        """
        state = state or self.neutral_state()
        pm, data = self.pin_model, self.create_data()
        qp, _ = self.to_pinocchio(state)
        pin.framesForwardKinematics(pm, data, qp)
        chain = []
        joint = pm.frames[self.ee_frame_id].parentJoint
        while joint > 1:  # joint 1 is the base
            chain.append(joint)
            joint = pm.parents[joint]
        if not chain:
            return np.zeros((0, 3))
        points = [data.oMi[j].translation for j in reversed(chain)]
        points.append(data.oMf[self.ee_frame_id].translation)
        return np.array(points, dtype=float)

    def reach(self, state: State | None = None) -> float:
        """Sum of the segment lengths (m) from the first joint to the end-effector.

        The segments join consecutive joint origins along the chain that carries the
        end-effector (:meth:`chain_points`), then the last joint to the end-effector frame.
        For revolute joints this does not depend on the configuration; with prismatic
        joints it is the reach at ``state`` (default: the neutral state), and
        :meth:`reach_bound` bounds it over every configuration.
        """
        points = self.chain_points(state)
        return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))

    def reach_bound(self, state: State | None = None) -> float:
        """An upper bound (m) of :meth:`reach` over every configuration within the limits.

        The reach at ``state`` plus, for each prismatic joint, its travel from there to the
        farther of its limits (``inf`` for an unbounded slide).
        """
        state = state or self.neutral_state()
        lower, upper = self.joint_limits
        q = np.asarray(state.q, dtype=float)
        travel = np.where(self.prismatic, np.maximum(upper - q, q - lower), 0.0)
        return self.reach(state) + float(np.sum(travel))

    @cached_property
    def characteristic_length(self) -> float:
        """The arm's length scale ``L``, m.

        Its :meth:`reach` at the neutral state (1 m if that is 0). Weights the
        linear-velocity columns of the normalised singularity measure
        (:func:`~reactionless.dynamics.normalised_singularity_index`).
        """
        return self.reach() or 1.0

    # ------------------------------------------------------------------ states
    def state(self, q, *, qd=None, base_position=None, base_quaternion=None,
              base_yaw: float | None = None, base_linear_velocity=None,
              base_angular_velocity=None) -> State:
        """Build a checked :class:`State`; the base defaults to rest at the origin.

        Parameters
        ----------
        q : array_like (n,)
            Joint coordinates, rad.
        qd : array_like (n,), optional
            Joint rates, rad/s (default zero).
        base_position : array_like (3,), optional
            ``W_p_B``, m (default origin).
        base_quaternion : array_like (4,), optional
            ``W_quat_B`` scalar last (default identity). Exclusive with ``base_yaw``.
        base_yaw : float, optional
            Base yaw about inertial z, rad.
        base_linear_velocity, base_angular_velocity : array_like (3,), optional
            Mixed base twist, m/s and rad/s, inertial frame (default zero).

        Raises
        ------
        ShapeError
            On a wrong size or a NaN.
        """
        n = self.n
        q = as_vector(q, n, "q")
        qd = _vector_or_zero(qd, n, "qd")
        p = _vector_or_zero(base_position, 3, "base_position")
        if base_quaternion is not None and base_yaw is not None:
            raise ModelError("give base_quaternion or base_yaw, not both")
        if base_quaternion is not None:
            quat = as_vector(base_quaternion, 4, "base_quaternion")
            norm = np.linalg.norm(quat)
            if norm < 1e-12:
                raise ModelError("base_quaternion has zero norm")
            quat = quat / norm
        else:
            yaw = 0.0 if base_yaw is None else float(as_vector(base_yaw, 1, "base_yaw")[0])
            quat = quat_from_yaw(yaw)
        v = _vector_or_zero(base_linear_velocity, 3, "base_linear_velocity")
        w = _vector_or_zero(base_angular_velocity, 3, "base_angular_velocity")
        if self.kind == PLANAR:
            if abs(p[2]) > 0 or abs(v[2]) > 0 or abs(w[0]) > 0 or abs(w[1]) > 0:
                raise ModelError("a planar model's base moves in x, y and yaw only")
            if abs(quat[0]) > 1e-12 or abs(quat[1]) > 1e-12:
                raise ModelError("a planar model's base attitude must be a yaw rotation")
        return State(p, quat, q, v, w, qd)

    def to_pinocchio(self, state: State) -> tuple[np.ndarray, np.ndarray]:
        """Pinocchio configuration (nq,) and velocity (nv,) of a :class:`State`."""
        if self.kind == PLANAR:
            yaw = 2.0 * np.arctan2(state.base_quaternion[2], state.base_quaternion[3])
            qp = np.concatenate([state.base_position[:2], [yaw], state.q])
            vp = np.concatenate([state.base_linear_velocity[:2], state.base_angular_velocity[2:],
                                 state.qd])
            return qp, vp
        R = state.base_rotation
        qp = np.concatenate([state.base_position, state.base_quaternion, state.q])
        vp = np.concatenate(
            [R.T @ state.base_linear_velocity, R.T @ state.base_angular_velocity, state.qd]
        )
        return qp, vp

    def from_pinocchio(self, qp: np.ndarray, vp: np.ndarray) -> State:
        """Inverse of :meth:`to_pinocchio`; a spatial quaternion is normalised."""
        nqb, nb = self.nq_base, self.nb
        if self.kind == PLANAR:
            p = np.array([qp[0], qp[1], 0.0])
            quat = quat_from_yaw(qp[2])
            v = np.array([vp[0], vp[1], 0.0])
            w = np.array([0.0, 0.0, vp[2]])
        else:
            p = np.array(qp[:3])
            quat = np.array(qp[3:7]) / np.linalg.norm(qp[3:7])
            R = quat_to_matrix(quat)
            v = R @ vp[:3]
            w = R @ vp[3:6]
        return State(p, quat, np.array(qp[nqb:]), v, w, np.array(vp[nb:]))

    def velocity_map(self, qp: np.ndarray) -> np.ndarray:
        """Matrix ``T`` (nv, nv) with ``nu_mixed = T @ v_pinocchio`` at configuration ``qp``.

        ``T`` is orthogonal (identity for a planar model, ``blockdiag(R, R, I)`` for a
        spatial one), so ``v_pinocchio = T.T @ nu_mixed`` and generalized forces map the
        same way: ``f_mixed = T @ f_pinocchio``.
        """
        T = np.eye(self.pin_model.nv)
        if self.kind == SPATIAL:
            R = quat_to_matrix(qp[3:7])
            T[:3, :3] = R
            T[3:6, 3:6] = R
        return T

    def neutral_state(self) -> State:
        """The state with all joints at zero and the base at rest at the origin."""
        return self.state(np.zeros(self.n))


def _check_planar(model: FloatingBaseModel, source: str, tol: float = 1e-9) -> None:
    """Raise :class:`ModelError` naming the first joint that moves the arm off the x-y plane.

    At the neutral configuration, each arm joint's motion (its column of the world-aligned
    joint Jacobian) must be a rotation about an axis along the base's z (no linear
    velocity along z) or a translation in the x-y plane. With every revolute axis along z
    the arm stays in its plane in every configuration.
    """
    pm, data = model.pin_model, model.create_data()
    q0 = pin.neutral(pm)
    pin.computeJointJacobians(pm, data, q0)
    for joint in range(2, pm.njoints):
        J = pin.getJointJacobian(pm, data, joint, pin.LOCAL_WORLD_ALIGNED)
        for col in range(pm.idx_vs[joint], pm.idx_vs[joint] + pm.nvs[joint]):
            v, w = J[:3, col], J[3:, col]
            if abs(w[0]) > tol or abs(w[1]) > tol or abs(v[2]) > tol:
                axis = w if np.linalg.norm(w) > tol else v
                raise ModelError(
                    f"{source}: kind 'planar': joint '{pm.names[joint]}' moves the arm out of "
                    f"the base's x-y plane (axis {np.round(axis, 6).tolist()} in the base "
                    "frame; a planar arm's joints rotate about z)")


def _vector_or_zero(value, size: int, name: str) -> np.ndarray:
    return np.zeros(size) if value is None else as_vector(value, size, name)


def _read_urdf(path_or_text: str | Path) -> tuple[str, str]:
    if isinstance(path_or_text, str) and path_or_text.lstrip().startswith("<"):
        return path_or_text, "URDF text"
    path = Path(path_or_text)
    if not path.is_file():
        raise ModelError(f"{path}: URDF file not found")
    try:
        return path.read_text(), path.name
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelError(f"{path}: cannot read ({exc})") from None
