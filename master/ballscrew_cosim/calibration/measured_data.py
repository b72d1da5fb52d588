"""Measured PT100 logs in: reading, checking, thesis §3.2 post-processing, low-pass filter, resampling.

A log is a CSV file with a header row: ``time_s`` (seconds from the test start) and the sensor
columns ``T1`` .. ``T18`` in degC, one row per sample (the rig's DAQ writes 1 Hz). Only the columns
a calibration uses must be present, plus ``T11`` and ``T12`` (the ambient sensors, §3.2). Every
problem raises :class:`ballscrew_rig.UserInputError` naming the file, the column and the rows (as
line numbers of the file, the header being line 1).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from ballscrew_rig import UserInputError
from ballscrew_rig.safe_yaml import check_input_path
from ballscrew_rig.vocabulary import AMBIENT_SENSORS, SENSOR_NAMES
from scipy import signal

TIME_COLUMN = "time_s"
MAX_LOG_BYTES = 200_000_000
"""Largest log accepted [bytes] (a 3 h log at 1 Hz with 19 columns is about 1.5 MB)."""
PT100_RANGE_DEGC = (-200.0, 850.0)
"""Temperatures a PT100 measures [degC] (IEC 60751 range); above 73 K, so Eq. 50 never divides by 0 K."""
MAX_UNIFORM_SAMPLES = 2_000_000
"""Most samples of the low-pass filter's uniform grid (log span / median sample step): 23 days at
1 Hz, against 10800 for the rig's 3 h tests; bounds its memory (about 16 MB per sensor)."""


def _rows(index: np.ndarray, limit: int = 8) -> str:
    """File line numbers (header = line 1) of the data rows ``index`` (0-based), shortened."""
    lines = [str(int(i) + 2) for i in index[:limit]]
    more = f" and {len(index) - limit} more" if len(index) > limit else ""
    return ", ".join(lines) + more


@dataclass(frozen=True)
class ProcessedLog:
    """A log after §3.2 post-processing.

    Attributes
    ----------
    path
        The file.
    time_s
        Sample times [s], strictly increasing, starting at 0.
    temperatures_degC
        Offset-corrected temperatures, shape (samples, sensors) [degC].
    sensors
        Column names of ``temperatures_degC``.
    ambient_degC
        Mean of T11 and T12 at the start [degC]: the model's ambient and initial temperature.
    offsets_K
        Offset of each sensor to the ambient at the start, subtracted from its record [K].
    """

    path: Path
    time_s: np.ndarray
    temperatures_degC: np.ndarray
    sensors: tuple[str, ...]
    ambient_degC: float
    offsets_K: dict[str, float]


def read_log(path: Path | str, sensors: Sequence[str]) -> pd.DataFrame:
    """Read a log and check it: columns present, numbers, no NaN, strictly increasing time.

    Parameters
    ----------
    path
        The CSV file.
    sensors
        Sensor columns needed (T11 and T12 are always needed).

    Returns
    -------
    pandas.DataFrame
        Columns ``time_s`` and the needed sensors, in degC, time shifted to start at 0 s.

    Raises
    ------
    UserInputError
        Missing file or column, text in a number column, NaN or infinite values, temperatures outside
    :data:`PT100_RANGE_DEGC`, non-monotonic time, unbounded sampling (:data:`MAX_UNIFORM_SAMPLES`),
    too few rows.
    """
    p = Path(path)
    check_input_path(p, "measured log", f"a CSV file with columns {TIME_COLUMN}, T1..T18 [degC]")
    if p.stat().st_size > MAX_LOG_BYTES:
        raise UserInputError(f"measured log '{p}' is {p.stat().st_size} bytes; allowed: at most {MAX_LOG_BYTES}")
    try:
        raw = pd.read_csv(p, dtype=str, keep_default_na=False, skipinitialspace=True)
    except (pd.errors.ParserError, UnicodeDecodeError, pd.errors.EmptyDataError) as exc:
        raise UserInputError(f"measured log '{p}': not a readable CSV file ({str(exc).splitlines()[0]}); "
                             f"allowed: a header row {TIME_COLUMN},T1,...,T18 and one row per sample") from None
    raw.columns = [str(c).strip() for c in raw.columns]
    needed = [TIME_COLUMN] + list(dict.fromkeys([*sensors, *AMBIENT_SENSORS]))
    missing = [c for c in needed if c not in raw.columns]
    if missing:
        raise UserInputError(f"measured log '{p}': missing column(s) {', '.join(missing)}; present: "
                             f"{', '.join(raw.columns) or '(none)'}; allowed: {TIME_COLUMN} and T1..T18 [degC]")
    if len(raw) < 2:
        raise UserInputError(f"measured log '{p}': {len(raw)} data row(s); allowed: at least 2 samples")
    out = {col: _finite_column(p, raw, col) for col in needed}
    t = out[TIME_COLUMN]
    with np.errstate(over="ignore", invalid="ignore"):
        step = np.diff(t)
    back = np.flatnonzero(~(step > 0)) + 1
    if back.size:
        raise UserInputError(
            f"measured log '{p}': column '{TIME_COLUMN}' is not strictly increasing at line(s) {_rows(back)} "
            f"(e.g. {float(t[back[0] - 1])!r} then {float(t[back[0]])!r}); allowed: strictly increasing times [s]")
    _check_sampling(p, t, step)
    out[TIME_COLUMN] = t - t[0]
    return pd.DataFrame(out)


