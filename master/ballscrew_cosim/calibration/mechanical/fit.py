"""The mechanical least squares: rig values fitted to a cold load test, and what the data determine.

Minimises ``sum_i w_i (d_model(F_i, z_i; p) - d_measured_i)^2`` [um^2] with
``scipy.optimize.least_squares`` (trust-region reflective, bounded; the parameters scaled to
1 + (p - lower) / (upper - lower)) from several starts (the rig values, then seeded random points).
At the best optimum: the Jacobian, its singular values (um per 100 % change), standard errors from
s^2 = SSR / (n - p), the correlation matrix and a plain statement of what the data cannot separate.
The model is what the rig's displacement sensor reads, cold (:mod:`.config`); a parameter set at
which it fails gets residuals of ``FAILED_RESIDUAL_UM`` per point.
"""
from __future__ import annotations

import copy
import sys
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from ballscrew_rig import UserInputError
from ballscrew_rig.overlay import get_value, set_value
from ballscrew_rig.rig import Rig, strip_sources
from ballscrew_rig.rig_checks import check_rig
from ballscrew_rig.safe_yaml import load_yaml_mapping
from ballscrew_rig.units import KELVIN_OFFSET_K
from ballscrew_rig.validation import validate_or_raise
from scipy.optimize import least_squares

from ..measured_data import _rows
from .config import FitSettings, MechanicalCalibrationFile, read_load_test

FAILED_RESIDUAL_UM = 1.0e3
PROGRESS_POINTS = 200
"""Load tests of this many points show a progress bar per model curve (a solve is ~20 ms)."""
RELATIVE_STEP = 1e-3
"""Central-difference step of the reported Jacobian, relative to the parameter value."""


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
        return np.array([float(get_value(self.plain_rig, n)) for n in self.names])

    def rig_at(self, values: np.ndarray) -> Rig:
        """The rig with ``values``, validated and checked like a rig file (:func:`check_rig`)."""
        plain = copy.deepcopy(self.plain_rig)
        for name, v in zip(self.names, values):
            for key in self.targets[name]:
                set_value(plain, key, float(v))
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
        from ballscrew_mechanical import ConvergenceError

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
