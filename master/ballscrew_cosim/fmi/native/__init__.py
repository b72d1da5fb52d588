"""Native-host loader of the FMUs: a C shim that makes a pythonfmu FMU loadable by any FMI tool.

pythonfmu's ``binaries/linux64/<id>.so`` calls the Python C API but is not linked to libpython, so a
host process that is not Python cannot load it. :func:`install_native_loader` compiles
``fmi2_loader.c`` with the system C compiler (``cc``) into ``binaries/linux64/<id>.so`` and keeps
pythonfmu's library next to it as ``libpythonfmu-export.so``. On the first ``fmi2Instantiate`` the
shim opens libpython (RTLD_GLOBAL), initialises Python with the environment described by
``resources/python_environment.txt`` (written here, from the build interpreter) and forwards every
FMI function to pythonfmu (in a Python host it only forwards). It also releases pythonfmu's
interpreter state at exit before pythonfmu's own static destructor does: pythonfmu 0.7.0 releases it
twice at exit, which corrupts the heap (see fmi2_loader.c). ``binaries/win64`` is not touched.

The environment file can be replaced at run time: environment variable ``BALLSCREW_FMU_PYTHON_ENV``
names another file of the same format, made with ``python -m ballscrew_cosim.fmi.native`` by the Python
of that environment (see :func:`environment_text`).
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

SOURCE = Path(__file__).resolve().with_name("fmi2_loader.c")
PYTHONFMU_LIBRARY = "libpythonfmu-export.so"
ENVIRONMENT_FILE = "resources/python_environment.txt"
ENVIRONMENT_VARIABLE = "BALLSCREW_FMU_PYTHON_ENV"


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


def compile_loader(target: Path) -> None:
    """Compile ``fmi2_loader.c`` into the shared library ``target`` with the system C compiler ``cc``."""
    compiler = shutil.which("cc")
    if not compiler:
        raise RuntimeError("building the FMUs' native loader needs a C compiler: no `cc` on PATH "
                           "(install gcc or clang)")
    include = Path(sysconfig.get_paths()["include"])
    if not (include / "Python.h").is_file():
        raise RuntimeError(f"building the FMUs' native loader needs the Python headers: no {include / 'Python.h'} "
                           "(install the Python development package)")
    from ballscrew_rig.fmi2_guard import REFUSAL_VALUE_REFERENCE

    cmd = [compiler, "-shared", "-fPIC", "-O2", "-fvisibility=hidden", f"-I{include}",
           f"-DREFUSAL_VALUE_REFERENCE={REFUSAL_VALUE_REFERENCE}", "-o", str(target), str(SOURCE), "-ldl", "-lpthread"]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling the FMUs' native loader failed ({' '.join(cmd)}):\n{proc.stderr}")


def install_native_loader(fmu_path: Path, model_identifier: str) -> None:
    """Put the compiled shim in the FMU as ``binaries/linux64/<id>.so``; pythonfmu's library beside it.

    Also writes ``resources/python_environment.txt`` for the running interpreter. On an FMU that has
    the shim already, pythonfmu's kept library stays as it is.
    """
    fmu_path = Path(fmu_path)
    binary = f"binaries/linux64/{model_identifier}.so"
    kept = f"binaries/linux64/{PYTHONFMU_LIBRARY}"
    with zipfile.ZipFile(fmu_path) as zf:
        entries = {i.filename: (i, zf.read(i.filename)) for i in zf.infolist()}
    if binary not in entries:
        raise RuntimeError(f"{fmu_path} has no {binary}")
    with tempfile.TemporaryDirectory(prefix="ballscrew_native_") as tmp:
        shim = Path(tmp) / f"{model_identifier}.so"
        compile_loader(shim)
        new = {kept: entries[kept][1] if kept in entries else entries[binary][1], binary: shim.read_bytes(),
               ENVIRONMENT_FILE: environment_text().encode()}
    for name, data in new.items():
        info = zipfile.ZipInfo(name, date_time=entries[binary][0].date_time)
        info.external_attr = 0o644 << 16
        entries[name] = (info, data)
    tmp_fmu = fmu_path.with_suffix(".native.tmp")
    with zipfile.ZipFile(tmp_fmu, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for info, data in entries.values():
            zf.writestr(info, data, compress_type=zipfile.ZIP_DEFLATED)
    os.replace(tmp_fmu, fmu_path)
