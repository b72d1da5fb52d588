"""The golden co-simulation cases of tests/cosim/test_golden.py, their comparison, and how to
regenerate them.

Regenerate (after an intended change of the physics; review the diff of the JSON files)::

    python -m helpers.golden      (from tests/, or with tests/ on PYTHONPATH)

It runs ``scenarios/quick.yaml`` through the FMUs in NUH and in UH with 5 exchange steps (the
measured Stribeck curve: nothing feeds back), and in UH with 5 exchange steps with friction feedback
(friction feedback): the measured curve scaled by Steinert's load dependence (``uh_scaled``) and Steinert's
model itself (``uh_steinert``); it writes ``tests/cosim/golden/quick_<case>.json`` (the summary
without wall time).
"""
from __future__ import annotations

import json
import math
import sys
import tempfile
from pathlib import Path

from helpers import ROOT

GOLDEN = ROOT / "tests" / "cosim" / "golden"
UH5 = {"method": "uh", "exchange_steps": 5}
CASES = {"nuh": {"coupling": {"method": "nuh", "exchange_steps": None}},
         "uh": {"coupling": UH5},
         "uh_scaled": {"coupling": UH5, "friction": {"scaling": "steinert"}},
         "uh_steinert": {"coupling": UH5, "friction": {"source": "steinert"}}}
"""Case -> the sections of quick.yaml it replaces (``friction``: the keys it changes)."""
VOLATILE = ("wall_time_s", "backend", "fmi_version")
"""Summary keys that are not physics (left out of the golden files; FMI 2 and 3 give the same numbers)."""
REL, ABS = 1e-6, 1e-9
ABS_BY_SUFFIX = {"_N": 1e-2, "_um": 1e-5}
"""Absolute tolerances of quantities converged to the Newton force criterion (tests/cosim/test_golden.py says why)."""


def abs_tolerance(key: str) -> float:
    return max([ABS] + [tol for suffix, tol in ABS_BY_SUFFIX.items() if key.endswith(suffix)])


def flatten(value, prefix=""):
    """(path, leaf) of every leaf of a nested summary.json value (``load_cases[0].preload_N``)."""
    if isinstance(value, dict):
        for k, v in value.items():
            yield from flatten(v, f"{prefix}.{k}" if prefix else k)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from flatten(v, f"{prefix}[{i}]")
    else:
        yield prefix, value


def compare(actual: dict, expected: dict) -> list[str]:
    a, e = dict(flatten(actual)), dict(flatten(expected))
    problems = [f"missing {k}" for k in e if k not in a] + [f"unexpected {k}" for k in a if k not in e]
    for key, want in e.items():
        got = a.get(key)
        if isinstance(want, float) and isinstance(got, (int, float)):
            if not math.isclose(got, want, rel_tol=REL, abs_tol=abs_tolerance(key)):
                problems.append(f"{key}: {got!r} != golden {want!r}")
        elif key in a and got != want:
            problems.append(f"{key}: {got!r} != golden {want!r}")
    return problems


def scenario(case: str):
    from ballscrew_cosim.scenario import load_scenario

    base = load_scenario(ROOT / "scenarios" / "quick.yaml")
    data = base.model_dump()
    data["coupling"] = CASES[case]["coupling"]
    data["friction"].update(CASES[case].get("friction", {}))
    new = type(base).model_validate(data)
    new._base_dir = base._base_dir
    return new


def run_case(case: str, out_dir: Path, backend: str = "fmu") -> dict:
    from ballscrew_cosim.run import run_scenario

    summary = run_scenario(scenario(case), out_dir, backend=backend, progress=False)
    return {k: v for k, v in summary.items() if k not in VOLATILE}


def main() -> int:
    GOLDEN.mkdir(exist_ok=True)
    for case in CASES:
        with tempfile.TemporaryDirectory() as tmp:
            summary = run_case(case, Path(tmp))
        path = GOLDEN / f"quick_{case}.json"
        path.write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
