"""The distinct nut paths of a run (ballscrew_thermal.nut_paths) and the time loop's overlap cache
(kernel.run_increments) against the definition: the overlap computed afresh for every increment
(a table with one row per increment). Bit for bit: the cache reuses the numbers of the same function
of the same path, so any difference is a cache that hands out a wrong slot."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from ballscrew_rig import PendulumCycle, default_rig_path, load_rig
from ballscrew_thermal import ThermalModel
from ballscrew_thermal.nut_paths import NutPaths
from ballscrew_thermal.simulate import _schedule
from ballscrew_thermal.stepper import RunBuffers

RPM = 2 * math.pi / 60


@pytest.fixture(scope="module")
def rig():
    return load_rig(default_rig_path())


def test_distinct_paths_give_back_every_row_and_keep_signed_zeros_apart():
    rng = np.random.default_rng(4)
    base = rng.uniform(-0.3, 0.3, (7, 3))
    path = base[rng.integers(0, 7, 200)]
    path[5] = [0.0, 0.1, 0.2]
    path[6] = [-0.0, 0.1, 0.2]
    paths = NutPaths.of(path)
    assert np.array_equal(paths.rows.view(np.int64), path.view(np.int64))     # the bytes, signs of zero included
    assert len({row.tobytes() for row in path}) == paths.table.shape[0] == 9
    assert paths.ids.dtype == np.int64 and len(paths) == 200
    window = paths[10:26]
    assert window.table is paths.table and np.array_equal(window.rows, path[10:26])


def _run(model, sched, n):
    """Temperatures [K] and losses [W] after the schedule's n increments from the initial state."""
    model.reset()
    buffers = RunBuffers(np.empty((n, 2)), np.full(n, -1, dtype=np.int64), np.empty((0, model.state.temperatures_K.size)))
    model.stepper.run(model.state, sched, 293.15, 0, n, buffers)
    return model.state.temperatures_K.copy(), buffers.losses


@pytest.mark.parametrize("increment_s", [6.0, 1.0])
def test_cached_overlaps_are_the_overlaps_of_every_increment(rig, increment_s):
    """A pendulum cycle's run with the paths deduplicated (the cycle repeats: far fewer distinct paths
    than increments), with a window's ids into a larger table (cache slots shared by several paths:
    a slot is recomputed when another path takes it), against one table row per increment."""
    model = ThermalModel(rig, rig.thermal_parameters.calibrated, time_increment_s=increment_s)
    lo = rig.nut_center_range_m()[0]
    cycle = PendulumCycle(0.5, 500 * RPM, 3000 * RPM, 0.5, lo, rig.spindle.thread.lead_m)
    sched, dts = _schedule(model.system, cycle, 1800.0, 0.4, 293.15, 0.0)
    n = dts.size
    assert sched.paths.table.shape[0] < n / 3           # the claim the cache rests on
    every = dataclasses.replace(sched, paths=NutPaths(sched.paths.rows, np.arange(n, dtype=np.int64)))
    T_every, losses_every = _run(model, every, n)
    T_cached, losses_cached = _run(model, sched, n)
    assert np.array_equal(T_cached, T_every) and np.array_equal(losses_cached, losses_every)
    # 16 increments whose ids point into the whole table: 16 slots, and paths that take each other's
    table = sched.paths.table
    assert table.shape[0] > 33
    ids = np.array([0, 16, 0, 16, 32, 0, 1, 17, 1, 33, 2, 2, 18, 0, 16, 32], dtype=np.int64)   # slot = id mod 16
    window = dataclasses.replace(every, paths=NutPaths(table, ids))
    own = dataclasses.replace(every, paths=NutPaths(table[ids], np.arange(16, dtype=np.int64)))
    T_window, losses_window = _run(model, window, 16)
    T_own, losses_own = _run(model, own, 16)
    assert np.array_equal(T_window, T_own) and np.array_equal(losses_window, losses_own)
    assert np.ptp(T_cached) > 0.1          # the run heated the rig: the comparison means something
