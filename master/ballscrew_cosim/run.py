"""``ballscrew run``: one scenario end to end, with its result files.

Writes to ``out_dir``: ``timeseries.csv``, ``exchanges.csv``, ``scenario.resolved.yaml``,
``plots/*.png`` (and ``plots/temperature_field.gif`` when asked), and last, atomically,
``summary.json`` (DESIGN.md lists its keys). An interrupted run leaves no ``summary.json``.
"""
from __future__ import annotations

import json
import math
import os
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml

from ballscrew_rig import UserInputError
from ballscrew_rig.units import KELVIN_OFFSET_K

from . import __version__
from .coupling.master import CouplingResult, run_coupling
from .coupling.protocol import HEAT_FLOW_NAMES, SENSOR_NAMES, SolverFailure
from .scenario import Scenario
from .coupling.sides import make_sides

__all__ = ["SolverFailure", "run_scenario", "summary_dict"]



def run_scenario(scenario: Scenario, out_dir: Path, backend: Literal["fmu", "inprocess"] = "fmu",
                 progress: bool = True, calibration_result: Path | str | None = None) -> dict:
    """Run NUH or UH as the scenario says and write the result files.

    Parameters
    ----------
    scenario
        A validated scenario (:func:`ballscrew_cosim.scenario.load_scenario`).
    out_dir
        Result folder (created).
    backend
        ``"fmu"``: the two FMUs through FMPy (built if missing or stale); ``"inprocess"``: the model
        objects directly. Both give the same numbers.
    progress
        Show a tqdm progress bar on stderr.
    calibration_result
        result.json of a mechanical calibration: the load cases get +/- 2 sigma bands of cold and
        warm displacement and preload from its covariance (:mod:`ballscrew_cosim.uncertainty`); the
        scenario's rig must carry the calibrated values (``rig_overlay``).

    Returns
    -------
    dict
        The summary (as written to ``summary.json``).

    Raises
    ------
    SolverFailure
        A model failed (exit code 1).
    UserInputError
        A user mistake (exit code 2).
    """
    if backend not in ("fmu", "inprocess"):
        raise UserInputError(f"backend '{backend}'; allowed: 'fmu' or 'inprocess'")
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserInputError(f"output folder '{out_dir}' cannot be created ({exc.strerror}); "
                             "allowed: a writable folder path") from None
    summary_path = out_dir / "summary.json"
    summary_path.unlink(missing_ok=True)
    calibration = None
    if calibration_result is not None:  # checked before the run: a mistake costs no run time
        from .coupling.sides import mechanical_rig
        from .uncertainty import check_rig_carries_calibration, load_calibration_result

        calibration = load_calibration_result(calibration_result)
        check_rig_carries_calibration(mechanical_rig(scenario), calibration, f"scenario '{scenario.name}'")

    start = time.perf_counter()
    thermal, mechanical, info = make_sides(scenario, backend)
    bar = _progress_bar(scenario, progress)
    try:
        result = run_coupling(scenario, thermal, mechanical, bar.update if bar is not None else None)
    except (SolverFailure, UserInputError):
        raise
    except (ArithmeticError, RuntimeError, ValueError, np.linalg.LinAlgError) as exc:
        raise SolverFailure(f"{type(exc).__name__}: {exc}") from exc
    finally:
        if bar is not None:
            bar.close()
        thermal.close()
        mechanical.close()
    bands = None
    if calibration is not None:
        from .uncertainty import prediction_bands

        try:
            bands = prediction_bands(scenario, result, info["coupling_nodes"], calibration)
        except (ArithmeticError, RuntimeError, ValueError, np.linalg.LinAlgError) as exc:
            raise SolverFailure(f"uncertainty band: {type(exc).__name__}: {exc}") from exc
    wall = time.perf_counter() - start

    result.recorder.timeseries_frame().to_csv(out_dir / "timeseries.csv", index=False, float_format="%.10g")
    result.recorder.exchanges_frame().to_csv(out_dir / "exchanges.csv", index=False, float_format="%.10g")
    resolved = scenario.resolved_dict()
    resolved["versions"] = versions(info)
    (out_dir / "scenario.resolved.yaml").write_text(yaml.safe_dump(resolved, sort_keys=False), encoding="utf-8")
    if scenario.outputs.plots or scenario.outputs.gif.enabled:
        from .plots import write_plots

        write_plots(scenario, result, info["coupling_nodes"], out_dir / "plots", bands=bands)
    summary = summary_dict(scenario, result, wall, backend, bands)
    write_json_atomically(summary_path, summary)
    return summary


