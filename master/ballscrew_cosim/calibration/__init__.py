"""The calibration stage (thesis §4.4): calibration files, measured data, indices, the particle
swarm, its evaluation on Dask, checkpoints, reports and twin experiments."""
