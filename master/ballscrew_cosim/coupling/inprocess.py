"""In-process implementation of the master protocol: the model objects, called directly.

The reference against which the FMU-backed run is checked (they agree to 1e-9 relative).
"""
from __future__ import annotations

import copy
from typing import Any

import numpy as np

from ballscrew_rig import PendulumCycle, Rig
from ballscrew_rig.friction_curve import FrictionCurve

from .protocol import COUPLING_COMPONENTS, MechanicalResult

class InProcessThermal:
    """:class:`~ballscrew_cosim.coupling.protocol.ThermalSide` over a ``ballscrew_thermal.ThermalModel``:
    each :meth:`step` is one ``ThermalModel.advance`` (``simulate`` without its table) along
    ``cycle`` from the cycle time of the step (the discretisation of the calibration and of the
    thermal FMU's internal cycle)."""

    def __init__(self, model: Any, cycle: PendulumCycle) -> None:
        self._model = model
        self._cycle = cycle
        self._curve: FrictionCurve | None = None
        self._ambient_K = float("nan")

    @classmethod
    def from_parameters(cls, rig: Rig, params: Any, time_increment_s: float,
                        initial_temperature_K: float, cycle: PendulumCycle) -> "InProcessThermal":
        """Build the thermal model of ``rig`` with one parameter set (thesis Tables 4/5)."""
        from ballscrew_thermal import ThermalModel

        model = ThermalModel(rig, params, time_increment_s=time_increment_s,
                             initial_temperature_K=initial_temperature_K)
        return cls(model, cycle)

    def set_inputs(self, nut_friction_curve: FrictionCurve, ambient_temperature_K: float) -> None:
        self._curve = nut_friction_curve
        self._ambient_K = float(ambient_temperature_K)

    def step(self, time_s: float, step_s: float) -> None:
        self._model.advance(self._cycle, step_s, nut_friction_torque_Nm=self._curve,
                            ambient_temperature_K=self._ambient_K, cycle_time_offset_s=time_s)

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

    Components not named stay at the initial temperature (the cold state). Sensors and heat flows
    are not computed (NaN).
    """

    def __init__(self, node_counts: dict[str, int], temperatures_K: dict[str, float],
                 initial_temperature_K: float) -> None:
        self._temps = {k: np.full(node_counts[k], temperatures_K.get(k, initial_temperature_K), dtype=float)
                       for k in COUPLING_COMPONENTS}

    def set_inputs(self, nut_friction_curve: FrictionCurve, ambient_temperature_K: float) -> None:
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

    def __init__(self, model: Any, initial_temperature_K: float) -> None:
        self._model = model
        self._initial_K = initial_temperature_K
        self._inputs: tuple = ()

    @classmethod
    def from_options(cls, rig: Rig, options: dict[str, Any], coupling_nodes: dict[str, np.ndarray],
                     initial_temperature_K: float) -> "InProcessMechanical":
        """Build the mechanical model; ``options`` are the ``MechanicalOptions`` fields."""
        from ballscrew_mechanical import MechanicalModel, MechanicalOptions

        model = MechanicalModel(rig, MechanicalOptions(**options), coupling_nodes)
        return cls(model, initial_temperature_K)

    def set_inputs(self, temperatures: dict[str, np.ndarray], axial_load_N: float,
                   spindle_speed_rad_s: float, nut_position_m: float, sensor_holder_temperature_K: float) -> None:
        temps = {k: np.array(temperatures[k], dtype=float) for k in COUPLING_COMPONENTS}
        self._inputs = (temps, float(axial_load_N), float(spindle_speed_rad_s), float(nut_position_m),
                        float(sensor_holder_temperature_K))

    def solve(self, balls: bool = True) -> MechanicalResult:
        temps, load, speed, position, holder_K = self._inputs
        res = self._model.solve(temps, load, speed, position, initial_temperature_K=self._initial_K,
                                sensor_holder_temperature_K=holder_K)
        return result_from_model(res, balls)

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


def result_from_model(res: Any, balls: bool = True) -> MechanicalResult:
    """Copy a model result into the master's :class:`MechanicalResult` (``balls`` False: without
    the per-ball values, which an exchange does not record)."""
    balls = res.balls if balls else {}
    if not isinstance(balls, dict):
        balls = {k: getattr(balls, k) for k in dir(balls) if not k.startswith("_")
                 and isinstance(getattr(balls, k), (np.ndarray, list, tuple))}
    return MechanicalResult(
        displacement_m=float(res.displacement_m),
        preload_force_N=float(res.preload_force_N),
        nut_friction_torque_Nm=float(res.nut_friction_torque_Nm),
        iterations=int(res.iterations),
        residual_N=float(res.residual_N),
        nut_friction_curve_Nm=np.array(res.nut_friction_curve_Nm, dtype=float),
        sensor_displacement_m=float(res.sensor_displacement_m),
        spindle_windup_m=float(res.spindle_windup_m),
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
    from ballscrew_mechanical.fmu_adapter import capture_model_state

    return capture_model_state(model)


def _restore(model: Any, state: Any) -> None:
    if not hasattr(model, "_configs"):
        if state is not None:
            model.__dict__.update(copy.deepcopy(state))
        return
    from ballscrew_mechanical.fmu_adapter import restore_model_state

    restore_model_state(model, state)
