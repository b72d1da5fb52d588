"""FMI 3.0 co-simulation slave of the thermal model (pythonfmu3): the front end
:class:`ballscrew_slave.guard_fmi3.GuardedSlave3` over :class:`~ballscrew_thermal.fmu_adapter.ThermalAdapter`
(the variables, the two modes and the robustness rules are documented in
:mod:`ballscrew_thermal.fmu_adapter`; the coupling temperatures and the friction curve are Float64
arrays here)."""
from __future__ import annotations

from ballscrew_slave.guard_fmi3 import GuardedSlave3

from .fmu_adapter import ThermalAdapter


class BallScrewThermal(GuardedSlave3):
    """Thermal FE model of the ball-screw test rig as an FMI 3.0 co-simulation slave."""

    ADAPTER = ThermalAdapter
    author = ThermalAdapter.author
    description = ThermalAdapter.description
    version = ThermalAdapter.version
