"""summary.md renders as the table it means: every cell under its column (a Markdown parser)."""

from types import SimpleNamespace

import pytest
from markdown_it import MarkdownIt

from reactionless.experiments.paper import _ROWS, markdown_cell, summary_markdown


def _tables(text: str) -> list[list[list[str]]]:
    """Each table of ``text`` as rows of cell texts (header row first), as GFM renders it."""
    tokens = MarkdownIt("commonmark").enable("table").parse(text)
    tables, rows, row, inside = [], None, None, False
    for tok in tokens:
        if tok.type == "table_open":
            rows = []
        elif tok.type == "table_close":
            tables.append(rows)
        elif tok.type == "tr_open":
            row = []
        elif tok.type == "tr_close":
            rows.append(row)
        elif tok.type in ("th_open", "td_open"):
            inside = True
            row.append("")
        elif tok.type in ("th_close", "td_close"):
            inside = False
        elif tok.type == "inline" and inside:
            row[-1] += "".join(child.content for child in tok.children or [] if
                               child.type in ("text", "code_inline"))
    return tables


def _result(status: str) -> SimpleNamespace:
    metrics = {name: 1.5 for _, name, _ in _ROWS}
    metrics["status"] = status
    return SimpleNamespace(metrics=metrics, settings={"control": {"law": "pd"}})


def test_every_cell_of_the_summary_lands_under_its_column():
    # a status with a pipe and a backslash, and the '|torque|' row label
    results = {"hdc": _result("captured"), "odd|key": _result(r"a|b\c")}
    text = summary_markdown(results, {}, 1.0)
    (table,) = _tables(text)
    assert table[0] == ["metric", "hdc", "odd|key"]
    labels = [row[0] for row in table[1:]]
    assert labels == [label for label, _, _ in _ROWS]
    assert "max |torque| [N m]" in labels
    for row in table:
        assert len(row) == 3, row
    status = next(row for row in table if row[0] == "status")
    assert status == ["status", "captured", r"a|b\c"]


@pytest.mark.parametrize("text", ["|x|", "a\\|b", "two\nlines", "plain", "\\"])
def test_markdown_cell_round_trips_through_the_parser(text):
    doc = f"| h |\n|---|\n| {markdown_cell(text)} |\n"
    (table,) = _tables(doc)
    assert table[1] == [" ".join(text.split())]
