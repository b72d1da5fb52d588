"""Collects what a co-simulation run produces: sampled time series, exchanges, field frames."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ballscrew_rig.units import KELVIN_OFFSET_K

from .protocol import THERMAL_OUTPUT_NAMES, MechanicalResult, ThermalSide



@dataclass
class Recorder:
    """Samples the thermal side every ``record_every_s`` and the coupling field every ``frame_interval_s``.

    Parameters
    ----------
    record_every_s
        Sampling of ``timeseries.csv`` [s].
    frame_interval_s
        Sampling of the coupling temperatures for the GIF [s]; None records no frames.
    """

    record_every_s: float
    frame_interval_s: float | None = None
    rows: list[dict[str, float]] = field(default_factory=list)
    exchanges: list[dict[str, float]] = field(default_factory=list)
    frames: list[tuple[float, float, dict[str, np.ndarray]]] = field(default_factory=list)
    _next_record_s: float = 0.0
    _next_frame_s: float = 0.0

    def sample(self, time_s: float, thermal: ThermalSide, spindle_speed_rad_s: float,
               nut_position_m: float, nut_friction_torque_Nm: float, force: bool = False) -> None:
        """Record a row (and a frame) if ``time_s`` reached the next sampling time, or if ``force``."""
        eps = 1e-9 * max(1.0, self.record_every_s)
        if force or time_s >= self._next_record_s - eps:
            out = thermal.outputs()
            row = {"time_s": time_s, "spindle_speed_rad_s": spindle_speed_rad_s,
                   "nut_position_m": nut_position_m, "nut_friction_torque_Nm": nut_friction_torque_Nm}
            row.update({name: out.get(name, float("nan")) for name in THERMAL_OUTPUT_NAMES})
            self.rows.append(row)
            while self._next_record_s <= time_s + eps:
                self._next_record_s += self.record_every_s
        if self.frame_interval_s is not None:
            feps = 1e-9 * max(1.0, self.frame_interval_s)
            if force or time_s >= self._next_frame_s - feps:
                self.frames.append((time_s, nut_position_m, thermal.coupling_temperatures()))
                while self._next_frame_s <= time_s + feps:
                    self._next_frame_s += self.frame_interval_s

    def due(self, time_s: float) -> bool:
        """Whether :meth:`sample` at ``time_s`` would record a row or a frame (the master steps the
        thermal side up to there in one chunk)."""
        if time_s >= self._next_record_s - 1e-9 * max(1.0, self.record_every_s):
            return True
        return (self.frame_interval_s is not None
                and time_s >= self._next_frame_s - 1e-9 * max(1.0, self.frame_interval_s))

    def mark(self) -> tuple:
        """A point to go back to with :meth:`discard_since` (a rolled-back interval)."""
        return (len(self.rows), len(self.exchanges), len(self.frames), self._next_record_s, self._next_frame_s)

    def discard_since(self, mark: tuple) -> None:
        """Forget everything recorded after :meth:`mark` returned ``mark``."""
        rows, exchanges, frames, self._next_record_s, self._next_frame_s = mark
        del self.rows[rows:], self.exchanges[exchanges:], self.frames[frames:]

    def exchange(self, time_s: float, index: int, nut_position_m: float, result: MechanicalResult,
                 torque_to_thermal_Nm: float) -> None:
        """Record the mechanical state at one exchange (index 0 = cold, t = 0)."""
        self.exchanges.append({
            "exchange": index, "time_s": time_s, "nut_position_m": nut_position_m,
            "displacement_m": result.displacement_m, "sensor_displacement_m": result.sensor_displacement_m,
            "preload_force_N": result.preload_force_N,
            "mechanical_friction_torque_Nm": result.nut_friction_torque_Nm,
            "torque_to_thermal_Nm": torque_to_thermal_Nm,
            "iterations": result.iterations, "residual_N": result.residual_N})

    def timeseries_frame(self) -> pd.DataFrame:
        """The sampled series, temperatures in degC (columns ``T1_degC``...), the rest in SI."""
        df = pd.DataFrame(self.rows)
        for name in [c for c in df.columns if c.startswith("T") and c[1:].isdigit()]:
            df[name] = df[name] - KELVIN_OFFSET_K
            df = df.rename(columns={name: f"{name}_degC"})
        return df

    def exchanges_frame(self) -> pd.DataFrame:
        return pd.DataFrame(self.exchanges)
