"""Checkpoint of a calibration: the swarm state after each completed iteration, written atomically.

The file is JSON (``checkpoint.json`` in the output folder): a format version, a fingerprint of
everything that determines the costs (search space, sensors, experiments, measured targets, model,
seed, PSO coefficients; not the iteration count, so a finished run can be extended) and the swarm
state of :class:`ballscrew_cosim.calibration.pso.SwarmState`, including the random generator's state, so a
resumed run continues bit for bit as if never interrupted. Writing goes to a temporary file in the
same folder, fsync, then ``os.replace``: a crash leaves the old or the new checkpoint, never half.
"""
from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from ballscrew_rig import UserInputError

from .pso import SwarmState

FORMAT_VERSION = 1
FILE_NAME = "checkpoint.json"


def fingerprint(settings: dict, targets: list[np.ndarray]) -> str:
    """SHA-256 of the cost-determining settings (JSON, sorted keys) and the measured arrays' bytes."""
    h = hashlib.sha256(json.dumps(settings, sort_keys=True, default=str).encode())
    for t in targets:
        h.update(np.ascontiguousarray(t, dtype=float).tobytes())
    return h.hexdigest()


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that readers see the old or the new content only."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with_suppress_unlink(tmp)
        raise


def with_suppress_unlink(path: str) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


def save(path: Path, print_: str, state: SwarmState, extra: dict | None = None) -> None:
    """Write the checkpoint (``print_`` is the fingerprint)."""
    doc = {"format_version": FORMAT_VERSION, "fingerprint": print_, "state": state.to_dict(), "extra": extra or {}}
    atomic_write_text(path, json.dumps(doc))


def load(path: Path, print_: str) -> SwarmState | None:
    """The checkpointed state, or None if there is no checkpoint.

    Raises
    ------
    UserInputError
        The checkpoint is unreadable or belongs to a different calibration.
    """
    if not path.is_file():
        return None
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        version, saved = doc["format_version"], doc["fingerprint"]
        state = SwarmState.from_dict(doc["state"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise UserInputError(f"checkpoint '{path}' is unreadable ({exc}); allowed: delete it or run with "
                             "--no-resume") from None
    if version != FORMAT_VERSION or saved != print_:
        raise UserInputError(f"checkpoint '{path}' belongs to a different calibration (settings or measured logs "
                             "changed); allowed: the same calibration file and logs, or --no-resume to start afresh")
    return state
