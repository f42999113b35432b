"""Sweeps: generated scenarios, chunked runs on a local pool or a real Dask cluster,
resumable after SIGKILL, one Parquet table, and the sweep report."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import reactionless
import reactionless.scenario.sweep as sweep_module
from reactionless.cli import main
from reactionless.errors import ScenarioError
from reactionless.experiments.sweep import RESULTS_FILE, run_sweep
from reactionless.scenario import Scenario
from reactionless.scenario.sweep import SWEEP_RESOLVED_FILE, Sweep

SRC = str(Path(reactionless.__file__).resolve().parents[1])
EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "sweeps" / "capture_workspace.toml"

#: 200 tiny runs of the paper robot: a 0.2 s prescribed joint trajectory each (two RK4
#: steps, ~10 ms). A grid axis (10 values) times 20 samples of a normal axis (spawn_key
#: seeding) and a Sobol axis; 40 chunks of 5 runs.
SWEEP = """\
name = "tiny"
seed = 20261216
samples = 20
chunk_runs = 5

[scenario.model]
builtin = "paper-planar3"
[scenario.initial]
q = [-1.3, 2.9, 2.6]
[scenario.strategy]
kind = "joint-trajectory"
q_final = [-1.2, 2.8, 2.5]
duration = 0.2
tracking = "prescribed"
[scenario.simulation]
duration = 0.2
output_dt = 0.1
integrator = "rk4"
step = 0.1

[[axis]]
key = "strategy.q_final[0]"
values = [-1.4, -1.3, -1.2, -1.1, -1.0, -0.9, -0.8, -0.7, -0.6, -0.5]
[[axis]]
key = "initial.q[1]"
distribution = "normal"
mean = 2.9
std = 0.1
[[axis]]
key = "strategy.duration"
distribution = "sobol"
low = 0.1
high = 0.2
"""

#: Wall times differ between runs; everything else must not.
TIMES = ["wall_time_s", "sim_wall_time_s"]


def write(folder: Path, text: str, name: str = "sweep.toml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def cli(*argv) -> int:
    return main([str(a) for a in argv], freeze=False)


def rows(folder: Path) -> pd.DataFrame:
    return pd.read_parquet(folder / RESULTS_FILE).drop(columns=TIMES)


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    """The reference: the 200-run sweep with one worker (in this process)."""
    folder = tmp_path_factory.mktemp("sweep")
    out = folder / "local"
    assert cli("sweep", write(folder, SWEEP), "--out", out, "--workers", 1, "--quiet") == 0
    return folder, out


# ---------------------------------------------------------------------- the sweep file
def test_runs_follow_the_grid_and_spawn_key_seeding(tmp_path):
    sweep = Sweep.from_toml(write(tmp_path, SWEEP))
    assert sweep.count == 200
    for i in (0, 19, 20, 137, 199):
        v = sweep.values(i)
        assert v["strategy.q_final[0]"] == [-1.4, -1.3, -1.2, -1.1, -1.0, -0.9, -0.8, -0.7,
                                            -0.6, -0.5][i // 20]
        rng = np.random.default_rng(np.random.SeedSequence(20261216, spawn_key=(i,)))
        assert v["initial.q[1]"] == rng.normal(2.9, 0.1)
        assert 0.1 <= v["strategy.duration"] < 0.2
        data = sweep.scenario_dict(i)
        assert data["initial"]["q"] == [-1.3, v["initial.q[1]"], 2.6]
        assert data["strategy"]["q_final"][0] == v["strategy.q_final[0]"]
    # the same Sobol points in every grid cell, spread over [low, high)
    sobol = [sweep.values(i)["strategy.duration"] for i in range(20)]
    assert sobol == [sweep.values(40 + i)["strategy.duration"] for i in range(20)]
    assert len(set(sobol)) == 20
    hist, _ = np.histogram(sobol, bins=4, range=(0.1, 0.2))
    assert hist.min() >= 3


def test_a_table_axis_swaps_the_strategy_and_entries_go_into_the_new_table(tmp_path):
    text = SWEEP.split("[[axis]]")[0].replace("samples = 20\n", "") + """
