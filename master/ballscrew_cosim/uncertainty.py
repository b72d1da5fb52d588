"""Prediction bands of a run from a mechanical calibration's covariance (issue 12).

``ballscrew run SCENARIO --calibration-result result.json``: after the run, the cold and warm
displacement and preload of every load case get a +/- k sigma band (k = ``SIGMA``), propagated
linearly from the parameter covariance of the calibration (``cov = diag(se) corr diag(se)`` from
``standard_errors`` and ``correlation`` of result.json) by
:func:`~ballscrew_cosim.calibration.mechanical_fit.propagate_band`, and checked against a small
Monte Carlo sample (as :func:`~ballscrew_cosim.calibration.mechanical_fit.monte_carlo_band`, with
failed samples counted: a wide covariance draws negative preloads).

What is propagated: the mechanical model alone, in-process, at the run's final coupling
temperatures (mapped once to element temperatures with the run's rig; the calibrated parameters --
preload, contact angle, conformity, spacer stiffness -- do not move the elements) and the run's nut
positions (cold: the start of the cycle, warm: the end). The temperatures themselves are held
fixed: the thermal model's uncertainty and the feedback of the parameters on the friction heat are
not in the band.

The scenario's rig must carry the calibrated values (``rig_overlay:`` the calibration's
rig_overlay.yaml), else the band would be centred on other values than the run's; this is checked
before the run.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from ballscrew_rig import UserInputError

SIGMA = 2.0
MONTE_CARLO_SAMPLES = 20
MONTE_CARLO_SEED = 0
OUTPUT_KEYS = ("displacement_cold_um", "displacement_warm_um", "preload_cold_N", "preload_warm_N")


@dataclass
class Calibration:
    path: Path
    names: list[str]
    targets: dict[str, list[str]]
    values: np.ndarray
    standard_errors: np.ndarray
    correlation: np.ndarray

    @property
    def covariance(self) -> np.ndarray:
        return np.outer(self.standard_errors, self.standard_errors) * self.correlation


def load_calibration_result(path: Path | str) -> Calibration:
    """Read the result.json of a ``stage: mechanical`` calibration (one :class:`UserInputError` per mistake)."""
    path = Path(path)
    where = f"calibration result '{path}'"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise UserInputError(f"{where} does not exist; allowed: the result.json of `ballscrew calibrate` "
                             "(stage: mechanical)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UserInputError(f"{where} is not readable JSON ({exc}); allowed: the result.json of "
                             "`ballscrew calibrate` (stage: mechanical)") from None
    if not isinstance(data, dict) or data.get("stage") != "mechanical":
        stage = data.get("stage") if isinstance(data, dict) else None
        raise UserInputError(f"{where}: key 'stage' is {stage!r}; allowed: 'mechanical' (a thermal calibration has "
                             "no parameter covariance)")
    for key in ("parameters", "calibrated_values", "standard_errors", "correlation"):
        if key not in data:
            raise UserInputError(f"{where}: key '{key}' is missing; allowed: the result.json of `ballscrew calibrate`")
    names = list(data["parameters"])
    try:
        values = np.array([float(data["calibrated_values"][n]) for n in names])
        se = np.array([float(data["standard_errors"][n]) for n in names])
        corr = np.array(data["correlation"], dtype=float)
    except (KeyError, TypeError, ValueError) as exc:
        raise UserInputError(f"{where}: values, standard errors or correlation do not match 'parameters' "
                             f"({exc}); allowed: the result.json of `ballscrew calibrate`") from None
    if corr.shape != (len(names), len(names)) or not (np.all(np.isfinite(values)) and np.all(np.isfinite(se))
                                                      and np.all(np.isfinite(corr))):
        raise UserInputError(f"{where}: correlation of shape {corr.shape} for {len(names)} parameters, or a "
                             "non-finite value / standard error; allowed: finite numbers, an n x n correlation")
    targets = {n: list(data.get("targets", {}).get(n, [n])) for n in names}
    return Calibration(path, names, targets, values, se, corr)


def check_rig_carries_calibration(rig, cal: Calibration, where: str = "scenario") -> None:
    """The run's rig has the calibrated values for every target key (relative 1e-9)."""
    from .calibration.mechanical_fit import _get

    plain = rig_plain(rig)
    for name, v in zip(cal.names, cal.values):
        for key in cal.targets[name]:
            try:
                have = _get(plain, key)
            except (KeyError, TypeError):
                raise UserInputError(f"{where}: calibration result '{cal.path}' names rig key '{key}', which the "
                                     "scenario's rig does not have; allowed: a calibration of this rig") from None
            if not np.isclose(have, v, rtol=1e-9, atol=0.0):
                raise UserInputError(
                    f"{where}: the rig has {key} = {have:.10g}, the calibration result '{cal.path}' {v:.10g}; the band "
                    "would not be about the values the run uses. allowed: a scenario whose rig carries the calibrated "
                    f"values (key rig_overlay: {cal.path.parent / 'rig_overlay.yaml'}) and no mechanics.preload_N")


def rig_plain(rig) -> dict:
    return rig.model_dump(mode="json", by_alias=True)


