# Thesis validation case (§6.5): 500 rpm for 3 h, NUH coupling, Weighted Mean V2 mapping with 30
# minimum nodes, the measured Stribeck curve as nut friction, displacement test 1000..6000 N.
name: wzl_500rpm_nuh
description: WZL rig, 500 rpm pendulum travel for 3 h, NUH, weighted_mean_v2, stribeck_table
rig: wzl_test_rig
# preload and load-path offset calibrated on the rig's measured cold load test (calibration_wzl_cold.yaml)
rig_overlay: calibrated/wzl_cold/rig_overlay.yaml
duration_s: 10800
ambient_degC: 20.0
operating_cycle:
  travel_length_mm: 500
  max_speed_rpm: 500
  acceleration_rpm_s: 3000
  dwell_s: 0.5
thermal:
  time_increment_s: 1.0
  parameters: calibrated
friction:
  source: stribeck_table
mapping:
  method: weighted_mean_v2
  minimum_nodes: 30
coupling:
  method: nuh
mechanics:
  load_job: static_implicit
  load_steps: 5
load_cases:
  axial_loads_N: [1000, 2000, 3000, 4000, 5000, 6000]
outputs:
  record_every_s: 10
  plots: true
uncertainty:
  calibration_result: calibrated/wzl_cold/result.json
