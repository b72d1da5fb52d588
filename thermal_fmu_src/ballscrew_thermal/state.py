"""The evolving state of the thermal model: everything a rollback must restore."""
from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from .inputs import ThermalInputs

HEAT_FLOW_NAMES = ("fixed_bearing_heat_W", "loose_bearing_heat_W", "nut_screw_heat_W", "convective_loss_W",
                   "sink_loss_W")


@dataclass
class ThermalState:
    """Temperatures, time, energy accounts and the lagged terms of one model (solver node order).

    A plain value: :meth:`copy` is a deep copy, and it pickles (for FMU state serialisation).

    Attributes
    ----------
    temperatures_K
        (n,) node temperatures T [K].
    time_s
        Model time [s].
    heat_in_J, convective_out_J, sink_out_J
        Heat put in by the sources and lost by convection and to the ground since the start [J]
        (energy balance: sum(MB (T - T_0)) = in - convective - sink).
    heat_flows_W
        The :data:`HEAT_FLOW_NAMES` of the last increment (or of the current inputs) [W].
    inputs
        The current inputs (None before the first step).
    refreshed_at_s
        Model time of the last convection refresh [s] (-inf: none yet).
    h_still, h_move_free, h_coef
        (S,) per free surface, from the last refresh: h of the still case, h of a free moving case
        (0 for a forced one) [W/(m^2 K)], h of a forced moving case at unit speed [W/(m^2 K)/unit^e].
    gap_lag
        (gaps,) gap conductance minus its reference [W/K], from the last refresh.
    gap_flux
        (n,) the frozen gap fluxes P^T f [W] between refreshes.
    """

    temperatures_K: np.ndarray
    time_s: float
    heat_in_J: float
    convective_out_J: float
    sink_out_J: float
    heat_flows_W: dict
    inputs: ThermalInputs | None
    refreshed_at_s: float
    h_still: np.ndarray
    h_move_free: np.ndarray
    h_coef: np.ndarray
    gap_lag: np.ndarray
    gap_flux: np.ndarray

    @classmethod
    def initial(cls, system) -> ThermalState:
        """Uniform initial temperature of ``system`` (a ``ThermalSystem``), time 0, accounts 0,
        convection at its reference coefficients."""
        h_ref = system.convection.h_ref
        return cls(temperatures_K=np.full(system.n_nodes, system.initial_temperature_K), time_s=0.0, heat_in_J=0.0,
                   convective_out_J=0.0, sink_out_J=0.0, heat_flows_W=dict.fromkeys(HEAT_FLOW_NAMES, 0.0),
                   inputs=None, refreshed_at_s=-np.inf, h_still=h_ref.copy(), h_move_free=h_ref.copy(),
                   h_coef=np.zeros_like(h_ref), gap_lag=np.zeros(system.gap_reference_W_K.size),
                   gap_flux=np.zeros(system.n_nodes))

    def copy(self) -> ThermalState:
        """A deep copy (the model continues exactly as from this point)."""
        return copy.deepcopy(self)
