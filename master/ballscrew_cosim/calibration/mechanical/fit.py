"""Mechanical calibration: rig values fitted to a cold load test by bounded nonlinear least squares.

``calibrate_mechanical_from_file(path)`` reads a ``stage: mechanical`` calibration file
(:mod:`.mechanical_config`), checks that every measured load is inside the model's range at the
rig values (no ball of either nut lifts off), minimises

    sum_i w_i (d_model(F_i, z_i; p) - d_measured_i)^2       [um^2]

with ``scipy.optimize.least_squares`` (trust-region reflective, bounded, forward-difference
Jacobian; the parameters are scaled to 1 + (p - lower) / (upper - lower) so that one relative
difference step fits every parameter) from several starts (the rig values, then seeded uniform
random points), and reports at the best optimum

- the Jacobian (central differences, um per parameter unit), its singular values after scaling
  each column by the parameter value (um per 100 % change), the condition number;
- standard errors from the residual variance s^2 = SSR / (n - p): cov = s^2 (J^T W J)^-1;
- the correlation matrix and a plain statement of which parameters the data cannot separate
  (|correlation| above ``fit.correlation_limit``, the weakest singular direction, relative
  standard errors above 50 %, parameters on a bound).

Outputs in the output folder: ``result.json``, ``fit_table.csv`` (load, measured, model at the rig
and at the calibrated values, residual), ``fit.png`` and ``rig_overlay.yaml`` (every calibrated
value with ``source: calibrated: <data file>, <date>, ...``; ``load_rig(rig, overlay=...)`` reads it).

The model: ``MechanicalModel(rig, options).solve(None, F - F_offset, 0, z, initial_temperature_K=T0)``, cold,
what the rig's displacement sensor reads (:mod:`.mechanical_config`), ``F_offset`` the rig's
``load_test.force_offset_N`` (a parameter like any other). A parameter set at which the model fails
(no convergence, refused geometry) gets residuals of ``FAILED_RESIDUAL_UM`` per point.
"""
from __future__ import annotations

import copy
import datetime
import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from ballscrew_rig import UserInputError
from ballscrew_rig.overlay import write_overlay
from ballscrew_rig.rig import Rig, strip_sources
from ballscrew_rig.rig_checks import check_rig
from ballscrew_rig.safe_yaml import load_yaml_mapping
from ballscrew_rig.units import KELVIN_OFFSET_K
from ballscrew_rig.validation import validate_or_raise
from scipy.optimize import least_squares

from .mechanical_config import (
    STIFFNESS_KEYS,
    FitSettings,
    MechanicalCalibrationFile,
    load_mechanical_calibration,
    read_load_test,
)

FAILED_RESIDUAL_UM = 1.0e3
PROGRESS_POINTS = 200
"""Load tests of this many points show a progress bar per model curve (a solve is ~20 ms)."""
RELATIVE_STEP = 1e-3
"""Central-difference step of the reported Jacobian, relative to the parameter value."""


def _set(plain: dict, key: str, value: float) -> None:
    *path, leaf = key.split(".")
    node = plain
    for part in path:
        node = node[part]
    node[leaf] = float(value)


def _get(plain: dict, key: str) -> float:
    node = plain
    for part in key.split("."):
        node = node[part]
    return float(node)


