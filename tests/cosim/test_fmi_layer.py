"""The FMI stage knows nothing of the coupling or the scenario: no module of ``ballscrew_cosim.fmi``
imports them, at the top or inside a function (AST of every module; the coupling may import fmi)."""
from __future__ import annotations

import ast

from helpers import ROOT

FMI = ROOT / "master" / "ballscrew_cosim" / "fmi"
FORBIDDEN = ("ballscrew_cosim.coupling", "ballscrew_cosim.scenario")


def _imported(path) -> set[str]:
    """Absolute names of the ``ballscrew_cosim`` modules a file of ``ballscrew_cosim.fmi`` imports."""
    package = "ballscrew_cosim." + ".".join(path.relative_to(FMI.parent).parent.parts)
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                out.add(".".join(base + ([node.module] if node.module else [])))
            else:
                out.add(node.module or "")
        elif isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
    return out


def test_fmi_imports_neither_coupling_nor_scenario():
    files = sorted(FMI.rglob("*.py"))
    assert len(files) >= 8  # the call layer, variables, instance, build, model description, SSP, libcosim, ...
    upward = {(str(f.relative_to(FMI)), name) for f in files for name in _imported(f)
              if name.startswith(FORBIDDEN)}
    assert upward == set()


def test_relative_imports_resolve_as_python_does():
    """The resolution above, checked on a known edge (else the first test could pass vacuously)."""
    assert "ballscrew_cosim.fmi.calls" in _imported(FMI / "backend.py")
    assert "ballscrew_cosim.files" in _imported(FMI / "build.py")
