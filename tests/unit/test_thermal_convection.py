"""The compiled convection correlations (ballscrew_thermal.convection, their one implementation) against
independent oracles, for every case the rig file's ``convection`` section can select
(``ballscrew_rig.rig.ConvectionCase``).

Oracles: ``ht`` 1.2 (Caleb Bell) where it has the correlation (Churchill-Chu horizontal cylinder,
Churchill vertical plate, VDI horizontal plate both buoyancy branches, Baehr laminar flat plate,
Hollands horizontal layer); the published formula written here where ``ht`` has none (Becker 1963
rotating cylinder; Incropera Eq. 7.38 mixed turbulent plate). Air properties for the oracles by
``numpy.interp`` in the CoolProp table (an independent interpolation of the same data), Gr with
beta = 1 / T_film (thesis Eq. 41). Unless stated otherwise the tolerance is 1e-12 relative: the
formulas are the same, only the rounding of the interpolation and of pow differs (measured:
<= 4.5e-16).
"""
from __future__ import annotations

import math
import typing

import numpy as np
import pytest
from ht.conv_external import Nu_horizontal_plate_laminar_Baehr
from ht.conv_free_enclosed import Nu_Nusselt_Rayleigh_Hollands
from ht.conv_free_immersed import (Nu_free_horizontal_plate, Nu_horizontal_cylinder_Churchill_Chu,
                                   Nu_vertical_plate_Churchill)

from ballscrew_rig import default_rig_path, load_rig
from ballscrew_rig.rig import ConvectionCase
from ballscrew_thermal import convection as cv
from ballscrew_thermal.air import air_property_rows, air_table

ROUND_OFF = 1e-12
SURFACE_K = np.linspace(250.0, 400.0, 16)          # cold and hot surfaces: both buoyancy branches
AMBIENT_K = (280.0, 293.15, 310.0)
LENGTHS_M = (0.005, 0.04, 0.15, 0.6)               # nut faces .. tables (rig: 0.01 .. 0.5 m)
FREE_ORACLES = {
    "horizontal_cylinder": lambda pr, gr, hot: Nu_horizontal_cylinder_Churchill_Chu(pr, gr),
    "horizontal_cylinder_inside": lambda pr, gr, hot: Nu_horizontal_cylinder_Churchill_Chu(pr, gr),
    "vertical_plane": lambda pr, gr, hot: Nu_vertical_plate_Churchill(pr, gr),
    "inclined_plane": lambda pr, gr, hot: Nu_vertical_plate_Churchill(pr, gr),
    "horizontal_plane_up": lambda pr, gr, hot: Nu_free_horizontal_plate(pr, gr, buoyancy=hot),
    "horizontal_plane_down": lambda pr, gr, hot: Nu_free_horizontal_plate(pr, gr, buoyancy=not hot),
}
FORCED_CASES = ("rotating_cylinder", "moving_cylinder", "moving_plane_lengthwise")


def _air(film_K: float) -> tuple[float, float, float, float]:
    """k, nu, Pr, a at the film temperature by numpy.interp in the CoolProp table."""
    tab = air_table()
    return tuple(float(np.interp(film_K, tab.temperature_K, getattr(tab, name))) for name in
                 ("conductivity_W_mK", "kinematic_viscosity_m2_s", "prandtl", "diffusivity_m2_s"))


def _grashof(length_m: float, ts: float, amb: float) -> tuple[float, float, float]:
    """(Gr, Pr, k) of free convection, thesis Eq. 41: Gr = g beta |dT| L^3 / nu^2, beta = 1 / T_film."""
    film = 0.5 * (ts + amb)
    k, nu, pr, _ = _air(film)
    dt = max(abs(ts - amb), cv.MIN_TEMPERATURE_DIFFERENCE_K)
    return 9.80665 / film * dt * length_m ** 3 / nu ** 2, pr, k


def test_every_selectable_case_has_a_correlation_and_an_oracle():
    cases = set(typing.get_args(ConvectionCase))
    assert cases == set(cv.CASE_CODES) | {"horizontal_gap"}
    assert set(cv.CASE_CODES) == set(FREE_ORACLES) | set(FORCED_CASES)
    assert {c for c, code in cv.CASE_CODES.items() if code >= cv.FIRST_FORCED_CODE} == set(FORCED_CASES)


