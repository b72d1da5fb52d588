"""One co-simulation in progress: both sides, the recorder and what the last exchange handed on.

The coupling algorithms (:mod:`.algorithms`) drive a run only through :meth:`Session.advance`
(one exchange interval: the thermal side along the cycle, then one mechanical solve) and
:meth:`Session.snapshot` / :meth:`Session.restore` (rollback of both sides and of the recorder).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ballscrew_rig.cycle import split_increments
from ballscrew_rig.friction_curve import FrictionCurve

from .plan import CouplingPlan
from .protocol import MechanicalResult, MechanicalSide, SolverFailure, ThermalSide
from .recorder import Recorder


@dataclass(frozen=True)
class Exchange:
    """The end of one exchange interval."""

    time_s: float
    index: int
    temperatures: dict[str, np.ndarray]
    state: MechanicalResult
    curve_fed: FrictionCurve
    """The friction curve the thermal side was fed over the interval (the previous exchange's)."""


@dataclass(frozen=True)
class Snapshot:
    thermal: Any
    mechanical: Any
    recorder_mark: tuple
    handover: tuple


class Session:
    """Both sides of one run, stepped exchange interval by exchange interval."""

    def __init__(self, plan: CouplingPlan, thermal: ThermalSide, mechanical: MechanicalSide, recorder: Recorder,
                 progress: Callable[[float], None] | None = None) -> None:
        self.plan = plan
        self.thermal = thermal
        self.mechanical = mechanical
        self.recorder = recorder
        self.progress = progress
        self.solves = 0
        # handed on from exchange to exchange (part of a snapshot)
        self.index = 0
        self.curve: FrictionCurve | None = None
        self.last: Exchange | None = None
        self.position = plan.cycle.nut_position(0.0)

    # -- the mechanics ---------------------------------------------------------------------------
    def sensor_holder_temperature_K(self, outputs: dict[str, float] | None = None) -> float:
        """Temperature of the displacement sensor's holder [K]: the mean of the outer support-nut
        sensors T3 and T4 (thesis §3.2) of the thermal side's ``outputs`` (default: read now); the
        initial temperature without a thermal model."""
        if not self.plan.check_thermal:
            return self.plan.initial_K
        out = self.thermal.outputs() if outputs is None else outputs
        return 0.5 * (out["T3"] + out["T4"])

    def solve(self, temps: dict[str, np.ndarray], load_N: float, position_m: float, what: str,
              holder_K: float, balls: bool = True) -> MechanicalResult:
        """One mechanical solve; non-finite results raise :class:`SolverFailure`."""
        self.mechanical.set_inputs(temps, load_N, self.plan.mechanics_speed_rad_s, position_m, holder_K)
        res = self.mechanical.solve(balls=balls)
        self.solves += 1
        if not (math.isfinite(res.displacement_m) and math.isfinite(res.preload_force_N)
                and math.isfinite(res.sensor_displacement_m) and np.all(np.isfinite(res.nut_friction_curve_Nm))):
            raise SolverFailure(f"mechanical model failed ({what}, axial load {load_N:g} N, nut at "
                                f"{position_m * 1000:.1f} mm): non-finite result (residual {res.residual_N:g} N "
                                f"after {res.iterations} iterations)")
        return res

    def by_load(self, temps: dict[str, np.ndarray], holder_K: float, state: MechanicalResult, state_position_m: float,
                what: str, position_m: float) -> list[MechanicalResult]:
        """Every load case with the nut at ``position_m``, each with its load on the nut (the plan's
        ``nut_loads_N``; ``state``, the friction load case at ``state_position_m``, is reused where
        it is one of them)."""
        reuse = abs(state_position_m - position_m) < 1e-12
        return [state if reuse and load == self.plan.friction_load_N else
                self.solve(temps, load, position_m, what, holder_K) for load in self.plan.nut_loads_N]

    def start(self, cold: MechanicalResult) -> None:
        """The cold state at t = 0 (recorded as exchange 0): its curve is fed over the first interval."""
        plan = self.plan
        self.curve = plan.curve(cold.nut_friction_curve_Nm)
        speed0 = plan.cycle.spindle_speed(0.0)
        self.recorder.sample(0.0, self.thermal, speed0, self.position, self.curve.torque_Nm_at(speed0), force=True)
        self.recorder.exchange(0.0, 0, self.position, cold, self.curve.torque_Nm_at(plan.mechanics_speed_rad_s))

    # -- one exchange interval -----------------------------------------------------------------
    def advance(self, t0_s: float, t1_s: float, balls: bool = False, curve: FrictionCurve | None = None) -> Exchange:
        """Step the thermal side along the cycle from ``t0_s`` to ``t1_s`` and solve the mechanics at ``t1_s``.

        The thermal side is fed the curve of the last exchange, or ``curve`` (the iterative
        algorithm's guess). It is stepped in chunks of whole thermal increments from ``t0_s`` that
        end where the recorder samples (``outputs.record_every_s``, GIF frames) and at ``t1_s``, so
        the increments are those of one ``ThermalModel.simulate`` over the interval.
        """
        plan = self.plan
        fed = self.curve if curve is None else curve
        self.thermal.set_inputs(fed, plan.ambient_K)
        ends = t0_s + np.cumsum(split_increments(t1_s - t0_s, plan.increment_s))
        ends[-1] = t1_s
        chunk_start = t0_s
        for i, end in enumerate(ends.tolist()):
            if i < len(ends) - 1 and not self.recorder.due(end):
                continue
            self.thermal.step(chunk_start, end - chunk_start)
            speed = plan.cycle.spindle_speed(end)
            self.recorder.sample(end, self.thermal, speed, plan.cycle.nut_position(end), fed.torque_Nm_at(speed))
            if self.progress is not None:
                self.progress(end - chunk_start)
            chunk_start = end
        out = self.thermal.outputs()
        bad = [name for name in ("T1", "stored_energy_J") if name in out and not math.isfinite(out[name])]
        if bad and plan.check_thermal:
            raise SolverFailure(f"thermal model failed: non-finite {bad[0]} at t = {t1_s:g} s")
        temps = self.thermal.coupling_temperatures()
        self.position = plan.cycle.nut_position(t1_s)
        self.index += 1
        state = self.solve(temps, plan.friction_load_N, self.position, f"exchange {self.index}",
                           self.sensor_holder_temperature_K(out), balls=balls)
        self.curve = plan.curve(state.nut_friction_curve_Nm)
        self.recorder.exchange(t1_s, self.index, self.position, state,
                               self.curve.torque_Nm_at(plan.mechanics_speed_rad_s))
        self.last = Exchange(t1_s, self.index, temps, state, fed)
        return self.last

    def final_sample(self) -> None:
        """The row at the end of the run (unless the last chunk recorded it)."""
        end = self.plan.duration_s
        rows = self.recorder.rows
        if rows and rows[-1]["time_s"] >= end - 1e-9:
            return
        speed = self.plan.cycle.spindle_speed(end)
        self.recorder.sample(end, self.thermal, speed, self.position, self.last.curve_fed.torque_Nm_at(speed),
                             force=True)

    # -- rollback -------------------------------------------------------------------------------
    def snapshot(self) -> Snapshot:
        return Snapshot(self.thermal.get_state(), self.mechanical.get_state(), self.recorder.mark(),
                        (self.index, self.curve, self.last, self.position))

    def restore(self, snap: Snapshot) -> None:
        """Both sides and the recorder back to ``snap`` (which stays valid)."""
        self.thermal.set_state(snap.thermal)
        self.mechanical.set_state(snap.mechanical)
        self.recorder.discard_since(snap.recorder_mark)
        self.index, self.curve, self.last, self.position = snap.handover

    def release(self, snap: Snapshot) -> None:
        self.thermal.release_state(snap.thermal)
        self.mechanical.release_state(snap.mechanical)
