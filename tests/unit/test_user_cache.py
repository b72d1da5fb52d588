"""The per-user cache: compiled thermal kernels and the air table survive the process (without
the cache every new FMU process paid 11-15 s of numba compilation and ~4 s of CoolProp import)."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from dataclasses import fields

import numpy as np
import pytest

CHILD = textwrap.dedent("""
    from ballscrew_rig import default_rig_path, load_rig
    from ballscrew_thermal import ThermalInputs, ThermalModel
    from ballscrew_thermal import kernel
    rig = load_rig(default_rig_path())
    model = ThermalModel(rig, rig.thermal_parameters.calibrated)
    model.step(2.0, ThermalInputs(52.36, 0.87, 0.45, 293.15))
    hits = sum(sum(f.stats.cache_hits.values()) for f in vars(kernel).values() if hasattr(f, "stats"))
    misses = sum(sum(f.stats.cache_misses.values()) for f in vars(kernel).values() if hasattr(f, "stats"))
    print("HITS", hits, "MISSES", misses)
""")


def _child(cache_dir) -> tuple[int, int]:
    env = dict(os.environ, BALLSCREW_CACHE_DIR=str(cache_dir))
    proc = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    words = proc.stdout.split()
    return int(words[words.index("HITS") + 1]), int(words[words.index("MISSES") + 1])


@pytest.mark.slow
@pytest.mark.subprocess
def test_second_process_loads_the_kernels_from_the_user_cache(tmp_path):
    hits, misses = _child(tmp_path)
    assert misses > 0 and hits == 0  # empty cache: compiled
    assert any((tmp_path / "numba").glob("kernel-*/*.nbi"))  # written under BALLSCREW_CACHE_DIR
    hits, misses = _child(tmp_path)
    assert hits > 0 and misses == 0  # a new process: every kernel from the cache, nothing compiled


@pytest.mark.slow
def test_cached_air_table_equals_coolprop(tmp_path, monkeypatch):
    from ballscrew_thermal import air

    monkeypatch.setenv("BALLSCREW_CACHE_DIR", str(tmp_path))
    air.air_table.cache_clear()
    try:
        first = air.air_table()  # computed and stored
        assert air._table_cache_file().is_file()
        air.air_table.cache_clear()
        stored = air.air_table()  # read back
        fresh = air.coolprop_air_table()
        for f in fields(fresh):
            assert np.array_equal(getattr(stored, f.name), getattr(fresh, f.name)), f.name  # bit for bit
            assert np.array_equal(getattr(first, f.name), getattr(fresh, f.name)), f.name
    finally:
        air.air_table.cache_clear()
