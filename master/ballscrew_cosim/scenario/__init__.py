"""Scenario files: one YAML file says everything about a run, validated once into typed objects.

:mod:`.sections` holds the file's sections, :mod:`.limits` the bounds of its values, :mod:`.model`
the scenario itself and how it is read, :mod:`.changes` the dotted keys of its changes.
"""
from .limits import (MAX_DURATION_S, MAX_GIF_FRAMES, MAX_INITIAL_TEMPERATURE_DEGC, MAX_LOAD_CASES, MAX_LOAD_N,
                     MAX_RECORDS, MAX_THERMAL_INCREMENTS, MIN_TEMPERATURE_DEGC, MIN_TIME_INCREMENT_S,
                     SCENARIO_NAME_ALLOWED, THERMAL_MODEL_MAX_K)
from .model import (InputFileWithRig, Scenario, check_before_run, check_travel, load_scenario, read_input_file,
                    scenario_from_dict, with_changes)
from .sections import (AdaptiveSettings, CouplingAlgorithmName, CouplingSettings, FmuSettings, FrictionSettings,
                       GifSettings, IterationSettings, LoadCases, MappingSettings, MechanicsSettings, OperatingCycle,
                       OutputSettings, ThermalSettings, UncertaintySettings)

__all__ = [
    "MAX_DURATION_S", "MAX_GIF_FRAMES", "MAX_INITIAL_TEMPERATURE_DEGC", "MAX_LOAD_CASES", "MAX_LOAD_N", "MAX_RECORDS",
    "MAX_THERMAL_INCREMENTS", "MIN_TEMPERATURE_DEGC", "MIN_TIME_INCREMENT_S", "SCENARIO_NAME_ALLOWED",
    "THERMAL_MODEL_MAX_K", "AdaptiveSettings", "CouplingAlgorithmName", "CouplingSettings", "FmuSettings",
    "FrictionSettings", "GifSettings", "InputFileWithRig", "IterationSettings", "LoadCases", "MappingSettings",
    "MechanicsSettings", "OperatingCycle", "OutputSettings", "Scenario", "ThermalSettings", "UncertaintySettings",
    "check_before_run", "check_travel", "load_scenario", "read_input_file", "scenario_from_dict", "with_changes",
]
