"""The prediction band of a run's load cases (``run --calibration-result`` or the scenario's
``uncertainty.calibration_result``).

Each load case's cold and warm displacement and preload get a +/- k sigma band (k = ``SIGMA``),
linearised, from four independent sources:

- the calibrated parameters: their covariance ``diag(se) corr diag(se)`` from result.json,
  through central differences of the mechanical model (checked against a small Monte Carlo sample);
- the nut temperatures and the spindle temperatures of the warm state, each shifted uniformly by
  its ``uncertainty.*_temperature_sigma_K`` (the warm displacement follows the local nut-minus-
  spindle difference, thesis §6.5);
- where the load test stood: the nut position shifted by ``uncertainty.load_test_position_sigma_mm``.

The mechanical model alone is propagated, in-process, at the run's final coupling temperatures
(mapped once to element temperatures) and the run's load-test positions. The feedback of the
parameters on the friction heat is not in the band. The scenario's rig must be the calibration's
(file hash) and carry the calibrated values (``rig_overlay``); both are checked before the run.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from ballscrew_rig import UserInputError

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


@dataclass
class Calibration:
    path: Path
    names: list[str]
    targets: dict[str, list[str]]
    values: np.ndarray
    standard_errors: np.ndarray
    correlation: np.ndarray
    rig_sha256: str | None = None

    @property
    def covariance(self) -> np.ndarray:
        return np.outer(self.standard_errors, self.standard_errors) * self.correlation


def load_calibration_result(path: Path | str) -> Calibration:
    """Read and check the result.json of a ``stage: mechanical`` calibration (one
    :class:`UserInputError` naming the key, the value and what is allowed)."""
    from .calibration.result_file import read_calibration_result

    return read_calibration_result(Path(path))


def check_rig_carries_calibration(rig, cal: Calibration, where: str = "scenario", rig_path: Path | None = None) -> None:
    """The run's rig is the calibration's rig file (SHA-256, when both are known) and has the
    calibrated values for every target key (relative 1e-9)."""
    from .calibration.mechanical_fit import _get as get_value
    from .calibration.mechanical_fit import file_sha256

    if cal.rig_sha256 is not None and rig_path is not None and file_sha256(rig_path) != cal.rig_sha256:
        raise UserInputError(f"{where}: calibration result '{cal.path}' was fitted on another rig file than "
                             f"'{rig_path}' (rig_sha256 differs); allowed: a calibration of this rig file")
    plain = rig.model_dump(mode="json", by_alias=True)
    for name, v in zip(cal.names, cal.values):
        for key in cal.targets[name]:
            try:
                have = get_value(plain, key)
            except (KeyError, TypeError):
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


def prediction_bands(scenario, result, coupling_nodes: dict, cal: Calibration, *, sigma: float = SIGMA,
                     samples: int = MONTE_CARLO_SAMPLES, seed: int = MONTE_CARLO_SEED) -> dict:
    """The bands of every load case and the ``uncertainty`` block of summary.json.

    Returns
    -------
    dict
        ``{"load_cases": [{<key>_band: [lo, hi], <key>_sigma: s, <key>_sigma_parts: {...}}],
        "uncertainty": {...}, "warnings": [...]}``
    """
    from ballscrew_mechanical import MechanicalModel, MechanicalOptions

    from .calibration.mechanical_fit import MechanicalProblem, propagate_band
    from .coupling.master import mechanics_speed_rad_s
    from .coupling.scenario_inputs import mechanical_options, mechanical_rig

    settings = scenario.uncertainty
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
    cov = cal.covariance
    band = propagate_band(p, cal.values, cov, test.outputs)
    calibrated = MechanicalModel(p.rig_at(cal.values), options)
    m = len(test.loads_N)
    warm_rows = np.zeros(4 * m, bool)
    warm_rows[m:2 * m] = warm_rows[3 * m:] = True
    g_nut = _temperature_sensitivity(calibrated, test, ("nut", "counternut")) * warm_rows
    g_spindle = _temperature_sensitivity(calibrated, test, ("spindle",)) * warm_rows
    g_position = _position_sensitivity(calibrated, test, rig.nut_center_range_m())
    parts = {"calibration": np.diag(band.covariance),
             "nut_temperature": (settings.nut_temperature_sigma_K * g_nut) ** 2,
             "spindle_temperature": (settings.spindle_temperature_sigma_K * g_spindle) ** 2,
             "load_test_position": (settings.load_test_position_sigma_mm / 1000.0 * g_position) ** 2}
    total = np.sqrt(np.clip(sum(parts.values()), 0, None))
    lo, hi = band.mean - sigma * total, band.mean + sigma * total
    mc = _monte_carlo_check(p, cal, test, band, samples, seed)
    warnings = _warnings(cal, mc, samples)
    cases = []
    for i in range(m):
        case = {}
        for k, key in enumerate(OUTPUT_KEYS):
            j = k * m + i
            case[f"{key}_band"] = [float(lo[j]), float(hi[j])]
            case[f"{key}_sigma"] = float(total[j])
            case[f"{key}_sigma_parts"] = {s: float(np.sqrt(parts[s][j])) for s in SOURCES}
            case[f"{key}_band_center"] = float(band.mean[j])
        cases.append(case)
    widths = [c["displacement_warm_um_band"][1] - c["displacement_warm_um_band"][0] for c in cases]
    uncertainty = {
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
        "sensitivities": {"displacement_warm_um_per_K_nut": [float(v) for v in g_nut[m:2 * m]],
                          "displacement_warm_um_per_K_spindle": [float(v) for v in g_spindle[m:2 * m]],
                          "displacement_warm_um_per_mm": [float(v) / 1000.0 for v in g_position[m:2 * m]]},
        "propagated": ("the mechanical model at the run's final coupling temperatures and load-test positions; the "
                       "feedback of the parameters on the friction heat is not in the band"),
        "monte_carlo_check": mc,
        "warnings": warnings,
    }
    return {"load_cases": cases, "uncertainty": uncertainty, "warnings": warnings}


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
    """As ``mechanical_fit.monte_carlo_band``, but a sample at which the rig is refused or the model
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
