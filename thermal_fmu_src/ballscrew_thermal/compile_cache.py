"""The thermal kernels in the per-user, content-keyed numba cache (:mod:`ballscrew_rig.compile_cache`).

Imported by every file of :data:`COMPILED_SOURCES` before its decorators run.
"""
from __future__ import annotations

from pathlib import Path

from ballscrew_rig.compile_cache import register_compiled_package

COMPILED_SOURCES = ("convection.py", "kernel.py", "moving_contact.py")
"""The package's files that hold numba functions (a unit test checks that no other file does)."""

register_compiled_package(Path(__file__).resolve().parent, COMPILED_SOURCES)
