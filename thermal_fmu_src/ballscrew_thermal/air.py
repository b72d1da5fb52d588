"""Air properties at 1 atm as functions of temperature, tabulated once from CoolProp.

The thesis' *Data Air* table (§4) holds specific heat, kinematic viscosity, Prandtl number and
conductivity against temperature. Here CoolProp (Lemmon et al. pseudo-pure air) is evaluated once on
a 1 K grid from 230 K to 450 K and interpolated linearly, so the time loop never calls CoolProp.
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
GRAVITY_M_S2 = 9.80665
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


@dataclass(frozen=True)
class AirState:
    """Air properties at one film temperature."""

    temperature_K: float
    conductivity_W_mK: float
    kinematic_viscosity_m2_s: float
    prandtl: float
    diffusivity_m2_s: float

    @property
    def expansion_coefficient_1_K(self) -> float:
        """beta_air = 1 / T of an ideal gas [1/K] (thesis Eq. 41)."""
        return 1.0 / self.temperature_K


@lru_cache(maxsize=256)
def air_at(film_temperature_K: float) -> AirState:
    """Air properties at the film temperature (T_surface + T_ambient) / 2 [K].

    Memoised (a pure function; the still and the moving correlation of a surface ask for the same
    film temperature in every convection refresh).

    Raises
    ------
    ValueError
        Temperature outside the table (230 K .. 450 K).
    """
    tab = air_table()
    t = float(film_temperature_K)
    if not (TABLE_T_MIN_K <= t <= TABLE_T_MAX_K):
        raise ValueError(f"film temperature {t} K outside the air table {TABLE_T_MIN_K}..{TABLE_T_MAX_K} K")
    # the table is on a uniform 1 K grid: index arithmetic instead of a search (fast in the time loop)
    x = t - TABLE_T_MIN_K
    i = min(int(x), tab.temperature_K.size - 2)
    f = x - i
    rows = _rows()
    a, b = rows[i], rows[i + 1]
    k, nu, pr, al = (a[j] + f * (b[j] - a[j]) for j in range(4))
    return AirState(t, k, nu, pr, al)


@lru_cache(maxsize=1)
def _rows() -> list[tuple[float, float, float, float]]:
    tab = air_table()
    return list(zip(tab.conductivity_W_mK.tolist(), tab.kinematic_viscosity_m2_s.tolist(), tab.prandtl.tolist(),
                    tab.diffusivity_m2_s.tolist()))
