"""The FMI runtime of the project's slaves: the variable table, the model-adapter base, the call
rules and the pythonfmu / pythonfmu3 front ends (FMI 2.0 and 3.0 co-simulation)."""
