"""``ballscrew build-fmus``: the two FMUs of one FMI version, rebuilt only when a source or the rig changed.

FMI 2.0 with pythonfmu into ``<out>/<FMU>.fmu``, FMI 3.0 with pythonfmu3 into ``<out>/fmi3/<FMU>.fmu``
(the same model adapters behind the one front end ``ballscrew_slave.guard`` for both versions; one content
hash file per version). The builder's modelDescription.xml is post-processed
(:mod:`.model_description`) and the Linux binary replaced by the native loader (:mod:`.native`). The
build runs in a child Python process, so the builders' imports never stay in the caller's interpreter.
"""
from __future__ import annotations

import ast
import fcntl
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from ballscrew_rig.vocabulary import FMI_VERSIONS

from ..files import file_sha256, stat_signature, write_text_umask
from .model_description import postprocess_model_description
from .variables import MECHANICAL_FMU, THERMAL_FMU
from .embedding import (
    OWN_PACKAGES,
    EmbeddingError,
    embedded_modules,
    requirements,
    third_party_imports,
)

FMU_SLAVES = {
    2: {THERMAL_FMU: "ballscrew_thermal.fmi2_slave", MECHANICAL_FMU: "ballscrew_mechanical.fmi2_slave"},
    3: {THERMAL_FMU: "ballscrew_thermal.fmi3_slave", MECHANICAL_FMU: "ballscrew_mechanical.fmi3_slave"},
}
"""FMI version -> model identifier (= slave class name, the same in both versions) -> the module that
defines the slave class."""
FMU_NAMES = tuple(FMU_SLAVES[2])
FMU_BUILDER_PACKAGE = {2: "pythonfmu", 3: "pythonfmu3"}
"""FMI version -> the package whose ``FmuBuilder`` builds the FMU (and which it embeds)."""
BUILD_OPTIONS = {
    2: {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True},
    # pythonfmu3 0.3.4 writes canHandleVariableCommunicationStepSize from the wrong option (the last
    # common option's default, false) unless it is given: the FMUs take any step size
    3: {"canGetAndSetFMUState": True, "canSerializeFMUState": True, "canHandleVariableCommunicationStepSize": True},
}
"""FMI version -> capability flags of the ``CoSimulation`` element (the builders' keyword names)."""
FMI3_FOLDER = "fmi3"
"""Subfolder of the output folder for the FMI 3.0 FMUs (same file names as the FMI 2.0 ones)."""
"""FMUs whose outputs depend on no input directly (the thermal outputs are states)."""
HASH_FILE = "fmu_sources.sha256.json"
"""The FMU's GUID (FMI 3.0: instantiation token) for its native loader (FMPy's simulate_fmu unpacks
resources/ but not modelDescription.xml)."""
BUILD_TAG_LENGTH = 12
_HERE = Path(__file__).resolve().parent
_NATIVE = _HERE / "native"
VENDORING_FILES = (_HERE / "build.py", _HERE / "embedding.py", _HERE / "runtime.py")
"""The files that decide what a vendor package holds (the module walk, the import rewriting, its ``__init__``)."""
_COMMON_BUILDER_FILES = (*VENDORING_FILES, _HERE / "model_description.py", _NATIVE / "__init__.py",
                         *sorted(_NATIVE.glob("*.h")))
BUILDER_FILES = {version: (*_COMMON_BUILDER_FILES, _NATIVE / f"fmi{version}_loader.c") for version in FMI_VERSIONS}
"""FMI version -> files of the builder itself (the native loader's source of that version, and the
native headers, which either loader may include): a change in any of them changes every FMU of that version."""

def check_fmi_version(fmi_version: int) -> int:
    """``fmi_version`` if it is one of ``ballscrew_rig.vocabulary.FMI_VERSIONS``, else UserInputError."""
    from ballscrew_rig import UserInputError

    if fmi_version not in FMI_VERSIONS:
        raise UserInputError(f"fmi_version {fmi_version!r} is not an FMI version the FMUs are built for; "
                             f"allowed: {', '.join(map(str, FMI_VERSIONS))}")
    return fmi_version


