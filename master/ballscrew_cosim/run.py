"""``ballscrew run`` and :func:`simulate`: one scenario end to end (thesis §6), as a
:class:`~ballscrew_cosim.results.run_result.RunResult` and, with an output folder, its files
(``timeseries.csv``, ``exchanges.csv``, ``scenario.resolved.yaml``, plots, ``summary.json``,
``report.html``), staged beside the folder and renamed into place at the end (:mod:`.output_folder`).
"""
from __future__ import annotations

import json
import math
import platform
import signal
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from ballscrew_rig import UserInputError
from ballscrew_rig.units import KELVIN_OFFSET_K
from ballscrew_rig.vocabulary import BACKENDS, DEFAULT_BACKEND, Backend

from . import interrupts
from .blas_threads import one_blas_thread
from .version import __version__
from .coupling.master import CouplingResult, run_coupling
from .coupling.protocol import HEAT_FLOW_NAMES, SENSOR_NAMES, SolverFailure
from .coupling.recorder import FRAME_SPOOL_DIR
from .coupling.sides import make_sides
from .interrupts import guard_calls
from .output_folder import OutputFolder
from .files import write_text_umask
from .results.run_result import LiveRun, RunResult, RunSummary
from .scenario import Scenario, check_before_run

__all__ = ["SolverFailure", "check_before_run", "default_output_folder", "run_scenario", "simulate", "summary_dict"]


def simulate(scenario: Scenario, backend: Backend = DEFAULT_BACKEND, *, algorithm: str | None = None,
             exchange_steps: int | None = None, out: Path | str | None = None, progress: bool = False,
             calibration_result: Path | str | None = None, report: bool = True) -> RunResult:
    """Run NUH, UH, iterative or adaptive coupling as the scenario says; the result in memory, and its
    files in ``out`` when given.

    Parameters
    ----------
    scenario
        A validated scenario (:func:`ballscrew_cosim.load_scenario`, :func:`ballscrew_cosim.scenario_from_dict`).
    backend
        ``"fmu"``: the two FMUs through FMPy (built if missing or stale), of the FMI version
        ``scenario.fmu.fmi_version``; ``"inprocess"``: the model objects directly. Both give the same numbers.
    algorithm, exchange_steps
        Shortcuts for ``scenario.with_changes(**{"coupling.algorithm": ..., "coupling.exchange_steps": ...})``
        (``"nuh"``, ``"uh"``, ``"iterative"``, ``"adaptive"``), validated as the file is.
    out
        Result folder: created, or replaced as a whole if it holds a previous run's files
        (:class:`~ballscrew_cosim.output_folder.OutputFolder`: checked and locked before the
        simulation, written beside it and renamed into place at the end); None writes nothing
        (:meth:`RunResult.to_folder` writes the same files later).
    progress
        Show tqdm progress bars on stderr.
    calibration_result
        result.json of a mechanical calibration (default: the scenario's
        ``uncertainty.calibration_result``): the load cases get +/- 2 sigma bands of cold and warm
        displacement and preload (:mod:`ballscrew_cosim.calibration.mechanical.prediction_band`); the scenario's rig must be the
        calibration's and carry the calibrated values (``rig_overlay``).
    report
        Write ``report.html`` into ``out`` (:func:`ballscrew_cosim.results.report.write_report`).

    The run uses one BLAS thread (threadpoolctl, :mod:`ballscrew_cosim.blas_threads`: its small
    factorisations only lose time to threads) unless ``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS``
    or ``MKL_NUM_THREADS`` is set; the session's own limit afterwards.

    Raises
    ------
    SolverFailure
        A model failed (exit code 1 of the CLI).
    UserInputError
        A user mistake (exit code 2), before the simulation starts.
    KeyboardInterrupt
        Ctrl-C (SIGINT), raised between two model calls; ``out`` is left as it was.
    """
    coupling = {k: v for k, v in (("coupling.algorithm", algorithm), ("coupling.exchange_steps", exchange_steps))
                if v is not None}
    if coupling:
        scenario = scenario.with_changes(**coupling)
    if backend not in BACKENDS:
        raise UserInputError(f"backend '{backend}'; allowed: {' or '.join(map(repr, BACKENDS))}")
    check_before_run(scenario)
    calibration = _calibration(scenario, calibration_result)  # checked before the run: a mistake costs no time
    with _interrupts_between_model_calls(), one_blas_thread():
        if out is None:
            return _execute(scenario, backend, progress, calibration, spool=None)
        with OutputFolder(out) as folder:  # locked, checked and staged before the simulation
            result = _execute(scenario, backend, progress, calibration, spool=folder.staging)
            result.write_files(folder.staging, report=report)
            folder.commit()
        return result


