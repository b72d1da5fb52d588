"""Native-host loader of the FMUs: a C shim (``fmi2_loader.c`` / ``fmi3_loader.c`` over the shared
``python_embedding.h``, ``loader_common.h`` and ``direct_calls.h``) that makes a pythonfmu (FMI 2.0) or pythonfmu3 (FMI 3.0)
FMU loadable by any FMI tool. pythonfmu's binary calls the Python C API but is not linked to libpython;
:func:`install_native_loader` compiles the shim with ``cc`` into ``<BINARY_FOLDER>/<id>.so`` and keeps the
library's own binary beside it. On the first instantiation the shim starts Python with the environment
of ``resources/python_environment.txt`` (or the file named by ``BALLSCREW_FMU_PYTHON_ENV``, made with
``python -m ballscrew_cosim.fmi.native``) and forwards the FMI calls, guarding against what the .c files list.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

from ballscrew_rig.vocabulary import FmiVersion
from ballscrew_slave.native_calls import (
    DIRECT_DONE,
    DIRECT_DONE_LOGGED,
    DIRECT_NOT_DONE,
)
from ballscrew_slave.rules import (
    REFUSAL_VALUE_REFERENCE,
    REFUSAL_VARIABLE,
    TIME_RELATIVE_TOLERANCE,
)

_HERE = Path(__file__).resolve().parent
SOURCES = {2: _HERE / "fmi2_loader.c", 3: _HERE / "fmi3_loader.c"}
"""FMI version -> the shim's C source (both include ``python_embedding.h``)."""
SHARED_SOURCE = _HERE / "python_embedding.h"
BINARY_FOLDER = {2: "binaries/linux64", 3: "binaries/x86_64-linux"}
"""FMI version -> the FMU's folder of Linux x86-64 binaries."""
KEPT_LIBRARY = {2: "libpythonfmu-export.so", 3: "libpythonfmu3-export.so"}
"""FMI version -> the name the Python library's own binary is kept under, next to the shim (the
names the shims open: PYTHONFMU_LIBRARY in fmi2_loader.c, PYTHONFMU3_LIBRARY in fmi3_loader.c)."""
ENVIRONMENT_FILE = "resources/python_environment.txt"
ENVIRONMENT_VARIABLE = "BALLSCREW_FMU_PYTHON_ENV"
VARIABLES_FILE = "resources/value_references.txt"
"""FMI 3.0: the variable table the shim checks calls against (VARIABLES_FILE in fmi3_loader.c)."""


def libpython_path() -> Path:
    """The shared libpython of the running interpreter (error if there is none)."""
    name = sysconfig.get_config_var("INSTSONAME") or ""
    libdir = Path(sysconfig.get_config_var("LIBDIR") or "")
    for folder in (libdir, libdir / (sysconfig.get_config_var("MULTIARCH") or "")):
        if ".so" in name and (folder / name).is_file():
            return (folder / name).resolve()
    raise RuntimeError(f"no shared libpython ({name!r} in {libdir}) for {sys.executable}: a native FMI host "
                       "needs a Python built with --enable-shared")


def environment_text() -> str:
    """The Python environment file for the running interpreter (``key=value`` lines).

    ``libpython`` is loaded by the shim, ``home`` (``sys.base_prefix``) holds the standard library,
    ``executable`` lets site.py find the virtual environment's ``pyvenv.cfg``, and the ``path``
    lines are the module search path of this interpreter started isolated (``-I``, as the shim
    starts it): standard library and site-packages with what their .pth files add; no working
    directory, ``$PYTHONPATH`` or user site-packages, nor what the running program added (the FMU
    embeds its own packages). ``version`` is for the reader: the shim checks libpython's own.
    """
    proc = subprocess.run([sys.executable, "-I", "-c", "import sys; print(*sys.path, sep='\\n')"],
                          capture_output=True, text=True, check=True)
    lines = ["# Python environment of the ballscrew FMUs in a native FMI host (ballscrew_cosim.fmi.native)",
             f"version={sys.version_info.major}.{sys.version_info.minor}",
             f"libpython={libpython_path()}",
             f"home={sys.base_prefix}",
             f"executable={sys.executable}"]
    lines += [f"path={p}" for p in proc.stdout.splitlines() if p]
    return "\n".join(lines) + "\n"


