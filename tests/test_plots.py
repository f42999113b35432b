"""The plotting layer: every kind draws the result's own arrays; files are valid PNGs."""

import struct

import numpy as np
import pytest
from matplotlib.figure import Figure

from reactionless import builtin_model
from reactionless.planning import RunContext, run_strategy
from reactionless.plots import (
    COMPARISON_FILENAME,
    PAPER_FIGURES,
    PlotError,
    attitude_change_series,
    compare_results,
    paper_figures,
    plot_result,
    png_bytes,
    primitive_levels,
    save_figure,
    write_png,
)

Q0 = [-1.3, 2.9, 2.6]
TARGET = [0.9, -0.3]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _run(q_final, duration=2.0):
    model = builtin_model("paper-planar3")
    return run_strategy(
        model, model.state(Q0), "joint-trajectory",
        {"q_final": q_final, "duration": duration}, RunContext(output_dt=0.05),
    )


def _with(result, info=None, status=None, **series):
    """A copy with extra series / info (never mutating the shared dicts)."""
    changes = {"series": {**result.series, **series}, "info": {**result.info, **(info or {})}}
    if status is not None:
        changes["status"] = status
    return result.with_(**changes)


@pytest.fixture(scope="module")
def base_run():
    return _run([-0.9, 2.3, 2.1])


@pytest.fixture(scope="module")
def runs(base_run):
    """Stand-ins for the paper's four strategies, with synthetic strategy series."""
    n = len(base_run.t)
    primitive = np.resize([1, -2, 3, -1, 2, -3], n)
    hdc = _with(base_run, primitive=primitive)
    task_space = _with(
        _run([-1.0, 2.2, 1.8]), info={"singularity_threshold": 0.05}, status="singular",
        singularity_index=np.linspace(2.0, 0.01, n),
    )
    hybrid = _with(
        _run([-0.7, 2.4, 2.0]), info={"stage_switch_time_s": 1.0, "capture_tolerance_m": 0.05},
        singularity_index=1.5 + 0.3 * np.sin(base_run.t), primitive=primitive,
    )
    gjm = _run([-0.5, 2.5, 2.2])
    return {"hdc": hdc, "task_space": task_space, "hybrid": hybrid, "gjm": gjm}


@pytest.fixture(scope="module")
def spatial_run():
    model = builtin_model("satellite-7dof")
    q0 = [0.0, 0.5, 0.0, 1.0, 0.0, 0.5, 0.0]
    return run_strategy(
        model, model.state(q0), "joint-trajectory",
        {"q_final": [0.2, 0.7, 0.1, 1.1, 0.1, 0.4, 0.1], "duration": 0.3},
        RunContext(output_dt=0.05),
    )


def _line(ax, label):
    lines = [ln for ln in ax.get_lines() if ln.get_label() == label]
    found = [ln.get_label() for ln in ax.get_lines()]
    assert len(lines) == 1, f"expected one line '{label}', got {found}"
    return lines[0]


def _data_lines(ax):
    return [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 2]


def _png_size(path):
    raw = path.read_bytes()
    assert raw[:8] == PNG_SIGNATURE and raw[12:16] == b"IHDR"
    return struct.unpack(">II", raw[16:24])


# ---------------------------------------------------------------------- kinds
def test_path_draws_end_effector_and_base_paths(base_run):
    fig = plot_result(base_run, "path", target=TARGET, tolerance=0.05)
    assert isinstance(fig, Figure) and len(fig.axes) == 1
    ax = fig.axes[0]
    ee = _line(ax, "end-effector")
    np.testing.assert_array_equal(ee.get_xdata(), base_run.ee_position[:, 0])
    np.testing.assert_array_equal(ee.get_ydata(), base_run.ee_position[:, 1])
    base = _line(ax, "base CoM")
    np.testing.assert_array_equal(base.get_xdata(), base_run.base_position[:, 0])
    np.testing.assert_array_equal(base.get_ydata(), base_run.base_position[:, 1])
    np.testing.assert_array_equal(_line(ax, "start").get_xydata()[0], base_run.ee_position[0, :2])
    np.testing.assert_array_equal(_line(ax, "end").get_xydata()[0], base_run.ee_position[-1, :2])
    np.testing.assert_array_equal(_line(ax, "target").get_xydata()[0], TARGET)
    (circle,) = ax.patches
    assert circle.get_radius() == pytest.approx(0.05)
    np.testing.assert_allclose(circle.center, TARGET)
    assert ax.get_aspect() == 1.0
    assert ax.get_xlabel() == "$x$ (m)" and ax.get_ylabel() == "$y$ (m)"
    assert ax.get_legend() is not None


