"""A scenario as the FMUs see it: the FMI parameter values of both FMUs (names from the FMI variable
table), the rig file they embed, and the check that a given FMU embeds it."""
from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

from ballscrew_rig import UserInputError
from ballscrew_slave.variables import (AMBIENT_TEMPERATURE, INITIAL_TEMPERATURE, INTERNAL_CYCLE,
                                         MECHANICAL_OPTION_PARAMETERS, PRELOAD, THERMAL_CYCLE_PARAMETERS,
                                         TIME_INCREMENT)
from ballscrew_rig.overlay import write_rig_with_overlay
from ballscrew_rig.paths import user_cache_dir

from ..files import file_sha256
from ..fmi.backend import read_coupling_table
from ..fmi.variables import THERMAL_PARAMETERS
from ..scenario import Scenario
from .scenario_inputs import mechanical_options, mechanical_rig


def thermal_parameters_fmi(scenario: Scenario) -> dict[str, Any]:
    """FMI parameter values of the thermal FMU for a scenario."""
    params = scenario.thermal_parameters()
    values: dict[str, Any] = {fmi: float(getattr(params, field)) for field, fmi in THERMAL_PARAMETERS.items()}
    values[TIME_INCREMENT] = scenario.thermal.time_increment_s
    values[INITIAL_TEMPERATURE] = scenario.initial_temperature_K
    values.update(thermal_cycle_parameters(scenario))
    return values


def thermal_cycle_parameters(scenario: Scenario) -> dict[str, Any]:
    """The thermal FMU's internal-cycle mode with the scenario's operating cycle (the one
    discretisation of every path) and its ambient as the input's start value."""
    cycle = scenario.cycle()
    values: dict[str, Any] = {INTERNAL_CYCLE: True}
    values.update({fmi: getattr(cycle, field) for fmi, field, _, _ in THERMAL_CYCLE_PARAMETERS})
    values[AMBIENT_TEMPERATURE] = scenario.ambient_K
    return values


def mechanical_parameters_fmi(scenario: Scenario) -> dict[str, Any]:
    """FMI parameter values of the mechanical FMU for a scenario."""
    opts = mechanical_options(scenario)
    values: dict[str, Any] = {name: opts[name] for name in MECHANICAL_OPTION_PARAMETERS}
    values[PRELOAD] = mechanical_rig(scenario).preload.force_N
    values[INITIAL_TEMPERATURE] = scenario.initial_temperature_K
    return values


def scenario_rig_file(scenario: Scenario) -> Path:
    """The rig file the scenario's FMUs embed: its rig, or (with ``rig_overlay``) the rig with the
    overlay applied, written once per content into ``<user cache>/rigs/``."""
    overlay = scenario.rig_overlay_path
    if overlay is None:
        return scenario.rig_path
    digest = hashlib.sha256(scenario.rig_path.read_bytes() + b"\0" + overlay.read_bytes()).hexdigest()[:16]
    target = user_cache_dir() / "rigs" / f"{scenario.rig_path.stem}+{overlay.stem}-{digest}.yaml"
    if not target.is_file():
        target.parent.mkdir(parents=True, exist_ok=True)
        part = target.with_suffix(f".{os.getpid()}.part")
        write_rig_with_overlay(scenario.rig_path, overlay, part)
        os.replace(part, target)
    return target


def check_embedded_rig(scenario: Scenario, fmu_path: Path, rig_file: Path) -> None:
    """The FMUs must embed the scenario's rig (a folder of FMUs given by hand may not)."""
    table = read_coupling_table(fmu_path)
    if table.get("rig_sha256") != file_sha256(rig_file):
        raise UserInputError(
            f"scenario '{scenario.name}': key 'rig' is '{scenario.rig}', which differs from the rig embedded in "
            f"{fmu_path}; allowed: FMUs built for this rig (ballscrew build-fmus --rig), or the default FMU folder")
