"""What both FMU slaves share at the FMI boundary: refused calls with an honest status.

pythonfmu (0.7) cannot report fmi2Error from Python, and an exception in a slave method is worse
than no report: its C++ wrapper releases the slave object on the exception and again in
``fmi2FreeInstance`` (a double ``Py_DECREF``), so any later call on that instance, or freeing it,
works on freed memory and can crash the host. So a slave method never raises. It *refuses* a
call instead: it logs one error message naming the variable, the value and what is allowed, leaves
its state unchanged, and sets the variable ``fmi_call_refused`` (value reference 0, registered
first by :class:`GuardedSlave`). The FMU's native loader (:mod:`ballscrew_cosim.fmi.native`) reads it
after the calls that can be refused and returns fmi2Error from that call.

Refused (fmi2Error, one message):

- ``fmi2ExitInitializationMode`` when the parameters cannot initialise the model (a Real parameter
  that is not finite, or what the slave's :meth:`GuardedSlave.initialise` rejects);
- ``fmi2Get*`` / ``fmi2Set*`` of an unknown value reference, of a variable of another type, and
  ``fmi2Set*`` of a variable that is not an input or a parameter, or of a parameter of fixed
  variability after initialisation (no value of that call is applied; a refused get returns NaN,
  0, false or "");
- ``fmi2DoStep`` whose ``currentCommunicationPoint`` is not the FMU's time (the start time, then
  the end of the last successful step; relative tolerance :data:`TIME_RELATIVE_TOLERANCE`), and a
  step after which an output is not finite (the FMU's time does not advance).

A step that cannot run (before initialisation, a step size that is not finite and > 0, a non-finite
input) returns fmi2Discard with an error message; the instance stays usable.
"""
from __future__ import annotations

import json
import math
import pickle
from pathlib import Path

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from .rig import load_rig_cached

REFUSAL_VARIABLE = "fmi_call_refused"
REFUSAL_VALUE_REFERENCE = 0
"""The native loader reads this Integer after a call that can be refused (1: refused)."""

VARIABLE_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}
"""FMI type name (as in fmi2GetReal ...) -> pythonfmu variable class."""
REFUSED_VALUE = {"Real": math.nan, "Integer": 0, "Boolean": False, "String": ""}
"""What a refused fmi2Get* returns for each value reference of the call."""
SETTABLE = (Fmi2Causality.input, Fmi2Causality.parameter)
TIME_RELATIVE_TOLERANCE = 1e-9
"""``|currentCommunicationPoint - FMU time| <= 1e-9 * max(|FMU time|, step size)`` is accepted: a host
that adds up its steps (t += h) drifts from one that multiplies (t = i * h) by about n * 1.1e-16
relative after n steps, i.e. 1e-10 after 1e6 steps; a real mismatch (a step skipped, repeated or
backwards) is at least one step size."""


