"""Compiled (numba) evaluation of every ball's contacts (thesis §2.3.1 with the Hertz contact of §2.2.2).

One call of :func:`evaluate_ball_contacts` does per ball what :class:`.balls.BallSet` describes: the
curvature-centre distance in the groove's normal plane, the loaded contact angle, the exact Hertz
geometry of the screw and the nut contact (:mod:`.hertz`: the same formulas, per contact instead of
vectorised), the ring compliance in series, the normal force and its tangent. The equilibrium
evaluates all balls several times per Newton step; the same as numpy expressions over the 168 balls of
the WZL rig took 1.28 ms per evaluation, almost all of it call overhead, compiled 0.25 ms
(benchmarks/README.md, "Mechanical solve at an exchange").

The complete elliptic integrals are scipy's own (``scipy.special.cython_special.ellipk`` /
``ellipe``, the functions behind ``scipy.special.ellipk`` / ``ellipe``), registered with LLVM at
import so that the kernels can be cached (:mod:`ballscrew_rig.compile_cache`). Each contact
iterates to its own convergence (the vectorised functions of :mod:`.hertz` stop when all contacts
have converged): the two agree to about 1e-14 relative (tests/unit/test_ball_kernel.py).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import llvmlite.binding as llvm
import numpy as np
from numba import njit, types
from numba.extending import get_cython_function_address

from . import compile_cache  # noqa: F401 - registers the per-user cache locator before the decorators run


def _scipy_special(name: str):
    """scipy's compiled ``double name(double)`` as a cacheable external function of numba."""
    symbol = f"ballscrew_mechanical_{name}"
    llvm.add_symbol(symbol, get_cython_function_address("scipy.special.cython_special", name))
    return types.ExternalFunction(symbol, types.float64(types.float64, types.intc))


_ellipk = _scipy_special("ellipk")
_ellipe = _scipy_special("ellipe")
"""K(m), E(m) with parameter m (``double f(double m, int skip_dispatch)``)."""



@njit(cache=True, nogil=True)
def complete_elliptic_integrals(m):
    """K(m), E(m) of parameter m [-] (scipy.special.ellipk, ellipe)."""
    return _ellipk(m, 0), _ellipe(m, 0)


FIRST_ORDER_STEP = 1e-7
"""|d ln k| of a Newton step below which the step is the last (:func:`.hertz.ellipticity_exact`)."""
ELLIPTICITY_ITERATIONS = 30
RING_TOLERANCE = 1e-13
RING_ITERATIONS = 60

# groove[...] entries (:func:`groove_constants`)
D, DM, F_SCREW, F_NUT, COS2_HELIX, ETA, A0, CLEARANCE = range(8)


class BallFrame(NamedTuple):
    """Per-ball arrays of :class:`.balls.BallSet` the kernel reads ((n, 3) directions, (n,) factors)."""

    normal0: np.ndarray
    radial_dir: np.ndarray
    axial_dir: np.ndarray
    centre_distance_scale: np.ndarray
    ring_compliance_m_N: np.ndarray


class BallContacts(NamedTuple):
    """What the kernel writes per ball (n = balls): deformation, normal force, loaded contact angle,
    ring give c_r Q_r (n,); direction e (n, 3); tangent d(Qe)/dDelta (n, 3, 3); the Hertz geometry
    (2, 4, n): contact (screw, nut) x (sum_rho [1/m], k [-], K, E) x ball; the start values of k
    (2, n) of the first pass and of the second (ring compliance) pass, read and left there
    (<= 0: none, Hamrock-Brewe): each pass starts from its own k of the last call, the nearest."""

    deformation_m: np.ndarray
    normal_force_N: np.ndarray
    contact_angle_rad: np.ndarray
    ring_deflection_m: np.ndarray
    direction: np.ndarray
    tangent: np.ndarray
    geometry: np.ndarray
    first_pass_k: np.ndarray
    ring_pass_k: np.ndarray

    @classmethod
    def empty(cls, n: int) -> BallContacts:
        return cls(np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty((n, 3)), np.empty((n, 3, 3)),
                   np.empty((2, 4, n)), np.zeros((2, n)), np.zeros((2, n)))


