"""The FMI variables of an FMU, declared once for both FMI versions (pythonfmu-free): a model adapter
lists them as :class:`VariableSpec` objects; the front end (:mod:`ballscrew_slave.guard`) registers an
array spec as one Float64 with a fixed dimension (FMI 3) or one scalar per element (FMI 2,
:attr:`VariableSpec.element_name`: ``spindle.T[1]`` ...), so names, units and descriptions come from one table.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

Kind = Literal["Real", "Integer", "Boolean", "String"]
"""The value type: FMI 2 Real/Integer/Boolean/String; FMI 3 Float64/Int32/Boolean/String."""
Causality = Literal["parameter", "input", "output", "local", "independent"]
"""FMI causality; ``independent`` only in FMI 3 (the front end's ``time``)."""
Variability = Literal["constant", "fixed", "discrete", "continuous"]
Initial = Literal["exact", "calculated"]

FMI_TYPE_NAMES: dict[int, dict[str, str]] = {
    2: {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "String": "String"},
    3: {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"},
}
"""FMI version -> kind -> the FMI type name (fmi2GetReal, fmi3GetFloat64 ...; pythonfmu(3)'s class names)."""


@dataclass(frozen=True)
class VariableSpec:
    """One FMI variable of an FMU: a scalar, or a 1-D array of fixed size.

    ``getter()`` returns the value (an array spec: a 1-D array of ``size`` values); ``setter(value)``
    takes a value (an array spec: a new 1-D float array of ``size`` values, the adapter may keep it);
    ``setter`` is None for what a host cannot set (outputs, constants). ``unit`` is a key of the
    builder's unit table (``K``, ``m``, ``N.m``, ``rad/s`` ...). ``element_name`` and
    ``element_description`` format the FMI 2 scalar of element ``i`` (1-based) of an array spec.
    """

    name: str
    kind: Kind
    causality: Causality
    variability: Variability
    description: str
    getter: Callable[[], Any]
    setter: Callable[[Any], None] | None = None
    size: int | None = None
    unit: str | None = None
    element_name: str = "{name}[{i}]"
    element_description: str = "{description} ({i})"
    initial: Initial | None = None

    def __post_init__(self):
        if self.size is not None and (self.size < 1 or self.kind != "Real"):
            raise ValueError(f"variable {self.name}: arrays are Real with size >= 1 (got {self.kind}, {self.size})")

    @property
    def is_array(self) -> bool:
        return self.size is not None

    @property
    def settable(self) -> bool:
        return self.setter is not None and self.causality in ("input", "parameter")

    @property
    def fmi_initial(self) -> Initial | None:
        """The ``initial`` attribute: as given, else ``calculated`` for outputs that are not constant."""
        if self.initial is not None:
            return self.initial
        return "calculated" if self.causality == "output" and self.variability != "constant" else None

    def fmi2_names(self) -> tuple[str, ...]:
        """The FMI 2 variable names: (name,) for a scalar, the element names for an array."""
        if self.size is None:
            return (self.name,)
        return tuple(self.element_name.format(name=self.name, i=i + 1) for i in range(self.size))

    def fmi2_description(self, i: int) -> str:
        """FMI 2 description of element ``i`` (0-based) of an array spec."""
        return self.element_description.format(description=self.description, i=i + 1)


def unit_of(adapter_class, resources: Path) -> dict[str, str]:
    """FMI name -> unit of every variable with a unit of ``adapter_class``'s FMU, for both FMI
    versions: the FMI 3 name of each spec and the FMI 2 names of its elements.

    ``resources`` is a folder with the FMU's ``rig.yaml`` and ``coupling_nodes.json`` (the sizes
    of the arrays come from them)."""
    adapter = adapter_class(Path(resources), lambda message, is_error: None)
    units: dict[str, str] = {}
    for spec in adapter.variables():
        if spec.unit is None:
            continue
        units[spec.name] = spec.unit
        for name in spec.fmi2_names():
            units[name] = spec.unit
    return units
