"""tools/mutants.py stays runnable: every deliberate bug still finds the one line it changes
(a refactor that moves the code fails here, not silently in the mutation check)."""

from pathlib import Path

import pytest

from tools.mutants import MUTANTS

REPO = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("name", list(MUTANTS))
def test_each_mutant_matches_exactly_one_place(name):
    rel, old, new = MUTANTS[name]
    assert old != new
    assert (REPO / rel).read_text().count(old) == 1, f"{name}: {rel} no longer has {old!r}"