def _finite_column(path: Path, raw: pd.DataFrame, column: str) -> np.ndarray:
    """A column of the log as numbers, each finite (and a temperature within :data:`PT100_RANGE_DEGC`),
    else one message naming the column and lines."""
    text = raw[column].str.strip()
    values = pd.to_numeric(text, errors="coerce").to_numpy(dtype=float)
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        shown = text.iloc[bad[0]]
        raise UserInputError(
            f"measured log '{path}': column '{column}' has no finite number (NaN, empty or text, first "
            f"{shown!r}) in line(s) {_rows(bad)}; allowed: a finite number in every row "
            "(drop or repair those rows)")
    if column != TIME_COLUMN:
        _check_range(path, column, values)
    return values


def _check_range(path: Path, column: str, values: np.ndarray) -> None:
    """Temperatures within :data:`PT100_RANGE_DEGC`, else one message naming the column and lines."""
    lo, hi = PT100_RANGE_DEGC
    bad = np.flatnonzero((values < lo) | (values > hi))
    if bad.size:
        raise UserInputError(f"measured log '{path}': column '{column}' has {float(values[bad[0]])!r} degC in "
                             f"line(s) {_rows(bad)}; allowed: temperatures a PT100 measures, {lo:g} to {hi:g} degC")


def _check_sampling(path: Path, time_s: np.ndarray, step_s: np.ndarray) -> None:
    """Bounded sampling: the span over the median step at most :data:`MAX_UNIFORM_SAMPLES` (the
    low-pass filter works on that uniform grid), else one message naming the largest step's line."""
    median = float(np.median(step_s))
    span = float(time_s[-1] - time_s[0])
    if math.isfinite(span) and span / median <= MAX_UNIFORM_SAMPLES:
        return
    worst = int(np.argmax(step_s))
    raise UserInputError(
        f"measured log '{path}': column '{TIME_COLUMN}' spans {span:.6g} s at a median step of {median:.6g} s "
        f"({span / median:.3g} samples), largest step {float(step_s[worst]):.6g} s at line {worst + 3} "
        f"({float(time_s[worst])!r} then {float(time_s[worst + 1])!r}); allowed: bounded sampling, at most "
        f"{MAX_UNIFORM_SAMPLES} median steps over the log (times in s; repair or drop that row)")


def post_process(frame: pd.DataFrame, sensors: Sequence[str], offset_window_s: float = 0.0,
                 path: Path | str = "<log>") -> ProcessedLog:
    """Thesis §3.2: ambient from T11 and T12 at the start, each sensor's start offset removed.

    ambient = mean(T11(0), T12(0)); T_k,corrected(t) = T_k(t) - [T_k(0) - ambient]

    Parameters
    ----------
    frame
        From :func:`read_log`.
    sensors
        Sensors to keep.
    offset_window_s
        "At the start" means the mean over ``0 <= t <= offset_window_s`` [s]; 0 takes the first sample
        only, as the thesis does. A window of a few tens of seconds keeps one sample's noise out of
        every later value.

    Returns
    -------
    ProcessedLog
    """
    t = frame[TIME_COLUMN].to_numpy(dtype=float)
    start = t <= offset_window_s + 1e-9
    amb = float(np.mean([frame[s].to_numpy()[start].mean() for s in AMBIENT_SENSORS]))
    values = np.empty((len(t), len(sensors)))
    offsets = {}
    for j, s in enumerate(sensors):
        col = frame[s].to_numpy(dtype=float)
        offsets[s] = float(col[start].mean() - amb)
        values[:, j] = col - offsets[s]
    return ProcessedLog(Path(path), t, values, tuple(sensors), amb, offsets)


