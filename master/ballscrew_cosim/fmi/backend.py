"""FMU-backed implementation of the master protocol, through FMPy, for FMI 2.0 and FMI 3.0 FMUs.

Low overhead: value references are resolved once, the ctypes arrays for the values that change
every step are allocated once, and the hot calls (set, step, get) go straight to the FMU's C
functions with their status checked here. The FMI version is one small object (:class:`Fmi2Calls`
or :class:`Fmi3Calls`, chosen from the FMU's modelDescription.xml) with the same methods;
:class:`FmuInstance` adds what both share (status checks, one-line messages, no call after
Error / Fatal or free), and the sides speak in :class:`FloatVariable` (an FMI 3 name, and the FMI 2
scalars it stands for): FMI 3 moves an array in one call, FMI 2 element by element.
"""
from __future__ import annotations

import ctypes
import json
import os
import shutil
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, ClassVar, Sequence

import numpy as np

from ballscrew_slave.variables import BALL_OUTPUTS, THERMAL_SCALAR_OUTPUTS
from ballscrew_rig.friction_curve import FRICTION_CURVE_VARIABLE, FrictionCurve, friction_curve_speeds_rad_s
from ballscrew_slave.variables import THERMAL_PARAMETERS as THERMAL_PARAMETER_TABLE
from ballscrew_rig.vocabulary import SENSOR_NAMES

from ..coupling.protocol import BALL_QUANTITIES, COUPLING_COMPONENTS, MechanicalResult, SolverFailure

STATUS = {0: "OK", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}

THERMAL_FMI_OUTPUTS = {name: name for name in SENSOR_NAMES}
THERMAL_FMI_OUTPUTS.update({key: fmi for fmi, key, _, _ in THERMAL_SCALAR_OUTPUTS})
"""Key of ``ThermalModel.outputs()`` -> FMI variable of the thermal FMU (tables: ballscrew_rig.fmi_variables)."""

THERMAL_PARAMETERS = {field: fmi for fmi, field, _, _ in THERMAL_PARAMETER_TABLE}
"""ThermalParameterSet field -> FMI parameter of the thermal FMU."""

BALL_FMI = {key: fmi for fmi, key, _, _ in BALL_OUTPUTS}
"""Per-ball result field -> the ``ball[j].<name>`` (FMI 2) / ``ball.<name>`` (FMI 3) of the mechanical FMU."""


FmuCallError = SolverFailure
"""An FMI call returned discard, error or fatal (the CLI maps SolverFailure to exit code 1)."""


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


def coupling_variables(node_counts: dict[str, int]) -> list[FloatVariable]:
    """``<component>.T`` (FMI 3) / ``<component>.T[i]`` (FMI 2), i = 1..n, per coupling component."""
    return [FloatVariable(f"{c}.T", tuple(f"{c}.T[{i + 1}]" for i in range(node_counts[c])))
            for c in COUPLING_COMPONENTS]


def curve_names(kind: str, n: int) -> list[str]:
    """FMI 2 names ``nut_friction_curve.<kind>[k]``, k = 1..n (kind ``torque`` or ``speed``)."""
    return [f"{FRICTION_CURVE_VARIABLE}.{kind}[{k + 1}]" for k in range(n)]


def curve_variable(kind: str, n: int) -> FloatVariable:
    """``nut_friction_curve.<kind>`` (FMI 3) / :func:`curve_names` (FMI 2)."""
    return FloatVariable(f"{FRICTION_CURVE_VARIABLE}.{kind}", tuple(curve_names(kind, n)))


def ball_variables(n_balls: int) -> list[FloatVariable]:
    """``ball.<field>`` (FMI 3) / ``ball[j].<field>`` (FMI 2), j = 1..n, in :data:`BALL_QUANTITIES` order."""
    return [FloatVariable(f"ball.{BALL_FMI[q]}", tuple(f"ball[{j + 1}].{BALL_FMI[q]}" for j in range(n_balls)))
            for q in BALL_QUANTITIES]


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
Setter = Callable[[Any], int]
"""A prepared write: ``(values) -> status``."""