def groove_constants(bs) -> np.ndarray:
    """The scalars of a :class:`.balls.BallSet` as the kernel's ``groove`` vector."""
    g = np.empty(8)
    g[D], g[DM], g[F_SCREW], g[F_NUT] = bs.ball_diameter_m, bs.pitch_diameter_m, bs.conformity_screw, bs.conformity_nut
    g[COS2_HELIX], g[ETA] = math.cos(bs.helix_angle_rad) ** 2, bs.compliance_1_Pa
    g[A0], g[CLEARANCE] = bs.centre_distance0_m, bs.clearance_m
    return g


@njit(cache=True, nogil=True)
def groove_curvature(groove, contact_angle_rad, inner):
    """Curvature sum [1/m] and difference F(rho) [-] of one contact: :func:`.hertz.groove_curvatures`."""
    d = groove[D]
    gamma = d * math.cos(contact_angle_rad) / groove[DM]
    if inner:
        rho_roll = (2.0 / d) * gamma / (1.0 - gamma) * groove[COS2_HELIX]
        rho_trans = -1.0 / (groove[F_SCREW] * d)
    else:
        rho_roll = -(2.0 / d) * gamma / (1.0 + gamma) * groove[COS2_HELIX]
        rho_trans = -1.0 / (groove[F_NUT] * d)
    sum_rho = 2 * (2.0 / d) + rho_roll + rho_trans
    return sum_rho, abs((rho_roll - rho_trans) / sum_rho)


@njit(cache=True, nogil=True)
def ellipticity(curvature_difference, k_start):
    """(k, K, E) of one contact: :func:`.hertz.ellipticity_exact` (Newton in ln k from ``k_start``,
    or from Hamrock-Brewe when ``k_start`` <= 0)."""
    F = curvature_difference
    if F < 1e-9:
        K, E = complete_elliptic_integrals(0.0)
        return 1.0, K, E
    k = k_start
    if k <= 0.0:
        Fc = min(F, 1 - 1e-12)
        k = max(1.0339 * ((1 + Fc) / (1 - Fc)) ** 0.636, 1.0)
    for _ in range(ELLIPTICITY_ITERATIONS):
        m = 1.0 - 1.0 / k ** 2
        K, E = complete_elliptic_integrals(m)
        num, den = (k ** 2 + 1) * E - 2 * K, (k ** 2 - 1) * E
        dE, dK, dm = (E - K) / (2 * m), (E - (1 - m) * K) / (2 * m * (1 - m)), 2.0 / k ** 3
        dnum = 2 * k * E + ((k ** 2 + 1) * dE - 2 * dK) * dm
        dden = 2 * k * E + (k ** 2 - 1) * dE * dm
        dx = min(max((num / den - F) / ((dnum * den - num * dden) / den ** 2 * k), -0.5), 0.5)
        k_new = k * math.exp(-dx)
        if abs(dx) < FIRST_ORDER_STEP:
            return k_new, K + dK * dm * (k_new - k), E + dE * dm * (k_new - k)
        k = k_new
    K, E = complete_elliptic_integrals(1.0 - 1.0 / k ** 2)
    return k, K, E


@njit(cache=True, nogil=True)
def approach_per_force_2_3(groove, sum_rho, k, K, E):
    """delta / Q^(2/3) [m/N^(2/3)] of one contact: :func:`.hertz.approach_per_force_2_3` (its
    Hertz constant K_c = this^-1.5, :attr:`.hertz.ContactGeometry.stiffness_N_m1_5`)."""
    delta_star = (2 * K / np.pi) * (np.pi / (2 * k ** 2 * E)) ** (1 / 3)
    return delta_star * (1.5 * groove[ETA] / sum_rho) ** (2 / 3) * sum_rho / 2