def lowpass(time_s: np.ndarray, values: np.ndarray, cutoff_period_s: float, order: int = 2) -> np.ndarray:
    """Zero-phase Butterworth low-pass (scipy.signal.butter + sosfiltfilt, forward and backward).

    The forward-backward pass doubles the order and has no phase lag, so it does not shift the
    heating curves in time. Non-uniform samples are first interpolated linearly to the median step.

    Parameters
    ----------
    time_s
        Sample times [s], strictly increasing.
    values
        Shape (samples,) or (samples, sensors).
    cutoff_period_s
        1 / cutoff frequency [s] (-3 dB of one pass); longer than two samples, at most the span.
    order
        Order of one pass.

    Returns
    -------
    numpy.ndarray
        Filtered values at ``time_s``.
    """
    t = np.asarray(time_s, dtype=float)
    v = np.asarray(values, dtype=float)
    dt = float(np.median(np.diff(t)))
    span = float(t[-1] - t[0])
    if not 2.0 * dt < cutoff_period_s <= span:
        # beyond the span the filter only removes the trend; far beyond it (Wn -> 0) its initial
        # conditions are a singular system (LinAlgError, found by the fuzzer at 8.6e9 s)
        raise UserInputError(f"post_processing.filter.cutoff_period_s = {cutoff_period_s:g}; allowed: more than "
                             f"two sample steps of the log ({2 * dt:g} s) and at most its span ({span:g} s)")
    uniform = np.arange(t[0], t[-1] + 0.5 * dt, dt)
    vv = v.reshape(len(t), -1)
    grid = np.column_stack([np.interp(uniform, t, vv[:, j]) for j in range(vv.shape[1])])
    sos = signal.butter(order, 1.0 / cutoff_period_s, btype="low", fs=1.0 / dt, output="sos")
    padlen = min(3 * (2 * len(sos) + 1), len(uniform) - 1)
    filtered = signal.sosfiltfilt(sos, grid, axis=0, padlen=padlen)
    back = np.column_stack([np.interp(t, uniform, filtered[:, j]) for j in range(vv.shape[1])])
    return back.reshape(v.shape)


def resample(time_s: np.ndarray, values: np.ndarray, new_time_s: np.ndarray, path: Path | str = "<log>") -> np.ndarray:
    """Linear interpolation to the model's instants (multiples of its time increment).

    Raises
    ------
    UserInputError
        The model instants reach beyond the end of the log.
    """
    t = np.asarray(time_s, dtype=float)
    new = np.asarray(new_time_s, dtype=float)
    if new.size and (new[0] < t[0] - 1e-9 or new[-1] > t[-1] + 1e-9):
        raise UserInputError(f"measured log '{path}' covers {t[0]:g}..{t[-1]:g} s; the calibration needs "
                             f"{new[0]:g}..{new[-1]:g} s; allowed: a duration_s within the log")
    v = np.asarray(values, dtype=float).reshape(len(t), -1)
    out = np.column_stack([np.interp(new, t, v[:, j]) for j in range(v.shape[1])])
    return out.reshape((len(new),) + np.asarray(values).shape[1:])


def load_measured(path: Path | str, sensors: Sequence[str], model_times_s: np.ndarray,
                  offset_window_s: float = 0.0, filter_cutoff_period_s: float | None = None,
                  filter_order: int = 2) -> tuple[ProcessedLog, np.ndarray]:
    """Read, post-process (§3.2), optionally low-pass, and resample one log.

    Returns
    -------
    tuple
        The processed log (full resolution, filtered if asked) and the temperatures at
        ``model_times_s``, shape (len(model_times_s), len(sensors)) [degC].
    """
    frame = read_log(path, sensors)
    log = post_process(frame, sensors, offset_window_s, path)
    if filter_cutoff_period_s is not None:
        filtered = lowpass(log.time_s, log.temperatures_degC, filter_cutoff_period_s, filter_order)
        log = ProcessedLog(log.path, log.time_s, filtered, log.sensors, log.ambient_degC, log.offsets_K)
    return log, resample(log.time_s, log.temperatures_degC, model_times_s, path)


def write_log(path: Path | str, time_s: np.ndarray, temperatures_degC: dict[str, np.ndarray], decimals: int = 3) -> Path:
    """Write a log in the format :func:`read_log` reads (used for twin-experiment logs)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    frame = pd.DataFrame({TIME_COLUMN: np.asarray(time_s, dtype=float)})
    for name in SENSOR_NAMES:
        if name in temperatures_degC:
            frame[name] = np.round(np.asarray(temperatures_degC[name], dtype=float), decimals)
    frame.to_csv(p, index=False, float_format="%.6g")
    return p
