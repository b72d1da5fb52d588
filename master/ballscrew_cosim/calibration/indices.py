"""Cost function and performance indices of the thermal calibration (thesis §4.4, Eq. 49, 50, 52, 53).

All functions take temperatures in degC, the unit of the thesis' figures and tables: Eq. 50 and
Eq. 52 divide by the measured value y, so the indices depend on the temperature scale. With degC
an MSPE of 0.0021 at -6 % final error (thesis Fig. 31, T1, 500 rpm) is what a 25-30 degC nut gives;
in kelvin the same deviation would be about 100 times smaller.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

INDEX_NAMES = ("MSPE", "Error %", "R^2")


def _pair(measured: np.ndarray, calculated: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    y = np.asarray(measured, dtype=float)
    yhat = np.asarray(calculated, dtype=float)
    if y.shape != yhat.shape:
        raise ValueError(f"measured shape {y.shape} != calculated shape {yhat.shape}")
    if y.shape[0] == 0:
        raise ValueError("no samples")
    return y, yhat


def mspe(measured: np.ndarray, calculated: np.ndarray) -> np.ndarray | float:
    """Mean square percentage error, thesis Eq. 50.

    MSPE = 1/n * sum_i [y(i) - yhat(i)]^2 / y(i)^2

    Parameters
    ----------
    measured
        y, measured temperatures [degC], shape (n,) or (n, sensors); i runs over axis 0.
    calculated
        yhat, model temperatures at the same instants [degC].

    Returns
    -------
    float or numpy.ndarray
        MSPE [-] (a fraction, not per cent), one per column.
    """
    y, yhat = _pair(measured, calculated)
    return np.mean((y - yhat) ** 2 / y ** 2, axis=0)


def error_percent(measured: np.ndarray, calculated: np.ndarray) -> np.ndarray | float:
    """Percentage error at the last instant, thesis Eq. 52.

    Error % = (yhat(n) - y(n)) / y(n) * 100 %

    Parameters
    ----------
    measured, calculated
        As in :func:`mspe` [degC].

    Returns
    -------
    float or numpy.ndarray
        Error [%] (negative: the model is colder than the measurement).
    """
    y, yhat = _pair(measured, calculated)
    return (yhat[-1] - y[-1]) / y[-1] * 100.0


def r_squared(measured: np.ndarray, calculated: np.ndarray) -> np.ndarray | float:
    """Coefficient of determination, thesis Eq. 53.

    R^2 = 1 - sum_i [y(i) - yhat(i)]^2 / sum_i [y(i) - ybar]^2

    Parameters
    ----------
    measured, calculated
        As in :func:`mspe` [degC].

    Returns
    -------
    float or numpy.ndarray
        R^2 [-]; 1 is a perfect fit, negative is worse than the measured mean. A constant
        measurement gives -inf (or nan if the model matches it exactly).
    """
    y, yhat = _pair(measured, calculated)
    ss_res = np.sum((y - yhat) ** 2, axis=0)
    ss_tot = np.sum((y - np.mean(y, axis=0)) ** 2, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return 1.0 - ss_res / ss_tot


def cost(per_sensor_mspe: Sequence[np.ndarray] | np.ndarray) -> float:
    """Calibration cost, thesis Eq. 49, summed over speeds (§4.4).

    Cost = sum_speeds sum_k MSPE_k

    Parameters
    ----------
    per_sensor_mspe
        One array of per-sensor MSPE (Eq. 50) per speed, or one 2-D array (speeds, sensors).

    Returns
    -------
    float
        The cost [-]; ``inf`` if any MSPE is not finite (a diverged or failed simulation).
    """
    total = float(np.sum(np.asarray(per_sensor_mspe, dtype=float)))
    return total if np.isfinite(total) else float("inf")


def index_frame(measured: np.ndarray, calculated: np.ndarray, sensors: Sequence[str]) -> pd.DataFrame:
    """MSPE (Eq. 50), Error % (Eq. 52) and R^2 (Eq. 53) per sensor of one run.

    Returns
    -------
    pandas.DataFrame
        Index: sensors; columns ``MSPE``, ``Error %``, ``R^2``.
    """
    return pd.DataFrame({"MSPE": mspe(measured, calculated),
                         "Error %": error_percent(measured, calculated),
                         "R^2": r_squared(measured, calculated)}, index=list(sensors))


def index_table(runs: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]],
                sensors: Sequence[str]) -> pd.DataFrame:
    """The table of thesis Figs. 30 and 31: parameter set x speed x index, one row per sensor.

    Parameters
    ----------
    runs
        ``{parameter set label: {experiment name: (measured, calculated)}}``, arrays (n, sensors)
        in degC.
    sensors
        Column names of the arrays.

    Returns
    -------
    pandas.DataFrame
        Rows: sensors; columns: a three-level MultiIndex (set, experiment, index).
    """
    parts = {}
    for label, experiments in runs.items():
        for name, (y, yhat) in experiments.items():
            frame = index_frame(y, yhat, sensors)
            for col in frame.columns:
                parts[(label, name, col)] = frame[col]
    table = pd.DataFrame(parts)
    table.columns = pd.MultiIndex.from_tuples(table.columns, names=["parameters", "experiment", "index"])
    return table


def format_index_table(table: pd.DataFrame) -> str:
    """Text rendering like thesis Figs. 30/31 (MSPE 5 significant digits, Error % 2 decimals, R^2 4)."""
    shown = pd.DataFrame(index=table.index)
    for col in table.columns:
        kind = col[-1]
        values = table[col]
        if kind == "MSPE":
            shown[col] = values.map(lambda v: f"{v:.5f}")
        elif kind == "Error %":
            shown[col] = values.map(lambda v: f"{v:.2f}%")
        else:
            shown[col] = values.map(lambda v: f"{v:.4f}")
    shown.columns = pd.MultiIndex.from_tuples(shown.columns)
    return shown.to_string()
