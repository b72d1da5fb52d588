"""The bordered band tangent (ballscrew_mechanical.banded_tangent) against the dense tangent it
replaces (equilibrium.ball_tangent + TangentFactor, the definition)."""
from __future__ import annotations

import numpy as np
import pytest
from ballscrew_mechanical import (
    MechanicalModel,
    MechanicalOptions,
    ball_kernel,
    equilibrium,
)
from ballscrew_mechanical.banded_tangent import BandedFactor, band_layout


@pytest.fixture(scope="module")
def model(rig):
    m = MechanicalModel(rig, MechanicalOptions(friction_scaling="steinert", ring_compliance=True,
                                               radial_thermal_expansion=True))
    m.solve(None, 3000.0)
    return m


def _state(model, nut_position_m=None):
    cfg = model._configuration(model.default_nut_position_m if nut_position_m is None else nut_position_m)
    st, _, _ = equilibrium.ball_forces(cfg, cfg.u_warm, False)
    return cfg, st


def _dense_of(band, border, layout) -> np.ndarray:
    """The symmetric matrix in retained DOF order that a band and border stand for."""
    kd, na, n = layout.half_bandwidth, layout.interior, len(layout.order)
    P = np.zeros((n, n))
    for d in range(kd + 1):
        idx = np.arange(d, na)
        P[idx - d, idx] = band[kd - d, d:]
        P[idx, idx - d] = band[kd - d, d:]
    P[:, na:] = border
    P[na:, :] = border.T
    J = np.empty_like(P)
    J[np.ix_(layout.order, layout.order)] = P
    return J


@pytest.mark.parametrize("where", ["middle", "start", "end"])
def test_band_and_border_hold_the_whole_tangent(model, rig, where):
    """At three nut positions: the band + border assembled by the kernel is the dense tangent
    K + sum coef^T T coef entry for entry (the same sums in the same order: equal to the bit), the
    interior's half-bandwidth is far below the dense 255 and the border is one or two DOFs."""
    lo, hi = rig.nut_center_range_m()
    z = {"middle": None, "start": lo + 1e-3, "end": hi - 1e-3}[where]
    if z is not None:
        model.solve(None, 0.0, nut_position_m=z)
    cfg, st = _state(model, z)
    layout = band_layout(cfg)
    band, border = layout.stiffness_parts(cfg.S_spacer)
    ball_kernel.add_ball_tangent_band(band, border, (layout.half_bandwidth, layout.interior), cfg.coef,
                                      layout.ball_positions, st.tangent)
    dense = equilibrium.ball_tangent(cfg, st, cfg.S_spacer)
    got = _dense_of(band, border, layout)
    upper = np.triu(np.ones_like(dense, dtype=bool))
    P = np.empty(len(layout.order), dtype=np.int64)
    P[layout.order] = np.arange(len(layout.order))
    stored = P[:, None] <= P[None, :]               # the triangle the band holds: position(i) <= position(j)
    np.testing.assert_array_equal(got[stored], dense[stored])
    np.testing.assert_allclose(got[~upper], dense[~upper], rtol=1e-13, atol=1e-6)   # dense is symmetric to round-off
    assert layout.half_bandwidth < 60 and 1 <= len(layout.order) - layout.interior <= 2


def test_band_factor_solves_the_dense_tangent(model):
    """The band factor's step du solves the dense tangent: backward error
    |J du - r| / (|J| |du| + |r|) below 1e-15 and within 10x the dense Cholesky's own, and du equals
    the dense step to the tangent's condition: 1e-9 of its largest component."""
    cfg, st = _state(model)
    problem = equilibrium.LoadStep(cfg, cfg.S_spacer, np.zeros(len(cfg.R)), equilibrium.SolverCounts())
    factor = problem.factor(st)
    assert isinstance(factor, BandedFactor)
    J = equilibrium.ball_tangent(cfg, st, cfg.S_spacer)
    r = np.random.default_rng(3).standard_normal(len(cfg.R)) * 1e3
    du = factor.step(r)
    dense = equilibrium.TangentFactor(J, None).step(r)

    def backward_error(x):
        return np.linalg.norm(J @ x - r) / (np.linalg.norm(J, 2) * np.linalg.norm(x) + np.linalg.norm(r))

    assert backward_error(du) < 1e-15 and backward_error(du) < 10 * backward_error(dense)
    np.testing.assert_allclose(du, dense, rtol=0, atol=1e-9 * np.abs(dense).max())


