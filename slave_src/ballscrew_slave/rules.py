"""The FMI call rules both front ends share (:mod:`ballscrew_slave.guard`): a call a slave cannot
take is refused (an error message, the state unchanged, ``fmi_call_refused`` set, which the native
loader turns into fmiError), never raised; see :class:`FrontEndRules`.
"""
from __future__ import annotations

import math
import pickle
import threading
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .access import MAX_PLANS, AccessPlan
from .adapter import FmuModelAdapter
from .native_calls import DirectRealCalls, made
from .spec import VariableSpec

REFUSAL_VARIABLE = "fmi_call_refused"
REFUSAL_VALUE_REFERENCE = 0
"""The native loaders read this Integer (FMI 3: Int32) after a call that can be refused (1: refused)."""
TIME_RELATIVE_TOLERANCE = 1e-9
"""``|currentCommunicationPoint - FMU time| <= 1e-9 * max(|FMU time|, step size)`` is accepted: a host
that adds up its steps (t += h) drifts from one that multiplies (t = i * h) by about n * 1.1e-16
relative after n steps, i.e. 1e-10 after 1e6 steps; a real mismatch (a step skipped, repeated or
backwards) is at least one step size."""
REFUSED_VALUE = {"Real": math.nan, "Integer": 0, "Boolean": False, "String": ""}
"""What a refused get returns for each value of the call, by kind."""
CONVERT = {"Real": float, "Integer": int, "Boolean": bool, "String": str}
STATE_FUNCTIONS = {
    "fmi2": {"get": "fmi2GetFMUstate", "set": "fmi2SetFMUstate", "serialize": "fmi2SerializeFMUstate",
             "deserialize": "fmi2DeSerializeFMUstate"},
    "fmi3": {"get": "fmi3GetFMUState", "set": "fmi3SetFMUState", "serialize": "fmi3SerializeFMUState",
             "deserialize": "fmi3DeserializeFMUState"},
}
"""The FMU-state functions' names by FMI version prefix (for messages; the standards spell them differently)."""
SERIALISATION_VERSION = 2
"""Layout of a serialised state: {"variables", "model", "fmu_time", "version"} (after the adapter's tag)."""
_PENDING_REFUSAL = threading.local()
"""``message``: why the last deserialisation on this thread was refused (see FrontEndRules)."""
@dataclass(frozen=True)
class RefusedState:
    """What fmiDeSerializeFMUstate returns for bytes that are not a state of this FMU (the loader
    frees it and gives the host none); ``fmiSetFMUstate`` refuses it."""

    reason: str


@dataclass(frozen=True)
class Entry:
    """What one value reference addresses: a whole spec (``element`` None), or one element of an array spec."""

    spec: VariableSpec
    element: int | None = None

    @property
    def name(self) -> str:
        """The variable's name in the modelDescription (an FMI 2 element: ``spindle.T[3]``)."""
        if self.element is None:
            return self.spec.name
        return self.spec.element_name.format(name=self.spec.name, i=self.element + 1)

    @property
    def description(self) -> str:
        """The variable's description (an FMI 2 element: with its index)."""
        return self.spec.description if self.element is None else self.spec.fmi2_description(self.element)

    @property
    def count(self) -> int:
        """Number of values this value reference takes in a get/set call."""
        return self.spec.size if (self.element is None and self.spec.size is not None) else 1


