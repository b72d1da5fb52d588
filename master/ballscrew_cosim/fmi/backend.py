"""FMU-backed implementation of the master protocol, through FMPy.

Low overhead: value references are resolved once, the ctypes arrays for the values that change
every step are allocated once, and the hot calls (``fmi2SetReal``, ``fmi2DoStep``,
``fmi2GetReal``) go straight to the FMU's C functions with their status checked here.
"""
from __future__ import annotations

import ctypes
import json
import os
import shutil
import zipfile
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ballscrew_rig.fmi_variables import BALL_OUTPUTS, THERMAL_SCALAR_OUTPUTS
from ballscrew_rig.friction_curve import FRICTION_CURVE_VARIABLE, FrictionCurve, friction_curve_speeds_rad_s
from ballscrew_rig.fmi_variables import THERMAL_PARAMETERS as THERMAL_PARAMETER_TABLE
from ballscrew_rig.vocabulary import SENSOR_NAMES

from ..coupling.protocol import BALL_QUANTITIES, COUPLING_COMPONENTS, MechanicalResult, SolverFailure

STATUS = {0: "OK", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}

THERMAL_FMI_OUTPUTS = {name: name for name in SENSOR_NAMES}
THERMAL_FMI_OUTPUTS.update({key: fmi for fmi, key, _, _ in THERMAL_SCALAR_OUTPUTS})
"""Key of ``ThermalModel.outputs()`` -> FMI variable of the thermal FMU (tables: ballscrew_rig.fmi_variables)."""

THERMAL_PARAMETERS = {field: fmi for fmi, field, _, _ in THERMAL_PARAMETER_TABLE}
"""ThermalParameterSet field -> FMI parameter of the thermal FMU."""

BALL_FMI = {key: fmi for fmi, key, _, _ in BALL_OUTPUTS}
"""Per-ball result field -> the ``ball[j].<name>`` of the mechanical FMU."""


FmuCallError = SolverFailure
"""An FMI call returned discard, error or fatal (the CLI maps SolverFailure to exit code 1)."""


class LogCollector:
    """FMI logger callback that keeps the messages (and can echo them)."""

    def __init__(self) -> None:
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE

        self.messages: list[tuple[int, str]] = []

        def logger(env, instance, status, category, message):  # noqa: ANN001
            text = message.decode("utf-8", "replace") if message else ""
            self.messages.append((int(status), text))
            del self.messages[:-200]

        self.callback = fmi2CallbackLoggerTYPE(logger)

    def last_error(self) -> str:
        for status, text in reversed(self.messages):
            if status >= 2:
                return text
        return self.messages[-1][1] if self.messages else ""


