"""Calibration of the thermal model by particle swarm optimisation (thesis §4.4), on Dask."""
from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from ballscrew_rig import UserInputError
from ballscrew_rig.units import KELVIN_OFFSET_K

from ... import interrupts
from ..dask_cluster import dask_client
from ..measured_data import load_measured, read_log
from . import checkpoint as ckpt
from . import report
from .config import CalibrationFile, cycle_of
from .executors import DaskEvaluator, SerialEvaluator
from .indices import cost, format_index_table, index_table, mspe
from .models import ExperimentCase, simulate_case
from .pso import BoxMapping, ParticleSwarm, PsoOptions, SwarmState, swarm_size


@dataclass
class Problem:
    """A calibration ready to evaluate: experiments, measured targets, search space."""

    cal: CalibrationFile
    cases: list[ExperimentCase]
    targets: list[np.ndarray]
    box: BoxMapping
    options: PsoOptions

    @property
    def names(self) -> list[str]:
        return self.cal.names

    def parameters(self, unit_positions: np.ndarray) -> list[dict[str, float]]:
        """Full parameter dicts for positions in the unit cube."""
        return [self.cal.full_parameters(v) for v in self.box.from_unit(unit_positions)]

    def fingerprint(self) -> str:
        cal = self.cal
        settings = {"model": cal.model, "rig": str(cal.rig_path), "base": cal.base_set().model_dump(),
                    "start": cal.start, "parameters": {k: v.model_dump() for k, v in cal.parameters.items()},
                    "sensors": cal.sensors, "cases": [repr(c) for c in self.cases], "seed": cal.pso.seed,
                    "options": repr(self.options)}
        return ckpt.fingerprint(settings, self.targets)


def build_problem(cal: CalibrationFile) -> Problem:
    """Load and post-process the logs and set up the experiments and the search space.

    Raises
    ------
    UserInputError
        Bad logs (file, column and rows named), durations beyond a log.
    """
    pp = cal.post_processing
    cutoff = pp.filter.cutoff_period_s if pp.filter.kind == "butterworth" else None
    cases, targets = [], []
    for e in cal.experiments:
        path = cal.log_path(e)
        if e.duration_s is None:
            end = float(read_log(path, cal.sensors)["time_s"].iloc[-1])
            duration = math.floor(end / e.time_increment_s + 1e-9) * e.time_increment_s
        else:
            duration = e.duration_s
        probe = ExperimentCase(e.name, cal.model, str(cal.rig_path), cycle_of(cal, e), e.time_increment_s,
                               duration, cal.friction_torque_Nm(e), 0.0, tuple(cal.sensors), e.compare_every_s)
        if probe.times_s.size == 0:
            raise UserInputError(f"calibration '{cal.name}': experiment '{e.name}' compares no instant: duration "
                                 f"{duration:g} s (log '{path}') is shorter than one compare step of "
                                 f"{probe.record_every_s:g} s; allowed: a log and duration_s of at least one step")
        log, target = load_measured(path, cal.sensors, probe.times_s, pp.offset_window_s, cutoff, pp.filter.order)
        _check_varies(cal, e.name, path, target)
        cases.append(ExperimentCase(e.name, cal.model, str(cal.rig_path), probe.cycle, e.time_increment_s, duration,
                                    probe.nut_friction_torque_Nm, log.ambient_degC + KELVIN_OFFSET_K, tuple(cal.sensors),
                                    e.compare_every_s))
        targets.append(target)
    bounds = [cal.parameters[n] for n in cal.names]
    box = BoxMapping(np.array([b.lower for b in bounds]), np.array([b.upper for b in bounds]),
                     np.array([b.scale == "log" for b in bounds]))
    p = cal.pso
    n = p.swarm_size or swarm_size(len(bounds))
    options = PsoOptions(particles=n, inertia=p.inertia, cognitive=p.cognitive, social=p.social,
                         max_velocity=p.max_velocity, refresh_after=p.refresh_after)
    return Problem(cal, cases, targets, box, options)


