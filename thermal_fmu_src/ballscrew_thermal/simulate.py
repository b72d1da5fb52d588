"""A standalone run of an operating cycle: per-increment inputs from the cycle, one blocked run of the
compiled loop, records assembled with NumPy afterwards."""
from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pandas as pd

from ballscrew_rig import PendulumCycle, UserInputError
from ballscrew_rig.friction_curve import FrictionCurve

from .cycle_plan import cycle_plan
from .inputs import ThermalInputs
from .outputs import SENSOR_NAMES, balance_rel, outputs, stored_energy_J
from .schedule import Schedule, build_schedule
from .state import ThermalState
from .stepper import RunBuffers, ThermalStepper
from .window_plans import window_plan


def nut_torque_function(nut_friction_torque_Nm) -> tuple[Callable, np.ndarray]:
    """(vectorised M_rn(|omega|) [N m], the speeds [rad/s] where it has kinks) of what
    ``ThermalModel.simulate`` accepts: a constant [N m], a
    :class:`~ballscrew_rig.friction_curve.FrictionCurve` (kinks at its speeds) or a function of
    |omega| (kinks unknown)."""
    if isinstance(nut_friction_torque_Nm, FrictionCurve):
        return nut_friction_torque_Nm.torque_Nm_at, np.asarray(nut_friction_torque_Nm.speeds_rad_s, dtype=float)
    if callable(nut_friction_torque_Nm):
        return nut_friction_torque_Nm, np.empty(0)
    try:
        value = float(nut_friction_torque_Nm)
    except (TypeError, ValueError):
        raise UserInputError(f"simulate 'nut_friction_torque_Nm' = {nut_friction_torque_Nm!r}; allowed: a number "
                             "[N m], a FrictionCurve or a function of |omega|") from None
    return (lambda w: np.full(np.shape(w), value)), np.empty(0)


def simulate(stepper: ThermalStepper, state: ThermalState, cycle, duration_s: float, *,
             nut_friction_torque_Nm: float | Callable = 0.0, ambient_temperature_K: float = 293.15,
             record_every_s: float = 60.0, cycle_time_offset_s: float = 0.0) -> pd.DataFrame:
    """Run ``cycle`` from ``state`` (advanced in place); see ``ThermalModel.simulate``.

    Each internal increment [t, t + dt] gets the mean of every heat source over the cycle's speed
    within it (:class:`~ballscrew_thermal.schedule.CycleHeat`: the time integral of
    M_rn(|omega(t)|) |omega(t)| and of the bearing heat, exact for the pendulum profile and a
    piecewise-linear torque curve), the nut path at ``nut_path_samples`` + 1 times for the moving
    contact and ``speed_samples`` speeds for convection; the record's inputs are the exact mean
    |omega| with the sign of omega at the midpoint, the nut position at the midpoint and the
    torque Q_ns / (nutScrewFactor mean|omega|) (0 in a whole-increment dwell).
    """
    _check_positive("record_every_s", record_every_s)
    system = stepper.system
    sched, dts = _schedule(system, cycle, duration_s, nut_friction_torque_Nm, ambient_temperature_K,
                           cycle_time_offset_s)
    amb = float(ambient_temperature_K)
    n_inc = dts.size
    n_rec = max(1, int(round(record_every_s / system.time_increment_s)))
    first = {"time_s": state.time_s}
    first.update(outputs(system, state))
    # records after every n_rec increments and after the last: the compiled loop stores the
    # temperatures there, so the run is not split at the records
    ends = np.minimum(np.arange(n_rec, n_inc + n_rec, n_rec), n_inc)
    record_at = np.full(n_inc, -1, dtype=np.int64)
    record_at[ends - 1] = np.arange(ends.size)
    records = np.empty((ends.size, state.temperatures_K.size))
    buffers = RunBuffers(np.empty((n_inc, 2)), record_at, records)
    time0 = state.time_s
    stepper.run(state, sched, amb, 0, n_inc, buffers)
    time_end = state.time_s
    table = _record_table(stepper, state, sched, buffers, first=first, ends=ends, dts=dts, time0=time0, amb=amb)
    state.time_s = time_end
    return pd.DataFrame(table, columns=list(first))


