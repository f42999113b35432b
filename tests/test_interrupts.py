"""SIGINT and SIGTERM at random moments: one line, exit 130, no worker left, nothing half-written.

The command runs as the console script does (``main()`` without arguments, its
``sys.argv[0]`` the script's name) in a session of its own; the signal goes to the command
(once, or twice in a row) at a random moment after the package's first lines ran (they
install the handlers), from the modules' loading to the pool's workers running: the moments
are spread over the command's own run, timed once uninterrupted beforehand. Afterwards
no process of the session may be left, the output folder must be absent (or a complete
earlier output) and no temporary folder may remain beside it.
"""

import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import reactionless

EXAMPLES = Path(__file__).parents[1] / "examples" / "scenarios"

#: The console script's start (``from reactionless.cli import main``), with a marker once
#: the package's first lines ran: the earliest moment Python code can handle a signal.
CONSOLE = ("import os, sys; sys.argv[0] = 'reactionless'; import reactionless; "
           "os.write(1, b'started\\n'); from reactionless.cli import main; sys.exit(main())")

TRIES = 8
#: Generous bound on "ends within 2 s" (a loaded 2-core machine).
END_WITHIN_S = 4.0


def _session_processes(session: int) -> list[int]:
    """Live processes whose session id is ``session`` (Linux /proc)."""
    out = []
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat") as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[4]) == session and fields[0] != "Z":
            out.append(int(name))
    return out


def _commands(tmp: Path) -> list[list[str]]:
    for k in (1, 2):
        shutil.copy(EXAMPLES / "paper_capture.toml", tmp / f"capture{k}.toml")
    run_toml = tmp / "run.toml"
    run_toml.write_text((EXAMPLES / "paper_joint_trajectory_pd.toml").read_text())
    out = tmp / "out"
    return [["paper", "--out", str(out), "--no-figures"],
            ["campaign", str(tmp / "capture1.toml"), str(tmp / "capture2.toml"), "--out",
             str(out), "--workers", "2"],
            ["paper", "--out", str(out)],
            ["run", str(run_toml), "--out", str(out)]]


def _uninterrupted(argv: list[str], env: dict, tmp: Path) -> float:
    """Seconds from the package's first lines to the end of one whole run of ``argv``."""
    proc = subprocess.Popen([sys.executable, "-c", CONSOLE, *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=env, cwd=tmp)
    assert proc.stdout.readline() == b"started\n"
    started = time.monotonic()
    proc.communicate(timeout=120)
    assert proc.returncode == 0
    shutil.rmtree(tmp / "out", ignore_errors=True)
    return time.monotonic() - started


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_a_signal_at_any_moment_ends_the_command_cleanly(tmp_path):
    rng = random.Random(12)
    env = {**os.environ, "PYTHONPATH": str(Path(reactionless.__file__).parents[1])}
    commands = _commands(tmp_path)
    # the moments are spread over each command's own run, however fast the machine
    whole = [_uninterrupted(argv, env, tmp_path) for argv in commands]
    outcomes = []
    for k in range(TRIES):
        argv, length = commands[k % len(commands)], whole[k % len(commands)]
        out = tmp_path / "out"
        shutil.rmtree(out, ignore_errors=True)
        proc = subprocess.Popen([sys.executable, "-c", CONSOLE, *argv], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, env=env, start_new_session=True,
                                cwd=tmp_path)
        try:
            assert proc.stdout.readline() == b"started\n"
            # from the modules' loading (k = 0) to late in the run (k = TRIES - 1): within
            # 0.6 of its uninterrupted length, which a loaded machine can stretch by half
            time.sleep(0.6 * length * rng.uniform(k, k + 1) / TRIES)
            sig = rng.choice([signal.SIGINT, signal.SIGTERM])
            twice = rng.random() < 0.4
            sent = time.monotonic()
            proc.send_signal(sig)
            if twice:
                time.sleep(0.05)
                proc.send_signal(sig)
            _, err = proc.communicate(timeout=30)
            took = time.monotonic() - sent
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        left = _session_processes(proc.pid)
        for pid in left:
            os.kill(pid, signal.SIGKILL)
        what = (argv[0], sig.name, twice, proc.returncode, round(took, 2), err.decode())
        outcomes.append(what)
        assert left == [], what
        assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == [], what
        if proc.returncode == 0:  # the command ended before the signal: a whole output
            assert (out / "metrics.json").is_file() or (out / "index.json").is_file(), what
            continue
        assert proc.returncode == 130, what
        assert err.decode() == "reactionless: interrupted\n", what
        assert took < END_WITHIN_S, what
        assert not out.exists(), what  # nothing half-written
    interrupted = [o for o in outcomes if o[3] == 130]
    assert len(interrupted) >= TRIES - 2, outcomes


def test_an_import_that_turns_the_signal_into_its_own_error_is_still_an_interrupt(
        monkeypatch, capfd):
    """A Cython module being imported when the signal's exception is raised reports
    ``ImportError: initialization failed`` instead; the command still ends as interrupted."""
    from reactionless import cli

    def importing(args):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1.0)  # the handler raises here
        except KeyboardInterrupt:
            raise ImportError("initialization failed") from None
        raise AssertionError("the signal did not arrive")

    monkeypatch.setattr(cli, "_without_warnings", importing)
    assert cli.main(["models"]) == 130
    assert capfd.readouterr().err == "reactionless: interrupted\n"


