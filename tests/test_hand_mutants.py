"""tools/hand_mutants.py stays runnable: every mutant's snippet occurs exactly once in its file, and its
guard names test files that exist (a refactor that moves the code must move the mutant with it)."""

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("hand_mutants", ROOT / "tools" / "hand_mutants.py")
hand_mutants = importlib.util.module_from_spec(_spec)
sys.modules.setdefault("hand_mutants", hand_mutants)  # (its dataclasses look their module up by name)
_spec.loader.exec_module(hand_mutants)


@pytest.mark.parametrize("mutant", hand_mutants.MUTANTS, ids=lambda m: m.name)
def test_each_mutant_applies_to_exactly_one_place_and_names_real_tests(mutant):
    text = (ROOT / mutant.file).read_text()
    assert text.count(mutant.snippet) == 1, mutant.name
    for arg in (*mutant.guard, *mutant.missed_by):
        if arg.startswith("tests/"):
            assert (ROOT / arg.split("::")[0]).is_file(), arg
