"""What a ``ThermalState`` of a ``ThermalSystem`` shows: sensors, heat flows, energy accounts, fields."""
from __future__ import annotations

import numpy as np

from .state import ThermalState
from .system import ThermalSystem

SENSOR_NAMES = tuple(f"T{i}" for i in range(1, 19))


def ambient_K(system: ThermalSystem, state: ThermalState) -> float:
    """The current ambient temperature [K] (the initial temperature before the first input)."""
    return state.inputs.ambient_temperature_K if state.inputs else system.initial_temperature_K


def sensor_temperatures(system: ThermalSystem, state: ThermalState) -> np.ndarray:
    """T1..T18 [K] (T11, T12 = ambient)."""
    t = system.sensor_matrix @ state.temperatures_K
    t[system.sensor_is_ambient] = ambient_K(system, state)
    return t


def stored_energy_J(system: ThermalSystem, temperatures_K: np.ndarray) -> float | np.ndarray:
    """sum(MB_i (T_i - T_initial)) [J] of one temperature vector (a float), or of every row of an
    (R, n) array of them (an (R,) array)."""
    stored = (np.asarray(temperatures_K) - system.initial_temperature_K) @ system.capacity
    return float(stored) if np.ndim(stored) == 0 else stored


def balance_rel(stored, heat_in, heat_out):
    """|stored - (heat in - heat out)| relative to the largest of heat in, |heat out|, |stored| (0 if
    all are 0); floats or arrays of them (elementwise)."""
    scale = np.maximum(np.maximum(heat_in, np.abs(heat_out)), np.abs(stored))
    rel = np.divide(np.abs(stored - (heat_in - heat_out)), scale, out=np.zeros_like(scale, dtype=float),
                    where=scale > 0)
    return float(rel) if np.ndim(rel) == 0 else rel


def outputs(system: ThermalSystem, state: ThermalState) -> dict[str, float]:
    """Virtual sensors "T1".."T18" [K], heat flows [W], energy accounts [J] (docs/interfaces.md)."""
    out = dict(zip(SENSOR_NAMES, map(float, sensor_temperatures(system, state))))
    out.update({k: float(v) for k, v in state.heat_flows_W.items()})
    stored = stored_energy_J(system, state.temperatures_K)
    heat_out = state.convective_out_J + state.sink_out_J
    out["stored_energy_J"] = stored
    out["heat_in_J"] = state.heat_in_J
    out["heat_out_J"] = heat_out
    out["energy_balance_rel"] = balance_rel(stored, state.heat_in_J, heat_out)
    return out


def network_temperatures(system: ThermalSystem, state: ThermalState) -> np.ndarray:
    """(n,) node temperatures [K] in the network's node order (bodies stacked)."""
    return state.temperatures_K[system.inv]


def contact_heat_flows_W(system: ThermalSystem, state: ThermalState) -> dict[str, float]:
    """Heat flow of every fixed contact from its first to its second surface (or ground) [W]:
    Q = alpha A (T_pin_a - T_pin_b) (thesis Eq. 44/45), positive from hot to cold."""
    amb = ambient_K(system, state)
    T = network_temperatures(system, state)
    out = {}
    for c in system.network.contacts:
        ta = float(c.a.weights @ T[c.a.nodes])
        tb = amb if c.b is None else float(c.b.weights @ T[c.b.nodes])
        out[c.name] = system.contact_conductance_W_K[c.name] * (ta - tb)
    return out
