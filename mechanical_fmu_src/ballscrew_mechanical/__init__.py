"""Mechanical model of the ball-screw drive: beams, Hertzian balls, preload, friction (thesis §2.3, ch. 5, 6).

Public API (docs/interfaces.md)::

    model = MechanicalModel(rig, MechanicalOptions(...), coupling_nodes)
    res = model.solve(temperatures, axial_load_N, spindle_speed_rad_s, nut_position_m,
                      initial_temperature_K=T0, sensor_holder_temperature_K=T_holder)
"""
from .balls import NUT, SCREW
from .equilibrium import ConvergenceError
from .model import MechanicalModel
from .options import MechanicalOptions
from .results import BallResults, MechanicalResult

__all__ = [
           "NUT",
           "SCREW",
           "BallResults",
           "ConvergenceError",
           "MechanicalModel",
           "MechanicalOptions",
           "MechanicalResult",
]
