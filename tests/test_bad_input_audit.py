"""The README's bad-input audit is what the commands answer today: one line, exit 2, each."""

import bad_inputs

from reactionless.experiments.paper import markdown_cell


def test_every_audited_input_is_one_line_exit_2_and_the_readme_shows_it():
    rows = bad_inputs.audit()
    assert len(rows) == len(bad_inputs.SCENARIO_CASES) + len(bad_inputs.COMMAND_CASES)
    for label, _, code, message in rows:
        assert code == 2, (label, code, message)
        assert message.count("\n") == 0 and message.startswith("reactionless: error: "), label
        assert "Traceback" not in message and "Warning" not in message, label
    readme = bad_inputs.README.read_text()
    assert bad_inputs.readme_table(readme) == bad_inputs.table(rows), (
        "the README's audit is stale: PYTHONPATH=src python tests/bad_inputs.py --write")
    assert markdown_cell("a|b") in bad_inputs.table([("a|b", "x", 2, "m")])
