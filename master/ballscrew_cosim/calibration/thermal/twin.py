"""Twin experiment: "measured" logs made by the model with known parameters, then recovered."""
from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from ballscrew_rig.units import KELVIN_OFFSET_K
from ballscrew_rig.vocabulary import SENSOR_NAMES

from ..measured_data import write_log
from .config import CalibrationFile, cycle_of, load_calibration, targets
from .indices import mspe_weights
from .models import ExperimentCase, cached_rig, make_model, simulated_torque

if TYPE_CHECKING:
    from .calibrate import Problem

DEFAULT_NOISE_K = 0.1
DEFAULT_DRIFT_K = 0.3
DEFAULT_OFFSET_K = 0.3


@dataclass(frozen=True)
class TwinDisturbance:
    """What a twin log adds to the model's temperatures (:func:`make_twin_logs`), and how it is sampled.

    Attributes
    ----------
    noise_K
        Standard deviation of the white noise on every sample [K].
    drift_K
        Ambient drift at the end of the test, linear from 0 at t = 0, on every sensor [K].
    offset_K
        Half-width of the uniform constant offset per sensor [K].
    sample_s
        Log sample interval [s].
    seed
        Seed of the random generator (PCG64) of the noise and the offsets.
    """

    noise_K: float = DEFAULT_NOISE_K
    drift_K: float = DEFAULT_DRIFT_K
    offset_K: float = DEFAULT_OFFSET_K
    sample_s: float = 12.0
    seed: int = 1


def truth_values(cal: CalibrationFile, truth_set: str = "calibrated") -> np.ndarray:
    """Search values of the rig's ``truth_set`` (default: the thesis' calibrated Tables 6, 7)."""
    ps = getattr(cal.rig_data.thermal_parameters, truth_set)
    return np.array([getattr(ps, targets(n)[0]) for n in cal.names])