def test_path_takes_target_and_tolerance_from_the_result(base_run):
    run = _with(base_run, info={"target_m": [1.0, -0.2, 0.0], "capture_tolerance_m": 0.02})
    ax = plot_result(run, "path").axes[0]
    np.testing.assert_array_equal(_line(ax, "target").get_xydata()[0], [1.0, -0.2])
    assert ax.patches[0].get_radius() == pytest.approx(0.02)


def test_joints_two_panels_with_dashed_reference(base_run):
    fig = plot_result(base_run, "joints")
    ax_q, ax_qd = fig.axes
    assert len(fig.axes) == 2
    q_ref = base_run.series["q_ref"]
    for j in range(base_run.model.n):
        line = _line(ax_q, f"$q_{{{j + 1}}}$")
        np.testing.assert_array_equal(line.get_xdata(), base_run.t)
        np.testing.assert_array_equal(line.get_ydata(), base_run.q[:, j])
        ref = _line(ax_q, f"_q_ref{j + 1}")
        assert ref.get_linestyle() == "--"
        np.testing.assert_array_equal(ref.get_ydata(), q_ref[:, j])
        np.testing.assert_array_equal(
            _line(ax_qd, rf"$\dot{{q}}_{{{j + 1}}}$").get_ydata(), base_run.qd[:, j]
        )
    assert "(rad)" in ax_q.get_ylabel() and "(rad/s)" in ax_qd.get_ylabel()
    assert ax_qd.get_xlabel() == "time $t$ (s)"
    assert "reference" in [t.get_text() for t in ax_q.get_legend().get_texts()]


def test_joints_without_reference(base_run):
    run = base_run.with_(series={})
    ax_q = plot_result(run, "joints").axes[0]
    assert len(_data_lines(ax_q)) == run.model.n


def test_torques(base_run):
    fig = plot_result(base_run, "torques", title="torques")
    (ax,) = fig.axes
    lines = _data_lines(ax)
    assert len(lines) == base_run.model.n
    for j, line in enumerate(lines):
        np.testing.assert_array_equal(line.get_ydata(), base_run.tau[:, j])
    assert "(N m)" in ax.get_ylabel() and ax.get_title() == "torques"


def test_base_angular_velocity_planar_is_omega_z(base_run):
    (ax,) = plot_result(base_run, "base_angular_velocity").axes
    (line,) = _data_lines(ax)
    np.testing.assert_array_equal(line.get_ydata(), base_run.base_angular_velocity[:, 2])
    assert "(rad/s)" in ax.get_ylabel()


def test_base_angular_velocity_spatial_has_components_and_norm(spatial_run):
    (ax,) = plot_result(spatial_run, "base-angular-velocity").axes
    lines = _data_lines(ax)
    assert len(lines) == 4
    w = spatial_run.base_angular_velocity
    for i in range(3):
        np.testing.assert_array_equal(lines[i].get_ydata(), w[:, i])
    np.testing.assert_allclose(lines[3].get_ydata(), np.linalg.norm(w, axis=1))


def test_spatial_path_with_3d_view(spatial_run):
    fig = plot_result(spatial_run, "path", three_d=True)
    assert len(fig.axes) == 2 and fig.axes[1].name == "3d"
    ee3 = _line(fig.axes[1], "end-effector")
    np.testing.assert_array_equal(ee3.get_data_3d()[2], spatial_run.ee_position[:, 2])
    assert len(plot_result(spatial_run, "path").axes) == 1


