"""Analytical oracles for the axisymmetric FE matrices and the implicit Euler scheme.

References: lumped body cooling (Biot << 1), T - T_inf = (T_0 - T_inf) exp(-h A t / (rho c V))
(the Biot-number lumped-capacity solution); fin with convection and adiabatic tip (Incropera, Fundamentals
of Heat and Mass Transfer, Eq. 3.75: theta / theta_b = cosh(m (L - x)) / cosh(m L), m^2 = h P / (k A_c)),
its transient by separation of variables; radial conduction in a hollow cylinder
(T = T_i + (T_o - T_i) ln(r / r_i) / ln(r_o / r_i)).
"""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from helpers.thermal import annulus, steel_matrices

RHO_C = 7850.0 * 470.0


def _implicit_euler(cap, K, q, T0, dt, steps):
    M = (sp.diags(cap) + dt * K).tocsc()
    lu = __import__("scipy.sparse.linalg", fromlist=["splu"]).splu(M)
    T = T0.copy()
    for _ in range(steps):
        T = lu.solve(cap * T + dt * q)
    return T


def test_lumped_body_cools_exponentially():
    body = annulus(0.01, 0.02, 0.05, 2, 4)
    cap, K = steel_matrices(body)
    h, t_inf, t0 = 10.0, 293.15, 313.15
    w = sum(body.surface_weights(n) for n in ("+r", "-r", "+z", "-z"))
    K = K + sp.diags(h * w)
    tau = cap.sum() / (h * w.sum())                    # rho c V / (h A)
    T = _implicit_euler(cap, K, h * w * t_inf, np.full(body.n_nodes, t0), 1.0, 1800)
    expected = t_inf + (t0 - t_inf) * math.exp(-1800.0 / tau)
    # Biot = h (V/A) / k ~ 1e-3 and dt / tau ~ 1e-3: lumped exponential within 0.01 K of 20 K
    assert abs(T.mean() - expected) < 0.01
    assert abs(cap.sum() - RHO_C * math.pi * (0.02 ** 2 - 0.01 ** 2) * 0.05) < 1e-9 * cap.sum()


def _fin(n_z: int, k: float = 50.0, h: float = 20.0, radius: float = 0.004, length: float = 0.2):
    """Solid rod, base (z = 0) held at theta_b = 1 by elimination, convection on the side, tip adiabatic."""
    body = annulus(0.0, radius, length, 1, n_z)
    cap, K = steel_matrices(body, k)
    K = (K + sp.diags(h * body.surface_weights("+r"))).tocsr()
    base = np.abs(body.nodes[:, 1]) < 1e-12
    free = ~base
    m = math.sqrt(2 * h / (k * radius))
    return body, cap, K, base, free, m


def test_fin_steady_state_matches_cosh_profile():
    body, cap, K, base, free, m = _fin(40)
    theta = np.zeros(body.n_nodes)
    theta[base] = 1.0
    theta[free] = spsolve(K[free][:, free].tocsc(), -K[free][:, base] @ theta[base])
    z = body.nodes[:, 1]
    exact = np.cosh(m * (0.2 - z)) / np.cosh(m * 0.2)
    # 1-D fin theory neglects the radial gradient (Biot = h R / k = 1.6e-3); 40 elements: error < 0.3 %
    assert np.max(np.abs(theta - exact)) < 3e-3


def test_fin_transient_matches_series_solution():
    body, cap, K, base, free, m = _fin(40)
    k, a_coef, length = 50.0, 50.0 / RHO_C, 0.2
    dt, steps = 2.0, 900
    A = (sp.diags(cap[free]) + dt * K[free][:, free]).tocsc()
    lu = __import__("scipy.sparse.linalg", fromlist=["splu"]).splu(A)
    rhs_base = -dt * (K[free][:, base] @ np.ones(base.sum()))
    theta = np.zeros(free.sum())
    for _ in range(steps):
        theta = lu.solve(cap[free] * theta + rhs_base)
    z = body.nodes[free, 1]
    t = dt * steps
    # theta = theta_s + sum_n b_n sin(l_n z) exp(-a (l_n^2 + m^2) t), l_n = (2n - 1) pi / (2 L)
    xq = np.linspace(0, length, 4001)
    steady = lambda x: np.cosh(m * (length - x)) / np.cosh(m * length)  # noqa: E731
    exact = steady(z)
    for n in range(1, 60):
        lam = (2 * n - 1) * math.pi / (2 * length)
        b_n = -2 / length * np.trapezoid(steady(xq) * np.sin(lam * xq), xq)
        exact += b_n * np.sin(lam * z) * math.exp(-a_coef * (lam ** 2 + m ** 2) * t)
    # at t = 1800 s the transient is half developed; implicit Euler dt = 2 s and 40 elements:
    # within 0.5 % of the base excess temperature
    assert np.max(np.abs(theta - exact)) < 5e-3
    assert 0.05 < theta.min() < 0.8  # the tip is still far from steady state (a real transient)


def _annulus_error(n: int) -> float:
    r_i, r_o = 0.02, 0.06
    body = annulus(r_i, r_o, 0.01, n, 1)
    _, K = steel_matrices(body)
    r = body.nodes[:, 0]
    fixed = (np.abs(r - r_i) < 1e-12) | (np.abs(r - r_o) < 1e-12)
    T = np.where(np.abs(r - r_i) < 1e-12, 1.0, 0.0)
    free = ~fixed
    T[free] = spsolve(K[free][:, free].tocsc(), -K[free][:, fixed] @ T[fixed])
    exact = 1.0 + (0.0 - 1.0) * np.log(r / r_i) / math.log(r_o / r_i)
    # error at the mid radius r = 0.04 m (a node for every even n)
    mid = np.abs(r - 0.04) < 1e-12
    return float(np.max(np.abs(T[mid] - exact[mid])))


def test_mesh_refinement_converges_with_second_order():
    errors = [_annulus_error(n) for n in (2, 4, 8, 16)]
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(3)]
    # bilinear elements with r-weighted forms: nodal error O(h^2) for ln r (observed order 2 +/- 0.2)
    assert all(abs(o - 2.0) < 0.2 for o in orders[1:]), orders


def test_time_step_refinement_shows_first_order():
    body = annulus(0.01, 0.02, 0.05, 1, 2)
    cap, K = steel_matrices(body)
    h, t0 = 200.0, 1.0
    w = body.surface_weights("+r")
    K = (K + sp.diags(h * w)).toarray()
    # exact solution of the semi-discrete system MB T' = -K T: T(t) = expm(-MB^-1 K t) T_0
    from scipy.linalg import expm
    exact = expm(-(K / cap[:, None]) * 400.0) @ np.full(body.n_nodes, t0)
    errors = []
    for dt in (20.0, 10.0, 5.0, 2.5):
        T = _implicit_euler(cap, sp.csr_matrix(K), np.zeros(body.n_nodes), np.full(body.n_nodes, t0), dt,
                            int(round(400 / dt)))
        errors.append(np.max(np.abs(T - exact)))
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(3)]
    # implicit Euler is first order: halving dt halves the error (order 1 +/- 0.15)
    assert all(abs(o - 1.0) < 0.15 for o in orders), orders
