"""Where things live: the rigs shipped with the package, the per-user cache.

Both are found without a checkout (a wheel install has no ``scenarios/`` folder): shipped rigs are
package data of ``ballscrew_rig`` (``rigs/*.yaml``), the cache follows the platform's convention.
Standard library only: the FMU slaves use this module before anything else is imported.
"""
from __future__ import annotations

import os
import sys
from importlib import resources
from pathlib import Path

CACHE_DIR_VARIABLE = "BALLSCREW_CACHE_DIR"
"""Environment variable that overrides :func:`user_cache_dir`."""
RIG_SUFFIXES = (".yaml", ".yml")


def user_cache_dir() -> Path:
    """Per-user cache folder of ballscrew-cosim (built FMUs, compiled kernels).

    ``$BALLSCREW_CACHE_DIR`` if set; else ``%LOCALAPPDATA%\\ballscrew-cosim`` on Windows,
    ``~/Library/Caches/ballscrew-cosim`` on macOS, ``$XDG_CACHE_HOME/ballscrew-cosim`` (default
    ``~/.cache/ballscrew-cosim``) elsewhere: the locations platformdirs would give, without a
    dependency (the FMUs import this before their requirements are checked).
    """
    override = os.environ.get(CACHE_DIR_VARIABLE)
    if override:
        return Path(override).expanduser()
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "ballscrew-cosim"


def shipped_rigs() -> dict[str, Path]:
    """Rig files shipped with the package, by name (file name without ``.yaml``)."""
    folder = Path(str(resources.files("ballscrew_rig") / "rigs"))
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))}


def is_rig_name(reference: str) -> bool:
    """True if ``reference`` names a shipped rig (no folder, no ``.yaml``), not a file path."""
    return not any(sep in reference for sep in ("/", "\\")) and not reference.endswith(RIG_SUFFIXES)


def resolve_rig_reference(reference: str, base_dir: Path) -> Path:
    """Path of the rig a scenario's ``rig`` key names: a shipped rig by name, or a file path
    relative to ``base_dir`` (the scenario's folder). Existence is not checked here (a symlink loop
    or a NUL character gives the absolute, unresolved path; reading it reports the problem)."""
    shipped = shipped_rigs() if is_rig_name(reference) else {}
    return shipped[reference] if reference in shipped else resolve_path(base_dir, reference)


def resolve_path(base_dir: Path, reference: str) -> Path:
    """``base_dir / reference`` resolved; the absolute, unresolved path if it cannot be resolved (a
    symlink loop, a NUL character): reading it then reports the problem in one message."""
    try:
        return (base_dir / reference).resolve()
    except (OSError, RuntimeError, ValueError):  # RuntimeError: a symlink loop (Python < 3.13)
        return Path(os.path.abspath(base_dir / reference))
