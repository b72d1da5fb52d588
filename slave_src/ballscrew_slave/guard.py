"""The FMI front end of both FMUs, one definition for FMI 2.0 (pythonfmu 0.7) and FMI 3.0 (pythonfmu3 0.3).

``class BallScrewThermal(guarded_slave(2)): ADAPTER = ThermalAdapter`` is a whole co-simulation slave:
its value references are ``fmi_call_refused`` (0), in FMI 3 the independent variable ``time`` (1),
then every :class:`~ballscrew_slave.spec.VariableSpec` of the adapter in order: in FMI 2 an array
spec as one scalar per element (``spindle.T[1]`` ...), in FMI 3 as one Float64 with a fixed
dimension. The call rules are :class:`ballscrew_slave.rules.FrontEndRules`.
"""
from __future__ import annotations

import functools
import importlib
from typing import ClassVar, get_args

from ballscrew_rig.vocabulary import FMI_VERSIONS, FmiVersion

from .rules import (
    REFUSAL_VALUE_REFERENCE,
    REFUSAL_VARIABLE,
    REFUSED_VALUE,
    Entry,
    FrontEndRules,
)
from .spec import FMI_TYPE_NAMES, Kind, VariableSpec

__all__ = ["REFUSAL_VALUE_REFERENCE", "TIME_VALUE_REFERENCE", "guarded_slave"]

LIBRARY = {2: "pythonfmu", 3: "pythonfmu3"}
"""FMI version -> the Python library of its slaves."""
TIME_VARIABLE = "time"
TIME_VALUE_REFERENCE = 1
"""FMI 3 only: the independent variable (FMI 3.0 requires one)."""


class GuardedFrontEnd(FrontEndRules):
    """What both versions' slave classes share; :func:`guarded_slave` mixes it into the library's
    slave class (``ELEMENTS``: register an array spec element by element, as FMI 2 must)."""

    LIBRARY_MODULE: ClassVar[object]
    ELEMENTS: ClassVar[bool]
    VARIABLE_CLASSES: ClassVar[dict[str, type]]

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.adapter = self._make_adapter(self.resources)
        self._started = False
        entries = [Entry(self._refusal_spec())]
        if not self.ELEMENTS:
            entries.append(Entry(VariableSpec(TIME_VARIABLE, "Real", "independent", "continuous",
                                              "simulation time", getter=lambda: self._fmu_time_s, unit="s")))
        for spec in self.adapter.variables():
            if self.ELEMENTS and spec.size is not None:
                entries.extend(Entry(spec, i) for i in range(spec.size))
            else:
                entries.append(Entry(spec))
        for vr, entry in enumerate(entries):
            self._add_entry(vr, entry)
        assert entries[REFUSAL_VALUE_REFERENCE].name == REFUSAL_VARIABLE
        assert self.ELEMENTS or entries[TIME_VALUE_REFERENCE].name == TIME_VARIABLE
        self._start_rules()

    def library_variables(self) -> dict:
        """The library's variable objects (``self.vars``, value reference -> ScalarVariable / Float64 ...),
        made on first use: only the modelDescription needs them (``to_xml``, when the FMU is built).
        At run time every get/set goes through the front end's own table (``_entries``), and the
        library's C++ wrapper calls only the slave's methods; the FMI 2.0 FMU's 3,000 scalar
        variables with their accessors were 40-60 ms of every instantiation and the garbage
        collections their objects set off."""
        if not self.vars:
            for vr in range(len(self._entries)):
                self._register(vr)
        return self.vars

    def to_xml(self, *args, **kwargs):
        self.library_variables()
        return super().to_xml(*args, **kwargs)

    def _enum(self, name: str):
        """The library's enum ``Fmi<version><name>`` (Causality, Variability, Initial, Status)."""
        return getattr(self.LIBRARY_MODULE.enums, f"{self.FUNCTION_PREFIX.capitalize()}{name}")

    def _register(self, vr: int) -> None:
        """The library's variable object of value reference ``vr`` (registered in order: pythonfmu
        numbers them by registration)."""
        entry = self._entries[vr]
        spec, kind = entry.spec, entry.spec.kind
        assert len(self.vars) == vr
        whole_array = entry.element is None and spec.size is not None
        options = {"initial": self._enum("Initial")[spec.fmi_initial]} if spec.fmi_initial else {}
        if not self.ELEMENTS:
            options.update(self._fmi3_options(spec))
        if whole_array:
            getter = lambda vr=vr: self._read([vr], kind)
        else:
            getter = lambda vr=vr: self._read([vr], kind)[0]
        setter = None
        if spec.settable:
            setter = lambda value, vr=vr: self._write([vr], list(value) if whole_array else [value], kind)
        self.register_variable(self.VARIABLE_CLASSES[kind](
            entry.name, causality=self._enum("Causality")[spec.causality],
            variability=self._enum("Variability")[spec.variability], description=entry.description,
            getter=getter, setter=setter, **options), nested=False)

    def _fmi3_options(self, spec: VariableSpec) -> dict:
        """The unit of a Float64 and the fixed dimension of an array (pythonfmu3's keywords)."""
        options = {"unit": spec.unit} if spec.kind == "Real" else {}
        if spec.size is not None:
            options["dimensions"] = [self.LIBRARY_MODULE.Dimension(start=str(spec.size))]
        return options

    def _log_message(self, message: str, is_error: bool) -> None:
        status = self._enum("Status")
        self.log(message, status.error if is_error else status.ok)

    def setup_experiment(self, start_time, *args):
        self._rules_setup_experiment(start_time)


