"""The FMI co-simulation calls of one instance through FMPy, FMI 2.0 and 3.0 as one class.

Value references are resolved once and the ctypes buffers of the values that change every step are
allocated once; the hot calls (set, step, get) go straight to the FMU's C functions and return their
status. What differs between the versions (FMPy's slave class, function and method names, the array
layout) is a table per version and two small subclasses (FMI 2.0 and FMI 3.0 standards, chapter 4).
"""
from __future__ import annotations

import ctypes
import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

STATUS = {0: "OK", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}


class SolverFailure(RuntimeError):
    """A model did not converge or produced non-finite numbers, or an FMI call returned discard,
    error or fatal (the CLI exits with code 1)."""


FmuCallError = SolverFailure
"""An FMI call returned discard, error or fatal."""


@dataclass(frozen=True)
class FloatVariable:
    """A real (FMI 2) / Float64 (FMI 3) variable: a scalar, or an array that FMI 3 holds as one
    variable with a fixed dimension and FMI 2 as one scalar per element (docs/fmu.md)."""

    name: str
    """FMI 3 name (of a scalar: its FMI 2 name too)."""
    fmi2_names: tuple[str, ...]
    """The FMI 2 scalars, in the order of the FMI 3 array's elements."""

    @property
    def size(self) -> int:
        return len(self.fmi2_names)


def scalar(name: str) -> FloatVariable:
    return FloatVariable(name, (name,))


def as_variables(variables: Sequence[str | FloatVariable]) -> list[FloatVariable]:
    """A plain name stands for one scalar of that name."""
    return [v if isinstance(v, FloatVariable) else scalar(v) for v in variables]


class LogCollector:
    """Keeps the FMU's log messages (the last 200); each FMI version wraps :meth:`record` in its
    own callback type."""

    def __init__(self) -> None:
        self.messages: list[tuple[int, str]] = []

    def record(self, status: int, message: bytes | None) -> None:
        self.messages.append((int(status), message.decode("utf-8", "replace") if message else ""))
        del self.messages[:-200]

    def last_error(self) -> str:
        for status, text in reversed(self.messages):
            if status >= 2:
                return text
        return self.messages[-1][1] if self.messages else ""


Getter = Callable[[], "tuple[int, np.ndarray]"]
"""A prepared read: ``() -> (status, values)``."""
IntegerGetter = Callable[[], "tuple[int, list[int]]"]
"""A prepared read of integers: ``() -> (status, values)``."""
Setter = Callable[[Any], int]
"""A prepared write: ``(values) -> status``."""


class SignaturesOnce:
    """Mixed into FMPy's slave classes: the ctypes signatures of the FMI functions read once per class.

    FMPy's ``_FMU._loadFunctions`` derives each function's ``argtypes`` / ``restype`` from the
    annotations of its Python wrapper with ``inspect`` at every instantiation: about 150 functions,
    6 ms per FMI 3.0 instance and 3 ms per FMI 2.0 instance, where a run instantiates two. The
    signatures belong to the class, not to the library: the first instance reads them through
    FMPy's own code, later ones set them on the functions of their newly loaded library."""

    def _loadFunctions(self) -> None:
        cls = type(self)
        known = cls.__dict__.get("_signatures")
        if known is None:
            super()._loadFunctions()
            cls._signatures = {name: (f.argnames, f.argtypes, f.restype) for name, f in self._functions.items()}
            return
        for name, (argnames, argtypes, restype) in known.items():
            function = getattr(self.dll, name)
            function.argnames, function.argtypes, function.restype = argnames, argtypes, restype
            self._functions[name] = function


@functools.cache
def signatures_once(slave_class: type) -> type:
    """``slave_class`` (FMPy's FMU2Slave / FMU3Slave) with :class:`SignaturesOnce` mixed in."""
    return type(slave_class.__name__, (SignaturesOnce, slave_class), {"__module__": __name__})


