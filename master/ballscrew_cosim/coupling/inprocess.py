"""In-process implementation of the master protocol: the model objects, called directly.

The reference against which the FMU-backed run is checked (they agree to 1e-9 relative).
"""
from __future__ import annotations

import copy
from typing import Any

import numpy as np

from ballscrew_rig import Rig

from .protocol import COUPLING_COMPONENTS, MechanicalResult

_THERMAL_INPUT_FIELDS = ("spindle_speed_rad_s", "nut_position_m", "nut_friction_torque_Nm",
                         "ambient_temperature_K")


class InProcessThermal:
    """:class:`~ballscrew_cosim.coupling.protocol.ThermalSide` over a ``ballscrew_thermal.ThermalModel``."""

    def __init__(self, model: Any, inputs_type: type) -> None:
        self._model = model
        self._inputs_type = inputs_type
        self._inputs: Any = None

    @classmethod
    def from_parameters(cls, rig: Rig, params: Any, time_increment_s: float,
                        initial_temperature_K: float) -> "InProcessThermal":
        """Build the thermal model of ``rig`` with one parameter set (thesis Tables 4/5)."""
        from ballscrew_thermal import ThermalInputs, ThermalModel

        model = ThermalModel(rig, params, time_increment_s=time_increment_s,
                             initial_temperature_K=initial_temperature_K)
        return cls(model, ThermalInputs)

    def set_inputs(self, spindle_speed_rad_s: float, nut_position_m: float,
                   nut_friction_torque_Nm: float, ambient_temperature_K: float) -> None:
        self._inputs = self._inputs_type(spindle_speed_rad_s, nut_position_m, nut_friction_torque_Nm,
                                         ambient_temperature_K)

    def step(self, time_s: float, step_s: float) -> None:
        self._model.step(step_s, self._inputs)

    def outputs(self) -> dict[str, float]:
        return {k: float(v) for k, v in self._model.outputs().items()}

    def coupling_temperatures(self) -> dict[str, np.ndarray]:
        temps = self._model.coupling_temperatures()
        return {k: np.array(temps[k], dtype=float) for k in COUPLING_COMPONENTS}

    def get_state(self) -> Any:
        return copy.deepcopy(self._model.get_state())

    def set_state(self, state: Any) -> None:
        self._model.set_state(copy.deepcopy(state))

    def release_state(self, state: Any) -> None:
        pass

    def close(self) -> None:
        self._model = None


class ConstantTemperatureThermal:
    """The thermal model replaced by constant component temperatures (thesis §6.2).

    Components not named stay at ambient temperature, so their elements stay at the initial
    temperature. Sensors and heat flows are not computed (NaN).
    """

    def __init__(self, node_counts: dict[str, int], temperatures_K: dict[str, float],
                 ambient_temperature_K: float) -> None:
        self._temps = {k: np.full(node_counts[k], temperatures_K.get(k, ambient_temperature_K), dtype=float)
                       for k in COUPLING_COMPONENTS}

    def set_inputs(self, spindle_speed_rad_s: float, nut_position_m: float,
                   nut_friction_torque_Nm: float, ambient_temperature_K: float) -> None:
        pass

    def step(self, time_s: float, step_s: float) -> None:
        pass

    def outputs(self) -> dict[str, float]:
        from .protocol import THERMAL_OUTPUT_NAMES

        return {k: float("nan") for k in THERMAL_OUTPUT_NAMES}

    def coupling_temperatures(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self._temps.items()}

    def get_state(self) -> Any:
        return None

    def set_state(self, state: Any) -> None:
        pass

    def release_state(self, state: Any) -> None:
        pass

    def close(self) -> None:
        pass


class InProcessMechanical:
    """:class:`~ballscrew_cosim.coupling.protocol.MechanicalSide` over a ``ballscrew_mechanical.MechanicalModel``."""

    def __init__(self, model: Any, ambient_temperature_K: float, initial_temperature_K: float) -> None:
        self._model = model
        self._ambient_K = ambient_temperature_K
        self._initial_K = initial_temperature_K
        self._inputs: tuple = ()

    @classmethod
    def from_options(cls, rig: Rig, options: dict[str, Any], coupling_nodes: dict[str, np.ndarray],
                     ambient_temperature_K: float, initial_temperature_K: float) -> "InProcessMechanical":
        """Build the mechanical model; ``options`` are the ``MechanicalOptions`` fields."""
        from ballscrew_mechanical import MechanicalModel, MechanicalOptions

        model = MechanicalModel(rig, MechanicalOptions(**options), coupling_nodes)
        return cls(model, ambient_temperature_K, initial_temperature_K)

    def set_inputs(self, temperatures: dict[str, np.ndarray], axial_load_N: float,
                   spindle_speed_rad_s: float, nut_position_m: float) -> None:
        temps = {k: np.array(temperatures[k], dtype=float) for k in COUPLING_COMPONENTS}
        self._inputs = (temps, float(axial_load_N), float(spindle_speed_rad_s), float(nut_position_m))

    def solve(self, balls: bool = True) -> MechanicalResult:
        temps, load, speed, position = self._inputs
        res = self._model.solve(temps, load, speed, position, self._ambient_K,
                                initial_temperature_K=self._initial_K)
        result = result_from_model(res)
        if not balls:
            result.balls = {}
        return result

    def get_state(self) -> Any:
        """The inputs and what the model keeps between solves (its warm-start vectors): the next
        solve after :meth:`set_state` is bit for bit the one after this call."""
        return {"inputs": copy.deepcopy(self._inputs), "model": _capture(self._model)}

    def set_state(self, state: Any) -> None:
        self._inputs = copy.deepcopy(state["inputs"])
        _restore(self._model, state["model"])

    def release_state(self, state: Any) -> None:
        pass

    def close(self) -> None:
        self._model = None


def result_from_model(res: Any) -> MechanicalResult:
    """Copy a model result into the master's :class:`MechanicalResult`."""
    balls = res.balls
    if not isinstance(balls, dict):
        balls = {k: getattr(balls, k) for k in dir(balls) if not k.startswith("_")
                 and isinstance(getattr(balls, k), (np.ndarray, list, tuple))}
    return MechanicalResult(
        displacement_m=float(res.displacement_m),
        preload_force_N=float(res.preload_force_N),
        nut_friction_torque_Nm=float(res.nut_friction_torque_Nm),
        iterations=int(res.iterations),
        residual_N=float(res.residual_N),
        balls={k: screw_contact(v) for k, v in balls.items()},
    )


def screw_contact(values: Any) -> np.ndarray:
    """Per-ball values of the ball-screw groove contact (column 0 of an (n, 2) array; thesis Fig. 50).

    The normal force is the same on both contacts (quasi-static ball); the pressure and the
    semi-axes of the screw contact are the ones the thesis plots.
    """
    arr = np.array(values, dtype=float)
    return arr[:, 0].copy() if arr.ndim == 2 else arr.ravel()


def _capture(model: Any) -> Any:
    if not hasattr(model, "_configs"):  # a test double without warm starts
        return copy.deepcopy(getattr(model, "__dict__", None))
    from ballscrew_mechanical.fmi2_slave import capture_model_state

    return capture_model_state(model)


def _restore(model: Any, state: Any) -> None:
    if not hasattr(model, "_configs"):
        if state is not None:
            model.__dict__.update(copy.deepcopy(state))
        return
    from ballscrew_mechanical.fmi2_slave import restore_model_state

    restore_model_state(model, state)
