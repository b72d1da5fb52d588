"""Scenario variants and in-process runs shared by the master's tests."""
from __future__ import annotations

MINIMAL_SCENARIO_YAML = """\
name: t
rig: {rig}
duration_s: 600
operating_cycle:
  travel_length_mm: 300
  max_speed_rpm: 500
"""
"""The smallest valid scenario text (format ``rig``); tests append or change keys."""


def scenario_variant(scenario, **update):
    """A copy of a scenario with nested fields replaced (``section__key=value``); keeps the base folder."""
    data = scenario.model_dump()
    for dotted, value in update.items():
        node = data
        keys = dotted.split("__")
        for key in keys[:-1]:
            node = node[key]
        node[keys[-1]] = value
    new = type(scenario).model_validate(data)
    new._base_dir = scenario._base_dir
    return new


def run_inprocess(scenario):
    """The scenario's coupling on the real models in-process (sides closed afterwards)."""
    from ballscrew_cosim.coupling.master import run_coupling
    from ballscrew_cosim.coupling.sides import make_sides

    thermal, mechanical, _ = make_sides(scenario, "inprocess")
    try:
        return run_coupling(scenario, thermal, mechanical)
    finally:
        thermal.close()
        mechanical.close()
