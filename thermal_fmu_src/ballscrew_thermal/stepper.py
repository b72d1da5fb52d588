"""Implicit Euler time stepping of a ``ThermalSystem``, advancing a ``ThermalState`` (thesis Eq. 43):

    (MB + dt K) T_new = MB T_old + dt (q + lagged terms).

What changes during a run acts without refactorising (see :mod:`ballscrew_thermal.model`): the
convection correction -(h - h_ref) A w (T_old - T_inf), the frozen gap fluxes and the moving
nut-screw conductance, all explicit (lagged one increment), all moving heat between nodes in equal
and opposite amounts. The increments between two convection refreshes (every
``convection_update_interval_s`` of model time, and whenever the ambient changes) run in one call
of the compiled loop per run of equal increment lengths (:func:`ballscrew_thermal.kernel.run_increments`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ballscrew_rig import UserInputError

from .heat_sources import fixed_bearing_heat_W, loose_bearing_heat_W, nut_screw_heat_W
from .inputs import ThermalInputs, check_positions, unchecked_inputs
from .kernel import NODE_ROWS, refresh_convection, run_increments
from .schedule import Schedule, build_schedule, held_sources_W
from .state import ThermalState
from .system import ThermalSystem

_BASE_ROW = NODE_ROWS.index("base_source")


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
        self._nodes = system.node_rows.copy()     # base_source row filled per block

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
        sched = build_schedule(self.system, speed, np.full(n, float(inputs.nut_position_m)), torque,
                               held_sources_W(self.system, speed, torque), np.array(dts))
        losses = np.empty((n, 2))
        self.run(state, sched, float(inputs.ambient_temperature_K), 0, n,
                 RunBuffers(losses, np.full(n, -1, dtype=np.int64), np.empty((0, state.temperatures_K.size))))
        self.account(state, sched, losses, 0, n)

    def run(self, state: ThermalState, sched: Schedule, ambient: float, k: int, stop: int, out: RunBuffers) -> None:
        """Increments k..stop-1 of a schedule, in blocks between convection refreshes (losses [W] of
        every increment into ``out.losses``, the records of ``out.record_at`` into ``out.records``, see
        :func:`ballscrew_thermal.kernel.run_increments`); the energy accounts are left to
        :meth:`account`."""
        interval = self.system.convection_update_interval_s
        dts = sched.inc[:, 0]
        # the cumulative sums below cover only the increments that can fit into a refresh interval
        # (the same prefix of the cumulative sum: the same block lengths, without O(B^2) work)
        d_min = float(dts[k:stop].min()) if stop > k else 1.0
        while k < stop:
            if state.inputs is None or state.inputs.ambient_temperature_K != ambient or \
                    state.time_s - state.refreshed_at_s >= interval - 1e-9:
                state.inputs = unchecked_inputs(float(sched.speed[k]), float(sched.position[k]),
                                                float(sched.torque[k]), ambient)
                self.refresh_convection(state)
            m = 1
            if stop - k > 1:
                left = interval - (state.time_s - state.refreshed_at_s)
                x = left + 1e-9 * self.system.time_increment_s
                window = min(stop, max(k + 1, k + int(x / d_min) + 2)) if x < (stop - k) * d_min else stop
                m = int(np.searchsorted(np.cumsum(dts[k:window]), x, side="right"))
                m = max(1, min(m, stop - k))
            self._block(state, sched, ambient, k, k + m, out)
            k += m

    def _block(self, state: ThermalState, sched: Schedule, ambient: float, k0: int, k1: int, out: RunBuffers) -> None:
        """Advance increments k0..k1-1 of a schedule within one convection refresh: the compiled loop
        (one call per run of equal increments)."""
        s = self.system
        conv = np.array([state.h_still, state.h_move_free, state.h_coef, s.convection.h_ref, s.convection.area_m2])
        nodes = self._nodes
        nodes[_BASE_ROW] = (s.convection.nodal_ref + s.ground) * ambient + state.gap_flux
        inc = sched.inc[k0:k1]
        for a, b in _equal_runs(inc[:, 0]):
            run_increments(s.factor(inc[a, 0]).envelope, state.temperatures_K, ambient, nodes, s.operators,
                           inc[a:b], sched.speed_power[k0 + a:k0 + b], sched.moving[k0 + a:k0 + b],
                           s.convection.kind, conv, sched.paths[k0 + a:k0 + b], s.nuts.kernel_rows,
                           s.nuts.segment_grid, s.nuts.n_segments, out.losses[k0 + a:k0 + b],
                           out.record_at[k0 + a:k0 + b], out.records)
        last = k1 - 1
        state.heat_flows_W.update(fixed_bearing_heat_W=float(inc[-1, 1]), loose_bearing_heat_W=float(inc[-1, 2]),
                                  nut_screw_heat_W=float(sched.q_ns[last]))
        state.inputs = unchecked_inputs(float(sched.speed[last]), float(sched.position[last]),
                                        float(sched.torque[last]), ambient)
        state.time_s += float(inc[:, 0].sum())

    @staticmethod
    def account(state: ThermalState, sched: Schedule, losses: np.ndarray, a: int, b: int) -> None:
        """Energy accounts [J] and the loss rates [W] of increments a..b-1 (after they ran)."""
        inc = sched.inc[a:b]
        dts = inc[:, 0]
        state.heat_in_J += float(dts @ (inc[:, 1] + inc[:, 2] + sched.q_ns[a:b]))
        state.convective_out_J += float(dts @ losses[a:b, 0])
        state.sink_out_J += float(dts @ losses[a:b, 1])
        state.heat_flows_W.update(convective_loss_W=float(losses[b - 1, 0]), sink_loss_W=float(losses[b - 1, 1]))


def _equal_runs(dts: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of the runs of equal increment lengths in ``dts``."""
    if dts.size == 1 or dts[0] == dts[-1] and (dts == dts[0]).all():     # the usual block: one run
        return [(0, dts.size)]
    cut = np.flatnonzero(dts[1:] != dts[:-1]) + 1
    edges = [0, *cut.tolist(), dts.size]
    return list(zip(edges[:-1], edges[1:]))