class Fmi2Calls:
    """The FMI 2.0 co-simulation calls of one instance (FMPy's FMU2Slave); statuses are returned
    (hot calls) or raised as FMPy's FMICallException (the rest), and :class:`FmuInstance` checks them."""

    NAMES: ClassVar[dict[str, str]] = {
        "instantiate": "fmi2Instantiate", "set_real": "fmi2SetReal", "get_real": "fmi2GetReal",
        "get_integer": "fmi2GetInteger", "do_step": "fmi2DoStep", "get_state": "fmi2GetFMUstate",
        "set_state": "fmi2SetFMUstate", "serialize_state": "fmi2SerializeFMUstate",
        "deserialize_state": "fmi2DeSerializeFMUstate"}
    """The FMI function behind each method (for messages)."""

    def __init__(self, md: Any, unzip_dir: Path, instance_name: str, log: LogCollector) -> None:
        from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

        self.variables = {v.name: v for v in md.modelVariables}
        self._logger = fmi2CallbackLoggerTYPE(lambda env, inst, status, category, message: log.record(status, message))
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = self._logger
        callbacks.allocateMemory = defaultCallbacks.allocateMemory
        callbacks.freeMemory = defaultCallbacks.freeMemory
        self._callbacks = callbacks
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(unzip_dir),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)
        self.fmu.instantiate(callbacks=callbacks, loggingOn=True)
        self._fn = self.fmu._functions
        self._component = self.fmu.component

    def set_start(self, var: Any, value: Any) -> None:
        setter = {"Real": (self.fmu.setReal, float), "Integer": (self.fmu.setInteger, int),
                  "Boolean": (self.fmu.setBoolean, bool)}.get(var.type, (self.fmu.setString, str))
        setter[0]([var.valueReference], [setter[1](value)])

    def initialize(self, start_time_s: float, stop_time_s: float | None) -> None:
        self.fmu.setupExperiment(startTime=start_time_s, stopTime=stop_time_s)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def _refs(self, variables: list[FloatVariable]) -> tuple[Any, int]:
        names = [n for v in variables for n in v.fmi2_names]
        return (ctypes.c_uint * len(names))(*[self.variables[n].valueReference for n in names]), len(names)

    def float_setter(self, variables: list[FloatVariable]) -> Setter:
        vr, n = self._refs(variables)
        buf = (ctypes.c_double * n)()
        fn, component = self._fn["fmi2SetReal"], self._component

        def setter(values: Any) -> int:
            buf[:] = values
            return fn(component, vr, n, buf)

        return setter

    def float_getter(self, variables: list[FloatVariable]) -> Getter:
        vr, n = self._refs(variables)
        buf = (ctypes.c_double * n)()
        fn, component = self._fn["fmi2GetReal"], self._component

        def getter() -> tuple[int, np.ndarray]:
            return fn(component, vr, n, buf), np.frombuffer(buf, dtype=np.float64, count=n).copy()

        return getter

    def get_integer(self, names: list[str]) -> list[int]:
        return self.fmu.getInteger([self.variables[n].valueReference for n in names])

    def do_step(self, time_s: float, step_s: float) -> int:
        return self._fn["fmi2DoStep"](self._component, time_s, step_s, 1)

    def get_state(self) -> Any:
        return self.fmu.getFMUstate()

    def set_state(self, state: Any) -> None:
        self.fmu.setFMUstate(state)

    def free_state(self, state: Any) -> None:
        self.fmu.freeFMUstate(state)

    def serialize_state(self, state: Any) -> bytes:
        return bytes(self.fmu.serializeFMUstate(state))

    def deserialize_state(self, data: bytes) -> Any:
        return self.fmu.deSerializeFMUstate(bytes(data))

    def terminate(self) -> None:
        self.fmu.terminate()

    def free(self) -> None:
        self.fmu.freeInstance()


