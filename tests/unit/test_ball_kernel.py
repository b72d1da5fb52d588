"""The compiled ball contacts (ballscrew_mechanical.ball_kernel) against the vectorised definitions of
ballscrew_mechanical.hertz and against SciPy.

The kernel repeats hertz.py's formulas per contact (one definition each there; this test ties the
compiled copy to it). References and tolerances: scipy.special.ellipk / ellipe are the functions the
kernel calls (bit for bit); the curvatures and the Hertz constant are the same arithmetic in another
order (1e-14 relative); the ellipticity is the same Newton iteration stopped per contact instead of
for all contacts together (both within ~1e-14 of the root: 1e-12 relative asked); the ring force is
checked as the root of its own equation g(x) = 0 written out here, found by scipy.optimize.brentq
(1e-9 relative: brentq's xtol); the whole evaluation against the model's own numpy route of
BallSet.contact_constants on the kernel's angles (1e-12).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.optimize
import scipy.special
from ballscrew_mechanical import ball_kernel, hertz
from ballscrew_mechanical.balls import evaluate_balls, helical_ball_set
from hypothesis import given, settings
from hypothesis import strategies as st

D, DM, F_S, F_N, HELIX, ETA = 0.01, 0.063, 0.53, 0.54, 0.05, 2 * (1 - 0.3 ** 2) / 2.08e11


def _balls(ring_m_N: float = 0.0, n: int = 24):
    z = (np.arange(n) + 0.5) * 0.01 / 8
    bs = helical_ball_set(z, 2 * np.pi * z / 0.01, np.where(np.arange(n) < n // 2, 1.0, -1.0), ball_diameter_m=D,
                          pitch_diameter_m=DM, conformity_screw=F_S, conformity_nut=F_N, contact_angle_deg=45.0,
                          helix_angle_rad=HELIX, compliance_1_Pa=ETA)
    bs.ring_compliance_m_N = ring_m_N
    return bs


def test_the_elliptic_integrals_are_scipys():
    for m in np.concatenate([np.linspace(0.0, 0.999, 400), 1 - np.logspace(-3, -12, 30)]):
        assert ball_kernel.complete_elliptic_integrals(m) == (scipy.special.ellipk(m), scipy.special.ellipe(m))


@settings(max_examples=200, deadline=None)
@given(st.floats(0.2, 1.3), st.booleans())
def test_groove_curvature_is_hertz_groove_curvatures(alpha, inner):
    groove = ball_kernel.groove_constants(_balls())
    got = ball_kernel.groove_curvature(groove, alpha, inner)
    want = hertz.groove_curvatures(D, DM, F_S if inner else F_N, np.array([alpha]), inner, HELIX)
    np.testing.assert_allclose(got, [want[0][0], want[1][0]], rtol=1e-14)


@settings(max_examples=200, deadline=None)
@given(st.floats(0.2, 1.3), st.booleans(), st.floats(0.98, 1.02))
def test_ellipticity_is_hertz_ellipticity_exact(alpha, inner, start_factor):
    """From Hamrock-Brewe (start <= 0) and from a start near the root (a warm start)."""
    _, F = hertz.groove_curvatures(D, DM, F_S if inner else F_N, np.array([alpha]), inner, HELIX)
    k, K, E = hertz.ellipticity_exact(F)
    for start in (0.0, float(k[0]) * start_factor):
        np.testing.assert_allclose(ball_kernel.ellipticity(float(F[0]), start), [k[0], K[0], E[0]], rtol=1e-12)


def test_hertz_approach_is_contact_geometry_stiffness():
    """The kernel's delta / Q^(2/3) is hertz.approach_per_force_2_3 and its ^-1.5 the geometry's
    Hertz constant K_c (1e-14 relative: the same formulas per contact)."""
    groove = ball_kernel.groove_constants(_balls())
    for alpha in (0.6, 0.785, 1.0):
        for inner, f in ((True, F_S), (False, F_N)):
            sum_rho, F = hertz.groove_curvatures(D, DM, f, np.array([alpha]), inner, HELIX)
            g = hertz.contact_geometry(sum_rho, F, ETA)
            got = ball_kernel.approach_per_force_2_3(groove, sum_rho[0], g.ellipticity[0], g.K[0], g.E[0])
            assert got == pytest.approx(hertz.approach_per_force_2_3(g)[0], rel=1e-14)
            assert got ** -1.5 == pytest.approx(g.stiffness_N_m1_5[0], rel=1e-14)


@pytest.mark.parametrize("x0", [-1.0, 50.0])
def test_ring_force_is_the_root_of_the_series_spring(x0):
    """x = Q(|A - c x e_r|) (A - c x e_r).e_r / |A - c x e_r|, Q = K (|.| - s)^1.5, by brentq."""
    A, e_r = np.array([2.2e-4, 0.0, 2.2e-4]), np.array([1.0, 0.0, 0.0])
    c, Kc, s = 2e-10, 8e9, math.hypot(2.2e-4, 2.2e-4) - 3e-6

    def g(x):
        a = A - c * x * e_r
        L = np.linalg.norm(a)
        return Kc * max(L - s, 0.0) ** 1.5 * a @ e_r / L - x

    want = scipy.optimize.brentq(g, 0.0, g(0.0), xtol=1e-12, rtol=1e-14)
    assert ball_kernel.ring_radial_force(A, e_r, c, Kc, s, x0) == pytest.approx(want, rel=1e-9)


@pytest.mark.parametrize("ring_m_N", [0.0, 3e-10])
def test_evaluate_balls_matches_contact_constants_and_its_own_force_law(ring_m_N):
    """Per ball: the Hertz geometry is BallSet.contact_constants' (numpy, hertz.py) at the kernel's
    contact angle (1e-12), Q = K delta^1.5 with the series constant there (1e-12), e is a unit vector
    and the force pair is Q e."""
    bs = _balls(ring_m_N)
    rng = np.random.default_rng(5)
    delta = np.tile([0.0, 0.0, 4e-6], (bs.n, 1)) + rng.normal(0.0, 5e-7, (bs.n, 3))
    stt = evaluate_balls(bs, delta)
    g_s, g_n, K = bs.contact_constants(stt.contact_angle_rad)
    for got, want in ((stt.geometry_screw, g_s), (stt.geometry_nut, g_n)):
        np.testing.assert_allclose(got.ellipticity, want.ellipticity, rtol=1e-12)
        np.testing.assert_allclose(got.K, want.K, rtol=1e-12)
        np.testing.assert_allclose(got.E, want.E, rtol=1e-12)
    if ring_m_N == 0.0:
        loaded = stt.deformation_m > 0
        assert loaded.sum() >= bs.n // 2
        np.testing.assert_allclose(stt.normal_force_N[loaded], K[loaded] * stt.deformation_m[loaded] ** 1.5, rtol=1e-12)
        assert np.all(stt.normal_force_N[~loaded] == 0.0)
    np.testing.assert_allclose(np.linalg.norm(stt.direction, axis=1), 1.0, rtol=1e-15)
    np.testing.assert_allclose(stt.force_on_ball_pair, stt.normal_force_N[:, None] * stt.direction, rtol=1e-15)


def test_every_compiled_source_of_the_package_is_in_the_cache_key():
    """The numba cache is keyed by the content of COMPILED_SOURCES together (ballscrew_rig.compile_cache):
    every file of the package with numba code is listed."""
    from pathlib import Path

    from ballscrew_mechanical import compile_cache

    package = Path(compile_cache.__file__).parent
    compiled = {f.name for f in package.glob("*.py") if "@njit" in f.read_text()}
    assert compiled == set(compile_cache.COMPILED_SOURCES)


COLLIDING_COPY = '''
import sys
from typing import NamedTuple

import numba
import numpy as np
from numba.core.dispatcher import Dispatcher


class BallFrame(NamedTuple):        # the same class name and fields as ball_kernel.BallFrame (an FMU's copy)
    normal0: np.ndarray
    radial_dir: np.ndarray
    axial_dir: np.ndarray
    centre_distance_scale: np.ndarray
    ring_compliance_m_N: np.ndarray


a = np.zeros((2, 3))
numba.njit(lambda f: f.normal0.shape[0])(BallFrame(a, a, a, np.zeros(2), np.zeros(2)))  # called first

sys.path[:0] = [{tests!r}]
from unit.test_ball_kernel import _balls
from ballscrew_mechanical.balls import evaluate_balls

bs = _balls(ring_m_N=1e-9)
u = np.zeros((bs.n, 3))
u[:, 2] = 2e-6
evaluate_balls(bs, u)                # compiles or loads the kernel
typed_in_python = []
original = Dispatcher.typeof_pyval
Dispatcher.typeof_pyval = lambda self, val: typed_in_python.append(type(val).__name__) or original(self, val)
for _ in range(5):
    evaluate_balls(bs, u)
print(len(typed_in_python), sorted(set(typed_in_python)))
'''


@pytest.mark.subprocess
def test_a_named_tuple_copy_called_first_leaves_the_kernel_on_the_fast_dispatch(tmp_path):
    """numba's dispatcher knows a named tuple by its class name and field names only (_typeof.cpp,
    compute_fingerprint). In a process where a copy of the classes was called first (the vendored
    modules of an FMU run), an argument of the package's own class got the copy's typecode and every
    call went through numba's Python-level typing. Oracle: no argument of the ball evaluation is
    typed in Python once the kernel is loaded (0 calls of Dispatcher.typeof_pyval)."""
    import subprocess
    import sys
    from pathlib import Path

    script = tmp_path / "copy_first.py"
    script.write_text(COLLIDING_COPY.replace("{tests!r}", repr(str(Path(__file__).resolve().parents[1]))))
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split()[0] == "0", proc.stdout