class Fmi3Quirks:
    """What pythonfmu3 0.3.4 does differently from FMI 3.0, and what the front end does about it.

    - fmi3EnterInitializationMode does not pass ``startTime`` to the slave: the first fmi3DoStep's
      ``currentCommunicationPoint`` is taken as the start time (the native loader checks it against
      startTime); every later step must start where the last one ended (as in FMI 2).
    - There are no Int64/UInt64 variables here; their get/set calls are refused (pythonfmu3 would raise).
    """

    def exit_initialization_mode(self):
        self._started = False
        super().exit_initialization_mode()

    def do_step(self, current_time, step_size, *args):
        if self._initialized and not self._started and isinstance(current_time, float):
            self._fmu_time_s = current_time
        ok = super().do_step(current_time, step_size)
        self._started = self._started or ok
        return ok

    def _no_such_type(self, function: str, vrs) -> None:
        self.refuse(f"{function}: this FMU has no variables of that type (value references {list(vrs)}); "
                    "allowed: Float64, Int32, Boolean, String")

    def get_int64(self, vrs):
        self._no_such_type("fmi3GetInt64", vrs)
        return [REFUSED_VALUE["Integer"]] * len(vrs)

    def get_uint64(self, vrs):
        self._no_such_type("fmi3GetUInt64", vrs)
        return [REFUSED_VALUE["Integer"]] * len(vrs)

    def set_int64(self, vrs, values):
        self._no_such_type("fmi3SetInt64", vrs)

    def set_uint64(self, vrs, values):
        self._no_such_type("fmi3SetUInt64", vrs)


def _float64_array(library):
    """pythonfmu3's Float64 without its 1000-character limit on start values (it writes only the first
    character of a longer one: ``start="2"`` for 576 temperatures of 293.15 K)."""

    class Float64Array(library.Float64):
        def get_start_str(self, value, formatter):
            if len(self.dimensions) > 0:
                return " ".join(formatter(float(v)) for v in value)
            return formatter(value)

    return Float64Array


def _typed_accessors(type_names: dict[Kind, str]) -> dict:
    """``get_real`` / ``set_real`` ... (FMI 3: ``get_float64`` ...): the library's typed get/set methods."""
    methods = {}
    for kind in get_args(Kind):
        suffix = type_names[kind].lower()
        methods[f"get_{suffix}"] = lambda self, vrs, kind=kind: self._guarded_get(vrs, kind)
        methods[f"set_{suffix}"] = lambda self, vrs, values, kind=kind: self._guarded_set(vrs, values, kind)
    return methods


@functools.cache
def guarded_slave(fmi_version: FmiVersion) -> type:
    """The slave base class of ``fmi_version`` (one of ``FMI_VERSIONS``) for a model adapter.

    The library is imported here, not at module level: an FMI 2 FMU embeds pythonfmu only, an FMI 3
    FMU pythonfmu3 only."""
    if fmi_version not in FMI_VERSIONS:
        raise ValueError(f"fmi_version = {fmi_version!r}; allowed: {', '.join(map(str, FMI_VERSIONS))}")
    library = importlib.import_module(LIBRARY[fmi_version])
    importlib.import_module(f"{library.__name__}.enums")
    type_names = FMI_TYPE_NAMES[fmi_version]
    classes = {kind: getattr(library, name) for kind, name in type_names.items()}
    if fmi_version == 3:
        classes["Real"] = _float64_array(library)
    namespace = {"LIBRARY_MODULE": library, "ELEMENTS": fmi_version == 2, "FUNCTION_PREFIX": f"fmi{fmi_version}",
                 "TYPE_NAME": type_names, "VARIABLE_CLASSES": classes, **_typed_accessors(type_names)}
    quirks = (Fmi3Quirks,) if fmi_version == 3 else ()
    slave = getattr(library, f"Fmi{fmi_version}Slave")
    return type(f"GuardedSlave{fmi_version}", (*quirks, GuardedFrontEnd, slave), namespace)