class FmiCalls:
    """The co-simulation calls of one instance (FMPy's FMU2Slave / FMU3Slave); statuses are returned
    (hot calls) or raised as FMPy's FMICallException (the rest), and ``FmuInstance`` checks them.
    A subclass gives :attr:`NAMES`, :attr:`START_TYPES`, the instantiation, the initialisation,
    :meth:`_refs` and :meth:`do_step`."""

    NAMES: ClassVar[dict[str, str]]
    """The FMI function behind each method: for messages, for the hot calls, and (without the
    ``fmi2`` / ``fmi3`` prefix, first letter lower case) the FMPy slave method of the others."""
    START_TYPES: ClassVar[dict[str, type]]
    """FMI type of a start value -> Python type, set with FMPy's ``set<type>``; other types: a string."""

    def __init__(self, md: Any, fmu: Any) -> None:
        self.variables = {v.name: v for v in md.modelVariables}
        self.fmu = fmu
        self._fn = fmu._functions
        self._component = fmu.component

    def _method(self, key: str) -> Callable[..., Any]:
        """FMPy's method for ``NAMES[key]``: ``fmi2GetFMUstate`` -> ``getFMUstate``."""
        name = self.NAMES[key][len("fmi2"):]
        return getattr(self.fmu, name[0].lower() + name[1:])

    def set_start(self, var: Any, value: Any) -> None:
        kind = self.START_TYPES.get(var.type)
        getattr(self.fmu, f"set{var.type}" if kind else "setString")([var.valueReference], [(kind or str)(value)])

    def _refs(self, variables: list[FloatVariable]) -> tuple[Any, tuple[int, ...], int]:
        """(value references, the count arguments of the get/set call: ``nvr`` and, FMI 3, ``nValues``,
        number of values)."""
        raise NotImplementedError

    def float_setter(self, variables: list[FloatVariable]) -> Setter:
        vr, counts, n = self._refs(variables)
        buf = (ctypes.c_double * n)()
        view = np.frombuffer(buf, dtype=np.float64, count=n)   # filled by NumPy, not value by value
        fn, component, nvr, tail = self._fn[self.NAMES["set_real"]], self._component, counts[0], counts[1:]

        def setter(values: Any) -> int:
            view[:] = values
            return fn(component, vr, nvr, buf, *tail)

        return setter

    def float_getter(self, variables: list[FloatVariable]) -> Getter:
        vr, counts, n = self._refs(variables)
        buf = (ctypes.c_double * n)()
        fn, component, nvr, tail = self._fn[self.NAMES["get_real"]], self._component, counts[0], counts[1:]

        def getter() -> tuple[int, np.ndarray]:
            return fn(component, vr, nvr, buf, *tail), np.frombuffer(buf, dtype=np.float64, count=n).copy()

        return getter

    def integer_getter(self, names: list[str]) -> IntegerGetter:
        """A prepared read of scalar Integer (FMI 2) / Int32 (FMI 3) variables, like :meth:`float_getter`."""
        vr, counts, n = self._refs(as_variables(names))
        buf = (ctypes.c_int32 * n)()
        fn, args = self._fn[self.NAMES["get_integer"]], (self._component, vr, counts[0], buf, *counts[1:])

        def getter() -> tuple[int, list[int]]:
            return fn(*args), buf[:]

        return getter

    def get_integer(self, names: list[str]) -> list[int]:
        return self._method("get_integer")([self.variables[n].valueReference for n in names])

    def get_state(self) -> Any:
        return self._method("get_state")()

    def set_state(self, state: Any) -> None:
        self._method("set_state")(state)

    def free_state(self, state: Any) -> None:
        self._method("free_state")(state)

    def serialize_state(self, state: Any) -> bytes:
        return bytes(self._method("serialize_state")(state))

    def deserialize_state(self, data: bytes) -> Any:
        return self._method("deserialize_state")(bytes(data))

    def terminate(self) -> None:
        self.fmu.terminate()

    def free(self) -> None:
        self.fmu.freeInstance()


