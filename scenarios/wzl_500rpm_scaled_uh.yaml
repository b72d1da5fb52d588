# Friction feedback with the measured curve: the validation case of wzl_500rpm_uh.yaml
# with the measured Stribeck curve scaled by the load dependence of the Steinert model (its torque at
# the current contact state over its torque at no external load and cold preload, the state the
# curve was measured in). The warm preload change now changes the heat, so UH differs from NUH;
# with friction.scaling none the curve is the measured one and UH gives the NUH numbers exactly.
name: wzl_500rpm_scaled_uh
description: WZL rig, 500 rpm pendulum travel for 3 h, UH with 36 exchange steps, measured Stribeck curve scaled by Steinert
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
  scaling: steinert
  parameters: literature
mapping:
  method: weighted_mean_v2
  minimum_nodes: 30
coupling:
  method: uh
  exchange_steps: 36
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
