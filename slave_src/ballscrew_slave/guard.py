"""The FMI 2.0 front end of both FMUs (pythonfmu 0.7): a model adapter's variables as FMI 2 scalars.

``class BallScrewThermal(GuardedSlave): ADAPTER = ThermalAdapter`` is a whole FMI 2.0 co-simulation
slave: :class:`GuardedSlave` registers ``fmi_call_refused`` (value reference 0), then every
:class:`~ballscrew_slave.spec.VariableSpec` of the adapter in order, an array spec as one scalar
per element (``spindle.T[1]`` ...). The call rules (refused calls with fmi2Error, Discard for steps
that cannot run, the FMU state) are :class:`ballscrew_slave.rules.FrontEndRules`, shared with the
FMI 3.0 front end (:mod:`ballscrew_slave.guard_fmi3`).
"""
from __future__ import annotations

from typing import ClassVar

from pythonfmu import (
    Boolean,
    Fmi2Causality,
    Fmi2Slave,
    Fmi2Variability,
    Integer,
    Real,
    String,
)
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from .rules import (
    REFUSAL_VALUE_REFERENCE,
    REFUSAL_VARIABLE,
    TIME_RELATIVE_TOLERANCE,
    Entry,
    FrontEndRules,
)

__all__ = ["REFUSAL_VALUE_REFERENCE", "REFUSAL_VARIABLE", "TIME_RELATIVE_TOLERANCE", "GuardedSlave"]

VARIABLE_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}
"""Kind -> pythonfmu variable class."""


class GuardedSlave(FrontEndRules, Fmi2Slave):
    """Fmi2Slave of a model adapter (class attribute ``ADAPTER``); see the module docstring."""

    FUNCTION_PREFIX = "fmi2"
    TYPE_NAME: ClassVar[dict[str, str]] = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "String": "String"}

    def __init__(self, **kwargs):
        Fmi2Slave.__init__(self, **kwargs)
        self.adapter = self._make_adapter(self.resources)
        self._register(Entry(self._refusal_spec()), REFUSAL_VARIABLE, self._refusal_spec().description)
        assert self.vars[REFUSAL_VALUE_REFERENCE].name == REFUSAL_VARIABLE
        for spec in self.adapter.variables():
            if spec.size is None:
                self._register(Entry(spec), spec.name, spec.description)
            else:
                for i, name in enumerate(spec.fmi2_names()):
                    self._register(Entry(spec, i), name, spec.fmi2_description(i))
        self._start_rules()

    def _register(self, entry: Entry, name: str, description: str) -> None:
        spec = entry.spec
        vr = len(self.vars)
        extra = {"initial": Fmi2Initial[spec.fmi_initial]} if spec.fmi_initial else {}
        setter = (lambda value, vr=vr: self._write([vr], [value], spec.kind)) if spec.settable else None
        self.register_variable(VARIABLE_TYPES[spec.kind](
            name, causality=Fmi2Causality[spec.causality], variability=Fmi2Variability[spec.variability],
            description=description, getter=lambda vr=vr: self._read([vr], spec.kind)[0], setter=setter, **extra),
            nested=False)
        self._add_entry(vr, entry)

    def _log_message(self, message: str, is_error: bool) -> None:
        self.log(message, Fmi2Status.error if is_error else Fmi2Status.ok)

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._rules_setup_experiment(start_time)

    def get_real(self, vrs):
        return self._guarded_get(vrs, "Real")

    def get_integer(self, vrs):
        return self._guarded_get(vrs, "Integer")

    def get_boolean(self, vrs):
        return self._guarded_get(vrs, "Boolean")

    def get_string(self, vrs):
        return self._guarded_get(vrs, "String")

    def set_real(self, vrs, values):
        self._guarded_set(vrs, values, "Real")

    def set_integer(self, vrs, values):
        self._guarded_set(vrs, values, "Integer")

    def set_boolean(self, vrs, values):
        self._guarded_set(vrs, values, "Boolean")

    def set_string(self, vrs, values):
        self._guarded_set(vrs, values, "String")