def run_scenario(scenario: Scenario, out_dir: Path, backend: Backend = DEFAULT_BACKEND, progress: bool = True,
                 calibration_result: Path | str | None = None, report: bool = True) -> dict:
    """:func:`simulate` into ``out_dir``; returns the summary as written to ``summary.json``."""
    result = simulate(scenario, backend, out=out_dir, progress=progress, calibration_result=calibration_result,
                      report=report)
    return result.summary.to_dict()


def _calibration(scenario: Scenario, calibration_result: Path | str | None) -> Any:
    """The calibration of the band (or None), checked against the scenario's rig."""
    if calibration_result is None:
        calibration_result = scenario.calibration_result_path
    if calibration_result is None:
        return None
    from .calibration.mechanical.prediction_band import check_rig_carries_calibration
    from .calibration.mechanical.result_file import load_calibration_result
    from .coupling.scenario_inputs import mechanical_rig

    calibration = load_calibration_result(calibration_result)
    check_rig_carries_calibration(mechanical_rig(scenario), calibration, f"scenario '{scenario.name}'",
                                  scenario.rig_path)
    return calibration


def _execute(scenario: Scenario, backend: str, progress: bool, calibration: Any,
             spool: Path | None) -> RunResult:
    """The co-simulation and the band; GIF frames spool into ``spool`` (None: the temporary folder)."""
    start = time.perf_counter()
    thermal, mechanical, info = make_sides(scenario, backend)
    bars = _ProgressBars(scenario, progress)
    guard_calls(thermal)  # a signal inside a model call is raised when the call has returned
    guard_calls(mechanical, {"solve": bars.solved})
    token = FRAME_SPOOL_DIR.set(spool)
    try:
        result = run_coupling(scenario, thermal, mechanical, bars.advanced)
    except (SolverFailure, UserInputError):
        raise
    except (ArithmeticError, RuntimeError, ValueError, np.linalg.LinAlgError) as exc:
        raise SolverFailure(f"{type(exc).__name__}: {exc}") from exc
    finally:
        FRAME_SPOOL_DIR.reset(token)
        bars.close()
        thermal.close()
        mechanical.close()
    try:
        bands = None
        if calibration is not None:
            from .calibration.mechanical.prediction_band import prediction_bands

            try:
                bands = prediction_bands(scenario, result, info["coupling_nodes"], calibration)
            except (ArithmeticError, RuntimeError, ValueError, np.linalg.LinAlgError) as exc:
                raise SolverFailure(f"uncertainty band: {type(exc).__name__}: {exc}") from exc
        wall = time.perf_counter() - start
        resolved = scenario.resolved_dict()
        resolved["versions"] = versions(info)
        return RunResult(summary=RunSummary.from_dict(summary_dict(scenario, result, wall, backend, bands)),
                         timeseries=result.recorder.timeseries_frame(), exchanges=result.recorder.exchanges_frame(),
                         resolved_scenario=resolved, live=LiveRun(scenario, result, info["coupling_nodes"], bands))
    except BaseException:
        result.recorder.frames.close()
        raise


