"""The coupling algorithms (nuh, uh, iterative, adaptive) on the real models (in-process), on a 10-minute variant of
scenarios/wzl_1000rpm_steinert_uh.yaml (Steinert friction: the mechanics feeds back).

Each test can prove its algorithm wrong: the iterative result must be a fixed point (the friction
curve the thermal side was fed over each interval equals the mechanics' curve at its end), the adaptive one
must meet its tolerance against a fine UH reference and take fewer exchanges when looser, and
max_iterations must fail with exit code 1 and the residual.
"""
from __future__ import annotations

import numpy as np
import pytest
import yaml
from helpers import ROOT
from helpers.scenarios import run_inprocess as run

from ballscrew_cosim.cli import main
from ballscrew_cosim.coupling.master import run_coupling
from ballscrew_cosim.coupling.sides import FMU, INPROCESS, make_sides
from ballscrew_cosim.scenario import Scenario, load_scenario

pytestmark = [pytest.mark.slow, pytest.mark.fmu]

SCENARIO = ROOT / "scenarios" / "wzl_1000rpm_steinert_uh.yaml"


def short(**coupling):
    base = load_scenario(SCENARIO)
    data = base.model_dump()
    data["duration_s"] = 600.0
    data["coupling"] = coupling
    new = Scenario.model_validate(data)
    new._base_dir = base._base_dir
    return new


@pytest.fixture(scope="module")
def reference():
    """UH with 60 exchanges (10 s steps): the reference of the adaptive test."""
    return run(short(method="uh", exchange_steps=60))


def test_iterative_converges_to_the_fixed_point():
    result = run(short(algorithm="iterative", exchange_steps=4,
                       iteration={"torque_tolerance_Nm": 1e-9, "temperature_tolerance_K": 1e-7}))
    ex = result.recorder.exchanges_frame()
    ts = result.recorder.timeseries_frame()
    assert list(ex["exchange"]) == [0, 1, 2, 3, 4]        # rolled-back iterations left no rows
    assert np.all(np.diff(ts["time_s"]) > 0)
    iterations = result.extras["algorithm_stats"]["iterations"]
    assert all(i >= 2 for i in iterations), iterations
    peak = short(method="nuh").cycle().peak_speed_rad_s
    for k in range(1, 5):  # curve fed over interval k == mechanics at its end, to the tolerance 1e-9 N m
        t0, t1 = ex["time_s"][k - 1], ex["time_s"][k]  # (compared where the rows are at the peak speed,
        rows = ts[(ts["time_s"] > t0 + 1e-9) & (ts["time_s"] <= t1 + 1e-9)]  # the mechanics' speed input)
        fed = rows[np.isclose(np.abs(rows["spindle_speed_rad_s"]), peak, rtol=1e-12)]["nut_friction_torque_Nm"]
        assert len(fed) > 0
        assert np.allclose(fed, ex["mechanical_friction_torque_Nm"][k], rtol=0, atol=1e-8)
    uh = run(short(method="uh", exchange_steps=4))
    # explicit UH is not a fixed point: its fed torque lags one exchange (differs by > 1e-6 N m here)
    assert abs(uh.final_nut_friction_torque_Nm - uh.friction_warm.nut_friction_torque_Nm) > 1e-6


def test_adaptive_meets_its_tolerance_and_looser_takes_fewer_exchanges(reference):
    def disp(r):
        return np.array([lc.warm.displacement_m * 1e6 for lc in r.load_cases])

    def sensors(r):
        return np.array([r.final_thermal_outputs[f"T{i}"] for i in (1, 2, 13, 14)])

    runs = {}
    for tol_um, tol_K in ((0.0002, 0.0002), (0.05, 0.05)):  # the tight one must reject (its first error: 3.6)
        runs[tol_um] = run(short(algorithm="adaptive", exchange_steps=2,
                                 adaptive={"displacement_tolerance_um": tol_um, "temperature_tolerance_K": tol_K,
                                           "preload_tolerance_N": 1e3}))
        r = runs[tol_um]
        # against UH(60): the local step-doubling estimate bounds the global error to a few times the
        # tolerance (errors of first order add over the steps): 3x tol, plus the reference's own error
        # (UH(60) vs UH(30) differ by < 5e-4 um / 5e-4 K on this case)
        assert np.max(np.abs(disp(r) - disp(reference))) < 3 * tol_um + 5e-4
        assert np.max(np.abs(sensors(r) - sensors(reference))) < 3 * tol_K + 5e-4
    assert runs[0.05].exchange_steps < runs[0.0002].exchange_steps


def test_max_iterations_fails_with_exit_1_and_the_residual(tmp_path, capsys):
    data = yaml.safe_load(SCENARIO.read_text())
    data.update(duration_s=120, rig="wzl_test_rig", rig_overlay=str(SCENARIO.parent / data["rig_overlay"]))
    data.pop("uncertainty")
    data["coupling"] = {"algorithm": "iterative", "exchange_steps": 2,
                        "iteration": {"max_iterations": 2, "torque_tolerance_Nm": 1e-300, "temperature_tolerance_K": 1e-300}}
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    code = main(["run", str(path), "--backend", INPROCESS, "--no-progress", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 1
    assert "did not converge" in err and "friction curve residual" in err and "after 2 iterations" in err


def test_algorithm_and_method_disagreeing_is_exit_2(tmp_path, capsys):
    data = yaml.safe_load(SCENARIO.read_text())
    data["coupling"] = {"algorithm": "iterative", "method": "uh", "exchange_steps": 2}
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "'uh'" in err and "'iterative'" in err and "allowed" in err


@pytest.mark.parametrize("coupling", [
    {"algorithm": "iterative", "exchange_steps": 3},
    {"algorithm": "adaptive", "exchange_steps": 2},
])
def test_fmu_backend_equals_in_process(built_fmus, coupling):
    """Rollback through FMPy (fmi2GetFMUstate / fmi2SetFMUstate of both FMUs) gives the in-process
    numbers: same code, same arithmetic, so equal to 1e-12 relative (measured: bit for bit)."""
    scenario = short(**coupling)
    ours = run(scenario)
    thermal, mechanical, _ = make_sides(scenario, FMU)
    try:
        fmu = run_coupling(scenario, thermal, mechanical)
    finally:
        thermal.close()
        mechanical.close()
    a, b = ours.recorder.exchanges_frame(), fmu.recorder.exchanges_frame()
    assert list(a["time_s"]) == list(b["time_s"])  # the same exchange grid (adaptive: the same choices)
    for column in ("displacement_m", "preload_force_N", "mechanical_friction_torque_Nm", "torque_to_thermal_Nm"):
        np.testing.assert_allclose(b[column], a[column], rtol=1e-12, atol=1e-18)
    for column in ("T1_degC", "T17_degC", "nut_friction_torque_Nm"):
        np.testing.assert_allclose(fmu.recorder.timeseries_frame()[column], ours.recorder.timeseries_frame()[column],
                                   rtol=1e-12)
