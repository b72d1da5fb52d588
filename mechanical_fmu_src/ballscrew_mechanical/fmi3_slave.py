"""FMI 3.0 co-simulation slave of the mechanical model (pythonfmu3): the front end
:func:`ballscrew_slave.guard.guarded_slave` over :class:`MechanicalAdapter` (its module documents the variables).
"""
from __future__ import annotations

from ballscrew_slave.guard import guarded_slave

from .fmu_adapter import MechanicalAdapter


class BallScrewMechanical(guarded_slave(3)):
    """Beam / Hertz-contact model of the ball-screw nut system as an FMI 3.0 co-simulation slave."""

    ADAPTER = MechanicalAdapter
    author = MechanicalAdapter.author
    description = MechanicalAdapter.description
    version = MechanicalAdapter.version
