"""The prediction band of a run's load cases, from a mechanical calibration result.

Each load case's cold and warm displacement and preload get a +/- k sigma band (k = ``SIGMA``),
linearised, from four independent sources: the calibrated parameters (their covariance through
central differences of the mechanical model, checked against a small Monte Carlo sample), the warm
nut and spindle temperatures (each shifted uniformly; the warm displacement follows the local
nut-minus-spindle difference, thesis §6.5) and where the load test stood. The mechanical model alone
is propagated, at the run's final coupling temperatures; the feedback of the parameters on the
friction heat is not in the band.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from ballscrew_rig import UserInputError
from ballscrew_rig.overlay import get_value

from ...coupling.master import mechanics_speed_rad_s
from ...coupling.scenario_inputs import mechanical_options, mechanical_rig
from .fit import RELATIVE_STEP, MechanicalProblem
from .result_file import Calibration, file_sha256

SIGMA = 2.0
MONTE_CARLO_SAMPLES = 60
"""Enough that the check of a parameter combination is not sampling noise: with 20 samples the
standard deviation of the shipped WZL calibration's mid-load displacement came out 0.5 x the
linearised one, with 60 samples 0.9-1.03 x (its 2 sigma sampling range is +/- 18 %)."""
MONTE_CARLO_SEED = 0
OUTPUT_KEYS = ("displacement_cold_um", "displacement_warm_um", "preload_cold_N", "preload_warm_N")
TEMPERATURE_STEP_K = 0.1
"""Central-difference step of the temperature sensitivities [K] (the response is linear in it)."""
POSITION_STEP_M = 0.005
"""Difference step of the position sensitivity [m] (one-sided at an end of the allowed range)."""
MAX_RELATIVE_STANDARD_ERROR = 1.0e6
"""A standard error above this many times max(|value|, 1) is not a calibration result."""
SOURCES = ("calibration", "nut_temperature", "spindle_temperature", "load_test_position")


def check_rig_carries_calibration(rig, cal: Calibration, where: str = "scenario", rig_path: Path | None = None) -> None:
    """The run's rig is the calibration's rig file (SHA-256, when both are known) and has the
    calibrated values for every target key (relative 1e-9)."""
    if cal.rig_sha256 is not None and rig_path is not None and file_sha256(rig_path) != cal.rig_sha256:
        raise UserInputError(f"{where}: calibration result '{cal.path}' was fitted on another rig file than "
                             f"'{rig_path}' (rig_sha256 differs); allowed: a calibration of this rig file")
    plain = rig.model_dump(mode="json", by_alias=True)
    for name, v in zip(cal.names, cal.values):
        for key in cal.targets[name]:
            try:
                have = get_value(plain, key)
            except (KeyError, IndexError, TypeError, ValueError):
                raise UserInputError(f"{where}: calibration result '{cal.path}' names rig key '{key}', which the "
                                     "scenario's rig does not have; allowed: a calibration of this rig") from None
            if not np.isclose(have, v, rtol=1e-9, atol=1e-12):
                raise UserInputError(
                    f"{where}: the rig has {key} = {have:.10g}, the calibration result '{cal.path}' {v:.10g}; the band "
                    "would not be about the values the run uses. allowed: a scenario whose rig carries the calibrated "
                    f"values (key rig_overlay: {cal.path.parent / 'rig_overlay.yaml'}) and no mechanics.preload_N")


@dataclass
class LoadTest:
    """The load cases a band is about: load-sensor readings, warm element temperatures, positions."""

    loads_N: list[float]
    element_temperatures_K: dict
    cold_position_m: float
    warm_position_m: float
    initial_temperature_K: float
    speed_rad_s: float

    def outputs(self, model, *, shift_K: dict | None = None, position_shift_m: float = 0.0) -> np.ndarray:
        """[d_cold..., d_warm..., F_cold..., F_warm...] (um, N) of ``model``; ``shift_K`` adds to the
        warm element temperatures of the named bodies, ``position_shift_m`` moves both tests."""
        T0 = self.initial_temperature_K
        warm_T = {k: np.asarray(v, float) + (shift_K or {}).get(k, 0.0) for k, v in self.element_temperatures_K.items()}
        cold_T = {k: T0 for k in warm_T}
        nut_loads = [model.rig.load_test.nut_load_N(F) for F in self.loads_N]

        def solve(temps, z):
            return [model.solve_element_temperatures(temps, F, self.speed_rad_s, z + position_shift_m,
                                                     initial_temperature_K=T0) for F in nut_loads]

        cold, warm = solve(cold_T, self.cold_position_m), solve(warm_T, self.warm_position_m)
        return np.array([r.displacement_m * 1e6 for r in cold] + [r.displacement_m * 1e6 for r in warm]
                        + [r.preload_force_N for r in cold] + [r.preload_force_N for r in warm])


def _temperature_sensitivity(model, test: LoadTest, bodies: tuple[str, ...]) -> np.ndarray:
    """d outputs / d (uniform shift of the warm temperature of ``bodies``) [per K]."""
    h = TEMPERATURE_STEP_K
    up = test.outputs(model, shift_K={b: h for b in bodies})
    down = test.outputs(model, shift_K={b: -h for b in bodies})
    return (up - down) / (2 * h)


def _position_sensitivity(model, test: LoadTest, allowed_m: tuple[float, float]) -> np.ndarray:
    """d outputs / d (shift of both test positions) [per m]: central, one-sided where a position sits
    at an end of ``allowed_m``."""
    lo, hi = allowed_m
    z = (test.cold_position_m, test.warm_position_m)
    up = min(POSITION_STEP_M, *(hi - v for v in z))
    down = min(POSITION_STEP_M, *(v - lo for v in z))
    if up + down <= 0:
        return np.zeros(4 * len(test.loads_N))
    return (test.outputs(model, position_shift_m=up) - test.outputs(model, position_shift_m=-down)) / (up + down)


def warm_outputs(element_temperatures_K: dict, loads_N, nut_position_m: float | None = None,
                 spindle_speed_rad_s: float = 0.0, initial_temperature_K: float = 293.15) -> Callable:
    """An output function for :func:`propagate_band`: per load case the warm displacement [um] and
    the preload (spacer) force [N], from element temperatures per body (``spindle``, ``nut``,
    ``counternut``: a scalar or one value per element [K])."""
    loads = [float(F) for F in loads_N]

    def output(model) -> np.ndarray:
        res = [model.solve_element_temperatures(element_temperatures_K, F, spindle_speed_rad_s, nut_position_m,
                                                initial_temperature_K=initial_temperature_K) for F in loads]
        return np.array([r.displacement_m * 1e6 for r in res] + [r.preload_force_N for r in res])

    return output


@dataclass
class Band:
    mean: np.ndarray           # output at the calibrated values
    sigma: np.ndarray          # linearised standard deviation
    jacobian: np.ndarray       # d output / d parameter (central differences)
    covariance: np.ndarray     # J cov J^T

    def bounds(self, k: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
        """The +/- k sigma band."""
        return self.mean - k * self.sigma, self.mean + k * self.sigma


def propagate_band(p: MechanicalProblem, values: np.ndarray, covariance: np.ndarray, output: Callable,
                   step: float = RELATIVE_STEP) -> Band:
    """Linearised propagation: cov_y = J cov J^T with J = d output / d parameters at ``values``
    (central differences of the model with the rig at those values; ``output(model) -> array``)."""
    from ballscrew_mechanical import MechanicalModel

    values = np.asarray(values, float)

    def y(x):
        return np.asarray(output(MechanicalModel(p.rig_at(x), p.options)), float)

    y0 = y(values)
    J = np.empty((len(y0), len(values)))
    spread = np.sqrt(np.clip(np.diag(np.asarray(covariance, float)), 0, None))
    for j in range(len(values)):
        # a tenth of the parameter's standard deviation: the scale the band is linear over, and far
        # above the Newton tolerance's noise (a relative step of a force offset near zero is not)
        h = 0.1 * spread[j] if spread[j] > 0 else step * max(abs(values[j]), 1e-12)
        xp, xm = values.copy(), values.copy()
        xp[j] += h
        xm[j] -= h
        J[:, j] = (y(xp) - y(xm)) / (2 * h)
    cov = J @ np.asarray(covariance, float) @ J.T
    return Band(y0, np.sqrt(np.clip(np.diag(cov), 0, None)), J, cov)


def monte_carlo_band(p: MechanicalProblem, values: np.ndarray, covariance: np.ndarray, output: Callable,
                     samples: int = 50, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard deviation of ``output`` over parameter samples from N(values, covariance)
    (the check of :func:`propagate_band`)."""
    from ballscrew_mechanical import MechanicalModel

    rng = np.random.default_rng(seed)
    xs = rng.multivariate_normal(np.asarray(values, float), np.asarray(covariance, float), size=samples)
    ys = np.array([output(MechanicalModel(p.rig_at(x), p.options)) for x in xs])
    return ys.mean(axis=0), ys.std(axis=0, ddof=1)


