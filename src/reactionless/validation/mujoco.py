"""MuJoCo as an independent oracle for reactionless's floating-base dynamics.

The MuJoCo model is compiled from the **same URDF text** as the
:class:`~reactionless.model.FloatingBaseModel` (``model.urdf``, already pre-processed: rooted
at the base link, continuous joints made revolute). MuJoCo's URDF importer is told not to
fuse fixed links, not to drop or rebalance inertias and not to derive inertia from
geometry, so both engines see the URDF's inertial data exactly. Then the base body gets a
free joint (spatial model) or slide-x, slide-y, hinge-z joints (planar model), gravity is
set to zero and every joint is stripped of limits, damping, armature, friction and
springs; constraints (contacts, limits) are disabled.

Conventions converted here (MuJoCo's side on the left):

* free-joint ``qpos = [W_p_B (3), W_quat_B (4, scalar first)]``;
* free-joint ``qvel = [W_v_B (3), B_omega_B (3)]``: linear velocity of the body origin in
  the world frame, angular velocity in the **body** frame. Reactionless's mixed velocity is
  ``nu = T @ qvel`` with ``T = blockdiag(I, W_R_B, I)``; ``T`` is orthogonal, so
  ``M_mixed = T M T^T`` and ``f_mixed = T f``, and since ``d/dt (R B_omega) = R B_omegadot``
  the accelerations map with ``T`` alone (no velocity-product term);
* the planar base's slide and hinge joints already carry ``[vx, vy, omega_z]``;
* arm joints are matched by name (MuJoCo's dof order may differ on a branched tree).

MuJoCo is a test extra, not a dependency of reactionless: it is imported when an oracle is
built, and :class:`MujocoUnavailable` says so if it is missing.
"""

from __future__ import annotations

import importlib
import time
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from reactionless.errors import ReactionlessError
from reactionless.math import as_vector, quat_to_matrix
from reactionless.model.robot import PLANAR, FloatingBaseModel, State

#: Compiler settings put into the URDF's ``<mujoco>`` element before MuJoCo parses it.
COMPILER_SETTINGS = {
    "discardvisual": "true", "fusestatic": "false", "balanceinertia": "false",
    "inertiafromgeom": "false", "boundmass": "0", "boundinertia": "0", "alignfree": "false",
    "angle": "radian",
}

_FREE_JOINT = "reactionless_base_free"
_PLANAR_JOINTS = ("reactionless_base_x", "reactionless_base_y", "reactionless_base_yaw")

#: A joint reference for the PD law: ``t -> (q_d (n,) rad, qd_d (n,) rad/s)``.
JointReference = Callable[[float], tuple[np.ndarray, np.ndarray]]


class MujocoUnavailable(ReactionlessError, ImportError):
    """MuJoCo is not installed (it comes with the ``test`` extra: ``pip install -e .[test]``)."""


def import_mujoco():
    """Import and return the ``mujoco`` module.

    Raises
    ------
    MujocoUnavailable
        If the package cannot be imported.
    """
    try:
        return importlib.import_module("mujoco")
    except ImportError as exc:
        raise MujocoUnavailable(
            "the MuJoCo oracle needs the 'mujoco' package, which is a test extra of "
            "reactionless; install it with: pip install -e '.[test]' (or pip install mujoco)"
        ) from exc


#: MuJoCo's URDF importer makes a link named ``world`` the world body itself; a base link
#: of that name is renamed to this for MuJoCo.
RENAMED_WORLD_LINK = "reactionless_world_link"


def mujoco_urdf(model: FloatingBaseModel) -> str:
    """``model.urdf`` with a ``<mujoco><compiler .../></mujoco>`` element added.

    See :data:`COMPILER_SETTINGS`: no fusing of fixed links, inertias taken exactly as
    written, visual elements dropped. A link called ``world`` (which MuJoCo would weld to
    its world body) is renamed :data:`RENAMED_WORLD_LINK`.
    """
    root = ET.fromstring(model.urdf)
    for old in root.findall("mujoco"):
        root.remove(old)
    ext = ET.Element("mujoco")
    ET.SubElement(ext, "compiler", COMPILER_SETTINGS)
    root.insert(0, ext)
    for el in root.iter():
        if el.tag == "link" and el.get("name") == "world":
            el.set("name", RENAMED_WORLD_LINK)
        if el.tag in ("parent", "child") and el.get("link") == "world":
            el.set("link", RENAMED_WORLD_LINK)
    return ET.tostring(root, encoding="unicode")


