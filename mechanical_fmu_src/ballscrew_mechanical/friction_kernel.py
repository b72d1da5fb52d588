"""Compiled (numba) kernels of Steinert's friction model at many speeds (thesis Eq. 3-9, 13-25).

The nut friction curve evaluates Steinert's model for every ball contact (n, 2) at every curve
speed (K): per contact and speed the film (Eq. 3-7, 9), the rolling (Eq. 16-21) and the drilling
friction (Eq. 22-25), whose EHD part is an integral over the contact ellipse (Eq. 23). Here in
explicit loops, nothing allocated per contact and speed:

- the speed enters the Hamrock-Dowson groups only through the entrainment speed u = u_1 |omega|
  (u_1 at unit spindle speed, :func:`.friction.kinematics`), so a power of U, of U G / W or of the
  Murch-Wilson L is a power per contact times a power per speed (U^0.68 = U_1^0.68 |omega|^0.68):
  one ``pow`` per contact and one per speed, not one per contact and speed (the same numbers to a
  few units in the last place);
- the drilling moment's quadrature field (pressure, Roelands viscosity, shear caps) is built once per
  contact; its points capped at every finite speed of the contact (cap threshold t below the
  smallest spin-to-film ratio s) or at none (t above the largest) are summed, only the others
  (about a third) sorted by t, and each speed finds its count of capped points by moving a pointer
  from the previous speed's (O(1) per speed when s grows with the speed, exact in any order). A
  contact's points are read in the order left by the previous contact of its column: neighbouring
  balls have nearly the same order, so the insertion sort moves a few points;
- inside, the speed axis is the last one, so the loops over the speeds are the inner ones
  (vectorised where they have no branch).

All functions are compiled with ``cache=True`` into the per-user cache of
:mod:`ballscrew_mechanical.compile_cache`.
"""
from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from . import compile_cache  # noqa: F401 - registers the per-user cache locator before the decorators run

ROELANDS_P0_PA = 1.96e8
"""Roelands pressure constant: 1 / 5.1e-9 Pa."""
ROLLING_NEWTON_STEPS = 6
"""Newton steps of :func:`pure_rolling_distance` (quadratic from |y - y*| < 0.01: round-off after 4)."""

_GL_X, _GL_W = np.polynomial.legendre.leggauss(12)
DRILL_RHO = 0.5 * (_GL_X + 1)            # radial coordinate of the drilling rule, in [0, 1]
_DRILL_PHI = 0.25 * np.pi * (_GL_X + 1)  # its angle, in [0, pi/2]
_COS_PHI, _SIN_PHI = np.cos(_DRILL_PHI), np.sin(_DRILL_PHI)
DRILL_W = np.outer(0.5 * _GL_W * DRILL_RHO, 0.25 * np.pi * _GL_W)
"""Weights w_rho w_phi rho (Jacobian rho; times a b in the moment) of the 12 x 12 Gauss-Legendre rule
on the quarter ellipse in elliptic polar coordinates, (rho, phi)."""
_POINTS = DRILL_W.size

SteinertContacts = namedtuple("SteinertContacts", "Q a b p ellipticity Rx U1 W u1 d roll spin")
"""Per contact (n, 2), C order: normal force Q [N], semi-axes a (across), b [m], p_max [Pa], Hertz
ellipticity, R_x [m], U at unit spindle speed, W [-]; per ball (n,): entrainment speed at unit
spindle speed u_1 [m s/rad], pure-rolling distance d (n, 2) [m], rolling ratio omega_R / omega (n,),
spin ratio omega_B / omega (n, 2)."""
SteinertConstants = namedtuple("SteinertConstants", "G eta0 alpha_p beta_T oil_conductivity rq film_factor B C "
                                                    "D mu_slide mu_coulomb damping c_L")
"""G = alpha_p E' [-], eta_0 [Pa s], alpha_p [1/Pa], temperature-viscosity coefficient [1/K], oil
conductivity [W/(m K)], composite roughness R_q [m], Lambda_Factor (Eq. 6), B, C (Eq. 9), ball
diameter [m], slide and Coulomb friction coefficients, damping constant [m], c_L [-]."""
PARTS = ("hysteresis", "rolling", "drilling", "rolling_coulomb", "rolling_ehd", "drilling_coulomb", "drilling_ehd")
"""Rows of the parts returned by :func:`steinert_speeds`."""


