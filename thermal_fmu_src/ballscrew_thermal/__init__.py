"""Thermal finite-element model of the ball-screw test rig (thesis chapter 4).

Public API (docs/interfaces.md): :class:`ThermalModel` (its Notes state the modelling assumptions
and the time stepping), :class:`ThermalInputs`, :func:`coupling_node_table`,
:func:`postprocess_sensor_log`.
"""
from .geometry import coupling_node_table
from .inputs import ThermalInputs
from .model import ThermalModel
from .outputs import SENSOR_NAMES
from .state import HEAT_FLOW_NAMES
from .sensors import postprocess_sensor_log

__all__ = ["HEAT_FLOW_NAMES", "SENSOR_NAMES", "ThermalInputs", "ThermalModel", "coupling_node_table",
           "postprocess_sensor_log"]
