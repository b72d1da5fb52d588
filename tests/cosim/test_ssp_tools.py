"""The package of ``ballscrew export-ssp`` in three SSP tools: FMPy's SSP reader, OSP libcosim and ecos.

Each runs the package of the quick scenario with 5 UH exchanges with what the package holds (its
step, its parameter sets) and ends where our master's UH run ends. The tools order the exchange
differently, so the warm mechanics is read where each one has seen the final temperatures:

- FMPy and libcosim (Jacobi: step all, then transfer) show the mechanics of the temperatures after
  step k only after step k + 1: the thermal state is read after n steps, the mechanics after n + 1.
- ecos transfers after each step and reads the outputs again, and the mechanical FMU solves when
  its outputs are read, so both are read after n steps.
"""
from __future__ import annotations

import math
import zipfile

import pytest

from ballscrew_cosim.coupling.other_tools import export_ssp
from ballscrew_cosim.fmi.ssp import MECHANICAL, PARAMETER_SET, SENSORS, THERMAL, default_experiment, fmpy_parameter_set

pytestmark = [pytest.mark.slow, pytest.mark.fmu]

REL = 1e-6  # the brief's tolerance; the same FMUs and the same exchanges give the same floats here


@pytest.fixture(scope="module")
def ssp_file(built_fmus, uh5, tmp_path_factory):
    return export_ssp(uh5, tmp_path_factory.mktemp("ssp") / "quick_uh5.ssp", fmus=built_fmus)


@pytest.fixture(scope="module")
def ecospy():
    """ecospy, or a skip when it is not installed or its library does not load."""
    try:
        import ecospy
    except ImportError:
        pytest.skip("ecospy is not installed (pip install ecospy)")
    except OSError as exc:
        pytest.skip(f"ecospy's libecosc does not load ({exc}); on Debian: apt-get install libtbb12")
    ecospy.EcosLib.set_log_level("warn")
    return ecospy


def _assert_equals_our_uh(theirs: dict, ours) -> None:
    """Final sensors and warm mechanics of another tool equal our master's UH run (ours_uh5)."""
    for name in SENSORS:  # source: our master's final thermal outputs; tolerance REL
        assert math.isclose(theirs["sensors_K"][name], ours.final_thermal_outputs[name], rel_tol=REL), name
    # source: our master's warm friction state (the final temperatures); tolerance REL
    assert math.isclose(theirs["displacement_m"], ours.friction_warm.displacement_m, rel_tol=REL)
    assert math.isclose(theirs["preload_force_N"], ours.friction_warm.preload_force_N, rel_tol=REL)
    assert theirs["sensors_K"]["T1"] > 293.15 + 0.5  # it really ran: the test nut warms by 2.5 K in 300 s


def test_package_holds_the_step_and_one_parameter_set(ssp_file, uh5):
    """The SSD validates against the SSP 1.0 schema (FMPy's reader) and carries stop time and step."""
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(ssp_file), validate=True)  # also validates both SSV files
    assert [c.name for c in ssd.system.elements] == [THERMAL, MECHANICAL]
    sets = {c.name: c.parameterBindings[0].parameterValues[0] for c in ssd.system.elements}
    # ecos merges the sets of all components by name: both must carry the same one
    assert {s.name for s in sets.values()} == {PARAMETER_SET}
    assert {p.name: p.value for p in sets[THERMAL].parameters}["internal_cycle"] == "true"
    # source: the scenario, 300 s in 5 exchanges; exact (written with repr)
    assert default_experiment(ssp_file) == (300.0, 60.0)
    with zipfile.ZipFile(ssp_file) as zf:
        assert "org.ballscrew-cosim" not in zf.read("SystemStructure.ssd").decode()  # no private annotation left


def test_fmpy_simulate_ssp_equals_our_uh(ssp_file, uh5, ours_uh5):
    """simulate_ssp with the package's own step and parameter sets (FMPy applies no binding itself)."""
    from fmpy.ssp.simulation import simulate_ssp

    stop_s, step_s = default_experiment(ssp_file)
    n = round(stop_s / step_s)
    res = simulate_ssp(str(ssp_file), stop_time=stop_s + step_s, step_size=step_s,
                       parameter_set=fmpy_parameter_set(ssp_file))
    assert len(res) == n + 1  # row k: the connectors after the step from t_k; one extra step for the mechanics
    theirs = {"sensors_K": {s: res[f"thermal.{s}"][n - 1] for s in SENSORS},
              "displacement_m": res["mechanical.displacement"][n], "preload_force_N": res["mechanical.preload_force"][n]}
    _assert_equals_our_uh(theirs, ours_uh5)
    # FMPy's simulate_ssp sets every connector to 0.0 before the first step (no start value is read),
    # so the first mechanical solve sees 0 K and reports NaN; the package of the unscaled Stribeck
    # table does not connect the curve (the thermal FMU's start values are that table), so it does
    # not reach the thermal side. Exact: NaN is what the mechanical FMU reports.
    assert math.isnan(res["mechanical.displacement"][0])