@njit(cache=True, nogil=True)
def _contact_pair(groove, alpha, i, k_start, geometry):
    """Hertz geometry of ball ``i``'s screw and nut contacts at angle ``alpha`` into ``geometry``,
    started from ``k_start[:, i]`` (<= 0: none) and left there, and their series constant
    (:func:`.hertz.combined_stiffness`)."""
    total = 0.0
    for c in range(2):
        sum_rho, F = groove_curvature(groove, alpha, c == 0)
        k, K, E = ellipticity(F, k_start[c, i])
        geometry[c, 0, i], geometry[c, 1, i], geometry[c, 2, i], geometry[c, 3, i] = sum_rho, k, K, E
        k_start[c, i] = k
        total += approach_per_force_2_3(groove, sum_rho, k, K, E)    # K_c^(-2/3) of the contact
    return total ** -1.5


@njit(cache=True, nogil=True)
def _ring_g(A, e_r, c, Kc, s, x):
    """g(x) = Q(A(x)) (A(x).e_r)/|A(x)| - x and dg/dx (:func:`ring_radial_force`)."""
    a0, a1, a2 = A[0] - c * x * e_r[0], A[1] - c * x * e_r[1], A[2] - c * x * e_r[2]
    L = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    cr = (a0 * e_r[0] + a1 * e_r[1] + a2 * e_r[2]) / L
    d = max(L - s, 0.0)
    Q = Kc * d * math.sqrt(d)
    dQ = -1.5 * Kc * math.sqrt(d) * c * cr
    return Q * cr - x, dQ * cr + Q * (-c * (1 - cr ** 2) / L) - 1.0


@njit(cache=True, nogil=True)
def ring_radial_force(A, e_r, c, Kc, s, x0):
    """Radial force x = Q_r of one ball with the ring spring c in series [N] (:class:`.balls.BallSet`).

    Solves g(x) = Q(A(x)) (A(x).e_r)/|A(x)| - x = 0, A(x) = A - c x e_r, Q = K_c (|A| - s)^1.5, by
    Newton safeguarded with bisection in [0, g(0)] (g decreases monotonically), from ``x0`` (< 0:
    from g(0))."""
    lo = 0.0
    hi = max(_ring_g(A, e_r, c, Kc, s, 0.0)[0], 0.0)
    x = min(max(hi if x0 < 0 else x0, lo), hi)
    for _ in range(RING_ITERATIONS):
        g, dg = _ring_g(A, e_r, c, Kc, s, x)
        if g > 0:
            lo = x
        else:
            hi = x
        x_new = x - g / dg
        if not (lo <= x_new <= hi):
            x_new = 0.5 * (lo + hi)
        done = abs(x_new - x) <= RING_TOLERANCE * max(abs(x), 1e-6)
        x = x_new
        if done:
            break
    return x


@njit(cache=True, nogil=True)
def _contact_angle(A, e_a, e_r):
    """Loaded contact angle: the direction of A in the groove's normal plane [rad]."""
    return math.atan2(abs(A[0] * e_a[0] + A[1] * e_a[1] + A[2] * e_a[2]), A[0] * e_r[0] + A[1] * e_r[1] + A[2] * e_r[2])


@njit(cache=True, nogil=True)
def _tangent(A, force, t, e_r, c, T):
    """d(Qe)/dDelta of one ball into T (3, 3) (:func:`.balls.evaluate_balls`); ``force`` = (Q, dQ/ddelta)."""
    Q, dQ = force
    L = math.sqrt(A[0] ** 2 + A[1] ** 2 + A[2] ** 2)
    q = Q / L
    for a in range(3):
        for b in range(3):
            eab = A[a] / L * (A[b] / L)
            T[a, b] = dQ * eab + q * ((1.0 if a == b else 0.0) - eab) - q * t[a] * t[b]
    if c > 0:
        # ring spring in series, Sherman-Morrison: T - c (T e_r)(T e_r)^T / (1 + c e_r.T e_r)
        Te = np.zeros(3)
        for a in range(3):
            Te[a] = T[a, 0] * e_r[0] + T[a, 1] * e_r[1] + T[a, 2] * e_r[2]
        f = c / (1.0 + c * (e_r[0] * Te[0] + e_r[1] * Te[1] + e_r[2] * Te[2]))
        for a in range(3):
            for b in range(3):
                T[a, b] -= f * Te[a] * Te[b]


