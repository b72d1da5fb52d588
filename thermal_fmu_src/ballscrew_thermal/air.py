"""Air properties at 1 atm as functions of temperature, tabulated once from CoolProp.

The thesis' *Data Air* table (§4) holds specific heat, kinematic viscosity, Prandtl number and
conductivity against temperature. Here CoolProp (Lemmon et al. pseudo-pure air) is evaluated once on
a 1 K grid from 230 K to 450 K; the compiled correlations interpolate it linearly at the film
temperature (:func:`ballscrew_thermal.convection.film_air`), so the time loop never calls CoolProp.
The table is kept in the per-user cache (keyed by CoolProp's version and the grid): importing
CoolProp alone takes about 4 s, most of what a new process (an FMU in a fresh FMI tool) would
otherwise wait for before its first step.
"""
from __future__ import annotations

import importlib.metadata
import os
import tempfile
from dataclasses import dataclass, fields
from functools import lru_cache
from pathlib import Path

import numpy as np

from ballscrew_rig.paths import user_cache_dir

ATMOSPHERIC_PRESSURE_PA = 101325.0
TABLE_T_MIN_K = 230.0
TABLE_T_MAX_K = 450.0


@dataclass(frozen=True)
class AirTable:
    """Tabulated air properties on a temperature grid (SI units)."""

    temperature_K: np.ndarray
    density_kg_m3: np.ndarray
    conductivity_W_mK: np.ndarray
    kinematic_viscosity_m2_s: np.ndarray
    prandtl: np.ndarray
    diffusivity_m2_s: np.ndarray


@lru_cache(maxsize=1)
def air_table() -> AirTable:
    """Air at 1 atm from CoolProp on a 1 K grid (cached per process and in the per-user cache)."""
    cache = _table_cache_file()
    try:
        with np.load(cache) as data:
            return AirTable(**{f.name: data[f.name] for f in fields(AirTable)})
    except (OSError, KeyError, ValueError):
        table = coolprop_air_table()
    try:
        cache.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=cache.parent, suffix=".npz", delete=False) as tmp:
            np.savez(tmp, **{f.name: getattr(table, f.name) for f in fields(AirTable)})
        os.replace(tmp.name, cache)
    except OSError:  # a read-only cache only costs time
        pass
    return table


def _table_cache_file() -> Path:
    version = importlib.metadata.version("CoolProp")
    return user_cache_dir() / "air" / f"coolprop-{version}-air-{TABLE_T_MIN_K:g}-{TABLE_T_MAX_K:g}K-1K.npz"


def coolprop_air_table() -> AirTable:
    """Air at 1 atm evaluated with CoolProp (HEOS, pseudo-pure air) on the 1 K grid."""
    import CoolProp

    state = CoolProp.AbstractState("HEOS", "Air")
    t = np.arange(TABLE_T_MIN_K, TABLE_T_MAX_K + 0.5, 1.0)
    rows = []
    for x in t:
        state.update(CoolProp.PT_INPUTS, ATMOSPHERIC_PRESSURE_PA, float(x))
        rows.append((state.rhomass(), state.viscosity(), state.conductivity(), state.cpmass()))
    rho, mu, k, cp = (np.array(c) for c in zip(*rows))
    nu = mu / rho
    return AirTable(t, rho, k, nu, mu * cp / k, k / (rho * cp))


@lru_cache(maxsize=1)
def air_property_rows() -> np.ndarray:
    """(rows, 4) read-only table of k [W/(m K)], nu [m^2/s], Pr [-], a [m^2/s] on the 1 K grid from
    :data:`TABLE_T_MIN_K`, C-contiguous float64: the form the compiled correlations of
    :mod:`ballscrew_thermal.convection` interpolate (``convection.film_air``)."""
    tab = air_table()
    rows = np.ascontiguousarray(np.column_stack([tab.conductivity_W_mK, tab.kinematic_viscosity_m2_s, tab.prandtl,
                                                 tab.diffusivity_m2_s]), dtype=np.float64)
    rows.flags.writeable = False
    return rows
