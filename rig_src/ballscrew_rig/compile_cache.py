"""Where numba keeps the compiled kernels: a per-user folder keyed by the kernel sources' content.

numba's default (``__pycache__`` next to the source) is lost whenever the source sits in a
temporary folder, which is where FMI tools unpack an FMU: every new process then paid 11-15 s of
compilation before the first step. A model package with numba functions registers its folder and
its compiled files (:func:`register_compiled_package`, called by its own ``compile_cache`` module
before its decorators run); :class:`ContentKeyedCacheLocator` then puts the cache of that package's
kernels in ``<user cache>/numba/<module>-<sha256 of the compiled sources>-<package>/``
(:func:`ballscrew_rig.paths.user_cache_dir`, overridable with ``BALLSCREW_CACHE_DIR``), so every
copy of the same source under the same package name (a checkout, a wheel install, each unpacked
copy of one FMU build) shares one cache and a changed source gets a fresh one. The key covers all
compiled files of a package together, because numba checks only the file of the function it loads
while a kernel embeds the machine code of the kernels it calls in other files
(``kernel.refresh_convection`` calls ``convection.h_case``): a changed correlation recompiles the
time loop too. Those files import only within their package (relative imports), so the FMU build's
import rewriting leaves them, and the key, unchanged. numba checks the source hash and the machine
itself before it uses a cached entry. Only files of registered packages are located here; any other
numba function in the process keeps numba's own locators.

numba has no per-function locator option, so the class is registered in front of numba's
locator list (``_CacheImpl._locator_classes``, the extension point numba's own
``NUMBA_CACHE_LOCATOR_CLASSES`` setting feeds; ``CacheImpl``, ``_CacheImpl`` before numba 0.63)
when this module is imported. The source stamp is the content hash itself (older numba used the
file's modification time, which differs in every unpacked copy).

A cache folder this process cannot write (a shared ``BALLSCREW_CACHE_DIR`` of another user, a
read-only mount) is not an error: the kernels are then cached in a private temporary folder of this
process only (removed at exit; a native FMU host, which never finalises Python, leaves it in the
temporary folder), and one warning on stderr names the folder and why (without the fallback numba
raised "cannot cache function 'film_air': no locator available" when the package was imported, so
even ``ballscrew validate`` failed).
"""
from __future__ import annotations

import atexit
import hashlib
import os
import shutil
import sys
import tempfile
from pathlib import Path

from numba.core import caching
from numba.core.caching import _CacheLocator, _SourceFileBackedLocatorMixin

from ballscrew_rig.paths import user_cache_dir

_PACKAGES: dict[Path, tuple[str, ...]] = {}
"""Registered package folders -> their files that hold numba functions."""
_DIGESTS: dict[Path, str] = {}


def register_compiled_package(package_dir: Path, compiled_sources: tuple[str, ...]) -> None:
    """Cache the numba functions of the files ``compiled_sources`` (names in ``package_dir``) here,
    keyed by their content together; call before the package's ``@njit(cache=True)`` decorators run."""
    _PACKAGES[Path(package_dir).resolve()] = tuple(compiled_sources)


def sources_digest(package_dir: Path) -> str:
    """sha256 of the contents of a registered package's compiled sources, in their order."""
    folder = Path(package_dir).resolve()
    if folder not in _DIGESTS:
        h = hashlib.sha256()
        for name in _PACKAGES[folder]:
            h.update((folder / name).read_bytes())
        _DIGESTS[folder] = h.hexdigest()
    return _DIGESTS[folder]


class ContentKeyedCacheLocator(_SourceFileBackedLocatorMixin, _CacheLocator):
    """numba cache locator for the registered packages' files:
    ``<user cache>/numba/<stem>-<sources sha256[:16]>-<top-level package>``.

    The top-level package (``ballscrew_thermal``, or an FMU build's vendor package
    ``BallScrewThermal_<code>_src``, named by the code it vendors: ``ballscrew_cosim.fmi.build.code_tag``) is part of the key because a cached kernel that calls another
    (``h_case`` calls the ``nu_*`` correlations) refers to its callees by module name: an entry
    written by one FMU build imported that build's vendor package in every other process (the
    in-process models, an FMU of other code: ``No module named BallScrewThermal_<code>_src``); FMUs of the same code (either FMI version, another rig, another venv) share one cache.
    """

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._digest = sources_digest(Path(py_file).parent)
        package = py_func.__module__.partition(".")[0]
        self._cache_path = os.fspath(user_cache_dir() / "numba" / f"{Path(py_file).stem}-{self._digest[:16]}-{package}")

    def get_cache_path(self):
        return self._cache_path

    def get_source_stamp(self):
        return self._digest

    @classmethod
    def from_function(cls, py_func, py_file):
        if Path(py_file).resolve().parent not in _PACKAGES or not os.path.exists(py_file):
            return None
        locator = cls(py_func, py_file)
        try:
            locator.ensure_cache_path()
        except OSError as exc:
            try:
                locator._cache_path = os.fspath(_process_cache_dir(exc) / Path(locator._cache_path).name)
                locator.ensure_cache_path()
            except OSError:
                return None  # not even a temporary folder: numba's own locators (or its error)
        return locator


_PROCESS_CACHE: list[Path] = []
"""The private temporary cache folder of this process, once made (see the module docstring)."""


def _process_cache_dir(reason: OSError) -> Path:
    """A temporary folder for this process's compiled kernels (made once, removed at exit), with one
    warning on stderr naming the unusable cache folder and ``reason``."""
    if not _PROCESS_CACHE:
        folder = Path(tempfile.mkdtemp(prefix="ballscrew-numba-"))
        atexit.register(shutil.rmtree, folder, ignore_errors=True)
        _PROCESS_CACHE.append(folder)
        print(f"warning: the compiled-kernel cache folder {user_cache_dir() / 'numba'} cannot be written "
              f"({type(reason).__name__}: {reason.strerror or reason}); the kernels are compiled for this "
              "process only (about 10 s each time); set BALLSCREW_CACHE_DIR to a folder you can write to keep "
              "them", file=sys.stderr)
    return _PROCESS_CACHE[0]


_LOCATORS = (getattr(caching, "CacheImpl", None) or caching._CacheImpl)._locator_classes
if ContentKeyedCacheLocator not in _LOCATORS:
    _LOCATORS.insert(0, ContentKeyedCacheLocator)
