"""The coupling stage: the protocol both models keep, its in-process and FMU-backed sides, the master
algorithms (nuh, uh, iterative, adaptive), the recorder and what the sides take from a scenario."""
