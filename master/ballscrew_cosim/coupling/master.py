"""The co-simulation master (thesis §6.4.2, §6.4.3): mechanics cold at t = 0 (every load case, the
nut where the cycle starts or at ``load_cases.nut_position_m``, each load less the rig's
``load_test.force_offset_N``); then the scenario's coupling algorithm (:mod:`.algorithms`) over the
exchange chunks on a :class:`~.session.Session`, the thermal side fed the ambient and the nut friction
curve of the last exchange; mechanics warm at the end (every load case, and the friction load case
at the start, middle and end of the travel, thesis Fig. 52). The quasi-static mechanics solves from
its reference state each time, so the cost grows linearly with the exchanges (the thesis': exponentially).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..scenario import Scenario
from .algorithms import CouplingAlgorithm, algorithm_from_scenario
from .plan import CouplingPlan
from .protocol import COUPLING_COMPONENTS, MechanicalResult, MechanicalSide, SolverFailure, ThermalSide
from .recorder import Recorder
from .session import Session


@dataclass
class LoadCaseResult:
    axial_load_N: float
    """As the load test's load sensor reads it."""
    nut_load_N: float
    """What reaches the test nut's balls (rig ``load_test.force_offset_N``)."""
    cold: MechanicalResult
    warm: MechanicalResult


@dataclass
class CouplingResult:
    """Everything a run produced (SI units)."""

    recorder: Recorder
    load_cases: list[LoadCaseResult]
    friction_cold: MechanicalResult
    friction_warm: MechanicalResult
    travel_positions: dict[str, tuple[float, MechanicalResult]]
    final_thermal_outputs: dict[str, float]
    final_coupling_temperatures: dict[str, np.ndarray]
    final_nut_position_m: float
    final_nut_friction_torque_Nm: float
    """The curve fed to the thermal side over the last interval, at the mechanics' (peak) speed."""
    load_case_nut_positions_m: tuple[float, float]
    """Where the cold and the warm load cases were solved (cold, warm)."""
    exchange_steps: int
    mechanical_solves: int = 0
    extras: dict = field(default_factory=dict)


def friction_axial_load_N(scenario: Scenario) -> float:
    """Axial load whose contact state feeds the friction model (0 = preload only, thesis §6.4)."""
    return CouplingPlan.from_scenario(scenario).friction_load_N


def mechanics_speed_rad_s(scenario: Scenario) -> float:
    """Spindle speed input of the mechanics: the cycle's peak speed. The heat comes from the
    exchanged curve at every speed; this speed only picks the ``nut_friction_torque_Nm`` reported."""
    return scenario.cycle().peak_speed_rad_s


def run_coupling(scenario: Scenario, thermal: ThermalSide, mechanical: MechanicalSide,
                 progress: Callable[[float], None] | None = None,
                 algorithm: CouplingAlgorithm | None = None) -> CouplingResult:
    """Run the scenario's coupling algorithm (or ``algorithm``) between cold and warm mechanics.

    Parameters
    ----------
    scenario
        The validated scenario.
    thermal, mechanical
        The two sides (in-process or FMU-backed).
    progress
        Called with the simulated time advanced [s] (for a progress bar).
    algorithm
        Replaces the one named in ``coupling.algorithm`` (the convergence study).

    Raises
    ------
    SolverFailure
        A mechanical solve or the thermal model gave non-finite numbers, or the iterative algorithm
        did not converge.
    """
    plan = CouplingPlan.from_scenario(scenario)
    gif = scenario.outputs.gif
    recorder = Recorder(scenario.outputs.record_every_s, gif.frame_interval_s if gif.enabled else None)
    session = Session(plan, thermal, mechanical, recorder, progress)
    algorithm = algorithm or algorithm_from_scenario(scenario)

    # 1. cold: the uniform initial state (the thermal side's own t = 0 field is at the initial temperature)
    initial = thermal.coupling_temperatures()
    cold_temps = {k: np.full(len(initial[k]), plan.initial_K) for k in COUPLING_COMPONENTS}
    friction_cold = session.solve(cold_temps, plan.friction_load_N, session.position, "cold", plan.initial_K)
    cold_cases = session.by_load(cold_temps, plan.initial_K, friction_cold, session.position, "cold",
                                 plan.cold_load_case_position_m)
    session.start(friction_cold)

    # 2. the coupling algorithm
    stats = algorithm.run(session)
    session.final_sample()

    # 3. warm
    return _warm(session, friction_cold, cold_cases, algorithm.name, stats)


def _warm(session: Session, friction_cold: MechanicalResult, cold_cases: list[MechanicalResult],
          name: str, stats: dict) -> CouplingResult:
    """Mechanics with the final temperatures: load cases and the nut at start / middle / end of travel."""
    plan = session.plan
    state, temps = session.last.state, session.last.temperatures
    final_position = plan.cycle.nut_position(plan.duration_s)
    holder_K = session.sensor_holder_temperature_K()
    warm_cases = session.by_load(temps, holder_K, state, final_position, "warm", plan.warm_load_case_position_m)
    lo, hi = plan.cycle.position_range_m()
    travel = {}
    warnings = []
    for label, z in (("start", lo), ("middle", 0.5 * (lo + hi)), ("end", hi)):
        if abs(z - final_position) < 1e-12:
            travel[label] = (z, state)
            continue
        try:  # auxiliary (thesis Fig. 52): a failure here costs the curve, not the run
            travel[label] = (z, session.solve(temps, plan.friction_load_N, z, f"warm, nut at the {label} of its travel",
                                              holder_K))
        except (SolverFailure, ArithmeticError, RuntimeError, ValueError) as exc:
            warnings.append(f"contact pressure with the nut at the {label} of its travel: {exc}")
    return CouplingResult(
        recorder=session.recorder,
        load_cases=[LoadCaseResult(f, fn, c, w) for f, fn, c, w in zip(plan.loads_N, plan.nut_loads_N, cold_cases,
                                                                       warm_cases)],
        friction_cold=friction_cold, friction_warm=state, travel_positions=travel,
        final_thermal_outputs=session.thermal.outputs(), final_coupling_temperatures=temps,
        final_nut_position_m=final_position,
        final_nut_friction_torque_Nm=session.last.curve_fed.torque_Nm_at(plan.mechanics_speed_rad_s),
        load_case_nut_positions_m=(plan.cold_load_case_position_m, plan.warm_load_case_position_m),
        exchange_steps=session.index, mechanical_solves=session.solves,
        extras={"warnings": warnings, "algorithm": name, "algorithm_stats": stats})