@dataclass
class MechanicalProblem:
    """A mechanical calibration ready to evaluate."""

    names: list[str]
    targets: dict[str, list[str]]
    plain_rig: dict
    loads_N: np.ndarray            # as the load sensor reads them
    measured_um: np.ndarray
    positions_m: np.ndarray        # test-nut centre per point
    weights: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    options: object                # MechanicalOptions
    initial_K: float = 293.15
    evaluations: int = 0
    where: str = "calibration"
    failures: int = field(default=0)

    @classmethod
    def from_file(cls, cal: MechanicalCalibrationFile) -> MechanicalProblem:
        from ballscrew_mechanical import MechanicalOptions

        raw = load_yaml_mapping(cal.rig_path, "rig")
        plain, _ = strip_sources(raw)
        data = read_load_test(cal.data_path())
        b = [cal.parameters[n] for n in cal.names]
        parked = cal.load_test.nut_position_m
        if parked is None:
            parked = validate_or_raise(Rig, plain, f"calibration '{cal.name}': rig").parking_position_m()
        positions = data["nut_position_m"].fillna(parked).to_numpy()
        return cls(cal.names, {n: cal.targets(n) for n in cal.names}, plain,
                   data["axial_load_N"].to_numpy(), data["displacement_um"].to_numpy(),
                   positions, data["weight"].to_numpy(),
                   np.array([x.lower for x in b]), np.array([x.upper for x in b]),
                   MechanicalOptions(**cal.model_options), cal.load_test.initial_temperature_degC + KELVIN_OFFSET_K,
                   where=f"calibration '{cal.name}'")

    @property
    def rig_values(self) -> np.ndarray:
        return np.array([_get(self.plain_rig, n) for n in self.names])

    def rig_at(self, values: np.ndarray) -> Rig:
        """The rig with ``values``, validated and checked like a rig file (:func:`check_rig`)."""
        plain = copy.deepcopy(self.plain_rig)
        for name, v in zip(self.names, values):
            for key in self.targets[name]:
                _set(plain, key, v)
        where = f"{self.where}: rig with {dict(zip(self.names, map(float, values)))}"
        rig = validate_or_raise(Rig, plain, where)
        check_rig(rig, where)
        return rig

    def results(self, values: np.ndarray, loads_N: np.ndarray | None = None, positions_m: np.ndarray | None = None):
        """Model results (one per load-sensor reading, with its load on the nut) at ``values``."""
        from ballscrew_mechanical import MechanicalModel

        loads = self.loads_N if loads_N is None else loads_N
        pos = self.positions_m if positions_m is None else positions_m
        rig = self.rig_at(values)
        model = MechanicalModel(rig, self.options)
        self.evaluations += 1
        points = zip(loads, pos)
        if len(loads) >= PROGRESS_POINTS:  # a long test takes minutes per curve: show it
            from tqdm import tqdm
            points = tqdm(points, total=len(loads), desc=f"model curve {self.evaluations}", unit="load",
                          file=sys.stderr, leave=False)
        return [model.solve(None, rig.load_test.nut_load_N(F), 0.0, float(z), initial_temperature_K=self.initial_K)
                for F, z in points]

    def curve_um(self, values: np.ndarray) -> np.ndarray:
        """What the rig's displacement sensor reads [um] at every measured point."""
        return np.array([r.sensor_displacement_m * 1e6 for r in self.results(values)])

    def residuals(self, values: np.ndarray) -> np.ndarray:
        """sqrt(w) (model - measured) [um]."""
        try:
            d = self.curve_um(values)
        except Exception:  # noqa: BLE001 - any model failure is an infeasible point
            self.failures += 1
            return np.full(len(self.loads_N), FAILED_RESIDUAL_UM)
        return np.sqrt(self.weights) * (d - self.measured_um)

    def check_range(self, values: np.ndarray, data_path: str = "load test") -> None:
        """Every load inside the model's range: no ball of either nut lifts off at ``values``.

        Raises
        ------
        UserInputError
            Naming the rows (file line numbers) and the lift-off.
        """
        from ballscrew_mechanical.model import ConvergenceError

        from .measured_data import _rows

        bad, text = [], ""
        try:
            results = self.results(values)
        except ConvergenceError as exc:
            raise UserInputError(f"{self.where}: load test '{data_path}': the mechanical model does not converge at "
                                 f"the rig values ({exc}); allowed: loads within the model's range") from None
        for i, r in enumerate(results):
            ic, ni = r.balls.in_contact, r.balls.nut_index
            lost = {name: int(np.sum(~ic[ni == k])) for k, name in ((0, "test nut"), (1, "counter nut"))}
            if any(lost.values()) or r.preload_force_N <= 0:
                bad.append(i)
                if not text:
                    nut = next(n for n, c in lost.items() if c) if any(lost.values()) else "counter nut"
                    text = (f"at {self.loads_N[i]:g} N {lost.get(nut, 0)} balls of the {nut} lift off (spacer force "
                            f"{r.preload_force_N:.0f} N)")
        if bad:
            raise UserInputError(f"{self.where}: load test '{data_path}': column 'axial_load_N' is outside the model's "
                                 f"range in line(s) {_rows(np.array(bad))}: {text} at the rig values; allowed: loads at "
                                 "which every ball of both nuts stays loaded (no lift-off)")


