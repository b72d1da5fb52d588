"""A :class:`~ballscrew_cosim.fmi.ssp.CoupledSystem` run in OSP libcosim (libcosimpy): the proof in
another FMI tool, built through the API (:func:`run_system_libcosim`) or loaded from an exported package
(:func:`run_ssp_libcosim`). libcosim steps both FMUs at once and then transfers the outputs (Jacobi),
so the mechanical outputs after step k+1 are those of the temperatures after step k: the final warm
state is read one step after the final thermal state. libcosimpy is a test dependency (``pip install .[test]``).
"""
from __future__ import annotations

import time
from pathlib import Path

from .ssp import FMU_NAMES, MECHANICAL, SENSORS, THERMAL, CoupledSystem, connections, default_experiment
from .variables import MECHANICAL_OUTPUT_FMI

MECHANICAL_RESULTS = {MECHANICAL_OUTPUT_FMI[field]: field
                      for field in ("displacement_m", "preload_force_N", "nut_friction_torque_Nm")}
"""Mechanical FMU output -> the key it is returned under."""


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


def _set_initial_values(ex, index: dict[str, int], refs: dict, parameters: dict[str, dict[str, object]]) -> None:
    """Every parameter (and input start) value, by its Python type."""
    for name, values in parameters.items():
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


def run_system_libcosim(system: CoupledSystem, fmus: dict[str, Path], steps: int) -> dict:
    """Run the system's UH coupling in libcosim, built through the API.

    Parameters
    ----------
    system
        The system (its parameters; ``stop_time_s`` / ``steps`` is the fixed step).
    fmus
        FMU name -> path (:func:`ballscrew_cosim.fmi.build.build_fmus`).
    steps
        Exchange steps up to ``system.stop_time_s``.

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
    step_ns = int(round(system.stop_time_s / steps * 1e9))
    if abs(step_ns * steps - system.stop_time_s * 1e9) > 1e-3:
        raise ValueError("the exchange step must be a whole number of nanoseconds for libcosim")
    ex = CosimExecution.from_step_size(step_size=step_ns)
    index = {name: ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmus[FMU_NAMES[name]]), instance_name=name))
             for name in (THERMAL, MECHANICAL)}
    refs = {name: _references(ex, i) for name, i in index.items()}
    _set_initial_values(ex, index, refs, system.parameters)
    for a, ac, b, bc in connections(system.node_counts, system.curve_points):  # the FMI 2.0 scalars
        if ex.connect_real_variables(index[a], refs[a][ac][0], index[b], refs[b][bc][0]) != 0:  # C status
            from libcosimpy._internal import get_last_error_message

            raise RuntimeError(f"libcosim refused the connection {a}.{ac} -> {b}.{bc}: {get_last_error_message()}")
    results = _final_results(ex, index, steps)
    return {**results, "wall_time_s": time.perf_counter() - start}


def run_ssp_libcosim(ssp_path: Path) -> dict:
    """Run an exported SSP package in libcosim: ``from_ssp_file`` with no explicit step.

    libcosim takes the step from the package's OSP algorithm annotation and applies each
    component's parameter set. Returns the dict of :func:`run_system_libcosim`.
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
