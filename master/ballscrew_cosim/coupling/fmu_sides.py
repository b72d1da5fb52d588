"""The FMU-backed sides of the coupling protocol: the thermal and the mechanical FMU, each one
:class:`~ballscrew_cosim.fmi.backend.FmuInstance`, built for the scenario's rig and FMI version first
if missing or stale (thesis chapter 6, the co-simulation of the two models)."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ballscrew_slave.variables import (AMBIENT_TEMPERATURE, MECHANICAL_OPERATING_INPUTS, MECHANICAL_SCALAR_OUTPUTS,
                                         MECHANICAL_SOLVER_OUTPUTS)
from ballscrew_rig.friction_curve import FrictionCurve, friction_curve_speeds_rad_s

from ..fmi.backend import FmuInstance, fmu_dir_for, read_coupling_table, unpacked_dir
from ..fmi.build import build_fmus, fmu_version_info
from ..fmi.variables import (MECHANICAL_FMU, THERMAL_FMI_OUTPUTS, THERMAL_FMU, ball_variables, coupling_variables,
                             curve_variable)
from ..scenario import Scenario
from .fmu_parameters import check_embedded_rig, mechanical_parameters_fmi, scenario_rig_file, thermal_parameters_fmi
from .inprocess import ConstantTemperatureThermal
from .protocol import BALL_QUANTITIES, COUPLING_COMPONENTS, MechanicalResult, SolverFailure
from .scenario_inputs import constant_temperatures_K

MECHANICAL_RESULT_FIELDS = tuple(field for _, field, _, _ in MECHANICAL_SCALAR_OUTPUTS)
"""The ``MechanicalResult`` fields read from the mechanical FMU's real outputs, in table order."""


class FmuSide:
    """What both FMU-backed sides share: one FMU instance, its state for rollback, closing it."""

    def __init__(self, instance: FmuInstance) -> None:
        self.instance = instance

    def get_state(self) -> Any:
        return self.instance.get_state()

    def set_state(self, state: Any) -> None:
        self.instance.set_state(state)

    def release_state(self, state: Any) -> None:
        self.instance.free_state(state)

    def close(self) -> None:
        self.instance.close()


class FmuThermal(FmuSide):
    """:class:`~ballscrew_cosim.coupling.protocol.ThermalSide` over the BallScrewThermal FMU in its
    internal-cycle mode (it follows the scenario's cycle itself: ``thermal_cycle_parameters``).

    The outputs and the coupling temperatures are states of the FMU (no direct feedthrough): one
    read takes both, and they are read again only after a step, a restored state or new inputs (an
    exchange asks for the outputs twice, recorder and sensor holder, and for the temperatures once)."""

    def __init__(self, instance: FmuInstance, node_counts: dict[str, int], curve_points: int) -> None:
        super().__init__(instance)
        self._set = instance.real_setter([curve_variable("torque", curve_points), AMBIENT_TEMPERATURE])
        self._keys = list(THERMAL_FMI_OUTPUTS)
        self._get_all = instance.real_getter([THERMAL_FMI_OUTPUTS[k] for k in self._keys]
                                             + coupling_variables(node_counts))
        n = len(self._keys)
        ends = (n + np.cumsum([node_counts[c] for c in COUPLING_COMPONENTS])).tolist()
        self._slices = [(c, slice(start, end)) for c, start, end in zip(COUPLING_COMPONENTS, [n, *ends], ends)]
        self._read: tuple[dict[str, float], dict[str, np.ndarray]] | None = None

    def _values(self) -> tuple[dict[str, float], dict[str, np.ndarray]]:
        if self._read is None:
            values = self._get_all()
            values.flags.writeable = False  # handed out as views until the next step
            self._read = (dict(zip(self._keys, values[:len(self._keys)].tolist())),
                          {c: values[part] for c, part in self._slices})
        return self._read

    def set_inputs(self, nut_friction_curve: FrictionCurve, ambient_temperature_K: float) -> None:
        self._read = None
        self._set(np.append(nut_friction_curve.torques_Nm, ambient_temperature_K))

    def step(self, time_s: float, step_s: float) -> None:
        self._read = None
        self.instance.do_step(time_s, step_s)

    def set_state(self, state: Any) -> None:
        self._read = None
        super().set_state(state)

    def outputs(self) -> dict[str, float]:
        return dict(self._values()[0])

    def coupling_temperatures(self) -> dict[str, np.ndarray]:
        return dict(self._values()[1])


