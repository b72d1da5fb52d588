"""Loading an unpacked FMU with FMPy, every log message recorded (used in child interpreters too)."""
from __future__ import annotations

from pathlib import Path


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
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)
    from fmpy.fmi2 import calloc, free

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    try:
        slave.instantiate(callbacks=callbacks)
    except Exception:  # noqa: BLE001 - FMPy raises when fmi2Instantiate returns NULL
        slave.component = None