@contextmanager
def _interrupts_between_model_calls() -> Iterator[None]:
    """For the block, Ctrl-C (SIGINT) raises KeyboardInterrupt only between model calls
    (:mod:`.interrupts`; a KeyboardInterrupt inside an FMU call came back as a solver failure); the
    previous handler afterwards. SIGTERM keeps its handler (a notebook kernel's stays its own; the
    CLI installs its own). Outside the main thread (a Dask worker) signals are not ours to handle."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    interrupts.install()
    if previous[1] is not None:
        signal.signal(signal.SIGTERM, previous[1])
    try:
        yield
    finally:
        if previous[0] is not None:
            signal.signal(signal.SIGINT, previous[0])


def summary_dict(scenario: Scenario, result: CouplingResult, wall_time_s: float, backend: str,
                 bands: dict | None = None) -> dict:
    """The keys of ``summary.json`` (:class:`~ballscrew_cosim.results.run_result.RunSummary`),
    displacements in um, temperatures in degC; with
    ``bands`` (:func:`ballscrew_cosim.calibration.mechanical.prediction_band.prediction_bands`) per load case
    ``<output>_band: [lo, hi]``, ``<output>_sigma`` and the key ``uncertainty``."""
    out = result.final_thermal_outputs
    constant = scenario.thermal.constant_temperatures_degC is not None
    load_cases = [{
        "axial_load_N": lc.axial_load_N,
        "nut_load_N": lc.nut_load_N,
        "displacement_cold_um": lc.cold.displacement_m * 1e6,
        "displacement_warm_um": lc.warm.displacement_m * 1e6,
        "sensor_displacement_cold_um": lc.cold.sensor_displacement_m * 1e6,
        "sensor_displacement_warm_um": lc.warm.sensor_displacement_m * 1e6,
        "spindle_windup_cold_um": lc.cold.spindle_windup_m * 1e6,
        "spindle_windup_warm_um": lc.warm.spindle_windup_m * 1e6,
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
        "fmi_version": scenario.fmu.fmi_version if backend == "fmu" else None,
        "duration_s": scenario.duration_s,
        "load_case_nut_positions_m": dict(zip(("cold", "warm"), result.load_case_nut_positions_m)),
        "displacement_sensor": scenario.rig_data.displacement_sensor.mount,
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


def summary_text(summary: dict) -> str:
    """The load-case table (and the warm band with its width) that ``ballscrew run`` prints (its
    warnings go to stderr)."""
    pos = summary["load_case_nut_positions_m"]
    lines = [f"load cases with the test nut at {pos['cold'] * 1000:.1f} mm (cold, before the run) and "
             f"{pos['warm'] * 1000:.1f} mm (warm, where the run ends); displacement = test nut relative to the "
             f"thread next to it; sensor = the rig's displacement sensor ({summary['displacement_sensor']})",
             f"{'load N':>8} {'cold um':>10} {'warm um':>10} {'sensor cold':>12} {'sensor warm':>12} "
             f"{'wind-up um':>10} {'preload cold N':>15} {'preload warm N':>15}"]
    for lc in summary["load_cases"]:
        lines.append(f"{lc['axial_load_N']:>8g} {lc['displacement_cold_um']:>10.4f} {lc['displacement_warm_um']:>10.4f} "
                     f"{lc['sensor_displacement_cold_um']:>12.4f} {lc['sensor_displacement_warm_um']:>12.4f} "
                     f"{lc['spindle_windup_warm_um']:>10.4f} {lc['preload_cold_N']:>15.1f} {lc['preload_warm_N']:>15.1f}")
    unc = summary.get("uncertainty")
    if unc is not None:
        k = unc["sigma"]
        for lc in summary["load_cases"]:
            lo, hi = lc["displacement_warm_um_band"]
            plo, phi = lc["preload_warm_N_band"]
            lines.append(f"{lc['axial_load_N']:g} N: warm displacement {lc['displacement_warm_um']:.4f} um "
                         f"[{lo:.4f}, {hi:.4f}] (width {hi - lo:.4f} um), warm preload {lc['preload_warm_N']:.1f} N "
                         f"[{plo:.1f}, {phi:.1f}] (+/- {k:g} sigma)")
    return "\n".join(lines)


def versions(info: dict[str, Any]) -> dict[str, str]:
    """Versions of the tool, its libraries and the FMUs used."""
    from importlib.metadata import version

    v = {"ballscrew_cosim": __version__, "python": platform.python_version(), "numpy": np.__version__,
         "fmpy": version("fmpy"), "pythonfmu": version("pythonfmu"), "pythonfmu3": version("pythonfmu3")}
    v.update(info.get("versions", {}))
    return v


def write_json_atomically(path: Path, data: dict) -> None:
    """Write JSON to a new file in the same folder, then rename it over ``path`` (mode from the umask;
    ``mkstemp`` made summary.json 0600 while the other outputs were 0644)."""
    write_text_umask(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


def default_output_folder(scenario_name: str) -> Path:
    """``results/<scenario name>``; a name that is not one folder name inside ``results/`` is refused
    (the name pattern allows ``..``, which wrote into the current directory)."""
    if scenario_name in (".", "..") or Path(scenario_name).name != scenario_name:
        raise UserInputError(f"name '{scenario_name}': the default output folder results/{scenario_name} is not "
                             "a folder inside results/; allowed: a name other than '.' and '..', or --out")
    return Path("results") / scenario_name


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


class _ProgressBars:
    """Two tqdm bars on stderr: simulated time, and mechanical solves (the load cases cold and warm,
    one per exchange, the travel positions), so a run with many load cases shows its progress too."""

    def __init__(self, scenario: Scenario, enabled: bool) -> None:
        self.time = self.solves = None
        if not enabled:
            return
        from tqdm import tqdm

        cases = len(scenario.load_cases.axial_loads_N) + 1  # the load cases and the friction load case
        self.time = tqdm(total=scenario.duration_s, unit="s", desc=f"{scenario.name} ({scenario.coupling.method})",
                         file=sys.stderr, leave=False, position=0,
                         bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} s [{elapsed}<{remaining}]")
        self.solves = tqdm(total=2 * cases + scenario.exchange_steps + 2, unit="solve", desc="mechanical solves",
                           file=sys.stderr, leave=False, position=1)

    def advanced(self, seconds: float) -> None:
        if self.time is not None:
            self.time.update(seconds)

    def solved(self) -> None:
        if self.solves is not None:
            if self.solves.n + 1 > self.solves.total:  # iterations beyond the estimate
                self.solves.total = self.solves.n + 1
            self.solves.update(1)

    def close(self) -> None:
        for bar in (self.solves, self.time):
            if bar is not None:
                bar.close()
