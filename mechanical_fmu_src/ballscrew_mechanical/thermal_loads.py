"""Thermal loads of the mechanical model: element temperatures, thermal load vectors, radial expansion (thesis §6.3, §6.4.1).

Element temperature = the temperature mapped from the coupling nodes (§6.3, :mod:`.mapping`); thermal
strain alpha (T - T_assembly), T_assembly the rig's ``assembly_temperature_degC`` at which its
dimensions and preload hold (MTPlus: its standard temperature 20 degC, §6.4.1).
"""
from __future__ import annotations

import numpy as np
from ballscrew_rig import UserInputError
from ballscrew_rig.vocabulary import COUPLING_COMPONENTS as COMPONENTS

from . import beams, mapping


def check_coupling_nodes(nodes) -> dict | None:
    """The coupling nodes per component as finite (N, 2) arrays of (z, r) [m] (None stays None)."""
    if nodes is None:
        return None
    if not isinstance(nodes, dict):
        raise UserInputError(f"coupling_nodes: value of type {type(nodes).__name__}; allowed: a dict with keys "
                             f"{', '.join(COMPONENTS)}")
    out = {}
    for key in COMPONENTS:
        if key not in nodes:
            raise UserInputError(f"coupling_nodes: missing key '{key}'; allowed keys: {', '.join(COMPONENTS)}")
        a = np.asarray(nodes[key], float)
        if a.ndim != 2 or a.shape[1] != 2 or a.shape[0] == 0 or not np.all(np.isfinite(a)):
            raise UserInputError(f"coupling_nodes['{key}']: shape {a.shape}; allowed: a finite (N, 2) array of (z, r) [m]")
        out[key] = a
    extra = set(nodes) - set(COMPONENTS)
    if extra:
        raise UserInputError(f"coupling_nodes: unknown keys {sorted(extra)}; allowed: {', '.join(COMPONENTS)}")
    return out


def uniform(bodies: dict, temperature_K: float) -> dict:
    """Every element of every body at ``temperature_K`` [K]."""
    return {name: np.full(len(b.sections), temperature_K) for name, b in bodies.items()}


def per_element(bodies: dict, element_temperatures_K: dict) -> dict:
    """Element temperatures given as a scalar or an array per body, as one array per body [K]."""
    return {name: np.broadcast_to(np.asarray(element_temperatures_K[name], float), (len(b.sections),)).copy()
            for name, b in bodies.items()}


def element_temperatures(bodies: dict, temperatures, initial_K: float, mapping_matrix) -> dict:
    """Element temperature = the mapped coupling temperature (thesis §6.3) [K]; ``temperatures``
    None: every element at ``initial_K``. ``mapping_matrix(component)`` the node -> element matrix,
    None when the model has no coupling nodes."""
    if temperatures is None:
        return uniform(bodies, float(initial_K))
    if not isinstance(temperatures, dict) or set(temperatures) != set(COMPONENTS):
        raise UserInputError(f"temperatures: keys {sorted(temperatures) if isinstance(temperatures, dict) else temperatures!r}; "
                             f"allowed: None or a dict with exactly the keys {', '.join(COMPONENTS)}")
    if mapping_matrix is None:
        raise UserInputError("temperatures: given, but the model has no coupling_nodes; allowed: pass "
                             "coupling_nodes to MechanicalModel (coupling_node_table(rig))")
    out = {}
    for name in COMPONENTS:
        M = mapping_matrix(name)
        T = np.asarray(temperatures[name], float)
        mapping.check_temperatures(T, M.shape[1], f"temperatures['{name}']")
        out[name] = M @ T
    return out


def set_radial_expansion(model, cfg, element_T: dict) -> None:
    """Radial groove shift alpha dT r and ball growth (option ``radial_thermal_expansion``)."""
    if not model.options.radial_thermal_expansion:
        cfg.thermal_delta = None
        cfg.balls.centre_distance_scale = 1.0
        return
    bs = cfg.balls
    T_ref = model.assembly_temperature_K
    e_s, e_n = _ball_elements(model, cfg)
    dT_s = element_T["spindle"][e_s] - T_ref
    dT_n = np.empty(bs.n)
    for k, name in enumerate(("nut", "counternut")):
        sel = cfg.ball_nut_index == k
        dT_n[sel] = element_T[name][e_n[sel]] - T_ref
    a = model.alpha_T
    # a point (x, y) of a cross-section moves radially by alpha dT (x, y)
    shift = a * (dT_s[:, None] * bs.centre_screw - dT_n[:, None] * bs.centre_nut)
    shift[:, 2] = 0.0
    cfg.thermal_delta = shift
    cfg.balls.centre_distance_scale = 1.0 + a * 0.5 * (dT_s + dT_n)


def _ball_elements(model, cfg) -> tuple[np.ndarray, np.ndarray]:
    """:attr:`.configuration.Configuration.ball_elements`, located once per configuration."""
    if cfg.ball_elements is None:
        bs = cfg.balls
        e_s, _ = model.spindle.locate(bs.centre_screw[:, 2])
        e_n = np.zeros(bs.n, dtype=int)
        for k, name in enumerate(("nut", "counternut")):
            sel = cfg.ball_nut_index == k
            centre = cfg.nut_position_m + (model.rig.nuts.counter_nut.center_offset_m if k else 0.0)
            e_n[sel], _ = model.bodies[name].locate(bs.centre_nut[sel, 2] - centre)
        cfg.ball_elements = (e_s, e_n)
    return cfg.ball_elements


def thermal_load(model, cfg, element_T: dict):
    """Condensed thermal load (Eq. 56, 57), the global one, and the spacer's free thermal elongation [m]."""
    n = model.n_dofs
    f = np.zeros(n)
    for name, b in model.bodies.items():
        f += beams.thermal_load_vector(b, element_T[name], model.E, model.alpha_T, n, model.assembly_temperature_K)
    fR = f[cfg.R] - cfg.X.transpose_times(f[cfg.C])
    T_sp = 0.5 * (element_T["nut"][-1] + element_T["counternut"][0])
    elong = model.alpha_T * (T_sp - model.assembly_temperature_K) * model.rig.preload.spacer_length_m
    return fR, f, elong
