# The mechanical calibration of the WZL rig on its measured cold load test (thesis Table 10,
# "Cold": the LVDT before the 3 h run at 500 rpm). A cold curve determines one stiffness
# combination and the load path's offset: preload, contact angle and groove conformity move it alike
# (|correlation| 0.98-1.000 when fitted together), so one stiffness value is freed and the others
# stay at their sourced values (contact angle 45 deg and conformity 0.53: test_rig.md / usual
# values; spacer stiffness: "very stiff spring", thesis §2.3.1). The preload is the freed one: it is
# the value the thesis gives no hint of, and the one a rig's assembly sets.
# Shipped result: `ballscrew calibrate scenarios/calibration_wzl_cold.yaml --out scenarios/calibrated/wzl_cold`
# (rig_overlay.yaml, used by the reference scenarios; result.json for `run --calibration-result`).
stage: mechanical
name: calibration_wzl_cold
description: preload and load-path force offset of the WZL rig from its measured cold load test
rig: wzl_test_rig
parameters:
  preload.force_N: {lower: 1000.0, upper: 8000.0}
  load_test.force_offset_N: {lower: -1000.0, upper: 1000.0}
load_test:
  data: calibration_data/wzl_cold_load_test.csv
  initial_temperature_degC: 20.0
fit:
  starts: 3
  seed: 0
  max_evaluations: 100
  tolerance: 1.0e-8
model_options:
  load_steps: 5
