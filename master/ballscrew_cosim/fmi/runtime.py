"""The first code an FMU runs: is its Python environment complete?

``ballscrew build-fmus`` copies this file into every FMU as the ``__init__.py`` of the build's own
vendor package (``resources/<FMU>_<code>_src/``, named by the code it holds), next to ``requirements.json`` (import name -> pip
requirement, generated from the embedded code's imports). The FMU's entry module calls
:func:`check_requirements` before it imports anything else, so a missing package is reported at
``fmi2Instantiate`` (FMI 3.0: ``fmi3InstantiateCoSimulation``) by name, with the pip command that
installs it, instead of as an ImportError somewhere in the model. Standard library only.
"""
from __future__ import annotations

import importlib.abc
import importlib.util
import json
import sys
from pathlib import Path

REQUIREMENTS_FILE = "requirements.json"
_REQUIREMENTS_MET = False
"""Set once the check passed: the modules are imported for good then, and a later instance of this
build may come from another unpacked copy after the first copy's folder was deleted (libcosim
unpacks every run anew), so the check must not read files of the first copy again."""
_ENTRY_NAMESPACES: list[dict] = []
"""One reference per execution of the FMU's entry module to that module's namespace (see
:func:`hold_entry_namespace`)."""


def hold_entry_namespace(namespace: dict) -> None:
    """Give back the reference to the entry module's namespace that pythonfmu's loader takes away.

    pythonfmu's ``findClass`` (its C++ wrapper, run by every ``fmi2Instantiate``) re-executes the
    entry module in the module's namespace and then calls ``Py_DECREF`` on that namespace, which it
    only borrowed (``PyModule_GetDict``): each instantiation drops one reference it never took (FMI 2.0
    only: pythonfmu3's loader imports the entry module and keeps its references straight). Once
    the count reaches zero the namespace is freed while the module still uses it, and the next
    instantiation (or the interpreter's exit) works on freed memory: "module has no attribute",
    or ``corrupted double-linked list`` at exit. The entry module calls this once per execution,
    so each execution holds exactly the reference its ``findClass`` will drop (4 bytes apiece; the
    module import itself adds one execution, which keeps the namespace alive for good).
    """
    _ENTRY_NAMESPACES.append(namespace)


def missing_requirements(folder: Path) -> list[str]:
    """pip requirements (from ``folder/requirements.json``) whose import name is not importable."""
    wanted = json.loads((folder / REQUIREMENTS_FILE).read_text(encoding="utf-8"))
    return [req for name, req in sorted(wanted.items()) if importlib.util.find_spec(name) is None]


def check_requirements(fmu_name: str) -> None:
    """Raise ImportError naming every missing package and the command that installs it.

    Parameters
    ----------
    fmu_name
        Model identifier, for the message.
    """
    global _REQUIREMENTS_MET
    if _REQUIREMENTS_MET:
        return
    here = Path(__file__).resolve().parent
    missing = missing_requirements(here)
    _REQUIREMENTS_MET = not missing
    if missing:
        quoted = " ".join(f"'{req}'" for req in missing)
        raise ImportError(
            f"{fmu_name}.fmu cannot start: its Python environment lacks {', '.join(missing)}; install with "
            f"`python -m pip install {quoted}` (all of the FMU's requirements: `python -m pip install -r "
            f"{here.parent / 'requirements.txt'}`)")


class OtherCopies(importlib.abc.MetaPathFinder):
    """Finds a module of the vendor package ``vendor`` that is not imported yet in another unpacked
    copy of the same code, when the folder it was first imported from is gone.

    FMUs of the same code share their vendor package in a process (``ballscrew_cosim.fmi.build.code_tag``):
    the first FMU loaded imports it from its own unpacked folder, and the packages' ``__path__`` stay
    there. A host that unpacks every FMU into a temporary folder and deletes it afterwards (FMPy's
    ``simulate_fmu``, libcosim) leaves a later FMU of the same code with modules not imported yet
    (the other FMI version's front end, an adapter's lazy import) unfindable. pythonfmu and pythonfmu3
    put every FMU's ``resources`` folder first on ``sys.path`` when they instantiate it: this finder,
    last on ``sys.meta_path`` (only what the regular import did not find reaches it), looks for the
    module under each ``sys.path`` entry's ``<vendor>/`` folder.
    """

    def __init__(self, vendor: str) -> None:
        self.vendor = vendor

    def find_spec(self, fullname, path=None, target=None):
        if not fullname.startswith(self.vendor + "."):
            return None
        parts = fullname.split(".")
        for entry in sys.path:
            if not isinstance(entry, str) or not entry:
                continue
            base = Path(entry, *parts)
            if (base / "__init__.py").is_file():
                return importlib.util.spec_from_file_location(fullname, base / "__init__.py",
                                                              submodule_search_locations=[str(base)])
            module = base.parent / f"{parts[-1]}.py"
            if module.is_file():
                return importlib.util.spec_from_file_location(fullname, module)
        return None


def install_other_copies_finder(vendor: str) -> None:
    """Put one :class:`OtherCopies` finder for ``vendor`` last on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, OtherCopies) and f.vendor == vendor for f in sys.meta_path):
        sys.meta_path.append(OtherCopies(vendor))


if __name__.endswith("_src"):  # imported as an FMU's vendor package (its __init__), not from the checkout
    install_other_copies_finder(__name__)

