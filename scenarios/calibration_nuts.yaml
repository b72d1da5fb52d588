# Thesis §4.4, stage 2 of 2: the nut parameters (Table 7) with the bearing parameters fixed at the
# stage-1 result (here thesis Table 6; put your stage-1 result.json values in fixed_parameters).
# internal_conduction is calibrated again (thesis: 1.8265 then 1.8945, mean 1.8605 used).
# Sensors T1..T10 and the thermal-camera spindle values T17, T18 (+/- 2 degC, §3.2); increments
# 6 s at 500 rpm and 4 s at 1000 rpm (a larger step made the nut heat source jump).
# The logs below are TWIN-EXPERIMENT logs (model + 0.1 K noise + drift), not rig measurements.
name: calibration_nuts
description: thesis Table 7 - nut-screw factor, internal conduction, four contact coefficients
rig: wzl_test_rig
model: thermal
base_parameters: literature
fixed_parameters:
  fix_bearing_factor: 1.514
  loose_bearing_factor: 0.94
  alpha_bearings_spindle_W_m2K: 2286.0
  alpha_bearings_supports_W_m2K: 2286.0
  alpha_sink_W_m2K: 323.82
start: literature
# alpha_nut_screw: literature 300 (Oyanguren), 66 (Fletcher and Ford), thesis result 40; the upper
# bound 600 keeps the model's lagged nut-screw contact stable at the 6 s increment (the model refuses
# larger values at 6 s; a refused particle costs +inf).
parameters:
  nut_screw_factor: {lower: 0.5, upper: 3.0}
  internal_conduction: {lower: 0.5, upper: 3.0}
  alpha_nut_screw_W_m2K: {lower: 10.0, upper: 600.0, scale: log}
  alpha_nut_counternut_W_m2K: {lower: 100.0, upper: 20000.0, scale: log}
  alpha_nut_socket_W_m2K: {lower: 20.0, upper: 20000.0, scale: log}
  alpha_socket_support_W_m2K: {lower: 20.0, upper: 20000.0, scale: log}
sensors: [T1, T2, T3, T4, T5, T6, T7, T8, T9, T10, T17, T18]
# compare_every_s: Eq. 50 sampled every 60 s (every 10th / 15th / 6th step) instead of every step: the
# logs are low-pass filtered at 120 s, so the MSPE changes by < 0.5 % (measured on the twin logs) while
# the model steps 2.5-3x faster in blocks between records.
experiments:
  - name: 500rpm
    log: calibration_data/twin_500rpm.csv
    time_increment_s: 6
    compare_every_s: 60
    operating_cycle: {travel_length_mm: 500, max_speed_rpm: 500, acceleration_rpm_s: 3000, dwell_s: 0.5}
  - name: 1000rpm
    log: calibration_data/twin_1000rpm.csv
    time_increment_s: 4
    compare_every_s: 60
    operating_cycle: {travel_length_mm: 500, max_speed_rpm: 1000, acceleration_rpm_s: 3000, dwell_s: 0.5}
post_processing:
  offset_window_s: 30
  filter: {kind: butterworth, order: 2, cutoff_period_s: 120}
pso:
  seed: 7
  iterations: 100
dask:
  executor: dask
  retries: 3