def summary_dict(scenario: Scenario, result: CouplingResult, wall_time_s: float, backend: str,
                 bands: dict | None = None) -> dict:
    """The keys of DESIGN.md ("Command line"), displacements in um, temperatures in degC; with
    ``bands`` (:func:`ballscrew_cosim.uncertainty.prediction_bands`) per load case
    ``<output>_band: [lo, hi]``, ``<output>_sigma`` and the key ``uncertainty``."""
    out = result.final_thermal_outputs
    constant = scenario.thermal.constant_temperatures_degC is not None
    load_cases = [{
        "axial_load_N": lc.axial_load_N,
        "displacement_cold_um": lc.cold.displacement_m * 1e6,
        "displacement_warm_um": lc.warm.displacement_m * 1e6,
        "sensor_displacement_cold_um": lc.cold.sensor_displacement_m * 1e6,
        "sensor_displacement_warm_um": lc.warm.sensor_displacement_m * 1e6,
        "preload_cold_N": lc.cold.preload_force_N,
        "preload_warm_N": lc.warm.preload_force_N,
    } for lc in result.load_cases]
    if bands is not None:
        for case, band in zip(load_cases, bands["load_cases"]):
            case.update({k: v for k, v in band.items() if not k.endswith("_band_center")})
    summary = {
        "scenario": scenario.name,
        "coupling": scenario.coupling.method,
        "exchange_steps": result.exchange_steps,
        "backend": backend,
        "duration_s": scenario.duration_s,
        "load_case_nut_position_m": result.load_case_nut_position_m,
        "load_cases": load_cases,
        "sensors_degC": None if constant else {n: _finite(out[n] - KELVIN_OFFSET_K) for n in SENSOR_NAMES},
        "nut_friction_torque_Nm": {
            "source": scenario.friction.source,
            "scaling": scenario.friction.scaling,
            "to_thermal_final": result.final_nut_friction_torque_Nm,
            "mechanical_cold": result.friction_cold.nut_friction_torque_Nm,
            "mechanical_warm": result.friction_warm.nut_friction_torque_Nm,
        },
        "heat_flows_W": None if constant else {n.removesuffix("_W"): _finite(out[n]) for n in HEAT_FLOW_NAMES},
        "energy_balance_error": None if constant else _finite(out.get("energy_balance_rel", float("nan"))),
        "stored_energy_J": None if constant else _finite(out.get("stored_energy_J", float("nan"))),
        "mechanical_solves": result.mechanical_solves,
        "warnings": list(result.extras.get("warnings", [])) + (bands["warnings"] if bands else []),
        "wall_time_s": wall_time_s,
    }
    if bands is not None:
        summary["uncertainty"] = bands["uncertainty"]
    return summary


def versions(info: dict[str, Any]) -> dict[str, str]:
    """Versions of the tool, its libraries and the FMUs used."""
    import fmpy
    import pythonfmu

    v = {"ballscrew_cosim": __version__, "python": platform.python_version(), "numpy": np.__version__,
         "fmpy": fmpy.__version__, "pythonfmu": pythonfmu.__version__}
    v.update(info.get("versions", {}))
    return v


def write_json_atomically(path: Path, data: dict) -> None:
    """Write JSON to a temporary file in the same folder, then rename it over ``path``."""
    fd, tmp = tempfile.mkstemp(prefix=".summary-", suffix=".json", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(data, fh, indent=2, allow_nan=False)
            fh.write("\n")
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _progress_bar(scenario: Scenario, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=scenario.duration_s, unit="s", desc=f"{scenario.name} ({scenario.coupling.method})",
                file=sys.stderr, leave=False, bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} s [{elapsed}<{remaining}]")
