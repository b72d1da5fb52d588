"""Dask distributed gives the serial result; a worker killed mid-run changes nothing.

Both tests use the lumped stand-in model and at most two single-threaded workers.
"""
import signal
import threading
import time

import pytest
from ballscrew_cosim.calibration.thermal.calibrate import calibrate
from ballscrew_cosim.calibration.thermal.config import load_calibration
from helpers import ROOT
from helpers.calibration import write_small_calibration
from helpers.dask_processes import scheduler_and_workers

pytestmark = [pytest.mark.slow, pytest.mark.dask]

QUIET = lambda s: None  # noqa: E731


def _serial(cal, tmp_path):
    return calibrate(cal, out_dir=tmp_path / "serial", executor="serial", report_outputs=False, log=QUIET)


def test_local_cluster_matches_serial_bit_for_bit(tmp_path):
    cal = load_calibration(write_small_calibration(tmp_path, iterations=4))
    serial = _serial(cal, tmp_path)
    dist = calibrate(cal, out_dir=tmp_path / "dask", executor="dask", workers=2, report_outputs=False, log=QUIET)
    assert dist["workers"] == 2
    assert dist["cost_history"] == serial["cost_history"]
    assert dist["best_parameters"] == serial["best_parameters"]


def test_one_task_per_particle_with_the_serial_costs(tmp_path):
    """A Dask evaluation sends the swarm as one graph (one ``client.map``, no per-particle
    ``client.submit``) of one task per particle (both speeds in it, not one per particle and speed)
    and returns the serial evaluator's per-sensor MSPE bit for bit, in the same layout (particles,
    experiments, sensors)."""
    import numpy as np
    from ballscrew_cosim.calibration.dask_cluster import dask_client
    from ballscrew_cosim.calibration.thermal.calibrate import build_problem
    from ballscrew_cosim.calibration.thermal.executors import (
        DaskEvaluator,
        SerialEvaluator,
    )
    from ballscrew_cosim.calibration.thermal.models import evaluate_particle

    problem = build_problem(load_calibration(write_small_calibration(tmp_path)))
    params = problem.parameters(np.random.default_rng(2).random((5, len(problem.names))))
    serial = SerialEvaluator(problem.cases, problem.targets)(params)
    with dask_client(None, 2) as client:
        evaluator = DaskEvaluator(client, problem.cases, problem.targets)
        sent, submit, map_ = [], client.submit, client.map

        def counting_submit(function, *args, **kwargs):
            sent.append(("submit", function, 1))
            return submit(function, *args, **kwargs)

        def counting_map(function, *iterables, **kwargs):
            iterables = [list(it) for it in iterables]
            sent.append(("map", function, len(iterables[0])))
            return map_(function, *iterables, **kwargs)

        client.submit, client.map = counting_submit, counting_map
        dist = evaluator(params)
    assert sent == [("map", evaluate_particle, len(params))]
    assert len(problem.cases) == 2 and dist.shape == serial.shape == (5, 2, len(problem.cases[0].sensors))
    assert np.array_equal(dist, serial)


def _wait_for_workers(address: str, n: int, timeout: float = 60.0) -> None:
    from distributed import Client

    with Client(address, timeout="20s") as client:
        client.wait_for_workers(n, timeout=timeout)


@pytest.mark.timeout(600)  # a hang bound, not a timing limit: 240 s was reached at load 8
def test_real_scheduler_two_workers_one_killed_same_result(tmp_path):
    # finer increment: tasks of ~20 ms, so the kill lands while an iteration's tasks are in flight
    cal = load_calibration(write_small_calibration(tmp_path, iterations=6, time_increment_s=2.0))
    serial = _serial(cal, tmp_path)
    # the workers import the calibration's model by its path, as on any cluster: tests/ is their PYTHONPATH
    with scheduler_and_workers(2, pythonpath=[str(ROOT / "tests")]) as (address, procs):
        _wait_for_workers(address, 2)
        victim = procs[2]
        killed = threading.Event()

        def kill_soon(state):
            if state.iteration == 2 and not killed.is_set():
                def kill():
                    time.sleep(0.05)          # iteration 3's tasks are running now
                    victim.send_signal(signal.SIGKILL)
                    killed.set()
                threading.Thread(target=kill, daemon=True).start()

        dist = calibrate(cal, scheduler=address, out_dir=tmp_path / "dist", report_outputs=False,
                         on_iteration=kill_soon, log=QUIET)
        assert killed.is_set() and victim.wait(10) == -signal.SIGKILL
        assert dist["workers"] == 2          # counted at the start
        from distributed import Client
        with Client(address, timeout="20s") as client:
            assert len(client.scheduler_info(n_workers=-1)["workers"]) == 1
        assert dist["cost_history"] == serial["cost_history"]
        assert dist["best_parameters"] == serial["best_parameters"]


def _background_periods_ms(dask_worker=None, dask_scheduler=None) -> dict:
    server = dask_worker if dask_worker is not None else dask_scheduler
    return {name: server.periodic_callbacks[name].callback_time for name in ("tick", "monitor", "memory_monitor")
            if name in server.periodic_callbacks}


def test_local_cluster_runs_its_background_callbacks_seldom():
    """The local cluster's scheduler, nannies and workers run the event-loop watchdog every 1 s and
    the memory and system monitors every 1 s and 5 s, not Dask's defaults of 20 ms, 100 ms and 0.5 s
    (distributed.yaml): an idle 2-worker cluster used 9.2 % of one core with the defaults and 1.6 %
    with these, CPU the tasks' cores lose. Periods read from the running servers (ms)."""
    from ballscrew_cosim.calibration.dask_cluster import dask_client

    with dask_client(None, 2) as client:
        workers = client.run(_background_periods_ms)
        scheduler = client.run_on_scheduler(_background_periods_ms)
        nannies = [{name: n.periodic_callbacks[name].callback_time for name in ("tick", "monitor", "memory_monitor")}
                   for n in client.cluster.workers.values()]
    assert len(workers) == 2 and len(nannies) == 2
    for periods in [*workers.values(), *nannies]:
        assert periods == {"tick": 1000, "monitor": 5000, "memory_monitor": 1000}
    assert scheduler == {"tick": 1000, "monitor": 5000}
