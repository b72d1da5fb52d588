"""A scenario's UH coupling for other FMI tools: the SSP package of ``ballscrew export-ssp`` and the
run in OSP libcosim. A connected system has no signal source, so the thermal FMU runs in its
internal-cycle mode (the discretisation of ``ballscrew run``); the mechanical FMU's
``sensor_holder_temperature`` (our master: the mean of T3 and T4) stays at its start value, the
initial temperature (a one-to-one connection cannot form a mean), and only the MTPlus displacement
and the preload are observed. With friction feedback the tools' Jacobi order feeds each curve one
step later than our master (Gauss-Seidel), so the numbers differ by the lag.
"""
from __future__ import annotations

import math
from pathlib import Path

from ballscrew_rig import UserInputError
from ballscrew_rig.friction_curve import friction_curve_speeds_rad_s
from ballscrew_rig.vocabulary import COUPLING_COMPONENTS

from ..fmi.backend import fmu_dir_for, read_coupling_table
from ..fmi.build import build_fmus
from ..fmi.libcosim_uh import run_system_libcosim
from ..fmi.ssp import FMU_NAMES, MECHANICAL, THERMAL, CoupledSystem, fmi_version_of, write_ssp
from ..fmi.variables import MECHANICAL_INPUT_FMI
from ..scenario import Scenario
from .fmu_parameters import check_embedded_rig, mechanical_parameters_fmi, scenario_rig_file, thermal_parameters_fmi
from .master import friction_axial_load_N
from .plan import CouplingPlan


def package_experiment(scenario: Scenario) -> tuple[float, float]:
    """(stop time, fixed communication step) [s] of the scenario's package: (duration, exchange step);
    NUH: (duration + h, h) with h the thermal time increment (``duration / ceil(duration / increment)``).

    The tools step both FMUs and then transfer the outputs (Jacobi), so the mechanics shows the
    temperatures and the nut position of one step before. NUH's one exchange as the step showed the
    cold mechanics at the stop time. NUH does not feed friction back and the thermal FMU follows the
    cycle exactly on its increment grid whatever the step, so the package steps at the increment and
    ends one increment after the duration: a host run to the stop time shows the warm mechanics of
    NUH exactly (the temperatures and position at the duration); the thermal outputs at the stop time
    are one increment later, those at the duration are the row before. The mechanics is solved once
    per increment on the way. With friction feedback the thermal FMU then gets the curve every
    increment (UH at the increment), where ``ballscrew run``'s NUH holds the cold curve over the run.
    """
    if scenario.coupling.algorithm == "nuh":
        step = scenario.duration_s / math.ceil(scenario.duration_s / scenario.thermal.time_increment_s - 1e-9)
        return scenario.duration_s + step, step
    return float(scenario.duration_s), scenario.duration_s / scenario.exchange_steps


def ssp_parameters(scenario: Scenario) -> dict[str, dict[str, object]]:
    """Parameter (and input start) values of both components for the scenario."""
    thermal = thermal_parameters_fmi(scenario)  # internal cycle on (thermal_cycle_parameters)
    mechanical = mechanical_parameters_fmi(scenario)
    mechanical[MECHANICAL_INPUT_FMI["axial_load_N"]] = friction_axial_load_N(scenario)
    return {THERMAL: thermal, MECHANICAL: mechanical}


def curve_points(scenario: Scenario) -> int:
    """How many ``nut_friction_curve.torque[k]`` the package connects: the rig's K curve speeds when
    the curve feeds back (``friction.scaling`` or a Steinert / Olaru source), else none: the unscaled
    measured table is the thermal FMU's start value of those inputs, the same curve the mechanical
    FMU would send (and FMPy's runner, which zeroes every connector before the first step, can run it)."""
    return len(friction_curve_speeds_rad_s(scenario.rig_data)) if CouplingPlan.from_scenario(scenario).feeds_back else 0


def coupled_system(scenario: Scenario, fmus: dict[str, Path], stop_time_s: float, step_s: float,
                   parameters: dict[str, dict[str, object]]) -> CoupledSystem:
    """The scenario's two FMUs as a system (the node counts from the table the FMUs embed)."""
    table = read_coupling_table(fmus[FMU_NAMES[MECHANICAL]])
    return CoupledSystem(name=scenario.name, description=scenario.description or scenario.name,
                         node_counts={c: len(table[c]) for c in COUPLING_COMPONENTS},
                         curve_points=curve_points(scenario), fmi_version=scenario.fmu.fmi_version,
                         stop_time_s=stop_time_s, step_s=step_s, parameters=parameters)


def _check_export(scenario: Scenario, out_path: Path, step: float) -> None:
    """Bad input of an SSP export: one message naming the key or file and what is allowed."""
    if out_path.suffix != ".ssp":
        raise UserInputError(f"output file '{out_path}'; allowed: a path ending in .ssp")
    if scenario.thermal.constant_temperatures_degC is not None:
        raise UserInputError("thermal.constant_temperatures_degC replaces the thermal FMU; allowed in an SSP export: "
                             "no constant temperatures (remove the key)")
    if not math.isfinite(step) or step <= 0:  # pragma: no cover - the scenario schema forbids it
        raise UserInputError(f"exchange step {step}; allowed: > 0")


def export_ssp(scenario: Scenario, out_path: Path, fmus: dict[str, Path] | None = None) -> Path:
    """Write the SSP package of a scenario's UH coupling.

    Parameters
    ----------
    scenario
        The scenario; its exchange step (duration / exchange_steps; NUH: the thermal increment and one
        step past the duration, :func:`package_experiment`) is the communication step, its
        ``fmu.fmi_version`` the FMI version of the FMUs packed.
    out_path
        Target ``.ssp`` file.
    fmus
        FMU name -> path to pack (default: FMUs for the scenario's rig, built first if missing or stale).

    Returns
    -------
    Path
        ``out_path``.
    """
    out_path = Path(out_path)
    stop_s, step = package_experiment(scenario)
    _check_export(scenario, out_path, step)
    try:
        out_path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserInputError(f"output folder '{out_path.parent}' cannot be created ({exc.strerror})") from None
    rig_file = scenario_rig_file(scenario)
    fmus = fmus or build_fmus(fmu_dir_for(rig_file), rig_path=rig_file, fmi_version=scenario.fmu.fmi_version)
    check_embedded_rig(scenario, fmus[FMU_NAMES[MECHANICAL]], rig_file)
    for fmu in FMU_NAMES.values():
        version = fmi_version_of(fmus[fmu])
        if version != f"{scenario.fmu.fmi_version}.0":
            raise ValueError(f"{fmus[fmu]} is an FMI {version} FMU; the scenario's fmu.fmi_version is "
                             f"{scenario.fmu.fmi_version}")
    return write_ssp(coupled_system(scenario, fmus, stop_s, step, ssp_parameters(scenario)), out_path, fmus)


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
        :func:`ballscrew_cosim.fmi.libcosim_uh.run_system_libcosim`'s results.
    """
    n = scenario.exchange_steps
    params = ssp_parameters(scenario)
    if axial_load_N is not None:
        params[MECHANICAL][MECHANICAL_INPUT_FMI["axial_load_N"]] = float(axial_load_N)
    system = coupled_system(scenario, fmus, float(scenario.duration_s), scenario.duration_s / n, params)
    return run_system_libcosim(system, fmus, n)
