"""Shared description of the WZL ball-screw test rig and its operation.

Both model packages (``ballscrew_thermal``, ``ballscrew_mechanical``) and the master read the
rig through this package, so they agree on every number. It depends on pydantic and PyYAML only.
"""
from .cycle import PendulumCycle
from .rig import Rig, default_rig_path, load_rig
from .rig_thermal import ThermalParameterSet
from .safe_yaml import UserInputError, load_yaml_mapping

__all__ = ["PendulumCycle", "Rig", "ThermalParameterSet", "UserInputError", "default_rig_path",
           "load_rig", "load_yaml_mapping"]
