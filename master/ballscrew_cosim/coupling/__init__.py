"""The coupling stage: the protocol both models keep, their two implementations (in-process here,
FMU-backed in :mod:`ballscrew_cosim.fmi.backend`), the master algorithms (NUH, UH) and the recorder."""
