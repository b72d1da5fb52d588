"""A user cache of one test's own whose compiled kernels are the session's.

Some tests need a ``BALLSCREW_CACHE_DIR`` of their own: what they check is what a command builds
there (FMUs for a rig overlay, the FMI 3.0 FMUs of ``ballscrew run --fmi-version 3``). An empty
cache also compiles every numba kernel again (~25 s per set of model packages on this 2-core
machine, twice that when a second test runs beside it), which those tests do not check. The kernel
cache is keyed by the content of the kernels' sources and their package
(:mod:`ballscrew_rig.compile_cache`; numba checks the source stamp and the machine before it uses
an entry), so the session's kernels are the ones an empty cache would compile: sharing them changes
no number, only who compiles first. The CoolProp air table (``air/``) is shared for the same
reason (a pure function of the CoolProp version, tests/unit/test_user_cache.py).

Tests of the cache itself (tests/unit/test_user_cache.py, tests/unit/test_compile_cache_unwritable.py)
and the fresh-environment tests (tests/install), which prove a first run from nothing, keep caches
wholly their own.
"""
from __future__ import annotations

from pathlib import Path

SHARED = ("numba", "air")
"""The folders of the user cache shared with the session: content-keyed, never a test's subject here."""


def private_cache(folder: Path) -> Path:
    """Make ``folder`` a user cache whose ``numba/`` and ``air/`` are links to the session's user
    cache (:func:`ballscrew_rig.paths.user_cache_dir` as this process sees it now, so call this
    before setting ``BALLSCREW_CACHE_DIR`` to ``folder``); everything else it holds is its own."""
    from ballscrew_rig.paths import user_cache_dir

    session = user_cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    for name in SHARED:
        (session / name).mkdir(parents=True, exist_ok=True)
        (folder / name).symlink_to(session / name, target_is_directory=True)
    return folder
