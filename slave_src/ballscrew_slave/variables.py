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

MECHANICAL_OPERATING_INPUTS = (
    ("axial_load", "axial_load_N", "N", "external axial load on the test nut"),
    ("spindle_speed", "spindle_speed_rad_s", "rad/s", "signed spindle speed (friction models)"),
    ("nut_position", "nut_position_m", "m", "test-nut centre in the spindle frame"),
    ("sensor_holder_temperature", "sensor_holder_temperature_K", "K",
     "temperature of the displacement sensor's holder (the master feeds mean(T3, T4), thesis §3.2)"),
)
"""(FMI name, ``MechanicalModel.solve`` argument, unit, description): the mechanical FMU's scalar
inputs after its coupling temperatures, in this order."""

MECHANICAL_SCALAR_OUTPUTS = (
    ("displacement", "displacement_m", "m",
     "test nut relative to the screw thread next to it, 0 at the cold preloaded unloaded state"),
    ("sensor_displacement", "sensor_displacement_m", "m", "reading of the rig's displacement sensor, 0 at the same state"),
    ("spindle_windup", "spindle_windup_m", "m",
     ("the spindle's twist at the test nut as axial thread shift (test nut relative to the spindle under it minus "
     "displacement)")),
    ("preload_force", "preload_force_N", "N", "force in the preload spacer"),
    ("nut_friction_torque", "nut_friction_torque_Nm", "N.m", "nut friction torque of the chosen friction model"),
    ("solver_residual", "residual_N", "N", "force residual of the last solve"),
)
"""(FMI name, ``MechanicalResult`` field, unit, description) of the mechanical FMU's real outputs, in
its registration order (the FMI 2 value references follow it)."""

MECHANICAL_SOLVER_OUTPUTS = (
    ("solver_iterations", "iterations", "1", "iterations of the last solve"),
    ("solver_status", "status", "1", "0: last solve converged, 1: failed"),
)
"""(FMI name, key, unit, description) of the mechanical FMU's integer outputs."""

MECHANICAL_OPTION_PARAMETERS = (
    "mapping", "minimum_nodes", "friction_model", "friction_parameters", "friction_scaling",
    "radial_thermal_expansion", "ring_compliance", "load_job", "load_steps",
)
"""Parameters of the mechanical FMU named as the ``MechanicalOptions`` field they set."""

PRELOAD = "preload"
"""Mechanical FMU parameter: preload force of the spacer [N]."""
INITIAL_TEMPERATURE = "initial_temperature"
"""Parameter of both FMUs: uniform temperature at t = 0 / of the cold reference state [K]."""
TIME_INCREMENT = "time_increment"
"""Thermal FMU parameter: internal time increment [s]."""
AMBIENT_TEMPERATURE = "ambient_temperature"
"""Thermal FMU input: ambient air temperature [K]."""
INTERNAL_CYCLE = "internal_cycle"
"""Thermal FMU parameter: follow the pendulum cycle of the ``cycle_*`` parameters."""

THERMAL_INPUTS = (
    ("spindle_speed", "spindle_speed_rad_s", "rad/s", "signed spindle speed"),
    ("nut_position", "nut_position_m", "m", "test-nut centre in the spindle frame"),
    ("nut_friction_torque", "nut_friction_torque_Nm", "N.m", "nut friction torque"),
    (AMBIENT_TEMPERATURE, "ambient_temperature_K", "K", "ambient air temperature"),
)
"""(FMI name, ``ThermalInputs`` field, unit, description) of the thermal FMU's scalar inputs, in this order."""

THERMAL_CYCLE_PARAMETERS = (
    ("cycle_travel_length", "travel_length_m", "m", "stroke of the internal cycle"),
    ("cycle_max_speed", "max_speed_rad_s", "rad/s", "maximum speed of the internal cycle"),
    ("cycle_acceleration", "acceleration_rad_s2", "rad/s2", "acceleration of the internal cycle"),
    ("cycle_dwell", "dwell_s", "s", "dwell at each reversal of the internal cycle"),
    ("cycle_start_position", "start_position_m", "m", "test-nut centre at t = 0 of the internal cycle"),
)
"""(FMI name, ``OperatingCycle`` field, unit, description) of the thermal FMU's internal cycle
(``PendulumCycle``'s arguments in this order)."""

THERMAL_CYCLE_OUTPUTS = (
    ("cycle_nut_position", "nut_position", "m", ("test-nut centre at the current time (internal cycle; else the "
     "nut_position input), for the mechanical FMU")),
    ("cycle_peak_speed", "spindle_speed", "rad/s", ("peak spindle speed of the internal cycle (else |spindle_speed|): "
     "the speed at which the mechanics evaluates friction")),
)
"""(FMI name of the thermal output, the mechanical input it feeds in a connected system, unit, description)."""
