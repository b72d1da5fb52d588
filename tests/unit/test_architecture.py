"""The code reads like its architecture: dependencies point one way, units stay small.

Walks every module of the project's packages (found from ``pyproject.toml``'s ``package-dir``, so a
new package is covered without editing this file), imports inside function bodies included, and
checks the layering of docs/architecture.md, the absence of import circles and the size limits.
"""
from __future__ import annotations

import ast
import tomllib
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

MAX_MODULE_LINES = 450
MAX_FUNCTION_LINES = 60
COMPILED_DECORATORS = {"njit", "jit", "vectorize", "guvectorize", "cfunc"}

# Layers from the bottom (0) up; docs/architecture.md draws the same table. A module may import a
# module of its own layer or a lower one. The longest matching prefix decides a module's layer.
LAYERS: dict[str, int] = {
    "ballscrew_rig": 0,
    "ballscrew_slave": 1,
    "ballscrew_thermal": 2,
    "ballscrew_mechanical": 2,
    "ballscrew_cosim.fmi": 3,
    "ballscrew_cosim.files": 3,
    "ballscrew_cosim.interrupts": 3,
    "ballscrew_cosim.blas_threads": 3,
    "ballscrew_cosim.version": 3,
    "ballscrew_cosim.scenario": 4,
    "ballscrew_cosim.coupling": 5,
    "ballscrew_cosim.output_folder": 6,
    "ballscrew_cosim.calibration": 6,
    "ballscrew_cosim.results": 6,
    "ballscrew_cosim.plots": 6,
    "ballscrew_cosim.run": 7,
    "ballscrew_cosim.sweep": 8,
    "ballscrew_cosim.convergence": 8,
    "ballscrew_cosim.results.regress": 8,
    "ballscrew_cosim.results.suite": 8,
    "ballscrew_cosim.results.cli": 9,
    "ballscrew_cosim.api": 9,
    "ballscrew_cosim.cli": 9,
    "ballscrew_cosim.__main__": 9,
    "ballscrew_cosim": 9,
}
# Within the model layer only the FMU adapters reach the slave runtime; the models know nothing of
# each other.
SLAVE_ADAPTERS = ("fmu_adapter", "fmi2_slave", "fmi3_slave")


@cache
def package_dirs() -> dict[str, Path]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    return {name: ROOT / path for name, path in config["package-dir"].items()}


@cache
def modules() -> dict[str, Path]:
    """Dotted module name -> file, for every module of the project's packages."""
    found = {}
    for package, folder in package_dirs().items():
        for path in sorted(folder.rglob("*.py")):
            parts = [package, *path.relative_to(folder).with_suffix("").parts]
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join(parts)] = path
    return found


def _is_package(name: str) -> bool:
    return modules()[name].name == "__init__.py"


