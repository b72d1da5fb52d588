"""What both FMU slaves share at the FMI boundary: refused calls with an honest status.

pythonfmu (0.7) cannot report fmi2Error from Python, and an exception in a slave method is worse
than no report: its C++ wrapper releases the slave object on the exception and again in
``fmi2FreeInstance`` (a double ``Py_DECREF``), so any later call on that instance, or freeing it,
works on freed memory and can crash the host. So a slave method never raises. It *refuses* a
call instead: it logs one error message naming the variable, the value and what is allowed, leaves
its state unchanged, and sets the variable ``fmi_call_refused`` (value reference 0, registered
first by :class:`GuardedSlave`). The FMU's native loader (:mod:`ballscrew_cosim.fmi.native`) reads it
after the calls that can be refused and returns fmi2Error from that call.

Refused: ``fmi2ExitInitializationMode`` when the parameters cannot initialise the model, and an
``fmi2Set*`` of a parameter of fixed variability after initialisation (none of that call's values
is applied).
"""
from __future__ import annotations

import json
import math
import pickle
from pathlib import Path

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from .rig import load_rig_cached

REFUSAL_VARIABLE = "fmi_call_refused"
REFUSAL_VALUE_REFERENCE = 0
"""The native loader reads this Integer after a call that can be refused (1: refused)."""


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
        self.register_variable(Integer(
            REFUSAL_VARIABLE, causality=Fmi2Causality.local, variability=Fmi2Variability.discrete,
            initial=Fmi2Initial.calculated, getter=lambda: self._refused,
            description="1 if the last fmi2ExitInitializationMode or fmi2Set* call was refused (the log says "
                        "why; the native loader returns fmi2Error for it), else 0"))
        assert self.vars[REFUSAL_VALUE_REFERENCE].name == REFUSAL_VARIABLE

    def initialise(self) -> None:
        raise NotImplementedError

    def refuse(self, message: str) -> None:
        """Mark the current call as refused, with one error message in the FMI log."""
        self._refused = 1
        self.log(message, Fmi2Status.error)

    def exit_initialization_mode(self):
        self._refused = 0
        self._initialized = False
        try:
            self.initialise()
        except Exception as exc:  # noqa: BLE001 - refused, never raised (see the module docstring)
            self.refuse(f"initialisation failed: {exc}")
            return
        self._initialized = True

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

    def _guarded_set(self, setter, vrs, values) -> None:
        self._refused = 0
        message = self._fixed_after_initialisation(vrs)
        if message:
            self.refuse(message)
            return
        setter(vrs, values)

    def set_real(self, vrs, values):
        self._guarded_set(super().set_real, vrs, values)

    def set_integer(self, vrs, values):
        self._guarded_set(super().set_integer, vrs, values)

    def set_boolean(self, vrs, values):
        self._guarded_set(super().set_boolean, vrs, values)

    def set_string(self, vrs, values):
        self._guarded_set(super().set_string, vrs, values)