def fmu_folder(out_dir: Path, fmi_version: int = 2) -> Path:
    """Folder of the FMUs of one FMI version in an output folder (FMI 3.0: its ``fmi3/``)."""
    return Path(out_dir) if check_fmi_version(fmi_version) == 2 else Path(out_dir) / FMI3_FOLDER


def embedded_files(fmi_version: int = 2) -> dict[str, dict[str, Path]]:
    """Per FMU: module name -> source file of every own module its slaves reach, those of both FMI
    versions (:func:`code_tag`: an FMU of either version vendors the same package)."""
    check_fmi_version(fmi_version)
    return {name: vendored_modules(name) for name in FMU_NAMES}


def vendored_modules(name: str) -> dict[str, Path]:
    """Module name -> source file of every own module the slave of FMU ``name`` reaches, in either FMI
    version (the two front ends differ by one class line each, ``fmi2_slave`` / ``fmi3_slave``)."""
    modules: dict[str, Path] = {}
    for version in FMI_VERSIONS:
        modules.update(embedded_modules(FMU_SLAVES[version][name]))
    return dict(sorted(modules.items()))


def sources_hash(rig_path: Path | None = None, fmi_version: int = 2) -> str:
    """SHA-256 over everything that goes into either FMU of one FMI version: the embedded modules (by
    module name), the rig, the builder, the FMU builder package's version and the Python environment
    the FMUs will use.

    The coupling-node table depends on the thermal package, which is why one hash covers both FMUs.
    Every ``ballscrew run`` on FMUs checks it; within one process it is worked out again only when a
    file it covers, or a folder holding one, changed (:func:`ballscrew_cosim.files.stat_signature`):
    finding the embedded modules alone takes some 4 ms of file lookups.
    """
    from ballscrew_rig import default_rig_path

    key = (str(Path(rig_path or default_rig_path()).absolute()), check_fmi_version(fmi_version))
    known = _SOURCES_HASHES.get(key)
    if known is not None and stat_signature(known[1]) == known[2]:
        return known[0]
    digest, files = _sources_hash(Path(key[0]), fmi_version)
    signature = stat_signature(files)
    if signature is not None:
        if len(_SOURCES_HASHES) >= MAX_SOURCES_HASHES:  # a sweep over rig values: a rig file per point
            _SOURCES_HASHES.clear()
        _SOURCES_HASHES[key] = (digest, files, signature)
    return digest


_SOURCES_HASHES: dict[tuple[str, int], tuple[str, tuple[Path, ...], tuple]] = {}
"""(rig file, FMI version) -> (content hash, the files it covers, their stat signature)."""
MAX_SOURCES_HASHES = 64


def _sources_hash(rig_path: Path, fmi_version: int) -> tuple[str, tuple[Path, ...]]:
    import importlib

    builder = importlib.import_module(FMU_BUILDER_PACKAGE[fmi_version])
    h = hashlib.sha256()
    items = {f"builder/{p.name}": p for p in BUILDER_FILES[fmi_version]}
    items["rig.yaml"] = rig_path
    for modules in embedded_files(fmi_version).values():
        items.update(modules)
    _hash_files(h, items)
    h.update(f"FMI {fmi_version}; {builder.__name__} {builder.__version__}; python {sys.version}; "
             f"prefix {sys.prefix}".encode())
    return h.hexdigest(), tuple(items.values())


def _hash_files(h: hashlib._Hash, files: dict[str, Path]) -> None:
    """Feed ``h`` each key and the SHA-256 of its file, in key order."""
    for key in sorted(files):
        h.update(key.encode() + b"\0" + file_sha256(files[key]).encode() + b"\0")