def advance(stepper: ThermalStepper, state: ThermalState, cycle, duration_s: float, *,
            nut_friction_torque_Nm: float | Callable = 0.0, ambient_temperature_K: float = 293.15,
            cycle_time_offset_s: float = 0.0) -> None:
    """:func:`simulate` with one record at the end, without making the records: ``state`` advanced
    through the same increments to the same bits (the energy accounts in one sum, as the one record
    of ``simulate`` does), for a caller that reads the state afterwards (a coupled step)."""
    sched, dts = _schedule(stepper.system, cycle, duration_s, nut_friction_torque_Nm, ambient_temperature_K,
                           cycle_time_offset_s)
    n_inc = dts.size
    buffers = RunBuffers(np.empty((n_inc, 2)), np.full(n_inc, -1, dtype=np.int64),
                         np.empty((0, state.temperatures_K.size)))
    stepper.run(state, sched, float(ambient_temperature_K), 0, n_inc, buffers)
    stepper.account(state, sched, buffers.losses, np.array([n_inc]))


def _schedule(system, cycle, duration_s: float, nut_friction_torque_Nm, ambient_temperature_K: float,
              cycle_time_offset_s: float) -> tuple[Schedule, np.ndarray]:
    """The schedule of a run of ``cycle`` and its increments' lengths [s] (inputs checked). A short
    window of a :class:`~ballscrew_rig.PendulumCycle` comes from a horizon of the cycle
    (:mod:`.window_plans`), any other from :func:`.cycle_plan.cycle_plan`."""
    _check_positive("duration_s", duration_s)
    torque_at, breaks = nut_torque_function(nut_friction_torque_Nm)
    plan = None
    if type(cycle) is PendulumCycle:
        plan = window_plan(system, cycle, duration_s, cycle_time_offset_s, torque_at, breaks)
    if plan is None:
        plan = cycle_plan(system, cycle, duration_s, cycle_time_offset_s, nut_friction_torque_Nm, torque_at, breaks)
    n_inc = plan.dts.size
    sources = plan.heat.sources_W(system.params)
    w = np.abs(plan.mean_speed)
    torque = np.divide(sources[:, 2], system.params.nut_screw_factor * w, out=np.zeros(n_inc), where=w > 0)
    ThermalInputs(0.0, float(plan.position[0]), 0.0, float(ambient_temperature_K))  # validates the ambient
    sched = build_schedule(system, plan.speed, plan.position, torque, sources, plan.dts, path=plan.path,
                           speed_samples=plan.speed_samples, speed_factors=plan.speed_factors)
    return sched, plan.dts


def _check_positive(key: str, value: float) -> None:
    """``value`` finite and > 0, else UserInputError naming ``key``."""
    if not (math.isfinite(value) and value > 0):
        raise UserInputError(f"simulate '{key}' = {value!r}; allowed: a finite number > 0")


def _record_table(stepper: ThermalStepper, state: ThermalState, sched: Schedule, buffers: RunBuffers, *,
                  first: dict, ends: np.ndarray, dts: np.ndarray, time0: float, amb: float) -> np.ndarray:
    """The rows of the records (as ``outputs()`` after each record's increments): ``first``, then
    the sensors, sources and losses of the increment that ends each record (``ends``, exclusive) and
    the energy accounts up to it, from model time ``time0`` [s] over the increments ``dts`` [s] (``state``'s accounts are advanced
    to the end of the run)."""
    system = stepper.system
    losses, records = buffers.losses, buffers.records
    sensors = (system.sensor_matrix @ records.T).T
    sensors[:, system.sensor_is_ambient] = amb
    names = list(first)
    col = {name: i for i, name in enumerate(names)}
    table = np.empty((ends.size + 1, len(names)))
    table[0] = list(first.values())
    table[1:, [col[k] for k in SENSOR_NAMES]] = sensors
    last = ends - 1
    for name, values in (("fixed_bearing_heat_W", sched.inc[last, 1]), ("loose_bearing_heat_W", sched.inc[last, 2]),
                         ("nut_screw_heat_W", sched.q_ns[last]), ("convective_loss_W", losses[last, 0]),
                         ("sink_loss_W", losses[last, 1])):
        table[1:, col[name]] = values
    accounts = [col[k] for k in ("time_s", "stored_energy_J", "heat_in_J", "heat_out_J", "energy_balance_rel")]
    totals = stepper.account(state, sched, losses, ends)
    stored = stored_energy_J(system, records)
    stored[-1] = stored_energy_J(system, records[-1])   # the last row is outputs() of the final state, to the bit
    heat_in, heat_out = totals[:, 0], totals[:, 1] + totals[:, 2]
    table[1:, accounts] = np.column_stack([time0 + np.cumsum(dts)[ends - 1], stored, heat_in, heat_out,
                                           balance_rel(stored, heat_in, heat_out)])
    return table