def prediction_bands(scenario, result, coupling_nodes: dict, cal: Calibration, *, sigma: float = SIGMA,
                     samples: int = MONTE_CARLO_SAMPLES, seed: int = MONTE_CARLO_SEED) -> dict:
    """The bands of every load case and the ``uncertainty`` block of summary.json.

    Returns
    -------
    dict
        ``{"load_cases": [{<key>_band: [lo, hi], <key>_sigma: s, <key>_sigma_parts: {...}}],
        "uncertainty": {...}, "warnings": [...]}``
    """
    from ballscrew_mechanical import MechanicalModel

    rig, test, p = _band_problem(scenario, result, coupling_nodes, cal)
    band = propagate_band(p, cal.values, cal.covariance, test.outputs)
    calibrated = MechanicalModel(p.rig_at(cal.values), p.options)
    m = len(test.loads_N)
    warm_rows = np.zeros(4 * m, bool)
    warm_rows[m:2 * m] = warm_rows[3 * m:] = True
    g_nut = _temperature_sensitivity(calibrated, test, ("nut", "counternut")) * warm_rows
    g_spindle = _temperature_sensitivity(calibrated, test, ("spindle",)) * warm_rows
    g_position = _position_sensitivity(calibrated, test, rig.nut_center_range_m())
    settings = scenario.uncertainty
    parts = {"calibration": np.diag(band.covariance),
             "nut_temperature": (settings.nut_temperature_sigma_K * g_nut) ** 2,
             "spindle_temperature": (settings.spindle_temperature_sigma_K * g_spindle) ** 2,
             "load_test_position": (settings.load_test_position_sigma_mm / 1000.0 * g_position) ** 2}
    total = np.sqrt(np.clip(sum(parts.values()), 0, None))
    mc = _monte_carlo_check(p, cal, test, band, samples, seed)
    warnings = _warnings(cal, mc, samples)
    cases = _load_case_bands(band.mean, total, parts, sigma)
    sensitivities = {"displacement_warm_um_per_K_nut": [float(v) for v in g_nut[m:2 * m]],
                     "displacement_warm_um_per_K_spindle": [float(v) for v in g_spindle[m:2 * m]],
                     "displacement_warm_um_per_mm": [float(v) / 1000.0 for v in g_position[m:2 * m]]}
    uncertainty = _uncertainty_block(settings, cal, sigma, cases, sensitivities=sensitivities, mc=mc,
                                     warnings=warnings)
    return {"load_cases": cases, "uncertainty": uncertainty, "warnings": warnings}


