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
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

from numba.core import caching
from numba.core.caching import _CacheLocator, _SourceFileBackedLocatorMixin

from ballscrew_rig.paths import user_cache_dir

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
        if Path(py_file).resolve().parent != _PACKAGE_DIR:
            return None
        return super().from_function(py_func, py_file)


_LOCATORS = (getattr(caching, "CacheImpl", None) or caching._CacheImpl)._locator_classes
if ContentKeyedCacheLocator not in _LOCATORS:
    _LOCATORS.insert(0, ContentKeyedCacheLocator)
