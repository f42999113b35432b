"""benchmarks/mutation_check.py's table is current: every mutation's snippet is found
exactly once in its file, changes it, and names tests that exist."""

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("mutation_check",
                                               ROOT / "benchmarks" / "mutation_check.py")
mutation_check = importlib.util.module_from_spec(_spec)
sys.modules.setdefault("mutation_check", mutation_check)  # dataclasses look their module up
_spec.loader.exec_module(mutation_check)
MUTATIONS = mutation_check.MUTATIONS


def test_the_table_has_the_audits_mutations_and_more():
    assert len(MUTATIONS) >= 8


@pytest.mark.parametrize("m", MUTATIONS, ids=[m.description for m in MUTATIONS])
def test_snippet_is_found_exactly_once(m):
    assert m.old != m.new
    assert mutation_check.snippet_count(m) == 1, f"{m.path}: {m.old!r}"


@pytest.mark.parametrize("m", MUTATIONS, ids=[m.description for m in MUTATIONS])
def test_named_tests_exist(m):
    for node in m.tests:
        path, _, name = node.partition("::")
        text = (ROOT / path).read_text()
        if name:
            assert f"def {name}(" in text, node