def test_singularity_index_with_threshold_and_singular_time(runs):
    run = runs["task_space"]
    (ax,) = plot_result(run, "singularity_index").axes
    np.testing.assert_array_equal(_line(ax, "$S$").get_ydata(), run.series["singularity_index"])
    thr = _line(ax, "threshold 0.05")
    assert np.all(np.asarray(thr.get_ydata()) == 0.05)
    singular = _line(ax, f"singular at {run.t[-1]:.2f} s")
    assert np.all(np.asarray(singular.get_xdata()) == run.t[-1])
    assert ax.get_ylim()[0] == 0.0


def test_singularity_index_needs_the_series(base_run):
    with pytest.raises(PlotError, match="singularity_index"):
        plot_result(base_run, "singularity_index")
    with pytest.raises(PlotError, match="primitive"):
        plot_result(base_run, "primitives")


def test_primitives_step_plot(runs):
    run = runs["hdc"]
    (ax,) = plot_result(run, "primitives").axes
    (line,) = _data_lines(ax)
    levels, labels = primitive_levels(run.series["primitive"])
    np.testing.assert_array_equal(line.get_ydata(), levels)
    assert line.get_drawstyle() == "steps-post"
    assert [t.get_text() for t in ax.get_yticklabels()] == labels


def test_primitive_levels_codes_and_labels():
    levels, labels = primitive_levels(np.array([1, -1, 2, 2, -3]))
    assert labels == ["P+1", "P-1", "P+2", "P-3"]
    np.testing.assert_array_equal(levels, [0, 1, 2, 2, 3])
    levels, labels = primitive_levels(np.array([np.nan, 2.0, 0.0, -1.0]))
    assert labels == ["P-1", "P+2"] and np.isnan(levels[[0, 2]]).all()
    levels, labels = primitive_levels(np.array(["P+2", "none", "P-1"], dtype=object))
    assert labels == ["P+2", "P-1"] and np.isnan(levels[1])


def test_overview_grid(base_run, runs):
    assert len(plot_result(base_run).axes) == 5
    fig = plot_result(runs["hybrid"], "overview")
    assert len(fig.axes) == 7
    assert all(_data_lines(ax) for ax in fig.axes)
    assert fig.get_suptitle()


def test_stage_switch_is_marked(runs):
    run = runs["hybrid"]
    for ax in plot_result(run, "joints").axes:
        switch = _line(ax, "stage switch")
        assert np.all(np.asarray(switch.get_xdata()) == 1.0)
    marker = _line(plot_result(run, "path").axes[0], "stage switch")
    k = int(np.argmin(abs(run.t - 1.0)))
    np.testing.assert_allclose(marker.get_xydata()[0], run.ee_position[k, :2])


def test_draws_into_given_axes_and_figure(base_run):
    fig = Figure()
    axes = fig.subplots(2, 1)
    assert plot_result(base_run, "joints", ax=axes) is fig
    assert len(fig.axes) == 2 and _data_lines(axes[1])
    with pytest.raises(PlotError, match="needs 2 axes"):
        plot_result(base_run, "joints", ax=axes[0])
    fig2 = Figure()
    assert plot_result(base_run, "torques", fig=fig2) is fig2 and len(fig2.axes) == 1


def test_unknown_kind(base_run):
    with pytest.raises(PlotError, match="unknown plot kind"):
        plot_result(base_run, "bode")


def test_result_plot_method(base_run):
    fig = base_run.plot("torques")
    assert isinstance(fig, Figure) and len(fig.axes) == 1


# ---------------------------------------------------------------------- comparison
def test_compare_results(runs):
    fig = compare_results({**runs, "missing": None}, target=TARGET)
    assert len(fig.axes) == 3 + len(runs)
    ax_path, ax_w, ax_att = fig.axes[:3]
    for key, label in (("hdc", "HDC"), ("task_space", "task space"), ("hybrid", "hybrid")):
        run = runs[key]
        np.testing.assert_array_equal(_line(ax_path, label).get_xdata(), run.ee_position[:, 0])
        np.testing.assert_array_equal(
            _line(ax_w, label).get_ydata(), run.base_angular_velocity[:, 2]
        )
        np.testing.assert_allclose(
            _line(ax_att, label).get_ydata(), run.base_yaw - run.base_yaw[0]
        )
    np.testing.assert_array_equal(_line(ax_path, "target").get_xydata()[0], TARGET)
    torque_axes = fig.axes[3:]
    assert [ax.get_title().split(":")[0] for ax in torque_axes] == [
        "HDC", "task space", "hybrid", "GJM",
    ]
    np.testing.assert_array_equal(
        _data_lines(torque_axes[1])[0].get_ydata(), runs["task_space"].tau[:, 0]
    )