def simulate_all_sensors(cal: CalibrationFile, values: np.ndarray, experiment, ambient_degC: float,
                         duration_s: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """T1..T18 [degC] of one experiment for search values, at every increment from t = 0."""
    from ballscrew_rig import ThermalParameterSet

    rig = cached_rig(str(cal.rig_path))
    params = ThermalParameterSet(**cal.full_parameters(values))
    t0 = ambient_degC + KELVIN_OFFSET_K
    model = make_model(cal.model, rig, params, experiment.time_increment_s, t0)
    torque = simulated_torque(cal.friction_torque_Nm(experiment))
    frame = model.simulate(cycle_of(cal, experiment), duration_s, torque, t0, experiment.time_increment_s)
    t = frame["time_s"].to_numpy(dtype=float)
    return t, {s: frame[s].to_numpy(dtype=float) - KELVIN_OFFSET_K for s in SENSOR_NAMES}


def make_twin_logs(cal: CalibrationFile, values: np.ndarray, out_dir: Path, *, duration_s: float = 10800.0,
                   ambient_degC: float = 20.0, disturbance: TwinDisturbance = TwinDisturbance()) -> dict[str, Path]:
    """Write one twin log per experiment of ``cal`` (file name ``twin_<experiment>.csv``), the model
    at search values ``values`` from ``ambient_degC`` for ``duration_s`` [s] plus ``disturbance``.

    Returns
    -------
    dict
        Experiment name -> log path.

    Notes
    -----
    The logs are the model's sensor temperatures for the true parameters plus three disturbances a
    real PT100 log has: white noise (default 0.1 K), a slow ambient drift that the model does not see
    (default +0.3 K linear over the test, added to every sensor: the room warming; the thesis blames
    such changes for the poor R^2 of T13/T14) and constant sensor offsets (default up to +/-0.3 K, which
    the §3.2 post-processing removes). The truth is simulated at the calibration's own increments and
    written at ``sample_s``.

    Identifiability (:func:`identifiability`): the Jacobian J of the sensor temperatures with respect
    to the logarithm of each search parameter, at the truth, by central differences, weighted by the
    noise (1/sigma). Its singular values say how many parameter combinations the data determine;
    the Gauss-Newton covariance (J^T J)^-1 gives each parameter's standard error from noise alone,
    and the linearised least-squares response to the drift gives each parameter's bias from the
    drift. The stated recovery tolerance per parameter is |bias| + 3 standard errors, and at least 2 %.
    """
    d = disturbance
    rng = np.random.Generator(np.random.PCG64(d.seed))
    paths = {}
    for e in cal.experiments:
        t_model, temps = simulate_all_sensors(cal, values, e, ambient_degC, duration_s)
        t = np.arange(0.0, duration_s + 1e-9, d.sample_s)
        drift = d.drift_K * t / duration_s
        columns = {}
        for s in SENSOR_NAMES:
            clean = np.interp(t, t_model, temps[s])
            offset = rng.uniform(-d.offset_K, d.offset_K)
            columns[s] = clean + drift + offset + rng.normal(0.0, d.noise_K, t.size)
        paths[e.name] = write_log(Path(out_dir) / f"twin_{e.name}.csv", t, columns)
    return paths


def with_logs(cal: CalibrationFile, logs: dict[str, Path], **updates) -> CalibrationFile:
    """A copy of ``cal`` that reads ``logs`` (absolute paths) and has ``updates`` applied."""
    data = cal.model_dump()
    data.update(updates)
    for e in data["experiments"]:
        e["log"] = str(Path(logs[e["name"]]).resolve())
    new = CalibrationFile.model_validate(data)
    new._base_dir = cal.base_dir
    return new


def _case_series(cal: CalibrationFile, case: ExperimentCase, values: np.ndarray) -> np.ndarray:
    from .models import simulate_case

    return simulate_case(case, cal.full_parameters(values))


def identifiability(problem: Problem, values: np.ndarray, *, noise_K: float = DEFAULT_NOISE_K,
                    rel_step: float = 0.02, drift: list[np.ndarray] | None = None, offset_samples: int = 1) -> dict:
    """Sensitivity of the sensor temperatures of ``problem`` (its calibration, experiments and measured
    targets [degC]) to the parameters at ``values``; see the Notes of :func:`make_twin_logs`.

    Returns
    -------
    dict
        ``singular_values`` of the MSPE-weighted sensitivity J ybar / (y sigma) (descending; J = dT/d ln p),
        ``right_singular_vectors`` (rows = parameters), ``standard_error_rel`` (1-sigma from white
        noise and from the §3.2 start offsets, relative), ``drift_bias_rel`` (linearised relative
        bias caused by ``drift``, or 0), ``tolerance_rel`` (|bias| + 3 sigma, at least 2 %),
        ``condition_number``, ``cost_curvature_per_lnp2`` (diagonal of the Gauss-Newton matrix of
        the cost, per sample).
    """
    cal, cases, targets_degC = problem.cal, problem.cases, problem.targets
    names = cal.names
    base = [_case_series(cal, c, values) for c in cases]
    cols = []
    for k in range(len(names)):
        up, down = values.copy(), values.copy()
        up[k] *= 1.0 + rel_step
        down[k] /= 1.0 + rel_step
        d = [(_case_series(cal, c, up) - _case_series(cal, c, down)) / (2.0 * np.log1p(rel_step)) for c in cases]
        cols.append(np.concatenate([x.ravel() for x in d]))
    J = np.column_stack(cols)                                  # d T / d ln p [K]
    y = np.concatenate([t.ravel() for t in targets_degC])
    w = mspe_weights(y)                                        # the MSPE weights of Eq. 50 (y in K)
    A = J.T @ (w[:, None] * J)                                 # Gauss-Newton matrix of the cost
    A_inv = np.linalg.inv(A)
    # white noise sigma on every sample: sandwich covariance of the weighted least-squares estimate
    cov = noise_K ** 2 * A_inv @ (J.T @ ((w ** 2)[:, None] * J)) @ A_inv
    # §3.2 offset from the first offset_samples samples: a constant error sigma / sqrt(m) per sensor
    groups = []
    start = 0
    for c in cases:
        n = len(c.times_s)
        for j in range(len(c.sensors)):
            idx = start + j + len(c.sensors) * np.arange(n)
            groups.append(J[idx].T @ w[idx])
        start += n * len(c.sensors)
    G = np.array(groups)
    cov = cov + noise_K ** 2 / offset_samples * A_inv @ (G.T @ G) @ A_inv
    se = np.sqrt(np.diag(cov))
    if drift is not None:
        dvec = np.concatenate([x.ravel() for x in drift])
        bias = A_inv @ (J.T @ (w * dvec))    # the model follows the drift: d ln p = A^-1 J^T W d
    else:
        bias = np.zeros(len(names))
    b = np.concatenate([x.ravel() for x in base])
    s = np.linalg.svd(J * np.sqrt(w)[:, None] / noise_K * float(np.mean(1.0 / np.sqrt(w))), compute_uv=False)
    vt = np.linalg.svd(J * np.sqrt(w)[:, None], full_matrices=False)[2]
    curvature = np.diag(A) / y.size
    tol = np.maximum(np.abs(np.expm1(bias)) + np.expm1(3.0 * se), 0.02)
    return {"parameters": names, "singular_values": s.tolist(), "right_singular_vectors": vt.T.tolist(),
            "condition_number": float(s[0] / s[-1]), "standard_error_rel": np.expm1(se).tolist(),
            "drift_bias_rel": np.expm1(bias).tolist(), "tolerance_rel": tol.tolist(),
            "cost_curvature_per_lnp2": curvature.tolist(), "model_minus_measured_rms_K": float(np.sqrt(np.mean((b - y) ** 2)))}


def run_twin(path: Path, out_dir: Path, *, iterations: int | None = None, executor: str | None = None,
             workers: int | None = None, scheduler: str | None = None, seed: int = 1) -> dict:
    """Whole twin experiment for a calibration file: logs, calibration from the start set, report."""
    from .calibrate import build_problem, calibrate

    cal = load_calibration(path, check_logs=False)
    truth = truth_values(cal)
    out_dir = Path(out_dir)
    logs = make_twin_logs(cal, truth, out_dir / "logs", disturbance=TwinDisturbance(seed=seed))
    updates = {} if iterations is None else {"pso": {**cal.pso.model_dump(), "iterations": iterations}}
    twin = with_logs(cal, logs, **updates)
    result = calibrate(twin, scheduler=scheduler, out_dir=out_dir, resume=False, executor=executor, workers=workers)
    problem = build_problem(twin)
    drift = [np.broadcast_to((DEFAULT_DRIFT_K * c.times_s / 10800.0)[:, None], t.shape) for c, t in
             zip(problem.cases, problem.targets)]
    m = int(np.floor(twin.post_processing.offset_window_s / 12.0)) + 1       # log samples in the offset window
    ident = identifiability(problem, truth, drift=drift, offset_samples=m)
    best = np.array([result["best_parameters"][n] for n in cal.names])
    rel = best / truth - 1.0
    report = {"truth": dict(zip(cal.names, truth.tolist())), "start": result["start_parameters"],
              "recovered": result["best_parameters"], "relative_error": dict(zip(cal.names, rel.tolist())),
              "tolerance_rel": dict(zip(cal.names, ident["tolerance_rel"])),
              "within_tolerance": dict(zip(cal.names, (np.abs(rel) <= np.array(ident["tolerance_rel"])).tolist())),
              "best_cost": result["best_cost"], "start_cost": result.get("start_cost"),
              "identifiability": ident, "calibration": {k: result[k] for k in
                                                        ("particles", "iterations", "evaluations", "wall_s", "workers")}}
    (out_dir / "twin_report.json").write_text(json.dumps(report, indent=2))
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m ballscrew_cosim.calibration.thermal.twin", description=__doc__.split("\n")[0])
    parser.add_argument("file", help="calibration YAML")
    parser.add_argument("--out", required=True)
    parser.add_argument("--iterations", type=int)
    parser.add_argument("--executor", choices=["dask", "serial"])
    parser.add_argument("--workers", type=int)
    parser.add_argument("--logs-only", action="store_true", help="only write the twin logs to OUT")
    args = parser.parse_args(argv)
    if args.logs_only:
        cal = load_calibration(args.file, check_logs=False)
        for name, p in make_twin_logs(cal, truth_values(cal), Path(args.out)).items():
            print(name, p)
        return 0
    report = run_twin(Path(args.file), Path(args.out), iterations=args.iterations, executor=args.executor,
                      workers=args.workers)
    print(json.dumps({k: report[k] for k in ("truth", "recovered", "relative_error", "tolerance_rel",
                                             "within_tolerance", "best_cost", "start_cost")}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
