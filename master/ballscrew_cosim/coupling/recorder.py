"""Collects what a co-simulation run produces: sampled time series, exchanges, field frames."""
from __future__ import annotations

import tempfile
from contextvars import ContextVar
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np
import pandas as pd

from ballscrew_rig.units import KELVIN_OFFSET_K

from .protocol import THERMAL_OUTPUT_NAMES, MechanicalResult, ThermalSide

FRAME_SPOOL_DIR: ContextVar[Path | None] = ContextVar("FRAME_SPOOL_DIR", default=None)
"""Folder of the frames' spool file (``ballscrew run``: its staging folder, on the disk of the
results; None: the system's temporary folder, which may be a RAM disk)."""


class FrameStore:
    """The GIF frames ``(time_s, nut_position_m, coupling temperatures)`` in an unnamed temporary file.

    Memory stays bounded however many frames a run records (in memory a frame of the reference
    rig's coupling field cost megabytes: a 3 h run at 1 s frames needed tens of GB). Records have
    the fixed layout of the first frame; :meth:`truncate` forgets a rolled-back interval.
    """

    def __init__(self) -> None:
        self._file = None
        self._layout: list[tuple[str, int]] = []
        self._count = 0

    def _record_bytes(self) -> int:
        return 8 * (2 + sum(n for _, n in self._layout))

    def append(self, frame: tuple[float, float, dict[str, np.ndarray]]) -> None:
        """Append ``(time_s, nut_position_m, coupling temperatures)`` (as to a list)."""
        time_s, nut_position_m, temperatures = frame
        arrays = {k: np.ravel(np.asarray(v, dtype=np.float64)) for k, v in temperatures.items()}
        if self._file is None:
            self._layout = [(k, a.size) for k, a in arrays.items()]
            self._file = tempfile.TemporaryFile(dir=FRAME_SPOOL_DIR.get())
        if [(k, a.size) for k, a in arrays.items()] != self._layout:
            raise ValueError(f"frame at t = {time_s:g} s has a coupling field of another layout than the first")
        self._file.seek(self._count * self._record_bytes())
        self._file.write(np.concatenate([[time_s, nut_position_m], *arrays.values()]).tobytes())
        self._count += 1

    def truncate(self, count: int) -> None:
        """Keep the first ``count`` frames."""
        self._count = min(self._count, count)
        if self._file is not None:
            self._file.truncate(self._count * self._record_bytes())

    def __len__(self) -> int:
        return self._count

    def __iter__(self) -> Iterator[tuple[float, float, dict[str, np.ndarray]]]:
        """The frames one at a time, read from the file."""
        size = self._record_bytes()
        for i in range(self._count):
            self._file.seek(i * size)
            values = np.frombuffer(self._file.read(size), dtype=np.float64)
            temps, at = {}, 2
            for key, n in self._layout:
                temps[key], at = values[at:at + n], at + n
            yield float(values[0]), float(values[1]), temps

    def close(self) -> None:
        if self._file is not None:
            self._file.close()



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
    frames: FrameStore = field(default_factory=FrameStore)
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
        del self.rows[rows:], self.exchanges[exchanges:]
        self.frames.truncate(frames)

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
