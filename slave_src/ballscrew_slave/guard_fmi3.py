"""The FMI 3.0 front end of both FMUs (pythonfmu3 0.3): a model adapter's variables, arrays as arrays.

``class BallScrewThermal(GuardedSlave3): ADAPTER = ThermalAdapter`` is a whole FMI 3.0 co-simulation
slave: :class:`GuardedSlave3` registers ``fmi_call_refused`` (Int32, value reference 0), the
independent variable ``time`` (value reference 1), then every
:class:`~ballscrew_slave.spec.VariableSpec` of the adapter in order, an array spec as ONE Float64
with a fixed dimension (``<Dimension start="576"/>``): a host reads all coupling temperatures of a
component with one fmi3GetFloat64 of one value reference. The call rules are
:class:`ballscrew_slave.rules.FrontEndRules`, shared with the FMI 2.0 front end
(:mod:`ballscrew_slave.guard`).

What pythonfmu3 0.3.4 does differently from FMI 3.0, and what this front end does about it:

- fmi3EnterInitializationMode does not pass ``startTime`` to the slave, so the FMU's time before
  the first step is unknown: the first fmi3DoStep's ``currentCommunicationPoint`` is taken as the
  start time; every later step must start where the last one ended (as in FMI 2).
- A start value longer than 1000 characters is written as its first *character* (``start="2"`` for
  576 temperatures of 293.15 K): :class:`Float64Array` writes the whole list.
- There are no Int64/UInt64 variables here; their get/set calls are refused (pythonfmu3 would raise).
"""
from __future__ import annotations

from pythonfmu3 import (
    Boolean,
    Dimension,
    Float64,
    Fmi3Causality,
    Fmi3Slave,
    Fmi3Status,
    Fmi3Variability,
    Int32,
    String,
)
from pythonfmu3.enums import Fmi3Initial

from .rules import (
    REFUSAL_VALUE_REFERENCE,
    REFUSAL_VARIABLE,
    REFUSED_VALUE,
    Entry,
    FrontEndRules,
)
from .spec import FMI3_TYPE_NAMES, VariableSpec

__all__ = ["REFUSAL_VALUE_REFERENCE", "TIME_VALUE_REFERENCE", "GuardedSlave3"]

TIME_VARIABLE = "time"
TIME_VALUE_REFERENCE = 1
"""The independent variable (FMI 3.0 requires one)."""


class Float64Array(Float64):
    """pythonfmu3's Float64 without its 1000-character limit on start values (it writes only the first
    character of a longer one)."""

    def get_start_str(self, value, formatter):
        if len(self.dimensions) > 0:
            return " ".join(formatter(float(v)) for v in value)
        return formatter(value)


VARIABLE_TYPES = {"Real": Float64Array, "Integer": Int32, "Boolean": Boolean, "String": String}
"""Kind -> pythonfmu3 variable class."""


class GuardedSlave3(FrontEndRules, Fmi3Slave):
    """Fmi3Slave of a model adapter (class attribute ``ADAPTER``); see the module docstring."""

    FUNCTION_PREFIX = "fmi3"
    TYPE_NAME = FMI3_TYPE_NAMES

    def __init__(self, **kwargs):
        Fmi3Slave.__init__(self, **kwargs)
        self.adapter = self._make_adapter(self.resources)
        self._started = False
        self._register(Entry(self._refusal_spec()))
        self._register(Entry(VariableSpec(TIME_VARIABLE, "Real", "independent", "continuous",
                                          "simulation time", getter=lambda: self._fmu_time_s, unit="s")))
        assert self.vars[REFUSAL_VALUE_REFERENCE].name == REFUSAL_VARIABLE
        assert self.vars[TIME_VALUE_REFERENCE].name == TIME_VARIABLE
        for spec in self.adapter.variables():
            self._register(Entry(spec))
        self._start_rules()

    def _register(self, entry: Entry) -> None:
        spec = entry.spec
        vr = len(self.vars)
        extra = {"initial": Fmi3Initial[spec.fmi_initial]} if spec.fmi_initial else {}
        if spec.kind == "Real":
            extra["unit"] = spec.unit
        if spec.size is not None:
            extra["dimensions"] = [Dimension(start=str(spec.size))]
        if spec.size is not None:
            getter = lambda vr=vr: self._read([vr], "Real")
        else:
            getter = lambda vr=vr: self._read([vr], spec.kind)[0]
        setter = (lambda value, vr=vr: self._write([vr], list(value) if spec.size else [value], spec.kind)) \
            if spec.settable else None
        self.register_variable(VARIABLE_TYPES[spec.kind](
            spec.name, causality=Fmi3Causality[spec.causality], variability=Fmi3Variability[spec.variability],
            description=spec.description, getter=getter, setter=setter, **extra), nested=False)
        self._add_entry(vr, entry)

    def _log_message(self, message: str, is_error: bool) -> None:
        self.log(message, Fmi3Status.error if is_error else Fmi3Status.ok)

    def setup_experiment(self, start_time):
        self._rules_setup_experiment(start_time)

    def exit_initialization_mode(self):
        self._started = False
        super().exit_initialization_mode()

    def do_step(self, current_time, step_size, *args):
        if self._initialized and not self._started and isinstance(current_time, float):
            self._fmu_time_s = current_time  # pythonfmu3 does not pass startTime (module docstring)
        ok = super().do_step(current_time, step_size)
        self._started = self._started or ok
        return ok

    def get_float64(self, vrs):
        return self._guarded_get(vrs, "Real")

    def get_int32(self, vrs):
        return self._guarded_get(vrs, "Integer")

    def get_boolean(self, vrs):
        return self._guarded_get(vrs, "Boolean")

    def get_string(self, vrs):
        return self._guarded_get(vrs, "String")

    def set_float64(self, vrs, values):
        self._guarded_set(vrs, values, "Real")

    def set_int32(self, vrs, values):
        self._guarded_set(vrs, values, "Integer")

    def set_boolean(self, vrs, values):
        self._guarded_set(vrs, values, "Boolean")

    def set_string(self, vrs, values):
        self._guarded_set(vrs, values, "String")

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
