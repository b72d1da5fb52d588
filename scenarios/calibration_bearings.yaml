# Thesis §4.4, stage 1 of 2: the bearing parameters (Table 6), fitted to the support sensors
# T13..T16 at 500 and 1000 rpm with a 10 s thermal increment; the cost (Eq. 49) sums the MSPE
# (Eq. 50, relative to the temperature in K: see README, calibration) over sensors and both speeds. alpha_bearings_W_m2K is ONE search dimension that
# sets alpha_bearings_spindle = alpha_bearings_supports (thesis: the spindle is not measured here).
# The logs below are TWIN-EXPERIMENT logs (model + 0.1 K noise + drift), not rig measurements:
# replace them with the rig's PT100 logs (time_s, T1..T18 in degC, 1 Hz).
name: calibration_bearings
description: thesis Table 6 - bearing factors, internal conduction, alpha bearings, alpha sink
rig: wzl_test_rig
model: thermal
base_parameters: literature
start: literature
parameters:
  fix_bearing_factor: {lower: 0.5, upper: 3.0}
  loose_bearing_factor: {lower: 0.3, upper: 3.0}
  internal_conduction: {lower: 0.5, upper: 3.0}
  alpha_bearings_W_m2K: {lower: 100.0, upper: 20000.0, scale: log}
  alpha_sink_W_m2K: {lower: 20.0, upper: 10000.0, scale: log}
sensors: [T13, T14, T15, T16]
# compare_every_s: Eq. 50 sampled every 60 s (every 10th / 15th / 6th step) instead of every step: the
# logs are low-pass filtered at 120 s, so the MSPE changes by < 0.5 % (measured on the twin logs) while
# the model steps 2.5-3x faster in blocks between records.
experiments:
  - name: 500rpm
    log: calibration_data/twin_500rpm.csv
    time_increment_s: 10
    compare_every_s: 60
    operating_cycle: {travel_length_mm: 500, max_speed_rpm: 500, acceleration_rpm_s: 3000, dwell_s: 0.5}
  - name: 1000rpm
    log: calibration_data/twin_1000rpm.csv
    time_increment_s: 10
    compare_every_s: 60
    operating_cycle: {travel_length_mm: 500, max_speed_rpm: 1000, acceleration_rpm_s: 3000, dwell_s: 0.5}
post_processing:
  offset_window_s: 30
  filter: {kind: butterworth, order: 2, cutoff_period_s: 120}
pso:
  seed: 6
  iterations: 100
dask:
  executor: dask
  retries: 3
