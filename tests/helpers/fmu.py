"""Building the FMUs of an FMI version; loading an unpacked FMU (FMI 2.0 or 3.0) with FMPy, every log
message recorded (used in child interpreters too)."""
from __future__ import annotations

import resource
from pathlib import Path

CYCLES = 500
"""Instantiate / free cycles of the memory tests (FMI 2.0 and 3.0, FMPy and the C host)."""
MEMORY_BOUND_KIB = 60 * 1024
"""Allowed RSS growth over the cycles after a warm-up of 20 (60 MiB: 120 kB per cycle)."""
SOLVE_EVERY = {"BallScrewThermal": 1, "BallScrewMechanical": 50}
"""Cycles between a step and an output read. The mechanical FMU solves when a step checks its
outputs or when an output is read; the first solve of an instance builds the nut configuration
(~0.2 s), so only every 50th cycle steps and reads (10 full solves) to keep the test fast. Every
cycle instantiates, initialises, terminates and frees."""


def rss_kib() -> int:
    """This process's resident set size [KiB] (/proc/self/status VmRSS; else the peak from getrusage)."""
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def fmu_slave(fmu_dir: Path, name: str, log: list, instance: str = "probe"):
    """An FMPy slave of the unpacked FMU in ``fmu_dir``, its value references by name, and a logger
    callback that appends (status, message) to ``log``."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu_dir))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=str(fmu_dir), modelIdentifier=name, instanceName=instance,
                      fmiCallLogger=None)
    refs = {v.name: v.valueReference for v in md.modelVariables}

    def logger(env, inst, status, category, message):
        log.append((status, message.decode(errors="replace")))

    return slave, refs, logger


def instantiate(slave, logger) -> None:
    """fmi2Instantiate with a logger that records (status, message); ``slave.component`` is None on failure."""
    from fmpy.fmi2 import (
        calloc,
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
        free,
    )

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    try:
        slave.instantiate(callbacks=callbacks)
    except Exception:  # noqa: BLE001 - FMPy raises when fmi2Instantiate returns NULL
        slave.component = None


def fmus_of_version(fmi_version: int) -> dict[str, Path]:
    """The two FMUs of one FMI version, built into the project's fmus/ (FMI 3.0: fmus/fmi3/; rebuilt
    only when stale, and the two versions never make each other stale). FMI 2.0: as ``built_fmus``."""
    from ballscrew_cosim.fmi.build import build_fmus

    from . import ROOT

    return build_fmus(ROOT / "fmus", fmi_version=fmi_version)


def fmu3_slave(fmu_dir: Path, name: str, log: list, instance: str = "probe"):
    """FMI 3.0: an FMPy slave of the unpacked FMU in ``fmu_dir``, its value references by name, and a
    log-message callback that appends (status, message) to ``log`` (for :func:`instantiate3`)."""
    from fmpy import read_model_description
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(fmu_dir))
    slave = FMU3Slave(guid=md.guid, unzipDirectory=str(fmu_dir), modelIdentifier=name, instanceName=instance,
                      fmiCallLogger=None)
    refs = {v.name: v.valueReference for v in md.modelVariables}

    def logger(env, status, category, message):
        log.append((status, message.decode(errors="replace")))

    return slave, refs, logger


def instantiate3(slave, logger) -> None:
    """fmi3InstantiateCoSimulation with a logger that records (status, message); ``slave.component``
    is None on failure."""
    try:
        slave.instantiate(logMessage=logger)
    except Exception:  # noqa: BLE001 - FMPy raises when fmi3InstantiateCoSimulation returns NULL
        slave.component = None
