"""The scripts in examples/ run as a user runs them, and write what they promise.

Each is run with :func:`runpy.run_path` as ``__main__`` with a temporary output folder as
its argument, as ``python examples/NAME.py OUT_DIR`` would.
"""

import json
import runpy
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def run_example(name: str, out: Path, monkeypatch, capsys) -> str:
    script = EXAMPLES / name
    monkeypatch.setattr(sys, "argv", [str(script), str(out)])
    with pytest.raises(SystemExit) as stop:
        runpy.run_path(str(script), run_name="__main__")
    assert stop.value.code == 0
    return capsys.readouterr().out


def assert_png(path: Path) -> None:
    assert path.is_file(), path
    assert path.read_bytes().startswith(PNG_SIGNATURE), path


def test_paper_from_api(tmp_path, monkeypatch, capsys):
    out = tmp_path / "paper"
    text = run_example("paper_from_api.py", out, monkeypatch, capsys)
    assert_png(out / "hybrid_vs_gjm.png")
    assert_png(out / "hybrid_path.png")
    metrics = json.loads((out / "metrics.json").read_text())
    hybrid, gjm = metrics["hybrid"], metrics["gjm"]
    # the paper's claims 3 and 4: both capture, the hybrid barely turns the base
    assert hybrid["captured"] and gjm["captured"]
    assert gjm["base_attitude_change_rad"] > 10 * hybrid["base_attitude_change_rad"]
    assert "base attitude change [deg]" in text and "GJM turns the base" in text


def test_own_urdf_arm(tmp_path, monkeypatch, capsys):
    out = tmp_path / "urdf"
    text = run_example("own_urdf_arm.py", out, monkeypatch, capsys)
    assert_png(out / "task_space_overview.png")
    assert_png(out / "task_space_vs_gjm.png")
    summary = json.loads((out / "metrics.json").read_text())
    assert summary["model"] == {"name": "planar_arm.urdf", "n": 3, "m": 1,
                                "degree_of_redundancy": 2}
    assert len(summary["start"]["H_bm"]) == 1 and len(summary["start"]["H_bm"][0]) == 3
    assert len(summary["start"]["J_g"]) == 3
    runs = summary["runs"]
    assert runs["task_space"]["captured"]
    assert runs["gjm"]["base_attitude_change_rad"] > 50 * runs["task_space"][
        "base_attitude_change_rad"]
    for shown in ("H~bm (eq. 3)", "J_g (eq. 4)", "reaction null space", "singularity index"):
        assert shown in text


def test_compare_strategies(tmp_path, monkeypatch, capsys):
    out = tmp_path / "compare"
    text = run_example("compare_strategies.py", out, monkeypatch, capsys)
    assert_png(out / "comparison.png")
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics) == {"hdc", "task_space", "hybrid", "gjm"}
    for key in metrics:
        assert key in text
    # the reactionless strategies turn the base far less than GJM
    turn = {k: m["base_attitude_change_rad"] for k, m in metrics.items()}
    assert turn["gjm"] > 5 * max(turn["task_space"], turn["hybrid"], turn["hdc"])


def test_examples_default_to_results_examples():
    for name in ("paper_from_api.py", "own_urdf_arm.py", "compare_strategies.py"):
        namespace = runpy.run_path(str(EXAMPLES / name), run_name="example")
        assert namespace["DEFAULT_OUT"] == Path("results/examples") / name.removesuffix(".py")
