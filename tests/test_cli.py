"""The ``reactionless`` command: run, models, and one clear line for every bad input."""

import json
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import tomli_w

from reactionless import cli
from reactionless.cli import main
from reactionless.model import planar_chain_urdf
from reactionless.scenario import Scenario

REQUIRED_COLUMNS = [
    "t", "base_x", "base_y", "base_z", "base_qx", "base_qy", "base_qz", "base_qw",
    "base_yaw", "base_wx", "base_wy", "base_wz", "q1", "q2", "q3", "qd1", "qd2", "qd3",
    "tau1", "tau2", "tau3", "ee_x", "ee_y", "ee_z", "Lx", "Ly", "Lz",
]
REQUIRED_KEYS = [
    "status", "duration_s", "base_attitude_change_rad", "max_base_angular_velocity_rad_s",
    "max_abs_torque_nm", "momentum_drift_rel", "sim_wall_time_s", "settings", "versions",
]

GOOD = """\
[model]
builtin = "paper-planar3"

[initial]
q = [0.3803, -0.6198, 1.2867]

[strategy]
kind = "joint-trajectory"
profile = "cycloidal"
q_final = [-1.5708, -1.5708, -1.5708]
duration = 1.0
tracking = "pd"

[control]
kp = 49.0
kd = 14.0

[simulation]
duration = 1.0
output_dt = 0.05
"""

URDF_MODEL = """\
[model]
urdf = "arm.urdf"
kind = "planar"
base_link = "base"
end_effector = "ee"
"""


