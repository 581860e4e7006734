"""scripts/mutants.py, the deliberate bugs of docs/testing.md: each still applies to the code as it is (its text
occurs exactly once where it says), and the table in docs/testing.md lists exactly these bugs. (Running them is the
script's job: each takes a suite run.)"""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("mutants", ROOT / "scripts" / "mutants.py")
mutants = importlib.util.module_from_spec(_spec)
sys.modules["mutants"] = mutants  # dataclasses look their module up
_spec.loader.exec_module(mutants)


@pytest.mark.parametrize("bug", mutants.BUGS, ids=[b.name for b in mutants.BUGS])
def test_each_bug_applies_once_and_names_existing_tests(bug):
    text = (ROOT / bug.file).read_text(encoding="utf-8")
    assert text.count(bug.old) == 1, f"{bug.name}: {bug.old!r} must occur once in {bug.file}"
    assert bug.new != bug.old and bug.new not in text
    for test in bug.tests:
        assert (ROOT / test.split("::")[0]).is_file(), test


def test_the_documented_table_is_the_scripts_list():
    doc = (ROOT / "docs" / "testing.md").read_text(encoding="utf-8")
    named = set(re.findall(r"^  \| `([a-z0-9-]+)`(?:, `([a-z0-9-]+)`)?(?:, `([a-z0-9-]+)`)?", doc, re.M))
    listed = {n for row in named for n in row if n}
    assert listed == {b.name for b in mutants.BUGS}
    assert len({b.name for b in mutants.BUGS}) == len(mutants.BUGS)


def test_an_unknown_bug_is_bad_input(capsys):
    assert mutants.main(["--bug", "nope"]) == 2
    assert "unknown bug 'nope'" in capsys.readouterr().err
