"""The result of a run: sampled time series, how it ended, what produced it, its metrics."""

from __future__ import annotations

import json
import platform
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin

from reactionless.math import (
    jsonable,
    normalised_quaternion,
    quat_rotate,
    quat_to_matrix,
    yaw_from_matrix,
)
from reactionless.metrics import attitude_change, max_jump, max_norm, momentum_drift
from reactionless.model.robot import FloatingBaseModel, State

#: Series stored per sample, with their per-sample shape ("n" = number of joints).
SERIES = {"base_position": 3, "base_quaternion": 4, "base_linear_velocity": 3,
          "base_angular_velocity": 3, "q": "n", "qd": "n", "tau": "n", "ee_position": 3,
          "linear_momentum": 3, "angular_momentum": 3, "coupling_momentum": 3,
          "joint_linear_momentum": 3}


def provenance() -> dict:
    """Versions of the software that produced a result."""
    from reactionless import __version__

    out = {"reactionless": __version__, "pinocchio": pin.__version__, "numpy": np.__version__}
    try:
        import scipy

        out["scipy"] = scipy.__version__
    except ImportError:  # pragma: no cover - scipy is a dependency
        pass
    out["python"] = platform.python_version()
    return out


#: Names of the strategy series a run may carry in ``result.series`` (N, ...) per sample.
Q_REF = "q_ref"  # reference joint angles (N, n), rad
PRIMITIVE = "primitive"  # signed number of the active HDC primitive (N,), 0 outside HDC
SINGULARITY_INDEX = "singularity_index"  # S of eq. (18) at each sample (N,)
SINGULARITY_MEASURE = "singularity_measure"  # the scale-free measure at each sample (N,)
PLAN_SINGULARITY_INDEX = "plan_singularity_index"  # S of the plan's reference (N,)
TARGET_PATH = "target_path"  # a moving target's position at each sample (N, 3), m, inertial

#: Series derived from the raw samples, with their per-sample shape ("n" = joints).
MIXED_SERIES = ("base_position", "base_quaternion", "base_linear_velocity",
                "base_angular_velocity", "q", "qd")
