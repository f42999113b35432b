"""Views of one :class:`~reactionless.simulation.SimulationResult` (``result.plot(kind)``).

Every panel is drawn by a ``draw_*(ax, result, ...)`` function on an existing
:class:`~matplotlib.axes.Axes`; :func:`plot_result` lays the panels of a kind out in a
figure. All quantities are in SI units and radians, in the inertial frame.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle

from reactionless.model import FloatingBaseModel, State
from reactionless.planning.absorption import locked_angular_velocity
from reactionless.plots._common import (
    SINGULAR_TIME_KEYS,
    TARGET_STYLE,
    THRESHOLD_KEYS,
    PlotError,
    as_axes_list,
    as_float,
    find_setting,
    finish_time_axes,
    is_planar,
    legend_columns,
    mark_stages,
    new_figure,
    resolve_target,
    resolve_tolerance,
    root_figure,
    series,
    series_1d,
    stage_switch_times,
)
from reactionless.simulation import SimulationResult
from reactionless.simulation.result import (
    PLAN_SINGULARITY_INDEX,
    PRIMITIVE,
    Q_REF,
    SINGULARITY_INDEX,
    TARGET_PATH,
)

EE_COLOR, BASE_COLOR, ARM_COLOR, ALERT_COLOR = "C0", "C1", "0.55", "C3"


# ---------------------------------------------------------------------- path
def arm_polyline(result: SimulationResult, k: int) -> np.ndarray:
    """Return points (M, 3) m, inertial frame, that draw the arm of sample ``k``.

    Segments run from each joint to its parent (the base-frame origin first, the
    end-effector last), separated by NaN rows.
    """
    return arm_points(result.model, result.state(k))


def arm_points(model: FloatingBaseModel, state: State, *, data=None) -> np.ndarray:
    """Return points (M, 3) m, inertial frame, that draw the arm at ``state``.

    As :func:`arm_polyline`; ``data`` (a Pinocchio data object of ``model``) can be reused
    across calls.
    """
    pm, data = model.pin_model, data or model.create_data()
    qp, _ = model.to_pinocchio(state)
    pin.framesForwardKinematics(pm, data, qp)
    nan = np.full(3, np.nan)
    points: list[np.ndarray] = []
    for j in range(2, pm.njoints):
        points += [data.oMi[pm.parents[j]].translation, data.oMi[j].translation, nan]
    ee = pm.frames[model.ee_frame_id]
    points += [data.oMi[ee.parentJoint].translation, data.oMf[model.ee_frame_id].translation]
    return np.array(points)


def draw_path(
    ax: Axes,
    result: SimulationResult,
    *,
    target=None,
    tolerance: float | None = None,
    show_arm: bool = True,
    legend: bool = True,
) -> None:
    """Draw the end-effector and base-CoM paths in the inertial x-y plane.

    A spatial model's paths are projected. Start, end, target and capture-tolerance circle
    are marked, on equal axes.

    Parameters
    ----------
    ax : Axes
        The panel to draw on.
    result : SimulationResult
        The run.
    target : array_like (2,) or (3,), optional
        Target point, m (default: the one the result records).
    tolerance : float, optional
        Capture tolerance, m (default: the result's ``capture_tolerance_m``).
    show_arm : bool
        Draw the arm at the first and last sample.
    legend : bool
        Add a legend.
    """
    ee, base = result.ee_position, result.base_position
    if show_arm and len(result.t):
        for k, label, alpha in ((0, "arm at start", 0.45), (len(result.t) - 1, "arm at end", 0.9)):
            pts = arm_polyline(result, k)
            ax.plot(pts[:, 0], pts[:, 1], "-o", color=ARM_COLOR, alpha=alpha, lw=2.5, ms=3,
                    label=label, zorder=1)
    ax.plot(ee[:, 0], ee[:, 1], color=EE_COLOR, lw=1.8, label="end-effector", zorder=3)
    ax.plot(base[:, 0], base[:, 1], color=BASE_COLOR, lw=1.8, label="base CoM", zorder=3)
    ax.plot(ee[0, 0], ee[0, 1], "o", color=EE_COLOR, mfc="white", ms=7, label="start", zorder=4)
    ax.plot(ee[-1, 0], ee[-1, 1], "s", color=EE_COLOR, ms=6, label="end", zorder=4)
    for ts in stage_switch_times(result):
        x, y = (np.interp(ts, result.t, ee[:, i]) for i in (0, 1))
        ax.plot(x, y, "D", color="0.2", ms=6, label="stage switch", zorder=4)
    if result.status in ("singular", "rate_limit", "joint_limit"):
        ax.plot(ee[-1, 0], ee[-1, 1], "x", color=ALERT_COLOR, ms=10, mew=2,
                label=f"{result.status} (stopped)", zorder=5)
    goal = resolve_target(result, target)
    moving = result.series.get(TARGET_PATH) if target is None else None
    if moving is not None and len(moving):  # a moving target: its path, marked at the end
        moving = np.asarray(moving)
        ax.plot(moving[:, 0], moving[:, 1], "--", color="k", lw=1.0, label="target's path",
                zorder=4)
        goal = moving[-1]
    if goal is not None:
        ax.plot(goal[0], goal[1], label="target", zorder=5, **TARGET_STYLE)
        tol = resolve_tolerance(result, tolerance)
        if tol is not None:
            ax.add_patch(Circle(goal[:2], tol, fill=False, color="k", ls=":", lw=1.0,
                                label=f"capture tolerance {tol:g} m"))
    ax.set_xlabel("$x$ (m)")
    ax.set_ylabel("$y$ (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    if legend:
        ax.legend(fontsize="small", loc="best", framealpha=0.85)


def draw_path_3d(ax, result: SimulationResult, *, target=None, show_arm: bool = True) -> None:
    """Draw the end-effector and base-CoM paths in 3-D (``ax`` with ``projection="3d"``), m.

    The legend is left to the x-y panel drawn next to it.
    """
    ee, base = result.ee_position, result.base_position
    if show_arm:
        for k, alpha in ((0, 0.45), (len(result.t) - 1, 0.9)):
            pts = arm_polyline(result, k)
            ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "-o", color=ARM_COLOR, alpha=alpha, lw=2.5,
                    ms=3, label="_arm")
    ax.plot(ee[:, 0], ee[:, 1], ee[:, 2], color=EE_COLOR, lw=1.8, label="end-effector")
    ax.plot(base[:, 0], base[:, 1], base[:, 2], color=BASE_COLOR, lw=1.8, label="base CoM")
    ax.plot(*ee[0], "o", color=EE_COLOR, mfc="white", label="start")
    ax.plot(*ee[-1], "s", color=EE_COLOR, label="end")
    goal = resolve_target(result, target)
    moving = result.series.get(TARGET_PATH) if target is None else None
    if moving is not None and len(moving):
        moving = np.asarray(moving)
        ax.plot(moving[:, 0], moving[:, 1], moving[:, 2], "--", color="k", lw=1.0,
                label="_target's path")
        goal = moving[-1]
    if goal is not None:
        ax.plot(*goal, label="target", **TARGET_STYLE)
    ax.set_xlabel("$x$ (m)")
    ax.set_ylabel("$y$ (m)")
    ax.set_zlabel("$z$ (m)")
    ax.set_aspect("equal", adjustable="datalim")


# ---------------------------------------------------------------------- time series
def _joint_lines(ax: Axes, result: SimulationResult, values: np.ndarray, symbol: str) -> None:
    for j in range(values.shape[1]):
        ax.plot(result.t, values[:, j], color=f"C{j % 10}", label=f"${symbol}_{{{j + 1}}}$")


def draw_joint_angles(ax: Axes, result: SimulationResult) -> None:
    """Draw the joint angles ``q`` (rad) against time, the reference ``q_ref`` dashed."""
    _joint_lines(ax, result, result.q, "q")
    q_ref = series(result, Q_REF, columns=result.q.shape[1])
    if q_ref is not None:
        for j in range(q_ref.shape[1]):
            ax.plot(result.t, q_ref[:, j], color=f"C{j % 10}", ls="--", lw=1.0, alpha=0.8,
                    label=f"_q_ref{j + 1}")
    mark_stages(ax, result)
    finish_time_axes(ax, "joint angle $q$ (rad)", legend=False)
    handles, labels = ax.get_legend_handles_labels()
    if q_ref is not None:
        handles.append(Line2D([], [], color="k", ls="--", lw=1.0))
        labels.append("reference")
    ax.legend(handles, labels, fontsize="small", loc="best", framealpha=0.85,
              ncols=legend_columns(len(labels)))


def draw_joint_rates(ax: Axes, result: SimulationResult) -> None:
    """Draw the joint rates ``qd`` (rad/s) against time."""
    _joint_lines(ax, result, result.qd, r"\dot{q}")
    mark_stages(ax, result)
    finish_time_axes(ax, r"joint rate $\dot{q}$ (rad/s)", ncols=legend_columns(result.model.n))


def draw_torques(ax: Axes, result: SimulationResult) -> None:
    """Draw the joint torques ``tau`` (N m) against time."""
    _joint_lines(ax, result, result.tau, r"\tau")
    mark_stages(ax, result)
    finish_time_axes(ax, r"joint torque $\tau$ (N m)", ncols=legend_columns(result.model.n))


def draw_base_angular_velocity(ax: Axes, result: SimulationResult) -> None:
    """Draw the base angular velocity ``W_omega_B`` (rad/s, inertial frame) against time.

    omega_z for a planar model; the three components and the norm for a spatial one.
    """
    w = result.base_angular_velocity
    if is_planar(result):
        ax.plot(result.t, w[:, 2], color="C0", label=r"$\omega_z$")
    else:
        for i, axis in enumerate("xyz"):
            ax.plot(result.t, w[:, i], color=f"C{i}", label=rf"$\omega_{axis}$")
        ax.plot(result.t, np.linalg.norm(w, axis=1), color="k", lw=1.2,
                label=r"$\|\omega\|$")
    ax.axhline(0.0, color="0.6", lw=0.6)
    mark_stages(ax, result)
    finish_time_axes(ax, r"base angular velocity $\omega$ (rad/s)")


def singular_time(result: SimulationResult) -> float | None:
    """Return when the run became singular, s, or None.

    The recorded time if there is one, else the end of a run that stopped singular.
    """
    value = as_float(find_setting(result, SINGULAR_TIME_KEYS))
    if value is None and result.status == "singular" and len(result.t):
        value = float(result.t[-1])
    return value


def draw_singularity_index(
    ax: Axes, result: SimulationResult, *, threshold: float | None = None
) -> None:
    """Draw the singularity index ``S`` of eq. (18), ``series["singularity_index"]``.

    ``S`` of the tracked states, and of the plan (``series["plan_singularity_index"]``,
    dashed) where the run has it. The threshold (``threshold``, or the one the result
    records when its watched measure is ``S``), the singular time and a plan's other stop
    (``rate_limit``, ``joint_limit``) are marked.

    For the planar robot with omega dependent, ``S = |H~bh^d|`` has units of kg m^2.

    Raises
    ------
    PlotError
        If the result has no ``singularity_index`` series of its length.
    """
    s = series_1d(result, SINGULARITY_INDEX).astype(float)
    plan = result.series.get(PLAN_SINGULARITY_INDEX)
    has_plan = plan is not None and len(plan) == len(result.t)
    ax.plot(result.t, s, color="C0", lw=1.6, label="$S$ (tracked)" if has_plan else "$S$")
    if has_plan:
        ax.plot(result.t, np.asarray(plan, dtype=float), color="C1", lw=1.3, ls="--",
                label="$S$ (plan)")
    thr = as_float(threshold)
    if threshold is None and result.info.get("singularity_measure", "S") == "S":
        thr = as_float(find_setting(result, THRESHOLD_KEYS))
    stop = as_float(result.info.get("plan_stop_time_s"))
    if stop is not None and result.status in ("rate_limit", "joint_limit"):
        ax.axvline(stop, color="0.3", ls="--", lw=1.0, label=f"{result.status} at {stop:.2f} s")
    if thr is not None:
        ax.axhline(thr, color=ALERT_COLOR, ls=":", lw=1.2, label=f"threshold {thr:g}")
    ts = singular_time(result)
    if ts is not None:
        ax.axvline(ts, color=ALERT_COLOR, ls="--", lw=1.0, label=f"singular at {ts:.2f} s")
        finite = np.isfinite(s)
        if finite.any():
            ax.plot(ts, np.interp(ts, result.t[finite], s[finite]), "x", color=ALERT_COLOR,
                    ms=9, mew=2, label="_singular", clip_on=False, zorder=5)
    mark_stages(ax, result)
    finite = s[np.isfinite(s)]
    if finite.size and finite.min() >= 0:
        # S spans decades (it passes through infinity where J_g is singular): a symmetric
        # log axis, linear below the threshold (or the smallest value), keeps S -> 0 visible.
        positive = finite[finite > 0]
        lin = thr if thr else (float(positive.min()) if positive.size else 1.0)
        if finite.max() > 20 * max(lin, 1e-12):
            ax.set_yscale("symlog", linthresh=lin)
        ax.set_ylim(bottom=0.0)
    finish_time_axes(ax, "singularity index $S$, eq. (18)")


def primitive_levels(codes: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Map primitive codes (N,) to plot levels (N,) (NaN where none ran) and labels.

    Integer codes ``sign * number`` (:attr:`Primitive.code`) are labelled ``P+i`` / ``P-i``
    (sorted P+1, P-1, P+2, ...); strings are used as they are. Code 0, NaN, None, ``""``
    and ``"none"`` mean that no primitive ran.
    """
    codes = np.asarray(codes)
    if codes.dtype.kind in "iubf":
        values = codes.astype(float)
        valid = np.isfinite(values) & (values != 0)
        keys = [int(round(c)) if ok else None for c, ok in zip(values, valid, strict=True)]
    else:
        keys = [None if c is None or str(c).strip().lower() in ("", "none", "nan") else str(c)
                for c in codes.tolist()]
        valid = np.array([k is not None for k in keys], dtype=bool)
    present = {k for k, ok in zip(keys, valid, strict=True) if ok}
    if present and all(isinstance(k, int) for k in present):
        ordered = sorted(present, key=lambda k: (abs(k), -k))
        labels = [f"P{k:+d}" for k in ordered]
    else:
        ordered = sorted(present, key=str)
        labels = [str(k) for k in ordered]
    index = {k: i for i, k in enumerate(ordered)}
    levels = np.array([index[k] if ok else np.nan for k, ok in zip(keys, valid, strict=True)],
                      dtype=float)
    return levels, labels


def draw_primitives(ax: Axes, result: SimulationResult) -> None:
    """Draw which HDC primitive ran when, from ``series["primitive"]``, as a step plot.

    Raises
    ------
    PlotError
        If the result has no ``primitive`` series of its length.
    """
    codes = series_1d(result, PRIMITIVE)
    levels, labels = primitive_levels(codes)
    finite = levels[np.isfinite(levels)]
    switches = int(np.count_nonzero(np.diff(finite))) if len(finite) > 1 else 0
    ax.plot(result.t, levels, drawstyle="steps-post", color="C0", lw=1.6,
            label=f"active primitive ({switches} switches)")
    ax.set_yticks(range(len(labels)), labels)
    ax.set_ylim(-0.5, max(len(labels) - 0.5, 0.5))
    mark_stages(ax, result)
    finish_time_axes(ax, "primitive")


# ---------------------------------------------------------------------- kinds
@dataclass(frozen=True)
class _Kind:
    """A kind of figure: its layout and how it fills the axes."""

    figsize: Callable[[SimulationResult, dict], tuple[float, float]]
    layout: Callable[[Figure, SimulationResult, dict], list[Axes]]
    draw: Callable[[list[Axes], SimulationResult, dict], None]
    n_axes: Callable[[SimulationResult, dict], int]


def _single(fig: Figure, result, opts) -> list[Axes]:
    return [fig.subplots()]


def _path_3d(result, opts) -> bool:
    return bool(opts.get("three_d")) and not is_planar(result)


def _path_layout(fig: Figure, result, opts) -> list[Axes]:
    if _path_3d(result, opts):
        return [fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2, projection="3d")]
    return [fig.subplots()]


