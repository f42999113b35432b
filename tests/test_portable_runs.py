"""Run folders travel: their own model.urdf, a relative path to it, the user's files kept."""

import shutil
import tomllib
from pathlib import Path

import pytest

from reactionless.cli import main
from reactionless.errors import ScenarioError
from reactionless.scenario import Scenario

EXAMPLES = Path(__file__).parents[1] / "examples" / "scenarios"


def _urdf_scenario(folder: Path) -> Path:
    """The planar URDF example, shortened to 1 s, with its URDF beside it in ``folder``."""
    shutil.copy(EXAMPLES / "planar_arm.urdf", folder / "planar_arm.urdf")
    text = (EXAMPLES / "urdf_planar_arm.toml").read_text()
    text = text.replace("duration = 8.0", "duration = 1.0").replace("duration = 10.0",
                                                                    "duration = 1.0")
    path = folder / "arm.toml"
    path.write_text(text)
    return path


def test_a_moved_run_folder_runs_again(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    assert main(["run", str(_urdf_scenario(src)), "--out", str(tmp_path / "run"), "-q"]) == 0
    run = tmp_path / "run"
    assert (run / "model.urdf").read_text() == (src / "planar_arm.urdf").read_text()
    resolved = tomllib.loads((run / "scenario.resolved.toml").read_text())
    assert resolved["model"]["urdf"] == "model.urdf"
    shutil.rmtree(src)  # the original URDF is gone ...
    moved = tmp_path / "elsewhere" / "copied-run"
    shutil.move(run, moved)  # ... and the folder moved
    again = tmp_path / "again"
    assert main(["run", str(moved / "scenario.resolved.toml"), "--out", str(again), "-q"]) == 0
    assert (again / "trajectory.csv").read_text() == (moved / "trajectory.csv").read_text()
    assert tomllib.loads((again / "scenario.resolved.toml").read_text())["model"]["urdf"] == \
        "model.urdf"


def test_a_builtin_run_folder_has_no_model_file(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text((EXAMPLES / "paper_joint_trajectory_pd.toml").read_text()
                    .replace("duration = 20.0", "duration = 0.5"))
    assert main(["run", str(path), "--out", str(tmp_path / "run"), "-q"]) == 0
    assert not (tmp_path / "run" / "model.urdf").exists()


def test_the_panda_examples_missing_urdf_names_the_script(tmp_path):
    shutil.copy(EXAMPLES / "panda_on_satellite.toml", tmp_path / "panda.toml")
    with pytest.raises(ScenarioError, match="python examples/mount_published_arm.py writes it"):
        Scenario.from_toml(tmp_path / "panda.toml")


def test_a_run_folder_with_the_users_files_is_kept_unless_force(tmp_path, capsys):
    scenario = _urdf_scenario(tmp_path)
    out = tmp_path / "run"
    assert main(["run", str(scenario), "--out", str(out), "-q"]) == 0
    assert main(["run", str(scenario), "--out", str(out), "-q"]) == 0  # its own files only
    (out / "notes.txt").write_text("keep me")
    capsys.readouterr()
    assert main(["run", str(scenario), "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds files a run did not write (notes.txt)" in err
    assert "--force" in err
    assert (out / "notes.txt").read_text() == "keep me"
    assert main(["run", str(scenario), "--out", str(out), "-q", "--force"]) == 0
    assert not (out / "notes.txt").exists()
    assert (out / "metrics.json").is_file()
