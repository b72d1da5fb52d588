"""Handles of the two FMUs' variables, named from the FMI variable table (``ballscrew_slave.variables``):
scalars, and the arrays FMI 3.0 holds as one variable and FMI 2.0 as one scalar per element."""
from __future__ import annotations

from ballscrew_slave.variables import (BALL_OUTPUTS, MECHANICAL_OPERATING_INPUTS, MECHANICAL_SCALAR_OUTPUTS,
                                         THERMAL_SCALAR_OUTPUTS)
from ballscrew_slave.variables import THERMAL_PARAMETERS as THERMAL_PARAMETER_TABLE
from ballscrew_rig.friction_curve import FRICTION_CURVE_VARIABLE
from ballscrew_rig.vocabulary import COUPLING_COMPONENTS, SENSOR_NAMES

from .calls import FloatVariable

THERMAL_FMU, MECHANICAL_FMU = "BallScrewThermal", "BallScrewMechanical"
"""Model identifiers (and file stems) of the two FMUs."""

THERMAL_FMI_OUTPUTS = {name: name for name in SENSOR_NAMES}
THERMAL_FMI_OUTPUTS.update({key: fmi for fmi, key, _, _ in THERMAL_SCALAR_OUTPUTS})
"""Key of ``ThermalModel.outputs()`` -> FMI variable of the thermal FMU."""

THERMAL_PARAMETERS = {field: fmi for fmi, field, _, _ in THERMAL_PARAMETER_TABLE}
"""ThermalParameterSet field -> FMI parameter of the thermal FMU."""

BALL_FMI = {key: fmi for fmi, key, _, _ in BALL_OUTPUTS}
"""Per-ball result field -> the ``ball[j].<name>`` (FMI 2) / ``ball.<name>`` (FMI 3) of the mechanical FMU."""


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


def ball_variables(n_balls: int, fields: tuple[str, ...] = tuple(BALL_FMI)) -> list[FloatVariable]:
    """``ball.<name>`` (FMI 3) / ``ball[j].<name>`` (FMI 2), j = 1..n, one per per-ball result field."""
    return [FloatVariable(f"ball.{BALL_FMI[q]}", tuple(f"ball[{j + 1}].{BALL_FMI[q]}" for j in range(n_balls)))
            for q in fields]

MECHANICAL_INPUT_FMI = {key: fmi for fmi, key, _, _ in MECHANICAL_OPERATING_INPUTS}
"""``MechanicalSide.set_inputs`` argument -> FMI input of the mechanical FMU."""
MECHANICAL_OUTPUT_FMI = {field: fmi for fmi, field, _, _ in MECHANICAL_SCALAR_OUTPUTS}
"""``MechanicalResult`` field -> FMI output of the mechanical FMU."""