class Fmi3Calls:
    """The FMI 3.0 co-simulation calls of one instance (FMPy's FMU3Slave), the methods of
    :class:`Fmi2Calls`: an array is one value reference, ``nValues`` the sum of the sizes, so one
    fmi3GetFloat64 / fmi3SetFloat64 moves every array a side exchanges."""

    NAMES: ClassVar[dict[str, str]] = {
        "instantiate": "fmi3InstantiateCoSimulation", "set_real": "fmi3SetFloat64", "get_real": "fmi3GetFloat64",
        "get_integer": "fmi3GetInt32", "do_step": "fmi3DoStep", "get_state": "fmi3GetFMUState",
        "set_state": "fmi3SetFMUState", "serialize_state": "fmi3SerializeFMUState",
        "deserialize_state": "fmi3DeserializeFMUState"}
    """The FMI function behind each method (for messages)."""

    def __init__(self, md: Any, unzip_dir: Path, instance_name: str, log: LogCollector) -> None:
        from fmpy.fmi3 import FMU3Slave

        self.variables = {v.name: v for v in md.modelVariables}
        self.fmu = FMU3Slave(guid=md.guid, unzipDirectory=str(unzip_dir),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)
        self.fmu.instantiate(loggingOn=True,
                             logMessage=lambda env, status, category, message: log.record(status, message))
        self._fn = self.fmu._functions
        self._component = self.fmu.component
        self._step_flags = [ctypes.c_bool() for _ in range(3)]
        self._last_time = ctypes.c_double()

    def set_start(self, var: Any, value: Any) -> None:
        setter = {"Float64": (self.fmu.setFloat64, float), "Int32": (self.fmu.setInt32, int),
                  "Boolean": (self.fmu.setBoolean, bool)}.get(var.type, (self.fmu.setString, str))
        setter[0]([var.valueReference], [setter[1](value)])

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

    def _refs(self, variables: list[FloatVariable]) -> tuple[Any, int, int]:
        found = [self.variables[v.name] for v in variables]
        for v, var in zip(variables, found):
            if self.size(var) != v.size:
                raise FmuCallError(f"{v.name} has {self.size(var)} values in the FMU; expected {v.size} (the "
                                   "coupling table embedded in it)")
        return (ctypes.c_uint * len(found))(*[var.valueReference for var in found]), len(found), \
            sum(v.size for v in variables)

    def float_setter(self, variables: list[FloatVariable]) -> Setter:
        vr, nvr, n = self._refs(variables)
        buf = (ctypes.c_double * n)()
        fn, component = self._fn["fmi3SetFloat64"], self._component

        def setter(values: Any) -> int:
            buf[:] = values
            return fn(component, vr, nvr, buf, n)

        return setter

    def float_getter(self, variables: list[FloatVariable]) -> Getter:
        vr, nvr, n = self._refs(variables)
        buf = (ctypes.c_double * n)()
        fn, component = self._fn["fmi3GetFloat64"], self._component

        def getter() -> tuple[int, np.ndarray]:
            return fn(component, vr, nvr, buf, n), np.frombuffer(buf, dtype=np.float64, count=n).copy()

        return getter

    def get_integer(self, names: list[str]) -> list[int]:
        return self.fmu.getInt32([self.variables[n].valueReference for n in names])

    def do_step(self, time_s: float, step_s: float) -> int:
        event, terminate, early = (ctypes.byref(f) for f in self._step_flags)
        return self._fn["fmi3DoStep"](self._component, time_s, step_s, True, event, terminate, early,
                                      ctypes.byref(self._last_time))

    def get_state(self) -> Any:
        return self.fmu.getFMUState()

    def set_state(self, state: Any) -> None:
        self.fmu.setFMUState(state)

    def free_state(self, state: Any) -> None:
        self.fmu.freeFMUState(state)

    def serialize_state(self, state: Any) -> bytes:
        return bytes(self.fmu.serializeFMUState(state))

    def deserialize_state(self, data: bytes) -> Any:
        return self.fmu.deserializeFMUState(bytes(data))

    def terminate(self) -> None:
        self.fmu.terminate()

    def free(self) -> None:
        self.fmu.freeInstance()


