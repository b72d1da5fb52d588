"""What both kinds of sides (in-process and FMU) take from a scenario: the mechanical options, the
rig with the scenario's preload, and the constant temperatures that replace the thermal model."""
from __future__ import annotations

from typing import Any

from ballscrew_rig import Rig
from ballscrew_rig.units import KELVIN_OFFSET_K

from ..scenario import Scenario


def mechanical_options(scenario: Scenario) -> dict[str, Any]:
    """``MechanicalOptions`` fields of a scenario (docs/interfaces.md)."""
    return {
        "mapping": scenario.mapping.method,
        "minimum_nodes": scenario.mapping.minimum_nodes,
        "friction_model": scenario.friction.source,
        "friction_parameters": scenario.friction.parameters,
        "friction_scaling": scenario.friction.scaling,
        "radial_thermal_expansion": scenario.mechanics.radial_thermal_expansion,
        "ring_compliance": scenario.mechanics.ring_compliance,
        "load_job": scenario.mechanics.load_job,
        "load_steps": scenario.mechanics.load_steps,
    }


def mechanical_rig(scenario: Scenario) -> Rig:
    """The scenario's rig with its preload replaced when ``mechanics.preload_N`` is given."""
    rig = scenario.rig_data
    if scenario.mechanics.preload_N is None:
        return rig
    return rig.model_copy(update={"preload": rig.preload.model_copy(update={"force_N": scenario.mechanics.preload_N})})


def constant_temperatures_K(scenario: Scenario) -> dict[str, float] | None:
    """``thermal.constant_temperatures_degC`` in K per coupling component; None: the thermal model runs."""
    const = scenario.thermal.constant_temperatures_degC
    if const is None:
        return None
    return {k: v + KELVIN_OFFSET_K for k, v in const.items()}