CONSTANT_SPAN_K = 1e-9
"""A measured sensor whose compared temperatures span no more than this [K] is constant (a log
carries mK; the low-pass filter leaves round-off of about 1e-14 K on a constant input)."""


def _check_varies(cal: CalibrationFile, experiment: str, path: Path, target: np.ndarray) -> None:
    """Refuse a compared sensor whose measured temperatures are constant: R^2 (Eq. 53) divides by
    their variance, so it is undefined (it came out as -inf), and such a sensor is a dead channel."""
    span = np.ptp(target, axis=0)
    flat = [s for s, d in zip(cal.sensors, span) if not d > CONSTANT_SPAN_K]
    if flat:
        raise UserInputError(
            f"calibration '{cal.name}': experiment '{experiment}': log '{path}': sensor(s) {', '.join(flat)} read a "
            f"constant temperature ({float(target[0, cal.sensors.index(flat[0])]):g} degC at every compared instant): "
            "R^2 (Eq. 53) is undefined for a constant measurement; allowed: sensors whose log varies (remove the "
            "constant ones from 'sensors')")


def run_swarm(problem: Problem, evaluate: Callable[[list[dict[str, float]]], np.ndarray], iterations: int, *,
              checkpoint_path: Path | None = None, resume: bool = True,
              on_iteration: Callable[[SwarmState], None] | None = None, log: Callable[[str], None] = print
              ) -> tuple[SwarmState, int]:
    """Run the PSO to ``iterations`` completed iterations, checkpointing after each one.

    Returns
    -------
    tuple
        Final state and the number of iterations this call evaluated.
    """
    d = len(problem.names)
    print_ = problem.fingerprint()
    o = problem.options
    state = (ckpt.load(checkpoint_path, print_, o.particles, d, o.max_velocity)
             if (checkpoint_path is not None and resume) else None)
    if state is not None:
        swarm = ParticleSwarm.from_state(d, problem.options, state)
        log(f"resuming from checkpoint '{checkpoint_path}' after iteration {state.iteration}")
    else:
        start = problem.box.to_unit(problem.cal.start_values())
        swarm = ParticleSwarm(d, problem.options, problem.cal.pso.seed, start=start[None, :])
    done = 0
    while swarm.state.iteration < iterations:
        per_sensor = evaluate(problem.parameters(swarm.ask()))
        costs = np.array([cost(m) for m in per_sensor])
        if not np.any(np.isfinite(costs)):
            _raise_model_message(problem, swarm.ask()[0])
        swarm.tell(costs)
        done += 1
        if checkpoint_path is not None:
            ckpt.save(checkpoint_path, print_, swarm.state)
        s = swarm.state
        log(f"iteration {s.iteration}/{iterations}: best cost {s.gbest_f:.6g} (this iteration {np.min(costs):.6g}, "
            f"refreshed so far {s.refreshed})")
        if on_iteration is not None:
            on_iteration(s)
    return swarm.state, done


def _raise_model_message(problem: Problem, position: np.ndarray) -> None:
    """Every particle was infeasible: run particle 0 in this process and name the actual cause (the
    model's own UserInputError, non-finite temperatures, or an infinite cost of finite ones)."""
    params = problem.parameters(position[None, :])[0]
    for case, target in zip(problem.cases, problem.targets):
        sim = simulate_case(case, params)           # raises the model's UserInputError, if that is the cause
        if not np.all(np.isfinite(sim)):
            raise UserInputError(f"calibration '{problem.cal.name}': every particle of an iteration failed to "
                                 f"simulate (experiment '{case.name}': non-finite temperatures); allowed: bounds "
                                 "within which the model runs")
        if not math.isfinite(cost([mspe(target, sim)])):
            raise UserInputError(f"calibration '{problem.cal.name}': experiment '{case.name}': the cost (Eq. 49) "
                                 "of finite model temperatures is not finite; allowed: finite measured temperatures")
    raise UserInputError(f"calibration '{problem.cal.name}': every particle of an iteration failed on the workers "
                         "but particle 0 runs in this process; allowed: workers with the same installation")


