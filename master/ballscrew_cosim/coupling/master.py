"""The NUH and UH co-simulation masters (thesis §6.4.2, §6.4.3), one loop for both.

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

The mechanical model is quasi-static and solves from its reference state each time, so the cost
grows linearly with N (the thesis' grew exponentially, §6.4.3).
"""
from __future__ import annotations

import math
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..scenario import Scenario
from .protocol import COUPLING_COMPONENTS, MechanicalResult, MechanicalSide, SolverFailure, ThermalSide, time_grid
from .recorder import Recorder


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


PARALLEL_MECHANICS = False
"""Solve the exchanges' mechanics in a worker thread when the thermal side does not wait for it
(Stribeck table). Off by default: the results are the same, but with the two pythonfmu FMUs called
from two threads under FMPy one benchmark run ended in a heap corruption ("corrupted double-linked
list"); pythonfmu's GIL handling in threaded hosts is fragile. It also gained nothing when measured
(UH 180, FMUs: 2.70 s threaded, 2.15 s sequential: both sides hold the GIL most of the time)."""


def friction_axial_load_N(scenario: Scenario) -> float:
    """Axial load whose contact state feeds the friction model (0 = preload only, thesis §6.4)."""
    lc = scenario.friction.load_case
    return 0.0 if lc == "preload_only" else float(lc)


def mechanics_speed_rad_s(scenario: Scenario) -> float:
    """Spindle speed at which the mechanics evaluates friction: the cycle's peak speed.

    The thermal model holds one torque over a chunk; the nut spends most of a stroke at the peak
    speed, and at stand-still the torque makes no heat, so the peak speed is the representative one.
    """
    return scenario.cycle().peak_speed_rad_s


def run_coupling(scenario: Scenario, thermal: ThermalSide, mechanical: MechanicalSide,
                 progress: Callable[[float], None] | None = None) -> CouplingResult:
    """Run NUH or UH as the scenario says.

    Parameters
    ----------
    scenario
        The validated scenario.
    thermal, mechanical
        The two sides (in-process or FMU-backed).
    progress
        Called with the simulated time advanced [s] (for a progress bar).

    Raises
    ------
    SolverFailure
        A mechanical solve or the thermal model gave non-finite numbers.
    """
    cycle = scenario.cycle()
    ambient_K = scenario.ambient_K
    n_exchanges = scenario.exchange_steps
    loads = [float(f) for f in scenario.load_cases.axial_loads_N]
    friction_load = friction_axial_load_N(scenario)
    mech_speed = mechanics_speed_rad_s(scenario)
    use_table = scenario.friction.source == "stribeck_table"
    table = scenario.rig_data.stribeck_table
    gif = scenario.outputs.gif
    recorder = Recorder(scenario.outputs.record_every_s, gif.frame_interval_s if gif.enabled else None)
    solves = 0

    def solve(temps: dict[str, np.ndarray], load: float, position: float, what: str,
              balls: bool = True) -> MechanicalResult:
        nonlocal solves
        mechanical.set_inputs(temps, load, mech_speed, position)
        res = mechanical.solve(balls=balls)
        solves += 1
        if not (math.isfinite(res.displacement_m) and math.isfinite(res.preload_force_N)
                and math.isfinite(res.nut_friction_torque_Nm)):
            raise SolverFailure(f"mechanical model failed ({what}, axial load {load:g} N, nut at "
                                f"{position * 1000:.1f} mm): non-finite result (residual {res.residual_N:g} N "
                                f"after {res.iterations} iterations)")
        return res

    def by_load(temps: dict[str, np.ndarray], position: float, state: MechanicalResult,
                what: str) -> list[MechanicalResult]:
        return [state if load == friction_load else solve(temps, load, position, what) for load in loads]

    # 1. cold
    initial = thermal.coupling_temperatures()
    cold_temps = {k: np.full(len(initial[k]), ambient_K) for k in COUPLING_COMPONENTS}
    position = cycle.nut_position(0.0)
    friction_cold = solve(cold_temps, friction_load, position, "cold")
    cold_cases = by_load(cold_temps, position, friction_cold, "cold")
    mech_torque = friction_cold.nut_friction_torque_Nm
    speed0, _ = cycle.increment_signals(0.0, scenario.thermal.time_increment_s)
    torque = table.torque_Nm_at(speed0) if use_table else mech_torque
    recorder.sample(0.0, thermal, 0.0, position, torque, force=True)
    recorder.exchange(0.0, 0, position, friction_cold, torque)

    # 2. chunks. With the Stribeck table the thermal side never waits for the mechanics, so each
    # exchange's solve may run in a worker thread while the thermal model goes on (PARALLEL_MECHANICS;
    # the mechanical side sees the same calls in the same order, so the numbers are the same).
    state = friction_cold
    temps = initial
    speed = 0.0
    parallel = PARALLEL_MECHANICS and use_table and n_exchanges > 1
    worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="mechanics") if parallel else None
    in_flight: list[tuple[float, int, float, float, Future]] = []
    try:
        state, temps, speed, position, torque = _chunks(
            scenario, thermal, cycle, n_exchanges, use_table, table, ambient_K, friction_load,
            recorder, progress, solve, worker, in_flight, state, temps, speed, torque, mech_torque)
        for t_ex, index, z, tq, future in in_flight:
            state = future.result()
            recorder.exchange(t_ex, index, z, state, tq)
    finally:
        if worker is not None:
            worker.shutdown(wait=True, cancel_futures=True)
    recorder.sample(scenario.duration_s, thermal, speed, position, torque, force=not recorder.rows
                    or recorder.rows[-1]["time_s"] < scenario.duration_s - 1e-9)

    # 3. warm
    return _warm(scenario, cycle, loads, friction_load, friction_cold, cold_cases, state, temps, torque, thermal,
                 recorder, solve, by_load, n_exchanges, lambda: solves)


