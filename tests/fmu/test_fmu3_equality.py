"""FMI 3.0 and FMI 2.0 FMUs give the same numbers (within 1e-12).

1. ``ballscrew run`` of a short UH scenario with friction feedback (the measured curve scaled by
   Steinert, so the curve travels mechanical -> thermal as an array and the preload feeds back),
   and of the same scenario with the iterative algorithm (each exchange repeated from saved FMU
   states: fmi3GetFMUState / fmi3SetFMUState), each once with ``--fmi-version 2`` and once with
   ``--fmi-version 3``: every number of summary.json, timeseries.csv and exchanges.csv. The FMI 2.0 run is the reference (tests/fmu/test_fmu_equality.py
   holds it equal to the in-process models). Each run is its own ``ballscrew`` process (pythonfmu and
   pythonfmu3 are never loaded together), both with one private user cache, where they build the FMUs
   (its compiled kernels linked to the session's, tests/helpers/cache.py).
2. FMPy's own simulation (``fmpy.simulate_fmu``) of each FMU alone, each version in its own process:
   the thermal FMU's internal cycle for 600 s, the mechanical FMU under an axial load; outputs and
   the arrays (FMI 3: one array variable; FMI 2: its element scalars).

Tolerance: 1e-12 relative, or 1e-12 absolute where the FMI 2.0 value is 0 (the brief's). The two
versions run the same adapter code on the same floats, so they agree exactly here; CSV files hold
10 significant digits (``float_format="%.10g"``), summary.json every digit.
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from helpers.cache import private_cache
from helpers.golden import VOLATILE, flatten
from helpers.scenarios import MINIMAL_SCENARIO_YAML

pytestmark = [pytest.mark.slow, pytest.mark.subprocess, pytest.mark.fmu]

REL, ZERO_ABS = 1e-12, 1e-12
VERSIONS = (2, 3)

ALGORITHMS = ("uh", "iterative")
SCENARIO = MINIMAL_SCENARIO_YAML.format(rig="wzl_test_rig") + """\
coupling:
  algorithm: {algorithm}
  exchange_steps: 4
friction:
  scaling: steinert
load_cases:
  axial_loads_N: [1000.0, 4000.0]
outputs:
  record_every_s: 60.0
  plots: false
"""
"""600 s at 500 rpm, 4 exchanges, the measured Stribeck curve scaled by Steinert's load dependence."""


def _assert_same(actual, reference, what: str) -> None:
    """Equal within REL relative, or ZERO_ABS absolute where the reference is 0; NaN where it is NaN."""
    a, r = np.asarray(actual, dtype=float), np.asarray(reference, dtype=float)
    assert a.shape == r.shape, (what, a.shape, r.shape)
    tol = np.where(r == 0.0, ZERO_ABS, REL * np.abs(r))
    same = (np.abs(a - r) <= tol) | (np.isnan(a) & np.isnan(r))
    assert same.all(), (what, np.argwhere(~same)[:5].tolist(), a[~same][:5], r[~same][:5])


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory) -> Path:
    """One private user cache for every child process of this module, where ``ballscrew run`` builds
    the FMUs of each version; its compiled kernels are the session's (helpers.cache)."""
    return private_cache(tmp_path_factory.mktemp("cache"))


