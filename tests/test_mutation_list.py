"""The committed mutation list (tools/mutations.py) still fits the code: every mutation's
text occurs exactly once in its file, so ``tools/mutation_check.py`` can plant it. When
this fails after an edit, update the entry's ``old`` (and ``new``) to the edited code."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


MUTATIONS = importlib.import_module("tools.mutations").MUTATIONS


def test_names_are_unique_and_entries_change_something():
    names = [m.name for m in MUTATIONS]
    assert len(names) == len(set(names))
    assert len(MUTATIONS) >= 20
    for m in MUTATIONS:
        assert m.old and m.old != m.new, m.name
        assert m.path.split("/")[0] in ("affenv", "baselines", "agents"), m.name


@pytest.mark.parametrize("mutation", MUTATIONS, ids=[m.name for m in MUTATIONS])
def test_mutation_text_occurs_exactly_once(mutation):
    text = (ROOT / mutation.path).read_text()
    assert text.count(mutation.old) == 1, (
        f"{mutation.name}: {mutation.old!r} occurs {text.count(mutation.old)} times in "
        f"{mutation.path}; update tools/mutations.py to the current code")


def test_failure_parsing():
    check = importlib.import_module("tools.mutation_check")
    out = ("....F\n=== short test summary info ===\n"
           "FAILED tests/test_a.py::test_b[1] - AssertionError: x\n!!! stopping !!!\n")
    assert check.first_failure(out) == "tests/test_a.py::test_b[1]"
    assert check.first_failure("ERROR tests/test_c.py - ImportError\n") == \
        "tests/test_c.py (error)"
    assert check.first_failure("1 passed\n") == ""