def simulate_all(problem: Problem, values: np.ndarray) -> dict[str, np.ndarray]:
    """Sensor temperatures [degC] of every experiment for search values ``values`` (in this process)."""
    params = problem.cal.full_parameters(values)
    return {c.name: simulate_case(c, params) for c in problem.cases}


def calibrate(cal: CalibrationFile, *, scheduler: str | None = None, out_dir: Path | None = None, resume: bool = True,
              executor: str | None = None, workers: int | None = None,
              on_iteration: Callable[[SwarmState], None] | None = None, report_outputs: bool = True,
              log: Callable[[str], None] = print) -> dict:
    """Run one calibration stage (Notes below); ``executor`` / ``workers`` override the file.

    A KeyboardInterrupt (Ctrl-C; the CLI makes SIGTERM one too) stops the local cluster's workers
    and leaves the checkpoint of the last completed iteration (written atomically).

    Notes
    -----
    ``ballscrew calibrate FILE`` reads a calibration file (:mod:`.config`), loads and
    post-processes the measured logs (:mod:`..measured_data`, thesis §3.2), minimises the cost of
    Eq. 49 (sum over sensors and speeds of the MSPE of Eq. 50, divided by the absolute temperature in K,
    see :mod:`.indices`) with the swarm of
    :mod:`.pso`, evaluating one task per particle, all speeds (:mod:`.executors`), checkpoints
    after every iteration (:mod:`.checkpoint`) and writes, in the output folder:

    - ``result.json``: best parameters, best and start cost, cost history, settings, wall time;
    - ``index_table.csv`` / ``index_table.png``: MSPE, Error %, Error K, RMSE K, R^2 per sensor and speed, start
      ("literature") against calibrated, like thesis Figs. 30/31 (the table is printed too);
    - ``cost_history.csv`` / ``cost_history.png``; ``temperatures_<experiment>.png``;
    - ``checkpoint.json``: the swarm after the last completed iteration (resume).

    Choices where the thesis is silent or that deviate from it (each visible in the calibration file):

    - Eq. 50 and Eq. 52 divide by the absolute temperature in K (the thesis divides by degC, which is
      infinite at 0 degC, see :mod:`.indices`), i = 1..n the compared model steps;
      ``compare_every_s`` (60 s in the shipped files) compares every 10th / 15th step instead of every
      step: the logs are low-pass filtered at 120 s, the MSPE changes by < 0.5 %, the model runs ~3x
      faster in blocks between records.
    - §3.2 "at the start" = mean over ``offset_window_s`` (30 s in the shipped files; 0 = first sample).
    - Low-pass: zero-phase Butterworth (scipy.signal.sosfiltfilt), order 2, cutoff period 120 s.
    - Nut friction: the rig's measured Stribeck table M(|omega|) (thesis: "experimental friction data").
    - A parameter set the model refuses or that diverges costs +inf (infeasible), see
      :func:`ballscrew_cosim.calibration.thermal.models.evaluate_case`.
    - Particle 0 starts at the ``start`` (literature) values, so the result is never worse than them.
    """
    t_start = time.perf_counter()
    out = Path(out_dir) if out_dir is not None else cal.output_path()
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    try:
        return _calibrate(cal, out, t_start, scheduler=scheduler, resume=resume, executor=executor, workers=workers,
                          on_iteration=on_iteration, report_outputs=report_outputs, log=log)
    except KeyboardInterrupt:
        if created and not any(out.iterdir()):    # interrupted before the first checkpoint: nothing left
            out.rmdir()
        raise


