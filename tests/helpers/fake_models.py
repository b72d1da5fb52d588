"""Tiny stand-ins that keep the contract of docs/interfaces.md (for plumbing tests only).

They are not physics: a lumped heat balance and a linear spring. They let the master, the
recorder, the plots and the file outputs be tested without the real model packages.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from ballscrew_rig.cycle import split_increments

N_NODES = {"spindle": 24, "nut": 6, "counternut": 6}


def fake_coupling_node_table(rig=None) -> dict[str, np.ndarray]:
    tables = {}
    for key, n in N_NODES.items():
        z = np.linspace(0.0, 1.5, n) if key == "spindle" else np.linspace(-0.04, 0.04, n)
        tables[key] = np.column_stack([z, np.full(n, 0.02)])
    return tables


@dataclass
class FakeThermalInputs:
    spindle_speed_rad_s: float
    nut_position_m: float
    nut_friction_torque_Nm: float
    ambient_temperature_K: float


class FakeThermalModel:
    """Lumped: nut and spindle nodes heat up with torque * |speed|, lose heat to ambient."""

    def __init__(self, rig=None, params=None, time_increment_s=1.0, initial_temperature_K=293.15):
        self.time_s = 0.0
        self.time_increment_s = time_increment_s
        self.simulate_calls = []
        self._T = {k: np.full(n, initial_temperature_K) for k, n in N_NODES.items()}
        self._heat_in = 0.0
        self._q = 0.0

    def step(self, dt_s, inputs):
        if not dt_s > 0:
            raise ValueError("dt must be > 0")
        q = inputs.nut_friction_torque_Nm * abs(inputs.spindle_speed_rad_s)
        self._q = q
        for k, T in self._T.items():
            gain = {"spindle": 2e-5, "nut": 1e-4, "counternut": 8e-5}[k]
            ramp = np.linspace(1.0, 1.3, T.size)
            T += dt_s * (gain * q * ramp - 1e-4 * (T - inputs.ambient_temperature_K))
        self._heat_in += q * dt_s
        self.time_s += dt_s

    def simulate(self, cycle, duration_s, nut_friction_torque_Nm=0.0, ambient_temperature_K=293.15,
                 record_every_s=60.0, cycle_time_offset_s=0.0):
        """As ``ThermalModel.simulate`` (no records kept): increments of ``time_increment_s`` from the
        offset, each at the cycle's mean |speed| over it and the curve's torque there."""
        t, end = float(cycle_time_offset_s), float(cycle_time_offset_s) + float(duration_s)
        for h in split_increments(duration_s, self.time_increment_s):
            speed = (cycle.angle_travelled(t + h) - cycle.angle_travelled(t)) / h
            torque = nut_friction_torque_Nm.torque_Nm_at(speed)
            self.step(h, FakeThermalInputs(speed, cycle.nut_position(t + 0.5 * h), torque, ambient_temperature_K))
            self.simulate_calls.append((t, h, torque))
            t += h
        assert abs(t - end) < 1e-6

    def advance(self, cycle, duration_s, nut_friction_torque_Nm=0.0, ambient_temperature_K=293.15,
                cycle_time_offset_s=0.0):
        """As ``ThermalModel.advance``: :meth:`simulate` with one record (none kept here)."""
        self.simulate(cycle, duration_s, nut_friction_torque_Nm, ambient_temperature_K, duration_s,
                      cycle_time_offset_s)

    def outputs(self):
        out = {f"T{i}": float(self._T["nut"][i % 6] + 0.01 * i) for i in range(1, 19)}
        out.update(fixed_bearing_heat_W=1.0, loose_bearing_heat_W=0.5, nut_screw_heat_W=self._q,
                   convective_loss_W=0.2, sink_loss_W=0.1, stored_energy_J=self._heat_in * 0.9,
                   heat_in_J=self._heat_in, heat_out_J=self._heat_in * 0.1, energy_balance_rel=1e-12)
        return out

    def coupling_temperatures(self):
        return {k: v.copy() for k, v in self._T.items()}

    def get_state(self):
        return copy.deepcopy((self.time_s, self._T, self._heat_in, self._q, len(self.simulate_calls)))

    def set_state(self, state):
        self.time_s, self._T, self._heat_in, self._q, calls = copy.deepcopy(state)
        del self.simulate_calls[calls:]


@dataclass
class FakeMechanicalOptions:
    mapping: str = "weighted_mean_v2"
    minimum_nodes: int = 30
    friction_model: str = "stribeck_table"
    friction_parameters: str = "literature"
    load_job: str = "static_implicit"
    load_steps: int = 5
    friction_scaling: str = "none"


@dataclass
class FakeResult:
    displacement_m: float
    preload_force_N: float
    nut_friction_torque_Nm: float
    nut_friction_curve_Nm: np.ndarray
    sensor_displacement_m: float
    spindle_windup_m: float
    friction_components: dict
    balls: dict
    iterations: int
    residual_N: float


class FakeMechanicalModel:
    """Linear spring: displacement from load and from nut-minus-spindle mean temperature; the sensor
    reads the displacement less 0.5 um/K of its holder above the initial temperature; the wind-up
    is 0.2 nm/N. The friction
    curve is the shipped rig's measured table, scaled by preload / 2000 N unless ``friction_scaling``
    is ``none`` (and ``friction_model`` ``stribeck_table``)."""

    def __init__(self, rig=None, options=None, coupling_nodes=None):
        from ballscrew_rig import default_rig_path, load_rig
        from ballscrew_rig.friction_curve import FrictionCurve

        self.options = options or FakeMechanicalOptions()
        self.nodes = coupling_nodes
        self.measured = FrictionCurve.measured(rig or load_rig(default_rig_path()))

    def solve(self, temperatures, axial_load_N, spindle_speed_rad_s, nut_position_m,
              initial_temperature_K=293.15, sensor_holder_temperature_K=293.15):
        if temperatures is None:
            dT = 0.0
        else:
            dT = float(np.mean(temperatures["nut"]) - np.mean(temperatures["spindle"]))
        disp = 2e-9 * axial_load_N + 1.5e-6 * dT + 1e-9 * nut_position_m
        sensor = disp - 0.5e-6 * (sensor_holder_temperature_K - initial_temperature_K)
        preload = 2000.0 + 150.0 * dT - 0.1 * axial_load_N
        fixed = self.options.friction_model == "stribeck_table" and self.options.friction_scaling == "none"
        curve = self.measured.torques_Nm * (1.0 if fixed else preload / 2000.0)
        n = 12
        x = np.linspace(-0.05, 0.05, n)
        p = 1e9 * (1 + 0.01 * dT) * np.linspace(1.0, 0.8, n)
        balls = {"normal_force_N": np.full(n, preload / n), "contact_angle_rad": np.full(n, 0.78),
                 "max_pressure_Pa": p, "semi_axis_a_m": np.full(n, 1e-3), "semi_axis_b_m": np.full(n, 2e-4),
                 "axial_position_m": x + nut_position_m}
        torque = float(np.interp(abs(spindle_speed_rad_s), self.measured.speeds_rad_s, curve))
        windup = 0.2e-9 * axial_load_N
        return FakeResult(disp, preload, torque, curve, sensor, windup, {"total": torque}, balls, 3, 1e-9)
