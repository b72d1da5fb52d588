"""The order in which the xdist workers get the test modules: the longest first.

``pytest -n auto --dist loadscope`` gives each worker whole modules, one after another, in the order
the workers collected them (with ``--no-loadscope-reorder``; xdist's own order is by number of tests,
which put the install tests, 3 tests and a quarter of the suite's time, near the end, and one worker
then ran them alone). Longest first is the classic schedule for this (longest processing time
first): the last modules are short, so the workers finish close together. Simulated on the measured
durations of ``tests/module_seconds.json`` (2 workers, xdist's rule of taking the next module when
2 tests are left): 1127 s by number of tests, 1063 s longest first, which is the lower bound (half the
total); with every module's time off by up to +-40 % still within 1 % of it, against 5 % (median)
by number of tests. Stale seconds only cost balance, never a test.

Regenerate the table from a serial run: ``pytest --junitxml=run.xml`` then
``python tests/helpers/module_seconds.py run.xml > tests/module_seconds.json``.
"""
from __future__ import annotations

import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

TABLE = Path(__file__).resolve().parents[1] / "module_seconds.json"
UNKNOWN_MODULE_S = 30.0
"""Seconds assumed for a module the table does not know (a new one): a middling slow module, so it
is neither the last nor ahead of the long ones."""


def module_seconds() -> dict[str, float]:
    """Module path (``tests/unit/test_rig.py``) -> measured seconds."""
    return json.loads(TABLE.read_text(encoding="utf-8"))["seconds"]


def longest_first(items: list, root: Path) -> list:
    """``items`` (pytest items) reordered module by module, the longest module first; the order
    inside a module and of modules of equal time (stable sort) is kept."""
    seconds = module_seconds()

    def key(item) -> float:
        path = Path(str(item.path)).resolve().relative_to(root).as_posix()
        return -seconds.get(path, UNKNOWN_MODULE_S)

    return sorted(items, key=key)


def _module_of(classname: str) -> str:
    """``tests.unit.test_rig`` or ``tests.unit.test_rig.TestClass`` -> ``tests/unit/test_rig.py``."""
    parts = classname.split(".")
    last = max(i for i, p in enumerate(parts) if p.startswith("test_"))
    return "/".join(parts[: last + 1]) + ".py"


def table_from_junit(path: Path) -> dict:
    """The ``module_seconds.json`` document of a JUnit XML report (setup, call and teardown of each test)."""
    seconds: dict[str, float] = {}
    for case in ET.parse(path).getroot().iter("testcase"):
        module = _module_of(case.get("classname", ""))
        seconds[module] = seconds.get(module, 0.0) + float(case.get("time") or 0.0)
    ordered = dict(sorted(((m, round(s, 1)) for m, s in seconds.items()), key=lambda kv: -kv[1]))
    about = json.loads(TABLE.read_text(encoding="utf-8"))["about"] if TABLE.is_file() else ""
    return {"about": about, "seconds": ordered}


if __name__ == "__main__":
    print(json.dumps(table_from_junit(Path(sys.argv[1])), indent=1))