FMI_CALLS = {"2.0": Fmi2Calls, "3.0": Fmi3Calls}
"""The calls object of each ``fmiVersion`` of modelDescription.xml."""


class FmuInstance:
    """One FMI 2.0 or FMI 3.0 co-simulation instance loaded with FMPy (value references resolved once).

    Parameters
    ----------
    fmu_path
        The .fmu file.
    instance_name
        FMI instance name.
    unzip_dir
        Where the FMU is extracted (default: a temporary folder removed by :meth:`close`).
    """

    def __init__(self, fmu_path: Path, instance_name: str, unzip_dir: Path | None = None) -> None:
        from fmpy import extract, read_model_description

        self.path = Path(fmu_path)
        self.md = read_model_description(str(self.path))
        calls = FMI_CALLS.get(self.md.fmiVersion)
        if calls is None:
            raise FmuCallError(f"{self.path}: fmiVersion {self.md.fmiVersion!r}; allowed: "
                               f"{', '.join(FMI_CALLS)} (co-simulation)")
        self.fmi_version = int(self.md.fmiVersion[0])
        self._own_dir = unzip_dir is None
        self.unzip_dir = Path(extract(str(self.path))) if unzip_dir is None else Path(unzip_dir)
        self.log = LogCollector()
        self.failure = ""
        """Set by the first Error / Fatal: the message; every later call is refused (FMI 2.0 and 3.0
        allow only freeing the instance after Error, and no call at all after Fatal)."""
        self._fatal = False
        self.fmu = None
        try:
            self.calls = calls(self.md, self.unzip_dir, instance_name, self.log)
        except Exception as exc:  # noqa: BLE001 - FMPy raises a bare Exception when instantiation returns NULL
            self.close()
            self._fail(4, f"{calls.NAMES['instantiate']} failed: {exc}; {self.log.last_error() or 'no log message'}")
        self.fmu = self.calls.fmu
        self.variables = self.calls.variables
        self.vr = {name: v.valueReference for name, v in self.variables.items()}
        self.time_s = 0.0

    # -- checked raw calls ---------------------------------------------------------------------
    def check(self, status: int, what: str) -> None:
        if status > 1:
            self._fail(status, f"{what} returned {STATUS.get(status, status)}: "
                               f"{self.log.last_error() or 'no log message'}")

    def _fail(self, status: int, text: str) -> None:
        """Raise FmuCallError with one line; after Error or Fatal the instance takes no more calls."""
        message = f"{self.md.modelName}: {' '.join(str(text).split())}"
        if status >= 3 and not self.failure:
            self.failure, self._fatal = message, status >= 4
        raise FmuCallError(message)

    def _raised(self, exc: Exception, what: str) -> None:
        """An FMPy call raised (FMICallException carries the status): one line with the FMU's message."""
        self._fail(getattr(exc, "status", 3), f"{what} failed: {exc}; {self.log.last_error() or 'no log message'}")

    def usable(self, what: str) -> None:
        """Raise FmuCallError instead of calling ``what`` on a freed or failed instance."""
        if self.fmu is None:
            raise FmuCallError(f"{self.md.modelName}: {what} refused: the instance was freed")
        if self.failure:
            raise FmuCallError(f"{self.md.modelName}: {what} refused: the instance failed earlier ({self.failure})")

    def set_parameters(self, values: dict[str, Any]) -> None:
        """Set start values of parameters (before initialisation), by FMI name and declared type."""
        for name, value in values.items():
            var = self.variables.get(name)
            if var is None:
                raise KeyError(f"{self.md.modelName} has no variable '{name}'")
            self.usable(f"setting {name}")
            try:
                self.calls.set_start(var, value)
            except Exception as exc:  # noqa: BLE001 - FMICallException
                self._raised(exc, f"setting {name} = {value!r}")

    def initialize(self, start_time_s: float = 0.0, stop_time_s: float | None = None) -> None:
        self.usable("initialisation")
        try:
            self.calls.initialize(start_time_s, stop_time_s)
        except Exception as exc:  # noqa: BLE001
            self._raised(exc, "initialisation")
        errors = [text for status, text in self.log.messages if status >= 3]
        if errors:
            self._fail(3, errors[-1])
        self.time_s = start_time_s

    def real_setter(self, variables: Sequence[str | FloatVariable]) -> Callable[[Any], None]:
        """A fast setter of these real variables (a name: one scalar): ``setter(values)``, the
        arrays' elements in order."""
        raw, what = self.calls.float_setter(as_variables(variables)), self.calls.NAMES["set_real"]

        def setter(values: Any) -> None:
            self.usable(what)
            self.check(raw(values), what)

        return setter

    def real_getter(self, variables: Sequence[str | FloatVariable]) -> Callable[[], np.ndarray]:
        """A fast getter of these real variables (a name: one scalar): ``getter() -> ndarray``."""
        raw, what = self.calls.float_getter(as_variables(variables)), self.calls.NAMES["get_real"]

        def getter() -> np.ndarray:
            self.usable(what)
            status, values = raw()
            self.check(status, what)
            return values

        return getter

    def _call(self, method: str, *args: Any) -> Any:
        """``self.calls.<method>(*args)`` on a usable instance; what FMPy raises becomes one line."""
        what = self.calls.NAMES[method]
        self.usable(what)
        try:
            return getattr(self.calls, method)(*args)
        except Exception as exc:  # noqa: BLE001 - FMICallException
            self._raised(exc, what)

    def get_integer(self, names: list[str]) -> list[int]:
        """Integer (FMI 2) / Int32 (FMI 3) variables by name."""
        return self._call("get_integer", names)

    def do_step(self, time_s: float, step_s: float) -> None:
        what = self.calls.NAMES["do_step"]
        self.usable(what)
        self.check(self.calls.do_step(time_s, step_s), f"{what}(t = {time_s:g}, h = {step_s:g})")
        self.time_s = time_s + step_s

    def get_state(self) -> Any:
        """Get FMU state: the FMU's whole state (free it with :meth:`free_state`)."""
        return self._call("get_state")

    def set_state(self, state: Any) -> None:
        self._call("set_state", state)

    def free_state(self, state: Any) -> None:
        """Free FMUstate; nothing on a freed or failed instance (its states went with it)."""
        if self.fmu is not None and not self.failure and state is not None:
            self.calls.free_state(state)

    def serialize_state(self, state: Any) -> bytes:
        """Serialized state size + serialize state."""
        return self._call("serialize_state", state)

    def deserialize_state(self, data: bytes) -> Any:
        """A state to pass to :meth:`set_state` (free it with :meth:`free_state`)."""
        return self._call("deserialize_state", data)

    def close(self) -> None:
        """Terminate and free the instance; after Error only the free, after Fatal neither
        (the instance is leaked: FMI allows no call on it)."""
        if self.fmu is not None:
            if not self.failure:
                try:
                    self.calls.terminate()
                except Exception:  # noqa: BLE001 - a failed instance may refuse; free it anyway
                    pass
            if not self._fatal:
                self.calls.free()
            self.fmu = None
        if self._own_dir:
            shutil.rmtree(self.unzip_dir, ignore_errors=True)