def test_libcosim_from_ssp_file_equals_our_uh(ssp_file, ours_uh5):
    """from_ssp_file without an explicit step: libcosim reads the OSP algorithm annotation."""
    from ballscrew_cosim.fmi.libcosim_uh import run_ssp_libcosim

    _assert_equals_our_uh(run_ssp_libcosim(ssp_file), ours_uh5)


def test_libcosim_starts_from_the_initial_temperature(ssp_file, uh5, ours_uh5):
    """libcosim transfers the FMUs' initial outputs: the first mechanical step is our cold state."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(str(ssp_file))
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    mech = ex.slave_index_from_instance_name(MECHANICAL)
    refs = {v.name.decode(): v.reference for v in ex.slave_variables(mech)}
    assert ex.step(1)
    temperature, displacement, preload = observer.last_real_values(
        mech, [refs["spindle.T[1]"], refs["displacement"], refs["preload_force"]])
    assert math.isclose(temperature, uh5.initial_temperature_K, rel_tol=1e-12)  # source: the scenario; exact
    # source: our master's cold friction state (initial temperature); tolerance REL, 1e-12 m about zero
    assert math.isclose(displacement, ours_uh5.friction_cold.displacement_m, rel_tol=REL, abs_tol=1e-12)
    assert math.isclose(preload, ours_uh5.friction_cold.preload_force_N, rel_tol=REL)


def test_ecos_equals_our_uh(ecospy, ssp_file, ours_uh5):
    """ecos needs the step as an argument and the parameter set by name at init()."""
    stop_s, step_s = default_experiment(ssp_file)
    with ecospy.EcosSimulation(step_size=step_s, ssp_path=str(ssp_file)) as sim:
        assert sim.init(parameter_set=PARAMETER_SET)
        assert sim.get_bool(f"{THERMAL}::internal_cycle")  # source: thermal.ssv (the FMU's start value is false)
        sim.step(round(stop_s / step_s))
        theirs = {"sensors_K": {s: sim.get_real(f"{THERMAL}::{s}") for s in SENSORS},
                  "displacement_m": sim.get_real(f"{MECHANICAL}::displacement"),
                  "preload_force_N": sim.get_real(f"{MECHANICAL}::preload_force")}
        sim.terminate()
    _assert_equals_our_uh(theirs, ours_uh5)


def test_feedback_package_connects_the_curve_and_heats_more(built_fmus, uh5, ours_uh5, tmp_path):
    """With friction feedback (measured curve scaled by Steinert) the package connects every
    ``nut_friction_curve.torque[k]`` of the mechanical FMU to the thermal FMU's input of the same
    name (both declared by the FMUs: output / input), and in libcosim the curve reaches the thermal
    side: the warm nut's preload (above the cold one in these 300 s) raises the torque, so the run
    ends warmer than the unscaled one (ours_uh5; our master: +0.034 K on T1; tolerance: > 1e-3 K)."""
    from fmpy import read_model_description
    from lxml import etree

    from ballscrew_cosim.fmi.libcosim_uh import run_ssp_libcosim
    from ballscrew_rig.friction_curve import friction_curve_speeds_rad_s

    data = uh5.model_dump()
    data["friction"]["scaling"] = "steinert"
    scaled = type(uh5).model_validate(data)
    scaled._base_dir = uh5._base_dir
    path = export_ssp(scaled, tmp_path / "quick_scaled.ssp", fmus=built_fmus)
    with zipfile.ZipFile(path) as zf:
        root = etree.fromstring(zf.read("SystemStructure.ssd"))
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription"}
    curve = [(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
             for c in root.iterfind(".//ssd:Connection", ns) if "nut_friction_curve" in c.get("startConnector")]
    k = len(friction_curve_speeds_rad_s(scaled.rig_data))
    assert len(curve) == k and all(a == MECHANICAL and b == THERMAL and ac == bc for a, ac, b, bc in curve)
    causality = {name: {v.name: v.causality for v in read_model_description(str(built_fmus[fmu])).modelVariables}
                 for name, fmu in (("mechanical", "BallScrewMechanical"), ("thermal", "BallScrewThermal"))}
    for _, name, _, _ in curve:
        assert causality["mechanical"][name] == "output" and causality["thermal"][name] == "input", name
    theirs = run_ssp_libcosim(path)
    assert theirs["sensors_K"]["T1"] > ours_uh5.final_thermal_outputs["T1"] + 1e-3