class FmuInstance:
    """One FMI 2.0 co-simulation instance loaded with FMPy (value references resolved once).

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
        from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions
        from fmpy.fmi2 import defaultCallbacks

        self.path = Path(fmu_path)
        self.md = read_model_description(str(self.path))
        self._own_dir = unzip_dir is None
        self.unzip_dir = Path(extract(str(self.path))) if unzip_dir is None else Path(unzip_dir)
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.vr = {name: v.valueReference for name, v in self.variables.items()}
        self.log = LogCollector()
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = self.log.callback
        callbacks.allocateMemory = defaultCallbacks.allocateMemory
        callbacks.freeMemory = defaultCallbacks.freeMemory
        self._callbacks = callbacks
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=str(self.unzip_dir),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=instance_name)
        self.fmu.instantiate(callbacks=callbacks, loggingOn=True)
        self._fn = self.fmu._functions
        self._raw_do_step = self._fn["fmi2DoStep"]
        self.time_s = 0.0
        self.failure = ""
        """Set by the first fmi2Error / fmi2Fatal: the message; every later call is refused (FMI 2.0
        allows only fmi2FreeInstance after fmi2Error, and no call at all after fmi2Fatal)."""
        self._fatal = False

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
            vr = [var.valueReference]
            try:
                if var.type == "Real":
                    self.fmu.setReal(vr, [float(value)])
                elif var.type == "Integer":
                    self.fmu.setInteger(vr, [int(value)])
                elif var.type == "Boolean":
                    self.fmu.setBoolean(vr, [bool(value)])
                else:
                    self.fmu.setString(vr, [str(value)])
            except Exception as exc:  # FMICallException
                self._fail(getattr(exc, "status", 3), f"setting {name} = {value!r} failed: {exc}; "
                                                      f"{self.log.last_error()}")

    def initialize(self, start_time_s: float = 0.0, stop_time_s: float | None = None) -> None:
        self.usable("initialisation")
        try:
            self.fmu.setupExperiment(startTime=start_time_s, stopTime=stop_time_s)
            self.fmu.enterInitializationMode()
            self.fmu.exitInitializationMode()
        except Exception as exc:  # noqa: BLE001
            self._fail(getattr(exc, "status", 3), f"initialisation failed: {exc}; {self.log.last_error()}")
        errors = [text for status, text in self.log.messages if status >= 3]
        if errors:
            self._fail(3, errors[-1])
        self.time_s = start_time_s

    def real_setter(self, names: list[str]) -> Callable[[Any], None]:
        """A fast setter of these real variables: ``setter(values)``."""
        n = len(names)
        vr = (ctypes.c_uint * n)(*[self.vr[name] for name in names])
        buf = (ctypes.c_double * n)()
        fn = self._fn["fmi2SetReal"]
        component = self.fmu.component

        def setter(values: Any) -> None:
            self.usable("fmi2SetReal")
            buf[:] = values
            self.check(fn(component, vr, n, buf), "fmi2SetReal")

        return setter

    def real_getter(self, names: list[str]) -> Callable[[], np.ndarray]:
        """A fast getter of these real variables: ``getter() -> ndarray``."""
        n = len(names)
        vr = (ctypes.c_uint * n)(*[self.vr[name] for name in names])
        buf = (ctypes.c_double * n)()
        fn = self._fn["fmi2GetReal"]
        component = self.fmu.component

        def getter() -> np.ndarray:
            self.usable("fmi2GetReal")
            self.check(fn(component, vr, n, buf), "fmi2GetReal")
            return np.frombuffer(buf, dtype=np.float64, count=n).copy()

        return getter

    def get_integer(self, names: list[str]) -> list[int]:
        self.usable("fmi2GetInteger")
        try:
            return self.fmu.getInteger([self.vr[n] for n in names])
        except Exception as exc:  # noqa: BLE001 - FMICallException
            self._fail(getattr(exc, "status", 3), f"fmi2GetInteger failed: {exc}; {self.log.last_error()}")

    def do_step(self, time_s: float, step_s: float) -> None:
        self.usable("fmi2DoStep")
        self.check(self._raw_do_step(self.fmu.component, time_s, step_s, 1), f"fmi2DoStep(t = {time_s:g}, h = {step_s:g})")
        self.time_s = time_s + step_s

    def get_state(self) -> Any:
        """``fmi2GetFMUstate``: the FMU's whole state (free it with :meth:`free_state`)."""
        self.usable("fmi2GetFMUstate")
        try:
            return self.fmu.getFMUstate()
        except Exception as exc:  # noqa: BLE001 - FMICallException
            self._fail(getattr(exc, "status", 3), f"fmi2GetFMUstate failed: {exc}; {self.log.last_error()}")

    def set_state(self, state: Any) -> None:
        """``fmi2SetFMUstate``."""
        self.usable("fmi2SetFMUstate")
        try:
            self.fmu.setFMUstate(state)
        except Exception as exc:  # noqa: BLE001
            self._fail(getattr(exc, "status", 3), f"fmi2SetFMUstate failed: {exc}; {self.log.last_error()}")

    def free_state(self, state: Any) -> None:
        """``fmi2FreeFMUstate``; nothing on a freed or failed instance (its states went with it)."""
        if self.fmu is not None and not self.failure and state is not None:
            self.fmu.freeFMUstate(state)

    def serialize_state(self, state: Any) -> bytes:
        """``fmi2SerializedFMUstateSize`` + ``fmi2SerializeFMUstate``."""
        self.usable("fmi2SerializeFMUstate")
        return bytes(self.fmu.serializeFMUstate(state))

    def deserialize_state(self, data: bytes) -> Any:
        """``fmi2DeSerializeFMUstate``: a state to pass to :meth:`set_state` (free it with :meth:`free_state`)."""
        self.usable("fmi2DeSerializeFMUstate")
        return self.fmu.deSerializeFMUstate(bytes(data))

    def close(self) -> None:
        """fmi2Terminate and fmi2FreeInstance; after fmi2Error only the free, after fmi2Fatal neither
        (the instance is leaked: FMI 2.0 allows no call on it)."""
        if self.fmu is None:
            return
        if not self.failure:
            try:
                self.fmu.terminate()
            except Exception:  # noqa: BLE001 - a failed instance may refuse; free it anyway
                pass
        if not self._fatal:
            self.fmu.freeInstance()
        self.fmu = None
        if self._own_dir:
            shutil.rmtree(self.unzip_dir, ignore_errors=True)


