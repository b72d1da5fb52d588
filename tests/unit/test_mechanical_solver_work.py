"""The mechanical solve at an exchange does only the work it must, and converges as before.

- the equilibrium is converged to round-off past the force criterion: the polished solution is the
  fixed point of plain Newton (two more fresh Newton steps move it by no more than round-off);
- the tangent factor kept between Newton steps and load steps: a re-solve of the same inputs takes
  no Newton step, one residual evaluation and no factorisation;
- the warm-started Hertz ellipticity (one elliptic-integral evaluation) equals the cold-started one;
- the pure-rolling distance (Newton in d/a) is the root of Eq. 17;
- the drilling moment's merged sort gives the pointwise capped integral (also in
  test_friction_vectorised.py) when speeds and thresholds tie.
Counters, not timings (no timing limits in tests).
"""
from __future__ import annotations

import numpy as np
import pytest
from ballscrew_mechanical import MechanicalModel, MechanicalOptions, friction, hertz, load_jobs, thermal_loads
from ballscrew_mechanical.equilibrium import LoadStep, SolverCounts, TangentFactor, ball_tangent
from ballscrew_mechanical.friction_kernel import split_at_cap


@pytest.fixture(scope="module")
def model(rig):
    m = MechanicalModel(rig, MechanicalOptions(friction_scaling="steinert", ring_compliance=True,
                                               radial_thermal_expansion=True))
    m.solve(None, 0.0)
    return m


def test_polished_solution_is_a_fixed_point_of_full_newton(model, rig):
    # Two more fresh Newton steps (new tangent, new factor each) from the polished Static
    # Equilibrium of a warm state (+5 K on the spindle, +3 K on the nuts): the displacement output
    # moves by < 2e-17 m (1e-11 of a 2 um displacement: 100 times below the 1e-9 agreement of fresh
    # and used models, tests/fmu/test_mechanical_history.py) and the residual stays at round-off
    # (< 1e-8 N; the residual floor is a few 1e-10 N for forces of 1e3..1e5 N)
    element_T = {name: np.full(len(b.sections), rig.assembly_temperature_K + (5.0 if name == "spindle" else 3.0))
                 for name, b in model.bodies.items()}
    model.solve_element_temperatures(element_T, 0.0)
    cfg = model._configuration(model.default_nut_position_m)
    fR, _, elong = thermal_loads.thermal_load(model, cfg, element_T)
    f = fR + load_jobs.spacer_load(model, cfg, cfg.spacer_overlap_m + elong, len(cfg.R))
    step = LoadStep(cfg, cfg.S_spacer, f, SolverCounts())
    u0 = cfg.u_warm.copy()
    rq, st = step.residual(u0)
    assert np.max(np.abs(rq)) < 1e-8
    u = u0
    for _ in range(2):
        u = u + TangentFactor(cfg.S_spacer + ball_tangent(cfg, st), cfg.T).step(rq)
        rq, st = step.residual(u)
    d0, d1 = cfg.disp_op @ u0, cfg.disp_op @ u
    assert abs(d1 - d0) <= 2e-17
    assert np.max(np.abs(rq)) < 1e-8


def test_a_resolve_of_the_same_inputs_costs_one_residual(model):
    # the state of the last solve is the warm start: force criterion met at once, polish floor met
    # at once -> 0 Newton steps, 1 residual evaluation, 0 factorisations (the Static Equilibrium
    # of a preload-only solve is one load step)
    model.solve(None, 0.0)
    before = dict(vars(model.solver_counts))
    r = model.solve(None, 0.0)
    after = vars(model.solver_counts)
    assert r.iterations == 0
    assert after["residuals"] - before["residuals"] == 1
    assert after["factorisations"] - before["factorisations"] == 0


def test_warm_started_ellipticity_equals_the_cold_start():
    # Reference: Newton from the Hamrock-Brewe start to |d ln k| < 1e-12 (three or more elliptic
    # evaluations); warm: started 1e-8 off, one evaluation and the first-order K, E; 1e-13 relative
    F = np.linspace(0.6, 0.98, 50)
    k, K, E = hertz.ellipticity_exact(F)
    kw, Kw, Ew = hertz.ellipticity_exact(F, k_start=k * (1 + 1e-8))
    np.testing.assert_allclose(kw, k, rtol=1e-13, atol=0)
    np.testing.assert_allclose(Kw, K, rtol=1e-13, atol=0)
    np.testing.assert_allclose(Ew, E, rtol=1e-13, atol=0)


def test_pure_rolling_distance_solves_eq_17():
    # Eq. 17: d^5 - 5/3 d^3 (D^2 + a^2) + 5 d D^2 a^2 - 5/3 D^2 a^3 = 0 with 0 < d < a; residual
    # relative to the largest term below 1e-13 for a/D from 1e-4 to 0.3 (beyond ball-screw contacts)
    D = 6e-3
    a = D * np.geomspace(1e-4, 0.3, 40)
    d = friction.pure_rolling_distance(a, D)
    terms = np.stack([d ** 5, 5 / 3 * d ** 3 * (D ** 2 + a ** 2), 5 * d * D ** 2 * a ** 2, 5 / 3 * D ** 2 * a ** 3])
    res = terms[0] - terms[1] + terms[2] - terms[3]
    assert np.all((d > 0) & (d < a))
    assert np.max(np.abs(res) / terms.max(axis=0)) < 1e-13


def test_capped_split_counts_a_tie_as_capped():
    # tau = min(eta omega r / h, c_L p): at s = t_j both are equal, so the point may go either way;
    # the rule (t <= s capped, as the comparison it replaced) is kept: thresholds 0, 1, 2, 3 and
    # s = 2 -> points 0, 1, 2 capped, point 3 fluid; s = -1 -> none capped; s = inf -> all
    t = np.array([[3.0, 0.0, 2.0, 1.0]])
    fluid = np.array([[30.0, 0.0, 20.0, 10.0]])
    capped = np.array([[300.0, 0.5, 200.0, 100.0]])
    fluid_k, capped_k = split_at_cap(t, fluid, capped, np.array([[2.0, -1.0, np.inf]]), 1)
    np.testing.assert_array_equal(fluid_k, [[30.0, 60.0, 0.0]])
    np.testing.assert_array_equal(capped_k, [[300.5, 0.0, 600.5]])
