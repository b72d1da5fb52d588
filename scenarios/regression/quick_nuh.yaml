# Regression case: five minutes at 500 rpm, NUH (one exchange), two load cases.
name: quick_nuh
description: five minutes at 500 rpm, NUH, for the regression suite
rig: wzl_test_rig
duration_s: 300
ambient_degC: 20.0
operating_cycle:
  travel_length_mm: 300
  max_speed_rpm: 500
  acceleration_rpm_s: 3000
  dwell_s: 0.5
thermal:
  time_increment_s: 1.0
  parameters: calibrated
coupling:
  method: nuh
load_cases:
  axial_loads_N: [1000, 6000]
outputs:
  record_every_s: 5
  plots: false
