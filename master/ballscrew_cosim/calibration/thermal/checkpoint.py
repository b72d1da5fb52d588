"""Checkpoint of a calibration: the swarm state after each completed iteration, written atomically."""
from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np
from ballscrew_rig import UserInputError

from ...files import write_text_umask
from .pso import MAX_ITERATIONS, SwarmState

FORMAT_VERSION = 1
FILE_NAME = "checkpoint.json"


def fingerprint(settings: dict, targets: list[np.ndarray]) -> str:
    """SHA-256 of the cost-determining settings (JSON, sorted keys) and the measured arrays' bytes."""
    h = hashlib.sha256(json.dumps(settings, sort_keys=True, default=str).encode())
    for t in targets:
        h.update(np.ascontiguousarray(t, dtype=float).tobytes())
    return h.hexdigest()


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that readers see the old or the new content only (mode from the umask)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_umask(path, text)


def save(path: Path, print_: str, state: SwarmState, extra: dict | None = None) -> None:
    """Write the checkpoint (``print_`` is the fingerprint).

    Notes
    -----
    The file is JSON (``checkpoint.json`` in the output folder): a format version, a fingerprint of
    everything that determines the costs (search space, sensors, experiments, measured targets, model,
    seed, PSO coefficients; not the iteration count, so a finished run can be extended) and the swarm
    state of :class:`ballscrew_cosim.calibration.thermal.pso.SwarmState`, including the random generator's state, so a
    resumed run continues bit for bit as if never interrupted. Writing goes to a temporary file in the
    same folder, fsync, then ``os.replace``: a crash leaves the old or the new checkpoint, never half.
    """
    doc = {"format_version": FORMAT_VERSION, "fingerprint": print_, "state": state.to_dict(), "extra": extra or {}}
    atomic_write_text(path, json.dumps(doc))


def load(path: Path, print_: str, particles: int, dimensions: int, max_velocity: float) -> SwarmState | None:
    """The checkpointed state, or None if there is no checkpoint.

    Parameters
    ----------
    path
        ``checkpoint.json``.
    print_
        The calibration's fingerprint.
    particles, dimensions, max_velocity
        The swarm's n, D and v_max: the arrays must have these shapes and bounds.

    Raises
    ------
    UserInputError
        The checkpoint is unreadable, belongs to a different calibration, or is inconsistent (one
        message naming the key, the value and what is allowed; see :func:`state_from_document`).
    """
    if not path.is_file():
        return None
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise UserInputError(f"checkpoint '{path}' is unreadable ({str(exc).splitlines()[0]}); allowed: a "
                             f"checkpoint.json written by 'ballscrew calibrate'; {_REMEDY}") from None
    return state_from_document(doc, path, print_, particles, dimensions, max_velocity)


_REMEDY = "delete it or run with --no-resume"
_STATE_KEYS = ("iteration", "x", "v", "pbest_x", "pbest_f", "gbest_x", "gbest_f", "stall", "rng_state", "history",
               "refreshed")
_COST = "a cost >= 0 or \"inf\""


def _shown(value: object) -> str:
    text = json.dumps(value, default=str, allow_nan=True)
    return text if len(text) <= 60 else text[:57] + "..."


