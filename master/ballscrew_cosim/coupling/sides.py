"""The thermal and mechanical sides of a scenario on the chosen backend (``ballscrew_rig.vocabulary.Backend``)."""
from __future__ import annotations

from typing import Any

import numpy as np

from ballscrew_rig import Rig
from ballscrew_rig.vocabulary import BACKENDS, Backend

from .fmu_sides import make_fmu_sides
from .inprocess import ConstantTemperatureThermal, InProcessMechanical, InProcessThermal
from .protocol import COUPLING_COMPONENTS
from .scenario_inputs import constant_temperatures_K, mechanical_options, mechanical_rig
from ..scenario import Scenario

FMU, INPROCESS = BACKENDS


def coupling_node_table_inprocess(rig: Rig) -> dict[str, np.ndarray]:
    from ballscrew_thermal import coupling_node_table

    table = coupling_node_table(rig)
    return {k: np.asarray(table[k], dtype=float) for k in COUPLING_COMPONENTS}


def make_sides(scenario: Scenario, backend: Backend) -> tuple[Any, Any, dict[str, Any]]:
    """The thermal side, the mechanical side and ``info`` (``coupling_nodes``, ``versions``)."""
    if backend == FMU:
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
