"""The thermal calibration (thesis §4.4): the particle swarm over the thermal model's parameters,
against measured temperature logs, on Dask, with checkpoints, reports and twin experiments."""