def _to_scaled(p: MechanicalProblem, x: np.ndarray) -> np.ndarray:
    return 1.0 + (x - p.lower) / (p.upper - p.lower)


def _from_scaled(p: MechanicalProblem, u: np.ndarray) -> np.ndarray:
    return p.lower + (np.asarray(u) - 1.0) * (p.upper - p.lower)


def parameter_scale(p: MechanicalProblem, x: np.ndarray) -> np.ndarray:
    """The size of each parameter for relative steps and "per 100 %" figures: |x|, but at least a
    tenth of its bound span (a value near zero, such as a force offset, has no relative size)."""
    return np.maximum(np.abs(x), 0.1 * (p.upper - p.lower))


def jacobian_um(p: MechanicalProblem, x: np.ndarray, step: float = RELATIVE_STEP) -> np.ndarray:
    """Central-difference Jacobian of the weighted residuals [um per parameter unit] (one-sided at a
    bound)."""
    J = np.empty((len(p.loads_N), len(x)))
    scale = parameter_scale(p, x)
    for j in range(len(x)):
        h = step * scale[j]
        hi, lo = min(x[j] + h, p.upper[j]), max(x[j] - h, p.lower[j])
        xp, xm = x.copy(), x.copy()
        xp[j], xm[j] = hi, lo
        J[:, j] = (p.residuals(xp) - p.residuals(xm)) / (hi - lo)
    return J


@dataclass
class Identifiability:
    jacobian: np.ndarray
    singular_values: np.ndarray          # of J scaled by |x| [um per 100 %]
    right_singular_vectors: np.ndarray   # rows: directions (scaled parameters)
    condition_number: float
    covariance: np.ndarray
    standard_errors: np.ndarray
    correlation: np.ndarray
    residual_variance_um2: float
    statement: str
    not_separable: list[tuple[str, str, float]]


