# Convergence case of the coupling algorithms: 1000 rpm pendulum travel with the
# Steinert friction model, whose torque depends on the preload and so on the temperatures: the
# mechanics feeds back into the thermal model, so the exchange step matters. 20 minutes, short
# enough for `ballscrew convergence` and the tests; 2 s thermal increments.
name: wzl_1000rpm_steinert_uh
description: WZL rig, 1000 rpm pendulum travel for 20 min, Steinert friction fed back, UH with 10 exchanges
rig: wzl_test_rig
# preload and load-path offset calibrated on the rig's measured cold load test (calibration_wzl_cold.yaml)
rig_overlay: calibrated/wzl_cold/rig_overlay.yaml
duration_s: 1200
ambient_degC: 20.0
operating_cycle:
  travel_length_mm: 500
  max_speed_rpm: 1000
  acceleration_rpm_s: 3000
  dwell_s: 0.5
thermal:
  time_increment_s: 2.0
  parameters: calibrated
friction:
  source: steinert
  parameters: literature
mapping:
  method: weighted_mean_v2
  minimum_nodes: 30
coupling:
  method: uh
  exchange_steps: 10
load_cases:
  axial_loads_N: [1000, 6000]
outputs:
  record_every_s: 20
  plots: false
uncertainty:
  calibration_result: calibrated/wzl_cold/result.json
