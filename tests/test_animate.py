"""``reactionless animate`` and ``run --animate``: GIF frames, side by side, atomic errors."""

import json
import shutil

import numpy as np
import pandas as pd
import pytest
from PIL import Image, ImageChops

from reactionless.cli import main
from reactionless.plots import frame_count, save_animation
from reactionless.plots.animation import frame_durations_ms
from reactionless.scenario import load_run

JOINT_RUN = """\
[model]
builtin = "paper-planar3"

[initial]
q = [0.3803, -0.6198, 1.2867]

[strategy]
kind = "joint-trajectory"
profile = "cycloidal"
q_final = [-1.5708, -1.5708, -1.5708]
duration = 2.0
tracking = "pd"

[simulation]
duration = 2.0
output_dt = 0.05
"""

GJM_RUN = """\
[model]
builtin = "paper-planar3"

[initial]
q = [-1.3, 2.9, 2.6]

[strategy]
kind = "gjm"
target = [1.5, -1.0]
duration = 2.0
settle_time = 0.0

[simulation]
duration = 2.0
output_dt = 0.05
"""

SPATIAL_RUN = """\
[model]
builtin = "satellite-7dof"

[initial]
q = [0.0, 0.5, 0.0, 1.0, 0.0, 0.5, 0.0]

[strategy]
kind = "joint-trajectory"
profile = "cycloidal"
q_final = [0.8, 1.0, 0.5, 1.5, -0.5, 0.2, 0.3]
duration = 1.0
tracking = "prescribed"

[simulation]
duration = 1.0
output_dt = 0.05
"""

#: Frames of a 2 s run at the default 15 fps and speed 1: ceil(2 * 15) + 1.
FRAMES_2S = 31


def run_cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def make_run(folder, text, name):
    scenario = folder / f"{name}.toml"
    scenario.write_text(text)
    out = folder / name
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) in (0, 1)
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("runs")
    return {
        "joint": make_run(folder, JOINT_RUN, "joint"),
        "gjm": make_run(folder, GJM_RUN, "gjm"),
    }


@pytest.fixture
def joint_run(runs, tmp_path):
    """A private copy of the joint-trajectory run (tests write into it)."""
    return shutil.copytree(runs["joint"], tmp_path / "joint")


def frames_of(path):
    with Image.open(path) as im:
        assert im.format == "GIF"
        frames = []
        for k in range(im.n_frames):
            im.seek(k)
            frames.append(im.convert("RGB"))
        return frames


def leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


# ---------------------------------------------------------------------- load_run
def test_load_run_rebuilds_the_result(runs):
    loaded = load_run(runs["joint"])
    frame = pd.read_csv(runs["joint"] / "trajectory.csv")
    metrics = json.loads((runs["joint"] / "metrics.json").read_text())
    r = loaded.result
    assert loaded.model.name == "paper-planar3" and loaded.strategy == "joint-trajectory"
    assert loaded.warnings == ()
    assert len(r) == len(frame) == 41
    np.testing.assert_allclose(r.q, frame[["q1", "q2", "q3"]].to_numpy(), rtol=1e-10)
    # recomputed with the model, the derived series agree with what the run wrote
    np.testing.assert_allclose(r.ee_position, frame[["ee_x", "ee_y", "ee_z"]], atol=1e-9)
    np.testing.assert_allclose(r.base_yaw, frame["base_yaw"], atol=1e-9)
    assert r.series["q_ref"].shape == (41, 3)
    assert r.status == metrics["status"]
    assert r.metrics["base_attitude_change_rad"] == pytest.approx(
        metrics["base_attitude_change_rad"]
    )


def test_load_run_warns_when_the_model_changed(joint_run):
    path = joint_run / "trajectory.csv"
    frame = pd.read_csv(path)
    frame["ee_x"] += 0.1
    frame.to_csv(path, index=False)
    assert any("model" in w for w in load_run(joint_run).warnings)


