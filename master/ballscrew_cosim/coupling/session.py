"""One co-simulation in progress: both sides, the recorder and what the last exchange handed on.

The coupling algorithms (:mod:`.algorithms`) drive a run only through :meth:`Session.advance`
(one exchange interval: thermal increments, then one mechanical solve) and
:meth:`Session.snapshot` / :meth:`Session.restore` (rollback of both sides and of the recorder).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ballscrew_rig.cycle import split_increments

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
    torque_fed_Nm: float
    """The torque the thermal side was fed over the interval (feedback: the previous exchange's)."""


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
        self.mechanical_torque_Nm = 0.0
        self.last: Exchange | None = None
        self.speed = 0.0
        self.position = plan.cycle.nut_position(0.0)
        self.torque = 0.0

    # -- the mechanics ---------------------------------------------------------------------------
    def solve(self, temps: dict[str, np.ndarray], load_N: float, position_m: float, what: str,
              balls: bool = True) -> MechanicalResult:
        """One mechanical solve; non-finite results raise :class:`SolverFailure`."""
        self.mechanical.set_inputs(temps, load_N, self.plan.mechanics_speed_rad_s, position_m)
        res = self.mechanical.solve(balls=balls)
        self.solves += 1
        if not (math.isfinite(res.displacement_m) and math.isfinite(res.preload_force_N)
                and math.isfinite(res.nut_friction_torque_Nm)):
            raise SolverFailure(f"mechanical model failed ({what}, axial load {load_N:g} N, nut at "
                                f"{position_m * 1000:.1f} mm): non-finite result (residual {res.residual_N:g} N "
                                f"after {res.iterations} iterations)")
        return res

    def by_load(self, temps: dict[str, np.ndarray], position_m: float, state: MechanicalResult,
                what: str) -> list[MechanicalResult]:
        return [state if load == self.plan.friction_load_N else self.solve(temps, load, position_m, what)
                for load in self.plan.loads_N]

    def start(self, cold: MechanicalResult) -> None:
        """The cold state at t = 0 (recorded as exchange 0)."""
        plan = self.plan
        self.mechanical_torque_Nm = cold.nut_friction_torque_Nm
        speed0, _ = plan.cycle.increment_signals(0.0, plan.increment_s)
        self.torque = float(plan.torque_source.torques(np.array([speed0]), self.mechanical_torque_Nm)[0])
        self.recorder.sample(0.0, self.thermal, 0.0, self.position, self.torque, force=True)
        self.recorder.exchange(0.0, 0, self.position, cold, self.torque)

    # -- one exchange interval -----------------------------------------------------------------
    def advance(self, t0_s: float, t1_s: float, balls: bool = False, torque_Nm: float | None = None) -> Exchange:
        """Step the thermal side from ``t0_s`` to ``t1_s`` and solve the mechanics at ``t1_s``.

        ``torque_Nm`` replaces the mechanical torque of the last exchange as the thermal side's
        torque (the iterative algorithm's guess; ignored with the measured curve)."""
        plan = self.plan
        steps = split_increments(t1_s - t0_s, plan.increment_s)
        starts, speeds, positions = plan.cycle.chunk_signals(t0_s, steps)
        fed = self.mechanical_torque_Nm if torque_Nm is None else torque_Nm
        torques = plan.torque_source.torques(speeds, fed)
        pending = 0.0
        for t, h, speed, position, torque in zip(starts.tolist(), steps, speeds.tolist(), positions.tolist(),
                                                 torques.tolist()):
            self.thermal.set_inputs(speed, position, torque, plan.ambient_K)
            self.thermal.step(t, h)
            self.recorder.sample(t + h, self.thermal, speed, position, torque)
            pending += h
            if self.progress is not None and pending >= 600.0:
                self.progress(pending)
                pending = 0.0
        if self.progress is not None and pending:
            self.progress(pending)
        self.speed, self.torque = speed, torque
        out = self.thermal.outputs()
        bad = [name for name in ("T1", "stored_energy_J") if name in out and not math.isfinite(out[name])]
        if bad and plan.check_thermal:
            raise SolverFailure(f"thermal model failed: non-finite {bad[0]} at t = {t1_s:g} s")
        temps = self.thermal.coupling_temperatures()
        self.position = plan.cycle.nut_position(t1_s)
        self.index += 1
        state = self.solve(temps, plan.friction_load_N, self.position, f"exchange {self.index}", balls=balls)
        self.mechanical_torque_Nm = state.nut_friction_torque_Nm
        self.recorder.exchange(t1_s, self.index, self.position, state,
                               plan.torque_source.to_thermal(torque, state.nut_friction_torque_Nm))
        self.last = Exchange(t1_s, self.index, temps, state, fed)
        return self.last

    # -- rollback -------------------------------------------------------------------------------
    def snapshot(self) -> Snapshot:
        return Snapshot(self.thermal.get_state(), self.mechanical.get_state(), self.recorder.mark(),
                        (self.index, self.mechanical_torque_Nm, self.last, self.speed, self.position, self.torque))

    def restore(self, snap: Snapshot) -> None:
        """Both sides and the recorder back to ``snap`` (which stays valid)."""
        self.thermal.set_state(snap.thermal)
        self.mechanical.set_state(snap.mechanical)
        self.recorder.discard_since(snap.recorder_mark)
        self.index, self.mechanical_torque_Nm, self.last, self.speed, self.position, self.torque = snap.handover

    def release(self, snap: Snapshot) -> None:
        self.thermal.release_state(snap.thermal)
        self.mechanical.release_state(snap.mechanical)
