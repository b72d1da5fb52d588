"""docs/python_api.md is a notebook that runs: every ``python`` block in order, in one namespace, in a
folder holding the project's ``scenarios/``; what each block prints must equal the ``text`` block
under it (words exactly, numbers to 0.1 %: the page shows them rounded)."""
from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re

import pytest
from helpers import ROOT

pytestmark = [pytest.mark.slow, pytest.mark.subprocess]

DOC = ROOT / "docs" / "python_api.md"
BLOCK = re.compile(r"^```(\w+)\n(.*?)^```$", re.DOTALL | re.MULTILINE)
NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")
REL_TOL = 1e-3
"""Numbers as printed on the page: rounded there, and the models' results move by solver noise only."""


def doc_blocks() -> list[tuple[str, str | None]]:
    """(python code, the text block right after it or None) for every python block of the page."""
    blocks = BLOCK.findall(DOC.read_text(encoding="utf-8"))
    out = []
    for i, (lang, body) in enumerate(blocks):
        if lang == "python":
            nxt = blocks[i + 1] if i + 1 < len(blocks) else None
            out.append((body, nxt[1] if nxt is not None and nxt[0] == "text" else None))
    return out


def same_output(printed: str, expected: str) -> bool:
    """The words equal, and each number within :data:`REL_TOL` of the page's (integers exactly)."""
    if NUMBER.sub("#", printed).split() != NUMBER.sub("#", expected).split():
        return False
    for got, want in zip(NUMBER.findall(printed), NUMBER.findall(expected)):
        if re.fullmatch(r"[-+]?\d+", want):
            if int(got) != int(want):
                return False
        else:
            # half the last printed digit of a fixed-point number (rounded on the page); relative only with an exponent
            shown = 0.5 * 10 ** -len(want.split(".")[1]) if "." in want and "e" not in want.lower() else 0.0
            if not math.isclose(float(got), float(want), rel_tol=REL_TOL, abs_tol=shown):
                return False
    return True


def test_same_output_can_fail():
    """Negative control of the comparison itself."""
    assert same_output("T1 22.97 degC", "T1 22.97 degC")
    assert not same_output("T1 23.10 degC", "T1 22.97 degC")
    assert not same_output("T2 22.97 degC", "T1 22.97 degC")
    assert not same_output("T1 22.97 K", "T1 22.97 degC")
    assert same_output("below 1e-6: True", "below 1e-6: True") and not same_output("below 1e-5", "below 1e-6")


def test_every_python_block_of_the_page_runs_and_prints_what_it_shows(tmp_path):
    blocks = doc_blocks()
    assert len(blocks) >= 6 and all(expected is not None for _, expected in blocks)
    (tmp_path / "scenarios").symlink_to(ROOT / "scenarios")
    namespace: dict = {"__name__": "__doc_example__"}
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        for code, expected in blocks:
            buf = io.StringIO()
            with contextlib.redirect_stdout(buf):
                exec(compile(code, str(DOC), "exec"), namespace)  # noqa: S102 - the page's own example
            assert same_output(buf.getvalue(), expected), f"{code}\nprinted:\n{buf.getvalue()}\npage:\n{expected}"
    finally:
        os.chdir(cwd)
    # the folder the page wrote holds the run's page: every load case's numbers exactly (data-value is
    # the repr of the float, results/html.table); quick.yaml has outputs.plots: false, so no figures
    folder = tmp_path / "results" / "quick_api"
    page = (folder / "report.html").read_text()
    cases = json.loads((folder / "summary.json").read_text())["load_cases"]
    assert cases and 'id="no-figures"' in page
    for case in cases:
        for key in ("axial_load_N", "displacement_cold_um", "displacement_warm_um"):
            assert f'data-value="{case[key]!r}"' in page, (key, case[key])
