"""An FMU's vendor package after the folder it was first imported from is gone
(``ballscrew_cosim/fmi/runtime.py``, :class:`OtherCopies`).

Oracle: Python's import semantics. Two unpacked copies of the same vendor package (as two FMUs of
the same code, unpacked by a host into temporary folders) are written here; the first is imported,
then deleted, the second put first on ``sys.path`` (what pythonfmu and pythonfmu3 do at every
instantiation). A submodule the first copy never imported must then come from the second; without
the finder the import fails (asserted too, so the test shows what the finder adds).
"""
from __future__ import annotations

import importlib
import shutil
import subprocess
import sys
import textwrap

from helpers import ROOT

RUNTIME = ROOT / "master" / "ballscrew_cosim" / "fmi" / "runtime.py"
VENDOR = "Demo_0123456789ab_src"

CHILD = textwrap.dedent(f"""
    import importlib, shutil, sys
    first, second, install = sys.argv[1], sys.argv[2], sys.argv[3] == "1"
    sys.path.insert(0, first)
    vendor = importlib.import_module("{VENDOR}")
    if not install:  # the finder off: the import as Python does it alone
        sys.meta_path[:] = [f for f in sys.meta_path if type(f).__name__ != "OtherCopies"]
    importlib.import_module("{VENDOR}.model.solver")       # imported from the first copy
    shutil.rmtree(first)
    sys.path.insert(0, second)                            # the next FMU's resources folder
    try:
        module = importlib.import_module("{VENDOR}.model.front_end")  # never imported before
    except ModuleNotFoundError as exc:
        print("MISSING", exc.name)
    else:
        print("FOUND", module.__file__, module.ANSWER)
""")


def _copy(folder):
    package = folder / VENDOR
    (package / "model").mkdir(parents=True)
    shutil.copyfile(RUNTIME, package / "__init__.py")
    (package / "model" / "__init__.py").write_text("")
    (package / "model" / "solver.py").write_text("ANSWER = 1\n")
    (package / "model" / "front_end.py").write_text("from .solver import ANSWER\n")
    return folder


def _child(tmp_path, install: bool) -> str:
    first, second = _copy(tmp_path / "first"), _copy(tmp_path / "second")
    proc = subprocess.run([sys.executable, "-c", CHILD, str(first), str(second), "1" if install else "0"],
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout.strip()


def test_a_module_not_imported_yet_comes_from_the_copy_on_the_path(tmp_path):
    out = _child(tmp_path, install=True)
    assert out.startswith("FOUND ") and out.endswith(" 1"), out
    assert str(tmp_path / "second" / VENDOR / "model" / "front_end.py") in out


def test_without_the_finder_the_import_fails(tmp_path):
    assert _child(tmp_path, install=False) == f"MISSING {VENDOR}.model.front_end"


def test_the_checkout_module_installs_no_finder():
    """Imported from the checkout (not as a vendor package), runtime.py leaves sys.meta_path alone."""
    before = list(sys.meta_path)
    importlib.reload(importlib.import_module("ballscrew_cosim.fmi.runtime"))
    assert sys.meta_path == before
