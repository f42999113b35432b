"""Animations of runs: the satellite, the arm and the end-effector trail, frame by frame.

:func:`save_animation` renders one run, or several side by side on one time axis, into a
GIF (matplotlib's Agg renderer and Pillow, always available) and/or an MP4 (through the
``ffmpeg`` program, when it is on ``PATH``). Each frame shows the satellite (a square or
a cube of side ``base_size``, centred at the base CoM, turned with the base attitude), the
arm from Pinocchio forward kinematics, the end-effector trail, the target with its capture
circle when recorded, and a readout of the time, base attitude (deg), base angular velocity
(deg/s), distance to the target and, where recorded, the HDC primitive and ``S``.

Frames are evenly spaced from the first to the last sample; states between samples are
interpolated (linearly, the attitude by normalised quaternion interpolation). The number
of frames is ``ceil(T fps / speed) + 1`` for a run of ``T`` seconds, at most
``max_frames``; when that cap applies the frames are spread over the same playback time
(``T / speed``), so the frame rate drops. The last frame is held ``hold`` seconds longer.

Files are written under a temporary name and renamed into place, so a failure leaves no
partial file.
"""

from __future__ import annotations

import itertools
import math
import os
import secrets
import shutil
import subprocess
from collections.abc import Callable, Sequence
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from reactionless.math import quat_to_matrix, rotation_angle
from reactionless.model import State
from reactionless.plots._common import (
    TARGET_STYLE,
    PlotError,
    is_planar,
    resolve_target,
    resolve_tolerance,
    series,
)
from reactionless.plots.result import ARM_COLOR, BASE_COLOR, EE_COLOR, arm_points
from reactionless.simulation import SimulationResult
from reactionless.simulation.result import PRIMITIVE, SINGULARITY_INDEX

#: Default frames per second of playback.
DEFAULT_FPS = 15.0
#: Default playback speed: simulated seconds per second of animation.
DEFAULT_SPEED = 1.0
#: Default cap on the number of frames (a 20 s run at 15 fps just fits).
DEFAULT_MAX_FRAMES = 301
#: Default resolution, dots per inch (a panel is 5 inches high).
DEFAULT_DPI = 80
#: How long the last frame is held, s.
DEFAULT_HOLD = 1.0
#: Output formats by file suffix.
FORMATS = (".gif", ".mp4")

_PANEL_SIZE = (6.0, 5.0)  # inches per run
_MARGIN = 0.08  # of the drawing's extent, on every side


# ---------------------------------------------------------------------- timing
def frame_count(duration: float, *, fps: float = DEFAULT_FPS, speed: float = DEFAULT_SPEED,
                max_frames: int = DEFAULT_MAX_FRAMES) -> int:
    """Number of frames for ``duration`` s of simulated time (at least 1).

    ``ceil(duration * fps / speed) + 1``, at most ``max_frames``.
    """
    _check_timing(fps, speed, max_frames)
    if not duration > 0:
        return 1
    return int(min(max_frames, math.ceil(duration * fps / speed - 1e-9) + 1))


def frame_durations_ms(n: int, playback: float, hold: float = 0.0) -> list[int]:
    """Display time (ms) of each of ``n`` frames spread over ``playback`` s, then ``hold``.

    GIF delays are whole hundredths of a second; the delays are rounded cumulatively so
    that the total time is right. The last frame gets ``hold`` extra seconds.
    """
    if n <= 1:
        return [max(10, int(round(100 * max(hold, 0.1))) * 10)]
    step = playback / (n - 1)
    ends = np.round(100 * step * np.arange(1, n)).astype(int)  # centiseconds
    out = [int(d) * 10 for d in np.maximum(np.diff(ends, prepend=0), 1)]
    out.append(int(round(100 * hold)) * 10 or 10)
    return out


def _check_timing(fps: float, speed: float, max_frames: int) -> None:
    if not (np.isfinite(fps) and fps > 0):
        raise PlotError(f"fps must be positive, got {fps}")
    if not (np.isfinite(speed) and speed > 0):
        raise PlotError(f"speed must be positive, got {speed}")
    if int(max_frames) < 1:
        raise PlotError(f"max_frames must be at least 1, got {max_frames}")


