"""``ballscrew build-fmus``: the two pythonfmu FMUs, rebuilt only when a source or the rig changed.

Each FMU's ``resources/`` holds:

- the entry module ``<FMU>_<build>.py`` (pythonfmu's ``slavemodule.txt`` names it), which checks
  the Python environment and imports the slave class;
- the vendor package ``<FMU>_<build>_src/``: this build's copy of the modules the slave reaches
  (:mod:`ballscrew_cosim.fmi.embedding`), with their imports of ``ballscrew_rig``,
  ``ballscrew_thermal`` and ``ballscrew_mechanical`` rewritten to ``<FMU>_<build>_src.…``. One build is
  one set of module names, so two different builds in one process (FMPy shares the host's
  interpreter) run their own code; its ``__init__`` is :mod:`ballscrew_cosim.fmi.runtime`
  (requirements check) and ``requirements.json`` maps import names to pip requirements;
- ``requirements.txt`` generated from those imports, ``rig.yaml`` (the rig), and
  ``coupling_nodes.json`` (computed here with ``ballscrew_thermal.coupling_node_table`` so the
  mechanical FMU never imports thermal code).

pythonfmu's modelDescription.xml is then post-processed with lxml (unit definitions with display
units, units on every real variable, ``ModelStructure/InitialUnknowns``, a default experiment; its
GUID copied to ``resources/model_guid.txt`` for the loader's check), and
the Linux binary gets the native loader (:mod:`ballscrew_cosim.fmi.native`) so hosts without Python
can load it. The build runs in a child Python process, so pythonfmu's imports never leave modules
in the caller's interpreter (which may load the FMUs next, under FMPy).
"""
from __future__ import annotations

import ast
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

from ballscrew_rig.units import KELVIN_OFFSET_K, RAD_S_TO_RPM

from .embedding import (
    OWN_PACKAGES,
    EmbeddingError,
    embedded_modules,
    requirements,
    third_party_imports,
)

FMU_SLAVES = {"BallScrewThermal": "ballscrew_thermal.fmi2_slave",
              "BallScrewMechanical": "ballscrew_mechanical.fmi2_slave"}
"""Model identifier (= slave class name) -> the module that defines the slave class."""
FMU_NAMES = tuple(FMU_SLAVES)
HASH_FILE = "fmu_sources.sha256.json"
GUID_FILE = "resources/model_guid.txt"
"""The FMU's GUID for its native loader (FMPy's simulate_fmu unpacks resources/ but not modelDescription.xml)."""
BUILD_TAG_LENGTH = 12
_HERE = Path(__file__).resolve().parent
BUILDER_FILES = (_HERE / "build.py", _HERE / "embedding.py", _HERE / "runtime.py",
                 _HERE / "native" / "__init__.py", _HERE / "native" / "fmi2_loader.c")
"""Files of the builder itself: a change in any of them changes every FMU."""

# unit name -> (base-unit exponents, [(display unit, factor, offset)])
UNIT_DEFINITIONS = {
    "K": ({"K": 1}, [("degC", 1.0, -KELVIN_OFFSET_K)]),
    "rad/s": ({"rad": 1, "s": -1}, [("rpm", RAD_S_TO_RPM, 0.0)]),
    "rad/s2": ({"rad": 1, "s": -2}, [("rpm/s", RAD_S_TO_RPM, 0.0)]),
    "rad": ({"rad": 1}, [("deg", 180.0 / 3.141592653589793, 0.0)]),
    "m": ({"m": 1}, [("mm", 1000.0, 0.0), ("um", 1.0e6, 0.0)]),
    "N": ({"kg": 1, "m": 1, "s": -2}, []),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, []),
    "W": ({"kg": 1, "m": 2, "s": -3}, []),
    "J": ({"kg": 1, "m": 2, "s": -2}, []),
    "s": ({"s": 1}, [("min", 1.0 / 60.0, 0.0), ("h", 1.0 / 3600.0, 0.0)]),
    "Pa": ({"kg": 1, "m": -1, "s": -2}, [("MPa", 1.0e-6, 0.0)]),
    "W/(m2.K)": ({"kg": 1, "s": -3, "K": -1}, []),
    "1": ({}, []),
}
DEFAULT_DISPLAY = {"K": "degC", "rad/s": "rpm", "rad": "deg", "Pa": "MPa"}
DEFAULT_EXPERIMENT = {"BallScrewThermal": {"startTime": "0", "stopTime": "10800", "stepSize": "1"},
                      "BallScrewMechanical": {"startTime": "0", "stopTime": "10800", "stepSize": "300"}}


def embedded_files() -> dict[str, dict[str, Path]]:
    """Per FMU: module name -> source file of every own module its slave reaches."""
    return {name: embedded_modules(module) for name, module in FMU_SLAVES.items()}


