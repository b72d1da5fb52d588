"""The calibration stage: ``thermal`` (the particle swarm over the thermal model's parameters,
thesis §4.4) and ``mechanical`` (rig values from a cold load test, and the prediction band), with
what both use: the measured data, the Dask client (``dask_cluster``) and ``from_file`` (the
``ballscrew calibrate`` entry)."""
