"""Eq. 49, 50, 52, 53 against values computed by hand (Eq. 50 and 52 divide by the temperature in K)."""
import numpy as np
import pytest
from ballscrew_cosim.calibration.thermal.indices import (
    cost,
    error_kelvin,
    error_percent,
    index_table,
    mspe,
    r_squared,
    rmse_kelvin,
)

Y = np.array([20.0, 25.0, 30.0, 40.0])       # measured [degC] = 293.15, 298.15, 303.15, 313.15 K
YHAT = np.array([22.0, 25.0, 27.0, 38.0])    # calculated [degC]
MSPE_BY_HAND = ((2 / 293.15) ** 2 + 0 + (3 / 303.15) ** 2 + (2 / 313.15) ** 2) / 4


def test_mspe_eq50_by_hand():
    # Eq. 50 with y in K: (2/293.15)^2 + 0 + (3/303.15)^2 + (2/313.15)^2 -> / 4
    assert mspe(Y, YHAT) == pytest.approx(MSPE_BY_HAND, rel=1e-12)


def test_error_percent_eq52_last_instant():
    assert error_percent(Y, YHAT) == pytest.approx((38.0 - 40.0) / 313.15 * 100.0, rel=1e-12)   # -0.64 %


def test_errors_in_kelvin_by_hand():
    assert error_kelvin(Y, YHAT) == pytest.approx(-2.0, rel=1e-12)                 # 38 - 40 degC
    assert rmse_kelvin(Y, YHAT) == pytest.approx(np.sqrt(17.0 / 4), rel=1e-12)    # (4 + 0 + 9 + 4) / 4


@pytest.mark.parametrize("ambient_degC", [0.0, 1.7, -40.0])
def test_near_and_at_zero_degC_the_indices_are_those_of_the_same_deviation_in_K(ambient_degC):
    # with degC in the divisor a 1 K miss at 1.7 degC was "-60 %" and y = 0 degC infinite.
    # Same rises over a 0 / 1.7 / -40 degC ambient: divisor y + 273.15 K by hand, errors in K unchanged.
    y = ambient_degC + np.array([0.0, 1.0, 2.0, 3.0])
    yhat = y - 1.0
    assert mspe(y, yhat) == pytest.approx(np.mean(1.0 / (y + 273.15) ** 2), rel=1e-12)
    assert error_percent(y, yhat) == pytest.approx(-100.0 / (y[-1] + 273.15), rel=1e-12)
    assert error_kelvin(y, yhat) == pytest.approx(-1.0, rel=1e-12)
    assert np.isfinite(cost([mspe(y, yhat)]))


def test_r_squared_eq53_by_hand():
    # mean 28.75; ss_tot = 76.5625 + 14.0625 + 1.5625 + 126.5625 = 218.75; ss_res = 4 + 0 + 9 + 4 = 17
    assert r_squared(Y, YHAT) == pytest.approx(1.0 - 17.0 / 218.75, rel=1e-14)


def test_per_sensor_columns_and_cost_eq49_sums_speeds():
    two = np.column_stack([Y, Y])
    calc = np.column_stack([YHAT, Y])
    per = mspe(two, calc)
    assert per == pytest.approx([MSPE_BY_HAND, 0.0], rel=1e-12)
    assert cost([per, per]) == pytest.approx(2 * MSPE_BY_HAND, rel=1e-12)
    assert cost([np.array([np.nan, 0.1])]) == float("inf")


def test_index_table_layout_like_fig30():
    two = np.column_stack([Y, Y])
    runs = {"literature": {"500rpm": (two, np.column_stack([YHAT, YHAT]))},
            "calibrated": {"500rpm": (two, two)}}
    table = index_table(runs, ["T13", "T14"])
    assert list(table.index) == ["T13", "T14"]
    assert table[("literature", "500rpm", "Error %")].tolist() == pytest.approx([-200.0 / 313.15] * 2, rel=1e-12)
    assert table[("literature", "500rpm", "Error K")].tolist() == pytest.approx([-2.0, -2.0], rel=1e-12)
    assert table[("calibrated", "500rpm", "R^2")].tolist() == [1.0, 1.0]
    assert table[("calibrated", "500rpm", "MSPE")].tolist() == [0.0, 0.0]