class FrontEndRules(DirectRealCalls):
    """The FMI call rules, for a front end that mixes this class into its pythonfmu(3) slave class.

    The front end sets ``FUNCTION_PREFIX`` ("fmi2"/"fmi3"), ``TYPE_NAME`` (kind -> FMI type name in
    function names), implements :meth:`_log_message` and calls :meth:`_start_rules` after
    registering its variables; it maps value references to the adapter's
    :class:`~ballscrew_slave.spec.VariableSpec` objects (FMI 2 one per array element, FMI 3 one per spec).

    pythonfmu (0.7) and pythonfmu3 (0.3) cannot report fmiError from Python, and an exception in a slave
    method is worse than no report: their C++ wrappers release the slave object on the exception and
    again when the instance is freed (a double ``Py_DECREF``), so any later call on that instance, or
    freeing it, works on freed memory and can crash the host. So a front-end method never raises. It
    *refuses* a call instead: it logs one error message naming the variable, the value and what is
    allowed, leaves its state unchanged, and sets the variable ``fmi_call_refused`` (value reference 0,
    registered first). The FMU's native loader (:mod:`ballscrew_cosim.fmi.native`) reads it after a
    call that can be refused and logged an error (a refusal always logs one, in its own call: the
    libraries pass a call's messages on before it returns), and after every deserialisation (below),
    and returns fmiError from that call.

    Refused (fmiError, one message):

    - ``fmiExitInitializationMode`` when the parameters cannot initialise the model (a Real parameter
      that is not finite, or what the adapter's ``initialise`` rejects);
    - ``fmiGet*`` / ``fmiSet*`` of an unknown value reference, of a variable of another type, and
      ``fmiSet*`` of a variable that is not an input or a parameter, or of a parameter of fixed
      variability after initialisation, or with another number of values than the variables have
      (no value of that call is applied; a refused get returns NaN, 0, false or "");
    - ``fmiDoStep`` whose ``currentCommunicationPoint`` is not the FMU's time (the start time, then
      the end of the last successful step; relative tolerance :data:`TIME_RELATIVE_TOLERANCE`), and a
      step after which an output is not finite (the FMU's time does not advance).

    - ``fmiDeSerializeFMUstate`` of bytes that are not a state this FMU serialised (the host gets no
      state; the instance stays usable, a state saved before can be restored), and ``fmiSetFMUstate``
      of anything but a state of this FMU. The deserialisation is a class method in pythonfmu(3): it
      cannot log or refuse for an instance, so it returns a :class:`RefusedState` and leaves the reason
      for this thread in :data:`_PENDING_REFUSAL`; the loader's refusal read right after it (same
      thread) logs the reason through the instance and reports the refusal.

    A step that cannot run (before initialisation, a step size that is not finite and > 0, what the
    adapter's ``advance`` rejects, e.g. a non-finite input) returns fmiDiscard with an error message;
    the instance stays usable.
    """

    ADAPTER: type[FmuModelAdapter]
    FUNCTION_PREFIX = "fmi"
    TYPE_NAME: ClassVar[dict[str, str]] = {}

    # -- set-up ------------------------------------------------------------------------------
    def _make_adapter(self, resources) -> FmuModelAdapter:
        self._refused = 0
        self._initialized = False
        self._fmu_time_s = 0.0
        self._entries: dict[int, Entry] = {}
        self._plans: dict[tuple, AccessPlan] = {}
        self._direct_plans: dict[tuple, AccessPlan] = {}
        for attribute in ("author", "description", "version"):  # the FMI libraries' __init__ set them None
            setattr(self, attribute, getattr(self.ADAPTER, attribute))
        return self.ADAPTER(resources, self._adapter_log)

    def _adapter_log(self, message: str, is_error: bool) -> None:
        self._log_message(message, is_error)

    def _log_message(self, message: str, is_error: bool) -> None:
        raise NotImplementedError

    def _add_entry(self, vr: int, entry: Entry) -> None:
        self._entries[vr] = entry
        self._plans.clear()
        self._direct_plans.clear()

    def _refusal_spec(self) -> VariableSpec:
        """The variable the native loader reads after every call a slave can refuse (value reference 0)."""
        return VariableSpec(
            REFUSAL_VARIABLE, "Integer", "local", "discrete",
            "1 if the last call was refused (the log says why; the native loader reads this after a call a "
            "slave can refuse that logged an error, and returns an error status for it; reading it resets it), "
            "else 0",
            getter=lambda: self._refused, initial="calculated")

    def _start_rules(self) -> None:
        specs = list({id(e.spec): e.spec for e in self._entries.values()}.values())
        self._real_outputs = [spec for spec in specs
                              if spec.causality == "output" and spec.kind == "Real" and spec.variability != "constant"]
        self._real_scalar_outputs = [spec for spec in self._real_outputs if spec.size is None]
        self._real_array_outputs = [spec for spec in self._real_outputs if spec.size is not None]
        self._settable_specs = [spec for spec in specs if spec.settable]
        self._real_parameters = [spec for spec in specs if spec.causality == "parameter" and spec.kind == "Real"]
        made(self)

    def refuse(self, message: str) -> None:
        """Mark the current call as refused, with one error message in the FMI log."""
        self._refused = 1
        self._log_message(message, True)

    # -- lifecycle ---------------------------------------------------------------------------
    def _rules_setup_experiment(self, start_time) -> None:
        self._fmu_time_s = float(start_time)

    def exit_initialization_mode(self):
        self._refused = 0
        self._initialized = False
        try:
            for spec in self._real_parameters:
                value = spec.getter()
                if not np.all(np.isfinite(value)):
                    raise ValueError(f"parameter {spec.name} = {value!r}; allowed: a finite number")
            self.adapter.initialise()
        except Exception as exc:  # noqa: BLE001 - refused, never raised (see FrontEndRules)
            self.refuse(f"initialisation failed: {exc}")
            return
        self._initialized = True

    def terminate(self):
        try:
            self.adapter.terminate()
        except Exception as exc:  # noqa: BLE001 - refused, never raised
            self.refuse(f"{self.FUNCTION_PREFIX}Terminate failed: {type(exc).__name__}: {exc}")
        self._initialized = False

    def step_refused(self, step_size: float) -> bool:
        """True (with an error in the log) if a step cannot run: before a successful initialisation,
        or a step that is not finite and > 0 (the instance stays usable)."""
        if not self._initialized:
            self._log_message(f"{self.FUNCTION_PREFIX}DoStep called before a successful initialisation "
                              f"({self.FUNCTION_PREFIX}ExitInitializationMode)", True)
            return True
        if not (math.isfinite(step_size) and step_size > 0):
            self._log_message(f"communication step size {step_size!r}; allowed: a finite step > 0", True)
            return True
        return False

    def do_step(self, current_time, *args):
        """fmiDoStep (FMI 2 passes step size and noSetFMUStatePriorToCurrentPoint, FMI 3 the step size):
        refused unless at the FMU's time or when an output is not finite afterwards; Discard (False)
        for what :meth:`step_refused` or the adapter's ``advance`` reject."""
        step_size = args[0]
        self._refused = 0
        if self.step_refused(step_size):
            return False
        now = self._fmu_time_s
        if not (math.isfinite(current_time)
                and abs(current_time - now) <= TIME_RELATIVE_TOLERANCE * max(abs(now), step_size)):
            self.refuse(f"{self.FUNCTION_PREFIX}DoStep at currentCommunicationPoint = {current_time!r}, but the "
                        f"FMU's time is {now!r} (the start time plus the steps made); allowed: {now!r} (relative "
                        f"tolerance {TIME_RELATIVE_TOLERANCE:g}); the step was not made")
            return False
        try:
            if not self.adapter.advance(float(current_time), float(step_size)):
                return False
            bad = self._non_finite_output()
        except Exception as exc:  # noqa: BLE001 - refused, never raised (see FrontEndRules)
            self.refuse(f"{self.FUNCTION_PREFIX}DoStep from t = {current_time!r} by {step_size!r} failed: "
                        f"{type(exc).__name__}: {exc}")
            return False
        if bad and not self.adapter.undefined_outputs_reason():
            self.refuse(f"{self.FUNCTION_PREFIX}DoStep from t = {current_time!r} by {step_size!r}: output {bad}; "
                        "allowed: finite outputs (the inputs are outside what the model can compute; restore a "
                        "saved FMU state or reset the instance)")
            return False
        self._fmu_time_s = float(current_time) + float(step_size)
        return True

    def _non_finite_output(self) -> str:
        """"name = value" of the first Real output value that is not finite, else "".

        Every step checks every output (the thermal FMU's 27 scalars and its coupling arrays): all
        values at once first, the one to name only when one is not finite."""
        self.adapter.refresh()
        try:
            if (all(map(math.isfinite, [spec.getter() for spec in self._real_scalar_outputs]))
                    and all(np.isfinite(np.asarray(spec.getter(), dtype=float)).all()
                            for spec in self._real_array_outputs)):
                return ""
        except TypeError:  # a getter gave no number: the pass below names it
            pass
        return self._first_non_finite_output()

    def _first_non_finite_output(self) -> str:
        for spec in self._real_outputs:
            value = spec.getter()
            if spec.size is None:
                number = value if isinstance(value, float) else float(np.asarray(value, dtype=float))
                if not math.isfinite(number):
                    return f"{Entry(spec, None).name} = {number!r}"
                continue
            finite = np.isfinite(np.asarray(value, dtype=float).ravel())
            if not finite.all():   # the position only when there is one (every step checks all outputs)
                first = int(np.argmin(finite))
                return f"{Entry(spec, first).name} = {float(np.ravel(value)[first])!r}"
        return ""

    # -- get / set ---------------------------------------------------------------------------
    def _reference_error(self, function: str, vrs, kind: str) -> str:
        """Why ``function`` (e.g. fmi3SetFloat64) cannot take these value references ("" if it can)."""
        setter = "Set" in function
        for vr in vrs:
            entry = self._entries.get(vr)
            if entry is None:
                return (f"{function}: value reference {vr} is unknown; allowed: the value references of "
                        f"{type(self).__name__}'s modelDescription.xml, 0 to {max(self._entries)}")
            spec = entry.spec
            if spec.kind != kind:
                actual = self.TYPE_NAME[spec.kind]
                return (f"{function}: value reference {vr} ({entry.name}) has type {actual}, not "
                        f"{self.TYPE_NAME[kind]}; allowed: {function[:7]}{actual} for it")
            if setter and not spec.settable:
                return (f"{function}: value reference {vr} ({entry.name}) has causality {spec.causality}; "
                        "allowed: inputs and parameters")
            if setter and self._initialized and spec.variability == "fixed":
                return (f"parameter {entry.name} has fixed variability: it can be set only before "
                        f"{self.FUNCTION_PREFIX}ExitInitializationMode (or after {self.FUNCTION_PREFIX}Reset)")
        return ""

    def _value_count(self, vrs) -> int:
        return sum(self._entries[vr].count if vr in self._entries else 1 for vr in vrs)

    def _guarded_get(self, vrs, kind: str) -> list:
        if type(vrs) is not list:  # the libraries pass lists (FMI 2: a whole array's element references)
            vrs = list(vrs)
        if kind == "Integer" and vrs == [REFUSAL_VALUE_REFERENCE]:
            pending = getattr(_PENDING_REFUSAL, "message", None)
            if pending:  # right after a refused deserialisation (module docstring)
                _PENDING_REFUSAL.message = None
                self.refuse(pending)
            refused, self._refused = self._refused, 0  # the loader's refusal read (a host's read: the same)
            return [refused]
        self._refused = 0
        function = f"{self.FUNCTION_PREFIX}Get{self.TYPE_NAME[kind]}"
        plan, message = self._plan(function, vrs, kind)
        if not message:
            try:
                if kind != "String":
                    self.adapter.refresh()
                return plan.read(CONVERT[kind])
            except Exception as exc:  # noqa: BLE001 - refused, never raised (see FrontEndRules)
                message = f"{function} of value references {vrs} failed: {type(exc).__name__}: {exc}"
        self.refuse(f"{message}; no value of this call was read")
        return [REFUSED_VALUE[kind]] * self._value_count(vrs)

    def _plan(self, function: str, vrs: list, kind: str) -> tuple[AccessPlan | None, str]:
        """The access plan of ``vrs`` (made once per list, :mod:`.access`) and "", or None and why
        ``function`` cannot take them (:meth:`_reference_error`)."""
        key = (function, tuple(vrs))
        plan = self._plans.get(key)
        if plan is None:
            message = self._reference_error(function, vrs, kind)
            if message:
                return None, message
            if len(self._plans) >= MAX_PLANS:
                self._plans.clear()
            plan = self._plans[key] = AccessPlan.of(self._entries, vrs)
        if plan.fixed and self._initialized and "Set" in function:
            return None, self._reference_error(function, vrs, kind)
        return plan, ""

    def _read(self, vrs, kind: str) -> list:
        """The values of valid ``vrs`` (the per-variable getters the FMI libraries register)."""
        if kind != "String":
            self.adapter.refresh()
        return AccessPlan.of(self._entries, vrs).read(CONVERT[kind])

    def _write(self, vrs, values, kind: str) -> None:
        """Set valid ``vrs`` (the per-variable setters the FMI libraries register)."""
        AccessPlan.of(self._entries, vrs).write(values, CONVERT[kind])

    def _guarded_set(self, vrs, values, kind: str) -> None:
        if type(vrs) is not list:
            vrs = list(vrs)
        if type(values) is not list:
            values = list(values)
        self._refused = 0
        function = f"{self.FUNCTION_PREFIX}Set{self.TYPE_NAME[kind]}"
        plan, message = self._plan(function, vrs, kind)
        if not message and len(values) != plan.count:
            message = f"{function}: {len(values)} values for value references {vrs}, which have {plan.count}"
        if not message:
            try:
                plan.write(values, CONVERT[kind])
                return
            except Exception as exc:  # noqa: BLE001 - refused, never raised (see FrontEndRules)
                message = f"{function} of value references {vrs} failed: {type(exc).__name__}: {exc}"
        self.refuse(f"{message}; no value of this call was applied")

    # -- FMU state: the settable variables, the adapter's model state, the FMU's time -------
    def _get_fmu_state(self):
        variables = {}
        for spec in self._settable_specs:
            value = spec.getter()
            variables[spec.name] = np.array(value, dtype=float) if spec.size is not None else value
        return {"variables": variables, "model": self.adapter.model_state(), "fmu_time": self._fmu_time_s,
                "initialized": self._initialized, "version": SERIALISATION_VERSION}

    def _set_fmu_state(self, state):
        self._refused = 0
        if not (isinstance(state, dict) and state.get("version") == SERIALISATION_VERSION):
            reason = state.reason if isinstance(state, RefusedState) else f"a {type(state).__name__}"
            names = STATE_FUNCTIONS[self.FUNCTION_PREFIX]
            self.refuse(f"{names['set']}: not an FMU state of this FMU ({reason}); allowed: a state from "
                        f"{names['get']} or {names['deserialize']}; the instance is unchanged")
            return
        specs = {spec.name: spec for spec in self._settable_specs}
        for name, value in state["variables"].items():
            specs[name].setter(np.array(value, dtype=float) if specs[name].size is not None else value)
        self.adapter.set_model_state(state["model"])
        self._fmu_time_s = float(state["fmu_time"])
        self._initialized = bool(state["initialized"])

    @classmethod
    def _fmu_state_to_bytes(cls, state) -> bytes:
        """fmiSerializeFMUstate: the adapter's tag, then a pickle. Deserialise only states this FMU wrote:
        a pickle can run code."""
        state = dict(state, model=cls.ADAPTER.picklable_model_state(dict(state["model"])))
        return cls.ADAPTER.STATE_TAG + pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)

    @classmethod
    def _fmu_state_from_bytes(cls, data: bytes):
        """fmiDeSerializeFMUstate: the state, or a :class:`RefusedState` with the reason pending for
        the loader's refusal read (never an exception: see FrontEndRules)."""
        _PENDING_REFUSAL.message = None
        try:
            return cls._parse_state(bytes(data))
        except Exception as exc:  # noqa: BLE001 - refused, never raised (see FrontEndRules)
            why = str(exc) if isinstance(exc, ValueError) else f"{type(exc).__name__}: {exc}"
            names = STATE_FUNCTIONS[cls.FUNCTION_PREFIX]
            message = (f"{names['deserialize']} of {len(data)} bytes refused: {why}; allowed: the bytes of "
                       f"{names['serialize']} of this FMU; no state was made, the instance is unchanged (a state "
                       "saved before can be restored)")
            _PENDING_REFUSAL.message = message
            return RefusedState(message)

    @classmethod
    def _parse_state(cls, data: bytes) -> dict:
        tag = cls.ADAPTER.STATE_TAG
        if not data.startswith(tag):
            raise ValueError(f"not a serialised state of this FMU (expected the tag {tag!r})")
        state = pickle.loads(data[len(tag):])
        if not isinstance(state, dict) or state.get("version") != SERIALISATION_VERSION:
            raise ValueError(f"a serialised state of another layout (expected version {SERIALISATION_VERSION})")
        return state