def _draw_path_opts(ax, result, opts) -> None:
    draw_path(ax, result, target=opts.get("target"), tolerance=opts.get("tolerance"),
              show_arm=opts.get("show_arm", True))


def _path_draw(axes, result, opts) -> None:
    _draw_path_opts(axes[0], result, opts)
    if len(axes) > 1:
        draw_path_3d(axes[1], result, target=opts.get("target"),
                     show_arm=opts.get("show_arm", True))


def _joints_layout(fig: Figure, result, opts) -> list[Axes]:
    return list(fig.subplots(2, 1, sharex=True))


def _joints_draw(axes, result, opts) -> None:
    draw_joint_angles(axes[0], result)
    draw_joint_rates(axes[1], result)
    axes[0].set_xlabel("")  # the panels share the time axis
    axes[0].set_title("joint angles", fontsize="medium")
    axes[1].set_title("joint rates", fontsize="medium")


def held(result: SimulationResult) -> SimulationResult:
    """The run's hold of its captured target (:attr:`SimulationResult.absorption`).

    Raises
    ------
    PlotError
        If the run has none.
    """
    if result.absorption is None:
        raise PlotError("the run holds no target (capture's absorb_duration)")
    return result.absorption


def draw_hold(axes: list[Axes], result: SimulationResult) -> None:
    """Draw the hold after the grasp: base angular velocity, joint rates, torques.

    The base's panel marks the locked stack's spin ``I_G^-1 L_G`` at the hold's end
    (:func:`~reactionless.planning.absorption.locked_angular_velocity`; omega_z for a
    planar model, the norm for a spatial one), what the base's tends to.
    """
    run = held(result)
    draw_base_angular_velocity(axes[0], run)
    spin = locked_angular_velocity(run.model, run.final_state)
    axes[0].axhline(spin[2] if is_planar(run) else float(np.linalg.norm(spin)), color="k",
                    ls="--", lw=1.0, label="locked stack")
    axes[0].legend(fontsize="small", loc="best", framealpha=0.85)
    draw_joint_rates(axes[1], run)
    draw_torques(axes[2], run)
    for ax in axes[:2]:
        ax.set_xlabel("")  # the panels share the time axis