@njit(cache=True, error_model="numpy")
def roelands_viscosity(eta0: float, p: float, alpha_p: float) -> float:
    """Roelands pressure-viscosity law (Roelands 1966; Hamrock, Fundamentals of Fluid Film Lubr.,
    Eq. 4.8) [Pa s]: eta_0 [Pa s] at pressure p [Pa], pressure-viscosity coefficient alpha_p [1/Pa]."""
    lg = math.log(eta0) + 9.67
    Z = alpha_p * ROELANDS_P0_PA / lg
    return eta0 * math.exp(lg * ((1 + p / ROELANDS_P0_PA) ** Z - 1))


@njit(cache=True, error_model="numpy")
def pure_rolling_distance(a, ball_diameter_m: float, out) -> None:
    """Distance d [m] of the pure-rolling points from the contact centre, root of Eq. 17 in (0, a),
    for every semi-axis of the flat array ``a`` [m], into ``out`` (:func:`.friction.pure_rolling_distance`).

    In y = d / a and e = (a / D)^2: g(y) = e y^5 - 5/3 (1 + e) y^3 + 5 y - 5/3 = 0; Newton from the
    Heathcote value y = 0.3473 (e -> 0), monotone (g concave there), round-off in a few steps.
    """
    for m in range(a.size):
        e = (a[m] / ball_diameter_m) ** 2
        y = 0.3473
        for _ in range(ROLLING_NEWTON_STEPS):
            y2 = y * y
            g = ((e * y2 - 5 / 3 * (1 + e)) * y2 + 5) * y - 5 / 3
            dg = (5 * e * y2 - 5 * (1 + e)) * y2 + 5
            y = y - g / dg
        out[m] = y * a[m]


# --------------------------------------------------------------------------- drilling moment, Eq. 23
@njit(cache=True, error_model="numpy")
def _rings(a, b, p_max, lubricant, ring) -> None:
    """The quadrature's values of one contact (semi-axes ``a``, ``b`` [m], ``p_max`` [Pa];
    ``lubricant`` = (eta_0 [Pa s], alpha_p [1/Pa], c_L [-])) into ``ring`` (3, 12): the Hertz pressure
    p and its Roelands viscosity eta on the 12 radii (they depend on rho only) and r / rho =
    sqrt((b cos phi)^2 + (a sin phi)^2) on the 12 angles."""
    eta0, alpha_p, _c_L = lubricant
    for i in range(12):
        ring[0, i] = p_max * math.sqrt(max(1 - DRILL_RHO[i] ** 2, 0.0))
        ring[1, i] = roelands_viscosity(eta0, ring[0, i], alpha_p)
        ring[2, i] = math.sqrt((b * _COS_PHI[i]) ** 2 + (a * _SIN_PHI[i]) ** 2)


@njit(cache=True, error_model="numpy")
def _drilling_field(ring, c_L: float, points) -> None:
    """The field of one contact at its 144 points (rho_i, phi_j), index 12 i + j, into ``points``
    (3, 144): the threshold t = capped / fluid (0 where fluid = 0) above which (s >= t) the point is
    capped, ``fluid`` = eta(p) r^2 w (fluid shear moment per unit s = omega_B / h) and ``capped`` =
    c_L p r w (capped shear moment); ``ring`` of :func:`_rings`."""
    for i in range(12):
        eta, p = ring[1, i], ring[0, i]
        for j in range(12):
            r = DRILL_RHO[i] * ring[2, j]
            rw = r * DRILL_W[i, j]
            fluid = eta * r * rw
            capped = c_L * p * rw
            points[0, 12 * i + j] = capped / fluid if fluid > 0 else 0.0
            points[1, 12 * i + j] = fluid
            points[2, 12 * i + j] = capped


@njit(cache=True, error_model="numpy")
def _finite_range(s_row):
    """Smallest and largest finite value of ``s_row`` (inf, -inf if none)."""
    lo, hi = np.inf, -np.inf
    for m in range(s_row.size):
        if math.isfinite(s_row[m]):
            lo, hi = min(lo, s_row[m]), max(hi, s_row[m])
    return lo, hi