def test_a_tangent_that_is_not_positive_definite_falls_back_to_the_dense_factor(model, monkeypatch):
    """A band that is not positive definite raises LinAlgError; LoadStep.factor then returns the
    dense factor with its damped least-squares fallback (a ball set that lost all contact)."""
    cfg, st = _state(model)
    layout = band_layout(cfg)
    band, border = layout.stiffness_parts(cfg.S_spacer)
    band[layout.half_bandwidth, 5] = -1.0
    with pytest.raises(np.linalg.LinAlgError):
        BandedFactor(band, border, layout)

    def not_positive(*args):
        raise np.linalg.LinAlgError("leading minor 6 not positive definite")

    monkeypatch.setattr(equilibrium, "BandedFactor", not_positive)
    problem = equilibrium.LoadStep(cfg, cfg.S_spacer, np.zeros(len(cfg.R)), equilibrium.SolverCounts())
    assert isinstance(problem.factor(st), equilibrium.TangentFactor)


def test_solution_with_the_band_factor_equals_the_dense_one(rig, monkeypatch):
    """A warm solve with load (Static Equilibrium + external load job) with the band factor and
    with the dense factor: displacement, preload and every ball force equal to 1e-11 relative (both
    are polished to round-off; the factors differ by round-off)."""
    T = {"spindle": 5.0, "test_nut": 3.0, "counter_nut": 3.0}

    def run():
        m = MechanicalModel(rig, MechanicalOptions(friction_scaling="steinert", ring_compliance=True,
                                                   radial_thermal_expansion=True))
        element_T = {name: np.full(len(b.sections), rig.assembly_temperature_K + T.get(name, 2.0))
                     for name, b in m.bodies.items()}
        return m.solve_element_temperatures(element_T, 4000.0)

    band = run()

    def dense_only(*args):
        raise np.linalg.LinAlgError("dense reference")

    monkeypatch.setattr(equilibrium, "BandedFactor", dense_only)
    dense = run()
    assert band.displacement_m == pytest.approx(dense.displacement_m, rel=1e-11)
    assert band.preload_force_N == pytest.approx(dense.preload_force_N, rel=1e-11)
    np.testing.assert_allclose(band.balls.normal_force_N, dense.balls.normal_force_N, rtol=1e-11, atol=1e-9)
    assert abs(band.displacement_m) > 1e-7           # a loaded, warm state: the comparison means something


def test_condensed_factor_is_the_sparse_solve(model):
    """K_CC's band Cholesky (the WZL rig's condensed DOFs: half-bandwidth 11) solves as SuperLU
    does, to 1e-12 relative for one and for many right-hand sides; a matrix of wide band (a random
    symmetric positive definite one) takes SuperLU's path and solves to 1e-12 too."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla
    from ballscrew_mechanical.assembly import CondensedFactor

    cfg = model._configuration(model.default_nut_position_m)
    K_CC = model.structure.K_base[cfg.C][:, cfg.C].tocsc()
    assert cfg.lu_CC._band is not None
    rng = np.random.default_rng(5)
    for b in (rng.standard_normal(len(cfg.C)), rng.standard_normal((len(cfg.C), 3))):
        x, ref = cfg.lu_CC.solve(b), spla.splu(K_CC).solve(b)
        np.testing.assert_allclose(x, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    A = rng.standard_normal((60, 60))
    wide = sp.csc_matrix(A @ A.T + 60 * np.eye(60))
    factor = CondensedFactor(wide)
    assert factor._band is None
    b = rng.standard_normal(60)
    np.testing.assert_allclose(wide @ factor.solve(b), b, rtol=0, atol=1e-12 * np.abs(b).max())
