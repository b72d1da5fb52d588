"""The Dask client of the sweeps and the calibrations: to a running scheduler (its address checked
first, the whole exchange bounded) or to a local cluster of single-threaded worker processes that
starts and stops cleanly under Ctrl-C.
"""
from __future__ import annotations

import contextlib
import logging
import os
import shlex
import shutil
import signal
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path

from ballscrew_rig import UserInputError

from ..blas_threads import BLAS_THREAD_VARIABLES

QUIET_LOGS = logging.CRITICAL + 1
"""Log level of the local cluster's loggers: above CRITICAL, i.e. none."""
SINGLE_THREAD_ENV = dict.fromkeys(BLAS_THREAD_VARIABLES, "1")
"""Worker environment: one core per worker, no hidden BLAS threads competing for it."""
LOCAL_CLUSTER_CONFIG = {
    # no statistical profiler in the workers (it samples the task thread's stack every 10 ms, for a
    # dashboard this cluster does not have): an idle worker used 30 ms CPU per second with it, 18 without
    "distributed.worker.profile.enabled": False,
    # the event-loop watchdog of the scheduler, the nannies and the workers (it only logs a blocked
    # loop, and this cluster logs nothing) every 1 s instead of 20 ms, the memory monitors (pause, spill,
    # terminate: the tasks hold a few MB) every 1 s instead of 100 ms and the dashboard's system
    # metrics every 5 s instead of 0.5 s: an idle 2-worker cluster used 9.2 % of one core with the
    # defaults (5.0 in this process, which runs the scheduler and the nannies, 2.1 per worker) and
    # 1.6 % so, taken from the cores the tasks run on
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    # the workers' environment before they start: one BLAS thread, and without the nanny's default
    # MALLOC_TRIM_THRESHOLD_=65536: set at all, it fixes glibc's mmap threshold at 128 KB, so every
    # larger array of a run (a time loop's buffers, the records) was mapped and page-faulted afresh
    "distributed.nanny.pre-spawn-environ": dict.fromkeys(BLAS_THREAD_VARIABLES, 1),
}
"""Dask settings of the local cluster (set while it starts; its processes read them then)."""
CONNECT_TIMEOUT_S = 10.0
"""Bound on reaching a scheduler and getting its identity [s] (connect plus one request-reply)."""


def check_scheduler(address: str, timeout_s: float = CONNECT_TIMEOUT_S) -> dict:
    """Ask ``address`` for its identity, all within ``timeout_s``; the reply must be a Dask scheduler's.

    ``distributed.Client(address, timeout=...)`` bounds the TCP connect only: against a port where
    another server listens (an HTTP server, say) its handshake waits for a reply for ever. This
    probe bounds the whole exchange.

    Returns
    -------
    dict
        The scheduler's identity (``type``, ``id``, ``workers``, ...).

    Raises
    ------
    UserInputError
        Nothing answers, or something that is not a Dask scheduler (named in the message).
    """
    import asyncio

    from distributed.comm import connect
    from distributed.comm.addressing import parse_address

    async def identity() -> object:
        comm = await connect(address, timeout=timeout_s)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    def probe(outcome: dict) -> None:
        try:
            outcome["reply"] = asyncio.run(asyncio.wait_for(identity(), timeout_s))
        except BaseException as exc:  # noqa: BLE001 - handed to the calling thread
            outcome["error"] = exc

    allowed = "the address of a running Dask scheduler, e.g. tcp://127.0.0.1:8786"
    try:
        parse_address(address, strict=True)
        # a thread of its own: its own event loop even if the caller's thread runs one (a notebook);
        # a daemon, so a Ctrl-C during the probe does not wait for it
        outcome: dict = {}
        thread = threading.Thread(target=probe, args=(outcome,), name="scheduler-probe", daemon=True)
        thread.start()
        thread.join()
        if "error" in outcome:
            raise outcome["error"]
        reply = outcome["reply"]
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        cause = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if isinstance(exc, TimeoutError) and not str(exc):
            cause = (f"something accepted the connection but gave no Dask scheduler reply within {timeout_s:g} s "
                     "(another kind of server?)")
        raise UserInputError(f"--scheduler '{address}': cannot reach a Dask scheduler ({cause}); "
                             f"allowed: {allowed}") from None
    if not (isinstance(reply, dict) and reply.get("type") == "Scheduler"):
        kind = reply.get("type") if isinstance(reply, dict) else type(reply).__name__
        raise UserInputError(f"--scheduler '{address}': answers as {kind!r}, not as a Dask scheduler; "
                             f"allowed: {allowed}")
    return reply