def band_outputs(element_temperatures_K: dict, loads_N, cold_position_m: float, warm_position_m: float,
                 speed_rad_s: float, initial_temperature_K: float):
    """Output function for propagate_band: [d_cold..., d_warm..., F_cold..., F_warm...] (um, N)."""
    loads = [float(F) for F in loads_N]
    cold_T = {k: initial_temperature_K for k in element_temperatures_K}

    def output(model) -> np.ndarray:
        cold = [model.solve_element_temperatures(cold_T, F, speed_rad_s, cold_position_m,
                                                 initial_temperature_K=initial_temperature_K) for F in loads]
        warm = [model.solve_element_temperatures(element_temperatures_K, F, speed_rad_s, warm_position_m,
                                                 initial_temperature_K=initial_temperature_K) for F in loads]
        return np.array([r.displacement_m * 1e6 for r in cold] + [r.displacement_m * 1e6 for r in warm]
                        + [r.preload_force_N for r in cold] + [r.preload_force_N for r in warm])

    return output


def prediction_bands(scenario, result, coupling_nodes: dict, cal: Calibration, *, sigma: float = SIGMA,
                     samples: int = MONTE_CARLO_SAMPLES, seed: int = MONTE_CARLO_SEED) -> dict:
    """The bands of every load case and the ``uncertainty`` block of summary.json.

    Returns
    -------
    dict
        ``{"load_cases": [{<key>_band: [lo, hi], <key>_sigma: s} per load case], "uncertainty": {...}}``
    """
    from ballscrew_mechanical import MechanicalModel, MechanicalOptions

    from .calibration.mechanical_fit import MechanicalProblem, propagate_band
    from .coupling.master import mechanics_speed_rad_s
    from .coupling.sides import mechanical_options, mechanical_rig

    rig = mechanical_rig(scenario)
    options = MechanicalOptions(**mechanical_options(scenario))
    speed = mechanics_speed_rad_s(scenario)
    T0 = scenario.initial_temperature_K
    loads = [lc.axial_load_N for lc in result.load_cases]
    cold_z = warm_z = result.load_case_nut_position_m  # cold and warm load cases at one position (issue 11)
    # element temperatures of the final state, mapped once with the run's rig and coupling nodes
    full = MechanicalModel(rig, options, {k: np.asarray(v, float) for k, v in coupling_nodes.items()})
    temps = {k: np.asarray(v, float) for k, v in result.final_coupling_temperatures.items()}
    element_T = full.solve(temps, 0.0, speed, warm_z, initial_temperature_K=T0).element_temperatures_K
    n = len(cal.names)
    p = MechanicalProblem(cal.names, cal.targets, rig_plain(rig), np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0),
                          np.zeros(n), np.ones(n), options, T0, where="uncertainty")
    out = band_outputs(element_T, loads, cold_z, warm_z, speed, T0)
    cov = cal.covariance
    band = propagate_band(p, cal.values, cov, out)
    lo, hi = band.bounds(sigma)
    mc_mean, mc_sd, failed = _monte_carlo(p, cal.values, cov, out, samples, seed)
    m = len(loads)
    cases = []
    for i in range(m):
        case = {}
        for k, key in enumerate(OUTPUT_KEYS):
            j = k * m + i
            case[f"{key}_band"] = [float(lo[j]), float(hi[j])]
            case[f"{key}_sigma"] = float(band.sigma[j])
            case[f"{key}_band_center"] = float(band.mean[j])
        cases.append(case)
    if mc_sd is None:
        mc_mean = mc_sd = np.full(len(band.sigma), np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(band.sigma > 0, mc_sd / band.sigma, np.nan)
    checked = np.isfinite(ratio) & (ratio > 0)
    uncertainty = {
        "sigma": float(sigma),
        "method": "linearised",
        "calibration_result": str(cal.path),
        "parameters": {name: {"value": float(v), "standard_error": float(s), "targets": cal.targets[name]}
                       for name, v, s in zip(cal.names, cal.values, cal.standard_errors)},
        "correlation": [[float(c) for c in row] for row in cal.correlation],
        "propagated": ("mechanical model at the run's final coupling temperatures (held fixed) and nut positions; "
                       "thermal-model uncertainty not included"),
        "monte_carlo_check": {
            "samples": int(samples), "seed": int(seed),
            "outputs": [f"load_cases[{i}].{key}" for key in OUTPUT_KEYS for i in range(m)],
            "linearised_sigma": [float(s) for s in band.sigma],
            "monte_carlo_sigma": [_finite(s) for s in mc_sd],
            "monte_carlo_mean": [_finite(s) for s in mc_mean],
            "failed_samples": failed,
            "max_abs_log_ratio_sigma": float(np.max(np.abs(np.log(ratio[checked])))) if checked.any() else None,
            "note": (f"sample standard deviation of {samples} samples has a relative standard error of about "
                     f"{100 / np.sqrt(2 * (samples - 1)):.0f} %"),
        },
    }
    warnings = _warnings(cal, uncertainty["monte_carlo_check"], samples)
    uncertainty["warnings"] = warnings
    return {"load_cases": cases, "uncertainty": uncertainty, "warnings": warnings}


def _finite(v) -> float | None:
    return float(v) if np.isfinite(v) else None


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
