"""The UH coupling of a scenario run in OSP libcosim (libcosimpy): the proof in another FMI tool.

Two ways in: :func:`run_uh_libcosim` builds the system through the API (plain one-to-one
connections, :func:`ballscrew_cosim.fmi.ssp.connections`, the fixed-step algorithm with the scenario's
exchange step); :func:`run_ssp_libcosim` loads the package of ``ballscrew export-ssp``, step and
parameters included. Either way the thermal FMU runs in its internal-cycle mode (a connected system
has no signal source). libcosim steps both FMUs at once and then transfers the outputs (Jacobi),
so the mechanical outputs after step k+1 are those of the temperatures after step k: the final
warm state is read one step after the final thermal state. With the unscaled Stribeck-table
friction the exchanged curve is the measured table whatever the mechanics, so the thermal side never
depends on it and both give the same numbers as our master; with feedback the Jacobi order feeds
each curve one step later than our master (Gauss-Seidel), so the numbers differ by the lag.
libcosimpy is a test dependency (``pip install .[test]``).
"""
from __future__ import annotations

import time
from pathlib import Path

from ..scenario import Scenario
from .ssp import MECHANICAL, SENSORS, THERMAL, connections, curve_points, default_experiment, ssp_parameters

MECHANICAL_RESULTS = {"displacement": "displacement_m", "preload_force": "preload_force_N",
                      "nut_friction_torque": "nut_friction_torque_Nm"}


def _references(ex, index: int) -> dict[str, tuple[int, object]]:
    """Variable name -> (value reference, type) of one slave."""
    return {v.name.decode(): (v.reference, v.type) for v in ex.slave_variables(index)}


def _final_results(ex, index: dict[str, int], steps: int) -> dict:
    """Step ``steps`` times, read the sensors, step once more and read the (warm) mechanics."""
    from libcosimpy.CosimObserver import CosimObserver

    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    if not ex.step(steps):
        raise RuntimeError(f"libcosim failed during the {steps} exchange steps")
    refs = {name: _references(ex, i) for name, i in index.items()}
    sensors = observer.last_real_values(index[THERMAL], [refs[THERMAL][s][0] for s in SENSORS])
    if not ex.step(1):  # the mechanics sees the final temperatures one (Jacobi) step later
        raise RuntimeError("libcosim failed in the final mechanical step")
    mech = observer.last_real_values(index[MECHANICAL], [refs[MECHANICAL][k][0] for k in MECHANICAL_RESULTS])
    return {"sensors_K": dict(zip(SENSORS, sensors)), **dict(zip(MECHANICAL_RESULTS.values(), mech))}


def run_uh_libcosim(scenario: Scenario, fmus: dict[str, Path], axial_load_N: float | None = None) -> dict:
    """Run the scenario's UH coupling in libcosim, the system built through the API.

    Parameters
    ----------
    scenario
        The scenario (its exchange steps set the fixed step).
    fmus
        FMU name -> path (:func:`ballscrew_cosim.fmi.build.build_fmus`).
    axial_load_N
        Axial load of the mechanical FMU (default: the friction load case).

    Returns
    -------
    dict
        ``sensors_K`` (T1..T18 after the last step), ``displacement_m``, ``preload_force_N`` and
        ``nut_friction_torque_Nm`` (warm, with the final temperatures), ``wall_time_s``.
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    start = time.perf_counter()
    n = scenario.exchange_steps
    step_ns = int(round(scenario.duration_s / n * 1e9))
    if abs(step_ns * n - scenario.duration_s * 1e9) > 1e-3:
        raise ValueError("the exchange step must be a whole number of nanoseconds for libcosim")
    ex = CosimExecution.from_step_size(step_size=step_ns)
    index = {THERMAL: ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmus["BallScrewThermal"]), instance_name=THERMAL)),
             MECHANICAL: ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmus["BallScrewMechanical"]),
                                                            instance_name=MECHANICAL))}
    refs = {name: _references(ex, i) for name, i in index.items()}
    params = ssp_parameters(scenario)
    if axial_load_N is not None:
        params[MECHANICAL]["axial_load"] = float(axial_load_N)
    for name, values in params.items():
        for key, value in values.items():
            ref, _ = refs[name][key]
            if isinstance(value, bool):
                ok = ex.boolean_initial_value(index[name], ref, value)
            elif isinstance(value, int):
                ok = ex.integer_initial_value(index[name], ref, value)
            elif isinstance(value, float):
                ok = ex.real_initial_value(index[name], ref, value)
            else:
                ok = ex.string_initial_value(index[name], ref, value)
            if not ok:
                raise RuntimeError(f"libcosim refused {name}.{key} = {value!r}")
    from .backend import read_coupling_table
    from ..coupling.protocol import COUPLING_COMPONENTS

    table = read_coupling_table(fmus["BallScrewMechanical"])
    for a, ac, b, bc in connections({c: len(table[c]) for c in COUPLING_COMPONENTS}, curve_points(scenario)):
        if ex.connect_real_variables(index[a], refs[a][ac][0], index[b], refs[b][bc][0]) != 0:  # C status
            from libcosimpy._internal import get_last_error_message

            raise RuntimeError(f"libcosim refused the connection {a}.{ac} -> {b}.{bc}: {get_last_error_message()}")
    results = _final_results(ex, index, n)
    return {**results, "wall_time_s": time.perf_counter() - start}


def run_ssp_libcosim(ssp_path: Path) -> dict:
    """Run an exported SSP package in libcosim: ``from_ssp_file`` with no explicit step.

    libcosim takes the step from the package's OSP algorithm annotation and applies each
    component's parameter set. Returns the dict of :func:`run_uh_libcosim`.
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)
    start = time.perf_counter()
    stop_s, step_s = default_experiment(ssp_path)
    ex = CosimExecution.from_ssp_file(str(ssp_path))
    index = {name: ex.slave_index_from_instance_name(name) for name in (THERMAL, MECHANICAL)}
    results = _final_results(ex, index, round(stop_s / step_s))
    return {**results, "wall_time_s": time.perf_counter() - start}