def identifiability(p: MechanicalProblem, x: np.ndarray, residuals: np.ndarray, correlation_limit: float = 0.95,
                    J: np.ndarray | None = None) -> Identifiability:
    """Jacobian, singular values, covariance from the residual variance, correlation, statement."""
    J = jacobian_um(p, x) if J is None else J
    n, k = J.shape
    dof = max(n - k, 1)
    s2 = float(residuals @ residuals) / dof
    size = parameter_scale(p, x)
    scaled = J * size[None, :]
    _, sv, vt = np.linalg.svd(scaled, full_matrices=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")
    # covariance in the scaled parameters (columns of comparable size), then back to units
    cov = s2 * np.linalg.pinv(scaled.T @ scaled, rcond=1e-15, hermitian=True) * np.outer(size, size)
    se = np.sqrt(np.clip(np.diag(cov), 0, None))
    # a direction the data do not see (singular value 0, e.g. a test at 0 N only) has no finite
    # variance; the pseudo-inverse would give it none: every parameter in it is undetermined
    null = vt[sv <= 1e-12 * max(sv[0], 1e-300)]
    undetermined = np.any(np.abs(null) > 1e-6, axis=0) if len(null) else np.zeros(k, bool)
    se = np.where(undetermined, np.inf, se)
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    corr = np.where(np.isfinite(corr), corr, 0.0)
    np.fill_diagonal(corr, 1.0)
    names = p.names
    pairs = [(names[i], names[j], float(corr[i, j])) for i in range(k) for j in range(i + 1, k)
             if abs(corr[i, j]) > correlation_limit]
    lines = [f"{n} points, {k} parameters; singular values of the scaled Jacobian (um per 100 % change): "
             + ", ".join(f"{v:.3g}" for v in sv) + f"; condition number {cond:.3g}."]
    if pairs:
        for a, b, c in pairs:
            lines.append(f"The data cannot separate {a} from {b} (correlation {c:+.3f}): they move the curve alike, "
                         "only a combination of the two is determined.")
    else:
        lines.append(f"No pair of parameters is correlated above {correlation_limit:g}.")
    v = vt[-1]
    weak = [f"{names[i]} ({v[i]:+.2f})" for i in np.argsort(-np.abs(v)) if abs(v[i]) > 0.3]
    lines.append(f"Weakest direction (singular value {sv[-1]:.3g} um per 100 %): " + ", ".join(weak) + ".")
    for i in range(k):
        rel = se[i] / size[i]
        if not np.isfinite(rel):
            lines.append(f"{names[i]} is not determined by these data at all (the curve does not change with it): "
                         "no standard error.")
        elif rel > 0.5:
            lines.append(f"{names[i]} is not determined by these data (standard error {100 * rel:.0f} % of its "
                         "size).")
        span = p.upper[i] - p.lower[i]
        if min(x[i] - p.lower[i], p.upper[i] - x[i]) < 1e-6 * span:
            lines.append(f"{names[i]} ends on a bound ({x[i]:.6g}): its standard error assumes an unbounded "
                         "optimum; widen the bound or fix the value.")
    return Identifiability(J, sv, vt, cond, cov, se, corr, s2, " ".join(lines), pairs)


@dataclass
class FitResult:
    values: np.ndarray
    cost_um2: float                  # 0.5 sum r^2 (scipy's cost) at the best start
    residuals_um: np.ndarray
    starts: list[dict]
    evaluations: int
    ident: Identifiability


def fit(p: MechanicalProblem, settings: FitSettings, *, log: Callable[[str], None] = print, x_scale=1.0) -> FitResult:
    """Multi-start bounded least squares (``settings``: the file's ``fit`` section); the first start is
    the rig value (clipped to the bounds)."""
    tolerance = settings.tolerance
    rng = np.random.default_rng(settings.seed)
    x_rig = np.clip(p.rig_values, p.lower, p.upper)
    x0s = [x_rig] + [p.lower + rng.random(len(x_rig)) * (p.upper - p.lower) for _ in range(settings.starts - 1)]
    best, runs = None, []
    for i, x0 in enumerate(x0s):
        before = p.evaluations
        res = least_squares(lambda u: p.residuals(_from_scaled(p, u)), _to_scaled(p, x0), bounds=(1.0, 2.0),
                            method="trf", diff_step=RELATIVE_STEP, x_scale=x_scale, ftol=tolerance, xtol=tolerance,
                            gtol=tolerance, max_nfev=settings.max_evaluations)
        x = _from_scaled(p, res.x)
        runs.append({"start": {n: float(v) for n, v in zip(p.names, x0)}, "end": {n: float(v) for n, v in zip(p.names, x)},
                     "cost_um2": float(res.cost), "evaluations": p.evaluations - before, "status": int(res.status),
                     "message": str(res.message)})
        log(f"start {i + 1}/{len(x0s)}: cost {res.cost:.6g} um^2 after {p.evaluations - before} model curves "
            f"({res.message})")
        if best is None or res.cost < best[1].cost:
            best = (x, res)
    x, res = best
    ident = identifiability(p, x, res.fun, settings.correlation_limit)
    return FitResult(x, float(res.cost), res.fun, runs, p.evaluations, ident)


def calibrate_mechanical(cal: MechanicalCalibrationFile, out_dir: Path | None = None, report_outputs: bool = True,
                         log: Callable[[str], None] = print) -> dict:
    """Run one mechanical calibration stage (module docstring)."""
    t0 = time.perf_counter()
    out = Path(out_dir) if out_dir is not None else cal.output_path()
    out.mkdir(parents=True, exist_ok=True)
    p = MechanicalProblem.from_file(cal)
    x_rig = p.rig_values
    p.check_range(x_rig, str(cal.data_path()))
    sensor = p.rig_at(x_rig).displacement_sensor.mount
    positions = ", ".join(f"{z * 1000:.1f}" for z in np.unique(p.positions_m))
    log(f"mechanical calibration '{cal.name}': {len(p.names)} parameters {p.names}, {len(p.loads_N)} load points, "
        f"{cal.fit.starts} starts; the model reads the rig's displacement sensor (mount {sensor}), cold, test nut "
        f"at {positions} mm")
    held = held_values(cal, p)
    log("held at the rig's values: " + "; ".join(f"{k} = {v['value']:.6g} ({v['source']})" for k, v in held.items()))
    f = fit(p, cal.fit, log=log)
    id_ = f.ident
    log(id_.statement)
    today = datetime.date.today().isoformat()
    result = {
        "name": cal.name, "stage": "mechanical", "sensor": sensor, "data": cal.data_path().name,
        "data_sha256": file_sha256(cal.data_path()), "rig": cal.rig_path.name, "rig_sha256": file_sha256(cal.rig_path),
        "nut_positions_m": sorted({float(z) for z in p.positions_m}),
        "held_at_rig_values": held,
        "date": today, "parameters": p.names, "load_points": len(p.loads_N),
        "rig_values": {n: float(v) for n, v in zip(p.names, x_rig)},
        "calibrated_values": {n: float(v) for n, v in zip(p.names, f.values)},
        "standard_errors": {n: _finite_or_none(v) for n, v in zip(p.names, id_.standard_errors)},
        "targets": p.targets, "cost_final": f.cost_um2,
        "rms_residual_um": float(np.sqrt(np.mean(f.residuals_um ** 2))),
        "residual_variance_um2": id_.residual_variance_um2,
        "singular_values_um_per_100pct": [float(v) for v in id_.singular_values],
        "condition_number": _finite_or_none(id_.condition_number),
        "correlation": [[float(c) for c in row] for row in id_.correlation],
        "jacobian_um_per_unit": [[float(c) for c in row] for row in id_.jacobian],
        "not_separable": [{"a": a, "b": b, "correlation": c} for a, b, c in id_.not_separable],
        "identifiability": id_.statement, "starts": f.starts, "evaluations": f.evaluations,
        "failed_evaluations": p.failures,
    }
    if report_outputs:
        result.update(write_outputs(cal, p, f, out, today=today))
    result["wall_s"] = time.perf_counter() - t0
    # the file names its own folder's files by name, so the folder can move (it ships in scenarios/)
    on_disk = {k: (Path(v).name if k in ("fit_table", "rig_overlay") else [Path(x).name for x in v] if k == "plots"
                   else v) for k, v in result.items()}
    (out / "result.json").write_text(json.dumps(on_disk, indent=2, allow_nan=False), encoding="utf-8")
    result["result_json"] = str(out / "result.json")
    return result


def held_values(cal: MechanicalCalibrationFile, p: MechanicalProblem) -> dict[str, dict]:
    """The stiffness-like rig values (:data:`STIFFNESS_KEYS`) this calibration does not fit, with
    their rig value and source: what the fitted values are conditional on."""
    from ballscrew_rig.rig import load_rig

    fitted = {key for name in p.names for key in p.targets[name]}
    sources = load_rig(cal.rig_path).sources
    return {k: {"value": _get(p.plain_rig, k), "source": sources.get(k, "")} for k in STIFFNESS_KEYS
            if k not in fitted}


def _finite_or_none(value: float) -> float | None:
    """A number for result.json: JSON has no infinity (an undetermined standard error is null)."""
    return float(value) if np.isfinite(value) else None


def file_sha256(path: Path) -> str:
    """SHA-256 of a file's bytes (hex): ties a calibration result to its rig file and load test."""
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def write_outputs(cal: MechanicalCalibrationFile, p: MechanicalProblem, f: FitResult, out: Path, *,
                  today: str) -> dict:
    """Fit table (CSV), rig overlay (YAML, sources dated ``today``) and plot of the rig and fitted curves."""
    data_name = cal.data_path().name
    sensor = p.rig_at(f.values).displacement_sensor.mount
    rig_curve, cal_curve = p.curve_um(p.rig_values), p.curve_um(f.values)
    table = pd.DataFrame({"axial_load_N": p.loads_N, "nut_position_m": p.positions_m, "weight": p.weights,
                          "measured_um": p.measured_um, "model_rig_um": rig_curve, "model_calibrated_um": cal_curve,
                          "residual_um": cal_curve - p.measured_um})
    table.to_csv(out / "fit_table.csv", index=False)
    values = {}
    for name, v, se in zip(p.names, f.values, f.ident.standard_errors):
        for key in p.targets[name]:
            values[key] = {"value": float(v), "source": f"calibrated: {data_name}, {today}, 1 sigma {se:.4g} "
                                                           f"(calibration {cal.name}, parameter {name})"}
    overlay = write_overlay(out / "rig_overlay.yaml", values,
                            {"rig": cal.rig, "data": data_name, "date": today, "calibration": cal.name},
                            header="Rig overlay written by `ballscrew calibrate` (stage: mechanical).\n"
                                   "Use: ballscrew_rig.load_rig(rig_file, overlay='rig_overlay.yaml').")
    plot = out / "fit.png"
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(6, 4))
        o = np.argsort(p.loads_N)
        ax.plot(p.loads_N[o], p.measured_um[o], "ko", label="measured")
        ax.plot(p.loads_N[o], rig_curve[o], "--", label="model, rig values")
        ax.plot(p.loads_N[o], cal_curve[o], "-", label="model, calibrated")
        ax.set_xlabel("axial load [N]")
        ax.set_ylabel(f"sensor reading ({sensor}) [um]")
        ax.legend()
        ax.grid(True, alpha=0.3)
        fig.tight_layout()
        fig.savefig(plot, dpi=100)
        plt.close(fig)
    except ImportError:  # pragma: no cover
        plot = None
    return {"fit_table": str(out / "fit_table.csv"), "rig_overlay": str(overlay), "plots": [str(plot)] if plot else []}