def sources_hash(rig_path: Path | None = None) -> str:
    """SHA-256 over everything that goes into either FMU: the embedded modules (by module name),
    the rig, the builder, pythonfmu's version and the Python environment the FMUs will use.

    The coupling-node table depends on the thermal package, which is why one hash covers both FMUs.
    """
    import pythonfmu
    from ballscrew_rig import default_rig_path

    h = hashlib.sha256()
    items = {f"builder/{p.name}": p for p in BUILDER_FILES}
    items["rig.yaml"] = Path(rig_path or default_rig_path())
    for modules in embedded_files().values():
        items.update(modules)
    for key in sorted(items):
        h.update(key.encode() + b"\0" + items[key].read_bytes() + b"\0")
    h.update(f"pythonfmu {pythonfmu.__version__}; python {sys.version}; prefix {sys.prefix}".encode())
    return h.hexdigest()


def build_fmus(out_dir: Path, force: bool = False, rig_path: Path | None = None) -> dict[str, Path]:
    """Write ``out_dir/BallScrewThermal.fmu`` and ``out_dir/BallScrewMechanical.fmu``.

    Parameters
    ----------
    out_dir
        Target folder (created).
    force
        Rebuild even if the stored content hash matches.
    rig_path
        Rig file the FMUs embed; default: the shipped WZL rig.

    Returns
    -------
    dict
        FMU name -> path.
    """
    from ballscrew_rig import default_rig_path

    rig_path = Path(rig_path or default_rig_path()).resolve()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {name: out_dir / f"{name}.fmu" for name in FMU_NAMES}
    digest = sources_hash(rig_path)
    stamp = out_dir / HASH_FILE
    if not force and stamp.is_file() and all(p.is_file() for p in paths.values()):
        try:
            if json.loads(stamp.read_text()).get("sha256") == digest:
                return paths
        except (OSError, ValueError):
            pass
    stamp.unlink(missing_ok=True)
    with tempfile.TemporaryDirectory(prefix="ballscrew_fmu_build_") as tmp:
        cmd = [sys.executable, "-m", "ballscrew_cosim.fmi.build", str(tmp), str(rig_path), digest]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"building the FMUs failed: {proc.stderr.strip().splitlines()[-1:]}\n"
                               f"{proc.stderr[-4000:]}")
        for name, target in paths.items():
            built = Path(tmp) / "out" / f"{name}.fmu"
            shutil.copyfile(built, target.with_suffix(".fmu.part"))
            os.replace(target.with_suffix(".fmu.part"), target)
    stamp.write_text(json.dumps({"sha256": digest, "fmus": {n: p.name for n, p in paths.items()}}, indent=2))
    return paths


def fmu_version_info(out_dir: Path) -> dict[str, str]:
    """Content hash of the built FMUs (for scenario.resolved.yaml)."""
    stamp = Path(out_dir) / HASH_FILE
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


def build_tag(digest: str) -> str:
    """The per-build part of the embedded module names."""
    return digest[:BUILD_TAG_LENGTH]


def vendor_package(name: str, digest: str) -> str:
    """Name of one FMU's vendor package in one build (unique per FMU and build)."""
    return f"{name}_{build_tag(digest)}_src"


def _entry_module_text(name: str, slave_module: str, vendor: str) -> str:
    return (f'''"""Entry module of {name}.fmu (written by ballscrew build-fmus; pythonfmu imports it)."""
from {vendor} import check_requirements, hold_entry_namespace

hold_entry_namespace(globals())  # pythonfmu's findClass releases one reference to it per instantiation
check_requirements("{name}")

from {vendor}.{slave_module} import {name}  # noqa: E402

__all__ = ["{name}"]
''')