@njit(cache=True, error_model="numpy")
def _partition(points, order, s_lo: float, s_hi: float, work):
    """The points (``points`` (3, P): t, fluid, capped) in ``order``: those with s_lo < t <= s_hi
    (capped at some of the speeds, fluid at others) into the field ``work[2]`` and to the front of
    ``order``, in their order; those with t <= s_lo (capped at every finite speed) and t > s_hi (fluid
    at every finite speed) into the index scratch ``work[0]`` from its front and from its back.
    Returns the three numbers, the sum of capped over the second group, of fluid over the third and
    of capped over all points."""
    rest, _sums, field = work
    n, n_lo, n_hi = 0, 0, 0
    below, above, total = 0.0, 0.0, 0.0
    for m in range(order.size):
        x = order[m]
        t, fluid, capped = points[0, x], points[1, x], points[2, x]
        total += capped
        if t <= s_lo:
            below += capped
            rest[n_lo] = x
            n_lo += 1
        elif t > s_hi:
            above += fluid
            n_hi += 1
            rest[rest.size - n_hi] = x
        else:
            field[0, n], field[1, n], field[2, n], order[n] = t, fluid, capped, x
            n += 1
    return (n, n_lo, n_hi), below, above, total


@njit(cache=True, error_model="numpy")
def _next_order(order, counts, rest) -> None:
    """``order`` <- the points capped at every speed, those sorted by t (the first n of ``order``),
    those fluid at every speed, each group in its order: the start of the next contact's sort, with
    its classification in runs (predictable branches)."""
    n, n_lo, n_hi = counts
    for m in range(n - 1, -1, -1):
        order[n_lo + m] = order[m]
    for m in range(n_lo):
        order[m] = rest[m]
    for m in range(n_hi):
        order[n_lo + n + m] = rest[rest.size - 1 - m]


@njit(cache=True, error_model="numpy")
def _sort_field(n: int, order, field, sums) -> None:
    """Sort the first ``n`` points of ``field`` (3, P; row 0 the thresholds t) and ``order`` together
    by t (insertion sort, in place: little to do when the order is nearly right); then ``sums``
    (2, n + 1): the sum of capped over the first k sorted points and of fluid over those from k on."""
    for m in range(1, n):
        t, fluid, capped, x = field[0, m], field[1, m], field[2, m], order[m]
        k = m - 1
        while k >= 0 and field[0, k] > t:
            field[0, k + 1], field[1, k + 1], field[2, k + 1], order[k + 1] = field[0, k], field[1, k], field[2, k], order[k]
            k -= 1
        field[0, k + 1], field[1, k + 1], field[2, k + 1], order[k + 1] = t, fluid, capped, x
    sums[0, 0] = 0.0
    sums[1, n] = 0.0
    for m in range(n):   # two independent running sums: one loop
        sums[0, m + 1] = sums[0, m] + field[2, m]
        sums[1, n - 1 - m] = sums[1, n - m] + field[1, n - 1 - m]


@njit(cache=True, error_model="numpy")
def _capped_count(t_sorted, n: int, s: float, k: int) -> int:
    """Number of the first ``n`` (sorted) thresholds with t <= s (a tie counts as capped), moving
    from ``k``."""
    while k < n and t_sorted[k] <= s:
        k += 1
    while k > 0 and t_sorted[k - 1] > s:
        k -= 1
    return k


@njit(cache=True, error_model="numpy")
def _split_field(points, order, work, s_row, out) -> None:
    """One contact: per s of ``s_row`` the sum of fluid over its points with t > s into ``out[0]``
    and of capped over those with t <= s into ``out[1]`` (ties capped; s inf or NaN: all capped),
    from its ``points`` (3, P: t, fluid, capped), taken in ``order`` (rewritten: a good start for the
    next contact of the column); ``work`` of :func:`_work`. Only the points whose t lies between the
    row's finite s are sorted."""
    rest, sums, field = work
    s_lo, s_hi = _finite_range(s_row)
    counts, below, above, total = _partition(points, order, s_lo, s_hi, work)
    n = counts[0]
    _sort_field(n, order, field, sums)
    _next_order(order, counts, rest)
    k = 0
    for m in range(s_row.size):
        s = s_row[m]
        if math.isnan(s) or s > s_hi:
            out[0, m], out[1, m] = 0.0, total
        else:
            k = _capped_count(field[0], n, s, k)
            out[0, m], out[1, m] = above + sums[1, k], below + sums[0, k]