def scenario(folder: Path, text: str = GOOD, name: str = "scenario.toml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def with_model(model_table: str) -> str:
    return model_table + GOOD.split("\n\n", 1)[1]


def run_cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


# ---------------------------------------------------------------------- run
def test_run_writes_outputs_and_one_summary_line(tmp_path, capsys):
    out_dir = tmp_path / "out"
    code, out, err = run_cli(capsys, "run", scenario(tmp_path), "--out", out_dir)
    assert code == 0, err
    assert err == ""  # stderr is not a terminal: no progress bar
    lines = out.splitlines()
    assert len(lines) == 1 and lines[0].startswith("completed:") and str(out_dir) in lines[0]
    assert sorted(p.name for p in out_dir.iterdir()) == [
        "metrics.json", "scenario.resolved.toml", "trajectory.csv",
    ]
    header = (out_dir / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert [c for c in REQUIRED_COLUMNS if c not in header] == []
    metrics = json.loads((out_dir / "metrics.json").read_text())
    assert [k for k in REQUIRED_KEYS if k not in metrics] == []
    assert metrics["status"] == "completed"
    assert metrics["settings"]["control"] == {"law": "pd", "kp": 49.0, "kd": 14.0}
    assert "reactionless" in metrics["versions"] and "pinocchio" in metrics["versions"]


def test_resolved_scenario_reruns_to_identical_metrics(tmp_path, capsys):
    first, second = tmp_path / "first", tmp_path / "second"
    assert run_cli(capsys, "run", scenario(tmp_path), "--out", first)[0] == 0
    resolved = first / "scenario.resolved.toml"
    assert run_cli(capsys, "run", resolved, "--out", second)[0] == 0
    a = json.loads((first / "metrics.json").read_text())
    b = json.loads((second / "metrics.json").read_text())
    for doc in (a, b):
        doc.pop("sim_wall_time_s")
        doc.pop("wall_time_s")
        doc["settings"].pop("scenario_source")
    assert a == b
    assert (first / "trajectory.csv").read_text() == (second / "trajectory.csv").read_text()
    assert tomllib.loads(resolved.read_text()) == tomllib.loads(
        (second / "scenario.resolved.toml").read_text()
    )


def test_run_from_urdf_scenario(tmp_path, capsys):
    (tmp_path / "arm.urdf").write_text(planar_chain_urdf(3))
    path = scenario(tmp_path, with_model(URDF_MODEL))
    code, _, err = run_cli(capsys, "run", path, "--out", tmp_path / "out", "--quiet")
    assert code == 0, err
    resolved = tomllib.loads((tmp_path / "out" / "scenario.resolved.toml").read_text())
    assert resolved["model"]["urdf"] == "model.urdf"  # the run folder's own copy
    assert (tmp_path / "out" / "model.urdf").read_text() == (tmp_path / "arm.urdf").read_text()


def test_quiet_prints_nothing(tmp_path, capsys):
    code, out, err = run_cli(capsys, "run", scenario(tmp_path), "--out", tmp_path / "o", "-q")
    assert (code, out, err) == (0, "", "")


def test_verbose_logs_planner_decisions(tmp_path, capsys):
    code, out, err = run_cli(capsys, "run", scenario(tmp_path), "--out", tmp_path / "o", "-v")
    assert code == 0
    lines = err.splitlines()
    assert lines and all(line.startswith("reactionless: ") for line in lines)
    assert any("strategy joint-trajectory" in line for line in lines)


def test_progress_bar_on_a_terminal(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cli, "_stderr_is_terminal", lambda: True)
    code, _, err = run_cli(capsys, "run", scenario(tmp_path), "--out", tmp_path / "o")
    assert code == 0 and "%|" in err
    code, _, err = run_cli(capsys, "run", scenario(tmp_path), "--out", tmp_path / "o", "-q")
    assert code == 0 and err == ""


def test_rerun_into_the_same_directory_replaces_it(tmp_path, capsys):
    path = scenario(tmp_path)
    assert run_cli(capsys, "run", path, "--out", tmp_path / "o")[0] == 0
    assert run_cli(capsys, "run", path, "--out", tmp_path / "o")[0] == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o", "scenario.toml"]


def test_failed_run_exits_1_and_keeps_outputs(tmp_path, capsys, monkeypatch):
    real_run = Scenario.run

    def failing(self, **kw):
        return real_run(self, **kw).with_(status="failed", message="integrator gave up")

    monkeypatch.setattr(Scenario, "run", failing)
    code, out, _ = run_cli(capsys, "run", scenario(tmp_path), "--out", tmp_path / "o")
    assert code == 1 and out.startswith("failed:")
    assert json.loads((tmp_path / "o" / "metrics.json").read_text())["status"] == "failed"


# ---------------------------------------------------------------------- bad input
def edited(old: str, new: str, text: str = GOOD) -> str:
    assert old in text
    return text.replace(old, new, 1)


def _bad_cases():
    """Case name -> (files to write, text the one error line must contain)."""
    arm = planar_chain_urdf(3)
    urdf_scenario = with_model(URDF_MODEL)
    no_strategy = GOOD.split("[strategy]")[0] + "[simulation]\nduration = 1.0\n"
    cases = {
        "malformed toml": (edited("[initial]", "[initial"), "not valid TOML"),
        "missing strategy": (no_strategy, "strategy: missing section [strategy]"),
        "unknown key": (GOOD + "colour = 'red'\n", "simulation.colour: unknown key"),
        "unknown model": (
            edited("paper-planar3", "paper-planar9"),
            "model.builtin: unknown model 'paper-planar9'",
        ),
        "urdf missing": (urdf_scenario, "model.urdf: file not found"),
        "urdf does not parse": (
            (urdf_scenario, "<robot><link name='a'>"),
            "model.urdf: arm.urdf: not valid XML",
        ),
        "urdf lacks end-effector": (
            (edited('"ee"', '"tool0"', urdf_scenario), arm),
            "model.end_effector: arm.urdf: end-effector 'tool0' not found",
        ),
        "urdf lacks base link": (
            (edited('"base"', '"bus"', urdf_scenario), arm),
            "model.base_link: arm.urdf: base link 'bus' not found",
        ),
        "wrong-size q": (
            edited("q = [0.3803, -0.6198, 1.2867]", "q = [0.3803, -0.6198]"),
            "initial.q: expected 3 numbers, got 2",
        ),
        "wrong-size q_final": (
            edited("q_final = [-1.5708, -1.5708, ", "q_final = ["),
            "strategy.q_final: expected 3 numbers",
        ),
        "nan in q": (edited("-0.6198", "nan"), "initial.q[1]: nan is not allowed"),
        "negative duration": (
            edited("duration = 1.0\noutput_dt", "duration = -1.0\noutput_dt"),
            "simulation.duration: input should be greater than 0",
        ),
        "negative strategy duration": (
            edited("duration = 1.0\ntracking", "duration = -1.0\ntracking"),
            "strategy.duration:",
        ),
        "unknown strategy": (
            edited('"joint-trajectory"', '"warp"'),
            "strategy.kind: unknown strategy 'warp'",
        ),
        "scenario file missing": (None, "scenario file not found"),
    }
    out = {}
    for name, (files, expected) in cases.items():
        if files is None:
            files = {}
        elif isinstance(files, tuple):
            files = {"scenario.toml": files[0], "arm.urdf": files[1]}
        else:
            files = {"scenario.toml": files}
        out[name] = (files, f"scenario.toml: {expected}")
    return out


BAD_CASES = _bad_cases()


@pytest.mark.parametrize("case", list(BAD_CASES), ids=list(BAD_CASES))
def test_bad_input_is_one_line_exit_2_and_no_output(case, tmp_path, capsys, monkeypatch):
    files, expected = BAD_CASES[case]
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    monkeypatch.chdir(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    code, out, err = run_cli(capsys, "run", "scenario.toml", "--out", "out")
    assert code == 2
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("reactionless: error: ")
    assert expected in lines[0], lines[0]
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no (partial) output


def test_out_dir_with_other_content_is_refused_before_running(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("keep")
    code, out, err = run_cli(capsys, "run", scenario(tmp_path), "--out", tmp_path)
    assert code == 2 and len(err.splitlines()) == 1 and "not an earlier output" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "scenario.toml"]


@pytest.mark.parametrize(
    "argv, expected",
    [
        ([], "the following arguments are required: COMMAND"),
        (["run", "s.toml"], "the following arguments are required: --out"),
        (["fly"], "invalid choice: 'fly'"),
        (["run", "s.toml", "--out", "o", "--fast"], "unrecognized arguments: --fast"),
    ],
)
def test_usage_errors_are_one_line(argv, expected, capsys):
    code, out, err = run_cli(capsys, *argv)
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1 and err.startswith("reactionless: error: ")
    assert expected in err


def test_help_and_version(capsys):
    code, out, _ = run_cli(capsys, "--version")
    assert code == 0 and out.startswith("reactionless ")
    code, out, _ = run_cli(capsys, "run", "--help")
    assert code == 0 and "--out DIR" in out


# ---------------------------------------------------------------------- models
def test_models_table(capsys):
    code, out, err = run_cli(capsys, "models")
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert lines[0].split() == ["NAME", "KIND", "N", "M", "DOR", "DESCRIPTION"]
    planar = next(line for line in lines if line.startswith("paper-planar3"))
    assert planar.split()[1:5] == ["planar", "3", "1", "2"]


def test_models_json(capsys):
    code, out, _ = run_cli(capsys, "models", "--json")
    assert code == 0
    rows = {row["name"]: row for row in json.loads(out)}
    assert rows["paper-planar3"]["n"] == 3 and rows["paper-planar3"]["dor"] == 2
    assert rows["satellite-7dof"] == {**rows["satellite-7dof"], "kind": "spatial", "n": 7,
                                      "m": 3, "dor": 4}


# ---------------------------------------------------------------------- installed command
def _installed_command() -> str:
    local = Path(sys.executable).parent / "reactionless"
    found = str(local) if local.is_file() else shutil.which("reactionless")
    assert found, "the reactionless console script is not installed"
    return found


def test_installed_command(tmp_path):
    exe = _installed_command()
    good = subprocess.run(
        [exe, "run", str(scenario(tmp_path)), "--out", str(tmp_path / "out")],
        capture_output=True, text=True, timeout=120,
    )
    assert good.returncode == 0, good.stderr
    assert good.stderr == ""  # piped: no progress bar
    assert (tmp_path / "out" / "metrics.json").is_file()
    bad_path = tmp_path / "bad.toml"
    bad_path.write_text(tomli_w.dumps({"model": {"builtin": "nope"}}))
    bad = subprocess.run(
        [exe, "run", str(bad_path), "--out", str(tmp_path / "bad")],
        capture_output=True, text=True, timeout=120,
    )
    assert bad.returncode == 2
    assert bad.stderr.count("\n") == 1 and "Traceback" not in bad.stderr
    assert bad.stderr.startswith("reactionless: error: ")
    assert not (tmp_path / "bad").exists()


# ---------------------------------------------------------------------- start-up
def test_commands_load_their_modules_with_the_collector_paused(monkeypatch, capsys):
    import gc

    loaded, states = [], []
    real_import = cli.importlib.import_module

    def spy(name):
        loaded.append(name)
        states.append(gc.isenabled())
        return real_import(name)

    monkeypatch.setattr(cli.importlib, "import_module", spy)
    frozen = gc.get_freeze_count()
    assert main(["inspect", "paper-planar3", "--json"], freeze=False) == 0
    assert json.loads(capsys.readouterr().out)
    assert loaded == ["reactionless.inspection"] and states == [False]
    assert gc.isenabled()
    assert gc.get_freeze_count() <= frozen  # freeze=False: nothing more frozen


def test_main_freezes_whoever_calls_it(monkeypatch, capsys):
    """The console script calls ``main()``, a test ``main(argv)``: the same gc handling."""
    calls = []
    monkeypatch.setattr(cli, "load_modules", lambda names, *, freeze: calls.append(freeze))
    monkeypatch.setattr(sys, "argv", ["reactionless", "models", "--json"])
    assert main() == 0
    assert main(["models", "--json"]) == 0
    assert main(["models", "--json"], freeze=False) == 0
    capsys.readouterr()
    assert calls == [True, True, False]


def test_load_modules_freezes_only_when_asked():
    import gc

    assert gc.isenabled()
    frozen = gc.get_freeze_count()
    cli.load_modules(["json"])
    assert gc.isenabled() and gc.get_freeze_count() <= frozen  # (frozen objects may die)
    try:
        cli.load_modules(["json"], freeze=True)
        assert gc.isenabled() and gc.get_freeze_count() > frozen
    finally:
        gc.unfreeze()


def test_the_command_line_imports_nothing_heavy_before_a_command_runs():
    code = ("import sys, reactionless.cli; "
            "print(sorted(m for m in ('scipy', 'matplotlib', 'pydantic') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"
