"""Every command's bad-input paths: one line on stderr, exit code 2, nothing written."""

import pytest

from reactionless.cli import COMMANDS, main


def _cases(tmp):
    not_a_run = tmp / "not-a-run"
    not_a_run.mkdir()
    (not_a_run / "notes.txt").write_text("keep me")
    bad_toml = tmp / "bad.toml"
    bad_toml.write_text("[model\nbuiltin = 'paper-planar3'\n")
    sweep = tmp / "sweep.toml"
    sweep.write_text("[scenario.model]\nbuiltin = 'paper-planar3'\n[scenario.initial]\n"
                     "q = [0.0, 0.0, 0.0]\n[scenario.strategy]\nkind = 'gjm'\n"
                     "target = [2.0, 0.0]\n[[axis]]\nkey = 'initial.q[3]'\nvalues = [1.0]\n")
    good_sweep = tmp / "good.toml"
    good_sweep.write_text(sweep.read_text().replace("q[3]", "q[2]"))
    return {
        "run-missing-file": ["run", str(tmp / "missing.toml"), "--out", str(tmp / "o1")],
        "run-bad-toml": ["run", str(bad_toml), "--out", str(tmp / "o2")],
        "run-no-out": ["run", str(bad_toml)],
        "models-unknown-option": ["models", "--bogus"],
        "paper-negative-speed": ["paper", "--out", str(tmp / "o3"), "--primitive-speed", "-1"],
        "paper-out-not-replaceable": ["paper", "--out", str(not_a_run)],
        "paper-no-out": ["paper"],
        "inspect-unknown-model": ["inspect", "no-such-robot"],
        "inspect-wrong-q-size": ["inspect", "paper-planar3", "--q", "0.1", "0.2"],
        "animate-missing-dir": ["animate", str(tmp / "nowhere")],
        "animate-not-a-run": ["animate", str(not_a_run)],
        "report-missing-dir": ["report", str(tmp / "nowhere")],
        "report-not-a-run": ["report", str(not_a_run)],
        "campaign-no-out": ["campaign", str(bad_toml)],
        "campaign-zero-workers": ["campaign", str(bad_toml), "--out", str(tmp / "c"),
                                  "--workers", "0"],
        "campaign-out-not-replaceable": ["campaign", str(bad_toml), "--out", str(not_a_run)],
        "sweep-missing-file": ["sweep", str(tmp / "missing.toml"), "--out", str(tmp / "s1")],
        "sweep-bad-axis": ["sweep", str(sweep), "--out", str(tmp / "s2")],
        "sweep-zero-workers": ["sweep", str(good_sweep), "--out", str(tmp / "s3"),
                               "--workers", "0"],
        "sweep-out-not-a-sweep": ["sweep", str(good_sweep), "--out", str(not_a_run)],
        "sweep-report-not-a-sweep": ["sweep-report", str(not_a_run)],
        "unknown-command": ["fly"],
    }


@pytest.mark.parametrize(
    "name",
    [
        "run-missing-file", "run-bad-toml", "run-no-out", "models-unknown-option",
        "paper-negative-speed", "paper-out-not-replaceable", "paper-no-out",
        "inspect-unknown-model", "inspect-wrong-q-size", "animate-missing-dir",
        "animate-not-a-run", "report-missing-dir", "report-not-a-run", "campaign-no-out",
        "campaign-zero-workers", "campaign-out-not-replaceable", "sweep-missing-file",
        "sweep-bad-axis", "sweep-zero-workers", "sweep-out-not-a-sweep",
        "sweep-report-not-a-sweep", "unknown-command",
    ],
)
def test_bad_input_is_one_line_and_exit_2(name, tmp_path, capsys):
    argv = _cases(tmp_path)[name]
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    code = main(argv)
    out, err = capsys.readouterr()
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2, (name, code, err)
    assert len(lines) == 1, (name, err)
    assert lines[0].startswith("reactionless: error: ")
    assert "Traceback" not in err
    after = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    assert after == before, f"{name} wrote {set(after) - set(before)}"


def test_every_command_is_audited():
    audited = {"run", "models", "paper", "inspect", "animate", "report", "campaign", "sweep",
               "sweep-report"}
    assert set(COMMANDS) <= audited, set(COMMANDS) - audited