class GuardedSlave(Fmi2Slave):
    """Fmi2Slave with the lifecycle both ballscrew FMUs share: the embedded resources, the
    initialisation and fixed-parameter rules, the step-call checks, the state filter.

    Subclasses call ``super().__init__`` before registering their own variables (so
    ``fmi_call_refused`` gets value reference 0) and implement :meth:`initialise` (build the model
    from the parameters; raise an exception whose message names the parameter, its value and what
    is allowed). After ``__init__``: ``self._resources`` (the FMU's resources folder), ``self._rig``
    (its embedded rig) and ``self._coupling_table`` (its coupling-node table).
    """

    STATE_TAG = b"GuardedSlave-state-v1\n"
    """Prefix of a serialised FMU state (a pickle follows); subclasses name their FMU and version."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._resources = Path(self.resources)
        self._rig = load_rig_cached(self._resources / "rig.yaml")
        self._coupling_table = json.loads((self._resources / "coupling_nodes.json").read_text(encoding="utf-8"))
        self._initialized = False
        self._output_names: frozenset[str] | None = None
        self._refused = 0
        self._fmu_time_s = 0.0
        self.register_variable(Integer(
            REFUSAL_VARIABLE, causality=Fmi2Causality.local, variability=Fmi2Variability.discrete,
            initial=Fmi2Initial.calculated, getter=lambda: self._refused,
            description="1 if the last call was refused (the log says why; the native loader reads this after "
                        "every call a slave can refuse and returns fmi2Error for it; reading it resets it), else 0"))
        assert self.vars[REFUSAL_VALUE_REFERENCE].name == REFUSAL_VARIABLE

    def initialise(self) -> None:
        raise NotImplementedError

    def refuse(self, message: str) -> None:
        """Mark the current call as refused, with one error message in the FMI log."""
        self._refused = 1
        self.log(message, Fmi2Status.error)

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._fmu_time_s = float(start_time)

    def exit_initialization_mode(self):
        self._refused = 0
        self._initialized = False
        try:
            for var in self.vars.values():
                if isinstance(var, Real) and var.causality == Fmi2Causality.parameter \
                        and not math.isfinite(var.getter()):
                    raise ValueError(f"parameter {var.name} = {var.getter()!r}; allowed: a finite number")
            self.initialise()
        except Exception as exc:  # noqa: BLE001 - refused, never raised (see the module docstring)
            self.refuse(f"initialisation failed: {exc}")
            return
        self._initialized = True

    def advance(self, current_time: float, step_size: float) -> bool:
        """The slave's ``fmi2DoStep`` (called by :meth:`do_step` once the time is checked): advance
        the model; False (with an error in the log) if the step could not be made."""
        raise NotImplementedError

    def undefined_outputs_reason(self) -> str:
        """Why non-finite outputs after a step are not an error of the step ("": they are). A slave
        whose failure is reported through an output (e.g. a status variable) overrides it."""
        return ""

    def do_step(self, current_time, step_size):
        """fmi2DoStep: refused (fmi2Error) unless at the FMU's time, or when an output is not finite
        afterwards; fmi2Discard for what :meth:`step_refused` or the slave's :meth:`advance` reject."""
        self._refused = 0
        if self.step_refused(step_size):
            return False
        now = self._fmu_time_s
        if not (math.isfinite(current_time)
                and abs(current_time - now) <= TIME_RELATIVE_TOLERANCE * max(abs(now), step_size)):
            self.refuse(f"fmi2DoStep at currentCommunicationPoint = {current_time!r}, but the FMU's time is "
                        f"{now!r} (the start time plus the steps made); allowed: {now!r} (relative tolerance "
                        f"{TIME_RELATIVE_TOLERANCE:g}); the step was not made")
            return False
        try:
            if not self.advance(current_time, step_size):
                return False
            bad = self._non_finite_output()
        except Exception as exc:  # noqa: BLE001 - refused, never raised (see the module docstring)
            self.refuse(f"fmi2DoStep from t = {current_time!r} by {step_size!r} failed: {type(exc).__name__}: {exc}")
            return False
        if bad and not self.undefined_outputs_reason():
            self.refuse(f"fmi2DoStep from t = {current_time!r} by {step_size!r}: output {bad}; allowed: finite "
                        "outputs (the inputs are outside what the model can compute; restore a saved FMU state "
                        "or reset the instance)")
            return False
        self._fmu_time_s = float(current_time) + float(step_size)
        return True

    def _non_finite_output(self) -> str:
        """"name = value" of the first Real output that is not finite, else ""."""
        vrs = [vr for vr, var in self.vars.items() if isinstance(var, Real) and var.causality == Fmi2Causality.output]
        for vr, value in zip(vrs, self.get_real(vrs)):
            if not math.isfinite(value):
                return f"{self.vars[vr].name} = {value!r}"
        return ""

    def step_refused(self, step_size: float) -> bool:
        """True (with an error in the log) if ``fmi2DoStep`` cannot run: before a successful
        initialisation, or a step that is not finite and > 0 (the instance stays usable)."""
        if not self._initialized:
            self.log("fmi2DoStep called before a successful initialisation (fmi2ExitInitializationMode)",
                     Fmi2Status.error)
            return True
        if not (math.isfinite(step_size) and step_size > 0):
            self.log(f"communication step size {step_size!r}; allowed: a finite step > 0", Fmi2Status.error)
            return True
        return False

    def without_outputs(self, state: dict) -> dict:
        """``state`` without the output variables (restored by the model, not set like parameters)."""
        if self._output_names is None:
            self._output_names = frozenset(v.name for v in self.vars.values() if v.causality == Fmi2Causality.output)
        return {k: v for k, v in state.items() if k not in self._output_names}

    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state["_fmu_time_s"] = self._fmu_time_s
        return state

    def _set_fmu_state(self, state):
        state = dict(state)
        self._fmu_time_s = float(state.pop("_fmu_time_s", self._fmu_time_s))
        super()._set_fmu_state(state)

    @staticmethod
    def picklable_state(state: dict) -> dict:
        """The state as it is pickled by fmi2SerializeFMUstate (subclasses drop what cannot be)."""
        return state

    @classmethod
    def _fmu_state_to_bytes(cls, state) -> bytes:
        """fmi2SerializeFMUstate: the tag, then a pickle (pythonfmu calls this on the class).
        Deserialise only states this FMU wrote: a pickle can run code."""
        return cls.STATE_TAG + pickle.dumps(cls.picklable_state(dict(state)), protocol=pickle.HIGHEST_PROTOCOL)

    @classmethod
    def _fmu_state_from_bytes(cls, data: bytes):
        data = bytes(data)
        if not data.startswith(cls.STATE_TAG):
            raise ValueError(f"not a serialised state of this FMU (expected the tag {cls.STATE_TAG!r})")
        return pickle.loads(data[len(cls.STATE_TAG):])

    def _fixed_after_initialisation(self, vrs) -> str:
        if self._initialized:
            for vr in vrs:
                var = self.vars.get(vr)
                if var is not None and var.variability == Fmi2Variability.fixed:
                    return (f"parameter {var.name} has fixed variability: it can be set only before "
                            "fmi2ExitInitializationMode (or after fmi2Reset); no value of this call was applied")
        return ""

    def _reference_error(self, function: str, vrs, kind: str) -> str:
        """Why ``function`` (e.g. fmi2SetReal) cannot take these value references ("" if it can)."""
        for vr in vrs:
            var = self.vars.get(vr)
            if var is None:
                return (f"{function}: value reference {vr} is unknown; allowed: the value references of "
                        f"{type(self).__name__}'s modelDescription.xml, 0 to {max(self.vars)}")
            actual = type(var).__name__
            if not isinstance(var, VARIABLE_TYPES[kind]):
                return (f"{function}: value reference {vr} ({var.name}) has type {actual}, not {kind}; "
                        f"allowed: fmi2{function[4:7]}{actual} for it")
            if function.startswith("fmi2Set") and (var.causality not in SETTABLE or var.setter is None):
                return (f"{function}: value reference {vr} ({var.name}) has causality {var.causality.name}; "
                        "allowed: inputs and parameters")
        return ""

    def _guarded_get(self, getter, vrs, kind: str) -> list:
        if kind == "Integer" and list(vrs) == [REFUSAL_VALUE_REFERENCE]:
            refused, self._refused = self._refused, 0  # the loader's refusal read (a host's read: the same)
            return [refused]
        self._refused = 0
        function = f"fmi2Get{kind}"
        message = self._reference_error(function, vrs, kind)
        if not message:
            try:
                return getter(vrs)
            except Exception as exc:  # noqa: BLE001 - refused, never raised (see the module docstring)
                message = f"{function} of value references {list(vrs)} failed: {type(exc).__name__}: {exc}"
        self.refuse(f"{message}; no value of this call was read")
        return [REFUSED_VALUE[kind]] * len(vrs)

    def _guarded_set(self, setter, vrs, values, kind: str) -> None:
        self._refused = 0
        function = f"fmi2Set{kind}"
        message = self._reference_error(function, vrs, kind)
        message = f"{message}; no value of this call was applied" if message else self._fixed_after_initialisation(vrs)
        if not message:
            try:
                setter(vrs, values)
                return
            except Exception as exc:  # noqa: BLE001 - refused, never raised (see the module docstring)
                message = f"{function} of value references {list(vrs)} failed: {type(exc).__name__}: {exc}"
        self.refuse(message)

    def get_real(self, vrs):
        return self._guarded_get(super().get_real, vrs, "Real")

    def get_integer(self, vrs):
        return self._guarded_get(super().get_integer, vrs, "Integer")

    def get_boolean(self, vrs):
        return self._guarded_get(super().get_boolean, vrs, "Boolean")

    def get_string(self, vrs):
        return self._guarded_get(super().get_string, vrs, "String")

    def set_real(self, vrs, values):
        self._guarded_set(super().set_real, vrs, values, "Real")

    def set_integer(self, vrs, values):
        self._guarded_set(super().set_integer, vrs, values, "Integer")

    def set_boolean(self, vrs, values):
        self._guarded_set(super().set_boolean, vrs, values, "Boolean")

    def set_string(self, vrs, values):
        self._guarded_set(super().set_string, vrs, values, "String")
