"""The names every package shares, defined once: sensors, coupling components, the thermal
parameters, and the choices of the models and the master (mapping, friction source and parameters,
load job, thermal parameter set, backend, spacing, FMI version).

Each choice is one ``Literal``; code that needs the values as a tuple reads them with
``typing.get_args`` (the scenario schema, ``MechanicalOptions`` and the mechanical FMU's String
parameters all use these, so they cannot drift apart).
"""
from __future__ import annotations

from typing import Literal, get_args

SensorName = Literal["T1", "T2", "T3", "T4", "T5", "T6", "T7", "T8", "T9", "T10", "T11", "T12", "T13", "T14",
                     "T15", "T16", "T17", "T18"]
"""The rig's temperature sensors (thesis Fig. 32; rig file ``sensors``)."""
SENSOR_NAMES: tuple[str, ...] = get_args(SensorName)
AMBIENT_SENSORS = ("T11", "T12")
"""The sensors that measure the ambient air (thesis §3.2)."""
SENSOR_GROUPS = (
    ("nuts and socket", ("T1", "T2", "T3", "T4", "T9", "T10")),
    ("tables", ("T5", "T6", "T7", "T8")),
    ("bearing supports", ("T13", "T14", "T15", "T16")),
    ("spindle surface and ambient", ("T17", "T18", "T11", "T12")),
)
"""The sensors by where they sit (thesis §3.2, Fig. 21): the panels of the sensor plots, so no colour repeats."""

CouplingComponent = Literal["spindle", "nut", "counternut"]
"""Components with coupling nodes, in FMI variable order (``spindle.T[i]``, ``nut.T[i]``, ``counternut.T[i]``)."""
COUPLING_COMPONENTS: tuple[str, ...] = get_args(CouplingComponent)

MappingMethod = Literal["interpolation", "node_average", "weighted_mean", "weighted_mean_v2"]
"""Thermal nodes -> mechanical elements (thesis §6.3)."""
FrictionModel = Literal["stribeck_table", "steinert", "olaru"]
"""Source of the nut friction torque: the rig's measured Stribeck table, Steinert or Olaru (thesis §2.3.2)."""
FrictionScaling = Literal["none", "steinert", "olaru"]
"""Load dependence applied to the measured Stribeck curve: none, or the curve times the
ratio of a friction model's torque at the current contact state to its torque at the state the
curve was measured in (no external load, cold preload)."""
FrictionParameters = Literal["literature", "adjusted"]
"""Tables 8/9 values or the thesis' adjusted ones (§5)."""
LoadJob = Literal["static_explicit", "static_implicit"]
"""External-load job of thesis Fig. 10."""
FmiVersion = Literal[2, 3]
"""FMI version of the FMUs: 2 (FMI 2.0 co-simulation, the default) or 3 (FMI 3.0
co-simulation with Float64 arrays). ``ballscrew build-fmus --fmi-version``, ``ballscrew run
--fmi-version``, scenario key ``fmu.fmi_version``."""
FMI_VERSIONS: tuple[int, ...] = get_args(FmiVersion)

ThermalParameterName = Literal[
    "fix_bearing_factor", "loose_bearing_factor", "nut_screw_factor", "internal_conduction",
    "alpha_bearings_spindle_W_m2K", "alpha_bearings_supports_W_m2K", "alpha_sink_W_m2K",
    "alpha_nut_screw_W_m2K", "alpha_nut_counternut_W_m2K", "alpha_nut_socket_W_m2K", "alpha_socket_support_W_m2K"]
"""The thermal model's eleven parameters (thesis Tables 4 and 5), as fields of the rig's
``ThermalParameterSet`` and keys of a scenario's ``thermal.parameter_overrides``."""
THERMAL_PARAMETER_NAMES: tuple[str, ...] = get_args(ThermalParameterName)

ThermalParameterSetName = Literal["calibrated", "literature"]
"""A parameter set of the rig file: the thesis' calibrated values (Tables 6, 7) or the literature ones."""
THERMAL_PARAMETER_SETS: tuple[str, ...] = get_args(ThermalParameterSetName)

Backend = Literal["fmu", "inprocess"]
"""How the master runs the models: the FMUs through FMPy, or the model objects in the same process."""
BACKENDS: tuple[str, ...] = get_args(Backend)
DEFAULT_BACKEND: Backend = "fmu"
"""The backend of a run when none is named (``simulate``, ``ballscrew run``, a regress suite): the
FMUs, the product this tool ships and what a co-simulation with other tools runs."""

Spacing = Literal["linear", "log"]
"""Spacing of a generated range of values (sweep axes, calibration search scales)."""
SPACINGS: tuple[str, ...] = get_args(Spacing)

CouplingAlgorithmName = Literal["nuh", "uh", "iterative", "adaptive"]
"""The master's coupling algorithm: NUH (one exchange, thesis §6.4.2), UH (fixed exchange steps,
§6.4.3), iterative (each exchange repeated from saved FMU states until it converges) or adaptive
(error-controlled exchange steps)."""
COUPLING_ALGORITHMS: tuple[str, ...] = get_args(CouplingAlgorithmName)