def read_coupling_table(fmu_path: Path) -> dict[str, Any]:
    """The coupling-node table embedded in an FMU."""
    with zipfile.ZipFile(fmu_path) as zf:
        return json.loads(zf.read("resources/coupling_nodes.json"))


class FmuSide:
    """What both FMU-backed sides share: one FMU instance, its state for rollback, closing it."""

    def __init__(self, instance: FmuInstance) -> None:
        self.instance = instance

    def get_state(self) -> Any:
        return self.instance.get_state()

    def set_state(self, state: Any) -> None:
        self.instance.set_state(state)

    def release_state(self, state: Any) -> None:
        self.instance.free_state(state)

    def close(self) -> None:
        self.instance.close()


class FmuThermal(FmuSide):
    """:class:`~ballscrew_cosim.coupling.protocol.ThermalSide` over the BallScrewThermal FMU in its
    internal-cycle mode (it follows the scenario's cycle itself: :func:`thermal_cycle_parameters`)."""

    def __init__(self, instance: FmuInstance, node_counts: dict[str, int], curve_points: int) -> None:
        super().__init__(instance)
        self._counts = node_counts
        self._set = instance.real_setter([curve_variable("torque", curve_points), "ambient_temperature"])
        self._keys = list(THERMAL_FMI_OUTPUTS)
        self._get_outputs = instance.real_getter([THERMAL_FMI_OUTPUTS[k] for k in self._keys])
        self._get_coupling = instance.real_getter(coupling_variables(node_counts))
        self._split = np.cumsum([node_counts[c] for c in COUPLING_COMPONENTS])[:-1]

    def set_inputs(self, nut_friction_curve: FrictionCurve, ambient_temperature_K: float) -> None:
        self._set(np.append(nut_friction_curve.torques_Nm, ambient_temperature_K))

    def step(self, time_s: float, step_s: float) -> None:
        self.instance.do_step(time_s, step_s)

    def outputs(self) -> dict[str, float]:
        return dict(zip(self._keys, self._get_outputs().tolist()))

    def coupling_temperatures(self) -> dict[str, np.ndarray]:
        parts = np.split(self._get_coupling(), self._split)
        return dict(zip(COUPLING_COMPONENTS, parts))


