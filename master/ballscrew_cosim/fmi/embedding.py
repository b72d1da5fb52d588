"""What an FMU embeds: the modules its slave reaches, and the requirements those modules import.

The builder follows every ``import`` (module level and inside functions) from the slave module
through our own packages, so an FMU carries only the modules its slaves (both FMI versions' front
ends, :func:`ballscrew_cosim.fmi.build.vendored_modules`) can run (not, say, the mechanical
package's plotting helpers) and its ``requirements.txt`` lists exactly the third-party
distributions those modules import, mapped from import names to distributions by
``importlib.metadata`` and pinned with this project's own lower bounds.
"""
from __future__ import annotations

import ast
import functools
import importlib.metadata as metadata
import importlib.util
import os
import re
import sys
from pathlib import Path

OWN_PACKAGES = ("ballscrew_rig", "ballscrew_slave", "ballscrew_thermal", "ballscrew_mechanical")
"""The project's packages an FMU may embed (vendored under a per-build name)."""
EMBEDDED_BY_PYTHONFMU = ("pythonfmu", "pythonfmu3")
"""Packages the FMU builders copy into every FMU's resources themselves (pythonfmu for FMI 2.0,
pythonfmu3 for FMI 3.0): the FMI front ends import them, and they are no requirement of the FMU."""
DISTRIBUTION = "ballscrew-cosim"


class EmbeddingError(RuntimeError):
    """The slave's imports cannot be embedded (a plain ``import`` of an own package, a missing module)."""


@functools.lru_cache(maxsize=None)
def package_folder(package: str) -> Path:
    """Folder of an importable package (a checkout, an editable or a wheel install alike); looked
    up once per process (``ballscrew run`` checks the FMUs' content hash, and so walks the embedded
    modules, every run: 490 lookups)."""
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        raise EmbeddingError(f"package {package} is not importable")
    return Path(list(spec.submodule_search_locations)[0])


def module_file(module: str) -> Path | None:
    """Source file of an own module (``pkg/sub.py`` or ``pkg/sub/__init__.py``), None if there is none.

    Looked for afresh on every call (a file may come or go between two runs of one process), with
    plain ``os.path`` strings: the walk asks for some 500 candidates per content hash, and building
    them as ``pathlib`` objects was 15 ms of every ``ballscrew run``."""
    for candidate in _candidates(module):
        if os.path.isfile(candidate):
            return _path(candidate)
    return None


@functools.lru_cache(maxsize=4096)
def _candidates(module: str) -> tuple[str, str]:
    top, *rest = module.split(".")
    base = os.path.join(str(package_folder(top)), *rest)
    return base + ".py", os.path.join(base, "__init__.py")


@functools.lru_cache(maxsize=4096)
def _path(file: str) -> Path:
    return Path(file)


def _imports(path: Path, module: str) -> list[tuple[str, tuple[str, ...]]]:
    """(absolute module, imported names) of every import statement in a file (parsed once per
    file version: ``ballscrew run`` checks the FMUs' content hash, and so this walk, every run)."""
    st = path.stat()
    return _parsed_imports(str(path), module, st.st_mtime_ns, st.st_size)


@functools.lru_cache(maxsize=512)
def _parsed_imports(file: str, module: str, mtime_ns: int, size: int) -> list[tuple[str, tuple[str, ...]]]:
    path = Path(file)
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name, ()) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            found.append((target, tuple(alias.name for alias in node.names)))
    return found


def embedded_modules(entry: str) -> dict[str, Path]:
    """Every own module reachable from ``entry`` (module name -> file), parents included."""
    seen: dict[str, Path] = {}
    todo = [entry]
    while todo:
        module = todo.pop()
        if module in seen or module.split(".")[0] not in OWN_PACKAGES:
            continue
        path = module_file(module)
        if path is None:
            raise EmbeddingError(f"module {module} (imported by the FMU slave) has no source file")
        seen[module] = path
        parts = module.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts))]
        for target, names in _imports(path, module):
            if target.split(".")[0] in OWN_PACKAGES:
                todo.append(target)
                todo += [f"{target}.{name}" for name in names if module_file(f"{target}.{name}") is not None]
    return dict(sorted(seen.items()))


def third_party_imports(files: list[Path]) -> set[str]:
    """Top-level names of all absolute imports in ``files`` that are neither stdlib nor embedded."""
    names = set()
    for path in files:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
            if isinstance(node, ast.Import):
                names |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n not in OWN_PACKAGES + EMBEDDED_BY_PYTHONFMU}


def _own_bounds() -> dict[str, str]:
    """Normalised distribution name -> this project's requirement string (e.g. 'numba>=0.60')."""
    bounds = {}
    for req in metadata.requires(DISTRIBUTION) or []:
        if ";" in req:  # extras (test, dev) are not runtime requirements of an FMU
            continue
        name = re.split(r"[<>=!~\[ ]", req, maxsplit=1)[0]
        bounds[_normalise(name)] = req.replace(" ", "")
    return bounds


def _normalise(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def requirements(import_names: set[str]) -> dict[str, str]:
    """Import name -> pip requirement (this project's bound, or '>=' the installed version)."""
    distributions = metadata.packages_distributions()
    bounds = _own_bounds()
    out = {}
    for name in sorted(import_names):
        dists = distributions.get(name)
        if not dists:
            raise EmbeddingError(f"import '{name}' of the FMU code belongs to no installed distribution")
        dist = dists[0]
        out[name] = bounds.get(_normalise(dist), f"{dist}>={metadata.version(dist)}")
    return out