def _resolve(importer: str, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = importer.split(".")
    if not _is_package(importer):
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _own(name: str) -> str | None:
    """The longest prefix of ``name`` that is one of our modules, or None (a third-party import)."""
    parts = name.split(".")
    while parts:
        candidate = ".".join(parts)
        if candidate in modules():
            return candidate
        parts.pop()
    return None


@cache
def import_edges() -> dict[str, set[str]]:
    """Module -> our modules it imports (module level, function bodies and TYPE_CHECKING blocks)."""
    edges: dict[str, set[str]] = {}
    for name, path in modules().items():
        targets: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets.update(filter(None, (_own(alias.name) for alias in node.names)))
            elif isinstance(node, ast.ImportFrom):
                origin = _resolve(name, node)
                for alias in node.names:
                    target = _own(f"{origin}.{alias.name}") or _own(origin)
                    if target:
                        targets.add(target)
        targets.discard(name)
        edges[name] = targets
    return edges


def layer_of(name: str) -> int | None:
    parts = name.split(".")
    while parts:
        layer = LAYERS.get(".".join(parts))
        if layer is not None:
            return layer
        parts.pop()
    return None


def test_every_module_has_a_layer():
    """A new package or top-level module must be placed in LAYERS (and in docs/architecture.md)."""
    assert modules(), "no modules found: pyproject's package-dir changed?"
    unplaced = sorted(name for name in modules() if layer_of(name) is None)
    assert not unplaced, f"modules in no layer: {unplaced}"


def test_imports_point_down():
    upward = sorted(f"{src} (layer {layer_of(src)}) -> {dst} (layer {layer_of(dst)})"
                    for src, targets in import_edges().items() for dst in targets
                    if (layer_of(dst) or 0) > (layer_of(src) or 0))
    assert not upward, "imports pointing up:\n" + "\n".join(upward)


def test_models_reach_only_the_rig_and_the_slave_runtime_from_their_adapters():
    wrong = []
    for src, targets in import_edges().items():
        top, _, rest = src.partition(".")
        if top not in ("ballscrew_thermal", "ballscrew_mechanical"):
            continue
        for dst in targets:
            other_model = dst.split(".")[0] in ("ballscrew_thermal", "ballscrew_mechanical") and not dst.startswith(top)
            runtime = dst.startswith("ballscrew_slave") and rest.split(".")[-1] not in SLAVE_ADAPTERS
            if other_model or runtime:
                wrong.append(f"{src} -> {dst}")
    assert not wrong, "model cores importing another model or the FMI slave runtime:\n" + "\n".join(sorted(wrong))


def _strongly_connected(edges: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components with more than one member."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in edges.get(node, ()):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for node in sorted(edges):
        if node not in index:
            visit(node)
    return components


def test_strongly_connected_finds_a_planted_circle():
    """Negative control: the circle detector is not vacuous."""
    assert _strongly_connected({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_circles():
    # A package's __init__ that re-exports its submodules is an edge package -> submodule; a
    # submodule importing its own package's __init__ back is a real circle (import-order fragile).
    circles = _strongly_connected(import_edges())
    assert not circles, "import circles:\n" + "\n".join(" <-> ".join(c) for c in circles)


def _is_compiled(node: ast.FunctionDef) -> bool:
    for decorator in node.decorator_list:
        target = decorator.func if isinstance(decorator, ast.Call) else decorator
        name = target.attr if isinstance(target, ast.Attribute) else getattr(target, "id", "")
        if name in COMPILED_DECORATORS:
            return True
    return False


@pytest.mark.parametrize("limit", ["module", "function"])
def test_size_limits(limit):
    too_long = []
    for name, path in modules().items():
        text = path.read_text()
        if limit == "module":
            lines = len(text.splitlines())
            if lines > MAX_MODULE_LINES:
                too_long.append(f"{name}: {lines} lines")
            continue
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not _is_compiled(node):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    too_long.append(f"{name}.{node.name}: {lines} lines")
    assert not too_long, f"over the {limit} limit:\n" + "\n".join(sorted(too_long))


def test_compiled_kernels_say_why_they_are_long():
    """A compiled kernel over the function limit carries a comment line right above its decorator."""
    silent = []
    for name, path in modules().items():
        text = path.read_text()
        lines = text.splitlines()
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef) and _is_compiled(node) \
                    and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES:
                first = min(d.lineno for d in node.decorator_list) - 2
                if first < 0 or not lines[first].lstrip().startswith("#"):
                    silent.append(f"{name}.{node.name}")
    assert not silent, f"long compiled kernels without a one-line reason above them: {silent}"


HISTORY_WORDS = ("issue ", "issues ")


def test_no_history_or_missing_files_in_the_source():
    """Comments say why and cite the source; history belongs in git, DESIGN.md is not shipped."""
    found = []
    for name, path in modules().items():
        for number, line in enumerate(path.read_text().splitlines(), 1):
            lowered = line.lower()
            if "design.md" in lowered or any(w + d in lowered for w in HISTORY_WORDS for d in "0123456789"):
                found.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()[:90]}")
    assert not found, "history or unshipped files cited:\n" + "\n".join(found)


def test_every_package_folder_is_in_the_distribution():
    """A package folder missing from pyproject's ``packages`` would be left out of a wheel install."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    folders = {name for name, path in modules().items() if path.name == "__init__.py"}
    assert folders - listed == set(), f"package folders not in pyproject's packages: {sorted(folders - listed)}"
    assert listed - folders == set(), f"pyproject lists packages that do not exist: {sorted(listed - folders)}"


def test_the_fmi_table_names_the_vocabulary_thermal_parameters():
    """The FMI variable table spells each thermal parameter's FMI name beside its field: the fields
    must be the vocabulary's names, in its order (one definition, the table only adds the FMI side)."""
    from ballscrew_rig.vocabulary import THERMAL_PARAMETER_NAMES
    from ballscrew_slave.variables import THERMAL_PARAMETERS

    assert tuple(field for _, field, _, _ in THERMAL_PARAMETERS) == THERMAL_PARAMETER_NAMES
