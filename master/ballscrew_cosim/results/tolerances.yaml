# Default tolerances of `ballscrew compare` and `ballscrew regress` (docs/ci.md explains them).
#
# Keys: every quantity has a dotted name.
#   - summary.json values: load cases by their load (load_cases.1000N.displacement_warm_um,
#     load_cases.1000N.displacement_warm_um_band[0]), sensors_degC.T1, heat_flows_W.nut_screw_heat,
#     nut_friction_torque_Nm.mechanical_warm, energy_balance_error, ...
#   - time series: the columns of timeseries.csv and exchanges.csv (timeseries.T1_degC,
#     exchanges.preload_force_N), against their time_s column.
# Patterns are shell globs (* ? [seq]); a pattern matches a key when it matches the whole key or its
# last dotted part (so `displacement_*_um` matches load_cases.1000N.displacement_cold_um). Of the
# rules that match a key, the last one wins; a user's rules (--tolerances FILE) come after these, and
# fields a user's rule leaves out keep the value of the rule it overrides.
#
# A number passes when |candidate - reference| <= max(abs, rel * |reference|).
# A time series passes when every candidate point lies inside the tube around the reference
# (csv-compare / funnel): a rectangle of half-width time_s [s] and half-height
# max(abs, rel * max|reference|) around every reference point, and their envelope along the curve.
# Strings (friction source, coupling method, ...) must be equal.
#
# The defaults: well above the solver's own noise (Newton force criterion: 1e-2 N, 1e-5 um, see
# tests/cosim/test_golden.py) and well below what a rig measures (LVDT resolution about 0.1 um,
# PT100 class A +/- 0.15 K), so a real change of the physics fails and a rebuild does not.
ignore:           # not results: they differ between machines, backends or runs of the same physics
  - wall_time_s
  - backend
  - fmi_version
  - warnings
  - uncertainty.warnings*
  - mechanical_solves
  - exchanges.exchange
  - exchanges.iterations
  - exchanges.residual_N
rules:
  "*": {abs: 1.0e-9, rel: 1.0e-6, time_s: 2.0}
  "*_um": {abs: 0.01, rel: 0.0}
  "*_um_band*": {abs: 0.01, rel: 0.0}
  "*_N": {abs: 0.5, rel: 1.0e-4}
  "*_N_band*": {abs: 0.5, rel: 1.0e-4}
  "*_m": {abs: 1.0e-8, rel: 0.0}            # 0.01 um
  "*_degC": {abs: 0.01, rel: 0.0}           # degC: a relative tolerance would depend on the zero
  "sensors_degC.*": {abs: 0.01, rel: 0.0}
  "*_W": {abs: 0.01, rel: 1.0e-4}
  "heat_flows_W.*": {abs: 0.01, rel: 1.0e-4}
  "*_J": {abs: 1.0, rel: 1.0e-4}
  "*_Nm": {abs: 1.0e-4, rel: 1.0e-4}
  "nut_friction_torque_Nm.*": {abs: 1.0e-4, rel: 1.0e-4}
  "*_rad_s": {abs: 1.0e-6, rel: 1.0e-6}     # the cycle is an input: it must not move
  "*energy_balance*": {abs: 1.0e-6, rel: 0.0}
