"""The thermal model of the test rig: one implicit system for all bodies (thesis chapter 4, Eq. 43).

``ThermalModel`` is the facade of docs/interfaces.md over the immutable
:class:`~ballscrew_thermal.system.ThermalSystem`, the evolving
:class:`~ballscrew_thermal.state.ThermalState` and the :class:`~ballscrew_thermal.stepper.ThermalStepper`.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

from ballscrew_rig import ThermalParameterSet

from . import outputs as out
from .inputs import ThermalInputs, check_parameters, check_settings
from .simulate import advance, simulate
from .solver import BandedCholesky
from .state import ThermalState
from .stepper import ThermalStepper
from .system import build_system


class ThermalModel:
    """Finite-element thermal model of the ball-screw test rig (docs/interfaces.md).

    Parameters
    ----------
    rig
        The rig (``ballscrew_rig.load_rig``).
    params
        Calibration parameters (thesis Tables 4-7), a ``ThermalParameterSet``.
    time_increment_s
        Internal implicit-Euler increment dt [s] (independent of the caller's step).
    initial_temperature_K
        Uniform initial temperature T_0 of all bodies [K].
    convection_update_interval_s
        Model time between re-evaluations of free convection and air data [s].
    nut_path_samples
        In :meth:`simulate`, the nut path within each increment is sampled at this many equal
        sub-intervals; the moving source and conductance use the time-mean overlap over the path
        (exact for constant speed within a sub-interval). ``step`` holds the position constant.

    Attributes
    ----------
    system
        The :class:`~ballscrew_thermal.system.ThermalSystem` (immutable).
    state
        The current :class:`~ballscrew_thermal.state.ThermalState`.
    stepper
        The :class:`~ballscrew_thermal.stepper.ThermalStepper` of ``system``.

    Notes
    -----
    Time stepping (thesis Eq. 43, implicit Euler, lumped MB):

        (MB + dt K) T_new = MB T_old + dt (q + lagged terms),

    K = internal_conduction * A + fixed contact conductances (Eq. 44/45, PIN means) + air-gap conductances
    at a reference value + convection at a reference coefficient (nodal, lumped boundary integral) + the
    sink to ground. K is reordered (reverse Cuthill-McKee) and factorised once per increment length
    (banded Cholesky, LAPACK dpbtrf/dpbtrs).

    What changes during a run is handled without refactorising:

    * convection: each surface's h (Table 1 correlation, air data at the film temperature) differs from
      its reference h_ref; the difference acts explicitly, -(h - h_ref) A w (T_old - T_inf) (lagged one
      increment). The forced part follows the speed in every increment (h proportional to
      speed^(2/3) for Becker, ^(1/2) for a laminar plate); free convection, the air data and the gap
      conductances are re-evaluated every ``convection_update_interval_s`` of model time (default
      120 s: 0.002 K from a 5 s interval after 3 h at 1000 rpm);
    * air gaps: the difference between the gap conductance and its reference acts as a flux frozen
      between refreshes (equal and opposite on both sides);
    * the moving nut-screw contact (§4.2.2): nut bore PIN to the spindle segments under the nut, each
      weighted by its time-mean overlap with the nut's path in the increment (partial coverage); this
      conductance acts explicitly (lagged). It is small (alpha_nut_screw A_bore ~ 0.25 W/K against a
      segment surface capacity of several J/K), so the lag is stable by a wide margin (checked at
      construction) and its error is first order in dt. tests/verification/thermal/test_thermal_model.py
      compares the default increment with a fully implicit reference (``ballscrew_thermal.reference``:
      moving conductance and actual convection in the matrix, refactorised every 0.1 s increment).

    All explicit terms move heat between nodes in equal and opposite amounts, so the energy balance
    closes to round-off: sum(MB (T - T_0)) = heat_in - convective loss - sink loss.

    What does not depend on the temperatures (heat sources, the speed factors of forced convection) is
    computed with NumPy for all increments of a ``simulate`` or ``step`` call at once; the increments
    themselves run in one compiled loop per block between convection refreshes
    (:func:`ballscrew_thermal.kernel.run_increments`, numba): convection correction, moving-nut overlaps
    and explicit PIN fluxes, right-hand side, the factorised solve (LAPACK dpbtrs, called from the loop)
    and the losses of each increment; at the record points of ``simulate`` the loop stores the
    temperatures itself, so recording does not split the blocks (the records' rows are assembled with
    NumPy afterwards). The convection refresh itself is compiled too
    (:func:`ballscrew_thermal.kernel.refresh_convection`, calling the correlations of
    :mod:`ballscrew_thermal.convection`, their one implementation).

    Inputs are held constant over a ``step(dt)`` call (zero-order hold). ``step`` takes as many internal
    increments as fit into dt; a shorter last increment (when dt is not a multiple of the increment) is
    taken with its own factorisation (cached per length), so the scheme stays exactly implicit Euler.

    Modelling assumptions (each also stated where it is implemented):

    1. Axisymmetric (r, z) conduction, bilinear quads, lumped (row-sum) heat capacity; A is multiplied by
       ``internal_conduction``. Steel properties from the rig file, constant in temperature.
    2. Bearing supports and tables are equivalent bodies (real volume, so real mass and heat capacity;
       real free-surface and contact areas): a support is an annulus about the spindle axis with the
       real bore; a table is a disk about a vertical axis through its socket. Table sensors are placed
       at r = hypot(x, z) (clamped to the disk edge), support sensors at r = hypot(x, y).
    3. Contacts are PIN pairs: PIN temperature = area-weighted mean of its nodes, Q = alpha A (T_a - T_b)
       (Eq. 44/45), spread back over the nodes by the same weights; alpha from the Table 4 parameter
       named in ``rig.contacts``; A = the smaller of the two mesh areas (co-axial cylinders restricted to
       their common axial span) or, for equivalent bodies, the real area (socket base = width x length,
       support base, table guides). Ground is at the ambient temperature.
    4. The rig file's test-nut flange (93 mm) is larger than its socket bore (65 mm); the socket is meshed
       as given and the flange rim is coupled to the socket bore over the flange length (the small
       geometric overlap is accepted). The counter nut has both the contact (alpha_nut_socket over its
       outer surface) and the air gap listed in the rig file; both act, in parallel.
    5. Air gaps nut-socket (1 mm): Gobin-Perot conduction branch below Ra = 1708 (Nu = 1), Hollands above.
    6. Convection (Table 1 per rig.convection): a surface moves when its body moves (spindle: |omega| > 0,
       rotating-cylinder Becker; nuts, sockets, tables: nut speed > 0, laminar flat plate along the
       motion), h = max(moving case, still case); free convection by Churchill-Chu (horizontal
       cylinder), Churchill (vertical plane), VDI (horizontal plane). Air data at the film
       temperature. The part of the spindle momentarily under the nuts keeps its convection (the nuts
       cover < 10 % of it); bearing seats are contacts, not free. Radiation is neglected (§2.4.2).
    7. Heat sources: loose bearings Palmgren M0 with d_M^3 (the thesis prints d_M^2), count x factor x |omega|; fixed
       bearings reference torque x factor x |omega|; all of it into the bearing dummy, half on its inner
       and half on its outer surface (§4.2.1). Nut-screw Q = M_rn |omega| nutScrewFactor; half into the
       nut bores, half into the spindle segments under the nuts (overlap-weighted); the torque is the
       test nut + counter nut system (Table 9, 168 balls) and is split between them by loaded ball count
       (84/84). The support nut is not in the measured torque: no friction heat, it only conducts
       (alpha_nut_screw to the spindle, alpha_nut_socket to its socket) and convects. Along an
       operating cycle (``simulate``) every source of an increment is its time mean over the cycle's
       speed within the increment (exact for the pendulum profile and a piecewise-linear torque curve,
       :mod:`ballscrew_thermal.cycle_heat`); ``step`` holds speed and torque.
    8. The moving contact uses the time-mean overlap of each nut with each segment along the nut's path
       in the increment (``nut_path_samples`` sub-intervals of constant speed); ``step`` holds the
       position. The nut-screw conductance and the differences of convection and gap coefficients to
       their reference values act explicitly (lagged); see the time stepping above.
    9. Virtual sensors interpolate the FE field bilinearly at the rig's sensor coordinates (the node
       group around the point); T11 and T12 are the ambient input.
    """

    def __init__(self, rig, params: ThermalParameterSet, time_increment_s: float = 1.0,
                 initial_temperature_K: float = 293.15, *, convection_update_interval_s: float = 120.0,
                 nut_path_samples: int = 2) -> None:
        check_parameters(params)
        check_settings(time_increment_s, initial_temperature_K, convection_update_interval_s, nut_path_samples)
        self.system = build_system(rig, params, float(time_increment_s), float(initial_temperature_K),
                                   float(convection_update_interval_s), nut_path_samples)
        self.stepper = ThermalStepper(self.system)
        self.state = ThermalState.initial(self.system)

    # the settings and the rig, as the system holds them
    rig = property(lambda self: self.system.rig)
    params = property(lambda self: self.system.params)
    network = property(lambda self: self.system.network)
    time_increment_s = property(lambda self: self.system.time_increment_s)
    initial_temperature_K = property(lambda self: self.system.initial_temperature_K)
    convection_update_interval_s = property(lambda self: self.system.convection_update_interval_s)
    nut_path_samples = property(lambda self: self.system.nut_path_samples)

    @property
    def time_s(self) -> float:
        """Model time [s]."""
        return self.state.time_s

    @property
    def _inputs(self) -> ThermalInputs | None:
        """The current inputs (benchmarks/thermal_results.py reads them)."""
        return self.state.inputs

    def _factor(self, dt: float) -> BandedCholesky:
        """The factorisation of MB + dt K (benchmarks/thermal_3h.py times solves with it)."""
        return self.system.factor(dt)

    # ------------------------------------------------------------------------------------------
    # state
    # ------------------------------------------------------------------------------------------
    def reset(self) -> None:
        """Uniform initial temperature, time 0, energy accounts 0."""
        self.state = ThermalState.initial(self.system)

    def get_state(self) -> ThermalState:
        """A deep copy of everything that evolves (for rollback with :meth:`set_state`)."""
        return self.state.copy()

    def set_state(self, state: ThermalState) -> None:
        """Restore a state from :meth:`get_state` (the model continues exactly as from that point)."""
        self.state = state.copy()

    # ------------------------------------------------------------------------------------------
    # time stepping
    # ------------------------------------------------------------------------------------------
    def step(self, dt_s: float, inputs: ThermalInputs) -> None:
        """Advance by dt_s [s] (> 0) with the inputs held constant (internal increments)."""
        self.stepper.step(self.state, dt_s, inputs)

    def simulate(self, cycle, duration_s: float, nut_friction_torque_Nm: float | Callable = 0.0,
                 ambient_temperature_K: float = 293.15, record_every_s: float = 60.0,
                 cycle_time_offset_s: float = 0.0) -> pd.DataFrame:
        """Run an operating cycle from the current state and record sensors and heat flows.

        The one discretisation of an operating cycle: each internal increment
        [t, t + dt] gets the mean of every heat source over the cycle's speed within it (the time
        integral of M_rn(|omega(t)|) |omega(t)| nutScrewFactor and of the bearing heat over the
        increment, divided by dt; quadrature of :mod:`ballscrew_thermal.cycle_heat`, exact for the
        pendulum profile and a :class:`~ballscrew_rig.friction_curve.FrictionCurve`), the nut's
        swept path (``nut_path_samples``) for the moving contact and speed sub-samples for forced
        convection. Calling it chunk by chunk (``duration_s = h``, ``cycle_time_offset_s = t``)
        continues the same run: with chunk boundaries on the increment grid the result equals one
        call over the whole duration (tests/unit/test_thermal_cycle_heat.py).

        Parameters
        ----------
        cycle
            Object with ``spindle_speed(t)``, ``nut_position(t)``, ``angle_travelled(t)`` and
            ``speed_knots_s(t0, t1)`` (``ballscrew_rig.PendulumCycle``).
        duration_s
            Simulated time [s] (> 0).
        nut_friction_torque_Nm
            Nut friction torque M_rn: a constant [N m], a ``FrictionCurve`` (torque over speed,
            integrated exactly between its speeds) or a vectorised function of |omega| [rad/s] ->
            torque [N m] (integrated per linear piece of the speed profile, kinks unknown).
        ambient_temperature_K
            Constant ambient [K].
        record_every_s
            Recording interval [s]; a multiple of the internal increment gives records on the grid.
        cycle_time_offset_s
            Cycle time at the start of this call [s] (0: the cycle starts with the call). With it a
            caller can advance a running cycle chunk by chunk (e.g. an FMU communication step) and
            still get the blocked, vectorised stepping.

        Returns
        -------
        pandas.DataFrame
            Columns time_s, T1..T18 [K], the heat flows [W], stored_energy_J, heat_in_J, heat_out_J,
            energy_balance_rel.
        """
        return simulate(self.stepper, self.state, cycle, duration_s, nut_friction_torque_Nm=nut_friction_torque_Nm,
                        ambient_temperature_K=ambient_temperature_K, record_every_s=record_every_s,
                        cycle_time_offset_s=cycle_time_offset_s)

    def advance(self, cycle, duration_s: float, nut_friction_torque_Nm: float | Callable = 0.0,
                ambient_temperature_K: float = 293.15, cycle_time_offset_s: float = 0.0) -> None:
        """:meth:`simulate` over ``duration_s`` [s] with ``record_every_s = duration_s``, without the
        table: the state after it is the same to the bit (a coupled step reads only the state)."""
        advance(self.stepper, self.state, cycle, duration_s, nut_friction_torque_Nm=nut_friction_torque_Nm,
                ambient_temperature_K=ambient_temperature_K, cycle_time_offset_s=cycle_time_offset_s)

    # ------------------------------------------------------------------------------------------
    # outputs
    # ------------------------------------------------------------------------------------------
    def outputs(self) -> dict[str, float]:
        """Virtual sensors "T1".."T18" [K], heat flows [W], energy accounts [J] (docs/interfaces.md)."""
        return out.outputs(self.system, self.state)

    def contact_heat_flows_W(self) -> dict[str, float]:
        """Heat flow Q = alpha A (T_pin_a - T_pin_b) of every fixed contact [W] (thesis Eq. 44/45)."""
        return out.contact_heat_flows_W(self.system, self.state)

    def pin_temperature_K(self, pin) -> float:
        """Area-weighted mean temperature of a PIN (contacts.Pin) [K]."""
        return float(pin.weights @ self.state.temperatures_K[self.system.inv[pin.nodes]])

    def coupling_temperatures(self) -> dict[str, np.ndarray]:
        """Node temperatures [K] of "spindle", "nut" (test nut), "counternut", in the order of
        :func:`ballscrew_thermal.coupling_node_table`."""
        return {key: self.state.temperatures_K[idx] for key, idx in self.system.coupling_index.items()}

    def node_temperatures(self, body: str) -> tuple[np.ndarray, np.ndarray]:
        """(nodes (N, 2) as (r, axial) local coordinates, temperatures [K]) of one body."""
        net = self.system.network
        b = net.bodies[body]
        return b.nodes.copy(), self.state.temperatures_K[self.system.inv[net.offsets[body] + np.arange(b.n_nodes)]]
