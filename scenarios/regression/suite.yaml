# Example regression suite for `ballscrew regress scenarios/regression` (docs/ci.md).
# Each scenario runs and is compared with its stored results in reference/<scenario file stem>/
# (written by `ballscrew regress scenarios/regression --update`, which records the version and date
# in reference/<name>/baseline.json). Short, cheap runs: the suite runs in seconds.
name: regression
scenarios:
  - quick_nuh.yaml
  - quick_uh.yaml
references: reference
tolerances: tolerances.yaml
backend: inprocess   # the model objects directly (same numbers as the FMUs); `--backend fmu` runs the FMUs
