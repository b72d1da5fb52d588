"""Where numba keeps the compiled kernels: a per-user folder keyed by the kernel sources' content.

numba's default (``__pycache__`` next to the source) is lost whenever the source sits in a
temporary folder, which is where FMI tools unpack an FMU: every new process then paid 11-15 s of
compilation before the first thermal step. :class:`ContentKeyedCacheLocator` puts the cache of
this package's kernels in ``<user cache>/numba/<module>-<sha256 of the compiled sources>-<package>/``
(:func:`ballscrew_rig.paths.user_cache_dir`, overridable with ``BALLSCREW_CACHE_DIR``), so every
copy of the same source under the same package name (a checkout, a wheel install, each unpacked copy
of one FMU build) shares one cache and a changed source gets a fresh one. The key covers all of :data:`COMPILED_SOURCES` together, because
numba checks only the file of the function it loads while a kernel embeds the machine code of the
kernels it calls in other files (``kernel.refresh_convection`` calls ``convection.h_case``): a
changed correlation recompiles the time loop too. These files import only within the package
(relative imports), so the FMU build's import rewriting leaves them, and the key, unchanged. numba checks the source hash and the machine itself before it
uses a cached entry. Only files of this package are located here; any other numba function in
the process keeps numba's own locators.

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

from ballscrew_rig.paths import user_cache_dir
from numba.core import caching
from numba.core.caching import _CacheLocator, _SourceFileBackedLocatorMixin

_PACKAGE_DIR = Path(__file__).resolve().parent
COMPILED_SOURCES = ("convection.py", "kernel.py")
"""The package's files that hold numba functions (a unit test checks that no other file does)."""


def sources_digest() -> str:
    """sha256 of the contents of :data:`COMPILED_SOURCES`, in that order."""
    h = hashlib.sha256()
    for name in COMPILED_SOURCES:
        h.update((_PACKAGE_DIR / name).read_bytes())
    return h.hexdigest()


class ContentKeyedCacheLocator(_SourceFileBackedLocatorMixin, _CacheLocator):
    """numba cache locator for this package's files:
    ``<user cache>/numba/<stem>-<sources sha256[:16]>-<top-level package>``.

    The top-level package (``ballscrew_thermal``, or an FMU build's vendor package
    ``BallScrewThermal_<build>_src``) is part of the key because a cached kernel that calls another
    (``h_case`` calls the ``nu_*`` correlations) refers to its callees by module name: an entry
    written by one FMU build imported that build's vendor package in every other process (the
    in-process models, a rebuilt FMU, the FMI 3.0 FMU: ``No module named BallScrewThermal_<build>_src``).
    """

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._digest = sources_digest()
        package = py_func.__module__.partition(".")[0]
        self._cache_path = os.fspath(user_cache_dir() / "numba" / f"{Path(py_file).stem}-{self._digest[:16]}-{package}")

    def get_cache_path(self):
        return self._cache_path

    def get_source_stamp(self):
        return self._digest

    @classmethod
    def from_function(cls, py_func, py_file):
        if Path(py_file).resolve().parent != _PACKAGE_DIR or not os.path.exists(py_file):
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
              f"({type(reason).__name__}: {reason.strerror or reason}); the thermal kernels are compiled for this "
              "process only (about 10 s each time); set BALLSCREW_CACHE_DIR to a folder you can write to keep "
              "them", file=sys.stderr)
    return _PROCESS_CACHE[0]


_LOCATORS = (getattr(caching, "CacheImpl", None) or caching._CacheImpl)._locator_classes
if ContentKeyedCacheLocator not in _LOCATORS:
    _LOCATORS.insert(0, ContentKeyedCacheLocator)