class FmuMechanical(FmuSide):
    """:class:`~ballscrew_cosim.coupling.protocol.MechanicalSide` over the BallScrewMechanical FMU."""

    def __init__(self, instance: FmuInstance, node_counts: dict[str, int], n_balls: int, curve_points: int) -> None:
        super().__init__(instance)
        self._set = instance.real_setter(coupling_variables(node_counts) + ["axial_load", "spindle_speed",
                                                                            "nut_position", "sensor_holder_temperature"])
        self._get_scalars = instance.real_getter(["displacement", "preload_force", "nut_friction_torque",
                                                  "solver_residual", "sensor_displacement", "spindle_windup"])
        self._get_curve = instance.real_getter([curve_variable("torque", curve_points)])
        self._n_balls = n_balls
        self._get_balls = instance.real_getter(ball_variables(n_balls))

    def set_inputs(self, temperatures: dict[str, np.ndarray], axial_load_N: float,
                   spindle_speed_rad_s: float, nut_position_m: float, sensor_holder_temperature_K: float) -> None:
        operating = [axial_load_N, spindle_speed_rad_s, nut_position_m, sensor_holder_temperature_K]
        values = np.concatenate([np.asarray(temperatures[c], dtype=float) for c in COUPLING_COMPONENTS]
                                + [np.array(operating, dtype=float)])
        self._set(values)

    def solve(self, balls: bool = True) -> MechanicalResult:
        disp, preload, torque, residual, sensor, windup = self._get_scalars().tolist()
        iterations, status = self.instance.get_integer(["solver_iterations", "solver_status"])
        if status != 0:
            raise SolverFailure(f"mechanical model failed: {self.instance.log.last_error()}")
        per_ball = {}
        if balls:  # 6 x 168 outputs: read only when the master keeps them
            values = self._get_balls().reshape(len(BALL_QUANTITIES), self._n_balls)
            per_ball = {q: values[i].copy() for i, q in enumerate(BALL_QUANTITIES)}
        return MechanicalResult(displacement_m=disp, preload_force_N=preload, nut_friction_torque_Nm=torque,
                                iterations=int(iterations), residual_N=residual,
                                nut_friction_curve_Nm=self._get_curve(), sensor_displacement_m=sensor,
                                spindle_windup_m=windup,
                                balls=per_ball)