# ---------------------------------------------------------------------- timing
def test_frame_count_and_durations():
    assert frame_count(2.0) == FRAMES_2S
    assert frame_count(2.0, fps=10, speed=2.0) == 11
    assert frame_count(20.0, max_frames=100) == 100
    assert frame_count(0.0) == 1
    d = frame_durations_ms(31, 2.0, hold=1.0)
    assert len(d) == 31 and all(x % 10 == 0 and x > 0 for x in d)
    assert sum(d[:-1]) == 2000 and d[-1] == 1000


# ---------------------------------------------------------------------- animate
def test_animate_writes_a_gif_with_the_expected_frames(capsys, joint_run):
    code, out, err = run_cli(capsys, "animate", joint_run, "--format", "gif")
    assert code == 0, err
    gif = joint_run / "animation.gif"
    assert f"animation: {gif}" in out and f"{FRAMES_2S} frames" in out
    frames = frames_of(gif)
    assert len(frames) == FRAMES_2S
    assert ImageChops.difference(frames[0], frames[-1]).getbbox() is not None
    with Image.open(gif) as im:
        assert im.info.get("loop") == 0
    assert gif.stat().st_size < 2_000_000
    assert leftovers(joint_run) == []


def test_animate_options(capsys, joint_run):
    code, out, err = run_cli(capsys, "animate", joint_run, "--format", "gif", "--fps", "5",
                             "--max-frames", "8", "--base-size", "0.6", "--quiet")
    assert code == 0, err
    assert out == "" and err == ""
    assert len(frames_of(joint_run / "animation.gif")) == 8
    code, _, err = run_cli(capsys, "animate", joint_run, "--format", "gif", "--speed", "4",
                           "-q")
    assert code == 0, err
    assert len(frames_of(joint_run / "animation.gif")) == frame_count(2.0, speed=4)


def test_animate_vs_renders_two_runs_side_by_side(capsys, joint_run, runs):
    code, out, err = run_cli(capsys, "animate", joint_run, "--vs", runs["gjm"],
                             "--format", "gif")
    assert code == 0, err
    both = joint_run / f"animation-vs-{runs['gjm'].name}.gif"
    frames = frames_of(both)
    assert len(frames) == FRAMES_2S  # both runs last 2 s
    run_cli(capsys, "animate", joint_run, "--format", "gif", "-q")
    single = frames_of(joint_run / "animation.gif")[0]
    assert frames[0].width > 1.5 * single.width
    assert frames[0].height == single.height


