name: quick_nuh
description: five minutes at 500 rpm, NUH, for the regression suite
rig: rig.yaml
rig_overlay: null
duration_s: 300.0
ambient_degC: 20.0
initial_temperature_degC: 20.0
operating_cycle:
  travel_length_mm: 300.0
  max_speed_rpm: 500.0
  acceleration_rpm_s: 3000.0
  dwell_s: 0.5
  start_position_mm: 649.9999999999999
thermal:
  time_increment_s: 1.0
  parameters: calibrated
  parameter_overrides: {}
  constant_temperatures_degC: null
friction:
  source: stribeck_table
  parameters: literature
  load_case: preload_only
  scaling: none
mapping:
  method: weighted_mean_v2
  minimum_nodes: 30
coupling:
  method: nuh
  exchange_steps: null
  iteration:
    torque_tolerance_Nm: 0.0001
    temperature_tolerance_K: 0.001
    max_iterations: 10
  adaptive:
    displacement_tolerance_um: 0.01
    preload_tolerance_N: 1.0
    temperature_tolerance_K: 0.01
    min_step_s: null
    max_step_s: null
mechanics:
  load_job: static_implicit
  load_steps: 5
  preload_N: null
  radial_thermal_expansion: true
  ring_compliance: true
load_cases:
  axial_loads_N:
  - 1000.0
  - 6000.0
  nut_position_m: null
outputs:
  record_every_s: 5.0
  plots: false
  gif:
    enabled: false
    temperature_range_degC: null
    frame_interval_s: 300.0
fmu:
  fmi_version: 2
uncertainty:
  calibration_result: null
  nut_temperature_sigma_K: 0.4
  spindle_temperature_sigma_K: 1.0
  load_test_position_sigma_mm: 25.0
versions:
  ballscrew_cosim: 0.1.0
  python: 3.11.7
  numpy: 2.4.6
  fmpy: 0.3.32
  pythonfmu: 0.7.0
  pythonfmu3: 0.3.4
