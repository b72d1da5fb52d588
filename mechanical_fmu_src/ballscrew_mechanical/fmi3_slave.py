"""FMI 3.0 co-simulation slave of the mechanical model (pythonfmu3): the front end only.

The model, its variables and its lifecycle are :class:`ballscrew_mechanical.fmu_adapter.MechanicalAdapter`
(see that module's docstring), the same as behind the FMI 2.0 slave (``fmi2_slave``);
:class:`ballscrew_slave.guard_fmi3.GuardedSlave3` registers its variables (an array as one Float64
with a fixed dimension: ``spindle.T``, ``ball.normal_force`` ...) and owns the FMI call rules.
"""
from __future__ import annotations

from ballscrew_slave.guard_fmi3 import GuardedSlave3

from .fmu_adapter import MechanicalAdapter


class BallScrewMechanical(GuardedSlave3):
    """Beam / Hertz-contact model of the ball-screw nut system as an FMI 3.0 co-simulation slave."""

    ADAPTER = MechanicalAdapter
    author = MechanicalAdapter.author
    description = MechanicalAdapter.description
    version = MechanicalAdapter.version
