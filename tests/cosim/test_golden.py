"""Regression: summaries of scenarios/quick.yaml in NUH and UH against golden files, and two runs of
the same scenario give the same numbers.

Tolerance: 1e-6 relative (plus 1e-9 absolute for values near zero): far above the run-to-run
noise (none: runs are deterministic), far below any physical change worth noticing. Mechanical
results are converged only to the Newton force criterion (1e-3 N, MechanicalOptions
.force_tolerance_N), so a different but equally valid start vector moves them by up to that much:
forces (keys ending in _N) get 1e-2 N absolute, displacements (_um) 1e-5 um (a force of 1e-2 N over
the ~1e9 N/m contact stiffness is 1e-5 um). Regenerate
with ``python -m helpers.golden`` from tests/ (see tests/helpers/golden.py).
"""
from __future__ import annotations

import json

import pytest
from helpers.golden import CASES, GOLDEN, compare, run_case


@pytest.fixture(scope="module")
def runs(built_fmus, tmp_path_factory):
    return {case: run_case(case, tmp_path_factory.mktemp(case)) for case in CASES}


@pytest.mark.parametrize("case", list(CASES))
def test_matches_golden_summary(runs, case):
    expected = json.loads((GOLDEN / f"quick_{case}.json").read_text())
    problems = compare(runs[case], expected)
    assert not problems, "\n".join(problems[:20])


def test_warm_differs_from_cold_and_uh_has_its_exchanges(runs):
    for case, summary in runs.items():
        assert summary["exchange_steps"] == (1 if case == "nuh" else 5)
        for lc in summary["load_cases"]:
            assert lc["displacement_warm_um"] != lc["displacement_cold_um"]
        assert abs(summary["energy_balance_error"]) < 1e-6


def test_two_runs_give_the_same_numbers(runs, tmp_path):
    again = run_case("nuh", tmp_path)
    assert again == runs["nuh"]