def _stage(name: str, modules: dict[str, Path], stage: Path, rig_path: Path, table_json: str,
           digest: str) -> tuple[Path, list[Path]]:
    """Write one FMU's resources into ``stage``; return the entry script and pythonfmu's project files."""
    tag = build_tag(digest)
    vendor = vendor_package(name, digest)
    root = stage / vendor
    root.mkdir(parents=True)
    for module, src in modules.items():
        parts = module.split(".")
        target = root.joinpath(*parts[:-1], parts[-1] + ".py") if src.name != "__init__.py" \
            else root.joinpath(*parts, "__init__.py")
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(vendor_source(src.read_text(encoding="utf-8"), vendor, module), encoding="utf-8")
    shutil.copyfile(_HERE / "runtime.py", root / "__init__.py")
    reqs = requirements(third_party_imports(list(modules.values())))
    (root / "requirements.json").write_text(json.dumps(reqs, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    (stage / "requirements.txt").write_text(
        f"# Python packages {name}.fmu imports (generated by ballscrew build-fmus from its code)\n"
        + "".join(f"{req}\n" for req in sorted(set(reqs.values()), key=str.lower)), encoding="utf-8")
    (stage / "rig.yaml").write_bytes(rig_path.read_bytes())
    (stage / "coupling_nodes.json").write_text(table_json, encoding="utf-8")
    entry = stage / f"{name}_{tag}.py"
    entry.write_text(_entry_module_text(name, FMU_SLAVES[name], vendor), encoding="utf-8")
    return entry, [root, stage / "rig.yaml", stage / "coupling_nodes.json", stage / "requirements.txt"]


def _build_one(name: str, work: Path, rig_path: Path, table_json: str, digest: str) -> Path:
    import importlib

    from pythonfmu import FmuBuilder

    from .native import install_native_loader

    entry, project_files = _stage(name, embedded_modules(FMU_SLAVES[name]), work / "stage" / name, rig_path,
                                  table_json, digest)
    out = work / "out"
    out.mkdir(exist_ok=True)
    fmu = FmuBuilder.build_FMU(entry, dest=out / f"{name}.fmu", project_files=project_files,
                               canGetAndSetFMUstate=True, canSerializeFMUstate=True)
    unit_of = importlib.import_module(FMU_SLAVES[name]).variable_unit
    postprocess_model_description(Path(fmu), name, unit_of)
    install_native_loader(Path(fmu), name)
    return Path(fmu)


def postprocess_model_description(fmu: Path, name: str, unit_of) -> None:
    """Units, display units, InitialUnknowns and DefaultExperiment in the FMU's modelDescription.xml."""
    from lxml import etree

    with zipfile.ZipFile(fmu) as zf:
        entries = {i.filename: zf.read(i.filename) for i in zf.infolist()}
    parser = etree.XMLParser(remove_blank_text=True)
    root = etree.fromstring(entries["modelDescription.xml"], parser)

    variables = root.find("ModelVariables")
    used_units: set[str] = set()
    for sv in variables.findall("ScalarVariable"):
        real = sv.find("Real")
        if real is None:
            continue
        unit = unit_of(sv.get("name"))
        if unit is None:
            continue
        used_units.add(unit)
        real.set("unit", unit)
        display = DEFAULT_DISPLAY.get(unit)
        if unit == "m":
            display = "um" if sv.get("name") == "displacement" else "mm"
        if display:
            real.set("displayUnit", display)

    for old in root.findall("UnitDefinitions"):
        root.remove(old)
    units_el = etree.Element("UnitDefinitions")
    for unit in sorted(used_units):
        exps, displays = UNIT_DEFINITIONS[unit]
        u = etree.SubElement(units_el, "Unit", name=unit)
        etree.SubElement(u, "BaseUnit", **{k: str(v) for k, v in exps.items()})
        for dname, factor, offset in displays:
            attrs = {"name": dname, "factor": repr(factor)}
            if offset:
                attrs["offset"] = repr(offset)
            etree.SubElement(u, "DisplayUnit", **attrs)
    cosim = root.find("CoSimulation")
    cosim.addnext(units_el)

    for old in root.findall("DefaultExperiment"):
        root.remove(old)
    anchor = root.find("LogCategories") if root.find("LogCategories") is not None else units_el
    anchor.addnext(etree.Element("DefaultExperiment", **DEFAULT_EXPERIMENT[name]))

    structure = root.find("ModelStructure")
    for old in structure.findall("InitialUnknowns"):
        structure.remove(old)
    outputs = structure.find("Outputs")
    initial = etree.SubElement(structure, "InitialUnknowns")
    scalars = variables.findall("ScalarVariable")
    if outputs is not None:
        for unknown in outputs.findall("Unknown"):
            if name == "BallScrewThermal":
                unknown.set("dependencies", "")  # no direct feedthrough: outputs are states
            if computed_at_initialisation(scalars[int(unknown.get("index")) - 1]):
                etree.SubElement(initial, "Unknown", index=unknown.get("index"))

    entries["modelDescription.xml"] = etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")
    entries[GUID_FILE] = root.get("guid").encode() + b"\n"  # the native loader checks fmi2Instantiate's GUID
    tmp = fmu.with_suffix(".tmp")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for fname, data in entries.items():
            info = zipfile.ZipInfo(fname, date_time=time.localtime()[:6])
            info.compress_type = zipfile.ZIP_DEFLATED
            # rw-r--r-- (rwxr-xr-x for the shared libraries): unpacked, the umask decides (writestr's 0600 did not)
            info.external_attr = (0o755 if fname.endswith(".so") else 0o644) << 16
            zf.writestr(info, data)
    os.replace(tmp, fmu)


def computed_at_initialisation(sv) -> bool:
    """Whether an output ScalarVariable belongs in ``InitialUnknowns`` (FMI 2.0 §2.2.8: the outputs
    with ``initial`` approx or calculated; an output's default is calculated, exact if constant)."""
    default = "exact" if sv.get("variability") == "constant" else "calculated"
    return sv.get("initial", default) in ("approx", "calculated")


def _main(argv: list[str]) -> int:
    work, rig_path, digest = Path(argv[0]), Path(argv[1]), argv[2]
    table_json = coupling_table_json(rig_path)
    for name in FMU_NAMES:
        _build_one(name, work, rig_path, table_json, digest)
    return 0


if __name__ == "__main__":
    raise SystemExit(_main(sys.argv[1:]))
