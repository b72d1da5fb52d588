"""FMI 2.0 co-simulation slave of the mechanical model (pythonfmu): the front end only.

The model, its variables and its lifecycle are :class:`ballscrew_mechanical.fmu_adapter.MechanicalAdapter`
(see that module's docstring); :class:`ballscrew_slave.guard.GuardedSlave` registers its
variables as FMI 2 scalars (an array as one scalar per element: ``spindle.T[1]``,
``ball[1].normal_force`` ...) and owns the FMI call rules.
"""
from __future__ import annotations

from ballscrew_slave.guard import GuardedSlave

from .fmu_adapter import MechanicalAdapter


class BallScrewMechanical(GuardedSlave):
    """Beam / Hertz-contact model of the ball-screw nut system as an FMI 2.0 co-simulation slave."""

    ADAPTER = MechanicalAdapter
    author = MechanicalAdapter.author
    description = MechanicalAdapter.description
    version = MechanicalAdapter.version