def coupling_names(prefix_counts: dict[str, int]) -> list[str]:
    return [f"{comp}.T[{i + 1}]" for comp in COUPLING_COMPONENTS for i in range(prefix_counts[comp])]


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


def curve_names(kind: str, n: int) -> list[str]:
    """``nut_friction_curve.<kind>[k]``, k = 1..n (kind ``torque`` or ``speed``)."""
    return [f"{FRICTION_CURVE_VARIABLE}.{kind}[{k + 1}]" for k in range(n)]


class FmuThermal(FmuSide):
    """:class:`~ballscrew_cosim.coupling.protocol.ThermalSide` over the BallScrewThermal FMU in its
    internal-cycle mode (it follows the scenario's cycle itself: :func:`thermal_cycle_parameters`)."""

    def __init__(self, instance: FmuInstance, node_counts: dict[str, int], curve_points: int) -> None:
        super().__init__(instance)
        self._counts = node_counts
        self._set = instance.real_setter(curve_names("torque", curve_points) + ["ambient_temperature"])
        self._keys = list(THERMAL_FMI_OUTPUTS)
        self._get_outputs = instance.real_getter([THERMAL_FMI_OUTPUTS[k] for k in self._keys])
        self._get_coupling = instance.real_getter(coupling_names(node_counts))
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
        self._set = instance.real_setter(coupling_names(node_counts) + ["axial_load", "spindle_speed", "nut_position",
                                                                        "sensor_holder_temperature"])
        self._get_scalars = instance.real_getter(["displacement", "preload_force", "nut_friction_torque",
                                                  "solver_residual", "sensor_displacement"])
        self._get_curve = instance.real_getter(curve_names("torque", curve_points))
        self._n_balls = n_balls
        names = [f"ball[{j + 1}].{BALL_FMI[q]}" for q in BALL_QUANTITIES for j in range(n_balls)]
        self._get_balls = instance.real_getter(names)
        self._time = 0.0

    def set_inputs(self, temperatures: dict[str, np.ndarray], axial_load_N: float,
                   spindle_speed_rad_s: float, nut_position_m: float, sensor_holder_temperature_K: float) -> None:
        operating = [axial_load_N, spindle_speed_rad_s, nut_position_m, sensor_holder_temperature_K]
        values = np.concatenate([np.asarray(temperatures[c], dtype=float) for c in COUPLING_COMPONENTS]
                                + [np.array(operating, dtype=float)])
        self._set(values)

    def solve(self, balls: bool = True) -> MechanicalResult:
        disp, preload, torque, residual, sensor = self._get_scalars().tolist()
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
    """Both sides of a scenario on the FMUs, built for the scenario's rig first if missing or stale."""
    from .build import build_fmus, fmu_version_info
    from ..coupling.inprocess import ConstantTemperatureThermal
    from ..coupling.sides import constant_temperatures_K

    rig_file = scenario_rig_file(scenario)
    fmu_dir = Path(fmu_dir) if fmu_dir else fmu_dir_for(rig_file)
    paths = build_fmus(fmu_dir, rig_path=rig_file)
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
    return thermal, mechanical, {"coupling_nodes": nodes, "versions": fmu_version_info(fmu_dir)}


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
    with zipfile.ZipFile(fmu_path) as zf:
        zf.extractall(tmp)
    (tmp / ".complete").write_text(digest)
    try:
        os.replace(tmp, target)
    except OSError:  # another process was faster: use its folder
        shutil.rmtree(tmp, ignore_errors=True)
    return target