def default_fmu_dir() -> Path:
    """Where ``ballscrew run`` builds and keeps the FMUs: ``<user cache>/fmus`` (see
    :func:`ballscrew_rig.paths.user_cache_dir`); a wheel install has no checkout to write into."""
    from ballscrew_rig.paths import user_cache_dir

    return user_cache_dir() / "fmus"


def thermal_parameters_fmi(scenario: Any) -> dict[str, Any]:
    """FMI parameter values of the thermal FMU for a scenario."""
    params = scenario.thermal_parameters()
    values: dict[str, Any] = {fmi: float(getattr(params, field)) for field, fmi in THERMAL_PARAMETERS.items()}
    values["time_increment"] = scenario.thermal.time_increment_s
    values["initial_temperature"] = scenario.initial_temperature_K
    values.update(thermal_cycle_parameters(scenario))
    return values


def thermal_cycle_parameters(scenario: Any) -> dict[str, Any]:
    """The thermal FMU's internal-cycle mode with the scenario's operating cycle (the one
    discretisation of every path, issue 11) and its ambient as the input's start value."""
    cycle = scenario.cycle()
    return {"internal_cycle": True, "cycle_travel_length": cycle.travel_length_m,
            "cycle_max_speed": cycle.max_speed_rad_s, "cycle_acceleration": cycle.acceleration_rad_s2,
            "cycle_dwell": cycle.dwell_s, "cycle_start_position": cycle.start_position_m,
            "ambient_temperature": scenario.ambient_K}


def mechanical_parameters_fmi(scenario: Any) -> dict[str, Any]:
    """FMI parameter values of the mechanical FMU for a scenario."""
    from ..coupling.sides import mechanical_options, mechanical_rig

    opts = mechanical_options(scenario)
    return {"mapping": opts["mapping"], "minimum_nodes": opts["minimum_nodes"],
            "friction_model": opts["friction_model"], "friction_parameters": opts["friction_parameters"],
            "friction_scaling": opts["friction_scaling"],
            "radial_thermal_expansion": opts["radial_thermal_expansion"], "ring_compliance": opts["ring_compliance"],
            "load_job": opts["load_job"], "load_steps": opts["load_steps"],
            "preload": mechanical_rig(scenario).preload.force_N,
            "initial_temperature": scenario.initial_temperature_K}


def scenario_rig_file(scenario: Any) -> Path:
    """The rig file the scenario's FMUs embed: its rig, or (with ``rig_overlay``) the rig with the
    overlay applied, written once per content into ``<user cache>/rigs/``."""
    import hashlib

    from ballscrew_rig.overlay import write_rig_with_overlay
    from ballscrew_rig.paths import user_cache_dir

    overlay = scenario.rig_overlay_path
    if overlay is None:
        return scenario.rig_path
    digest = hashlib.sha256(scenario.rig_path.read_bytes() + b"\0" + overlay.read_bytes()).hexdigest()[:16]
    target = user_cache_dir() / "rigs" / f"{scenario.rig_path.stem}+{overlay.stem}-{digest}.yaml"
    if not target.is_file():
        target.parent.mkdir(parents=True, exist_ok=True)
        part = target.with_suffix(f".{os.getpid()}.part")
        write_rig_with_overlay(scenario.rig_path, overlay, part)
        os.replace(part, target)
    return target


def fmu_dir_for(rig_file: Path) -> Path:
    """FMUs of the shipped rig in ``<user cache>/fmus``, of any other rig in ``<user cache>/fmus/rig-<sha12>``."""
    import hashlib

    from ballscrew_rig import default_rig_path

    if rig_file.read_bytes() == default_rig_path().read_bytes():
        return default_fmu_dir()
    return default_fmu_dir() / f"rig-{hashlib.sha256(rig_file.read_bytes()).hexdigest()[:12]}"