class Fmi2Calls(FmiCalls):
    """FMI 2.0: an array is one scalar per element, each with its value reference."""

    NAMES: ClassVar[dict[str, str]] = {
        "instantiate": "fmi2Instantiate", "set_real": "fmi2SetReal", "get_real": "fmi2GetReal",
        "get_integer": "fmi2GetInteger", "do_step": "fmi2DoStep", "get_state": "fmi2GetFMUstate",
        "set_state": "fmi2SetFMUstate", "free_state": "fmi2FreeFMUstate", "serialize_state": "fmi2SerializeFMUstate",
        "deserialize_state": "fmi2DeSerializeFMUstate"}
    START_TYPES: ClassVar[dict[str, type]] = {"Real": float, "Integer": int, "Boolean": bool}

    def __init__(self, md: Any, unzip_dir: Path, instance_name: str, log: LogCollector) -> None:
        from fmpy.fmi2 import (
            FMU2Slave,
            defaultCallbacks,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        self._logger = fmi2CallbackLoggerTYPE(lambda env, inst, status, category, message: log.record(status, message))
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = self._logger
        callbacks.allocateMemory = defaultCallbacks.allocateMemory
        callbacks.freeMemory = defaultCallbacks.freeMemory
        self._callbacks = callbacks
        fmu = signatures_once(FMU2Slave)(guid=md.guid, unzipDirectory=str(unzip_dir),
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)
        fmu.instantiate(callbacks=callbacks, loggingOn=True)
        super().__init__(md, fmu)

    def initialize(self, start_time_s: float, stop_time_s: float | None) -> None:
        self.fmu.setupExperiment(startTime=start_time_s, stopTime=stop_time_s)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def _refs(self, variables: list[FloatVariable]) -> tuple[Any, tuple[int, ...], int]:
        names = [n for v in variables for n in v.fmi2_names]
        return (ctypes.c_uint * len(names))(*[self.variables[n].valueReference for n in names]), (len(names),), \
            len(names)

    def do_step(self, time_s: float, step_s: float) -> int:
        return self._fn["fmi2DoStep"](self._component, time_s, step_s, 1)


class Fmi3Calls(FmiCalls):
    """FMI 3.0: an array is one value reference, ``nValues`` the sum of the sizes, so one
    fmi3GetFloat64 / fmi3SetFloat64 moves every array a side exchanges."""

    NAMES: ClassVar[dict[str, str]] = {
        "instantiate": "fmi3InstantiateCoSimulation", "set_real": "fmi3SetFloat64", "get_real": "fmi3GetFloat64",
        "get_integer": "fmi3GetInt32", "do_step": "fmi3DoStep", "get_state": "fmi3GetFMUState",
        "set_state": "fmi3SetFMUState", "free_state": "fmi3FreeFMUState", "serialize_state": "fmi3SerializeFMUState",
        "deserialize_state": "fmi3DeserializeFMUState"}
    START_TYPES: ClassVar[dict[str, type]] = {"Float64": float, "Int32": int, "Boolean": bool}

    def __init__(self, md: Any, unzip_dir: Path, instance_name: str, log: LogCollector) -> None:
        from fmpy.fmi3 import FMU3Slave

        fmu = signatures_once(FMU3Slave)(guid=md.guid, unzipDirectory=str(unzip_dir),
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)
        fmu.instantiate(loggingOn=True, logMessage=lambda env, status, category, message: log.record(status, message))
        super().__init__(md, fmu)
        self._step_flags = [ctypes.c_bool() for _ in range(3)]
        self._last_time = ctypes.c_double()

    def initialize(self, start_time_s: float, stop_time_s: float | None) -> None:
        self.fmu.enterInitializationMode(startTime=start_time_s, stopTime=stop_time_s)
        self.fmu.exitInitializationMode()

    def size(self, var: Any) -> int:
        """Number of values of a variable: the product of its dimensions' start values (1: scalar)."""
        n = 1
        for dim in var.dimensions:
            n *= int(dim.start) if dim.start is not None else int(self._structural(dim.valueReference))
        return n

    def _structural(self, vr: int) -> str:
        return next(v.start for v in self.variables.values() if v.valueReference == vr)

    def _refs(self, variables: list[FloatVariable]) -> tuple[Any, tuple[int, ...], int]:
        found = [self.variables[v.name] for v in variables]
        for v, var in zip(variables, found):
            if self.size(var) != v.size:
                raise FmuCallError(f"{v.name} has {self.size(var)} values in the FMU; expected {v.size} (the "
                                   "coupling table embedded in it)")
        n = sum(v.size for v in variables)
        return (ctypes.c_uint * len(found))(*[var.valueReference for var in found]), (len(found), n), n

    def do_step(self, time_s: float, step_s: float) -> int:
        event, terminate, early = (ctypes.byref(f) for f in self._step_flags)
        return self._fn["fmi3DoStep"](self._component, time_s, step_s, True, event, terminate, early,
                                      ctypes.byref(self._last_time))


FMI_CALLS = {"2.0": Fmi2Calls, "3.0": Fmi3Calls}
"""The calls object of each ``fmiVersion`` of modelDescription.xml."""
