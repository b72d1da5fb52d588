"""Ctrl-C (SIGINT) and SIGTERM: a KeyboardInterrupt, but never inside a model call.

The FMUs are Python slaves running in this interpreter behind a C boundary: a KeyboardInterrupt
raised inside an FMU call comes back as fmi2Error/fmi2Fatal (the run then looked like a solver
failure, and once the C wrapper's state was corrupted). So :func:`install` makes both signals raise
KeyboardInterrupt only outside :func:`deferred` blocks; inside one (every call into a model side,
:func:`guard_calls`) the signal is remembered and raised when the call has returned, i.e. between
two model steps. :func:`interrupted` tells the CLI that a signal came, so a failure that a signal
caused anyway is still reported as an interruption.
"""
from __future__ import annotations

import functools
import inspect
import signal
from contextlib import contextmanager
from typing import Any, Iterator

_depth = 0
_pending: int | None = None
_received: int | None = None


def _handler(signum: int, frame: Any) -> None:  # noqa: ANN401
    global _pending, _received
    _received = signum
    if _depth:
        _pending = signum
        return
    raise KeyboardInterrupt(signal.Signals(signum).name)


def install() -> None:
    """SIGINT and SIGTERM raise KeyboardInterrupt (deferred inside model calls)."""
    global _pending, _received
    _pending = _received = None
    signal.signal(signal.SIGINT, _handler)
    signal.signal(signal.SIGTERM, _handler)


def interrupted() -> str | None:
    """Name of the signal received since :func:`install` (e.g. ``'SIGINT'``), or None."""
    return None if _received is None else signal.Signals(_received).name


@contextmanager
def deferred() -> Iterator[None]:
    """A block no signal interrupts; a signal received inside it raises KeyboardInterrupt at its end."""
    global _depth, _pending
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1
        if _depth == 0 and _pending is not None:
            name = signal.Signals(_pending).name
            _pending = None
            raise KeyboardInterrupt(name)


def guard_calls(side: Any, on_call: dict[str, Any] | None = None) -> Any:  # noqa: ANN401
    """Wrap every public method of ``side`` (on the instance) in :func:`deferred`; returns ``side``.

    ``on_call`` maps a method name to a callable run after each successful call (progress)."""
    on_call = on_call or {}
    for name, _ in inspect.getmembers(type(side), inspect.isfunction):
        if name.startswith("_"):
            continue
        method = getattr(side, name)

        @functools.wraps(method)
        def call(*args: Any, _method: Any = method, _after: Any = on_call.get(name), **kwargs: Any) -> Any:  # noqa: ANN401
            with deferred():
                result = _method(*args, **kwargs)
            if _after is not None:
                _after()
            return result

        setattr(side, name, call)
    return side


def quiet_resource_tracker() -> None:
    """Keep the multiprocessing resource tracker (started by Dask's local cluster) off the terminal.

    A tracker killed under a run is relaunched by the next semaphore call, and the new one printed a
    ``KeyError`` traceback for every semaphore the dead one had registered (CPython 3.11,
    ``multiprocessing/resource_tracker.py`` ``main``), after a ``UserWarning``. With this, a tracker
    starts with its stderr on ``/dev/null`` and a relaunch says so in one line. Idempotent; it
    wraps the process's tracker (``resource_tracker._resource_tracker``, no public hook exists).
    """
    import os
    import sys
    import warnings
    from multiprocessing import resource_tracker

    tracker = resource_tracker._resource_tracker
    original = tracker.ensure_running
    if getattr(original, "quiet", False):
        return

    def ensure_running() -> None:
        if tracker._fd is not None and tracker._check_alive():
            return  # running: nothing to start, fd 2 untouched
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            devnull, saved = os.open(os.devnull, os.O_WRONLY), os.dup(2)
            try:
                os.dup2(devnull, 2)  # the tracker inherits fd 2 when it is spawned
                original()
            finally:
                os.dup2(saved, 2)
                os.close(saved)
                os.close(devnull)
        if any("died unexpectedly" in str(w.message) for w in caught):
            print("warning: the multiprocessing resource tracker was killed; a new one runs (semaphores the old one "
                  "tracked may stay in /dev/shm until reboot)", file=sys.stderr)

    ensure_running.quiet = True  # type: ignore[attr-defined]
    tracker.ensure_running = ensure_running