def _calibrate(cal: CalibrationFile, out: Path, t_start: float, *, scheduler: str | None, resume: bool,
               executor: str | None, workers: int | None, on_iteration: Callable[[SwarmState], None] | None,
               report_outputs: bool, log: Callable[[str], None]) -> dict:
    """:func:`calibrate` into the existing folder ``out`` (timed from ``t_start``)."""
    problem = build_problem(cal)
    mode = executor or ("dask" if scheduler else cal.dask.executor)
    address = scheduler or cal.dask.scheduler
    n_workers = workers or cal.dask.workers
    iterations = cal.pso.iterations
    log(f"calibration '{cal.name}': {len(problem.names)} parameters {problem.names}, "
        f"{problem.options.particles} particles (Eq. 51), {iterations} iterations, "
        f"{len(problem.cases)} experiments, model '{cal.model}', executor '{mode}'")
    if mode == "serial":
        evaluator = SerialEvaluator(problem.cases, problem.targets)
        state, done = run_swarm(problem, evaluator, iterations, checkpoint_path=out / ckpt.FILE_NAME,
                                resume=resume, on_iteration=on_iteration, log=log)
        used_workers = 1
    else:
        # Ctrl-C / SIGTERM (with the CLI's handler) while Dask's threads and callbacks run in this
        # process would raise inside them (once swallowed by its gc callback, the run then hung):
        # deferred, polled by the evaluator and raised in its frame; the cluster then closes in peace
        with interrupts.deferred(), dask_client(address, n_workers) as client:
            evaluator = DaskEvaluator(client, problem.cases, problem.targets, cal.dask.retries,
                                      stop=interrupts.interrupted)
            used_workers = evaluator.workers
            state, done = run_swarm(problem, evaluator, iterations, checkpoint_path=out / ckpt.FILE_NAME,
                                    resume=resume, on_iteration=on_iteration, log=log)
    wall = time.perf_counter() - t_start
    best = problem.box.from_unit(state.gbest_x)
    result = {
        "name": cal.name, "model": cal.model,
        "best_parameters": {n: float(v) for n, v in zip(problem.names, best)},
        "start_parameters": {n: float(v) for n, v in zip(problem.names, cal.start_values())},
        "best_full_parameters": cal.full_parameters(best),
        "best_cost": float(state.gbest_f), "cost_history": [float(f) for f in state.history],
        "particles": problem.options.particles, "iterations": state.iteration,
        "evaluations": done * problem.options.particles * len(problem.cases),
        "refreshed": state.refreshed, "workers": used_workers, "executor": mode,
        "wall_s": wall, "sensors": list(cal.sensors), "experiments": [c.name for c in problem.cases],
        "ambient_degC": {c.name: c.ambient_K - KELVIN_OFFSET_K for c in problem.cases},
        "checkpoint": str(out / ckpt.FILE_NAME), "seed": cal.pso.seed,
    }
    if report_outputs:
        result.update(write_outputs(problem, cal.start_values(), best, state.history, out, log))
    ckpt.atomic_write_text(out / "result.json", json.dumps(result, indent=2))
    result["result_json"] = str(out / "result.json")
    return result


def write_outputs(problem: Problem, start: np.ndarray, best: np.ndarray, history: list[float], out: Path,
                  log: Callable[[str], None] = print) -> dict:
    """Index table (CSV, printed, PNG), cost history (CSV, PNG), temperature plots."""
    sims = {"literature": simulate_all(problem, start), "calibrated": simulate_all(problem, best)}
    runs = {label: {c.name: (t, sim[c.name]) for c, t in zip(problem.cases, problem.targets)}
            for label, sim in sims.items()}
    table = index_table(runs, problem.cal.sensors)
    csv = report.write_index_table(table, out / "index_table.csv")
    log("performance indices (thesis Figs. 30/31; 'literature' = the start parameter set):")
    log(format_index_table(table))
    png = report.plot_index_table(table, out / "index_table.png")
    pd.DataFrame({"iteration": np.arange(1, len(history) + 1), "best_cost": history}).to_csv(
        out / "cost_history.csv", index=False)
    plots = [str(png), str(report.plot_cost_history(history, out / "cost_history.png"))]
    for c, t in zip(problem.cases, problem.targets):
        calc = {label: sims[label][c.name] for label in sims}
        plots.append(str(report.plot_temperatures(c.times_s, t, calc, problem.cal.sensors, f"{c.name}",
                                                  out / f"temperatures_{c.name}.png")))
    start_cost = cost([mspe(t, sims["literature"][c.name]) for c, t in zip(problem.cases, problem.targets)])
    return {"index_table": str(csv), "plots": plots, "start_cost": start_cost}
