"""The FMI stage: building the two FMUs (with their native loaders), the FMI 2.0 / 3.0 calls through
FMPy, the SSP package and the libcosim runner; it knows nothing of the coupling or the scenario."""
