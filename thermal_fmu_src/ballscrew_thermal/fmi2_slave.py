"""FMI 2.0 co-simulation slave of the thermal model (pythonfmu): the front end
:class:`ballscrew_slave.guard.GuardedSlave` over :class:`~ballscrew_thermal.fmu_adapter.ThermalAdapter`
(the variables, the two modes and the robustness rules are documented in
:mod:`ballscrew_thermal.fmu_adapter`)."""
from __future__ import annotations

from ballscrew_slave.guard import GuardedSlave

from .fmu_adapter import ThermalAdapter


class BallScrewThermal(GuardedSlave):
    """Thermal FE model of the ball-screw test rig as an FMI 2.0 co-simulation slave."""

    ADAPTER = ThermalAdapter
    author = ThermalAdapter.author
    description = ThermalAdapter.description
    version = ThermalAdapter.version
