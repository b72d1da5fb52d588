# Mechanical calibration stage: four `assumed` rig values fitted to a cold load test
# (axial force against the LVDT reading, before the run) by bounded nonlinear least squares.
# The load test below is a TWIN-EXPERIMENT file (the mechanical model at known values + 0.02 um
# noise, see calibration_data/README.md), not a rig measurement: replace it with the rig's test.
# Sensor: what the rig's displacement_sensor reads (shipped rig: the test nut relative to the thread
# next to it), cold, with the nut where it is parked before a run. The real test of the WZL rig is
# calibrated by calibration_wzl_cold.yaml.
# Output: results/calibration_mechanical/rig_overlay.yaml (load_rig(rig, overlay=...)).
stage: mechanical
name: calibration_mechanical
description: preload, contact angle, groove conformity and spacer stiffness from a cold load test
rig: wzl_test_rig
parameters:
  preload.force_N: {lower: 1500.0, upper: 4000.0}
  # test nut contact angle / conformity also set the counter nut (the model needs one value)
  nuts.test_nut.contact_angle_deg: {lower: 40.0, upper: 50.0}
  nuts.test_nut.groove_conformity: {lower: 0.515, upper: 0.56}
  preload.spacer_stiffness_N_m: {lower: 2.0e9, upper: 5.0e10}
load_test:
  data: calibration_data/twin_load_test.csv
  initial_temperature_degC: 20.0
fit:
  starts: 2
  seed: 0
  max_evaluations: 100
  tolerance: 1.0e-4
model_options:
  load_steps: 2