def _band_problem(scenario, result, coupling_nodes: dict, cal: Calibration) -> tuple:
    """The run's rig, its load cases at the final coupling temperatures (mapped once to element
    temperatures) and the calibration problem whose parameters are propagated."""
    from ballscrew_mechanical import MechanicalModel, MechanicalOptions

    rig = mechanical_rig(scenario)
    options = MechanicalOptions(**mechanical_options(scenario))
    speed = mechanics_speed_rad_s(scenario)
    T0 = scenario.initial_temperature_K
    cold_z, warm_z = result.load_case_nut_positions_m
    full = MechanicalModel(rig, options, {k: np.asarray(v, float) for k, v in coupling_nodes.items()})
    temps = {k: np.asarray(v, float) for k, v in result.final_coupling_temperatures.items()}
    element_T = full.solve(temps, 0.0, speed, warm_z, initial_temperature_K=T0).element_temperatures_K
    test = LoadTest([lc.axial_load_N for lc in result.load_cases], element_T, cold_z, warm_z, T0, speed)
    n = len(cal.names)
    p = MechanicalProblem(cal.names, cal.targets, rig.model_dump(mode="json", by_alias=True), np.zeros(0),
                          np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(n), np.ones(n), options, T0,
                          where="uncertainty")
    return rig, test, p


def _load_case_bands(mean: np.ndarray, total: np.ndarray, parts: dict, sigma: float) -> list[dict]:
    """Per load case: each output's band, sigma, sigma per source and band centre (rows of ``mean``
    and ``total``: :data:`OUTPUT_KEYS` blocks of one row per load case)."""
    m = len(mean) // len(OUTPUT_KEYS)
    lo, hi = mean - sigma * total, mean + sigma * total
    cases = []
    for i in range(m):
        case = {}
        for k, key in enumerate(OUTPUT_KEYS):
            j = k * m + i
            case[f"{key}_band"] = [float(lo[j]), float(hi[j])]
            case[f"{key}_sigma"] = float(total[j])
            case[f"{key}_sigma_parts"] = {s: float(np.sqrt(parts[s][j])) for s in SOURCES}
            case[f"{key}_band_center"] = float(mean[j])
        cases.append(case)
    return cases


