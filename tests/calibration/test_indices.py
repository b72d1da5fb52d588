"""Eq. 49, 50, 52, 53 against values computed by hand."""
import numpy as np
import pytest

from ballscrew_cosim.calibration.indices import cost, error_percent, index_table, mspe, r_squared

Y = np.array([20.0, 25.0, 30.0, 40.0])       # measured [degC]
YHAT = np.array([22.0, 25.0, 27.0, 38.0])    # calculated [degC]


def test_mspe_eq50_by_hand():
    # (2/20)^2 + 0 + (3/30)^2 + (2/40)^2 = 0.01 + 0 + 0.01 + 0.0025 -> / 4
    assert mspe(Y, YHAT) == pytest.approx(0.0225 / 4, rel=1e-14)


def test_error_percent_eq52_last_instant():
    assert error_percent(Y, YHAT) == pytest.approx((38.0 - 40.0) / 40.0 * 100.0)   # -5 %


def test_r_squared_eq53_by_hand():
    # mean 28.75; ss_tot = 76.5625 + 14.0625 + 1.5625 + 126.5625 = 218.75; ss_res = 4 + 0 + 9 + 4 = 17
    assert r_squared(Y, YHAT) == pytest.approx(1.0 - 17.0 / 218.75, rel=1e-14)


def test_per_sensor_columns_and_cost_eq49_sums_speeds():
    two = np.column_stack([Y, Y])
    calc = np.column_stack([YHAT, Y])
    per = mspe(two, calc)
    assert per == pytest.approx([0.0225 / 4, 0.0])
    assert cost([per, per]) == pytest.approx(2 * 0.0225 / 4)
    assert cost([np.array([np.nan, 0.1])]) == float("inf")


def test_index_table_layout_like_fig30():
    two = np.column_stack([Y, Y])
    runs = {"literature": {"500rpm": (two, np.column_stack([YHAT, YHAT]))},
            "calibrated": {"500rpm": (two, two)}}
    table = index_table(runs, ["T13", "T14"])
    assert list(table.index) == ["T13", "T14"]
    assert table[("literature", "500rpm", "Error %")].tolist() == pytest.approx([-5.0, -5.0])
    assert table[("calibrated", "500rpm", "R^2")].tolist() == [1.0, 1.0]
    assert table[("calibrated", "500rpm", "MSPE")].tolist() == [0.0, 0.0]