@njit(cache=True, error_model="numpy")
def _work(points: int, stride: int):
    """Scratch of a split: per column of contacts the points' order (identity to start); an index
    scratch, the sums (2, points + 1) and a field (3, points) (:func:`_partition`, :func:`_sort_field`);
    the points (3, points) of one contact."""
    orders = np.empty((stride, points), dtype=np.intp)
    for c in range(stride):
        for m in range(points):
            orders[c, m] = m
    work = (np.empty(points, dtype=np.intp), np.empty((2, points + 1)), np.empty((3, points)))
    return orders, work, np.empty((3, points))


@njit(cache=True, error_model="numpy")
def split_at_cap(t, fluid, capped, s, stride: int):
    """Per contact (rows of ``t``, ``fluid``, ``capped`` (contacts, points)): the sum of ``fluid``
    over the points with t > s and of ``capped`` over those with t <= s (ties capped), for every s of
    its row of ``s`` (contacts, speeds); returns (fluid_k, capped_k) (contacts, speeds). ``stride``:
    contacts c and c - stride are of one column (the sort of c starts from the order of c - stride)."""
    contacts, n = t.shape
    out = np.empty((2, contacts, s.shape[1]))
    orders, work, points = _work(n, stride)
    for c in range(contacts):
        for m in range(n):
            points[0, m], points[1, m], points[2, m] = t[c, m], fluid[c, m], capped[c, m]
        _split_field(points, orders[c % stride], work, s[c], out[:, c])
    return out[0], out[1]


@njit(cache=True, error_model="numpy")
def drilling_moments(a, b, p_max, s, lubricant, stride: int):
    """EHD drilling moment of Eq. 23 with the shear cap [N m] (contacts, speeds), for the contacts
    ``a``, ``b``, ``p_max`` (flat, [m, m, Pa]) at s = omega_B / h [1/(m s)] (contacts, speeds; inf
    without film), ``lubricant`` = (eta_0, alpha_p, c_L) (:func:`.friction.drilling_ehd_moment`):
    M(s) = 4 a b [sum_{t_j <= s} capped_j + s sum_{t_j > s} fluid_j]; ``stride`` as in
    :func:`split_at_cap`."""
    M = np.empty(s.shape)
    ring, out = np.empty((3, 12)), np.empty((2, s.shape[1]))
    orders, work, points = _work(_POINTS, stride)
    for c in range(s.shape[0]):
        _rings(a[c], b[c], p_max[c], lubricant, ring)
        _drilling_field(ring, lubricant[2], points)
        _split_field(points, orders[c % stride], work, s[c], out)
        for m in range(s.shape[1]):
            ehd = s[c, m] * out[0, m] if out[0, m] > 0 else 0.0   # s = inf only where no point is fluid
            M[c, m] = 4 * a[c] * b[c] * (out[1, m] + ehd)
    return M


# --------------------------------------------------------------------------- Steinert at K speeds
@njit(cache=True, error_model="numpy")
def mixing_factor(film_density: float, film_density_to_C: float, film_factor: float, B: float) -> float:
    """lambda of Eq. 8 from the film density Lambda (Eq. 5) and Lambda^C: 1 in the boundary regime
    (Lambda <= 0), 0 in the hydrodynamic regime (Lambda > Lambda_Factor, Eq. 6, 7), exp(-B Lambda^C)
    between (Eq. 9; Lambda^C is used only there)."""
    if film_density <= 0:
        return 1.0
    if film_density > film_factor:
        return 0.0
    return math.exp(-B * film_density_to_C)