# ---------------------------------------------------------------------- sampling
@dataclass(frozen=True)
class _Sample:
    """A run's state at one frame time (interpolated between samples)."""

    t: float
    k: int  # the last sample at or before t
    ended: bool
    state: State
    ee: np.ndarray


def _sample(result: SimulationResult, t: float) -> _Sample:
    times = result.t
    last = len(times) - 1
    if t >= times[-1]:
        return _Sample(float(times[-1]), last, t > times[-1], result.state(last),
                       result.ee_position[-1])
    k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, last))
    if k == last or times[k + 1] <= times[k]:
        return _Sample(float(t), k, False, result.state(k), result.ee_position[k])
    a = (t - times[k]) / (times[k + 1] - times[k])

    def lerp(x):
        return (1 - a) * x[k] + a * x[k + 1]

    q0, q1 = result.base_quaternion[k], result.base_quaternion[k + 1]
    if np.dot(q0, q1) < 0:
        q1 = -q1
    quat = (1 - a) * q0 + a * q1
    quat /= np.linalg.norm(quat)
    state = State(lerp(result.base_position), quat, lerp(result.q),
                  lerp(result.base_linear_velocity), lerp(result.base_angular_velocity),
                  lerp(result.qd))
    return _Sample(float(t), k, False, state, lerp(result.ee_position))


# ---------------------------------------------------------------------- geometry
def default_base_size(result: SimulationResult) -> float:
    """Side of the drawn satellite, m: twice the distance from the base CoM to the arm mount.

    That is 1 m for the paper's robot (joint 1 at 0.5 m from the CoM, as in its figures)
    and 1.2 m for ``satellite-7dof``. When the arm is mounted at the CoM, a quarter of the
    arm's length (at least 0.2 m).
    """
    model = result.model
    pts = arm_points(model, model.neutral_state())
    origin, first = pts[0], pts[1]
    com = _base_com_offset(result)
    mount = float(np.linalg.norm(first - origin - com))
    if mount > 1e-6:
        return 2.0 * mount
    finite = pts[np.all(np.isfinite(pts), axis=1)]
    length = float(np.max(np.linalg.norm(finite - origin, axis=1))) if len(finite) else 1.0
    return max(0.2, 0.25 * length)


def _base_com_offset(result: SimulationResult) -> np.ndarray:
    """Base CoM in the base frame (3,), m."""
    return np.array(result.model.pin_model.inertias[1].lever)


def _square(center: np.ndarray, yaw: float, size: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    local = 0.5 * size * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])
    return center[:2] + local @ np.array([[c, s], [-s, c]])


_CUBE_FACES = ((0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5))


def _cube(center: np.ndarray, R: np.ndarray, size: float) -> list[np.ndarray]:
    corners = 0.5 * size * np.array(list(itertools.product((-1, 1), repeat=3)), dtype=float)
    world = center + corners @ R.T
    return [world[list(face)] for face in _CUBE_FACES]