def check_embedded_rig(scenario: Any, fmu_path: Path, rig_file: Path) -> None:
    """The FMUs must embed the scenario's rig (a folder of FMUs given by hand may not)."""
    import hashlib

    from ballscrew_rig import UserInputError

    table = read_coupling_table(fmu_path)
    if table.get("rig_sha256") != hashlib.sha256(rig_file.read_bytes()).hexdigest():
        raise UserInputError(
            f"scenario '{scenario.name}': key 'rig' is '{scenario.rig}', which differs from the rig embedded in "
            f"{fmu_path}; allowed: FMUs built for this rig (ballscrew build-fmus --rig), or the default FMU folder")


def make_fmu_sides(scenario: Any, fmu_dir: Path | None = None) -> tuple[Any, Any, dict[str, Any]]:
    """Both sides of a scenario on the FMUs of its FMI version (``fmu.fmi_version``: FMI 3 builds in
    ``<fmu dir>/fmi3/``), built for the scenario's rig first if missing or stale."""
    from .build import build_fmus, fmu_version_info
    from ..coupling.inprocess import ConstantTemperatureThermal
    from ..coupling.sides import constant_temperatures_K

    rig_file = scenario_rig_file(scenario)
    fmu_dir = Path(fmu_dir) if fmu_dir else fmu_dir_for(rig_file)
    paths = build_fmus(fmu_dir, rig_path=rig_file, fmi_version=scenario.fmu.fmi_version)
    check_embedded_rig(scenario, paths["BallScrewMechanical"], rig_file)
    table = read_coupling_table(paths["BallScrewMechanical"])
    counts = {c: len(table[c]) for c in COUPLING_COMPONENTS}
    nodes = {c: np.asarray(table[c], dtype=float).reshape(-1, 2) for c in COUPLING_COMPONENTS}
    curve_points = len(friction_curve_speeds_rad_s(scenario.rig_data))
    const = constant_temperatures_K(scenario)
    if const is not None:
        thermal: Any = ConstantTemperatureThermal(counts, const, scenario.initial_temperature_K)
    else:
        inst = FmuInstance(paths["BallScrewThermal"], "thermal", unpacked_dir(paths["BallScrewThermal"]))
        inst.set_parameters(thermal_parameters_fmi(scenario))
        inst.initialize(0.0, scenario.duration_s)
        thermal = FmuThermal(inst, counts, curve_points)
    mech = FmuInstance(paths["BallScrewMechanical"], "mechanical", unpacked_dir(paths["BallScrewMechanical"]))
    mech.set_parameters(mechanical_parameters_fmi(scenario))
    mech.initialize(0.0, scenario.duration_s)
    mechanical = FmuMechanical(mech, counts, int(table.get("balls", scenario.rig_data.balls_total)), curve_points)
    return thermal, mechanical, {"coupling_nodes": nodes,
                                 "versions": fmu_version_info(fmu_dir, scenario.fmu.fmi_version)}


def unpacked_dir(fmu_path: Path) -> Path:
    """The FMU extracted once per content into ``<fmu dir>/.unpacked/<name>-<sha12>/``.

    Reusing one folder lets the thermal model's compiled (numba, ``cache=True``) kernels be cached
    next to the embedded sources, so a new process does not compile them again.
    """
    import hashlib
    import os

    fmu_path = Path(fmu_path)
    digest = hashlib.sha256(fmu_path.read_bytes()).hexdigest()[:12]
    target = fmu_path.parent / ".unpacked" / f"{fmu_path.stem}-{digest}"
    if (target / ".complete").is_file():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.parent / f".{fmu_path.stem}-{os.getpid()}-{os.urandom(4).hex()}"
    tmp.mkdir()  # mode from the umask (mkdtemp made 0700: another user's run could not load the FMU)
    try:
        with zipfile.ZipFile(fmu_path) as zf:
            zf.extractall(tmp)
        (tmp / ".complete").write_text(digest)
    except BaseException:  # a full disk: no half-unpacked copy left in the cache
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    try:
        os.replace(tmp, target)
    except OSError:  # another process was faster: use its folder
        shutil.rmtree(tmp, ignore_errors=True)
    return target