class FmuMechanical(FmuSide):
    """:class:`~ballscrew_cosim.coupling.protocol.MechanicalSide` over the BallScrewMechanical FMU."""

    def __init__(self, instance: FmuInstance, node_counts: dict[str, int], n_balls: int, curve_points: int) -> None:
        super().__init__(instance)
        self._set = instance.real_setter(coupling_variables(node_counts)
                                         + [fmi for fmi, _, _, _ in MECHANICAL_OPERATING_INPUTS])
        # the scalars and the friction curve in one read
        self._get_results = instance.real_getter([fmi for fmi, _, _, _ in MECHANICAL_SCALAR_OUTPUTS]
                                                 + [curve_variable("torque", curve_points)])
        self._get_solver = instance.integer_getter([fmi for fmi, _, _, _ in MECHANICAL_SOLVER_OUTPUTS])
        self._n_balls = n_balls
        self._get_balls = instance.real_getter(ball_variables(n_balls, BALL_QUANTITIES))

    def set_inputs(self, temperatures: dict[str, np.ndarray], axial_load_N: float,
                   spindle_speed_rad_s: float, nut_position_m: float, sensor_holder_temperature_K: float) -> None:
        # the order of MECHANICAL_OPERATING_INPUTS
        operating = [axial_load_N, spindle_speed_rad_s, nut_position_m, sensor_holder_temperature_K]
        values = np.concatenate([np.asarray(temperatures[c], dtype=float) for c in COUPLING_COMPONENTS]
                                + [np.array(operating, dtype=float)])
        self._set(values)

    def solve(self, balls: bool = True) -> MechanicalResult:
        results = self._get_results()
        n = len(MECHANICAL_RESULT_FIELDS)
        scalars = dict(zip(MECHANICAL_RESULT_FIELDS, results[:n].tolist()))
        iterations, status = self._get_solver()
        if status != 0:
            raise SolverFailure(f"mechanical model failed: {self.instance.log.last_error()}")
        per_ball = {}
        if balls:  # 6 x 168 outputs: read only when the master keeps them
            values = self._get_balls().reshape(len(BALL_QUANTITIES), self._n_balls)
            per_ball = {q: values[i].copy() for i, q in enumerate(BALL_QUANTITIES)}
        return MechanicalResult(**scalars, iterations=int(iterations), nut_friction_curve_Nm=results[n:],
                                balls=per_ball)


def make_fmu_sides(scenario: Scenario, fmu_dir: Path | None = None) -> tuple[Any, Any, dict[str, Any]]:
    """Both sides of a scenario on the FMUs of its FMI version (``fmu.fmi_version``: FMI 3 builds in
    ``<fmu dir>/fmi3/``), built for the scenario's rig first if missing or stale."""
    rig_file = scenario_rig_file(scenario)
    fmu_dir = Path(fmu_dir) if fmu_dir else fmu_dir_for(rig_file)
    paths = build_fmus(fmu_dir, rig_path=rig_file, fmi_version=scenario.fmu.fmi_version)
    check_embedded_rig(scenario, paths[MECHANICAL_FMU], rig_file)
    table = read_coupling_table(paths[MECHANICAL_FMU])
    counts = {c: len(table[c]) for c in COUPLING_COMPONENTS}
    nodes = {c: np.asarray(table[c], dtype=float).reshape(-1, 2) for c in COUPLING_COMPONENTS}
    curve_points = len(friction_curve_speeds_rad_s(scenario.rig_data))
    const = constant_temperatures_K(scenario)
    if const is not None:
        thermal: Any = ConstantTemperatureThermal(counts, const, scenario.initial_temperature_K)
    else:
        inst = FmuInstance(paths[THERMAL_FMU], "thermal", unpacked_dir(paths[THERMAL_FMU]))
        inst.set_parameters(thermal_parameters_fmi(scenario))
        inst.initialize(0.0, scenario.duration_s)
        thermal = FmuThermal(inst, counts, curve_points)
    mech = FmuInstance(paths[MECHANICAL_FMU], "mechanical", unpacked_dir(paths[MECHANICAL_FMU]))
    mech.set_parameters(mechanical_parameters_fmi(scenario))
    mech.initialize(0.0, scenario.duration_s)
    mechanical = FmuMechanical(mech, counts, int(table.get("balls", scenario.rig_data.balls_total)), curve_points)
    return thermal, mechanical, {"coupling_nodes": nodes,
                                 "versions": fmu_version_info(fmu_dir, scenario.fmu.fmi_version)}
