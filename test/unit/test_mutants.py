"""tools/mutants.py: every mutant still finds its code (a moved snippet makes the mutant stale)."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
import mutants  # noqa: E402


def test_every_mutant_snippet_occurs_exactly_once_in_its_file():
    assert mutants.stale_targets() == []


def test_mutant_ids_are_unique_and_each_changes_its_snippet():
    ids = [mu.ident for mu in mutants.MUTANTS]
    assert len(ids) == len(set(ids))
    assert all(mu.original != mu.replacement for mu in mutants.MUTANTS)


def test_a_moved_snippet_is_reported(tmp_path):
    (tmp_path / "control.py").write_text("x = 1\n", encoding="utf-8")
    mu = mutants.M("moved", "control.py", "x = 2", "x = 3", ("test/unit/test_control.py",), False, "")
    gone = mutants.M("gone", "no_such.py", "x", "y", (), False, "")
    problems = mutants.stale_targets([mu, gone], pkg=tmp_path)
    assert len(problems) == 2
    assert problems[0].startswith("moved: the snippet occurs 0 times in control.py")
    assert problems[1] == "gone: no file no_such.py"