DERIVED_SERIES = ("ee_position", "linear_momentum", "angular_momentum", "coupling_momentum",
                  "joint_linear_momentum")


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Sampled time series of a run (all in SI units, inertial frame, mixed base velocity).

    A result is built once, from the raw samples in Pinocchio's coordinates, and not
    changed afterwards: :meth:`with_`, :meth:`head` and :meth:`concatenate` return new
    results. The mixed-convention series and the derived ones (end-effector, momentum) are
    computed from the raw samples on first access (one Pinocchio pass per sample) and
    cached, so a planner that evaluates many candidate motions pays only for what it reads.

    Attributes
    ----------
    model : FloatingBaseModel
    t : ndarray (N,)
        Sample times, s.
    q_pin : ndarray (N, nq)
        Pinocchio configurations (base position, base quaternion scalar last for a spatial
        model or yaw for a planar one, joint angles).
    v_pin : ndarray (N, nv)
        Pinocchio velocities (body-local base twist for a spatial model,
        ``[vx, vy, omega_z]`` for a planar one, joint rates).
    tau : ndarray (N, n)
        Joint torques, N m.
    status : str
        How the run ended (``completed``, ``captured``, ``singular``, ``stalled``, ``failed``,
        ...).
    message : str
        A sentence on how it ended.
    settings : dict
        What produced it: model, strategy, parameters, integrator, tolerances.
    series : dict of str -> ndarray (N, ...)
        Strategy-specific series (:data:`SINGULARITY_INDEX`, :data:`PRIMITIVE`,
        :data:`Q_REF`).
    info : dict
        Strategy-specific scalars (capture time, switches, ...), merged into the metrics.
    wall_time_s : float
        Wall-clock time of the simulation, s.
    n_rhs : int
        Right-hand-side evaluations.
    absorption : SimulationResult or None
        What followed the run with another model: the robot holding a captured target
        while it absorbs its momentum (``capture``'s ``absorb_duration``), or None.

    Derived series (cached properties): ``base_position``, ``base_linear_velocity``,
    ``base_angular_velocity`` (N, 3): ``W_p_B`` m, ``W_v_B`` m/s, ``W_omega_B`` rad/s;
    ``base_quaternion`` (N, 4) ``W_quat_B`` scalar last, unit; ``q``, ``qd`` (N, n) rad,
    rad/s; ``ee_position`` (N, 3) m; ``linear_momentum`` ``P`` (N, 3) kg m/s;
    ``angular_momentum`` ``L_G`` (N, 3) kg m^2/s about the system CoM;
    ``coupling_momentum`` (N, 3) ``H~bm qd`` of eq. (3) padded to 3 components (z only for
    planar), kg m^2/s, the angular momentum the arm's motion would push into the base;
    ``joint_linear_momentum`` (N, 3) ``J_T qd``, kg m/s, the joints' share of the linear
    momentum. The metric ``momentum_drift_rel`` is the drift of ``P`` and ``L_G`` over the
    momenta the joints' rates carry each (``|A_j| |qd_j|`` summed over the joints, ``A_j``
    joint ``j``'s column of the centroidal momentum map), or the initial momentum where
    that is larger.
    """

    model: FloatingBaseModel
    t: np.ndarray
    q_pin: np.ndarray
    v_pin: np.ndarray
    tau: np.ndarray
    status: str = "completed"
    message: str = ""
    settings: dict = field(default_factory=dict)
    series: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    wall_time_s: float = 0.0
    n_rhs: int = 0
    absorption: SimulationResult | None = field(default=None, repr=False)

    def __post_init__(self):
        N = len(self.t)
        set_ = object.__setattr__
        set_(self, "t", np.asarray(self.t, dtype=float).reshape(N))
        set_(self, "q_pin", np.asarray(self.q_pin, dtype=float).reshape(N, -1))
        set_(self, "v_pin", np.asarray(self.v_pin, dtype=float).reshape(N, -1))
        set_(self, "tau", np.asarray(self.tau, dtype=float).reshape(N, self.model.n))

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_states(cls, model: FloatingBaseModel, t: np.ndarray, states: list[State],
                    tau: np.ndarray, **kw) -> SimulationResult:
        """A result from sampled :class:`State` objects (mixed convention) and torques."""
        pairs = [model.to_pinocchio(s) for s in states]
        N = len(pairs)
        Q = np.array([qp for qp, _ in pairs]).reshape(N, model.pin_model.nq)
        V = np.array([vp for _, vp in pairs]).reshape(N, model.pin_model.nv)
        return cls(model, t, Q, V, tau, **kw)

    @classmethod
    def concatenate(cls, parts: list[SimulationResult], **overrides) -> SimulationResult:
        """Join consecutive runs into one.

        A later part's first sample, equal to the previous part's last, is dropped. Series
        present in every part are joined too.
        """
        first = parts[0]

        def joined(arrays):
            return np.concatenate([arrays[0]] + [a[1:] for a in arrays[1:]])

        series = {key: joined([p.series[key] for p in parts]) for key in first.series
                  if all(key in p.series for p in parts)}
        kw = dict(status=parts[-1].status, message=parts[-1].message,
                  settings=dict(first.settings), series=series, info={},
                  wall_time_s=sum(p.wall_time_s for p in parts), n_rhs=sum(p.n_rhs for p in parts))
        kw.update(overrides)
        return cls(first.model, *(joined([getattr(p, name) for p in parts])
                                  for name in ("t", "q_pin", "v_pin", "tau")), **kw)

    def head(self, k: int) -> SimulationResult:
        """The run up to and including sample ``k`` (series and cached series sliced alike)."""
        sl = slice(0, k + 1)
        out = replace(self, t=self.t[sl], q_pin=self.q_pin[sl], v_pin=self.v_pin[sl],
                      tau=self.tau[sl], info=dict(self.info), settings=dict(self.settings),
                      series={key: np.asarray(val)[sl] for key, val in self.series.items()})
        for name in (*MIXED_SERIES, *DERIVED_SERIES, "_mixed", "_derived"):
            if name in self.__dict__:
                cached = self.__dict__[name]
                out.__dict__[name] = ({key: value[sl] for key, value in cached.items()}
                                      if isinstance(cached, dict) else cached[sl])
        return out

    def with_(self, **changes) -> SimulationResult:
        """A copy with some attributes replaced (metrics recomputed).

        The cached series carry over when the samples themselves are unchanged.
        """
        out = replace(self, **changes)
        if not {"model", "t", "q_pin", "v_pin"} & changes.keys():
            for name in (*MIXED_SERIES, *DERIVED_SERIES, "_mixed", "_derived"):
                if name in self.__dict__:
                    out.__dict__[name] = self.__dict__[name]
        return out

    # ------------------------------------------------------------------ derived series
    @cached_property
    def _mixed(self) -> dict:
        return mixed_states(self.model, self.q_pin, self.v_pin)

    @cached_property
    def _derived(self) -> dict:
        return derived_series(self.model, self.q_pin, self.v_pin)

    base_position = cached_property(lambda self: self._mixed["base_position"])
    base_quaternion = cached_property(lambda self: self._mixed["base_quaternion"])
    base_linear_velocity = cached_property(lambda self: self._mixed["base_linear_velocity"])
    base_angular_velocity = cached_property(lambda self: self._mixed["base_angular_velocity"])
    q = cached_property(lambda self: self._mixed["q"])
    qd = cached_property(lambda self: self._mixed["qd"])
    linear_momentum = cached_property(lambda self: self._derived["linear_momentum"])
    angular_momentum = cached_property(lambda self: self._derived["angular_momentum"])
    coupling_momentum = cached_property(lambda self: self._derived["coupling_momentum"])
    joint_linear_momentum = cached_property(lambda self: self._derived["joint_linear_momentum"])

    @cached_property
    def ee_position(self) -> np.ndarray:
        """End-effector point (N, 3), m, inertial frame (forward kinematics alone)."""
        if "_derived" in self.__dict__:
            return self._derived["ee_position"]
        return ee_positions(self.model, self.q_pin)

    # ------------------------------------------------------------------ views
    def __len__(self) -> int:
        return len(self.t)

    def __iter__(self):
        """Unpack as ``t, q = result`` (time and joint angles)."""
        return iter((self.t, self.q))

    def state(self, k: int) -> State:
        """The :class:`State` of sample ``k``."""
        return self.model.from_pinocchio(self.q_pin[k], self.v_pin[k])

    @property
    def final_state(self) -> State:
        """The last sampled :class:`State`."""
        return self.state(len(self.t) - 1)

    @cached_property
    def base_yaw(self) -> np.ndarray:
        """Base yaw (N,), rad, unwrapped (Z-Y-X decomposition for a spatial base)."""
        yaw = [yaw_from_matrix(quat_to_matrix(qk)) for qk in self.base_quaternion]
        return np.unwrap(np.array(yaw))

    @cached_property
    def metrics(self) -> dict:
        """Scalar metrics of the run (JSON-ready), including the strategy's ``info``."""
        # the momenta the joints' rates carry each (in a reactionless motion their sum, the
        # coupling momentum, is round-off), or the initial momentum, whichever is larger
        each = self._derived["joint_momentum_scale"]
        P_scale = max(float(np.max(each[:, 0], initial=0.0)),
                      np.linalg.norm(self.linear_momentum[0]))
        L_scale = max(float(np.max(each[:, 1], initial=0.0)), max_norm(self.coupling_momentum),
                      np.linalg.norm(self.angular_momentum[0]))
        w = self.base_angular_velocity
        out = {
            "status": self.status,
            "message": self.message,
            "model": self.model.name,
            "duration_s": float(self.t[-1] - self.t[0]) if len(self.t) else 0.0,
            "samples": int(len(self.t)),
            "base_attitude_change_rad": attitude_change(self.base_quaternion),
            "max_base_angular_velocity_rad_s": max_norm(w),
            "max_base_angular_velocity_change_rad_s": float(max_norm(w - w[0]) if len(w) else 0.0),
            "max_base_displacement_m": max_norm(self.base_position - self.base_position[0]),
            "max_abs_torque_nm": float(np.max(np.abs(self.tau))) if self.tau.size else 0.0,
            "max_torque_jump_nm": max_jump(self.tau),
            "peak_coupling_momentum_nms": max_norm(self.coupling_momentum),
            "momentum_drift_rel": momentum_drift(self.linear_momentum, self.angular_momentum,
                                                 P_scale, L_scale),
            "final_ee_position_m": self.ee_position[-1].tolist(),
            "sim_wall_time_s": float(self.wall_time_s),
            "rhs_evaluations": int(self.n_rhs),
        }
        out.update(self.info)
        return jsonable(out)

    def to_pandas(self):
        """A :class:`pandas.DataFrame` with the columns of ``trajectory.csv``."""
        import pandas as pd

        return pd.DataFrame(self.columns())

    def columns(self) -> dict[str, np.ndarray]:
        """The CSV columns, in order: names as documented for ``trajectory.csv``."""
        n = self.model.n
        cols: dict[str, np.ndarray] = {"t": self.t}

        def add(prefix: str, suffixes, arr: np.ndarray) -> None:
            cols.update({f"{prefix}{a}": arr[:, i] for i, a in enumerate(suffixes)})

        add("base_", "xyz", self.base_position)
        add("base_", ("qx", "qy", "qz", "qw"), self.base_quaternion)
        cols["base_yaw"] = self.base_yaw
        add("base_w", "xyz", self.base_angular_velocity)
        add("base_v", "xyz", self.base_linear_velocity)
        for name, arr in (("q", self.q), ("qd", self.qd), ("tau", self.tau)):
            add(name, range(1, n + 1), arr)
        add("ee_", "xyz", self.ee_position)
        add("L", "xyz", self.angular_momentum)
        add("P", "xyz", self.linear_momentum)
        for key, arr in self.series.items():
            arr = np.asarray(arr)
            if arr.ndim == 1:
                cols[key] = arr
            else:
                add(key, range(1, arr.shape[1] + 1), arr)
        return cols

    def to_csv(self, path: str | Path) -> None:
        """Write ``trajectory.csv`` (one row per sample, SI units, radians)."""
        Path(path).write_text(csv_text(self.columns()))

    def metrics_document(self) -> dict:
        """The content of ``metrics.json``: metrics, settings and versions."""
        doc = dict(self.metrics)
        doc["settings"] = jsonable(self.settings)
        doc["versions"] = provenance()
        return doc

    def to_json(self, path: str | Path) -> None:
        """Write ``metrics.json``."""
        Path(path).write_text(json.dumps(self.metrics_document(), indent=2, allow_nan=False))

    def plot(self, kind: str = "overview", **kw):
        """Plot the run with matplotlib (see :mod:`reactionless.plots`); returns the figure."""
        from reactionless.plots import plot_result

        return plot_result(self, kind, **kw)


def mixed_states(model: FloatingBaseModel, Q: np.ndarray, V: np.ndarray) -> dict:
    """Pinocchio samples ``Q`` (N, nq), ``V`` (N, nv) as the mixed-convention series.

    Vectorised :meth:`FloatingBaseModel.from_pinocchio`: ``base_position``,
    ``base_quaternion`` (normalised), ``base_linear_velocity``, ``base_angular_velocity``,
    ``q`` and ``qd``.
    """
    N, nqb, nb = len(Q), model.nq_base, model.nb
    zeros = np.zeros(N)
    if model.kind == "planar":
        half = 0.5 * Q[:, 2]
        return {"base_position": np.column_stack([Q[:, 0], Q[:, 1], zeros]),
                "base_quaternion": np.column_stack([zeros, zeros, np.sin(half), np.cos(half)]),
                "base_linear_velocity": np.column_stack([V[:, 0], V[:, 1], zeros]),
                "base_angular_velocity": np.column_stack([zeros, zeros, V[:, 2]]),
                "q": Q[:, nqb:].copy(), "qd": V[:, nb:].copy()}
    quat = normalised_quaternion(Q[:, 3:7])
    return {"base_position": Q[:, :3].copy(), "base_quaternion": quat,
            "base_linear_velocity": quat_rotate(quat, V[:, :3]),
            "base_angular_velocity": quat_rotate(quat, V[:, 3:6]),
            "q": Q[:, nqb:].copy(), "qd": V[:, nb:].copy()}


def ee_positions(model: FloatingBaseModel, Q: np.ndarray, data=None) -> np.ndarray:
    """End-effector positions (N, 3), m, at Pinocchio configurations ``Q`` (N, nq)."""
    pm, fid = model.pin_model, model.ee_frame_id
    data = data or model.create_data()
    out = np.empty((len(Q), 3))
    for k, qp in enumerate(_normalised(model, Q)):
        pin.framesForwardKinematics(pm, data, qp)
        out[k] = data.oMf[fid].translation
    return out


def derived_series(model: FloatingBaseModel, Q: np.ndarray, V: np.ndarray) -> dict:
    """End-effector and momentum series of Pinocchio samples (see :data:`SERIES`)."""
    pm, fid, nb = model.pin_model, model.ee_frame_id, model.nb
    data = model.create_data()
    N = len(Q)
    Ag = np.empty((N, 6, pm.nv))
    ee = np.empty((N, 3))
    for k, qp in enumerate(_normalised(model, Q)):
        Ag[k] = pin.computeCentroidalMap(pm, data, qp)
        ee[k] = pin.updateFramePlacement(pm, data, fid).translation
    h = np.einsum("kij,kj->ki", Ag, V)
    qd = V[:, nb:]
    rows = model.angular_rows
    coupling = np.zeros((N, 3))
    coupling[:, rows - 3] = np.einsum("kij,kj->ki", Ag[:, rows, nb:], qd)
    # what each joint's rate alone carries, linear and angular (the arm's momenta before
    # they cancel, as they do in a reactionless motion): the scale of the momentum drift
    rates = np.abs(qd)
    scale = np.stack([(np.linalg.norm(Ag[:, :3, nb:], axis=1) * rates).sum(axis=1),
                      (np.linalg.norm(Ag[:, rows, nb:], axis=1) * rates).sum(axis=1)], axis=1)
    return {"ee_position": ee, "linear_momentum": h[:, :3], "angular_momentum": h[:, 3:],
            "coupling_momentum": coupling,
            "joint_linear_momentum": np.einsum("kij,kj->ki", Ag[:, :3, nb:], qd),
            "joint_momentum_scale": scale}


def _normalised(model: FloatingBaseModel, Q: np.ndarray) -> np.ndarray:
    """Pinocchio configurations ``Q`` (N, nq) with unit base quaternions."""
    if model.kind == "planar":
        return Q
    Q = Q.copy()
    Q[:, 3:7] = normalised_quaternion(Q[:, 3:7])
    return Q


def csv_text(columns: dict[str, np.ndarray]) -> str:
    """CSV text of equal-length columns, byte for byte as pandas writes it.

    Same as ``DataFrame.to_csv(index=False, float_format="%.12g")``: floats ``%.12g`` (NaN
    empty), integers and booleans as Python prints them; without pandas (faster, and no
    pandas import).
    """
    names = list(columns)
    if any(("," in n or '"' in n or "\n" in n) for n in names):
        import pandas as pd  # quoting rules: leave them to pandas

        return pd.DataFrame(columns).to_csv(index=False, float_format="%.12g")
    cells = []
    for name in names:
        arr = np.asarray(columns[name])
        if arr.dtype.kind == "f":
            text = [format(v, ".12g") if v == v else "" for v in arr.tolist()]
        elif arr.dtype.kind in "iub":
            text = [str(v) for v in arr.tolist()]
        else:
            import pandas as pd

            return pd.DataFrame(columns).to_csv(index=False, float_format="%.12g")
        cells.append(text)
    rows = [",".join(names)]
    rows += [",".join(row) for row in zip(*cells, strict=True)]
    return "\n".join(rows) + "\n"
