"""Several strategies side by side (the paper's comparison of HDC, task-space, hybrid, GJM)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from reactionless.math import quat_to_matrix, rotation_angle
from reactionless.plots._common import (
    TARGET_STYLE,
    PlotError,
    finish_time_axes,
    is_planar,
    legend_columns,
    mark_stages,
    new_figure,
    resolve_target,
    resolve_tolerance,
    stage_switch_times,
)
from reactionless.simulation import SimulationResult

#: Display names and colours of the paper's strategies (others get the next free colour).
STRATEGY_NAMES = {"hdc": "HDC", "task_space": "task space", "hybrid": "hybrid", "gjm": "GJM"}
STRATEGY_COLORS = {"hdc": "C0", "task_space": "C1", "hybrid": "C2", "gjm": "C3"}


def strategy_label(key: str) -> str:
    """Return the display name of a result key (``"task_space"`` -> ``"task space"``)."""
    return STRATEGY_NAMES.get(key, key.replace("_", " "))


def _colors(keys) -> dict[str, str]:
    used = {STRATEGY_COLORS[k] for k in keys if k in STRATEGY_COLORS}
    spare = (f"C{i}" for i in range(4, 10) if f"C{i}" not in used)
    return {k: STRATEGY_COLORS.get(k) or next(spare, "0.3") for k in keys}


JOINT_STYLES = ("-", "--", ":", "-.")


def joint_shades(color: str, n: int) -> list[tuple[float, float, float]]:
    """Return ``n`` shades of ``color``, from darker to lighter, one per joint."""
    rgb = np.array(to_rgb(color))
    mix = np.linspace(-0.35, 0.35, n) if n > 1 else np.zeros(1)
    return [tuple(rgb * (1 + m) if m < 0 else rgb + (1 - rgb) * m) for m in mix]


def attitude_change_series(result: SimulationResult) -> np.ndarray:
    """Return the base attitude change from the first sample (N,), rad.

    The signed yaw change for a planar model, the (unsigned) rotation angle of
    ``W_R_B(0)^T W_R_B(t)`` otherwise.
    """
    if is_planar(result):
        return result.base_yaw - result.base_yaw[0]
    R0 = quat_to_matrix(result.base_quaternion[0])
    return np.array([rotation_angle(R0, quat_to_matrix(q)) for q in result.base_quaternion])


def compare_results(
    results: Mapping[str, SimulationResult],
    *,
    target=None,
    tolerance: float | None = None,
    title: str | None = None,
    fig: Figure | None = None,
) -> Figure:
    """Compare strategies: paths, base angular velocity, base attitude change, torques.

    The top row overlays the end-effector paths (base-CoM paths dashed), the base angular
    velocity (omega_z when every model is planar, else its norm) and the base attitude
    change; the bottom row has one torque panel per strategy. Each strategy keeps one
    colour throughout; stage changes of a hybrid run are marked in its colour.

    Parameters
    ----------
    results : mapping of str -> SimulationResult
        Runs keyed by strategy (``"hdc"``, ``"task_space"``, ``"hybrid"``, ``"gjm"`` get the
        paper's names); None values are skipped.
    target : array_like (2,) or (3,), optional
        Target point, m (default: the one the first result records).
    tolerance : float, optional
        Capture tolerance, m.
    title : str, optional
        Figure title.
    fig : Figure, optional
        An empty figure to fill.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    PlotError
        If no result with samples is given.
    """
    runs = {k: r for k, r in results.items() if r is not None and len(r.t)}
    if not runs:
        raise PlotError("compare_results needs at least one result with samples")
    colors = _colors(list(runs))
    planar = all(is_planar(r) for r in runs.values())
    K = len(runs)
    figure = fig if fig is not None else new_figure((max(13.0, 3.6 * K), 8.5))
    top, bottom = figure.subfigures(2, 1, height_ratios=[1.2, 1.0])
    ax_path, ax_w, ax_att = top.subplots(1, 3)
    ax_tau = bottom.subplots(1, K, squeeze=False)[0]

    first = next(iter(runs.values()))
    for key, r in runs.items():
        c, name = colors[key], strategy_label(key)
        ee, base = r.ee_position, r.base_position
        ax_path.plot(ee[:, 0], ee[:, 1], color=c, lw=1.6, label=name)
        ax_path.plot(base[:, 0], base[:, 1], color=c, lw=1.2, ls="--", label=f"_{name} base")
        ax_path.plot(ee[-1, 0], ee[-1, 1], "s", color=c, ms=5, label=f"_{name} end")
        if r.status in ("singular", "rate_limit", "joint_limit"):
            ax_path.plot(ee[-1, 0], ee[-1, 1], "x", color=c, ms=9, mew=2, label=f"_{name} sing")
        w = r.base_angular_velocity
        w_plot = w[:, 2] if planar else np.linalg.norm(w, axis=1)
        ax_w.plot(r.t, w_plot, color=c, lw=1.4, label=name)
        ax_att.plot(r.t, attitude_change_series(r), color=c, lw=1.4, label=name)
        for ts in stage_switch_times(r):
            for ax in (ax_w, ax_att):
                ax.axvline(ts, color=c, ls="-.", lw=0.9, label=f"_{name} switch")
    start = first.ee_position[0]
    ax_path.plot(start[0], start[1], "o", color="k", mfc="white", ms=7, label="start")
    goal = resolve_target(first, target)
    if goal is not None:
        ax_path.plot(goal[0], goal[1], label="target", **TARGET_STYLE)
        tol = resolve_tolerance(first, tolerance)
        if tol is not None:
            ax_path.add_patch(Circle(goal[:2], tol, fill=False, color="k", ls=":", lw=1.0))
    ax_path.plot([], [], color="0.3", ls="--", lw=1.2, label="base CoM")
    ax_path.set_xlabel("$x$ (m)")
    ax_path.set_ylabel("$y$ (m)")
    ax_path.set_aspect("equal", adjustable="datalim")
    ax_path.grid(True, alpha=0.3)
    ax_path.legend(fontsize="small", loc="best", framealpha=0.85)
    ax_path.set_title("end-effector paths", fontsize="medium")

    finish_time_axes(ax_w, r"base $\omega_z$ (rad/s)" if planar else r"base $\|\omega\|$ (rad/s)")
    ax_w.set_title("base angular velocity", fontsize="medium")
    finish_time_axes(ax_att,
                     "base yaw change (rad)" if planar else "base rotation from start (rad)")
    ax_att.set_title("base attitude change", fontsize="medium")

    for ax, (key, r) in zip(ax_tau, runs.items(), strict=True):
        n = r.tau.shape[1]
        for j, shade in enumerate(joint_shades(colors[key], n)):
            ax.plot(r.t, r.tau[:, j], color=shade, ls=JOINT_STYLES[j % len(JOINT_STYLES)],
                    lw=1.3, label=rf"$\tau_{{{j + 1}}}$")
        mark_stages(ax, r, label=False)
        finish_time_axes(ax, r"joint torque $\tau$ (N m)", ncols=legend_columns(r.tau.shape[1]))
        ax.set_title(f"{strategy_label(key)}: torques ({r.status})", color=colors[key],
                     fontsize="medium")
    if title:
        figure.suptitle(title)
    return figure