def _uncertainty_block(settings, cal: Calibration, sigma: float, cases: list[dict], *, sensitivities: dict, mc: dict,
                       warnings: list[str]) -> dict:
    """The ``uncertainty`` block of summary.json: the settings, the parameters, the checks."""
    widths = [c["displacement_warm_um_band"][1] - c["displacement_warm_um_band"][0] for c in cases]
    return {
        "sigma": float(sigma),
        "method": "linearised, four independent sources",
        "band_meaningful": not warnings,
        "warm_displacement_band_width_um": {"min": float(min(widths)), "max": float(max(widths))},
        "calibration_result": str(cal.path),
        "parameters": {name: {"value": float(v), "standard_error": float(s), "targets": cal.targets[name]}
                       for name, v, s in zip(cal.names, cal.values, cal.standard_errors)},
        "correlation": [[float(c) for c in row] for row in cal.correlation],
        "temperature_sigma_K": {"nut": settings.nut_temperature_sigma_K, "spindle": settings.spindle_temperature_sigma_K},
        "load_test_position_sigma_mm": settings.load_test_position_sigma_mm,
        "sensitivities": sensitivities,
        "propagated": ("the mechanical model at the run's final coupling temperatures and load-test positions; the "
                       "feedback of the parameters on the friction heat is not in the band"),
        "monte_carlo_check": mc,
        "warnings": warnings,
    }


def _finite(v) -> float | None:
    return float(v) if np.isfinite(v) else None


def _monte_carlo_check(p, cal: Calibration, test: LoadTest, band, samples: int, seed: int) -> dict:
    """The calibration part of the band against a Monte Carlo sample of the parameters."""
    mc_mean, mc_sd, failed = _monte_carlo(p, cal.values, cal.covariance, test.outputs, samples, seed)
    if mc_sd is None:
        mc_mean = mc_sd = np.full(len(band.sigma), np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(band.sigma > 0, mc_sd / band.sigma, np.nan)
    checked = np.isfinite(ratio) & (ratio > 0)
    m = len(test.loads_N)
    return {
        "samples": int(samples), "seed": int(seed),
        "outputs": [f"load_cases[{i}].{key}" for key in OUTPUT_KEYS for i in range(m)],
        "linearised_sigma": [float(s) for s in band.sigma],
        "monte_carlo_sigma": [_finite(s) for s in mc_sd],
        "monte_carlo_mean": [_finite(s) for s in mc_mean],
        "failed_samples": failed,
        "max_abs_log_ratio_sigma": float(np.max(np.abs(np.log(ratio[checked])))) if checked.any() else None,
        "note": (f"calibration part only; the sample standard deviation of {samples} samples has a relative "
                 f"standard error of about {100 / math.sqrt(2 * (samples - 1)):.0f} %"),
    }


def _monte_carlo(p, values, cov, output, samples: int, seed: int):
    """As :func:`monte_carlo_band`, but a sample at which the rig is refused or the model
    fails (e.g. a negative preload drawn from a wide covariance) is counted, not raised."""
    from ballscrew_mechanical import MechanicalModel

    rng = np.random.default_rng(seed)
    xs = rng.multivariate_normal(np.asarray(values, float), np.asarray(cov, float), size=samples)
    ys, failed = [], 0
    for x in xs:
        try:
            y = np.asarray(output(MechanicalModel(p.rig_at(x), p.options)), float)
        except Exception:  # noqa: BLE001 - any refused rig / model failure is a failed sample
            failed += 1
            continue
        if np.all(np.isfinite(y)):
            ys.append(y)
        else:
            failed += 1
    if len(ys) < 2:
        return None, None, failed
    ys = np.array(ys)
    return ys.mean(axis=0), ys.std(axis=0, ddof=1), failed


def _warnings(cal: Calibration, mc: dict, samples: int) -> list[str]:
    """What makes the band not meaningful (the band is then not drawn)."""
    out = []
    for name, v, s in zip(cal.names, cal.values, cal.standard_errors):
        if v != 0 and s / abs(v) > 0.5:
            out.append(f"uncertainty: {name} has a standard error of {100 * s / abs(v):.0f} % of its value; the "
                       "linearised band is not meaningful (the calibration does not determine it: fix it or add data)")
    if mc["failed_samples"]:
        out.append(f"uncertainty: {mc['failed_samples']} of {samples} Monte Carlo samples failed (rig refused or "
                   "model not converged): the covariance reaches outside the model's range")
    r = mc["max_abs_log_ratio_sigma"]
    if r is not None and r > np.log(1.5):
        out.append(f"uncertainty: Monte Carlo and linearised sigma differ by up to a factor {np.exp(r):.2f} "
                   "(non-linear over the covariance, or too few samples)")
    return out