@pytest.mark.parametrize("case", sorted(FREE_ORACLES))
def test_free_convection_matches_ht(case):
    worst = 0.0
    for length in LENGTHS_M:
        for amb in AMBIENT_K:
            for ts in SURFACE_K:
                gr, pr, k = _grashof(length, ts, amb)
                expected = FREE_ORACLES[case](pr, gr, ts >= amb) * k / length
                got = cv.heat_transfer_coefficient(case, length, 0.0, ts, amb)
                worst = max(worst, abs(got / expected - 1.0))
    assert worst <= ROUND_OFF, (case, worst)


def test_becker_rotating_cylinder_matches_the_published_formula():
    # ht has no rotating cylinder; Becker (1963), test_rig.md oracle: Nu_D = 0.133 Re^(2/3) Pr^(1/3),
    # Re = omega D^2 / nu; omega 0.1 .. 700 rad/s (6700 rpm), D 20 .. 80 mm
    worst = 0.0
    for d in (0.02, 0.04, 0.08):
        for omega in np.geomspace(0.1, 700.0, 12):
            for ts in SURFACE_K[::3]:
                k, nu, pr, _ = _air(0.5 * (ts + 293.15))
                expected = 0.133 * (omega * d ** 2 / nu) ** (2 / 3) * pr ** (1 / 3) * k / d
                got = cv.heat_transfer_coefficient("rotating_cylinder", d, -omega, ts, 293.15)
                worst = max(worst, abs(got / expected - 1.0))
    assert worst <= ROUND_OFF, worst
    # magnitude at 500 rpm, 40 mm: 15 .. 40 W/m^2K (test_rig.md)
    assert 15.0 < cv.heat_transfer_coefficient("rotating_cylinder", 0.04, 52.36, 300.0, 293.15) < 40.0


@pytest.mark.parametrize("case", ["moving_cylinder", "moving_plane_lengthwise"])
def test_moving_plane_matches_ht_laminar_and_incropera_turbulent(case):
    laminar = turbulent = 0.0
    for length in LENGTHS_M:
        for v in np.geomspace(1e-3, 40.0, 25):
            for ts in SURFACE_K[::3]:
                k, nu, pr, _ = _air(0.5 * (ts + 293.15))
                re = v * length / nu
                got = cv.heat_transfer_coefficient(case, length, v, ts, 293.15)
                if re < cv.LAMINAR_REYNOLDS_LIMIT:
                    # ht: Baehr, 0.664 Re^(1/2) Pr^(1/3) for 0.05 < Pr < 10
                    laminar = max(laminar, abs(got / (Nu_horizontal_plate_laminar_Baehr(re, pr) * k / length) - 1))
                else:
                    # ht's turbulent plates are fully turbulent (Schlichting, Kreith; 61 % above the mixed
                    # form measured here): Incropera Eq. 7.38, (0.037 Re^0.8 - 871) Pr^(1/3)
                    expected = (0.037 * re ** 0.8 - 871.0) * pr ** (1 / 3) * k / length
                    turbulent = max(turbulent, abs(got / expected - 1))
    assert laminar <= ROUND_OFF and turbulent <= ROUND_OFF, (laminar, turbulent)


def test_the_default_rig_never_reaches_the_turbulent_plate():
    # the surface speed of nuts, sockets and tables is omega lead / 2 pi; at 6000 rpm and the longest
    # moving length of the rig Re_L stays far below 5e5 (so only the ht-tied laminar branch acts)
    rig = load_rig(default_rig_path())
    from ballscrew_thermal.network import build_network
    net = build_network(rig)
    longest = max(s.moving_length_m for s in net.convection if s.moving_case != "rotating_cylinder")
    v = 6000.0 * 2 * math.pi / 60 * rig.spindle.thread.lead_m / (2 * math.pi)
    assert v * longest / _air(293.15)[1] < 0.1 * cv.LAMINAR_REYNOLDS_LIMIT


