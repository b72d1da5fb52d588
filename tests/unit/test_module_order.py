"""The order of the test modules on the xdist workers (tests/helpers/module_seconds.py): longest
first by the measured table, tests inside a module in their order, a module the table does not know
in the middle; and the README's test command keeps that order (``--no-loadscope-reorder``)."""
from __future__ import annotations

import re
from pathlib import Path
from types import SimpleNamespace

from helpers import ROOT
from helpers.module_seconds import UNKNOWN_MODULE_S, longest_first, module_seconds, table_from_junit


def _items(*paths_and_names: tuple[str, str]) -> list:
    return [SimpleNamespace(path=ROOT / path, name=name) for path, name in paths_and_names]


def test_longest_module_first_and_tests_of_a_module_in_their_order():
    seconds = module_seconds()
    slow, fast = max(seconds, key=seconds.get), min(seconds, key=seconds.get)
    assert seconds[slow] > UNKNOWN_MODULE_S > seconds[fast]   # the table's ends bracket the default
    new = "tests/unit/test_not_in_the_table.py"
    items = _items((fast, "a"), (new, "n"), (slow, "b1"), (fast, "c"), (slow, "b2"))
    assert [i.name for i in longest_first(items, ROOT)] == ["b1", "b2", "n", "a", "c"]


def test_table_is_read_back_from_a_junit_report(tmp_path):
    report = tmp_path / "run.xml"
    report.write_text('<testsuites><testsuite name="pytest">'
                      '<testcase classname="tests.unit.test_rig" name="a" time="1.25"/>'
                      '<testcase classname="tests.unit.test_rig" name="b" time="0.5"/>'
                      '<testcase classname="tests.results.test_tube.TestTube" name="c" time="3.0"/>'
                      "</testsuite></testsuites>")
    assert table_from_junit(report)["seconds"] == {"tests/results/test_tube.py": 3.0, "tests/unit/test_rig.py": 1.8}


def test_readme_command_keeps_the_workers_collection_order():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"<!-- test-command -->\s*```bash\n(.*?)\n```", text, re.DOTALL)
    assert block is not None
    command = block.group(1)
    assert "--dist loadscope" in command and "--no-loadscope-reorder" in command, command
    assert all(Path(ROOT / m).is_file() for m in list(module_seconds())[:20])   # the longest modules exist
