"""mutation/report.py: verdicts from mutmut's exit codes, the score, equivalent entries that must still
describe their mutant, on hand-made results."""

from __future__ import annotations

import json

import pytest

from mutation.report import Mutant, read_mutants, render, score, verdict


def test_exit_codes_map_to_verdicts_and_unknown_ones_are_suspicious():
    assert [verdict(code) for code in (1, 3, 0, 33, 5, 36, -24, None, 99)] == [
        "killed", "killed", "survived", "no tests", "no tests", "timeout", "timeout", "not checked", "suspicious"]  # fmt: skip


def test_the_score_counts_timeouts_as_detected_and_leaves_equivalent_survivors_out():
    mutants = [Mutant("m.a__mutmut_1", "m", "killed"), Mutant("m.a__mutmut_2", "m", "timeout"), Mutant("m.a__mutmut_3", "m", "survived"),
               Mutant("m.a__mutmut_4", "m", "survived"), Mutant("m.a__mutmut_5", "m", "no tests")]  # fmt: skip
    assert score(mutants, set()) == (2, 5, pytest.approx(0.4))
    assert score(mutants, {"m.a__mutmut_3"}) == (2, 4, pytest.approx(0.5))
    assert score(mutants, {"m.a__mutmut_1"}) == (2, 5, pytest.approx(0.4))  # a killed mutant is no equivalent
    assert score([*mutants, Mutant("m.a__mutmut_6", "m", "not checked")], set()) == (2, 5, pytest.approx(0.4))


def test_an_equivalent_entry_whose_change_differs_is_stale_and_excuses_nothing():
    mutants = [Mutant("m.f__mutmut_1", "m", "survived"), Mutant("m.f__mutmut_2", "m", "survived"), Mutant("m.f__mutmut_3", "m", "killed")]
    equivalent = {"m.f__mutmut_1": {"change": "x = 1", "reason": "never read"}, "m.f__mutmut_2": {"change": "y = 2", "reason": "old"}}
    text = render(mutants, equivalent, {"m.f__mutmut_1": "x = 1", "m.f__mutmut_2": "y = 3"}, elapsed=600.0)
    assert "| `m` | 3 | 0 | 1 | 0 | 2 | 0 | 1 | 50.0 % |" in text
    assert "`m.f__mutmut_1`: `x = 1`: never read" in text
    assert "Stale entries" in text and "- `m.f__mutmut_2`\n" in text
    assert "## Survivors left (1)" in text and "10 min since the first run started" in text


def test_results_are_read_per_module_from_mutmut_s_files(tmp_path):
    (tmp_path / "pkg").mkdir()
    results = {"exit_code_by_key": {"pkg.mod.x_f__mutmut_1": 1, "pkg.mod.x_f__mutmut_2": 0}}
    (tmp_path / "pkg" / "mod.py.meta").write_text(json.dumps(results))
    assert read_mutants(tmp_path) == [Mutant("pkg.mod.x_f__mutmut_1", "pkg.mod", "killed"),
                                      Mutant("pkg.mod.x_f__mutmut_2", "pkg.mod", "survived")]  # fmt: skip