def test_run_animate(capsys, tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text(JOINT_RUN)
    out_dir = tmp_path / "out"
    code, out, err = run_cli(capsys, "run", scenario, "--out", out_dir, "--animate")
    assert code == 0, err
    assert "animation:" in out
    assert len(frames_of(out_dir / "animation.gif")) == FRAMES_2S


def test_spatial_run_is_drawn_in_3d(tmp_path):
    out = make_run(tmp_path, SPATIAL_RUN, "spatial")
    loaded = load_run(out)
    saved = save_animation(loaded.result, out / "a.gif", max_frames=6)
    frames = frames_of(saved.files[0])
    assert len(frames) == 6
    assert ImageChops.difference(frames[0], frames[-1]).getbbox() is not None


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg is not on PATH")
def test_animate_mp4(capsys, joint_run):
    code, out, err = run_cli(capsys, "animate", joint_run, "--format", "mp4", "--max-frames", "10")
    assert code == 0, err
    mp4 = joint_run / "animation.mp4"
    assert mp4.stat().st_size > 0
    assert mp4.read_bytes()[4:8] == b"ftyp"


# ---------------------------------------------------------------------- errors
def assert_one_line_error(code, out, err, fragment):
    assert code == 2
    assert out == ""
    assert err.startswith("reactionless: error: ") and err.count("\n") == 1
    assert fragment in err


def test_missing_directory(capsys, tmp_path):
    assert_one_line_error(*run_cli(capsys, "animate", tmp_path / "nope"), "no such run directory")


@pytest.mark.parametrize("name", ["trajectory.csv", "metrics.json", "scenario.resolved.toml"])
def test_missing_file(capsys, joint_run, name):
    (joint_run / name).unlink()
    assert_one_line_error(*run_cli(capsys, "animate", joint_run), name)
    assert not any(p.name.startswith(("animation", ".")) for p in joint_run.iterdir())


@pytest.mark.parametrize(
    "content, fragment",
    [
        ("", "empty"),
        ('t,base_x\n"1,2\n', "trajectory.csv"),
        ("t,base_x\n0,0\n", "missing columns"),
        ("TRUNCATED", "not a finite number"),
    ],
)
def test_broken_csv(capsys, joint_run, content, fragment):
    path = joint_run / "trajectory.csv"
    if content == "TRUNCATED":
        content = path.read_text()[:1500]
    path.write_text(content)
    assert_one_line_error(*run_cli(capsys, "animate", joint_run, "--format", "gif"), fragment)
    assert not any(p.name.startswith(("animation", ".")) for p in joint_run.iterdir())


def test_broken_metrics(capsys, joint_run):
    (joint_run / "metrics.json").write_text("{not json")
    assert_one_line_error(*run_cli(capsys, "animate", joint_run), "metrics.json")


def test_mp4_without_ffmpeg(capsys, joint_run, monkeypatch):
    monkeypatch.setenv("PATH", "")
    assert_one_line_error(*run_cli(capsys, "animate", joint_run, "--format", "mp4"), "ffmpeg")
    assert not any(p.name.startswith(("animation", ".")) for p in joint_run.iterdir())
    # auto falls back to a GIF alone
    code, _, err = run_cli(capsys, "animate", joint_run, "--max-frames", "3", "-q")
    assert code == 0, err
    assert sorted(p.name for p in joint_run.iterdir() if p.name.startswith("anim")) == [
        "animation.gif"
    ]


@pytest.mark.parametrize("option", [["--fps", "0"], ["--speed", "-1"], ["--max-frames", "0"]])
def test_bad_options(capsys, joint_run, option):
    assert_one_line_error(*run_cli(capsys, "animate", joint_run, *option),
                          option[0][2:].replace("-", "_"))


def test_failure_while_rendering_leaves_no_file(capsys, joint_run, monkeypatch):
    from reactionless.plots import animation

    calls = {"n": 0}
    real = animation._to_palette

    def flaky(rgb, palette):
        calls["n"] += 1
        if calls["n"] > 5:
            raise OSError(28, "No space left on device")
        return real(rgb, palette)

    monkeypatch.setattr(animation, "_to_palette", flaky)
    code, out, err = run_cli(capsys, "animate", joint_run, "--format", "gif")
    assert_one_line_error(code, out, err, "No space left")
    assert not any(p.name.startswith(("animation", ".")) for p in joint_run.iterdir())


def test_an_earlier_animation_survives_a_failure(capsys, joint_run):
    assert main(["animate", str(joint_run), "--format", "gif", "-q"]) == 0
    before = (joint_run / "animation.gif").read_bytes()
    assert_one_line_error(
        *run_cli(capsys, "animate", joint_run, "--format", "gif", "--fps", "-2"), "fps"
    )
    assert (joint_run / "animation.gif").read_bytes() == before


def test_progress_bar_only_on_a_terminal_and_not_quiet(capsys, joint_run, monkeypatch):
    from reactionless import cli

    code, _, err = run_cli(capsys, "animate", joint_run, "--format", "gif", "--max-frames", "4")
    assert code == 0 and err == ""  # stderr is not a terminal here
    monkeypatch.setattr(cli, "_stderr_is_terminal", lambda: True)
    code, _, err = run_cli(capsys, "animate", joint_run, "--format", "gif", "--max-frames", "4")
    assert code == 0
    assert "animate" in err and "%" in err
    code, out, err = run_cli(capsys, "animate", joint_run, "--format", "gif", "--max-frames",
                             "4", "--quiet")
    assert code == 0 and out == "" and err == ""