def evaluate_ball_contacts(frame: BallFrame, groove: np.ndarray, relative_displacement: np.ndarray,
                           out: BallContacts) -> None:
    """Every ball's contacts for the relative displacements (n, 3) [m] into ``out``
    (:class:`BallContacts`, with the start values of k in ``first_pass_k`` and ``ring_pass_k``).

    The compiled loop gets the two named tuples as plain tuples. numba's dispatcher recognises a
    named tuple by its class name and field names only (numba ``_typeof.cpp``, ``compute_fingerprint``):
    the vendored copy of this module inside an FMU defines classes of the same names, and whichever
    copy was called first in a process sent every call of the other down numba's pure-Python typing
    path (the in-process mechanics 40 % slower after an FMU run in the same process)."""
    _evaluate_ball_contacts(tuple(frame), groove, relative_displacement, tuple(out))


# numba kernel: one loop over the balls, each step the short per-ball sequence of BallSet's docstring
@njit(cache=True, nogil=True)
def _evaluate_ball_contacts(frame, groove, relative_displacement, out):
    """:func:`evaluate_ball_contacts` on the fields of a :class:`BallFrame` and a :class:`BallContacts`, in order."""
    normal0, radial_dir, axial_dir, centre_distance_scale, ring_compliance_m_N = frame
    (deformation_m, normal_force_N, contact_angle_rad, ring_deflection_m, direction, tangent, geometry,
     first_pass_k, ring_pass_k) = out
    A, A_lin, t = np.empty(3), np.empty(3), np.empty(3)
    for i in range(relative_displacement.shape[0]):
        e_r, e_a, n0, u = radial_dir[i], axial_dir[i], normal0[i], relative_displacement[i]
        # t = e_a x e_r: a displacement along the groove leaves the contact unchanged
        t[0], t[1], t[2] = e_a[1] * e_r[2] - e_a[2] * e_r[1], e_a[2] * e_r[0] - e_a[0] * e_r[2], e_a[0] * e_r[1] - e_a[1] * e_r[0]
        ut = u[0] * t[0] + u[1] * t[1] + u[2] * t[2]
        for a in range(3):
            A[a] = (groove[A0] - 0.5 * groove[CLEARANCE]) * n0[a] + (u[a] - ut * t[a])
        s = groove[A0] * centre_distance_scale[i]
        c = ring_compliance_m_N[i]
        alpha = _contact_angle(A, e_a, e_r)
        Kc = _contact_pair(groove, alpha, i, first_pass_k, geometry)
        x = 0.0
        if c > 0:
            # two passes: K at the angle of the rigid-ring geometry, then at the angle with the ring give
            A_lin[:] = A
            x = ring_radial_force(A_lin, e_r, c, Kc, s, -1.0)
            for a in range(3):
                A[a] = A_lin[a] - c * x * e_r[a]
            alpha = _contact_angle(A, e_a, e_r)
            Kc = _contact_pair(groove, alpha, i, ring_pass_k, geometry)
            x = ring_radial_force(A_lin, e_r, c, Kc, s, x)
            for a in range(3):
                A[a] = A_lin[a] - c * x * e_r[a]
        L = math.sqrt(A[0] ** 2 + A[1] ** 2 + A[2] ** 2)
        dpos = max(L - s, 0.0)
        Q = Kc * dpos * math.sqrt(dpos)
        deformation_m[i], normal_force_N[i], ring_deflection_m[i] = L - s, Q, c * x
        contact_angle_rad[i] = alpha
        for a in range(3):
            direction[i, a] = A[a] / L
        _tangent(A, (Q, 1.5 * Kc * math.sqrt(dpos)), t, e_r, c, tangent[i])