[[axis]]
key = "strategy.target[1]"
values = [-0.5, 0.5]
[[axis]]
key = "strategy"
values = [{kind = "capture", target = [2.0, 0.0]}, {kind = "gjm", target = [2.0, 0.0]}]
"""
    sweep = Sweep.from_toml(write(tmp_path, text))
    sweep.validate()
    kinds = [(sweep.scenario_dict(i)["strategy"]["kind"],
              sweep.scenario_dict(i)["strategy"]["target"]) for i in range(4)]
    assert kinds == [("capture", [2.0, -0.5]), ("gjm", [2.0, -0.5]),
                     ("capture", [2.0, 0.5]), ("gjm", [2.0, 0.5])]
    assert sweep.columns(1) == {"strategy.target[1]": -0.5, "strategy": "gjm"}


@pytest.mark.parametrize("axis, message", [
    ('key = "strategy.q_final[7]"\nvalues = [1.0]',
     "axis 4 (strategy.q_final[7]): strategy.q_final[7]: the base scenario's "
     "strategy.q_final has 3 entries"),
    ('key = "strategy.qfinal"\nvalues = [1.0]', "axis 4 (strategy.qfinal): run 0"),
    ('key = "simulation.duration"\ndistribution = "uniform"\nlow = -1.0\nhigh = 1.0',
     "axis 4 (simulation.duration): run "),
    ('key = "initial.q"\ndistribution = "normal"\nmean = [0.0, 0.0]\nstd = 0.1',
     "axis 4 (initial.q): run 0"),
    ('key = "initial.q[0]"\ndistribution = "normal"\nmean = 0.0', "std: missing required key"),
    ('key = "speed"\nvalues = [1.0]', "axis 4 (speed): key: must start with a scenario table"),
])
def test_a_bad_axis_is_one_line_naming_it_and_nothing_is_written(tmp_path, capsys, axis,
                                                                 message):
    path = write(tmp_path, SWEEP + "[[axis]]\n" + axis + "\n")
    out = tmp_path / "out"
    assert cli("sweep", path, "--out", out) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("reactionless: error: ")
    assert message in err
    assert not out.exists()


def test_the_example_study_covers_the_reachable_workspace_with_both_strategies():
    sweep = Sweep.from_toml(EXAMPLE)
    sweep.validate()
    assert sweep.count >= 500
    assert sweep.base["initial"]["q"] == [-1.3, 2.9, 2.6]
    assert sweep.base["model"] == {"builtin": "paper-planar3"}
    kinds, targets = set(), set()
    shoulder = np.array([0.5, 0.0])  # joint 1 of paper-planar3, 3 m of links beyond it
    for i in range(sweep.count):
        strategy = sweep.scenario_dict(i)["strategy"]
        kinds.add(strategy["kind"])
        targets.add(tuple(strategy["target"]))
        assert np.linalg.norm(np.array(strategy["target"]) - shoulder) < 3.0
    assert kinds == {"capture", "gjm"}
    assert len(targets) * 2 == sweep.count



def test_the_example_spinning_target_sweep_spans_its_spin_rates_and_drifts():
    sweep = Sweep.from_toml(EXAMPLE.with_name("capture_spinning_target.toml"))
    sweep.validate()
    assert sweep.count == 20
    pairs = set()
    for i in range(sweep.count):
        strategy = sweep.scenario_dict(i)["strategy"]
        assert strategy["kind"] == "capture" and strategy["target_orbit_rate"] > 0
        assert strategy["target_handle"] == [0.15, 0.0]
        pairs.add((strategy["target_spin"][2], strategy["target_velocity"][1]))
        assert strategy["target_spin"][:2] == [0.0, 0.0]
    assert len(pairs) == 20 and max(p[0] for p in pairs) == pytest.approx(np.radians(5), 1e-2)


def test_the_example_hold_sweep_spans_target_masses_and_hold_frequencies():
    sweep = Sweep.from_toml(EXAMPLE.with_name("hold_target_mass.toml"))
    sweep.validate()
    assert sweep.count == 10
    pairs = {(s["target_mass"], s["absorb_frequency"]) for s in
             (sweep.scenario_dict(i)["strategy"] for i in range(sweep.count))}
    assert len(pairs) == 10 and all(s > 0 for pair in pairs for s in pair)
    assert sweep.scenario_dict(0)["strategy"]["absorb_duration"] == 10.0


# ---------------------------------------------------------------------- runs
def test_a_run_that_raises_is_an_error_row(tmp_path, dask_cluster):
    text = """\
