"""Campaigns: independent scenarios on a process pool, one sub-directory each, an index.

* three short scenarios, one of them bad (an unreachable target): two run, the bad one is
  recorded with its one-line error, and the index (JSON and CSV) lists all three;
* the outputs of a parallel campaign equal those of the same scenarios run one after the
  other (same trajectory files), so spreading runs over cores never changes results;
* ``reactionless campaign`` from the command line: exit code 1 when a scenario failed,
  the summary, and refusal of a bad ``--workers`` before any work.
"""

import csv
import json

import pytest

from reactionless.cli import main
from reactionless.experiments import run_campaign
from reactionless.scenario import Scenario

GOOD = """
[model]
builtin = "paper-planar3"
[initial]
q = [0.3803, -0.6198, 1.2867]
[strategy]
kind = "joint-trajectory"
q_final = [{q1}, -1.0, 1.0]
duration = 1.0
[simulation]
duration = 1.5
output_dt = 0.05
"""

UNREACHABLE = """
[model]
builtin = "paper-planar3"
[initial]
q = [-1.3, 2.9, 2.6]
[strategy]
kind = "gjm"
target = [40.0, 0.0]
duration = 1.0
"""


@pytest.fixture
def scenario_files(tmp_path):
    files = []
    for name, text in (("slow_turn", GOOD.format(q1=0.0)), ("far", UNREACHABLE),
                       ("fast_turn", GOOD.format(q1=-0.5))):
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        files.append(path)
    return files


def test_a_campaign_records_every_scenario_and_goes_on_after_a_failure(scenario_files,
                                                                        tmp_path):
    out = tmp_path / "campaign"
    done = run_campaign(scenario_files, out, workers=2)
    assert done.workers == 2
    assert [e.name for e in done.entries] == ["slow_turn", "far", "fast_turn"]
    good = [e for e in done.entries if e.ok]
    assert [e.name for e in good] == ["slow_turn", "fast_turn"]
    assert all(e.status == "completed" for e in good)
    bad = done.entries[1]
    assert not bad.ok and bad.status == "error" and "beyond the arm's reach" in bad.error
    assert [e.name for e in done.failures] == ["far"]
    for e in good:
        folder = out / e.name
        assert {p.name for p in folder.iterdir()} >= {"trajectory.csv", "metrics.json",
                                                       "scenario.resolved.toml"}
        assert json.loads((folder / "metrics.json").read_text())["status"] == "completed"
        assert e.metrics["duration_s"] == pytest.approx(1.5)
    assert not (out / "far").exists()
    index = json.loads((out / "index.json").read_text())
    assert (index["count"], index["ok"], index["failed"], index["workers"]) == (3, 2, 1, 2)
    assert [s["name"] for s in index["scenarios"]] == ["slow_turn", "far", "fast_turn"]
    assert index["scenarios"][1]["error"] == bad.error
    with (out / "index.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["name"], r["ok"], r["status"]) for r in rows] == [
        ("slow_turn", "True", "completed"), ("far", "False", "error"),
        ("fast_turn", "True", "completed")]
    assert rows[1]["error"] == bad.error


def test_parallel_outputs_equal_serial_outputs(scenario_files, tmp_path):
    files = [scenario_files[0], scenario_files[2]]
    serial = run_campaign(files, tmp_path / "serial", workers=1)
    parallel = run_campaign(files, tmp_path / "parallel", workers=2)
    assert serial.workers == 1 and parallel.workers == 2
    for e in serial.entries:
        a = (tmp_path / "serial" / e.name / "trajectory.csv").read_bytes()
        b = (tmp_path / "parallel" / e.name / "trajectory.csv").read_bytes()
        assert a == b


def test_scenario_objects_and_repeated_names(tmp_path, scenario_files):
    scenario = Scenario.from_toml(scenario_files[0])
    done = run_campaign([scenario, scenario_files[0], scenario_files[0]], tmp_path / "c",
                        workers=1)
    assert [e.name for e in done.entries][1:] == ["slow_turn", "slow_turn-2"]
    assert all(e.ok for e in done.entries)


def test_the_campaign_command(scenario_files, tmp_path, capsys):
    out = tmp_path / "cli"
    code = main(["campaign", *map(str, scenario_files), "--out", str(out), "--workers", "2"])
    printed = capsys.readouterr().out
    assert code == 1  # one scenario failed
    assert "3 scenarios on 2 processes" in printed and "1 failed" in printed
    assert (out / "index.json").is_file() and (out / "fast_turn" / "trajectory.csv").is_file()
    code = main(["campaign", str(scenario_files[0]), "--out", str(tmp_path / "x"),
                 "--workers", "0"])
    assert code == 2
    assert "--workers must be at least 1" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
