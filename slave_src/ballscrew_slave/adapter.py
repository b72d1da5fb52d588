"""The model side of an FMU, shared by its FMI 2.0 and FMI 3.0 front ends (pythonfmu-free): the model,
its variables as :class:`~ballscrew_slave.spec.VariableSpec` objects and its lifecycle; the front end
(:func:`ballscrew_slave.guard.guarded_slave`) owns everything about the FMI calls.
"""
from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from ballscrew_rig.rig import load_rig_cached

from .spec import VariableSpec

Logger = Callable[[str, bool], None]
"""``log(message, is_error)``: the front end's FMI logger (errors always reach the host)."""


class FmuModelAdapter:
    """Base of the two model adapters (thermal, mechanical).

    After ``__init__``: ``self.resources`` (the FMU's resources folder), ``self.rig`` (its embedded
    rig), ``self.coupling_table`` (its coupling-node table) and ``self.log(message, is_error)``.
    A subclass implements :meth:`variables` (called once, in registration order), :meth:`initialise`
    (raise ``ValueError`` naming the parameter, its value and what is allowed) and :meth:`advance`,
    and overrides the others where it needs to.
    """

    MODEL_IDENTIFIER = ""
    STATE_TAG = b"FmuModelAdapter-state-v1\n"
    """Prefix of a serialised FMU state (a pickle follows); each FMU names itself and its version."""
    author = "ballscrew-cosim"
    description = ""
    version = "0.1.0"

    def __init__(self, resources: Path, log: Logger):
        self.resources = Path(resources)
        self.rig = load_rig_cached(self.resources / "rig.yaml")
        self.coupling_table = json.loads((self.resources / "coupling_nodes.json").read_text(encoding="utf-8"))
        self.log = log

    def variables(self) -> list[VariableSpec]:
        """The FMU's variables in registration order (FMI 2 value references follow it)."""
        raise NotImplementedError

    def initialise(self) -> None:
        """Build the model from the parameters (fmiExitInitializationMode)."""
        raise NotImplementedError

    def advance(self, current_time: float, step_size: float) -> bool:
        """Advance the model by one communication step (the front end has checked the call: initialised,
        a finite step > 0 at the FMU's time). False, with an error logged, if the step could not be made."""
        raise NotImplementedError

    def refresh(self) -> None:
        """Bring the outputs up to date before they are read (a lazy solve); cheap when nothing changed."""

    def undefined_outputs_reason(self) -> str:
        """Why non-finite outputs after a step are not an error of the step ("": they are)."""
        return ""

    def terminate(self) -> None:
        """fmiTerminate: keep the last outputs readable."""

    def model_state(self) -> dict:
        """What evolves besides the settable variables (for fmiGetFMUstate); {} if nothing."""
        return {}

    def set_model_state(self, state: dict) -> None:
        """Restore :meth:`model_state` (called after the settable variables are set)."""

    @staticmethod
    def picklable_model_state(state: dict) -> dict:
        """:meth:`model_state` as it is pickled by fmiSerializeFMUstate (drop what cannot be)."""
        return state
