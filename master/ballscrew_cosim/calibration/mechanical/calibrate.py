"""``ballscrew calibrate`` with a ``stage: mechanical`` file: the fit (:mod:`.fit`) of a cold load
test and its outputs: ``result.json``, ``fit_table.csv`` (load, measured, model at the rig and at the
calibrated values, residual), ``fit.png`` and ``rig_overlay.yaml`` (the calibrated values with their
source; ``load_rig(rig, overlay=...)`` reads it). Also the twin load test of known rig values.
"""
from __future__ import annotations

import datetime
import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
from ballscrew_rig.overlay import get_value, write_overlay
from ballscrew_rig.rig import Rig, load_rig, strip_sources
from ballscrew_rig.safe_yaml import load_yaml_mapping
from ballscrew_rig.units import KELVIN_OFFSET_K
from ballscrew_rig.validation import validate_or_raise

from .config import (
    STIFFNESS_KEYS,
    MechanicalCalibrationFile,
    load_mechanical_calibration,
)
from .fit import FitResult, MechanicalProblem, fit
from .result_file import file_sha256


def calibrate_mechanical(cal: MechanicalCalibrationFile, out_dir: Path | None = None, report_outputs: bool = True,
                         log: Callable[[str], None] = print) -> dict:
    """Run one mechanical calibration stage (module docstring; the fit: :mod:`.fit`)."""
    t0 = time.perf_counter()
    out = Path(out_dir) if out_dir is not None else cal.output_path()
    out.mkdir(parents=True, exist_ok=True)
    p = MechanicalProblem.from_file(cal)
    x_rig = p.rig_values
    p.check_range(x_rig, str(cal.data_path()))
    sensor = p.rig_at(x_rig).displacement_sensor.mount
    positions = ", ".join(f"{z * 1000:.1f}" for z in np.unique(p.positions_m))
    log(f"mechanical calibration '{cal.name}': {len(p.names)} parameters {p.names}, {len(p.loads_N)} load points, "
        f"{cal.fit.starts} starts; the model reads the rig's displacement sensor (mount {sensor}), cold, test nut "
        f"at {positions} mm")
    held = held_values(cal, p)
    log("held at the rig's values: " + "; ".join(f"{k} = {v['value']:.6g} ({v['source']})" for k, v in held.items()))
    f = fit(p, cal.fit, log=log)
    id_ = f.ident
    log(id_.statement)
    today = datetime.date.today().isoformat()
    result = {
        "name": cal.name, "stage": "mechanical", "sensor": sensor, "data": cal.data_path().name,
        "data_sha256": file_sha256(cal.data_path()), "rig": cal.rig_path.name, "rig_sha256": file_sha256(cal.rig_path),
        "nut_positions_m": sorted({float(z) for z in p.positions_m}),
        "held_at_rig_values": held,
        "date": today, "parameters": p.names, "load_points": len(p.loads_N),
        "rig_values": {n: float(v) for n, v in zip(p.names, x_rig)},
        "calibrated_values": {n: float(v) for n, v in zip(p.names, f.values)},
        "standard_errors": {n: _finite_or_none(v) for n, v in zip(p.names, id_.standard_errors)},
        "targets": p.targets, "cost_final": f.cost_um2,
        "rms_residual_um": float(np.sqrt(np.mean(f.residuals_um ** 2))),
        "residual_variance_um2": id_.residual_variance_um2,
        "singular_values_um_per_100pct": [float(v) for v in id_.singular_values],
        "condition_number": _finite_or_none(id_.condition_number),
        "correlation": [[float(c) for c in row] for row in id_.correlation],
        "jacobian_um_per_unit": [[float(c) for c in row] for row in id_.jacobian],
        "not_separable": [{"a": a, "b": b, "correlation": c} for a, b, c in id_.not_separable],
        "identifiability": id_.statement, "starts": f.starts, "evaluations": f.evaluations,
        "failed_evaluations": p.failures,
    }
    if report_outputs:
        result.update(write_outputs(cal, p, f, out, today=today))
    result["wall_s"] = time.perf_counter() - t0
    # the file names its own folder's files by name, so the folder can move (it ships in scenarios/)
    on_disk = {k: (Path(v).name if k in ("fit_table", "rig_overlay") else [Path(x).name for x in v] if k == "plots"
                   else v) for k, v in result.items()}
    (out / "result.json").write_text(json.dumps(on_disk, indent=2, allow_nan=False), encoding="utf-8")
    result["result_json"] = str(out / "result.json")
    return result


