"""JUnit XML, the test report GitLab, GitHub Actions and Jenkins display: one ``<testsuite>`` per
comparison (a scenario), one ``<testcase>`` per quantity, a ``<failure>`` with reference,
candidate and tolerance for each quantity outside."""
from __future__ import annotations

from pathlib import Path
from xml.etree import ElementTree as ET

from .compare import Comparison
from .formats import tolerance_text

CLASS_PREFIX = "ballscrew"


def exact(value) -> str:
    """A value as its repr for numbers (every digit: CI logs are where a user reads them)."""
    return repr(value) if isinstance(value, float) else str(value)


def suite_element(cmp: Comparison, name: str | None = None, time_s: float = 0.0) -> ET.Element:
    """The ``<testsuite>`` of one comparison (``name``: default the scenario's)."""
    name = name or cmp.scenario or Path(cmp.reference).name
    suite = ET.Element("testsuite", name=name, tests=str(len(cmp.results)), failures=str(len(cmp.failures)),
                       errors="0", skipped="0", time=f"{time_s:.3f}")
    for r in cmp.results:
        case = ET.SubElement(suite, "testcase", classname=f"{CLASS_PREFIX}.{name}", name=r.key, time="0")
        if not r.passed:
            text = (f"reference: {exact(r.reference)}\ncandidate: {exact(r.candidate)}\n"
                    f"tolerance: {tolerance_text(r)}" + (f" (rule '{r.tolerance.rule}')" if r.tolerance else "")
                    + (f"\n{r.message}" if r.message else ""))
            fail = ET.SubElement(case, "failure", type="OutsideTolerance",
                                 message=f"{r.key}: {r.message or 'outside the tolerance'}")
            fail.text = text
    return suite


def error_suite(name: str, message: str) -> ET.Element:
    """A ``<testsuite>`` with one errored test case: a scenario that could not run or be compared."""
    suite = ET.Element("testsuite", name=name, tests="1", failures="0", errors="1", skipped="0", time="0")
    case = ET.SubElement(suite, "testcase", classname=f"{CLASS_PREFIX}.{name}", name="run", time="0")
    ET.SubElement(case, "error", type="RunFailed", message=message).text = message
    return suite


def write_junit(path: Path, suites: list[ET.Element], name: str = "ballscrew") -> Path:
    """Write ``<testsuites>`` holding ``suites`` to ``path`` (UTF-8, with an XML declaration)."""
    root = ET.Element("testsuites", name=name,
                      tests=str(sum(int(s.get("tests")) for s in suites)),
                      failures=str(sum(int(s.get("failures")) for s in suites)),
                      errors=str(sum(int(s.get("errors")) for s in suites)))
    root.extend(suites)
    ET.indent(root)
    tmp = path.with_name(f".{path.name}.partial")
    ET.ElementTree(root).write(tmp, encoding="utf-8", xml_declaration=True)
    tmp.replace(path)
    return path