@njit(cache=True, nogil=True)
def relative_displacements(coef, idx, u, out):
    """Delta of every ball from the retained displacements: out[b] = coef[b] @ u[idx[b]] [m]
    (``coef`` (n, 3, m) the ball operator, ``idx`` (n, m) its retained DOFs; :mod:`.configuration`)."""
    for b in range(coef.shape[0]):
        for i in range(3):
            total = 0.0
            for q in range(coef.shape[2]):
                total += coef[b, i, q] * u[idx[b, q]]
            out[b, i] = total


@njit(cache=True, nogil=True)
def scatter_ball_forces(coef, idx, force_on_ball_pair, out):
    """The balls' forces on the retained DOFs: out = sum over balls of coef[b]^T (Q e)[b] at idx[b] [N]."""
    out[:] = 0.0
    for b in range(coef.shape[0]):
        f0, f1, f2 = force_on_ball_pair[b, 0], force_on_ball_pair[b, 1], force_on_ball_pair[b, 2]
        for q in range(coef.shape[2]):
            out[idx[b, q]] += coef[b, 0, q] * f0 + coef[b, 1, q] * f1 + coef[b, 2, q] * f2


@njit(cache=True, nogil=True)
def _tangent_times_coef(tangent, coef, b, CT):
    """CT = tangent[b] coef[b] (3, m): ball b's tangent applied to its DOF operator."""
    for i in range(3):
        for q in range(coef.shape[2]):
            CT[i, q] = tangent[b, i, 0] * coef[b, 0, q] + tangent[b, i, 1] * coef[b, 1, q] \
                + tangent[b, i, 2] * coef[b, 2, q]


@njit(cache=True, nogil=True)
def add_ball_tangent(J, coef, idx, tangent):
    """J[idx[b], idx[b]] += coef[b]^T tangent[b] coef[b] for every ball, in place: the balls' part of
    the condensed tangent (R x R) [N/m]."""
    m = coef.shape[2]
    CT = np.empty((3, m))
    for b in range(coef.shape[0]):
        _tangent_times_coef(tangent, coef, b, CT)
        for p in range(m):
            row, c0, c1, c2 = idx[b, p], coef[b, 0, p], coef[b, 1, p], coef[b, 2, p]
            for q in range(m):
                J[row, idx[b, q]] += c0 * CT[0, q] + c1 * CT[1, q] + c2 * CT[2, q]



@njit(cache=True, nogil=True)
def add_ball_tangent_band(band, border, layout, coef, positions, tangent):
    """:func:`add_ball_tangent` into a bordered band matrix (:class:`.banded_tangent.BandLayout`,
    ``layout`` = (half-bandwidth kd, interior n_a)), in place: the entry (i, j) of ball b's
    coef[b]^T tangent[b] coef[b] at positions i = positions[b, p], j = positions[b, q] goes to
    band[kd + i - j, j] for i <= j < n_a (the interior's upper band) and to border[i, j - n_a]
    for j >= n_a (the border's columns); the interior's lower triangle and the border's rows are
    the same by symmetry and not stored."""
    kd, na = layout
    m = coef.shape[2]
    CT = np.empty((3, m))
    for b in range(coef.shape[0]):
        _tangent_times_coef(tangent, coef, b, CT)
        for p in range(m):
            row, c0, c1, c2 = positions[b, p], coef[b, 0, p], coef[b, 1, p], coef[b, 2, p]
            for q in range(m):
                col = positions[b, q]
                if col >= na:
                    border[row, col - na] += c0 * CT[0, q] + c1 * CT[1, q] + c2 * CT[2, q]
                elif row <= col:
                    band[kd + row - col, col] += c0 * CT[0, q] + c1 * CT[1, q] + c2 * CT[2, q]
