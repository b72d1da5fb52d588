# Regression case: three minutes at 1000 rpm, UH with 6 exchange steps and Steinert's friction
# model (the friction torque feeds back into the heat), two load cases.
name: quick_uh
description: three minutes at 1000 rpm, UH with 6 exchanges and Steinert friction, for the regression suite
rig: wzl_test_rig
duration_s: 180
ambient_degC: 20.0
operating_cycle:
  travel_length_mm: 300
  max_speed_rpm: 1000
  acceleration_rpm_s: 3000
  dwell_s: 0.5
thermal:
  time_increment_s: 1.0
  parameters: calibrated
friction:
  source: steinert
coupling:
  method: uh
  exchange_steps: 6
load_cases:
  axial_loads_N: [1000, 6000]
outputs:
  record_every_s: 5
  plots: false
