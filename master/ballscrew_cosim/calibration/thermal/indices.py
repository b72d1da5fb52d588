"""Cost function and performance indices of the thermal calibration (thesis §4.4, Eq. 49, 50, 52, 53)."""
from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
from ballscrew_rig.units import KELVIN_OFFSET_K

INDEX_NAMES = ("MSPE", "Error %", "Error K", "RMSE K", "R^2")


def _pair(measured: np.ndarray, calculated: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    y = np.asarray(measured, dtype=float)
    yhat = np.asarray(calculated, dtype=float)
    if y.shape != yhat.shape:
        raise ValueError(f"measured shape {y.shape} != calculated shape {yhat.shape}")
    if y.shape[0] == 0:
        raise ValueError("no samples")
    return y, yhat


def _kelvin(temperature_degC: np.ndarray) -> np.ndarray:
    """Absolute temperature [K] of a temperature [degC]: the divisor of Eq. 50 and Eq. 52."""
    return temperature_degC + KELVIN_OFFSET_K


def mspe_weights(measured: np.ndarray) -> np.ndarray:
    """The weights 1 / y(i)^2 of Eq. 50 (y in K, see :func:`mspe`) [1/K^2].

    Parameters
    ----------
    measured
        Measured temperatures [degC].
    """
    return 1.0 / _kelvin(np.asarray(measured, dtype=float)) ** 2


def mspe(measured: np.ndarray, calculated: np.ndarray) -> np.ndarray | float:
    """Mean square percentage error, thesis Eq. 50, on absolute temperatures.

    MSPE = 1/n * sum_i [y(i) - yhat(i)]^2 / y(i)^2,  y in K (Notes below)

    Parameters
    ----------
    measured
        Measured temperatures [degC], shape (n,) or (n, sensors); i runs over axis 0.
    calculated
        Model temperatures at the same instants [degC].

    Returns
    -------
    float or numpy.ndarray
        MSPE [-] (a fraction, not per cent), one per column.

    Notes
    -----
    The functions take temperatures in degC (the unit of the logs and of the thesis' figures), but
    Eq. 50 and Eq. 52 divide by the measured value y, and a division by a temperature in degC is not
    well defined: the measure depends on the zero of the scale, it explodes near 0 degC (a model 1 K colder
    at 1.7 degC is "-60 %") and is infinite at exactly 0 degC. Here y is therefore the absolute
    (thermodynamic) temperature in K, y = T [degC] + 273.15 K, which is positive for every log that
    :func:`ballscrew_cosim.calibration.measured_data.read_log` accepts (it bounds temperatures to the
    PT100 range, >= 73 K): the divisor can never be zero. Deviation from the thesis, which used degC:
    with K the MSPE is about (T_K / T_degC)^2 ~ 140 times smaller and Error % about 12 times smaller
    than the thesis' numbers of Figs. 30/31 at 25 degC; every sensor is weighted almost equally
    (1/T_K^2 varies by about 20 % over 20..50 degC). The deviations themselves are reported in K too
    (``Error K`` at the last instant, ``RMSE K``), independent of any scale's zero.
    """
    y, yhat = _pair(measured, calculated)
    return np.mean((y - yhat) ** 2 * mspe_weights(y), axis=0)


def error_percent(measured: np.ndarray, calculated: np.ndarray) -> np.ndarray | float:
    """Percentage error at the last instant, thesis Eq. 52, on absolute temperatures.

    Error % = (yhat(n) - y(n)) / y(n) * 100 %,  y in K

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
    return (yhat[-1] - y[-1]) / _kelvin(y[-1]) * 100.0


def error_kelvin(measured: np.ndarray, calculated: np.ndarray) -> np.ndarray | float:
    """Deviation at the last instant, yhat(n) - y(n) [K] (the numerator of Eq. 52).

    Parameters
    ----------
    measured, calculated
        As in :func:`mspe` [degC].

    Returns
    -------
    float or numpy.ndarray
        [K] (negative: the model is colder than the measurement).
    """
    y, yhat = _pair(measured, calculated)
    return yhat[-1] - y[-1]


def rmse_kelvin(measured: np.ndarray, calculated: np.ndarray) -> np.ndarray | float:
    """Root mean square deviation over the compared instants, sqrt(1/n sum_i [y(i) - yhat(i)]^2) [K].

    Parameters
    ----------
    measured, calculated
        As in :func:`mspe` [degC].

    Returns
    -------
    float or numpy.ndarray
        [K], one per column.
    """
    y, yhat = _pair(measured, calculated)
    return np.sqrt(np.mean((y - yhat) ** 2, axis=0))


def r_squared(measured: np.ndarray, calculated: np.ndarray) -> np.ndarray | float:
    """Coefficient of determination, thesis Eq. 53.

    R^2 = 1 - sum_i [y(i) - yhat(i)]^2 / sum_i [y(i) - ybar]^2

    Parameters
    ----------
    measured, calculated
        As in :func:`mspe` [degC] (R^2 does not depend on the scale's zero).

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
    """MSPE (Eq. 50), Error % (Eq. 52), Error K, RMSE K and R^2 (Eq. 53) per sensor of one run.

    Returns
    -------
    pandas.DataFrame
        Index: sensors; columns :data:`INDEX_NAMES`.
    """
    functions = (mspe, error_percent, error_kelvin, rmse_kelvin, r_squared)
    return pd.DataFrame({name: f(measured, calculated) for name, f in zip(INDEX_NAMES, functions)},
                        index=list(sensors))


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
    """Text rendering like thesis Figs. 30/31 (MSPE 3 significant digits, Error % 3 decimals, K 2, R^2 4)."""
    formats = {"MSPE": "{:.3g}", "Error %": "{:.3f}%", "Error K": "{:+.2f}", "RMSE K": "{:.2f}", "R^2": "{:.4f}"}
    shown = pd.DataFrame(index=table.index)
    for col in table.columns:
        shown[col] = table[col].map(formats[col[-1]].format)
    shown.columns = pd.MultiIndex.from_tuples(shown.columns)
    return shown.to_string()