def build_fmus(out_dir: Path, force: bool = False, rig_path: Path | None = None,
               fmi_version: int = 2) -> dict[str, Path]:
    """Write ``BallScrewThermal.fmu`` and ``BallScrewMechanical.fmu`` of one FMI version.

    Parameters
    ----------
    out_dir
        Target folder (created); the FMI 3.0 FMUs go to its subfolder ``fmi3/``.
    force
        Rebuild even if the stored content hash matches.
    rig_path
        Rig file the FMUs embed; default: the shipped WZL rig.
    fmi_version
        2 (FMI 2.0, pythonfmu) or 3 (FMI 3.0, pythonfmu3, arrays); ``ballscrew_rig.vocabulary.FMI_VERSIONS``.

    Returns
    -------
    dict
        FMU name -> path.
    """
    from ballscrew_rig import default_rig_path

    rig_path = Path(rig_path or default_rig_path()).resolve()
    out_dir = fmu_folder(out_dir, fmi_version)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {name: out_dir / f"{name}.fmu" for name in FMU_NAMES}
    digest = sources_hash(rig_path, fmi_version)
    stamp = out_dir / HASH_FILE
    if not force and _current(stamp, digest, paths):
        return paths
    # one build at a time per folder (two CLI runs, two test workers, the workers of a sweep): the
    # second waits for the first and then finds its FMUs current
    with open(out_dir / ".build.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if force or not _current(stamp, digest, paths):
            _build(rig_path, digest, fmi_version, paths, stamp)
    return paths


def _current(stamp: Path, digest: str, paths: dict[str, Path]) -> bool:
    """The FMUs in ``paths`` exist and the stamp beside them holds ``digest``."""
    if not (stamp.is_file() and all(p.is_file() for p in paths.values())):
        return False
    try:
        return json.loads(stamp.read_text()).get("sha256") == digest
    except (OSError, ValueError):
        return False


def _build(rig_path: Path, digest: str, fmi_version: int, paths: dict[str, Path], stamp: Path) -> None:
    """Build the FMUs in a subprocess and move them into place, the stamp last."""
    stamp.unlink(missing_ok=True)
    with tempfile.TemporaryDirectory(prefix="ballscrew_fmu_build_") as tmp:
        cmd = [sys.executable, "-m", "ballscrew_cosim.fmi.build", str(tmp), str(rig_path), str(fmi_version)]
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            raise RuntimeError(f"building the FMI {fmi_version} FMUs failed: {proc.stderr.strip().splitlines()[-1:]}\n"
                               f"{proc.stderr[-4000:]}")
        for name, target in paths.items():
            _copy_whole(Path(tmp) / "out" / f"{name}.fmu", target)
    write_text_umask(stamp, json.dumps({"sha256": digest, "fmus": {n: p.name for n, p in paths.items()}}, indent=2))


def _copy_whole(source: Path, target: Path) -> None:
    """Copy ``source`` to ``target`` through a file beside it: ``target`` is the old FMU or the whole new
    one, and a failed copy (a full disk) leaves no ``.part`` file."""
    part = target.with_name(f".{target.name}.{os.getpid()}-{os.urandom(4).hex()}.part")
    try:
        shutil.copyfile(source, part)
        os.replace(part, target)
    except BaseException:
        part.unlink(missing_ok=True)
        raise


def fmu_version_info(out_dir: Path, fmi_version: int = 2) -> dict[str, str]:
    """Content hash of the built FMUs of one FMI version (for scenario.resolved.yaml)."""
    stamp = fmu_folder(out_dir, fmi_version) / HASH_FILE
    try:
        digest = json.loads(stamp.read_text()).get("sha256", "")
    except (OSError, ValueError):
        digest = ""
    return {f"{name}.fmu": f"0.1.0+{digest[:12]}" for name in FMU_NAMES}


# -- the child process ---------------------------------------------------------------------------
def coupling_table_json(rig_path: Path) -> str:
    """The coupling-node table of a rig as JSON (arrays of (z, r) [m]; floats round-trip exactly)."""
    import numpy as np
    from ballscrew_rig import load_rig
    from ballscrew_thermal import coupling_node_table

    rig = load_rig(rig_path)
    table = coupling_node_table(rig)
    data = {k: np.asarray(table[k], dtype=float).reshape(-1, 2).tolist() for k in ("spindle", "nut", "counternut")}
    data["balls"] = rig.balls_total
    data["rig_sha256"] = hashlib.sha256(Path(rig_path).read_bytes()).hexdigest()
    return json.dumps(data)


def vendor_source(text: str, vendor: str, where: str) -> str:
    """``text`` with every ``from <own package>…`` import rewritten to ``from <vendor>.<own package>…``.

    Raises
    ------
    EmbeddingError
        A plain ``import <own package>`` (it would bind another name once vendored).
    """
    lines = text.splitlines(keepends=True)
    for node in ast.walk(ast.parse(text, filename=where)):
        if isinstance(node, ast.Import) and any(a.name.split(".")[0] in OWN_PACKAGES for a in node.names):
            raise EmbeddingError(f"{where}:{node.lineno}: write 'from <package> import ...' instead of "
                                 "'import <package>' for the FMU's vendored packages")
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module.split(".")[0] in OWN_PACKAGES:
            i = node.lineno - 1
            lines[i], n = re.subn(rf"\bfrom\s+{re.escape(node.module)}\b", f"from {vendor}.{node.module}",
                                  lines[i], count=1)
            if n != 1:
                raise EmbeddingError(f"{where}:{node.lineno}: cannot vendor this import statement")
    return "".join(lines)


def code_tag(modules: dict[str, Path], requirements_json: str) -> str:
    """The part of an FMU's embedded module names that names its code: sha256[:12] of the vendored
    modules (names and contents, :func:`vendored_modules`), their requirements and the files that
    write the vendor package (:data:`VENDORING_FILES`).

    Not the FMI version, the rig, the coupling table or the Python environment: every build of the
    same code (FMI 2.0 or 3.0, another rig, another venv, a rebuild) vendors byte for byte the same
    package under the same name, so its numba kernels, cached per package name
    (:mod:`ballscrew_rig.compile_cache`), are compiled once for all of them, and two such FMUs in one
    process share the imported modules, which are the same code. Builds of other code get other
    names and run their own code side by side. The entry module (:func:`entry_module`) is the one
    file per FMI version.
    """
    h = hashlib.sha256()
    _hash_files(h, {**{f"vendoring/{p.name}": p for p in VENDORING_FILES}, **modules})
    h.update(requirements_json.encode())
    return h.hexdigest()[:BUILD_TAG_LENGTH]


def vendor_package(name: str, tag: str) -> str:
    """Name of one FMU's vendor package (``tag``: :func:`code_tag`)."""
    return f"{name}_{tag}_src"


def entry_module(name: str, tag: str, fmi_version: int) -> str:
    """Name of one FMU's entry module (``slavemodule.txt``): one per FMI version of the same code,
    as its text differs (pythonfmu re-executes it, pythonfmu3 looks for the class line in it)."""
    return f"{name}_{tag}_fmi{fmi_version}"


def _entry_module_text(name: str, slave_module: str, vendor: str, fmi_version: int) -> str:
    if fmi_version == 2:
        return (f'''"""Entry module of {name}.fmu (FMI 2.0; written by ballscrew build-fmus; pythonfmu imports it)."""
from {vendor} import check_requirements, hold_entry_namespace

hold_entry_namespace(globals())  # pythonfmu's findClass releases one reference to it per instantiation
check_requirements("{name}")

from {vendor}.{slave_module} import {name}  # noqa: E402
from {vendor}.ballscrew_slave.native_calls import take_created_slave  # noqa: E402 - for the native loader

__all__ = ["{name}", "take_created_slave"]
''')
    # pythonfmu3 takes the slave class from the first line of the entry file that matches
    # "class <name>(... Fmi3Slave ...):" (its builder and its C++ loader alike), so the class is
    # declared here: the front end's slave class (an Fmi3Slave already) under the same name
    return (f'''"""Entry module of {name}.fmu (FMI 3.0; written by ballscrew build-fmus; pythonfmu3 imports it)."""
from {vendor} import check_requirements

check_requirements("{name}")

from pythonfmu3 import Fmi3Slave  # noqa: E402

from {vendor}.{slave_module} import {name} as FrontEndSlave  # noqa: E402
from {vendor}.ballscrew_slave.native_calls import take_created_slave  # noqa: E402 - for the native loader


class {name}(FrontEndSlave, Fmi3Slave):
    """The FMI 3.0 slave class of {name}.fmu: the front end's, declared here for pythonfmu3 to find."""


__all__ = ["{name}", "take_created_slave"]
''')


def _stage(name: str, stage: Path, rig_path: Path, table_json: str, fmi_version: int) -> tuple[Path, list[Path]]:
    """Write one FMU's resources into ``stage``; return the entry script and the builder's project files.

    ``resources/`` holds the entry module ``<FMU>_<code>_fmi<version>.py`` (``slavemodule.txt`` names it; it checks
    the Python environment and imports the slave class, FMI 3.0: declares it as a subclass of the
    front end's slave class, where pythonfmu3's class finder looks); the vendor package
    ``<FMU>_<code>_src/``, the copy of the modules the slaves of both FMI versions reach (:mod:`.embedding`) with their
    imports of our packages rewritten to ``<FMU>_<code>_src.…`` (``<code>``: :func:`code_tag`, so
    builds of other code run their own code in one process, and builds of the same code share it),
    its ``__init__`` :mod:`.runtime` and ``requirements.json``; ``requirements.txt``,
    ``rig.yaml`` and ``coupling_nodes.json`` (computed here, so the mechanical FMU never imports
    thermal code).
    """
    slave_module = FMU_SLAVES[fmi_version][name]
    modules = vendored_modules(name)
    reqs = requirements(third_party_imports(list(modules.values())))
    requirements_json = json.dumps(reqs, indent=1, sort_keys=True) + "\n"
    tag = code_tag(modules, requirements_json)
    vendor = vendor_package(name, tag)
    root = stage / vendor
    root.mkdir(parents=True)
    for module, src in modules.items():
        parts = module.split(".")
        target = root.joinpath(*parts[:-1], parts[-1] + ".py") if src.name != "__init__.py" \
            else root.joinpath(*parts, "__init__.py")
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(vendor_source(src.read_text(encoding="utf-8"), vendor, module), encoding="utf-8")
    shutil.copyfile(_HERE / "runtime.py", root / "__init__.py")
    (root / "requirements.json").write_text(requirements_json, encoding="utf-8")
    (stage / "requirements.txt").write_text(
        f"# Python packages {name}.fmu imports (generated by ballscrew build-fmus from its code)\n"
        + "".join(f"{req}\n" for req in sorted(set(reqs.values()), key=str.lower)), encoding="utf-8")
    (stage / "rig.yaml").write_bytes(rig_path.read_bytes())
    (stage / "coupling_nodes.json").write_text(table_json, encoding="utf-8")
    entry = stage / f"{entry_module(name, tag, fmi_version)}.py"
    entry.write_text(_entry_module_text(name, slave_module, vendor, fmi_version), encoding="utf-8")
    return entry, [root, stage / "rig.yaml", stage / "coupling_nodes.json", stage / "requirements.txt"]


def _build_one(name: str, work: Path, rig_path: Path, table_json: str, fmi_version: int) -> Path:
    import importlib

    from ballscrew_slave.spec import unit_of

    from .native import install_native_loader

    stage = work / "stage" / name
    entry, project_files = _stage(name, stage, rig_path, table_json, fmi_version)
    out = work / "out"
    out.mkdir(exist_ok=True)
    builder = importlib.import_module(FMU_BUILDER_PACKAGE[fmi_version]).FmuBuilder
    dest = out / f"{name}.fmu" if fmi_version == 2 else out  # pythonfmu3 takes the folder
    fmu = Path(builder.build_FMU(entry, dest=dest, project_files=project_files, **BUILD_OPTIONS[fmi_version]))
    slave = getattr(importlib.import_module(FMU_SLAVES[fmi_version][name]), name)
    units = unit_of(slave.ADAPTER, stage)
    postprocess_model_description(fmu, name, units, fmi_version)
    install_native_loader(fmu, name, fmi_version)  # reads the final modelDescription.xml
    return fmu


def _main(argv: list[str]) -> int:
    work, rig_path, fmi_version = Path(argv[0]), Path(argv[1]), int(argv[2])
    table_json = coupling_table_json(rig_path)
    for name in FMU_NAMES:
        _build_one(name, work, rig_path, table_json, fmi_version)
    return 0


if __name__ == "__main__":
    raise SystemExit(_main(sys.argv[1:]))
