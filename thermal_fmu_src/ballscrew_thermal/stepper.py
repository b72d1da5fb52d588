"""Implicit Euler time stepping of a ``ThermalSystem``, advancing a ``ThermalState`` (thesis Eq. 43):

    (MB + dt K) T_new = MB T_old + dt (q + lagged terms).

What changes during a run acts without refactorising (see :mod:`ballscrew_thermal.model`): the
convection correction -(h - h_ref) A w (T_old - T_inf), the frozen gap fluxes and the moving
nut-screw conductance, all explicit (lagged one increment), all moving heat between nodes in equal
and opposite amounts. The convection refreshes (every ``convection_update_interval_s`` of model
time, and whenever the ambient changes) and the increments between them run in one call of the
compiled loop per run of equal increment lengths (:func:`ballscrew_thermal.kernel.run_blocks`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ballscrew_rig import UserInputError

from .heat_sources import fixed_bearing_heat_W, loose_bearing_heat_W, nut_screw_heat_W
from .inputs import ThermalInputs, check_positions, unchecked_inputs
from .kernel import refresh_convection, run_blocks
from .nut_paths import NutPaths
from .schedule import Schedule, build_schedule, held_sources_W
from .state import ThermalState
from .system import ThermalSystem

@dataclass(frozen=True)
class RunBuffers:
    """Where :meth:`ThermalStepper.run` writes, indexed by the schedule's increments (see
    :func:`ballscrew_thermal.kernel.run_increments`).

    Attributes
    ----------
    losses
        Convective and sink loss [W] of every increment, shape (increments, 2).
    record_at
        Per increment the row of ``records`` that gets the temperatures after it, -1 for none (int64).
    records
        Node temperatures [K], shape (records, nodes).
    """

    losses: np.ndarray
    record_at: np.ndarray
    records: np.ndarray


class ThermalStepper:
    """Advances states of one system (holds no state itself, only a scratch copy of the node rows).

    Parameters
    ----------
    system
        The ``ThermalSystem``.
    """

    def __init__(self, system: ThermalSystem) -> None:
        self.system = system
        s, c = system, system.convection
        # the ``model`` argument of kernel.run_blocks (a scratch copy of the node rows: the base-source
        # row is filled per block)
        self._kernel_model = (s.node_rows.copy(), s.operators, c.kind, c.h_ref, c.area_m2, s.nuts.kernel_rows,
                              s.nuts.segment_grid, s.nuts.n_segments, c.nodal_ref + s.ground, c.cases, c.lengths,
                              s.gap_table, s.nuts.n_segments + s.nuts.n_nuts, s.air_rows)

    # ------------------------------------------------------------------------------------------
    # inputs -> sources, convection
    # ------------------------------------------------------------------------------------------
    def refresh_convection(self, state: ThermalState) -> None:
        """Re-evaluate free convection, forced coefficients at unit speed and gap conductances at
        the state's surface temperatures (air data at the film temperature), compiled
        (:func:`ballscrew_thermal.kernel.refresh_convection`)."""
        s = self.system
        refresh_convection(state.temperatures_K, float(state.inputs.ambient_temperature_K), s.operators,
                           s.convection.cases, s.convection.lengths, s.gap_table, s.nuts.n_segments + s.nuts.n_nuts,
                           s.air_rows, state.h_still, state.h_move_free, state.h_coef, state.gap_lag, state.gap_flux)
        state.refreshed_at_s = state.time_s

    def apply_inputs(self, state: ThermalState, inputs: ThermalInputs, rates: bool = True) -> None:
        """Make ``inputs`` current (convection refresh when the ambient changes; heat-flow rates for
        the outputs unless ``rates`` is False, when the increments that follow set them)."""
        check_positions(np.array([inputs.nut_position_m]), self.system.nuts.position_range_m)
        old = state.inputs
        state.inputs = inputs
        if old is None or old.ambient_temperature_K != inputs.ambient_temperature_K:
            self.refresh_convection(state)
        if not rates:
            return
        p, rig = self.system.params, self.system.rig
        w = abs(inputs.spindle_speed_rad_s)
        state.heat_flows_W.update(fixed_bearing_heat_W=fixed_bearing_heat_W(rig, p, w),
                                  loose_bearing_heat_W=loose_bearing_heat_W(rig, p, w),
                                  nut_screw_heat_W=nut_screw_heat_W(inputs.nut_friction_torque_Nm, w,
                                                                    p.nut_screw_factor))

    # ------------------------------------------------------------------------------------------
    # time stepping
    # ------------------------------------------------------------------------------------------
    def step(self, state: ThermalState, dt_s: float, inputs: ThermalInputs) -> None:
        """Advance by dt_s [s] (> 0) with the inputs held constant: as many internal increments as
        fit, and a shorter last one (its own factorisation) for the rest."""
        if not (isinstance(dt_s, (int, float, np.floating)) and math.isfinite(dt_s) and dt_s > 0):
            raise UserInputError(f"step 'dt_s' = {dt_s!r}; allowed: a finite number > 0")
        if not isinstance(inputs, ThermalInputs):
            raise UserInputError(f"step 'inputs' = {type(inputs).__name__}; allowed: ThermalInputs")
        h = self.system.time_increment_s
        n_full = int(math.floor(dt_s / h + 1e-9))
        rest = dt_s - n_full * h
        dts = [h] * n_full + ([rest] if rest > 1e-9 * h else [])
        n = len(dts)
        self.apply_inputs(state, inputs, rates=n == 0)
        if n == 0:
            return
        speed, torque = np.full(n, float(inputs.spindle_speed_rad_s)), np.full(n, float(inputs.nut_friction_torque_Nm))
        position = float(inputs.nut_position_m)
        sched = build_schedule(self.system, speed, np.full(n, position), torque, held_sources_W(self.system, speed, torque),
                               np.array(dts), path=NutPaths.at_rest(position, n))
        losses = np.empty((n, 2))
        self.run(state, sched, float(inputs.ambient_temperature_K), 0, n,
                 RunBuffers(losses, np.full(n, -1, dtype=np.int64), np.empty((0, state.temperatures_K.size))))
        self.account(state, sched, losses, np.array([n]))

    def run(self, state: ThermalState, sched: Schedule, ambient: float, k: int, stop: int, out: RunBuffers) -> None:
        """Increments k..stop-1 of a schedule, in blocks between convection refreshes (losses [W] of
        every increment into ``out.losses``, the records of ``out.record_at`` into ``out.records``): one
        compiled call (:func:`ballscrew_thermal.kernel.run_blocks`) per run of equal increment lengths
        (one factor each; usually the whole schedule); the energy accounts are left to :meth:`account`.
        The convection is refreshed before the first block if the ambient changed."""
        if stop <= k:
            return
        s = self.system
        clock = np.array([state.time_s, state.refreshed_at_s])
        if state.inputs is None or state.inputs.ambient_temperature_K != ambient:
            clock[1] = -np.inf
        settings = (s.convection_update_interval_s, s.time_increment_s)
        lagged = (state.h_still, state.h_move_free, state.h_coef, state.gap_lag, state.gap_flux)
        for a, b in _equal_runs(sched.inc[k:stop, 0]):
            a, b = k + a, k + b
            run_blocks(s.factor(sched.inc[a, 0]).envelope, state.temperatures_K, ambient, clock, settings,
                       self._kernel_model, (sched.inc[a:b], sched.speed_power[a:b], sched.moving[a:b],
                                            sched.paths.ids[a:b], sched.paths.table),
                       lagged, (out.losses[a:b], out.record_at[a:b], out.records))
        state.time_s, state.refreshed_at_s = float(clock[0]), float(clock[1])
        last = stop - 1
        state.heat_flows_W.update(fixed_bearing_heat_W=float(sched.inc[last, 1]),
                                  loose_bearing_heat_W=float(sched.inc[last, 2]), nut_screw_heat_W=float(sched.q_ns[last]))
        state.inputs = unchecked_inputs(float(sched.speed[last]), float(sched.position[last]),
                                        float(sched.torque[last]), ambient)

    @staticmethod
    def account(state: ThermalState, sched: Schedule, losses: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """Energy accounts [J] after the increments 0..e-1 of a schedule that ran, for every e of
        ``ends`` (increasing, the last the schedule's length): (len(ends), 3) heat in, convective and
        sink loss, the running sums of the increments' energies (one cumulative sum each, not a loop
        over the records). ``state``'s accounts and loss rates [W] become those after the last."""
        dts = sched.inc[:, 0]
        energies = np.column_stack([dts * (sched.inc[:, 1] + sched.inc[:, 2] + sched.q_ns), dts * losses[:, 0],
                                    dts * losses[:, 1]])
        totals = np.cumsum(energies, axis=0)[np.asarray(ends) - 1]
        totals += (state.heat_in_J, state.convective_out_J, state.sink_out_J)
        state.heat_in_J, state.convective_out_J, state.sink_out_J = map(float, totals[-1])
        state.heat_flows_W.update(convective_loss_W=float(losses[-1, 0]), sink_loss_W=float(losses[-1, 1]))
        return totals


def _equal_runs(dts: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of the runs of equal increment lengths in ``dts``."""
    if dts.size == 1 or dts[0] == dts[-1] and (dts == dts[0]).all():     # the usual block: one run
        return [(0, dts.size)]
    cut = np.flatnonzero(dts[1:] != dts[:-1]) + 1
    edges = [0, *cut.tolist(), dts.size]
    return list(zip(edges[:-1], edges[1:]))