def compile_loader(target: Path, fmi_version: FmiVersion = 2) -> None:
    """Compile the shim of ``fmi_version`` (``fmi2_loader.c`` / ``fmi3_loader.c``) into the shared
    library ``target`` with the system C compiler ``cc``."""
    compiler = shutil.which("cc")
    if not compiler:
        raise RuntimeError("building the FMUs' native loader needs a C compiler: no `cc` on PATH "
                           "(install gcc or clang)")
    include = Path(sysconfig.get_paths()["include"])
    if not (include / "Python.h").is_file():
        raise RuntimeError(f"building the FMUs' native loader needs the Python headers: no {include / 'Python.h'} "
                           "(install the Python development package)")
    if fmi_version == 2:
        defines = [f"-DREFUSAL_VALUE_REFERENCE={REFUSAL_VALUE_REFERENCE}"]
    else:  # the FMI 3.0 headers (fmi3Functions.h) as pythonfmu3 ships them; the refusal variable by name
        import pythonfmu3

        headers = Path(pythonfmu3.__file__).parent / "pythonfmu-export" / "src" / "fmi"
        defines = [f"-I{headers}", f'-DREFUSAL_VARIABLE="{REFUSAL_VARIABLE}"',
                   f"-DTIME_RELATIVE_TOLERANCE={TIME_RELATIVE_TOLERANCE!r}"]
    defines += [f"-DDIRECT_NOT_DONE={DIRECT_NOT_DONE}", f"-DDIRECT_DONE={DIRECT_DONE}",
                f"-DDIRECT_DONE_LOGGED={DIRECT_DONE_LOGGED}"]   # direct_calls.h
    cmd = [compiler, "-shared", "-fPIC", "-O2", "-fvisibility=hidden", f"-I{include}", f"-I{_HERE}", *defines,
           "-o", str(target), str(SOURCES[fmi_version]), "-ldl", "-lpthread", "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling the FMUs' native loader failed ({' '.join(cmd)}):\n{proc.stderr}")


def variable_table(model_description: bytes) -> str:
    """FMI 3.0: the shim's variable table of a modelDescription.xml: one line ``VR TYPE COUNT
    CAUSALITY NAME`` per variable (COUNT: the product of its fixed dimensions, 1 for a scalar).

    A dimension given by a structural parameter (``valueReference``) raises RuntimeError: the shim
    checks nValues against fixed sizes.
    """
    import xml.etree.ElementTree as ET

    root = ET.fromstring(model_description)
    lines = ["# value reference, type, element count, causality, name (ballscrew_cosim.fmi.native)"]
    for var in root.find("ModelVariables"):
        count = 1
        for dim in var.findall("Dimension"):
            if dim.get("start") is None:
                raise RuntimeError(f"variable {var.get('name')}: a Dimension without a fixed start (a structural "
                                   "parameter); the native FMI 3 loader supports fixed dimensions only")
            count *= int(dim.get("start"))
        lines.append(f"{var.get('valueReference')} {var.tag} {count} {var.get('causality', 'local')} "
                     f"{var.get('name')}")
    return "\n".join(lines) + "\n"


def install_native_loader(fmu_path: Path, model_identifier: str, fmi_version: FmiVersion = 2) -> None:
    """Put the compiled shim of ``fmi_version`` in the FMU as ``<BINARY_FOLDER>/<id>.so``, the Python
    library's own binary beside it as ``KEPT_LIBRARY``.

    Also writes ``resources/python_environment.txt`` for the running interpreter and, for FMI 3.0,
    ``resources/value_references.txt`` from the FMU's modelDescription.xml (so call this after
    post-processing it). On an FMU that has the shim already, the kept library stays as it is.
    """
    fmu_path = Path(fmu_path)
    binary = f"{BINARY_FOLDER[fmi_version]}/{model_identifier}.so"
    kept = f"{BINARY_FOLDER[fmi_version]}/{KEPT_LIBRARY[fmi_version]}"
    with zipfile.ZipFile(fmu_path) as zf:
        entries = {i.filename: (i, zf.read(i.filename)) for i in zf.infolist()}
    if binary not in entries:
        raise RuntimeError(f"{fmu_path} has no {binary}")
    with tempfile.TemporaryDirectory(prefix="ballscrew_native_") as tmp:
        shim = Path(tmp) / f"{model_identifier}.so"
        compile_loader(shim, fmi_version)
        new = {kept: entries[kept][1] if kept in entries else entries[binary][1], binary: shim.read_bytes(),
               ENVIRONMENT_FILE: environment_text().encode()}
    if fmi_version == 3:
        new[VARIABLES_FILE] = variable_table(entries["modelDescription.xml"][1]).encode()
    for name, data in new.items():
        info = zipfile.ZipInfo(name, date_time=entries[binary][0].date_time)
        info.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
        entries[name] = (info, data)
    tmp_fmu = fmu_path.with_suffix(".native.tmp")
    with zipfile.ZipFile(tmp_fmu, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for info, data in entries.values():
            zf.writestr(info, data, compress_type=zipfile.ZIP_DEFLATED)
    os.replace(tmp_fmu, fmu_path)
