"""The names every package shares, defined once: sensors, coupling components and the choices of
the mechanical model (mapping, friction source and parameters, load job).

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

COUPLING_COMPONENTS = ("spindle", "nut", "counternut")
"""Components with coupling nodes, in FMI variable order (``spindle.T[i]``, ``nut.T[i]``, ``counternut.T[i]``)."""

MappingMethod = Literal["interpolation", "node_average", "weighted_mean", "weighted_mean_v2"]
"""Thermal nodes -> mechanical elements (thesis §6.3)."""
FrictionModel = Literal["stribeck_table", "steinert", "olaru"]
"""Source of the nut friction torque: the rig's measured Stribeck table, Steinert or Olaru (thesis §2.3.2)."""
FrictionScaling = Literal["none", "steinert", "olaru"]
"""Load dependence applied to the measured Stribeck curve (issue 11): none, or the curve times the
ratio of a friction model's torque at the current contact state to its torque at the state the
curve was measured in (no external load, cold preload)."""
FrictionParameters = Literal["literature", "adjusted"]
"""Tables 8/9 values or the thesis' adjusted ones (§5)."""
LoadJob = Literal["static_explicit", "static_implicit"]
"""External-load job of thesis Fig. 10."""
FmiVersion = Literal[2, 3]
"""FMI version of the FMUs (issue 14): 2 (FMI 2.0 co-simulation, the default) or 3 (FMI 3.0
co-simulation with Float64 arrays). ``ballscrew build-fmus --fmi-version``, ``ballscrew run
--fmi-version``, scenario key ``fmu.fmi_version``."""
FMI_VERSIONS: tuple[int, ...] = get_args(FmiVersion)