HELD_SIGNALS = (signal.SIGTERM, signal.SIGINT)
"""Signals recorded instead of handled while the local cluster starts (SIGINT last: see below)."""
_IGNORE_SIGINT_SCRIPT = """#!/bin/sh
# a worker process of a ballscrew local Dask cluster: SIGINT ignored, then this Python
trap "" INT
exec {python} "$@"
"""


@contextlib.contextmanager
def _workers_ignore_sigint() -> Iterator[None]:
    """Every process that ``multiprocessing`` spawns meanwhile (the local cluster's workers, also a
    worker the nanny restarts) starts through a shell script that ignores SIGINT and then execs this
    Python: an ignored signal stays ignored across exec, so Python installs no KeyboardInterrupt
    handler in the workers. A Ctrl-C at the terminal, sent to the whole process group, then
    interrupts only this process, which stops the workers itself, without a traceback from each of
    them. (Before, SIGINT was ignored in this process while the cluster started, so that its
    children inherited it: a Ctrl-C in those 2-5 s was lost.) POSIX only; elsewhere a no-op."""
    import multiprocessing.spawn as mp_spawn

    if os.name != "posix":
        yield
        return
    python = mp_spawn.get_executable()
    folder = Path(tempfile.mkdtemp(prefix="ballscrew-dask-"))
    script = folder / "python"
    script.write_text(_IGNORE_SIGINT_SCRIPT.format(python=shlex.quote(os.fsdecode(python))), encoding="utf-8")
    script.chmod(0o700)
    mp_spawn.set_executable(str(script))
    try:
        yield
    finally:
        mp_spawn.set_executable(python)
        shutil.rmtree(folder, ignore_errors=True)


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM recorded instead of handled inside the block, raised again at its end (only
    in the main thread): a KeyboardInterrupt inside ``LocalCluster()`` would leave its half-started
    processes without anyone to close them; after the block the caller has the cluster to close."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []

    def record(signum: int, frame: object) -> None:
        received.append(signum)

    previous = {s: signal.signal(s, record) for s in HELD_SIGNALS}
    try:
        yield
    finally:
        # SIGINT's handler back last: a KeyboardInterrupt from the previous SIGINT handler (run by a
        # signal just arriving) cannot skip restoring SIGTERM's
        for s in HELD_SIGNALS:
            signal.signal(s, previous[s] if previous[s] is not None else
                          signal.default_int_handler if s == signal.SIGINT else signal.SIG_DFL)
        for s in dict.fromkeys(received):
            signal.raise_signal(s)


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None) -> Iterator[object]:
    """A client to ``scheduler``, or to a new LocalCluster (one single-threaded worker process per core).

    The local cluster logs nothing (:data:`QUIET_LOGS`): its scheduler's and workers' complaints
    while it shuts down after a Ctrl-C (CRITICAL "closed comm" records with tracebacks) are not the
    user's concern, and a task's own exception reaches the caller anyway.

    Raises
    ------
    UserInputError
        The scheduler address cannot be reached, or what answers there is not a Dask scheduler.
    """
    from distributed import Client, LocalCluster

    if scheduler:
        check_scheduler(scheduler)
        try:
            client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise UserInputError(f"--scheduler '{scheduler}': cannot connect ({exc}); allowed: the address of a "
                                 "running Dask scheduler, e.g. tcp://127.0.0.1:8786") from None
        try:
            yield client
        finally:
            client.close()
        return
    import dask

    n = workers or os.cpu_count() or 1
    cluster = None
    with _workers_ignore_sigint():
        try:
            with _signals_held(), dask.config.set(LOCAL_CLUSTER_CONFIG):
                # no dashboard; the scheduler's HTTP server (health, metrics) on a free port: on its
                # default 8787 a second cluster on the machine (two runs at once) printed a 4-line
                # "Port 8787 is already in use" warning
                cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                       scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}, host="127.0.0.1",
                                       env=dict(SINGLE_THREAD_ENV), silence_logs=QUIET_LOGS)
            # a signal that came during the start is raised here, with the cluster in ``cluster``
            with Client(cluster) as client:
                yield client
        finally:
            if cluster is not None:
                cluster.close()