@pytest.mark.parametrize("case", FORCED_CASES)
def test_forced_exponent_is_the_speed_law_of_the_correlation(case):
    # the time loop scales h at unit speed by speed^FORCED_EXPONENT (laminar branch): tied here
    for v in (0.01, 0.3, 5.0):
        ratio = cv.heat_transfer_coefficient(case, 0.04, 3.0 * v, 300.0, 293.15) / \
            cv.heat_transfer_coefficient(case, 0.04, v, 300.0, 293.15)
        assert ratio == pytest.approx(3.0 ** cv.FORCED_EXPONENT[case], rel=ROUND_OFF)


def _gap_oracle(gap_m: float, hot: float, cold: float) -> tuple[float, float]:
    """(h from ht's Hollands correlation, Ra_delta) of a horizontal gap; Gr Pr = g beta dT d^3 / (nu a)."""
    film = 0.5 * (hot + cold)
    k, nu, pr, _ = _air(film)
    dt = max(abs(hot - cold), cv.MIN_TEMPERATURE_DIFFERENCE_K)
    gr = 9.80665 / film * dt * gap_m ** 3 / nu ** 2
    return Nu_Nusselt_Rayleigh_Hollands(pr, gr) * k / gap_m, gr * pr


def test_horizontal_gap_matches_ht_in_the_conduction_branch():
    # Gobin and Perot / Hollands: Nu = 1 below Ra_c = 1708; the rig's 1 mm gaps stay there up to
    # 110 K across (Ra <= 6)
    worst, ra_max = 0.0, 0.0
    for gap in (0.001, 0.003):
        for hot in np.linspace(290.0, 400.0, 23):
            expected, ra = _gap_oracle(gap, hot, 290.0)
            worst = max(worst, abs(cv.h_horizontal_gap(gap, hot, 290.0) / expected - 1.0))
            ra_max = max(ra_max, ra)
    assert worst <= ROUND_OFF and ra_max < cv.CRITICAL_RAYLEIGH_HORIZONTAL_LAYER, (worst, ra_max)


def test_horizontal_gap_above_the_critical_rayleigh_number_is_within_1p5_percent_of_ht():
    # Above Ra_c the model keeps Hollands et al. (1975), Nu = 1 + 1.44 [1 - 1708/Ra]^+ +
    # [(Ra/5830)^(1/3) - 1]^+; ht implements Hollands' later Pr-dependent form (k1 = 1.44 / (1 +
    # 0.018/Pr + 0.00136/Pr^2), an extra Ra^(1/3) term, 5803). For air they differ by up to 1.39 %
    # (measured, gaps 10 .. 50 mm, 0 .. 110 K): a known difference of the two published forms, not
    # round-off. Reached only by a rig with gaps of several mm.
    worst = 0.0
    for gap in (0.01, 0.02, 0.05):
        for hot in np.linspace(300.0, 400.0, 21):
            expected, ra = _gap_oracle(gap, hot, 290.0)
            if ra > cv.CRITICAL_RAYLEIGH_HORIZONTAL_LAYER:
                worst = max(worst, abs(cv.h_horizontal_gap(gap, hot, 290.0) / expected - 1.0))
    assert 0.0 < worst < 0.015, worst


def test_film_air_interpolates_the_coolprop_table():
    out = np.empty(4)
    for film in np.linspace(230.0, 450.0, 97):
        cv.film_air(film, air_property_rows(), out)
        np.testing.assert_allclose(out, _air(film), rtol=ROUND_OFF, atol=0.0)
    cv.film_air(300.0, air_property_rows(), out)
    # CoolProp air at 300 K, 1 atm (Incropera Table A.4: 0.0263 W/mK, 15.89e-6 m^2/s, Pr 0.707)
    assert out[0] == pytest.approx(0.0263, rel=0.02) and out[1] == pytest.approx(1.57e-5, rel=0.02)
    assert out[2] == pytest.approx(0.707, rel=0.02)
    with pytest.raises(ValueError):
        cv.film_air(1000.0, air_property_rows(), out)
