# Tolerances of this suite over the shipped defaults (ballscrew_cosim/results/tolerances.yaml):
# a pattern matches a key whole or its last dotted part; fields left out keep the default's value.
rules:
  "displacement_*_um": {abs: 0.01}        # MTPlus displacement, cold and warm
  "sensor_displacement_*_um": {abs: 0.02} # what the rig's LVDT reads
  "sensors_degC.*": {abs: 0.05}           # final sensors, K
  "timeseries.T*_degC": {abs: 0.05, time_s: 5.0}
