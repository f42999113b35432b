"""The result of a run: sampled time series, how it ended, what produced it, its metrics."""

from __future__ import annotations

import json
import platform
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin

from reactionless.dynamics.kinematics import task_rows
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
SERIES = {
    "base_position": 3,
    "base_quaternion": 4,
    "base_linear_velocity": 3,
    "base_angular_velocity": 3,
    "q": "n",
    "qd": "n",
    "tau": "n",
    "ee_position": 3,
    "linear_momentum": 3,
    "angular_momentum": 3,
    "coupling_momentum": 3,
    "joint_linear_momentum": 3,
}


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


@dataclass
class SimulationResult:
    """Sampled time series of a run (all in SI units, inertial frame, mixed base velocity).

    Attributes
    ----------
    model : FloatingBaseModel
    t : ndarray (N,)
        Sample times, s.
    base_position, base_linear_velocity, base_angular_velocity : ndarray (N, 3)
        ``W_p_B`` m, ``W_v_B`` m/s, ``W_omega_B`` rad/s.
    base_quaternion : ndarray (N, 4)
        ``W_quat_B``, scalar last.
    q, qd, tau : ndarray (N, n)
        Joint angles rad, rates rad/s, torques N m.
    ee_position : ndarray (N, 3)
        End-effector point, m.
    linear_momentum, angular_momentum : ndarray (N, 3)
        ``P`` kg m/s and ``L_G`` (about the system CoM) kg m^2/s.
    coupling_momentum : ndarray (N, 3)
        ``H~bm qd`` of eq. (3) padded to 3 components (z only for planar), kg m^2/s: the
        angular momentum the arm's motion would push into the base.
    joint_linear_momentum : ndarray (N, 3)
        The joints' share of the linear momentum, ``J_T qd``, kg m/s (a scale for drift).
    status : str
        How the run ended (``completed``, ``captured``, ``singular``, ``stalled``, ``failed``,
        ...).
    message : str
        A sentence on how it ended.
    settings : dict
        What produced it: model, strategy, parameters, integrator, tolerances.
    series : dict of str -> ndarray (N, ...)
        Strategy-specific series (singularity index, active primitive, reference angles).
    info : dict
        Strategy-specific scalars (capture time, switches, ...), merged into the metrics.
    wall_time_s : float
        Wall-clock time of the simulation, s.
    n_rhs : int
        Right-hand-side evaluations.
    """

    model: FloatingBaseModel
    t: np.ndarray
    base_position: np.ndarray
    base_quaternion: np.ndarray
    base_linear_velocity: np.ndarray
    base_angular_velocity: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    ee_position: np.ndarray
    linear_momentum: np.ndarray
    angular_momentum: np.ndarray
    coupling_momentum: np.ndarray
    joint_linear_momentum: np.ndarray
    status: str = "completed"
    message: str = ""
    settings: dict = field(default_factory=dict)
    series: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    wall_time_s: float = 0.0
    n_rhs: int = 0

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_samples(
        cls, model: FloatingBaseModel, t: np.ndarray, states: list[State], tau: np.ndarray, **kw
    ) -> SimulationResult:
        """Record derived quantities (end-effector, momentum) for each sampled state."""
        data = model.create_data()
        pm = model.pin_model
        N, nb = len(states), model.nb
        arrays = {name: np.zeros((N, 3 if size == 3 else size)) for name, size in SERIES.items()
                  if size != "n"}
        arrays["base_quaternion"] = np.zeros((N, 4))
        rows = model.angular_rows
        for k, s in enumerate(states):
            qp, vp = model.to_pinocchio(s)
            pin.forwardKinematics(pm, data, qp, vp)
            pin.updateFramePlacements(pm, data)
            Ag = pin.computeCentroidalMap(pm, data, qp) @ model.velocity_map(qp).T
            h = Ag @ np.concatenate([_base_twist(model, s), s.qd])
            arrays["base_position"][k] = s.base_position
            arrays["base_quaternion"][k] = s.base_quaternion
            arrays["base_linear_velocity"][k] = s.base_linear_velocity
            arrays["base_angular_velocity"][k] = s.base_angular_velocity
            arrays["ee_position"][k] = data.oMf[model.ee_frame_id].translation
            arrays["linear_momentum"][k] = h[:3]
            arrays["angular_momentum"][k] = h[3:]
            coupling = np.zeros(3)
            coupling[rows - 3] = Ag[rows, nb:] @ s.qd
            arrays["coupling_momentum"][k] = coupling
            arrays["joint_linear_momentum"][k] = Ag[:3, nb:] @ s.qd
        return cls(
            model=model,
            t=np.asarray(t, dtype=float),
            q=np.array([s.q for s in states]).reshape(N, model.n),
            qd=np.array([s.qd for s in states]).reshape(N, model.n),
            tau=np.asarray(tau, dtype=float).reshape(N, model.n),
            **arrays,
            **kw,
        )

    @classmethod
    def from_pinocchio(
        cls, model: FloatingBaseModel, t: np.ndarray, Q: np.ndarray, V: np.ndarray,
        tau: np.ndarray, **kw
    ) -> SimulationResult:
        """:meth:`from_samples` for states given in Pinocchio coordinates, vectorised.

        ``Q`` (N, nq) and ``V`` (N, nv) are Pinocchio configurations and velocities (a
        spatial quaternion is normalised here). One Pinocchio pass per sample (centroidal
        map and the end-effector frame); conversions and products on whole arrays. Equal to
        :meth:`from_samples` of the same states to round-off.
        """
        Q = np.asarray(Q, dtype=float).reshape(len(t), -1)
        V = np.asarray(V, dtype=float).reshape(len(t), -1)
        arrays = mixed_states(model, Q, V)
        arrays.update(derived_series(model, Q, V))
        N = len(t)
        return cls(
            model=model,
            t=np.asarray(t, dtype=float),
            tau=np.asarray(tau, dtype=float).reshape(N, model.n),
            **arrays,
            **kw,
        )

    @classmethod
    def concatenate(cls, parts: list[SimulationResult], **overrides) -> SimulationResult:
        """Join consecutive runs into one.

        A later part's first sample, equal to the previous part's last, is dropped. Series
        present in every part are joined too.
        """
        first = parts[0]
        out = {}
        for name in ("t", *SERIES):
            chunks = [getattr(first, name)] + [getattr(p, name)[1:] for p in parts[1:]]
            out[name] = np.concatenate(chunks)
        series = {}
        for key in first.series:
            if all(key in p.series for p in parts):
                chunks = [first.series[key]] + [p.series[key][1:] for p in parts[1:]]
                series[key] = np.concatenate(chunks)
        kw = dict(
            model=first.model,
            status=parts[-1].status,
            message=parts[-1].message,
            settings=dict(first.settings),
            series=series,
            info={},
            wall_time_s=sum(p.wall_time_s for p in parts),
            n_rhs=sum(p.n_rhs for p in parts),
        )
        kw.update(overrides)
        return cls(**out, **kw)

    def head(self, k: int) -> SimulationResult:
        """The run up to and including sample ``k`` (series sliced alike)."""
        sl = slice(0, k + 1)
        arrays = {name: getattr(self, name)[sl] for name in ("t", *SERIES)}
        series = {key: np.asarray(val)[sl] for key, val in self.series.items()}
        return replace(self, **arrays, series=series, info=dict(self.info),
                       settings=dict(self.settings))

    def with_(self, **changes) -> SimulationResult:
        """A copy with some attributes replaced (metrics recomputed)."""
        return replace(self, **changes)

    # ------------------------------------------------------------------ views
    def __len__(self) -> int:
        return len(self.t)

    def __iter__(self):
        """Unpack as ``t, q = result`` (time and joint angles)."""
        return iter((self.t, self.q))

    def state(self, k: int) -> State:
        """The :class:`State` of sample ``k``."""
        return State(
            self.base_position[k].copy(),
            self.base_quaternion[k].copy(),
            self.q[k].copy(),
            self.base_linear_velocity[k].copy(),
            self.base_angular_velocity[k].copy(),
            self.qd[k].copy(),
        )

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
        P_scale = max(max_norm(self.joint_linear_momentum), np.linalg.norm(self.linear_momentum[0]))
        L_scale = max(max_norm(self.coupling_momentum), np.linalg.norm(self.angular_momentum[0]))
        w = self.base_angular_velocity
        out = {
            "status": self.status,
            "message": self.message,
            "model": self.model.name,
            "duration_s": float(self.t[-1] - self.t[0]) if len(self.t) else 0.0,
            "samples": int(len(self.t)),
            "base_attitude_change_rad": attitude_change(self.base_quaternion),
            "max_base_angular_velocity_rad_s": max_norm(w),
            "max_base_angular_velocity_change_rad_s": float(
                max_norm(w - w[0]) if len(w) else 0.0
            ),
            "max_base_displacement_m": max_norm(self.base_position - self.base_position[0]),
            "max_abs_torque_nm": float(np.max(np.abs(self.tau))) if self.tau.size else 0.0,
            "max_torque_jump_nm": max_jump(self.tau),
            "peak_coupling_momentum_nms": max_norm(self.coupling_momentum),
            "momentum_drift_rel": momentum_drift(
                self.linear_momentum, self.angular_momentum, P_scale, L_scale
            ),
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
        for i, ax in enumerate("xyz"):
            cols[f"base_{ax}"] = self.base_position[:, i]
        for i, ax in enumerate(("qx", "qy", "qz", "qw")):
            cols[f"base_{ax}"] = self.base_quaternion[:, i]
        cols["base_yaw"] = self.base_yaw
        for i, ax in enumerate("xyz"):
            cols[f"base_w{ax}"] = self.base_angular_velocity[:, i]
        for i, ax in enumerate("xyz"):
            cols[f"base_v{ax}"] = self.base_linear_velocity[:, i]
        for name, arr in (("q", self.q), ("qd", self.qd), ("tau", self.tau)):
            for j in range(n):
                cols[f"{name}{j + 1}"] = arr[:, j]
        for i, ax in enumerate("xyz"):
            cols[f"ee_{ax}"] = self.ee_position[:, i]
        for i, ax in enumerate("xyz"):
            cols[f"L{ax}"] = self.angular_momentum[:, i]
        for i, ax in enumerate("xyz"):
            cols[f"P{ax}"] = self.linear_momentum[:, i]
        for key, arr in self.series.items():
            arr = np.asarray(arr)
            if arr.ndim == 1:
                cols[key] = arr
            else:
                for j in range(arr.shape[1]):
                    cols[f"{key}{j + 1}"] = arr[:, j]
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


def _base_twist(model: FloatingBaseModel, s: State) -> np.ndarray:
    twist = np.concatenate([s.base_linear_velocity, s.base_angular_velocity])
    return twist[task_rows(model)]


class LazyResult:
    """A run whose derived series are recorded only when something asks for them.

    Holds the raw samples (Pinocchio ``Q`` (N, nq), ``V`` (N, nv), torques (N, n)) and
    builds the :class:`SimulationResult` of :meth:`SimulationResult.from_pinocchio` on
    first access to anything but ``t``, ``status``, ``message``, ``model``,
    ``ee_position`` (forward kinematics only), :meth:`state` and :meth:`head`. A planner
    that evaluates many candidate motions and keeps one records only that one.
    """

    def __init__(self, model: FloatingBaseModel, t: np.ndarray, Q: np.ndarray, V: np.ndarray,
                 tau: np.ndarray, **kw):
        self.model = model
        self.t = np.asarray(t, dtype=float)
        self.Q, self.V, self.tau_samples = Q, V, tau
        self.status = kw.pop("status", "completed")
        self.message = kw.pop("message", "")
        self._kw = kw
        self._full: SimulationResult | None = None
        self._ee: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.t)

    @property
    def ee_position(self) -> np.ndarray:
        """End-effector positions (N, 3), m."""
        if self._full is not None:
            return self._full.ee_position
        if self._ee is None:
            self._ee = ee_positions(self.model, self.Q)
        return self._ee

    def state(self, k: int) -> State:
        """The :class:`State` of sample ``k``."""
        return self.model.from_pinocchio(self.Q[k], self.V[k])

    @property
    def final_state(self) -> State:
        """The last sampled :class:`State`."""
        return self.state(len(self.t) - 1)

    def head(self, k: int) -> SimulationResult:
        """The recorded run up to and including sample ``k``."""
        if self._full is not None:
            return self._full.head(k)
        sl = slice(0, k + 1)
        return SimulationResult.from_pinocchio(
            self.model, self.t[sl], self.Q[sl], self.V[sl], self.tau_samples[sl],
            status=self.status, message=self.message,
            **{key: (dict(v) if isinstance(v, dict) else v) for key, v in self._kw.items()},
        )

    def full(self) -> SimulationResult:
        """The whole recorded :class:`SimulationResult` (built once)."""
        if self._full is None:
            self._full = SimulationResult.from_pinocchio(
                self.model, self.t, self.Q, self.V, self.tau_samples, status=self.status,
                message=self.message, **self._kw)
        return self._full

    def __getattr__(self, name):
        if name.startswith("__") or name in ("_full", "_kw", "_ee", "Q", "V", "tau_samples"):
            raise AttributeError(name)
        return getattr(self.full(), name)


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
        return {
            "base_position": np.column_stack([Q[:, 0], Q[:, 1], zeros]),
            "base_quaternion": np.column_stack([zeros, zeros, np.sin(half), np.cos(half)]),
            "base_linear_velocity": np.column_stack([V[:, 0], V[:, 1], zeros]),
            "base_angular_velocity": np.column_stack([zeros, zeros, V[:, 2]]),
            "q": Q[:, nqb:].copy(),
            "qd": V[:, nb:].copy(),
        }
    quat = normalised_quaternion(Q[:, 3:7])
    return {
        "base_position": Q[:, :3].copy(),
        "base_quaternion": quat,
        "base_linear_velocity": quat_rotate(quat, V[:, :3]),
        "base_angular_velocity": quat_rotate(quat, V[:, 3:6]),
        "q": Q[:, nqb:].copy(),
        "qd": V[:, nb:].copy(),
    }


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
    return {
        "ee_position": ee,
        "linear_momentum": h[:, :3],
        "angular_momentum": h[:, 3:],
        "coupling_momentum": coupling,
        "joint_linear_momentum": np.einsum("kij,kj->ki", Ag[:, :3, nb:], qd),
    }


def _normalised(model: FloatingBaseModel, Q: np.ndarray) -> np.ndarray:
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