def _chunks(scenario, thermal, cycle, n_exchanges, use_table, table, ambient_K, friction_load,
            recorder, progress, solve, worker, in_flight, state, temps, speed, torque, mech_torque):
    """Step the thermal side chunk by chunk and solve the mechanics at each exchange."""
    position = cycle.nut_position(0.0)
    for k, steps in enumerate(time_grid(scenario.duration_s, n_exchanges, scenario.thermal.time_increment_s)):
        starts, speeds, positions = cycle.chunk_signals(scenario.duration_s * k / n_exchanges, steps)
        torques = (table.torque_Nm_at(speeds) if use_table
                   else np.full(len(steps), mech_torque))
        pending = 0.0
        for t, h, speed, position, torque in zip(starts.tolist(), steps, speeds.tolist(), positions.tolist(),
                                                 torques.tolist()):
            thermal.set_inputs(speed, position, torque, ambient_K)
            thermal.step(t, h)
            recorder.sample(t + h, thermal, speed, position, torque)
            pending += h
            if progress is not None and pending >= 600.0:
                progress(pending)
                pending = 0.0
        if progress is not None and pending:
            progress(pending)
        t = scenario.duration_s * (k + 1) / n_exchanges
        out = thermal.outputs()
        bad = [name for name in ("T1", "stored_energy_J") if name in out and not math.isfinite(out[name])]
        if bad and scenario.thermal.constant_temperatures_degC is None:
            raise SolverFailure(f"thermal model failed: non-finite {bad[0]} at t = {t:g} s")
        temps = thermal.coupling_temperatures()
        position = cycle.nut_position(t)
        if worker is not None:
            for *_, done in in_flight:
                if done.done() and done.exception() is not None:
                    raise done.exception()
            last = k == n_exchanges - 1  # the final state is kept for the plots: with its balls
            in_flight.append((t, k + 1, position, torque,
                              worker.submit(solve, temps, friction_load, position, f"exchange {k + 1}", last)))
            continue
        state = solve(temps, friction_load, position, f"exchange {k + 1}", balls=k == n_exchanges - 1)
        mech_torque = state.nut_friction_torque_Nm
        next_torque = mech_torque if not use_table else torque
        recorder.exchange(t, k + 1, position, state, next_torque)
    return state, temps, speed, position, torque


def _warm(scenario, cycle, loads, friction_load, friction_cold, cold_cases, state, temps, torque, thermal,
          recorder, solve, by_load, n_exchanges, solves):
    """Mechanics with the final temperatures: load cases and the nut at start / middle / end of travel."""
    final_position = cycle.nut_position(scenario.duration_s)
    warm_cases = by_load(temps, final_position, state, "warm")
    lo, hi = cycle.position_range_m()
    travel = {}
    warnings = []
    for name, z in (("start", lo), ("middle", 0.5 * (lo + hi)), ("end", hi)):
        if abs(z - final_position) < 1e-12:
            travel[name] = (z, state)
            continue
        try:  # auxiliary (thesis Fig. 52): a failure here costs the curve, not the run
            travel[name] = (z, solve(temps, friction_load, z, f"warm, nut at the {name} of its travel"))
        except (SolverFailure, ArithmeticError, RuntimeError, ValueError) as exc:
            warnings.append(f"contact pressure with the nut at the {name} of its travel: {exc}")
    return CouplingResult(
        recorder=recorder,
        load_cases=[LoadCaseResult(f, c, w) for f, c, w in zip(loads, cold_cases, warm_cases)],
        friction_cold=friction_cold, friction_warm=state, travel_positions=travel,
        final_thermal_outputs=thermal.outputs(), final_coupling_temperatures=temps,
        final_nut_position_m=final_position, final_nut_friction_torque_Nm=torque,
        exchange_steps=n_exchanges, mechanical_solves=solves(), extras={"warnings": warnings})