def held_values(cal: MechanicalCalibrationFile, p: MechanicalProblem) -> dict[str, dict]:
    """The stiffness-like rig values (:data:`STIFFNESS_KEYS`) this calibration does not fit, with
    their rig value and source: what the fitted values are conditional on."""
    fitted = {key for name in p.names for key in p.targets[name]}
    sources = load_rig(cal.rig_path).sources
    return {k: {"value": float(get_value(p.plain_rig, k)), "source": sources.get(k, "")} for k in STIFFNESS_KEYS
            if k not in fitted}


def _finite_or_none(value: float) -> float | None:
    """A number for result.json: JSON has no infinity (an undetermined standard error is null)."""
    return float(value) if np.isfinite(value) else None


def write_outputs(cal: MechanicalCalibrationFile, p: MechanicalProblem, f: FitResult, out: Path, *,
                  today: str) -> dict:
    """Fit table (CSV), rig overlay (YAML, sources dated ``today``) and plot of the rig and fitted curves."""
    data_name = cal.data_path().name
    sensor = p.rig_at(f.values).displacement_sensor.mount
    rig_curve, cal_curve = p.curve_um(p.rig_values), p.curve_um(f.values)
    table = pd.DataFrame({"axial_load_N": p.loads_N, "nut_position_m": p.positions_m, "weight": p.weights,
                          "measured_um": p.measured_um, "model_rig_um": rig_curve, "model_calibrated_um": cal_curve,
                          "residual_um": cal_curve - p.measured_um})
    table.to_csv(out / "fit_table.csv", index=False)
    values = {}
    for name, v, se in zip(p.names, f.values, f.ident.standard_errors):
        for key in p.targets[name]:
            values[key] = {"value": float(v), "source": f"calibrated: {data_name}, {today}, 1 sigma {se:.4g} "
                                                           f"(calibration {cal.name}, parameter {name})"}
    overlay = write_overlay(out / "rig_overlay.yaml", values,
                            {"rig": cal.rig, "data": data_name, "date": today, "calibration": cal.name},
                            header="Rig overlay written by `ballscrew calibrate` (stage: mechanical).\n"
                                   "Use: ballscrew_rig.load_rig(rig_file, overlay='rig_overlay.yaml').")
    plot = out / "fit.png"
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(6, 4))
        o = np.argsort(p.loads_N)
        ax.plot(p.loads_N[o], p.measured_um[o], "ko", label="measured")
        ax.plot(p.loads_N[o], rig_curve[o], "--", label="model, rig values")
        ax.plot(p.loads_N[o], cal_curve[o], "-", label="model, calibrated")
        ax.set_xlabel("axial load [N]")
        ax.set_ylabel(f"sensor reading ({sensor}) [um]")
        ax.legend()
        ax.grid(True, alpha=0.3)
        fig.tight_layout()
        fig.savefig(plot, dpi=100)
        plt.close(fig)
    except ImportError:  # pragma: no cover
        plot = None
    return {"fit_table": str(out / "fit_table.csv"), "rig_overlay": str(overlay), "plots": [str(plot)] if plot else []}


def calibrate_mechanical_from_file(path: Path, out_dir: Path | None = None, log: Callable[[str], None] = print) -> dict:
    """``ballscrew calibrate FILE`` for a ``stage: mechanical`` file."""
    return calibrate_mechanical(load_mechanical_calibration(path), out_dir=out_dir, log=log)


def twin_load_test(path: Path | str, rig_path: Path | str, values: dict[str, float], loads_N, *,
                   noise_um: float = 0.02, seed: int = 0, model_options: dict | None = None,
                   initial_temperature_degC: float = 20.0) -> Path:
    """Write a twin-experiment load test: the model at known rig ``values`` (dotted key -> value; set
    as given, so name both nuts' contact angle / conformity) plus Gaussian noise [um]."""
    from ballscrew_mechanical import MechanicalOptions

    plain, _ = strip_sources(load_yaml_mapping(Path(rig_path), "rig"))
    names = list(values)
    loads = np.asarray(loads_N, float)
    parked = validate_or_raise(Rig, plain, f"rig '{rig_path}'").parking_position_m()
    p = MechanicalProblem(names, {n: [n] for n in names}, plain, loads, np.zeros(len(loads)),
                          np.full(len(loads), parked), np.ones(len(loads)), np.zeros(len(names)), np.ones(len(names)),
                          MechanicalOptions(**(model_options or {})), initial_temperature_degC + KELVIN_OFFSET_K)
    d = p.curve_um(np.array([values[n] for n in names]))
    d = d + np.random.default_rng(seed).normal(0.0, noise_um, len(d))
    pd.DataFrame({"axial_load_N": loads, "displacement_um": np.round(d, 5)}).to_csv(path, index=False)
    return Path(path)
