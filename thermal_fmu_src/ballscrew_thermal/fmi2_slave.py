"""FMI 2.0 co-simulation slave of the thermal model (pythonfmu): the front end
:func:`ballscrew_slave.guard.guarded_slave` over :class:`ThermalAdapter` (its module documents the variables).
"""
from __future__ import annotations

from ballscrew_slave.guard import guarded_slave

from .fmu_adapter import ThermalAdapter


class BallScrewThermal(guarded_slave(2)):
    """Thermal FE model of the ball-screw test rig as an FMI 2.0 co-simulation slave."""

    ADAPTER = ThermalAdapter
    author = ThermalAdapter.author
    description = ThermalAdapter.description
    version = ThermalAdapter.version