def test_an_error_without_a_signal_is_not_an_interrupt(monkeypatch):
    from reactionless import cli

    def failing(args):
        raise ImportError("a missing module")

    monkeypatch.setattr(cli, "_without_warnings", failing)
    with pytest.raises(ImportError, match="a missing module"):
        cli.main(["models"])


def test_a_signal_once_the_output_is_in_place_no_longer_undoes_it(tmp_path, monkeypatch):
    """The signal arrives as the finished run's folder is moved into place: the command ends
    as succeeded with its whole output, and the caller gets the signal afterwards."""
    from reactionless import cli
    from reactionless.scenario import output

    moved = output._move_into_place

    def signalled_then_moved(tmp, out):
        os.kill(os.getpid(), signal.SIGTERM)
        moved(tmp, out)

    received = []
    previous = signal.signal(signal.SIGTERM, lambda signum, frame: received.append(signum))
    try:
        monkeypatch.setattr(output, "_move_into_place", signalled_then_moved)
        out = tmp_path / "out"
        code = cli.main(["run", str(EXAMPLES / "paper_joint_trajectory_pd.toml"), "--out",
                         str(out), "--quiet"])
        assert code == 0
        assert (out / "metrics.json").is_file()
        assert [p.name for p in tmp_path.iterdir()] == ["out"]
        assert received == [signal.SIGTERM]  # held back until the command's handlers left
    finally:
        signal.signal(signal.SIGTERM, previous)


def test_a_signal_while_python_shuts_down_leaves_the_exit_code(tmp_path):
    """The console script's command is over (``models``) and Python runs its exit handlers
    when the signal arrives: the process still ends with the command's code, quietly."""
    env = {**os.environ, "PYTHONPATH": str(Path(reactionless.__file__).parents[1])}
    late = ("import atexit, os, signal; "
            "atexit.register(lambda: os.kill(os.getpid(), signal.SIGINT)); " + CONSOLE)
    for sig in ("SIGINT", "SIGTERM"):
        proc = subprocess.run([sys.executable, "-c", late.replace("SIGINT", sig), "models"],
                              capture_output=True, env=env, cwd=tmp_path, timeout=60)
        assert proc.returncode == 0, (sig, proc.returncode, proc.stderr.decode())
        assert proc.stderr == b"", sig
        assert b"paper-planar3" in proc.stdout


def test_a_signal_while_a_finaliser_runs_is_still_one_line(monkeypatch, capfd):
    """The handler runs inside a ``__del__`` (as in the import system's weak-reference
    callbacks), where its exception cannot propagate: no "Exception ignored" text, the
    command still ends as interrupted."""
    from reactionless import cli

    class Finalised:
        def __del__(self):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.5)  # the handler raises here, inside the finaliser

    def running(args):
        Finalised()  # collected at once: the signal arrives in its __del__
        time.sleep(2.0)  # the signal, sent again, interrupts this
        raise AssertionError("the signal did not arrive")

    monkeypatch.setattr(cli, "_without_warnings", running)
    assert cli.main(["models"]) == 130
    assert capfd.readouterr().err == "reactionless: interrupted\n"