seed = 1
chunk_runs = 1
[scenario.model]
builtin = "paper-planar3"
[scenario.initial]
q = [-1.3, 2.9, 2.6]
[scenario.strategy]
kind = "gjm"
target = [2.0, 0.0]
duration = 0.3
[scenario.simulation]
output_dt = 0.1
[[axis]]
key = "strategy.target[0]"
values = [2.0, 9.0]
"""
    sweep = Sweep.from_toml(write(tmp_path, text))
    done = run_sweep(sweep, tmp_path / "out", scheduler=dask_cluster)
    df = pd.read_parquet(tmp_path / "out" / RESULTS_FILE)
    assert df["run_id"].tolist() == [0, 1]
    assert df["status"].tolist()[1] == "error"
    assert "beyond the arm's reach" in df["error"][1]
    assert df["status"][0] != "error" and df["error"][0] == ""
    assert done.errors == 1 and dask_cluster in done.where


def test_a_changed_sweep_is_refused_for_an_existing_folder(local_run, capsys):
    folder, out = local_run
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    changed = write(folder, SWEEP.replace("std = 0.1", "std = 0.2"), "changed.toml")
    assert cli("sweep", changed, "--out", out) == 2
    err = capsys.readouterr().err
    assert "holds another sweep" in err and err.count("\n") == 1
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before
    # its own resolved file is the same sweep: nothing to run again
    assert cli("sweep", out / SWEEP_RESOLVED_FILE, "--out", out, "--quiet") == 0
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.suffix != ".parquet"
            or p.parent.name == "chunks"} == {p: t for p, t in before.items()
                                               if p.name != RESULTS_FILE}


def _tiny(folder: Path, runs: int) -> Sweep:
    """The first ``runs`` grid values of the 200-run sweep, without its random axes."""
    text = SWEEP.split("[[axis]]")[0].replace("samples = 20\n", "")
    text = text.replace("chunk_runs = 5", "chunk_runs = 2")
    values = [-1.4, -1.3, -1.2, -1.1, -1.0, -0.9, -0.8, -0.7][:runs]
    return Sweep.from_toml(write(folder, text + f"""