def _overview_panels(result) -> list[Callable[[Axes, SimulationResult, dict], None]]:
    panels = [_draw_path_opts] + [lambda ax, r, o, d=d: d(ax, r) for d in (
        draw_joint_angles, draw_joint_rates, draw_torques, draw_base_angular_velocity)]
    s = series(result, SINGULARITY_INDEX)
    if s is not None and s.ndim == 1:
        panels.append(lambda ax, r, o: draw_singularity_index(ax, r, threshold=o.get("threshold")))
    p = series(result, PRIMITIVE)
    if p is not None and p.ndim == 1:
        panels.append(lambda ax, r, o: draw_primitives(ax, r))
    return panels


def _overview_layout(fig: Figure, result, opts) -> list[Axes]:
    n = len(_overview_panels(result))
    nrows = -(-n // 3)
    return [fig.add_subplot(nrows, 3, k + 1) for k in range(n)]


def _overview_draw(axes, result, opts) -> None:
    for ax, panel in zip(axes, _overview_panels(result), strict=True):
        panel(ax, result, opts)


def _one(draw) -> Callable[[list[Axes], SimulationResult, dict], None]:
    return lambda axes, result, opts: draw(axes[0], result)


def _fixed(width: float, height: float):
    return lambda result, opts: (width, height)


def _overview_size(result, opts) -> tuple[float, float]:
    return 15.0, 4.2 * -(-len(_overview_panels(result)) // 3)


KINDS: dict[str, _Kind] = {
    "path": _Kind(
        lambda r, o: (13.0, 6.0) if _path_3d(r, o) else (7.0, 6.0),
        _path_layout, _path_draw, lambda r, o: 2 if _path_3d(r, o) else 1,
    ),
    "joints": _Kind(_fixed(8.0, 6.5), _joints_layout, _joints_draw, lambda r, o: 2),
    "torques": _Kind(_fixed(8.0, 4.0), _single, _one(draw_torques), lambda r, o: 1),
    "base_angular_velocity": _Kind(_fixed(8.0, 4.0), _single, _one(draw_base_angular_velocity),
                                   lambda r, o: 1),
    "singularity_index": _Kind(
        _fixed(8.0, 4.0), _single,
        lambda axes, r, o: draw_singularity_index(axes[0], r, threshold=o.get("threshold")),
        lambda r, o: 1,
    ),
    "primitives": _Kind(_fixed(8.0, 3.5), _single, _one(draw_primitives), lambda r, o: 1),
    "hold": _Kind(lambda r, o: held(r) and (8.0, 9.0),
                  lambda fig, r, o: list(fig.subplots(3, 1, sharex=True)),
                  lambda axes, r, o: draw_hold(axes, r), lambda r, o: 3),
    "overview": _Kind(_overview_size, _overview_layout, _overview_draw,
                      lambda r, o: len(_overview_panels(r))),
}

_ALIASES = {"singularity": "singularity_index", "primitive": "primitives",
            "omega": "base_angular_velocity", "torque": "torques"}


def plot_result(
    result: SimulationResult,
    kind: str = "overview",
    *,
    ax=None,
    fig: Figure | None = None,
    target=None,
    title: str | None = None,
    tolerance: float | None = None,
    threshold: float | None = None,
    three_d: bool = False,
    show_arm: bool = True,
) -> Figure:
    """Plot one run.

    Parameters
    ----------
    result : SimulationResult
        The run.
    kind : str
        ``"path"`` (end-effector and base-CoM paths, x-y plane), ``"joints"`` (angles and
        rates, two panels), ``"torques"``, ``"base_angular_velocity"``,
        ``"singularity_index"`` (needs ``series["singularity_index"]``), ``"primitives"``
        (needs ``series["primitive"]``), ``"hold"`` (a capture's hold of its target, three
        panels; needs :attr:`~reactionless.simulation.SimulationResult.absorption`) or
        ``"overview"`` (a grid of the others that apply). Hyphens may replace underscores.
    ax : Axes or sequence of Axes, optional
        Draw into these (as many as the kind has panels; for ``path`` with ``three_d`` the
        second must be 3-D). Otherwise a new figure is made (or ``fig`` is filled).
    fig : Figure, optional
        An empty figure to fill (for instance ``plt.figure()`` for an interactive window).
    target : array_like (2,) or (3,), optional
        Target point, m, inertial frame (default: the one the result records).
    title : str, optional
        Figure title (the axes title when there is a single panel).
    tolerance : float, optional
        Capture tolerance, m, drawn as a circle around the target.
    threshold : float, optional
        Singularity-index threshold (default: the one the result records).
    three_d : bool
        For a spatial model's ``path``, add a 3-D view.
    show_arm : bool
        For ``path``, draw the arm at the first and last sample.

    Returns
    -------
    matplotlib.figure.Figure
        The top-level figure (not attached to pyplot unless ``fig``/``ax`` were).

    Raises
    ------
    PlotError
        Unknown kind, a series the kind needs is missing, or the wrong number of axes.
    """
    name = kind.replace("-", "_").strip().lower()
    name = _ALIASES.get(name, name)
    if name not in KINDS:
        raise PlotError(f"unknown plot kind '{kind}'; known: {', '.join(KINDS)}")
    if len(result.t) == 0:
        raise PlotError("the result has no samples")
    spec = KINDS[name]
    opts = dict(target=target, tolerance=tolerance, threshold=threshold, three_d=three_d,
                show_arm=show_arm)
    needed = spec.n_axes(result, opts)
    if ax is not None:
        axes = as_axes_list(ax)
        if len(axes) != needed:
            raise PlotError(f"plot kind '{name}' needs {needed} axes, got {len(axes)}")
        figure = root_figure(axes[0])
    else:
        figure = fig if fig is not None else new_figure(spec.figsize(result, opts))
        axes = spec.layout(figure, result, opts)
    spec.draw(axes, result, opts)
    if title is None and name == "overview":
        strategy = (result.settings or {}).get("strategy", {})
        kind_name = strategy.get("kind", "run") if isinstance(strategy, dict) else "run"
        title = f"{kind_name} on {result.model.name}: {result.status}"
    if title:
        if len(axes) == 1:
            axes[0].set_title(title)
        else:
            (axes[0].figure if ax is not None else figure).suptitle(title)
    return figure
