"""The co-simulation master (thesis §6.4.2, §6.4.3): cold, the coupling algorithm, warm.

With N exchange steps the duration is cut into N equal chunks (NUH: N = 1):

1. mechanics cold at t = 0 (coupling temperatures at ambient, so every element is at the initial
   temperature): every load case of the displacement test, and the friction load case;
2. for each chunk: the thermal model is stepped at its time increment, each increment fed the
   operating-cycle signals (:meth:`ballscrew_rig.PendulumCycle.increment_signals`), the ambient
   temperature and the current nut friction torque; then the mechanics is solved once with the
   current coupling temperatures for the friction load case, and (friction models steinert /
   olaru) its torque goes back to the thermal model for the next chunk. With the measured
   Stribeck table the torque is the table at the increment's |speed|;
3. mechanics warm at the end: every load case, and the friction load case with the nut at the
   start, middle and end of its travel (thesis Fig. 52).

Step 2 is the scenario's coupling algorithm (:mod:`.algorithms`: nuh, uh, iterative, adaptive)
driving a :class:`~.session.Session` built on a frozen :class:`~.plan.CouplingPlan`.

The mechanical model is quasi-static and solves from its reference state each time, so the cost
grows linearly with N (the thesis' grew exponentially, §6.4.3).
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
    exchange_steps: int
    mechanical_solves: int = 0
    extras: dict = field(default_factory=dict)


def friction_axial_load_N(scenario: Scenario) -> float:
    """Axial load whose contact state feeds the friction model (0 = preload only, thesis §6.4)."""
    return CouplingPlan.from_scenario(scenario).friction_load_N


def mechanics_speed_rad_s(scenario: Scenario) -> float:
    """Spindle speed at which the mechanics evaluates friction: the cycle's peak speed.

    The thermal model holds one torque over a chunk; the nut spends most of a stroke at the peak
    speed, and at stand-still the torque makes no heat, so the peak speed is the representative one.
    """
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

    # 1. cold
    initial = thermal.coupling_temperatures()
    cold_temps = {k: np.full(len(initial[k]), plan.ambient_K) for k in COUPLING_COMPONENTS}
    friction_cold = session.solve(cold_temps, plan.friction_load_N, session.position, "cold")
    cold_cases = session.by_load(cold_temps, session.position, friction_cold, "cold")
    session.start(friction_cold)

    # 2. the coupling algorithm
    stats = algorithm.run(session)
    recorder.sample(plan.duration_s, thermal, session.speed, session.position, session.torque,
                    force=not recorder.rows or recorder.rows[-1]["time_s"] < plan.duration_s - 1e-9)

    # 3. warm
    return _warm(session, friction_cold, cold_cases, algorithm.name, stats)


def _warm(session: Session, friction_cold: MechanicalResult, cold_cases: list[MechanicalResult],
          name: str, stats: dict) -> CouplingResult:
    """Mechanics with the final temperatures: load cases and the nut at start / middle / end of travel."""
    plan = session.plan
    state, temps = session.last.state, session.last.temperatures
    final_position = plan.cycle.nut_position(plan.duration_s)
    warm_cases = session.by_load(temps, final_position, state, "warm")
    lo, hi = plan.cycle.position_range_m()
    travel = {}
    warnings = []
    for label, z in (("start", lo), ("middle", 0.5 * (lo + hi)), ("end", hi)):
        if abs(z - final_position) < 1e-12:
            travel[label] = (z, state)
            continue
        try:  # auxiliary (thesis Fig. 52): a failure here costs the curve, not the run
            travel[label] = (z, session.solve(temps, plan.friction_load_N, z, f"warm, nut at the {label} of its travel"))
        except (SolverFailure, ArithmeticError, RuntimeError, ValueError) as exc:
            warnings.append(f"contact pressure with the nut at the {label} of its travel: {exc}")
    return CouplingResult(
        recorder=session.recorder,
        load_cases=[LoadCaseResult(f, c, w) for f, c, w in zip(plan.loads_N, cold_cases, warm_cases)],
        friction_cold=friction_cold, friction_warm=state, travel_positions=travel,
        final_thermal_outputs=session.thermal.outputs(), final_coupling_temperatures=temps,
        final_nut_position_m=final_position, final_nut_friction_torque_Nm=session.torque,
        exchange_steps=session.index, mechanical_solves=session.solves,
        extras={"warnings": warnings, "algorithm": name, "algorithm_stats": stats})
