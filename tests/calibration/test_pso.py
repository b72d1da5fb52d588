"""The particle swarm against known minima, Eq. 51 sizes, refresh and determinism."""
import numpy as np
import pytest
from ballscrew_cosim.calibration.thermal.pso import (
    BoxMapping,
    ParticleSwarm,
    PsoOptions,
    SwarmState,
    swarm_size,
)


@pytest.mark.parametrize("d, n", [(1, 14), (2, 16), (4, 18), (5, 19), (6, 20), (10, 23), (11, 24)])
def test_swarm_size_eq51(d, n):
    # ceil(10 + 4 sqrt(D)); the thesis' "11 parameters, 23 particles" matches D = 10, i.e. after tying
    # alpha_bearingsSpindle = alpha_bearingsSupports.
    assert swarm_size(d) == n


def _sphere(x):
    return np.sum((x - np.array([0.3, 0.7, 0.55])) ** 2, axis=1)


def test_finds_quadratic_minimum():
    swarm = ParticleSwarm(3, PsoOptions(particles=swarm_size(3)), seed=1)
    state = swarm.minimise(_sphere, 80)
    assert state.gbest_x == pytest.approx([0.3, 0.7, 0.55], abs=1e-3)
    assert state.gbest_f < 1e-6


def test_finds_rosenbrock_minimum():
    box = BoxMapping(np.array([-2.0, -1.0]), np.array([2.0, 3.0]), np.array([False, False]))

    def rosen(u):
        x, y = box.from_unit(u).T
        return (1 - x) ** 2 + 100 * (y - x ** 2) ** 2

    state = ParticleSwarm(2, PsoOptions(particles=30), seed=4).minimise(rosen, 300)
    assert box.from_unit(state.gbest_x) == pytest.approx([1.0, 1.0], abs=0.02)


def test_same_seed_same_result_and_different_seed_differs():
    a = ParticleSwarm(3, PsoOptions(particles=17), seed=11).minimise(_sphere, 15)
    b = ParticleSwarm(3, PsoOptions(particles=17), seed=11).minimise(_sphere, 15)
    c = ParticleSwarm(3, PsoOptions(particles=17), seed=12).minimise(_sphere, 15)
    assert a.history == b.history and np.array_equal(a.gbest_x, b.gbest_x)
    assert not np.array_equal(a.gbest_x, c.gbest_x)


def test_refresh_reinitialises_stagnant_particles_but_keeps_global_best():
    # a constant cost never improves a personal best after the first iteration: every particle but
    # the best's owner is stagnant after refresh_after iterations.
    swarm = ParticleSwarm(2, PsoOptions(particles=10, refresh_after=3), seed=0)
    flat = lambda x: np.ones(len(x))  # noqa: E731
    swarm.minimise(flat, 4)
    assert swarm.state.refreshed == 9
    assert swarm.state.gbest_f == 1.0
    off = ParticleSwarm(2, PsoOptions(particles=10, refresh_after=None), seed=0)
    off.minimise(flat, 4)
    assert off.state.refreshed == 0


def test_state_round_trip_continues_bit_for_bit():
    opts = PsoOptions(particles=14, refresh_after=2)
    full = ParticleSwarm(3, opts, seed=5).minimise(_sphere, 12)
    half = ParticleSwarm(3, opts, seed=5)
    half.minimise(_sphere, 6)
    import json
    restored = SwarmState.from_dict(json.loads(json.dumps(half.state.to_dict())))
    rest = ParticleSwarm.from_state(3, opts, restored).minimise(_sphere, 12)
    assert rest.history == full.history
    assert np.array_equal(rest.gbest_x, full.gbest_x) and np.array_equal(rest.x, full.x)


def test_box_mapping_linear_and_log():
    box = BoxMapping(np.array([10.0, 0.5]), np.array([1000.0, 2.5]), np.array([True, False]))
    assert box.to_unit(np.array([100.0, 1.5])) == pytest.approx([0.5, 0.5])
    assert box.from_unit(np.array([0.0, 1.0])) == pytest.approx([10.0, 2.5])
