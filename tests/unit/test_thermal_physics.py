"""Heat sources against their formulas and convection magnitudes (thesis §2.4, §4.1, §4.2; the
Palmgren d_M^3 of the bearing catalogue); the correlations against ht: test_thermal_convection.py."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ballscrew_rig import UserInputError, default_rig_path, load_rig
from ballscrew_thermal import convection as cv
from ballscrew_thermal.air import air_property_rows
from ballscrew_thermal.heat_sources import (fixed_bearing_heat_W, loose_bearing_heat_W, nut_screw_heat_W,
                                            palmgren_speed_torque_Nm)


def test_palmgren_uses_dm_cubed_and_branches_meet_at_2000():
    # test_rig.md errata: M0 = 1e-7 f0 (nu n)^(2/3) d_M^3 N mm; 6206: d_M = 46 mm
    m_high = palmgren_speed_torque_Nm(2.0, 70.0, 1000.0, 46.0)
    assert m_high == pytest.approx(1e-7 * 2.0 * (70.0 * 1000.0) ** (2 / 3) * 46.0 ** 3 * 1e-3, rel=1e-12)
    below = palmgren_speed_torque_Nm(2.0, 1.0, 1999.999, 46.0)
    above = palmgren_speed_torque_Nm(2.0, 1.0, 2000.0, 46.0)
    assert below == pytest.approx(above, rel=1e-2)        # 2000^(2/3) = 158.7 vs 160: 0.8 % step
    assert m_high > 0.02                                    # with d_M^2 it would be ~50 x smaller


def test_bearing_and_nut_heat(rig=None):
    rig = load_rig(default_rig_path())
    p = rig.thermal_parameters.calibrated
    w = 500 * 2 * math.pi / 60
    # thesis §4.2.1: fixed = reference torque x factor x omega, all into the dummy (no halving)
    assert fixed_bearing_heat_W(rig, p, w) == pytest.approx(0.5 * 1.514 * w)
    lb = rig.bearings.loose
    m0 = palmgren_speed_torque_Nm(lb.f0, lb.grease_base_oil_viscosity_mm2_s, 500.0, lb.mean_diameter_mm)
    assert loose_bearing_heat_W(rig, p, -w) == pytest.approx(m0 * 2 * w * 0.94)
    assert loose_bearing_heat_W(rig, p, 0.0) == 0.0
    # Eq. 33: Q_ns = M_rn |omega| x nutScrewFactor
    assert nut_screw_heat_W(0.45, -w, 1.2298) == pytest.approx(0.45 * w * 1.2298)
    with pytest.raises(UserInputError, match="nut_friction_torque_Nm"):
        nut_screw_heat_W(-1.0, w, 1.0)


def test_free_convection_magnitudes_and_gap_conduction_branch():
    h = cv.heat_transfer_coefficient
    # Churchill-Chu cylinder and vertical plate in still air at a few K: a few W/m^2K
    assert 2.0 < h("horizontal_cylinder", 0.04, 0.0, 300.0, 293.15) < 8.0
    assert 1.5 < h("vertical_plane", 0.15, 0.0, 300.0, 293.15) < 6.0
    # heated plate facing up transfers more than facing down
    assert h("horizontal_plane_up", 0.05, 0.0, 300.0, 293.15) > h("horizontal_plane_down", 0.05, 0.0, 300.0, 293.15)
    # Gobin and Perot: below Ra_c = 1708 the 1 mm gap conducts, h = k_air / delta
    air = np.empty(4)
    cv.film_air(0.5 * (301.0 + 300.0), air_property_rows(), air)
    assert cv.h_horizontal_gap(0.001, 301.0, 300.0) == pytest.approx(air[0] / 0.001, rel=1e-12)
    # a wide gap with a large Delta T convects: Nu > 1
    cv.film_air(320.0, air_property_rows(), air)
    assert cv.h_horizontal_gap(0.05, 340.0, 300.0) * 0.05 / air[0] > 1.5
