"""The FMI stage: building the two FMUs (with their native loader), running them through FMPy,
the SSP export and the libcosim runner."""
