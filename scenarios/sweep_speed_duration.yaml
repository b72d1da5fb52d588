# Design study: how the warm displacement and the preload of the WZL drive develop with spindle speed
# and operating time. The thesis validation case (wzl_500rpm_nuh.yaml: NUH, weighted_mean_v2,
# stribeck_table) at 250..2000 rpm for 1..8 h: 8 x 8 = 64 runs. A 0 N load case is added so that
# the plots show the unloaded drive: its warm displacement is the thermal drift of the test nut and
# its preload the drive's own. Run it with `ballscrew sweep scenarios/sweep_speed_duration.yaml`.
name: sweep_speed_duration
description: WZL rig, 250..2000 rpm x 1..8 h, NUH, from the thesis validation case
base: wzl_500rpm_nuh.yaml
backend: inprocess
fixed:
  load_cases.axial_loads_N: [0, 1000, 2000, 3000, 4000, 5000, 6000]
grid:
  operating_cycle.max_speed_rpm: {start: 250, stop: 2000, step: 250}
  duration_s: {start: 3600, stop: 28800, step: 3600}
plots:
  load_case_N: 0
  map_axes: [operating_cycle.max_speed_rpm, duration_s]
