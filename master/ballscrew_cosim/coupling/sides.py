"""Build the thermal and mechanical sides of a scenario, in-process or FMU-backed."""
from __future__ import annotations

from typing import Any

import numpy as np

from ballscrew_rig import Rig
from ballscrew_rig.units import KELVIN_OFFSET_K

from .inprocess import ConstantTemperatureThermal, InProcessMechanical, InProcessThermal
from .protocol import COUPLING_COMPONENTS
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
    const = scenario.thermal.constant_temperatures_degC
    if const is None:
        return None
    return {k: v + KELVIN_OFFSET_K for k, v in const.items()}


def coupling_node_table_inprocess(rig: Rig) -> dict[str, np.ndarray]:
    from ballscrew_thermal import coupling_node_table

    table = coupling_node_table(rig)
    return {k: np.asarray(table[k], dtype=float) for k in COUPLING_COMPONENTS}


def make_sides(scenario: Scenario, backend: str) -> tuple[Any, Any, dict[str, Any]]:
    """The thermal side, the mechanical side and ``info`` (``coupling_nodes``, ``versions``)."""
    if backend == "fmu":
        from ..fmi.backend import make_fmu_sides

        return make_fmu_sides(scenario)
    rig = scenario.rig_data
    nodes = coupling_node_table_inprocess(rig)
    const = constant_temperatures_K(scenario)
    if const is not None:
        thermal: Any = ConstantTemperatureThermal({k: len(v) for k, v in nodes.items()}, const,
                                                  scenario.initial_temperature_K)
    else:
        thermal = InProcessThermal.from_parameters(rig, scenario.thermal_parameters(),
                                                   scenario.thermal.time_increment_s,
                                                   scenario.initial_temperature_K, scenario.cycle())
    mechanical = InProcessMechanical.from_options(mechanical_rig(scenario), mechanical_options(scenario), nodes,
                                                  scenario.initial_temperature_K)
    return thermal, mechanical, {"coupling_nodes": nodes, "versions": {}}