# ---------------------------------------------------------------------- one panel
class _Panel:
    """The artists of one run and how to update them for a frame."""

    def __init__(self, fig: Figure, slot, result: SimulationResult, title: str,
                 base_size: float | None):
        self.result = result
        self.model = result.model
        self.planar = is_planar(result)
        self.data = self.model.create_data()
        self.base_size = float(base_size) if base_size else default_base_size(result)
        self.com = _base_com_offset(result)
        self.target = resolve_target(result, None)
        self.tolerance = resolve_tolerance(result, None)
        self.codes = series(result, PRIMITIVE)
        self.S = series(result, SINGULARITY_INDEX)
        self.R0 = quat_to_matrix(result.base_quaternion[0])
        self.title = title
        self.ax = fig.add_subplot(*slot, projection=None if self.planar else "3d")
        self._artists()

    # ------------------------------------------------------------------ setup
    def _artists(self) -> None:
        # every moving artist is drawn by blitting in this order, so zorder matters only for
        # the static ones; a 3-D panel has no legend
        ax, empty = self.ax, [[]] * (2 if self.planar else 3)
        if self.planar:
            self.base = Polygon(np.zeros((4, 2)), closed=True, facecolor=BASE_COLOR, alpha=0.3,
                                edgecolor=BASE_COLOR, lw=1.5, label="satellite")
            ax.add_patch(self.base)
        else:
            from mpl_toolkits.mplot3d.art3d import Poly3DCollection

            self.base = Poly3DCollection([np.zeros((4, 3))] * 6, facecolor=BASE_COLOR,
                                         edgecolor=BASE_COLOR, alpha=0.25, lw=0.8)
            ax.add_collection3d(self.base)
        (self.base_path,) = ax.plot(*empty, color=BASE_COLOR, lw=1.0, label="base CoM path")
        (self.trail,) = ax.plot(*empty, color=EE_COLOR, lw=1.6, label="end-effector path")
        (self.arm,) = ax.plot(*empty, "-o", color=ARM_COLOR, lw=3.0, ms=4.5 if self.planar else 4,
                              mfc="white", mec="0.3", label="arm")
        (self.ee,) = ax.plot(*empty, "o", color=EE_COLOR, ms=6)
        text = ax.text if self.planar else ax.text2D
        self.text = text(0.02, 0.98, "", transform=ax.transAxes, va="top", ha="left",
                         family="monospace", fontsize=8.5,
                         bbox=dict(boxstyle="round", fc="white", ec="0.8", alpha=0.85))
        ax.set_xlabel("$x$ (m)")
        ax.set_ylabel("$y$ (m)")
        if self.planar:
            if self.target is not None:
                ax.plot(self.target[0], self.target[1], zorder=6, label="target", **TARGET_STYLE)
                if self.tolerance is not None:
                    ax.add_patch(Circle(self.target[:2], self.tolerance, fill=False, color="k",
                                        ls=":", lw=1.0, zorder=6))
            ax.grid(True, alpha=0.3)
            ax.legend(loc="upper right", fontsize=7, framealpha=0.85, ncols=2)
        else:
            if self.target is not None:
                ax.plot(*self.target, label="target", **TARGET_STYLE)
            ax.set_zlabel("$z$ (m)")
            ax.view_init(elev=25, azim=-60)
        ax.set_title(self.title, fontsize=10)
        self.animated = [self.base, self.base_path, self.trail, self.arm, self.ee, self.text]
        for artist in self.animated:
            artist.set_animated(True)

    def extent(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper corners (3,) of everything the panel draws at ``times``."""
        pts = [self.result.ee_position, self.result.base_position]
        for t in times:
            s = _sample(self.result, t)
            pts.append(arm_points(self.model, s.state, data=self.data))
            for face in self._base_shape(s.state):
                pts.append(face if face.shape[1] == 3 else np.pad(face, ((0, 0), (0, 1))))
        if self.target is not None:
            r = self.tolerance or 0.0
            pts.append(self.target + np.array([[-r, -r, 0], [r, r, 0]]))
        allpts = np.vstack([p.reshape(-1, 3) for p in pts])
        allpts = allpts[np.all(np.isfinite(allpts), axis=1)]
        return allpts.min(axis=0), allpts.max(axis=0)

    def set_limits(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Fix the axes to the box ``lo``-``hi`` (m) plus a margin, equal scales."""
        span = hi - lo
        if self.planar:
            size = max(span[0], span[1], 1e-3)
            pad = _MARGIN * size
            cx, cy = (lo[:2] + hi[:2]) / 2
            w, h = span[0] / 2 + pad, span[1] / 2 + pad
            # room at the top for the readout
            self.ax.set_xlim(cx - w, cx + w)
            self.ax.set_ylim(cy - h, cy + h + 0.32 * (2 * h))
            self.ax.set_aspect("equal", adjustable="box")
        else:
            half = 0.5 * max(float(np.max(span)), 1e-3) * (1 + 2 * _MARGIN)
            c = (lo + hi) / 2
            self.ax.set_xlim(c[0] - half, c[0] + half)
            self.ax.set_ylim(c[1] - half, c[1] + half)
            self.ax.set_zlim(c[2] - half, c[2] + half)
            self.ax.set_box_aspect((1, 1, 1))

    # ------------------------------------------------------------------ frames
    def _base_shape(self, state: State):
        R = quat_to_matrix(state.base_quaternion)
        center = state.base_position + R @ self.com
        if self.planar:
            yaw = float(np.arctan2(R[1, 0], R[0, 0]))
            return [_square(center, yaw, self.base_size)]
        return _cube(center, R, self.base_size)

    def update(self, t: float) -> None:
        """Move every artist to frame time ``t`` (s)."""
        s = _sample(self.result, t)
        r = self.result
        k = s.k
        trail = np.vstack([r.ee_position[: k + 1], s.ee[None, :]])
        base_path = np.vstack([r.base_position[: k + 1], s.state.base_position[None, :]])
        arm = arm_points(self.model, s.state, data=self.data)
        shape = self._base_shape(s.state)
        if self.planar:
            self.base.set_xy(shape[0])
        else:
            self.base.set_verts(shape)
        d, set_data = (2, "set_data") if self.planar else (3, "set_data_3d")
        for line, pts in ((self.base_path, base_path), (self.trail, trail), (self.arm, arm),
                          (self.ee, s.ee[None, :])):
            getattr(line, set_data)(*pts[:, :d].T)
        self.text.set_text(self._readout(t, s))

    def _readout(self, t: float, s: _Sample) -> str:
        w = np.round(np.degrees(s.state.base_angular_velocity), 2) + 0.0
        R = quat_to_matrix(s.state.base_quaternion)
        lines = [f"t       {min(t, s.t):7.2f} s"]
        if self.planar:
            yaw = round(float(np.degrees(np.arctan2(R[1, 0], R[0, 0]))), 2) + 0.0
            lines += [f"yaw     {yaw:+7.2f} deg", f"omega_z {w[2]:+7.2f} deg/s"]
        else:
            roll, pitch, yaw = np.round(np.degrees([
                np.arctan2(R[2, 1], R[2, 2]),
                np.arcsin(np.clip(-R[2, 0], -1.0, 1.0)),
                np.arctan2(R[1, 0], R[0, 0]),
            ]), 2) + 0.0
            turned = np.degrees(rotation_angle(self.R0, R))
            lines += [
                f"rpy     {roll:+6.2f} {pitch:+6.2f} {yaw:+6.2f} deg",
                f"turned  {turned:6.2f} deg from start",
                f"omega   {w[0]:+6.2f} {w[1]:+6.2f} {w[2]:+6.2f} deg/s",
            ]
        if self.target is not None:
            lines.append(f"to goal {np.linalg.norm(s.ee - self.target):7.3f} m")
        extras = []
        if self.codes is not None:
            extras.append(f"primitive {_primitive_label(self.codes[s.k])}")
        if self.S is not None and np.isfinite(self.S[s.k]):
            extras.append(f"S {self.S[s.k]:.3g}")
        if extras:
            lines.append("  ".join(extras))
        if s.ended:
            lines.append(f"ended: {self.result.status}")
        return "\n".join(lines)


def _primitive_label(code) -> str:
    try:
        value = float(code)
    except (TypeError, ValueError):
        return str(code)
    if not np.isfinite(value) or value == 0:
        return "none"
    return f"P{int(round(value)):+d}"


def _title(result: SimulationResult) -> str:
    strategy = (result.settings or {}).get("strategy")
    kind = strategy.get("kind") if isinstance(strategy, dict) else None
    name = getattr(result.model, "name", "")
    return f"{kind or 'run'} ({name}): {result.status}"


# ---------------------------------------------------------------------- rendering
@dataclass(frozen=True)
class SavedAnimation:
    """What :func:`save_animation` wrote: files (absolute), frames, playback time (s)."""

    files: tuple[Path, ...]
    frames: int
    playback_s: float


class _Renderer:
    """A figure of one panel per run, rendered to RGB arrays with Agg."""

    def __init__(self, results: Sequence[SimulationResult], titles: Sequence[str],
                 base_size: float | None, dpi: int, frame_t: np.ndarray):
        width, height = _PANEL_SIZE
        self.fig = Figure(figsize=(width * len(results), height), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        self.panels = [
            _Panel(self.fig, (1, len(results), i + 1), r, title, base_size)
            for i, (r, title) in enumerate(zip(results, titles, strict=True))
        ]
        # Same limits for every panel of one kind, so that runs compare at one scale.
        probe = frame_t[np.unique(np.linspace(0, len(frame_t) - 1, 60).astype(int))]
        boxes = [p.extent(probe) for p in self.panels]
        lo = np.min([b[0] for b in boxes], axis=0)
        hi = np.max([b[1] for b in boxes], axis=0)
        for p in self.panels:
            p.set_limits(lo, hi)
        self.fig.set_size_inches(self._panel_width() * len(results), height)
        # margins in inches, so that labels fit whatever the width
        n, total = len(results), self.fig.get_figwidth()
        left, right, gap = 0.75, 0.2, 0.9
        axes_width = max((total - left - right - (n - 1) * gap) / n, 0.5)
        self.fig.subplots_adjust(left=left / total, right=1 - right / total, bottom=0.1,
                                 top=0.92, wspace=gap / axes_width)

        self._background = None

    def _panel_width(self) -> float:
        """Width (in) of one panel: the planar drawing's aspect at the panel height."""
        width, height = _PANEL_SIZE
        p = self.panels[0]
        if not p.planar:
            return width
        (x0, x1), (y0, y1) = p.ax.get_xlim(), p.ax.get_ylim()
        drawn = 0.78 * height * (x1 - x0) / (y1 - y0)  # axes height ~ 0.78 of the panel
        return float(np.clip(drawn + 1.1, 3.8, 9.0))

    def frame(self, t: float) -> np.ndarray:
        """RGB image (H, W, 3) uint8 of frame time ``t``.

        The static parts (axes, grid, legend, target) are drawn once; each frame restores
        them and draws only the moving artists (blitting).
        """
        if self._background is None:
            self.canvas.draw()
            self._background = self.canvas.copy_from_bbox(self.fig.bbox)
        self.canvas.restore_region(self._background)
        for p in self.panels:
            p.update(t)
            for artist in p.animated:
                if hasattr(artist, "do_3d_projection"):
                    artist.do_3d_projection()
                p.ax.draw_artist(artist)
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()


def save_animation(
    results: SimulationResult | Sequence[SimulationResult],
    paths: str | Path | Sequence[str | Path],
    *,
    titles: Sequence[str] | None = None,
    fps: float = DEFAULT_FPS,
    speed: float = DEFAULT_SPEED,
    max_frames: int = DEFAULT_MAX_FRAMES,
    base_size: float | None = None,
    dpi: int = DEFAULT_DPI,
    hold: float = DEFAULT_HOLD,
    progress: Callable[[float, str], None] | None = None,
) -> SavedAnimation:
    """Render runs side by side into a GIF and/or an MP4.

    Parameters
    ----------
    results : SimulationResult or sequence of them
        One panel per run, all on the time axis of the longest (a shorter run holds its
        last frame). Planar models are drawn in 2-D, spatial ones in 3-D.
    paths : path or sequence of paths
        Output files; the suffix chooses the format (``.gif`` or ``.mp4``). The frames
        are rendered once for all of them.
    titles : sequence of str, optional
        Panel titles (default: strategy, model and status).
    fps : float
        Frames per second of playback.
    speed : float
        Simulated seconds per second of playback.
    max_frames : int
        Cap on the number of frames (see the module docstring).
    base_size : float, optional
        Side of the drawn satellite, m (default :func:`default_base_size`).
    dpi : int
        Resolution; a panel is 5 inches high, 6 wide in 3-D (a planar panel's width
        follows the drawing's aspect, 3.8 to 9 inches).
    hold : float
        Extra display time of the last frame, s.
    progress : callable, optional
        ``progress(done_fraction, message)``.

    Returns
    -------
    SavedAnimation
        The files written, the number of frames and the playback time.

    Raises
    ------
    PlotError
        On an unknown suffix, bad timing options, an empty run, or when an MP4 is asked
        for and ``ffmpeg`` is not on ``PATH``.
    """
    results, paths, titles, ffmpeg = _checked_inputs(results, paths, titles)
    t0 = min(float(r.t[0]) for r in results)
    t1 = max(float(r.t[-1]) for r in results)
    n = frame_count(t1 - t0, fps=fps, speed=speed, max_frames=max_frames)
    frame_t = np.linspace(t0, t1, n) if n > 1 else np.array([t1])
    playback = (t1 - t0) / speed
    durations = frame_durations_ms(n, playback, hold)
    video_fps = (n - 1) / playback if n > 1 and playback > 0 else fps

    renderer = _Renderer(results, titles, base_size, dpi, frame_t)
    _write_frames(renderer, frame_t, paths, ffmpeg=ffmpeg, video_fps=video_fps, hold=hold,
                  durations=durations, progress=progress)
    return SavedAnimation(tuple(p.resolve() for p in paths), n, float(sum(durations)) / 1000)


def _checked_inputs(
    results: SimulationResult | Sequence[SimulationResult],
    paths: str | Path | Sequence[str | Path],
    titles: Sequence[str] | None,
) -> tuple[list[SimulationResult], list[Path], Sequence[str], str | None]:
    """:func:`save_animation`'s runs, output files and titles as lists, checked.

    Also returns the path of ``ffmpeg`` when an MP4 is asked for (else None). Raises
    :class:`PlotError` as :func:`save_animation` documents.
    """
    results = [results] if isinstance(results, SimulationResult) else list(results)
    paths = [Path(paths)] if isinstance(paths, str | Path) else [Path(p) for p in paths]
    if not results:
        raise PlotError("nothing to animate: no run given")
    if not paths:
        raise PlotError("no output file given")
    for r in results:
        if len(r.t) == 0:
            raise PlotError("cannot animate a run without samples")
    for p in paths:
        if p.suffix.lower() not in FORMATS:
            raise PlotError(f"{p}: unknown animation format; use one of {', '.join(FORMATS)}")
    ffmpeg = None
    if any(p.suffix.lower() == ".mp4" for p in paths):
        ffmpeg = shutil.which("ffmpeg")
        if ffmpeg is None:
            raise PlotError("an MP4 needs ffmpeg on PATH, which was not found; write a GIF")
    if titles is None:
        titles = [_title(r) for r in results]
    if len(titles) != len(results):
        raise PlotError(f"{len(titles)} titles for {len(results)} runs")
    return results, paths, titles, ffmpeg


def _write_frames(
    renderer: _Renderer,
    frame_t: np.ndarray,
    paths: list[Path],
    *,
    ffmpeg: str | None,
    video_fps: float,
    hold: float,
    durations: list[int],
    progress: Callable[[float, str], None] | None,
) -> None:
    """Render the frames at ``frame_t`` (s) once and write every file of ``paths``.

    Each file is written to a temporary name and replaces ``path`` when complete. A GIF's
    frames last ``durations`` (ms); an MP4 plays at ``video_fps`` and repeats its last frame
    for ``hold`` s.
    """
    n = len(frame_t)
    with ExitStack() as stack:
        tmps = {p: stack.enter_context(_replacing(p)) for p in paths}
        gif_frames: list | None = [] if any(p.suffix.lower() == ".gif" for p in paths) else None
        palette = _palette(renderer, frame_t) if gif_frames is not None else None
        videos = [stack.enter_context(_Video(ffmpeg, tmp, video_fps))
                  for p, tmp in tmps.items() if p.suffix.lower() == ".mp4"]
        for i, t in enumerate(frame_t):
            rgb = renderer.frame(float(t))
            if gif_frames is not None:
                gif_frames.append(_to_palette(rgb, palette))
            for video in videos:
                video.write(rgb, repeat=1 + (int(round(hold * video_fps)) if i == n - 1 else 0))
            if progress is not None:
                progress(0.9 * (i + 1) / n, f"frame {i + 1}/{n}")
        for video in videos:
            video.close()
        if gif_frames is not None:
            for p, tmp in tmps.items():
                if p.suffix.lower() == ".gif":
                    gif_frames[0].save(tmp, format="GIF", save_all=True,
                                       append_images=gif_frames[1:], duration=durations,
                                       loop=0, disposal=1, optimize=False)
        if progress is not None:
            progress(1.0, "written")


# ---------------------------------------------------------------------- GIF and MP4
def _palette(renderer: _Renderer, frame_t: np.ndarray):
    """One adaptive palette for every frame, from the first and the last frame."""
    from PIL import Image

    first = renderer.frame(float(frame_t[0]))
    last = renderer.frame(float(frame_t[-1]))
    both = Image.fromarray(np.vstack([first, last]))
    return both.quantize(colors=128, method=Image.Quantize.MEDIANCUT,
                         dither=Image.Dither.NONE)


def _to_palette(rgb: np.ndarray, palette):
    from PIL import Image

    return Image.fromarray(rgb).quantize(palette=palette, dither=Image.Dither.NONE)


class _Video:
    """Frames piped to ``ffmpeg`` as raw RGB, encoded as H.264 (or its default) MP4."""

    def __init__(self, ffmpeg: str, path: Path, fps: float):
        self.ffmpeg, self.path, self.fps = ffmpeg, path, fps
        self.proc: subprocess.Popen | None = None

    def __enter__(self):
        return self

    def write(self, rgb: np.ndarray, repeat: int = 1) -> None:
        """Send one frame (``repeat`` times)."""
        if self.proc is None:
            h, w = rgb.shape[:2]
            cmd = [self.ffmpeg, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
                   "-s", f"{w}x{h}", "-r", f"{self.fps:.6g}", "-i", "-", "-vf",
                   "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p", "-f", "mp4",
                   str(self.path)]
            self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                         stderr=subprocess.PIPE)
        data = np.ascontiguousarray(rgb).tobytes()
        try:
            for _ in range(repeat):
                self.proc.stdin.write(data)
        except BrokenPipeError:
            self._fail()

    def close(self) -> None:
        """Finish the file; raise :class:`PlotError` if ffmpeg failed."""
        if self.proc is None:
            return
        try:
            self.proc.stdin.close()
        except BrokenPipeError:
            pass
        code = self.proc.wait()
        if code != 0:
            self._fail()
        self.proc = None

    def _kill(self) -> bytes:
        """Stop ffmpeg and return what it wrote to stderr."""
        self.proc.kill()
        _, err = self.proc.communicate()
        self.proc = None
        return err

    def _fail(self):
        err = self._kill() if self.proc is not None else b""
        text = " ".join(err.decode(errors="replace").split())[-300:] or "no message"
        raise PlotError(f"ffmpeg failed to write {self.path.name}: {text}")

    def __exit__(self, *exc) -> None:
        if self.proc is not None:  # an error elsewhere: stop ffmpeg, leave no process
            self._kill()


@contextmanager
def _replacing(path: Path):
    """Yield a temporary sibling of ``path``; rename it onto ``path`` on success."""
    if path.is_dir():
        raise PlotError(f"{path}: is a directory")
    if not path.parent.is_dir():
        raise PlotError(f"{path.parent}: no such directory")
    tmp = path.with_name(f".{path.name}.tmp-{secrets.token_hex(4)}{path.suffix}")
    try:
        yield tmp
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    if tmp.is_file():
        os.replace(tmp, path)
    else:
        tmp.unlink(missing_ok=True)
