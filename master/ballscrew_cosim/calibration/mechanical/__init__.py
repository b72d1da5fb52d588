"""The mechanical calibration: rig values fitted to a cold load test by bounded least squares, its
result file, and the prediction band a run derives from it."""