@njit(cache=True, error_model="numpy")
def _contact_powers(c, k):
    """The speed-independent powers of the film and the EHD rolling friction: per contact
    H_1 = 4.3 U_1^0.68 W^-0.073 G^0.49 (1 - exp(-1.28 a/b)) (Eq. 3 at unit speed; a/b the Hertz
    ellipticity where b = 0), (H_1 R_x / R_q)^C (Lambda^C of Eq. 9 at unit speed without Phi_T) and
    8.6 (U_1 G / W)^0.8 / G (Eq. 19 at unit speed, without Phi_T); per ball L_1^0.62 with
    L_1 = eta_0 beta u_1^2 / k (Murch & Wilson, Eq. 4, at unit speed)."""
    n = c.Q.shape[0]
    H1, H1_C, mu1, L1 = np.empty((n, 2)), np.empty((n, 2)), np.empty((n, 2)), np.empty(n)
    for i in range(n):
        L1[i] = (k.eta0 * k.beta_T * c.u1[i] ** 2 / k.oil_conductivity) ** 0.62
        for j in range(2):
            ab = c.a[i, j] / c.b[i, j] if c.b[i, j] > 0 else c.ellipticity[i, j]
            H1[i, j] = 4.3 * c.U1[i, j] ** 0.68 * c.W[i, j] ** -0.073 * k.G ** 0.49 * (1 - math.exp(-1.28 * ab))
            H1_C[i, j] = (H1[i, j] * c.Rx[i, j] / k.rq) ** k.C
            mu1[i, j] = 8.6 * (c.U1[i, j] * k.G / c.W[i, j]) ** 0.8 / k.G
    return (H1, H1_C, L1), mu1


@njit(cache=True, error_model="numpy")
def _steinert_film(c, k, powers, speed_powers, film) -> None:
    """Film thickness h [m] (Eq. 3, 4), film density Lambda (Eq. 5), mixing factor lambda (Eq. 6, 7,
    9) into ``film`` = (h, Lambda, lambda) (n, 2, K) and the thermal reduction Phi_T = 3.94 / (3.94 +
    L^0.62) (Murch & Wilson 1975; Eq. 4, 19) into ``film[3]`` (n, K); U = U_1 |omega|, L = L_1 omega^2;
    ``powers`` of :func:`_contact_powers`, ``speed_powers`` = (|omega|^0.68, omega^1.24,
    |omega|^(0.68 C)) (K,). Lambda^C = Phi_T^C (H_1 R_x / R_q)^C |omega|^(0.68 C), Phi_T^C only where
    a contact of the ball is in the mixed regime."""
    h, density, lam, phi = film
    H1, H1_C, L1 = powers
    w68, w124, w68_C = speed_powers
    K = w68.size
    for i in range(c.Q.shape[0]):
        for m in range(K):   # no branch: vectorised
            phi[i, m] = 3.94 / (3.94 + L1[i] * w124[m])
        for j in range(2):
            for m in range(K):
                h[i, j, m] = phi[i, m] * (H1[i, j] * w68[m]) * c.Rx[i, j]
                density[i, j, m] = h[i, j, m] / k.rq
        for m in range(K):
            phi_C = -1.0   # Phi_T^C, once needed
            for j in range(2):
                density_C = 0.0
                if density[i, j, m] > 0 and density[i, j, m] <= k.film_factor:
                    if phi_C < 0:
                        phi_C = phi[i, m] ** k.C
                    density_C = phi_C * H1_C[i, j] * w68_C[m]
                lam[i, j, m] = mixing_factor(density[i, j, m], density_C, k.film_factor, k.B)


@njit(cache=True, error_model="numpy")
def _spin_over_film(speeds, c, h):
    """s = omega_B / h [1/(m s)] (contacts, speeds), inf where h = 0 (no film: all capped)."""
    n = c.Q.shape[0]
    s = np.empty((2 * n, speeds.size))
    for i in range(n):
        for j in range(2):
            for m in range(speeds.size):
                s[2 * i + j, m] = c.spin[i, j] * speeds[m] / h[i, j, m] if h[i, j, m] > 0 else np.inf
    return s