def calibrate_mechanical_from_file(path: Path, out_dir: Path | None = None, log: Callable[[str], None] = print) -> dict:
    """``ballscrew calibrate FILE`` for a ``stage: mechanical`` file."""
    return calibrate_mechanical(load_mechanical_calibration(path), out_dir=out_dir, log=log)


def twin_load_test(path: Path | str, rig_path: Path | str, values: dict[str, float], loads_N, *,
                   noise_um: float = 0.02, seed: int = 0, model_options: dict | None = None,
                   initial_temperature_degC: float = 20.0) -> Path:
    """Write a twin-experiment load test: the model at known rig ``values`` (dotted key -> value; set
    as given, so name both nuts' contact angle / conformity) plus Gaussian noise [um]."""
    from ballscrew_mechanical import MechanicalOptions

    plain, _ = strip_sources(load_yaml_mapping(Path(rig_path), "rig"))
    names = list(values)
    loads = np.asarray(loads_N, float)
    parked = validate_or_raise(Rig, plain, f"rig '{rig_path}'").parking_position_m()
    p = MechanicalProblem(names, {n: [n] for n in names}, plain, loads, np.zeros(len(loads)),
                          np.full(len(loads), parked), np.ones(len(loads)), np.zeros(len(names)), np.ones(len(names)),
                          MechanicalOptions(**(model_options or {})), initial_temperature_degC + KELVIN_OFFSET_K)
    d = p.curve_um(np.array([values[n] for n in names]))
    d = d + np.random.default_rng(seed).normal(0.0, noise_um, len(d))
    pd.DataFrame({"axial_load_N": loads, "displacement_um": np.round(d, 5)}).to_csv(path, index=False)
    return Path(path)


# ---------------------------------------------------------------------------------------------------
# Propagation of the calibration covariance to model outputs (for `ballscrew run` bands, issue 12)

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