class _Checker:
    """One message per inconsistency: checkpoint, key, value and what is allowed."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, key: str, value: object, allowed: str) -> None:
        raise UserInputError(f"checkpoint '{self.path}': key '{key}' has value {_shown(value)}; allowed: {allowed}; "
                             f"{_REMEDY}")

    def integer(self, key: str, value: object, lo: int, hi: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
            self.fail(key, value, f"an integer from {lo} to {hi}")
        return value

    def costs(self, key: str, value: object, n: int) -> np.ndarray:
        if not isinstance(value, list) or len(value) != n or not all(self._is_cost(f) for f in value):
            self.fail(key, value, f"a list of {n} entries, each {_COST}")
        return np.array([float("inf") if f == "inf" else float(f) for f in value])

    @staticmethod
    def _is_cost(f: object) -> bool:
        return f == "inf" or (isinstance(f, (int, float)) and not isinstance(f, bool) and math.isfinite(f) and f >= 0)

    def array(self, key: str, value: object, shape: tuple[int, ...], lo: float, hi: float) -> np.ndarray:
        allowed = f"{' x '.join(map(str, shape))} finite numbers from {lo:g} to {hi:g}"
        try:
            a = np.array(value, dtype=float)
        except (TypeError, ValueError, OverflowError):
            self.fail(key, value, allowed)
        if a.shape != shape or not np.all(np.isfinite(a)) or np.any((a < lo) | (a > hi)):
            self.fail(key, value, allowed)
        return a


def state_from_document(doc: object, path: Path, print_: str, particles: int, dimensions: int,
                        max_velocity: float) -> SwarmState:
    """Check a parsed checkpoint against the calibration and return its swarm state.

    Checked: format version; fingerprint; every state key present; ``iteration`` an integer
    0..:data:`~.pso.MAX_ITERATIONS` and ``history`` exactly that long, non-increasing (the global best
    never worsens) and ending at ``gbest_f``; positions (n, D) in the unit cube, velocities (n, D)
    within +-v_max, personal bests n costs >= ``gbest_f``; ``stall`` n integers 0..iteration;
    ``refreshed`` 0..n * iteration; ``rng_state`` a PCG64 state.

    Raises
    ------
    UserInputError
        The first inconsistency, naming the key, the value and what is allowed.
    """
    c = _Checker(path)
    n, d, vmax = particles, dimensions, max_velocity
    if not isinstance(doc, dict):
        c.fail("<top level>", doc, "an object with format_version, fingerprint, state")
    if doc.get("format_version") != FORMAT_VERSION:
        c.fail("format_version", doc.get("format_version"), str(FORMAT_VERSION))
    if doc.get("fingerprint") != print_:
        raise UserInputError(
            f"checkpoint '{path}': key 'fingerprint' has value {_shown(doc.get('fingerprint'))}; this calibration's "
            f"is \"{print_[:16]}...\": it belongs to a different calibration (settings or measured logs changed); "
            "allowed: the same calibration file and logs, or --no-resume to start afresh")
    state = doc.get("state")
    if not isinstance(state, dict):
        c.fail("state", state, "an object with " + ", ".join(_STATE_KEYS))
    missing = [k for k in _STATE_KEYS if k not in state]
    if missing:
        c.fail(f"state.{missing[0]}", None, "present (" + ", ".join(_STATE_KEYS) + ")")
    it = c.integer("state.iteration", state["iteration"], 0, MAX_ITERATIONS)
    history = c.costs("state.history", state["history"], it)
    with np.errstate(invalid="ignore"):
        worsens = np.any(np.diff(history) > 0)
    if worsens:
        c.fail("state.history", state["history"], "a non-increasing list (the global best never worsens)")
    x = c.array("state.x", state["x"], (n, d), 0.0, 1.0)
    v = c.array("state.v", state["v"], (n, d), -vmax * (1 + 1e-12), vmax * (1 + 1e-12))
    pbest_x = c.array("state.pbest_x", state["pbest_x"], (n, d), 0.0, 1.0)
    gbest_x = c.array("state.gbest_x", state["gbest_x"], (d,), 0.0, 1.0)
    gbest_f = c.costs("state.gbest_f", [state["gbest_f"]], 1)[0]
    if it and gbest_f != history[-1]:
        c.fail("state.gbest_f", state["gbest_f"], f"the last entry of state.history ({history[-1]!r})")
    pbest_f = c.costs("state.pbest_f", state["pbest_f"], n)
    if np.any(pbest_f < gbest_f):
        c.fail("state.pbest_f", state["pbest_f"], f"{n} costs >= state.gbest_f ({gbest_f!r}, the global best)")
    stall = state["stall"]
    if not isinstance(stall, list) or len(stall) != n:
        c.fail("state.stall", stall, f"a list of {n} integers from 0 to {it}")
    stall = np.array([c.integer("state.stall", s, 0, it) for s in stall], dtype=int)
    refreshed = c.integer("state.refreshed", state["refreshed"], 0, n * it)
    rng_state = state["rng_state"]
    try:
        np.random.PCG64().state = rng_state
    except (TypeError, ValueError, KeyError, OverflowError):
        c.fail("state.rng_state", rng_state, "a numpy PCG64 bit-generator state")
    return SwarmState(iteration=it, x=x, v=v, pbest_x=pbest_x, pbest_f=pbest_f, gbest_x=gbest_x, gbest_f=gbest_f,
                      stall=stall, rng_state=rng_state, history=[float(f) for f in history], refreshed=refreshed)