def mujoco_body_name(link: str) -> str:
    """Return the MuJoCo body name of URDF link ``link`` (see :func:`mujoco_urdf`)."""
    return RENAMED_WORLD_LINK if link == "world" else link


@dataclass(frozen=True)
class PDGains:
    """Joint PD gains for MuJoCo actuators: ``tau = kp (q_d - q) + kd (qd_d - qd)``.

    Attributes
    ----------
    kp : float or array_like (n,)
        Proportional gain(s), N m / rad; positive.
    kd : float or array_like (n,)
        Derivative gain(s), N m s / rad.
    """

    kp: float | np.ndarray
    kd: float | np.ndarray

    def per_joint(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Return the gains as two (n,) arrays."""
        kp, kd = (np.broadcast_to(np.asarray(g, dtype=float), (n,)).copy()
                  for g in (self.kp, self.kd))
        if not np.all(kp > 0):
            raise ReactionlessError("PD gains: kp must be positive")
        return kp, kd


@dataclass
class MujocoRun:
    """The outcome of :meth:`MujocoOracle.simulate_pd`.

    Attributes
    ----------
    final_state : State
        State at the end of the run (mixed base velocity).
    t : float
        Simulated time reached, s.
    steps : int
        Number of ``mj_step`` calls.
    timestep : float
        Step size, s.
    wall_time_s : float
        Wall-clock time of the stepping loop, s.
    """

    final_state: State
    t: float
    steps: int
    timestep: float
    wall_time_s: float


class MujocoOracle:
    """A MuJoCo twin of a :class:`FloatingBaseModel`.

    Parameters
    ----------
    model : FloatingBaseModel
        The reactionless model; its ``urdf`` text is what MuJoCo loads.
    timestep : float
        Step of MuJoCo's RK4 integrator for :meth:`simulate_pd`, s.
    pd_gains : PDGains, optional
        If given, a second MuJoCo model with one PD actuator per arm joint is compiled for
        :meth:`simulate_pd` (the oracle's own model never has actuators).

    Raises
    ------
    MujocoUnavailable
        If MuJoCo is not installed.
    ReactionlessError
        If MuJoCo cannot compile the model or its joints do not match.
    """

    def __init__(
        self, model: FloatingBaseModel, *, timestep: float = 1e-3, pd_gains: PDGains | None = None
    ):
        self.mujoco = import_mujoco()
        self.model = model
        self.timestep = float(timestep)
        self.mj_model = self._compile(pd_gains=None)
        self.mj_data = self.mujoco.MjData(self.mj_model)
        self.pd_gains = pd_gains
        self.pd_model = None if pd_gains is None else self._compile(pd_gains=pd_gains)
        self._index(self.mj_model)

    # ------------------------------------------------------------------ building
    def _compile(self, *, pd_gains: PDGains | None):
        mj = self.mujoco
        model = self.model
        try:
            spec = mj.MjSpec.from_string(mujoco_urdf(model))
        except Exception as exc:  # MuJoCo raises ValueError; be generous about the type
            raise ReactionlessError(f"{model.name}: MuJoCo cannot parse the URDF ({exc})") from None
        base = spec.body(mujoco_body_name(model.base_link))
        if base is None or base.parent.name != spec.worldbody.name:
            raise ReactionlessError(
                f"{model.name}: MuJoCo does not root the model at '{model.base_link}'"
            )
        for joint in spec.joints:
            joint.limited = mj.mjtLimited.mjLIMITED_FALSE
            joint.actfrclimited = mj.mjtLimited.mjLIMITED_FALSE
            joint.armature = 0.0
            joint.frictionloss = 0.0
            # Scalars in MuJoCo 3, coefficient vectors in MuJoCo 4: zero them either way.
            joint.damping = np.zeros_like(np.atleast_1d(joint.damping)).squeeze()
            joint.stiffness = np.zeros_like(np.atleast_1d(joint.stiffness)).squeeze()
        if model.kind == PLANAR:
            axes = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
            types = (mj.mjtJoint.mjJNT_SLIDE, mj.mjtJoint.mjJNT_SLIDE, mj.mjtJoint.mjJNT_HINGE)
            # Joints of one body act in order: both slides move along the world axes, the
            # hinge then turns the base about its own origin.
            for name, jtype, axis in zip(_PLANAR_JOINTS, types, axes, strict=True):
                base.add_joint(name=name, type=jtype, axis=axis, pos=[0.0, 0.0, 0.0])
        else:
            base.add_freejoint(name=_FREE_JOINT)
        opt = spec.option
        opt.gravity = [0.0, 0.0, 0.0]
        opt.integrator = mj.mjtIntegrator.mjINT_RK4
        opt.timestep = self.timestep
        # No contacts or limits; no silent reset of a diverging run (simulate_pd reports it).
        opt.disableflags |= int(mj.mjtDisableBit.mjDSBL_CONSTRAINT)
        opt.disableflags |= int(mj.mjtDisableBit.mjDSBL_AUTORESET)
        if pd_gains is not None:
            kp, kd = pd_gains.per_joint(model.n)
            for i, name in enumerate(model.joint_names):
                act = spec.add_actuator(
                    name=f"pd_{name}", trntype=mj.mjtTrn.mjTRN_JOINT, target=name,
                    dyntype=mj.mjtDyn.mjDYN_NONE, gaintype=mj.mjtGain.mjGAIN_FIXED,
                    biastype=mj.mjtBias.mjBIAS_AFFINE, ctrllimited=mj.mjtLimited.mjLIMITED_FALSE,
                    forcelimited=mj.mjtLimited.mjLIMITED_FALSE,
                )
                gain, bias = np.zeros(len(act.gainprm)), np.zeros(len(act.biasprm))
                gain[0], bias[1], bias[2] = kp[i], -kp[i], -kd[i]
                act.gainprm, act.biasprm = gain, bias
        try:
            return spec.compile()
        except Exception as exc:
            raise ReactionlessError(f"{model.name}: MuJoCo cannot compile ({exc})") from None

    def _index(self, mjm) -> None:
        """Index arrays: reactionless coordinate order -> MuJoCo qpos / dof addresses."""
        mj = self.mujoco
        model = self.model
        if mjm.nv != model.nb + model.n:
            raise ReactionlessError(
                f"{model.name}: MuJoCo has {mjm.nv} dofs, reactionless {model.nb + model.n}"
            )

        def jid(name):
            j = mj.mj_name2id(mjm, mj.mjtObj.mjOBJ_JOINT, name)
            if j < 0:
                raise ReactionlessError(f"{model.name}: joint '{name}' missing in MuJoCo")
            return j

        if model.kind == PLANAR:
            base_q = [int(mjm.jnt_qposadr[jid(n)]) for n in _PLANAR_JOINTS]
            base_v = [int(mjm.jnt_dofadr[jid(n)]) for n in _PLANAR_JOINTS]
        else:
            j = jid(_FREE_JOINT)
            base_q = list(range(int(mjm.jnt_qposadr[j]), int(mjm.jnt_qposadr[j]) + 7))
            base_v = list(range(int(mjm.jnt_dofadr[j]), int(mjm.jnt_dofadr[j]) + 6))
        arm = [jid(n) for n in model.joint_names]
        for j in arm:
            one_dof = (int(mj.mjtJoint.mjJNT_HINGE), int(mj.mjtJoint.mjJNT_SLIDE))
            if int(mjm.jnt_type[j]) not in one_dof:
                raise ReactionlessError(f"{model.name}: MuJoCo joint {j} is not 1-DOF")
        self.qpos_base = np.array(base_q)
        self.qpos_arm = np.array([int(mjm.jnt_qposadr[j]) for j in arm])
        #: MuJoCo dof address of each reactionless velocity coordinate (nb + n,).
        self.dof_index = np.array(base_v + [int(mjm.jnt_dofadr[j]) for j in arm])

    # ------------------------------------------------------------------ conversions
    def _velocity_map(self, state: State) -> np.ndarray:
        """``T`` (nv, nv): ``nu_mixed = T @ qvel[dof_index]``."""
        T = np.eye(self.model.nb + self.model.n)
        if self.model.kind != PLANAR:
            T[3:6, 3:6] = state.base_rotation
        return T

    def load(self, state: State, data=None):
        """Write ``state`` into MuJoCo data (default: the oracle's own) and return it."""
        data = self.mj_data if data is None else data
        for array in (data.qpos, data.qvel, data.qacc_warmstart):
            array[:] = 0.0
        if self.model.kind == PLANAR:
            yaw = 2.0 * np.arctan2(state.base_quaternion[2], state.base_quaternion[3])
            data.qpos[self.qpos_base] = [state.base_position[0], state.base_position[1], yaw]
            v, w = state.base_linear_velocity, state.base_angular_velocity
            nu_b = [v[0], v[1], w[2]]
        else:
            x, y, z, w = state.base_quaternion
            data.qpos[self.qpos_base] = np.concatenate([state.base_position, [w, x, y, z]])
            nu_b = np.concatenate(
                [state.base_linear_velocity, state.base_rotation.T @ state.base_angular_velocity]
            )
        data.qpos[self.qpos_arm] = state.q
        data.qvel[self.dof_index] = np.concatenate([nu_b, state.qd])
        return data

    def state_of(self, data=None) -> State:
        """Return the reactionless :class:`State` held in MuJoCo data (mixed base velocity)."""
        data = self.mj_data if data is None else data
        model = self.model
        qb = data.qpos[self.qpos_base]
        v = data.qvel[self.dof_index]
        nb = model.nb
        q, qd = data.qpos[self.qpos_arm].copy(), v[nb:].copy()
        if model.kind == PLANAR:
            return model.state(q, qd=qd, base_position=[qb[0], qb[1], 0.0], base_yaw=qb[2],
                               base_linear_velocity=[v[0], v[1], 0.0],
                               base_angular_velocity=[0.0, 0.0, v[2]])
        quat = np.array([qb[4], qb[5], qb[6], qb[3]])
        quat /= np.linalg.norm(quat)
        return model.state(q, qd=qd, base_position=qb[:3], base_quaternion=quat,
                           base_linear_velocity=v[:3],
                           base_angular_velocity=quat_to_matrix(quat) @ v[3:6])

    def _full_mass_matrix(self, data) -> np.ndarray:
        mj = self.mujoco
        nv = self.mj_model.nv
        M = np.zeros((nv, nv))
        try:
            mj.mj_fullM(self.mj_model, data, M)  # MuJoCo >= 3.4: (m, d, dst)
        except TypeError:
            mj.mj_fullM(self.mj_model, M, data.qM)  # older: (m, dst, qM)
        return M

    # ------------------------------------------------------------------ oracle
    def evaluate(
        self, state: State, tau=None, *, base_wrench=None, ee_wrench=None
    ) -> dict[str, np.ndarray]:
        """MuJoCo's mass matrix, bias and accelerations at ``state``, in mixed coordinates.

        Parameters
        ----------
        state : State
            Where to evaluate (mixed base velocity).
        tau : array_like (n,), optional
            Joint torques, N m (default zero).
        base_wrench : array_like (nb,), optional
            Force and moment at the base-frame origin, inertial frame: ``[f (3); n (3)]``
            spatial, ``[fx, fy, nz]`` planar.
        ee_wrench : array_like (6,), optional
            Force and moment at the end-effector point, inertial frame. The end-effector
            frame must be a URDF link (a MuJoCo body).

        Returns
        -------
        dict
            ``"mass_matrix"`` (nv, nv); ``"bias"`` (nv,), ``[c_b; c_m]`` of eq. (1) (base
            force and moment at the base origin, inertial frame); ``"base_acceleration"``
            (nb,) mixed, inertial frame; ``"qdd"`` (n,) rad/s^2.
        """
        mj, model, m = self.mujoco, self.model, self.mj_model
        tau = np.zeros(model.n) if tau is None else as_vector(tau, model.n, "tau")
        data = self.load(state)
        data.qfrc_applied[:] = 0.0
        data.xfrc_applied[:] = 0.0
        if base_wrench is not None or ee_wrench is not None:
            mj.mj_fwdPosition(m, data)
            wrenches = []
            if base_wrench is not None:
                w = as_vector(base_wrench, model.nb, "base_wrench")
                if model.kind == PLANAR:
                    w = np.array([w[0], w[1], 0.0, 0.0, 0.0, w[2]])
                wrenches.append((mujoco_body_name(model.base_link), w))
            if ee_wrench is not None:
                wrenches.append((mujoco_body_name(model.ee_frame), as_vector(ee_wrench, 6, "ee")))
            for body_name, w in wrenches:
                body = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, body_name)
                if body < 0:
                    raise ReactionlessError(f"{model.name}: no MuJoCo body '{body_name}'")
                qfrc = np.zeros(m.nv)
                point = data.xpos[body].copy()
                mj.mj_applyFT(m, data, w[:3].copy(), w[3:].copy(), point, body, qfrc)
                data.qfrc_applied[:] += qfrc
        data.qfrc_applied[self.dof_index[model.nb :]] += tau
        mj.mj_forward(m, data)
        idx = self.dof_index
        T = self._velocity_map(state)
        M = self._full_mass_matrix(data)[np.ix_(idx, idx)]
        acc = T @ data.qacc[idx]
        return {"mass_matrix": T @ M @ T.T, "bias": T @ data.qfrc_bias[idx],
                "base_acceleration": acc[: model.nb].copy(), "qdd": acc[model.nb :].copy()}

    def mass_matrix(self, state: State) -> np.ndarray:
        """MuJoCo's generalized inertia (nv, nv) at ``state``, mixed convention."""
        return self.evaluate(state)["mass_matrix"]

    def bias(self, state: State) -> np.ndarray:
        """MuJoCo's bias forces ``[c_b; c_m]`` (nv,) at ``state`` (zero gravity), mixed."""
        return self.evaluate(state)["bias"]

    def accelerations(
        self, state: State, tau, *, base_wrench=None, ee_wrench=None
    ) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's ``(base_acceleration (nb,), qdd (n,))`` for joint torques ``tau`` (n,).

        External wrenches as in :meth:`evaluate`.
        """
        out = self.evaluate(state, tau, base_wrench=base_wrench, ee_wrench=ee_wrench)
        return out["base_acceleration"], out["qdd"]

    # ------------------------------------------------------------------ simulation
    def simulate_pd(self, state: State, *, duration: float, q_goal=None,
                    reference: JointReference | None = None, sample: str = "step") -> MujocoRun:
        """Run the PD law in MuJoCo with its RK4 integrator at :attr:`timestep`.

        The PD law is applied by MuJoCo **actuators** (one affine "general" actuator per
        joint, force ``kp ctrl - kp q - kd qd``), so it is evaluated in C at every RK4
        stage from the stage's ``q, qd``; the set-point enters through
        ``ctrl = q_d + (kd / kp) qd_d``. With ``sample="step"`` MuJoCo holds ``ctrl``
        constant over a step, so a time-varying ``reference`` is sampled once per step, at
        its start (zero-order hold). With ``sample="stage"`` MuJoCo's control callback sets
        ``ctrl`` from the reference at every RK4 stage, at the stage's time, as
        reactionless's RK4 evaluates its :class:`~reactionless.control.PDController`. A
        constant ``q_goal`` is tracked exactly as that controller tracks it.

        Parameters
        ----------
        state : State
            Initial state.
        duration : float
            Simulated time, s (rounded to a whole number of steps).
        q_goal : array_like (n,), optional
            Constant set-point, rad (``qd_d = 0``).
        reference : callable, optional
            ``t -> (q_d, qd_d)``; exclusive with ``q_goal``.
        sample : {"step", "stage"}
            Where a ``reference`` is sampled: once per step at its start, or at every RK4
            stage (through ``mujoco.set_mjcb_control``, restored to its previous value
            afterwards).

        Raises
        ------
        ReactionlessError
            If the oracle was built without ``pd_gains``, if neither/both of ``q_goal`` and
            ``reference`` are given, or if ``sample`` is neither ``"step"`` nor ``"stage"``.
        """
        if self.pd_model is None:
            raise ReactionlessError("build the oracle with pd_gains=PDGains(kp, kd) to simulate")
        if (q_goal is None) == (reference is None):
            raise ReactionlessError("give exactly one of q_goal and reference")
        if sample not in ("step", "stage"):
            raise ReactionlessError(f"sample must be 'step' or 'stage', not '{sample}'")
        mj = self.mujoco
        m = self.pd_model
        kp, kd = self.pd_gains.per_joint(self.model.n)
        data = self.load(state, mj.MjData(m))
        data.time = 0.0
        steps = int(round(duration / m.opt.timestep))
        ratio = kd / kp
        start = time.perf_counter()
        if q_goal is not None:
            data.ctrl[:] = as_vector(q_goal, self.model.n, "q_goal")
            for _ in range(steps):
                mj.mj_step(m, data)
        elif sample == "step":
            for _ in range(steps):
                q_d, qd_d = reference(data.time)
                data.ctrl[:] = np.asarray(q_d) + ratio * np.asarray(qd_d)
                mj.mj_step(m, data)
        else:

            def control(mj_model, mj_data):
                if mj_data is data:
                    q_d, qd_d = reference(mj_data.time)
                    mj_data.ctrl[:] = np.asarray(q_d) + ratio * np.asarray(qd_d)

            previous = mj.get_mjcb_control()
            mj.set_mjcb_control(control)
            try:
                for _ in range(steps):
                    mj.mj_step(m, data)
            finally:
                mj.set_mjcb_control(previous)
        wall = time.perf_counter() - start
        bad = data.warning[int(mj.mjtWarning.mjWARN_BADQACC)].number
        if bad or not np.all(np.isfinite(data.qvel)):
            raise ReactionlessError(
                f"{self.model.name}: the MuJoCo run diverged (non-finite or huge accelerations "
                f"at dof {data.warning[int(mj.mjtWarning.mjWARN_BADQACC)].lastinfo}, "
                f"t = {data.time:.6g} s); reduce the timestep or the gains"
            )
        return MujocoRun(self.state_of(data), float(data.time), steps, m.opt.timestep, wall)
