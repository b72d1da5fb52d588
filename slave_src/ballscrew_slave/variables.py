"""The FMI variable tables of both FMUs, defined once: the slaves register their variables from
them and the master's FMU backend reads the same names (pythonfmu-free, so the master can import it).

Each entry: (FMI name, the model's key or field, unit, description).
"""
from __future__ import annotations

THERMAL_PARAMETERS = (
    ("fix_bearing_factor", "fix_bearing_factor", "1", "heat factor of the fixed bearing (thesis Table 4)"),
    ("loose_bearing_factor", "loose_bearing_factor", "1", "heat factor of the loose bearing (Table 4)"),
    ("nut_screw_factor", "nut_screw_factor", "1", "share of the nut friction power heating the nut-screw interface (Table 4)"),
    ("internal_conduction", "internal_conduction", "1", "factor on the internal conduction (Table 4)"),
    ("alpha_bearings_spindle", "alpha_bearings_spindle_W_m2K", "W/(m2.K)", "contact conductance bearings-spindle (Table 5)"),
    ("alpha_bearings_supports", "alpha_bearings_supports_W_m2K", "W/(m2.K)", "contact conductance bearings-supports (Table 5)"),
    ("alpha_sink", "alpha_sink_W_m2K", "W/(m2.K)", "conductance to the heat sink (Table 5)"),
    ("alpha_nut_screw", "alpha_nut_screw_W_m2K", "W/(m2.K)", "contact conductance nut-screw (Table 5)"),
    ("alpha_nut_counternut", "alpha_nut_counternut_W_m2K", "W/(m2.K)", "contact conductance nut-counter nut (Table 5)"),
    ("alpha_nut_socket", "alpha_nut_socket_W_m2K", "W/(m2.K)", "contact conductance nut-socket (Table 5)"),
    ("alpha_socket_support", "alpha_socket_support_W_m2K", "W/(m2.K)", "contact conductance socket-table (Table 5)"),
)
"""(FMI name, ThermalParameterSet field, unit, description)."""

THERMAL_SCALAR_OUTPUTS = (
    ("fixed_bearing_heat", "fixed_bearing_heat_W", "W", "heat flow of the fixed bearing"),
    ("loose_bearing_heat", "loose_bearing_heat_W", "W", "heat flow of the loose bearing"),
    ("nut_screw_heat", "nut_screw_heat_W", "W", "heat flow of the nut-screw interface"),
    ("convective_loss", "convective_loss_W", "W", "heat flow lost by convection"),
    ("sink_loss", "sink_loss_W", "W", "heat flow lost to the heat sink"),
    ("stored_energy", "stored_energy_J", "J", "energy stored in all bodies relative to the initial state"),
    ("heat_in", "heat_in_J", "J", "heat generated since t = 0"),
    ("heat_out", "heat_out_J", "J", "heat lost since t = 0"),
    ("energy_balance_error", "energy_balance_rel", "1", "(heat_in - heat_out - stored_energy) / heat_in"),
)
"""(FMI name, ``ThermalModel.outputs()`` key, unit, description)."""

BALL_OUTPUTS = (
    ("normal_force", "normal_force_N", "N", "normal contact force"),
    ("contact_angle", "contact_angle_rad", "rad", "loaded contact angle"),
    ("max_pressure", "max_pressure_Pa", "Pa", "maximum Hertz pressure of the ball-screw contact"),
    ("semi_axis_a", "semi_axis_a_m", "m", "contact ellipse semi-axis across the rolling direction"),
    ("semi_axis_b", "semi_axis_b_m", "m", "contact ellipse semi-axis along the rolling direction"),
    ("axial_position", "axial_position_m", "m", "axial position of the ball in the spindle frame"),
)
"""(FMI name, per-ball result field, unit, description) of the mechanical FMU's ``ball[j].<name>``."""
