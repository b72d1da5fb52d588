"""Slow, fully implicit reference stepper for verification, not for production runs (thesis Eq. 43).

Every increment assembles and factorises the whole matrix anew (scipy ``splu``), with the moving
nut-screw conductance, the actual convection and gap conductances inside the implicit matrix
(coefficients from the start-of-increment temperatures). It shares the model's system and the
correlations but none of its lagging, blocking or factorisation reuse, so comparing the two
isolates the error of those shortcuts.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from ballscrew_rig.vocabulary import AMBIENT_SENSORS, SENSOR_NAMES

from . import convection as cv
from .heat_sources import fixed_bearing_heat_W, loose_bearing_heat_W
from .model import ThermalModel
from .system import ThermalSystem


def implicit_reference_run(model: ThermalModel, cycle, duration_s: float, dt_s: float, *, nut_friction_torque_Nm,
                           ambient_temperature_K: float, record_every_s: float) -> pd.DataFrame:
    """Run ``cycle`` from the model's initial state with the fully implicit reference scheme.

    Inputs per increment: the sources at the increment's mean |omega| (an independent, first-order
    quadrature of the cycle's heat, which approaches the time integral ``ThermalModel.simulate``
    takes as the increment shrinks: at 0.1 s only increments with a ramp or dwell boundary differ)
    and the time-mean overlap of the nut's path within the increment.
    Returns time_s and T1..T18 [K] every ``record_every_s``.
    """
    s = model.system
    amb = float(ambient_temperature_K)
    ns, nn = s.nuts.n_segments, s.nuts.n_nuts
    p_seg, p_nut = s.pins[:ns], s.pins[ns:ns + nn]
    base = _base_matrix(s)
    cap = s.capacity
    T = np.full(s.network.n_nodes, s.initial_temperature_K)
    n_inc = int(math.ceil(duration_s / dt_s - 1e-9))
    n_rec = max(1, int(round(record_every_s / dt_s)))
    rows = [(0.0, *(s.sensor_matrix @ T))]
    for k in range(n_inc):
        t0, t1 = k * dt_s, min((k + 1) * dt_s, duration_s)
        dt = t1 - t0
        w = float((cycle.angle_travelled(t1) - cycle.angle_travelled(t0)) / dt)
        torque = float(nut_friction_torque_Nm(w)) if callable(nut_friction_torque_Nm) else float(nut_friction_torque_Nm)
        conv = s.convection.weights_T @ (_convection_h(s, T, w, amb) * s.convection.area_m2)
        frac = np.arange(s.nut_path_samples + 1) / s.nut_path_samples
        path = np.asarray(cycle.nut_position(t0 + dt * frac), dtype=float)[None, :]
        overlap = s.mean_overlap(path)[0]      # time-mean over the nut's path in the increment
        g = overlap * s.nuts.conductance_per_m[:, None]
        moving = (p_nut.T @ sp.diags(g.sum(1)) @ p_nut + p_seg.T @ sp.diags(g.sum(0)) @ p_seg
                  - p_nut.T @ sp.csr_matrix(g) @ p_seg - p_seg.T @ sp.csr_matrix(g.T) @ p_nut)
        q = _sources_W(s, w, torque, overlap) + (conv + s.ground) * amb
        K = (sp.diags(cap) + dt * (base + sp.diags(conv) + _gap_matrix(s, T) + moving)).tocsc()
        T = splu(K).solve(cap * T + dt * q)
        if (k + 1) % n_rec == 0 or k == n_inc - 1:
            rows.append((t1, *(s.sensor_matrix @ T)))
    df = pd.DataFrame(rows, columns=["time_s", *SENSOR_NAMES])
    for col in AMBIENT_SENSORS:
        df[col] = amb
    return df


def _gap_rows(s: ThermalSystem) -> sp.csr_matrix:
    """The rows of P of both sides of every gap (after the segments and the nut bores)."""
    return s.pins[s.nuts.n_segments + s.nuts.n_nuts:]


def _base_matrix(s: ThermalSystem) -> sp.csr_matrix:
    """The system's K without the reference convection and the reference gap conductances [W/K]."""
    n, gap_rows = s.network.n_nodes, _gap_rows(s)
    gap_ref = sp.csr_matrix((n, n))
    for k, g in enumerate(s.gap_reference_W_K):
        v = gap_rows[2 * k] - gap_rows[2 * k + 1]
        gap_ref = gap_ref + g * (v.T @ v)
    return s.stiffness - sp.diags(s.convection.nodal_ref) - gap_ref


def _convection_h(s: ThermalSystem, T: np.ndarray, w: float, amb: float) -> np.ndarray:
    """Convection coefficients [W/(m^2 K)] at the surface temperatures of ``T`` [K] and the speed
    ``w`` [rad/s]: Table 1, max(moving, still)."""
    net = s.network
    t_surf = s.convection.weights @ T
    h = np.empty(len(net.convection))
    nut_speed = w * s.rig.spindle.thread.lead_m / (2 * math.pi)
    for j, surf in enumerate(net.convection):
        speed = w if surf.motion == "spindle" else nut_speed if surf.motion == "nut" else 0.0
        h[j] = cv.heat_transfer_coefficient(surf.still_case, surf.still_length_m, 0.0, float(t_surf[j]), amb)
        if speed > 0:
            h[j] = max(h[j], cv.heat_transfer_coefficient(surf.moving_case, surf.moving_length_m, speed,
                                                          float(t_surf[j]), amb))
    return h


def _gap_matrix(s: ThermalSystem, T: np.ndarray) -> sp.csr_matrix:
    """The gaps' conductances at the PIN temperatures of ``T`` [K], as an (n, n) matrix [W/K]."""
    n, gap_rows, first = s.network.n_nodes, _gap_rows(s), s.nuts.n_segments + s.nuts.n_nuts
    pm = s.pins @ T
    gap = sp.csr_matrix((n, n))
    for j, gp in enumerate(s.network.gaps):
        ta, tb = pm[first + 2 * j], pm[first + 2 * j + 1]
        v = gap_rows[2 * j] - gap_rows[2 * j + 1]
        gap = gap + cv.h_horizontal_gap(gp.width_m, max(ta, tb), min(ta, tb)) * gp.area_m2 * (v.T @ v)
    return gap


def _sources_W(s: ThermalSystem, w: float, torque: float, overlap: np.ndarray) -> np.ndarray:
    """Nodal heat sources [W] at the speed ``w`` [rad/s] and nut friction torque [N m]: bearings into
    the dummies, Q_ns half into the nut bores, half into the segments under the nuts by ``overlap``."""
    rig, p, ns = s.rig, s.params, s.nuts.n_segments
    q_fix = fixed_bearing_heat_W(rig, p, w)
    q_loose = loose_bearing_heat_W(rig, p, w)
    q_ns = torque * w * p.nut_screw_factor
    seg_q = (0.5 * q_ns * s.nuts.heat_share / s.nuts.length_m) @ overlap
    return s.fixed_source * q_fix + s.loose_source * q_loose + s.nuts.source * 0.5 * q_ns + s.pins[:ns].T @ seg_q