def test_compare_needs_a_result():
    with pytest.raises(PlotError):
        compare_results({"hdc": None})


def test_attitude_change_spatial_is_rotation_angle(spatial_run):
    angle = attitude_change_series(spatial_run)
    assert angle.shape == spatial_run.t.shape and angle[0] == 0.0
    assert angle.max() == pytest.approx(spatial_run.metrics["base_attitude_change_rad"])


# ---------------------------------------------------------------------- files
def test_save_figure_writes_a_png(base_run, tmp_path):
    path = save_figure(plot_result(base_run, "overview"), tmp_path / "sub" / "overview")
    assert path == tmp_path / "sub" / "overview.png"
    width, height = _png_size(path)
    assert width > 800 and height > 400
    assert path.stat().st_size > 20_000


def test_save_figure_closes_pyplot_figures(base_run, tmp_path):
    plt = pytest.importorskip("matplotlib.pyplot")
    fig = plt.figure()
    plot_result(base_run, "torques", fig=fig)
    save_figure(fig, tmp_path / "torques.png")
    assert not plt.fignum_exists(fig.number)


def test_write_png_draws_the_whole_constrained_figure_as_savefig_does(base_run, tmp_path):
    from PIL import Image

    fig = plot_result(base_run, "joints", title="joints")
    canvas, dpi = fig.canvas, fig.dpi
    write_png(fig, tmp_path / "once.png", dpi=50)
    assert fig.canvas is canvas and fig.dpi == dpi  # left as it was
    fig.savefig(tmp_path / "savefig.png", dpi=50)
    once = np.asarray(Image.open(tmp_path / "once.png"))
    np.testing.assert_array_equal(once, np.asarray(Image.open(tmp_path / "savefig.png")))
    width, height = fig.get_size_inches() * 50
    assert _png_size(tmp_path / "once.png") == (round(width), round(height))
    assert png_bytes(fig, dpi=50) == (tmp_path / "once.png").read_bytes()


def test_write_png_crops_a_figure_without_layout_engine_to_its_tight_box(base_run, tmp_path):
    fig = Figure(figsize=(4.0, 3.0))
    plot_result(base_run, "torques", fig=fig)
    write_png(fig, tmp_path / "tight.png", dpi=50)
    fig.savefig(tmp_path / "savefig.png", dpi=50, bbox_inches="tight")
    assert _png_size(tmp_path / "tight.png") == _png_size(tmp_path / "savefig.png")
    assert _png_size(tmp_path / "tight.png") != (200, 150)


def test_paper_figures_all(runs, tmp_path):
    written = paper_figures(runs, tmp_path, target=TARGET)
    names = [p.name for p in written]
    assert names == [f.filename for f in PAPER_FIGURES] + [COMPARISON_FILENAME]
    assert names[0] == "fig02_hdc_path.png" and names[11] == "fig13_hybrid_singularity.png"
    for path in written:
        assert path.parent == tmp_path
        width, height = _png_size(path)
        assert width > 300 and height > 200 and path.stat().st_size > 10_000


def test_paper_figures_skips_missing_inputs(runs, tmp_path):
    partial = {
        "hdc": runs["hdc"],
        "task_space": None,
        "hybrid": runs["hybrid"].with_(series={}),  # no singularity index
    }
    written = paper_figures(partial, tmp_path, target=TARGET, dpi=40)
    names = {p.name for p in written}
    assert {"fig02_hdc_path.png", "fig09_hybrid_path.png", COMPARISON_FILENAME} <= names
    assert not any("task_space" in n for n in names)
    assert "fig13_hybrid_singularity.png" not in names
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names)
    assert paper_figures({}, tmp_path / "empty", target=TARGET) == []
