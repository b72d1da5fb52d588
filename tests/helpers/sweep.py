"""Tiny sweeps for the tests: a one-minute base scenario on the default rig, two load cases."""
from __future__ import annotations

from pathlib import Path

import yaml

BASE = {
    "name": "sweep_base",
    "description": "one minute at 500 rpm, for the sweep tests",
    "duration_s": 60,
    "ambient_degC": 20.0,
    "operating_cycle": {"travel_length_mm": 200, "max_speed_rpm": 500, "acceleration_rpm_s": 3000, "dwell_s": 0.5},
    "thermal": {"time_increment_s": 2.0, "parameters": "calibrated"},
    "coupling": {"method": "nuh"},
    "load_cases": {"axial_loads_N": [0, 3000]},
    "outputs": {"record_every_s": 10, "plots": True},
}

RESULT_COLUMNS = ["axial_load_N", "displacement_cold_um", "displacement_warm_um", "preload_cold_N",
                  "preload_warm_N", "preload_loss_N", "nut_friction_torque_Nm", "T1_degC", "T17_degC",
                  "fixed_bearing_heat_W", "energy_balance_error"]


def write_base(folder: Path) -> Path:
    from ballscrew_rig import default_rig_path

    path = folder / "base.yaml"
    path.write_text(yaml.safe_dump({**BASE, "rig": str(default_rig_path())}, sort_keys=False), encoding="utf-8")
    return path


def write_sweep(folder: Path, body: dict, name: str = "tiny") -> Path:
    """A sweep file over the tiny base scenario; ``body`` holds grid / sample / fixed / backend ..."""
    folder.mkdir(parents=True, exist_ok=True)
    write_base(folder)
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"name": name, "base": "base.yaml", **body}, sort_keys=False), encoding="utf-8")
    return path