[[axis]]
key = "strategy.q_final[0]"
values = {values}
""", "tiny.toml"))


def test_keep_trajectories_writes_each_run_as_reactionless_run_does(tmp_path):
    run_sweep(_tiny(tmp_path, 3), tmp_path / "out", workers=1, keep=("trajectories",))
    df = pd.read_parquet(tmp_path / "out" / RESULTS_FILE)
    for i, row in df.iterrows():
        run = tmp_path / "out" / "runs" / f"{i:06d}"
        metrics = json.loads((run / "metrics.json").read_text())
        assert metrics["base_attitude_change_rad"] == row["base_attitude_change_rad"]
        assert (run / "trajectory.csv").is_file()
        assert Scenario.from_toml(run / "scenario.resolved.toml").resolved() == \
            Scenario.from_dict(_tiny(tmp_path, 3).scenario_dict(i)).resolved()


def _dies_once(doc, sha256, start, stop, keep_dir=None):
    """``run_chunk`` whose worker process dies the first time it runs runs 2..3."""
    marker = Path(os.environ["SWEEP_TEST_MARKER"])
    if start == 2 and not marker.exists():
        marker.write_text("died")
        os._exit(1)
    return sweep_module.run_chunk(doc, sha256, start, stop, keep_dir)


def test_a_worker_that_dies_loses_its_chunk_only_which_runs_again(tmp_path, monkeypatch):
    from reactionless.experiments import sweep as runner

    monkeypatch.setenv("SWEEP_TEST_MARKER", str(tmp_path / "marker"))
    monkeypatch.setattr(runner, "run_chunk", _dies_once)
    done = run_sweep(_tiny(tmp_path, 8), tmp_path / "out", workers=2)
    assert (tmp_path / "marker").read_text() == "died"
    df = pd.read_parquet(tmp_path / "out" / RESULTS_FILE)
    assert df["run_id"].tolist() == list(range(8))
    assert (df["status"] == "completed").all() and done.errors == 0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def dask_cluster():
    """A real ``dask scheduler`` and two ``dask worker`` processes on localhost."""
    from distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env}
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host",
                               "127.0.0.1", "--port", str(port), "--no-dashboard"], **quiet)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "dask", "worker", address, "--nthreads", "1",
                 "--no-dashboard", "--memory-limit", "0"], **quiet))
        with Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
        yield address
    finally:
        for p in procs:
            p.kill()
            p.wait()


def test_a_dask_cluster_gives_the_rows_of_one_local_worker(local_run, dask_cluster):
    folder, local = local_run
    out = folder / "dask"
    assert cli("sweep", folder / "sweep.toml", "--out", out, "--scheduler", dask_cluster,
               "--quiet") == 0
    ids = pd.read_parquet(out / RESULTS_FILE)["run_id"].tolist()
    assert ids == list(range(200))  # none missing, none twice
    assert len(list((out / "chunks").glob("*.parquet"))) == 40
    expected = rows(local)
    assert (expected["status"] == "completed").all()
    assert expected["initial.q[1]"].nunique() == 200
    pd.testing.assert_frame_equal(rows(out), expected)


def test_a_local_dask_cluster_gives_the_same_rows_with_its_worker_settings(local_run):
    import dask
    import distributed  # noqa: F401  (its defaults in dask.config)

    from reactionless.experiments.sweep import LOCAL_DASK_CONFIG, dask_cluster

    folder, local = local_run
    here = {k: dask.config.get(k) for k in LOCAL_DASK_CONFIG}
    out = folder / "dask-local"
    assert cli("sweep", folder / "sweep.toml", "--out", out, "--scheduler", "local",
               "--workers", 2, "--quiet") == 0
    pd.testing.assert_frame_equal(rows(out), rows(local))
    with dask_cluster("local", 1) as pool:
        seen = pool.client.run(lambda: {k: dask.config.get(k) for k in LOCAL_DASK_CONFIG})
    assert list(seen.values()) == [LOCAL_DASK_CONFIG]
    assert {k: dask.config.get(k) for k in LOCAL_DASK_CONFIG} == here  # this process's own


def test_a_sweep_killed_half_way_resumes_to_the_rows_of_an_uninterrupted_run(local_run):
    folder, local = local_run
    out = folder / "killed"
    chunks = out / "chunks"
    code = "import sys; from reactionless.cli import main; sys.exit(main(sys.argv[1:]))"
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen([sys.executable, "-c", code, "sweep", str(folder / "sweep.toml"),
                             "--out", str(out), "--workers", "1", "--quiet"], env=env,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while len(list(chunks.glob("*.parquet"))) < 20 and proc.poll() is None:
            assert time.monotonic() < deadline
            time.sleep(0.005)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    kept = {p.name: p.stat().st_mtime_ns for p in chunks.glob("*.parquet")}
    assert 20 <= len(kept) < 40 and not (out / RESULTS_FILE).exists()
    assert cli("sweep", folder / "sweep.toml", "--out", out, "--workers", 2, "--quiet") == 0
    assert {p.name: p.stat().st_mtime_ns for p in chunks.glob("*.parquet")
            if p.name in kept} == kept  # the chunks written before were not run again
    assert not list(chunks.glob(".*"))
    pd.testing.assert_frame_equal(rows(out), rows(local))


# ---------------------------------------------------------------------- the report
def test_the_sweep_report_shows_the_axes_and_the_worst_runs_rerun_as_recorded(local_run,
                                                                              capsys):
    _, out = local_run
    assert cli("sweep-report", out) == 0
    assert "sweep_report.html" in capsys.readouterr().out
    page = (out / "sweep_report.html").read_text()
    for heading in ("Overview", "Against each axis", "Heat maps", "Worst runs"):
        assert f">{heading}</h2>" in page
    assert page.count("<img") == 3 + 2 * 2  # a line plot per axis, two heat-map pairs x 2
    figures = sorted(p.name for p in (out / "figures").glob("*.png"))  # the heat maps as files
    assert len(figures) == 2 * 2 and all(p.startswith("heatmap_") for p in figures)
    assert sum(p.startswith("heatmap_success_") for p in figures) == 2
    assert all((out / "figures" / p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in figures)
    assert "http://" not in page.replace("http://www.w3.org", "")
    df = pd.read_parquet(out / RESULTS_FILE)
    worst = sorted((out / "worst").glob("run-*.toml"))
    assert len(worst) == 10
    biggest = df.sort_values("base_attitude_change_rad").iloc[-1]
    path = out / "worst" / f"run-{int(biggest['run_id']):06d}.toml"
    assert path in worst
    result = Scenario.from_toml(path).run()
    assert result.metrics["base_attitude_change_rad"] == biggest["base_attitude_change_rad"]
    assert tomllib.loads(path.read_text())["initial"]["q"][1] == biggest["initial.q[1]"]


def test_sweep_report_of_a_folder_without_a_sweep_is_one_line(tmp_path, capsys):
    assert cli("sweep-report", tmp_path) == 2
    assert "not a sweep folder" in capsys.readouterr().err


def test_a_sweep_file_needs_samples_with_a_random_axis(tmp_path):
    with pytest.raises(ScenarioError, match="samples: required with a random axis"):
        Sweep.from_toml(write(tmp_path, SWEEP.replace("samples = 20\n", "")))
