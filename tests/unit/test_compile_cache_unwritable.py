"""A per-user cache folder this user cannot write (a shared ``BALLSCREW_CACHE_DIR`` of another user):
the tool runs without the on-disk kernel cache and says so once (ballscrew_rig.compile_cache).

Run the way a user meets it: the ``ballscrew`` command in a child process of another, unprivileged
user. As root, chmod does not stop the process, so it runs as ``nobody`` (setpriv); as another user,
a folder of mode 0555 is enough.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from helpers import ROOT

pytestmark = [pytest.mark.slow, pytest.mark.subprocess]

CLI = "import sys; from ballscrew_cosim.cli import main; sys.argv[0] = 'ballscrew'; sys.exit(main())"
NOBODY = 65534


def _as_unprivileged(command: list[str]) -> list[str]:
    """``command`` run by a user that cannot write a folder of mode 0555 (skip if there is none)."""
    if os.geteuid() != 0:
        return command
    setpriv = shutil.which("setpriv")
    if setpriv is None:
        pytest.skip("running as root without setpriv: no unprivileged user to run as (chmod does not stop root)")
    prefix = [setpriv, f"--reuid={NOBODY}", f"--regid={NOBODY}", "--clear-groups"]
    probe = subprocess.run([*prefix, sys.executable, "-c", "import ballscrew_cosim"], capture_output=True,
                           text=True, check=False)
    if probe.returncode != 0:
        pytest.skip(f"user {NOBODY} cannot run this environment's Python: {probe.stderr.strip()[-300:]}")
    return [*prefix, *command]


@pytest.fixture
def shared_cache():
    """A cache folder owned by this user, mode 0555, in a folder everybody can enter (pytest's
    tmp_path is private to its user)."""
    base = Path(tempfile.mkdtemp(prefix="ballscrew-shared-"))
    base.chmod(0o755)
    cache = base / "cache"
    cache.mkdir()
    cache.chmod(0o555)
    yield cache
    cache.chmod(0o755)
    shutil.rmtree(base, ignore_errors=True)


def _run_unprivileged(command: list[str], shared_cache: Path) -> subprocess.CompletedProcess:
    command = _as_unprivileged(command)
    env = {"PATH": os.environ.get("PATH", ""), "HOME": "/nonexistent", "BALLSCREW_CACHE_DIR": str(shared_cache)}
    return subprocess.run(command, env=env, capture_output=True, text=True, cwd="/", timeout=600, check=False)


def test_validate_with_an_unwritable_cache_runs_without_the_kernels(shared_cache):
    """``ballscrew validate`` loads no model (tests/unit/test_scenario_errors.py), so no kernel cache
    either: it runs, warns of nothing and writes nothing."""
    proc = _run_unprivileged([sys.executable, "-c", CLI, "validate", str(ROOT / "scenarios" / "quick.yaml")],
                             shared_cache)
    # before the fix: exit 1, "cannot cache function 'film_air': no locator available" (issue report)
    assert proc.returncode == 0, proc.stderr
    assert "OK" in proc.stdout
    assert not [line for line in proc.stderr.splitlines() if line.startswith("warning:")], proc.stderr
    assert not any(shared_cache.iterdir())  # nothing was written into the shared folder


def test_the_models_with_an_unwritable_cache_load_and_warn_once_naming_the_folder(shared_cache):
    """The model packages, as ``ballscrew run`` imports them before its first step (their compiled
    kernels are declared, with their cache, when the package is imported): they load, and one
    warning names the folder and the variable to set."""
    proc = _run_unprivileged([sys.executable, "-c", "import ballscrew_thermal, ballscrew_mechanical; print('OK')"],
                             shared_cache)
    # before the fix: "cannot cache function 'film_air': no locator available" at import (issue report)
    assert proc.returncode == 0, proc.stderr
    assert "OK" in proc.stdout
    warnings = [line for line in proc.stderr.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1, proc.stderr  # once per process, not once per compiled function
    assert str(shared_cache / "numba") in warnings[0] and "BALLSCREW_CACHE_DIR" in warnings[0]
    assert not any(shared_cache.iterdir())  # nothing was written into the shared folder
