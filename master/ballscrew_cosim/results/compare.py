"""The verdict of ``ballscrew compare``: every quantity of a reference against a candidate.

Numbers pass within ``max(abs, rel * |reference|)``, strings when equal, time series when every
candidate point lies in the tolerance tube around the reference (:mod:`.tube`). Inputs that cannot
be compared (different scenarios, different kinds of input, quantities missing from the
candidate) are user mistakes (exit 2) that name what differs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from ballscrew_rig import UserInputError

from .inputs import ResultSet, Series, load_results
from .tolerances import Tolerance, Tolerances, load_tolerances
from .tube import TubeCheck, check_tube

SCENARIO_KEY = "scenario"
"""The summary key with the scenario's name: not compared when different scenarios are allowed."""
MAX_NAMED = 10
"""How many missing keys a message names before it says "and N more"."""


@dataclass
class QuantityResult:
    """The verdict on one quantity (a summary value or a time series)."""

    key: str
    kind: str                         # "number", "text" or "series"
    passed: bool
    reference: Any
    candidate: Any
    tolerance: Tolerance | None = None
    allowed: float | None = None      # number: the allowed deviation; series: the tube's half-height
    difference: float | None = None   # number: |candidate - reference|; series: largest excess over the tube
    message: str = ""
    tube: TubeCheck | None = field(default=None, repr=False)
    reference_series: Series | None = field(default=None, repr=False)
    candidate_series: Series | None = field(default=None, repr=False)


@dataclass
class Comparison:
    reference: Path
    candidate: Path
    scenario: str | None
    results: list[QuantityResult]
    notes: list[str] = field(default_factory=list)

    @property
    def failures(self) -> list[QuantityResult]:
        return [r for r in self.results if not r.passed]

    @property
    def passed(self) -> bool:
        return not self.failures


def _named(keys: list[str]) -> str:
    more = f" and {len(keys) - MAX_NAMED} more" if len(keys) > MAX_NAMED else ""
    return ", ".join(keys[:MAX_NAMED]) + more


def check_comparable(ref: ResultSet, cand: ResultSet, tol: Tolerances, check_scenario: bool = True) -> list[str]:
    """Raise a UserInputError when the inputs cannot be compared; return notes (extra keys)."""
    if ref.kind != cand.kind:
        raise UserInputError(f"reference '{ref.source}' is a {ref.kind} and candidate '{cand.source}' a {cand.kind}; "
                             "allowed: two results folders, two summary.json files or two CSV files")
    if check_scenario and ref.scenario != cand.scenario:
        raise UserInputError(f"different scenarios: reference '{ref.source}' is scenario '{ref.scenario}', candidate "
                             f"'{cand.source}' is '{cand.scenario}'; allowed: two runs of one scenario "
                             "(--any-scenario compares them anyway)")
    ref_keys = [k for k in [*ref.scalars, *ref.series] if not tol.ignored(k)]
    missing = [k for k in ref_keys if k not in cand.scalars and k not in cand.series]
    if missing:
        raise UserInputError(f"candidate '{cand.source}' lacks {len(missing)} quantit{'y' if len(missing) == 1 else 'ies'} "
                             f"of the reference: {_named(missing)}; allowed: results with every quantity of the "
                             "reference (or leave them out with an 'ignore' pattern in --tolerances)")
    extra = [k for k in [*cand.scalars, *cand.series] if k not in ref.scalars and k not in ref.series
             and not tol.ignored(k)]
    return [f"the candidate has {len(extra)} quantities the reference has not (not compared): {_named(extra)}"] if extra else []


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def compare_scalar(key: str, ref: Any, cand: Any, tol: Tolerance) -> QuantityResult:
    """One summary value: a number within its tolerance (NaN equals NaN), anything else equal."""
    if _is_number(ref) and _is_number(cand):
        allowed = tol.allowed(float(ref))
        if math.isnan(ref) or math.isnan(cand):
            diff, ok = (0.0, True) if math.isnan(ref) and math.isnan(cand) else (math.inf, False)
        else:
            diff = abs(float(cand) - float(ref))
            ok = diff <= allowed
        return QuantityResult(key, "number", ok, ref, cand, tol, allowed, diff,
                              "" if ok else f"difference {diff:.6g} > allowed {allowed:.6g} (rule '{tol.rule}')")
    ok = ref == cand
    return QuantityResult(key, "text", ok, ref, cand, message="" if ok else f"{cand!r} != {ref!r}")


def compare_series(key: str, ref: Series, cand: Series, tol: Tolerance) -> QuantityResult:
    """One time series: every candidate point in the tube; the candidate must cover the reference's
    time range to within the tube's half-width."""
    finite = np.abs(ref.values[np.isfinite(ref.values)])
    dy = max(tol.abs, tol.rel * (float(finite.max()) if finite.size else 0.0))
    check = check_tube(ref.time_s, ref.values, cand.time_s, cand.values, dt=tol.time_s, dy=dy)
    problems = []
    if not check.passed:
        n = int(check.outside.sum())
        worst = float(np.max(check.excess))
        problems.append(f"{n} of {check.time_s.size} points outside the tube (first at t = {check.first_outside_s:g} s, "
                        f"largest excess {worst:.6g}; tube +/- {tol.time_s:g} s, +/- {dy:.6g})")
    covered = (cand.time_s[0] <= ref.time_s[0] + tol.time_s) and (cand.time_s[-1] >= ref.time_s[-1] - tol.time_s)
    if not covered:
        problems.append(f"candidate covers t = {cand.time_s[0]:g}..{cand.time_s[-1]:g} s, reference "
                        f"{ref.time_s[0]:g}..{ref.time_s[-1]:g} s")
    excess = float(np.max(check.excess)) if check.excess.size else 0.0
    return QuantityResult(key, "series", not problems, f"{ref.time_s.size} points", f"{cand.time_s.size} points",
                          tol, dy, excess, "; ".join(problems), check, ref, cand)


def compare_sets(ref: ResultSet, cand: ResultSet, tol: Tolerances, check_scenario: bool = True) -> Comparison:
    """Every quantity of ``ref`` (not ignored) against ``cand``."""
    notes = check_comparable(ref, cand, tol, check_scenario)
    results = []
    for key, value in ref.scalars.items():
        if not tol.ignored(key) and (check_scenario or key != SCENARIO_KEY):
            other = cand.scalars.get(key) if key in cand.scalars else cand.series.get(key)
            results.append(compare_scalar(key, value, other, tol.for_key(key)))
    for key, series in ref.series.items():
        if tol.ignored(key):
            continue
        other = cand.series.get(key)
        if other is None:
            results.append(QuantityResult(key, "series", False, "series", cand.scalars.get(key),
                                          message="a series in the reference, a single value in the candidate"))
        else:
            results.append(compare_series(key, series, other, tol.for_key(key)))
    return Comparison(ref.source, cand.source, ref.scenario, results, notes)


def compare_paths(reference: Path | str, candidate: Path | str, *, tolerance_files: list[Path | str] = (),
                  rules: dict | None = None, check_scenario: bool = True) -> Comparison:
    """:func:`compare_sets` of two paths (folders, summary.json or CSV files) with the default
    tolerances, then ``tolerance_files`` and ``rules`` over them."""
    tol = load_tolerances(list(tolerance_files), rules)
    ref = load_results(reference, "reference")
    cand = load_results(candidate, "candidate", series_prefix=Path(reference).stem if ref.kind == "csv" else None)
    return compare_sets(ref, cand, tol, check_scenario)