def _child_env(cache_dir: Path) -> dict:
    return dict(os.environ, BALLSCREW_CACHE_DIR=str(cache_dir), OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")


@pytest.fixture(scope="module")
def all_runs(tmp_path_factory, cache_dir) -> dict[tuple[str, int], Path]:
    """Result folder of ``ballscrew run --fmi-version v`` per (algorithm, version)."""
    folder = tmp_path_factory.mktemp("fmi3_equality")
    out = {}
    for algorithm in ALGORITHMS:
        scenario = folder / f"{algorithm}_steinert.yaml"
        scenario.write_text(SCENARIO.format(algorithm=algorithm), encoding="utf-8")
        for version in VERSIONS:
            out[algorithm, version] = folder / f"{algorithm}_fmi{version}"
            proc = subprocess.run([sys.executable, "-m", "ballscrew_cosim.cli", "run", str(scenario), "--out",
                                   str(out[algorithm, version]), "--fmi-version", str(version), "--no-progress"],
                                  env=_child_env(cache_dir), capture_output=True, text=True, timeout=1800,
                                  check=False)
            assert proc.returncode == 0, (algorithm, version, proc.stdout[-2000:], proc.stderr[-3000:])
    return out


@pytest.fixture(scope="module", params=ALGORITHMS)
def runs(all_runs, request) -> dict[int, Path]:
    """Result folder per version of one algorithm."""
    return {version: all_runs[request.param, version] for version in VERSIONS}


def _summary(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text())


def test_each_run_used_its_fmi_version(runs, cache_dir):
    from fmpy import read_model_description

    for version, folder in runs.items():
        assert _summary(folder)["fmi_version"] == version
        resolved = yaml.safe_load((folder / "scenario.resolved.yaml").read_text())
        assert resolved["fmu"] == {"fmi_version": version}
    fmi3 = cache_dir / "fmus" / "fmi3"  # where ballscrew run builds the FMI 3.0 FMUs (the user cache)
    for name in ("BallScrewThermal", "BallScrewMechanical"):
        assert read_model_description(str(fmi3 / f"{name}.fmu")).fmiVersion == "3.0"
        assert read_model_description(str(cache_dir / "fmus" / f"{name}.fmu")).fmiVersion == "2.0"


def test_summary_numbers_equal(runs):
    ref, fmi3 = (dict(flatten(_summary(runs[v]))) for v in VERSIONS)
    assert ref.keys() == fmi3.keys()
    numbers = 0
    for key, want in ref.items():
        if key in VOLATILE:
            continue
        got = fmi3[key]
        if isinstance(want, float) and not isinstance(want, bool):
            _assert_same(got, want, key)
            numbers += 1
        else:
            assert got == want, (key, got, want)
    assert numbers >= 30, numbers  # load cases, sensors, heat flows, torques: the run really reported
    # it really ran with feedback: the nut heats (friction at 500 rpm for 600 s); source: heat only flows in
    assert ref["sensors_degC.T1"] > 20.5


@pytest.mark.parametrize("table", ["timeseries.csv", "exchanges.csv"])
def test_tables_equal(runs, table):
    ref, fmi3 = (pd.read_csv(runs[v] / table) for v in VERSIONS)
    assert list(ref.columns) == list(fmi3.columns)
    assert len(ref) >= (11 if table == "timeseries.csv" else 5)  # 600 s every 60 s; 4 exchanges + start
    _assert_same(fmi3.to_numpy(dtype=float), ref.to_numpy(dtype=float), table)


SIMULATE = """\
import json, sys
import numpy as np
from fmpy import simulate_fmu
args = json.loads(sys.argv[1])
res = simulate_fmu(args["fmu"], stop_time=args["stop"], output_interval=args["interval"],
                   start_values=args["start"], output=args["output"])
np.savez(args["out"], **{name: res[name] for name in res.dtype.names})
"""
"""FMPy's simulate_fmu in a child process: one FMI version per process."""


def _simulate(fmu: Path, out: Path, cache_dir: Path, **args) -> dict[str, np.ndarray]:
    spec = dict(args, fmu=str(fmu), out=str(out))
    proc = subprocess.run([sys.executable, "-c", SIMULATE, json.dumps(spec)], env=_child_env(cache_dir),
                          capture_output=True, text=True, timeout=900, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return dict(np.load(out))


def _fmi2_names(variable: str, size: int) -> list[str]:
    """The FMI 2.0 scalars of an FMI 3.0 array (docs/fmu.md: ``spindle.T[i]``, ``ball[j].<field>``)."""
    if variable.startswith("ball."):
        return [f"ball[{j + 1}].{variable[len('ball.'):]}" for j in range(size)]
    return [f"{variable}[{i + 1}]" for i in range(size)]


def _compare_alone(cache_dir, tmp_path, name: str, scalars: list[str], arrays: dict[str, int], **args):
    fmus = {2: cache_dir / "fmus" / f"{name}.fmu", 3: cache_dir / "fmus" / "fmi3" / f"{name}.fmu"}
    assert all(p.is_file() for p in fmus.values())  # built by the ballscrew runs (all_runs)
    fmi3 = _simulate(fmus[3], tmp_path / "fmi3.npz", cache_dir, output=scalars + list(arrays), **args)
    fmi2 = _simulate(fmus[2], tmp_path / "fmi2.npz", cache_dir,
                     output=scalars + [n for a, size in arrays.items() for n in _fmi2_names(a, size)], **args)
    _assert_same(fmi3["time"], fmi2["time"], "time")
    for s in scalars:
        _assert_same(fmi3[s], fmi2[s], s)
        assert np.isfinite(fmi2[s]).all(), s
    for a, size in arrays.items():
        assert fmi3[a].shape == (len(fmi2["time"]), size), (a, fmi3[a].shape)
        _assert_same(fmi3[a], np.column_stack([fmi2[n] for n in _fmi2_names(a, size)]), a)
    return fmi2


def test_fmpy_runs_the_thermal_fmu_alone_equal_to_fmi2(all_runs, cache_dir, tmp_path):
    """The thermal FMU's internal cycle (the scenario's 500 rpm pendulum) for 600 s in FMPy."""
    from ballscrew_cosim.coupling.fmu_parameters import thermal_parameters_fmi
    from ballscrew_cosim.fmi.backend import read_coupling_table
    from ballscrew_cosim.scenario import load_scenario

    scenario = load_scenario(all_runs["uh", 2].parent / "uh_steinert.yaml")
    table = read_coupling_table(cache_dir / "fmus" / "BallScrewThermal.fmu")
    sensors = ["T1", "T2", "T3", "T4", "T5"]
    fmi2 = _compare_alone(cache_dir, tmp_path, "BallScrewThermal",
                          sensors + ["nut_screw_heat", "stored_energy", "energy_balance_error"],
                          {f"{c}.T": len(table[c]) for c in ("spindle", "nut", "counternut")},
                          stop=600.0, interval=60.0, start=thermal_parameters_fmi(scenario))
    assert len(fmi2["time"]) == 11
    # it ran the cycle: friction heats the nut from the initial 293.15 K (source: heat only flows in)
    assert fmi2["T1"][-1] > 293.15 + 0.5


def test_fmpy_runs_the_mechanical_fmu_alone_equal_to_fmi2(all_runs, cache_dir, tmp_path):
    """The mechanical FMU cold under 3000 N in FMPy: scalars, the friction curve and per-ball arrays."""
    from ballscrew_rig import default_rig_path, load_rig
    from ballscrew_rig.friction_curve import friction_curve_speeds_rad_s

    from ballscrew_cosim.fmi.backend import read_coupling_table

    table = read_coupling_table(cache_dir / "fmus" / "BallScrewMechanical.fmu")
    curve = len(friction_curve_speeds_rad_s(load_rig(default_rig_path())))
    fmi2 = _compare_alone(cache_dir, tmp_path, "BallScrewMechanical",
                          ["displacement", "preload_force", "nut_friction_torque", "sensor_displacement"],
                          {"nut_friction_curve.torque": curve, "ball.normal_force": table["balls"],
                           "ball.max_pressure": table["balls"]},
                          stop=2.0, interval=1.0, start={"axial_load": 3000.0})
    # source: an axial load on the preloaded pair moves the test nut (not zero), and the balls carry it
    assert abs(fmi2["displacement"][-1]) > 1e-7 and math.isfinite(fmi2["displacement"][-1])