@njit(cache=True, error_model="numpy")
def _coulomb_terms(c, k, i: int, j: int):
    """Speed-independent moments of one contact: M_A = 3/16 c b Q (Eq. 13-15), the Coulomb rolling
    force |2/3 pi mu b p / a^2 (d^3 - 3 d a^2 + a^3)| (Eq. 16) and the Coulomb drilling moment
    3 pi/16 mu Q a (Eq. 22); the last two 0 for an unloaded contact (Q = 0)."""
    Q, a, b, d = c.Q[i, j], c.a[i, j], c.b[i, j], c.d[i, j]
    M_A = 3 / 16 * k.damping * b * Q
    F_coulomb = 0.0
    if Q > 0:
        F_coulomb = abs(2 / 3 * np.pi * k.mu_slide * b * c.p[i, j] / a ** 2 * (d ** 3 - 3 * d * a ** 2 + a ** 3))
    return M_A, F_coulomb, 3 * np.pi / 16 * k.mu_coulomb * Q * a


@njit(cache=True, error_model="numpy")
def _steinert_parts(c, k, mu1, film, M_ehd, w80, parts) -> None:
    """Sum over the contacts of the spindle torque's parts (rows of :data:`PARTS`) per speed into
    ``parts`` (7, K): rolling F_B = lambda F_coulomb + (1 - lambda) F_ehd (Eq. 8), F_ehd = mu_ehd Q
    (Eq. 18, mu_ehd = Phi_T mu_1 |omega|^0.8, Eq. 19), M_B = F_B D/2 (Eq. 20), drilling
    M_C = lambda M_coulomb + (1 - lambda) M_ehd (Eq. 22-25), each times its transmission ratio."""
    _h, _density, lam, phi = film
    half_D = k.D / 2
    for i in range(c.Q.shape[0]):
        roll = c.roll[i]
        for j in range(2):
            M_A, F_c, M_coul = _coulomb_terms(c, k, i, j)
            spin, loaded = c.spin[i, j], 1.0 if c.Q[i, j] > 0 else 0.0   # no EHD force without load
            for m in range(w80.size):
                l1 = lam[i, j, m]
                F_ehd = phi[i, m] * mu1[i, j] * w80[m] * c.Q[i, j] * loaded
                M_e = M_ehd[2 * i + j, m]
                parts[0, m] += M_A * roll
                parts[1, m] += (l1 * F_c + (1 - l1) * F_ehd) * half_D * roll
                parts[2, m] += (l1 * M_coul + (1 - l1) * M_e) * spin
                parts[3, m] += l1 * F_c * half_D * roll
                parts[4, m] += (1 - l1) * F_ehd * half_D * roll
                parts[5, m] += l1 * M_coul * spin
                parts[6, m] += (1 - l1) * M_e * spin


@njit(cache=True, error_model="numpy")
def steinert_speeds(speeds, c, k):
    """Steinert's friction at the spindle speeds ``speeds`` (K,) [rad/s, >= 0] for the contacts ``c``
    (:data:`SteinertContacts`) with the constants ``k`` (:data:`SteinertConstants`).

    Returns the parts of the spindle torque summed over the contacts [N m] (7, K) (rows
    :data:`PARTS`) and the film: h [m], Lambda, lambda (n, 2, K) and Phi_T (n, K) (speeds last:
    the loops over the speeds are the inner ones, vectorised where they have no branch).
    """
    K, n = speeds.size, c.Q.shape[0]
    powers, mu1 = _contact_powers(c, k)
    w68, w124, w68_C, w80 = np.empty(K), np.empty(K), np.empty(K), np.empty(K)
    for m in range(K):
        w68[m] = speeds[m] ** 0.68
        w124[m] = (speeds[m] * speeds[m]) ** 0.62
        w68_C[m] = w68[m] ** k.C
        w80[m] = speeds[m] ** 0.8
    film = (np.empty((n, 2, K)), np.empty((n, 2, K)), np.empty((n, 2, K)), np.empty((n, K)))
    _steinert_film(c, k, powers, (w68, w124, w68_C), film)
    s = _spin_over_film(speeds, c, film[0])
    M_ehd = drilling_moments(c.a.reshape(-1), c.b.reshape(-1), c.p.reshape(-1), s, (k.eta0, k.alpha_p, k.c_L), 2)
    parts = np.zeros((7, K))
    _steinert_parts(c, k, mu1, film, M_ehd, w80, parts)
    return parts, film
