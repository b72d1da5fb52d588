"""The FMI 3.0 FMUs (``ballscrew build-fmus --fmi-version 3``): valid for FMPy, arrays with the sizes
of the coupling table and the rig, the same names and units as the FMI 2.0 FMUs, the instantiation
token for the native loader, rebuilt only when a source or the rig changes (and never because of
an FMI 2.0 build of the same folder)."""
from __future__ import annotations

import math
import re
import zipfile

import numpy as np
import pytest
from helpers.fmu import fmus_of_version

FMU_NAMES = ("BallScrewThermal", "BallScrewMechanical")
ELEMENT_INDEX = re.compile(r"\[(\d+)\]")


@pytest.fixture(scope="module")
def fmi3_fmus():
    return fmus_of_version(3)


def _variables(fmu):
    from fmpy import read_model_description

    return {v.name: v for v in read_model_description(str(fmu)).modelVariables}


def _expected_arrays(rig) -> dict[str, dict[str, tuple[int, str]]]:
    """Per FMU: array name -> (size, causality), the sizes from the thermal model's coupling-node
    table, the rig's friction-curve speeds and ball count, and the mechanical model's beam elements
    (interfaces_14.md §4), none of them read from the FMU."""
    from ballscrew_mechanical import MechanicalModel, MechanicalOptions
    from ballscrew_slave.variables import BALL_OUTPUTS
    from ballscrew_rig.friction_curve import friction_curve_speeds_rad_s
    from ballscrew_rig.vocabulary import COUPLING_COMPONENTS
    from ballscrew_thermal import coupling_node_table

    nodes = {k: np.asarray(v, dtype=float).reshape(-1, 2) for k, v in coupling_node_table(rig).items()}
    curve = len(friction_curve_speeds_rad_s(rig))
    model = MechanicalModel(rig, MechanicalOptions(), nodes)
    thermal = {f"{c}.T": (len(nodes[c]), "output") for c in COUPLING_COMPONENTS}
    thermal |= {"nut_friction_curve.torque": (curve, "input"), "nut_friction_curve.speed": (curve, "output")}
    mech = {f"{c}.T": (len(nodes[c]), "input") for c in COUPLING_COMPONENTS}
    mech |= {"nut_friction_curve.torque": (curve, "output"), "nut_friction_curve.speed": (curve, "output")}
    mech |= {f"ball.{field}": (rig.balls_total, "output") for field, *_ in BALL_OUTPUTS}
    mech |= {f"{c}.element_T": (len(model.bodies[c].sections), "output") for c in COUPLING_COMPONENTS}
    return {"BallScrewThermal": thermal, "BallScrewMechanical": mech}


def test_fmpy_validate_reports_no_problem(fmi3_fmus):
    from fmpy.validation import validate_fmu

    for name in FMU_NAMES:
        assert validate_fmu(str(fmi3_fmus[name])) == [], name  # FMPy: XML schema, structure, units


def test_fmi_3_with_the_arrays_of_the_coupling_table(fmi3_fmus, rig):
    from fmpy import read_model_description

    expected = _expected_arrays(rig)
    for name in FMU_NAMES:
        md = read_model_description(str(fmi3_fmus[name]))
        assert md.fmiVersion == "3.0" and md.coSimulation.modelIdentifier == name
        arrays = {v.name: v for v in md.modelVariables if v.dimensions}
        # exactly the arrays of interfaces_14.md §4, one fixed dimension each, of the independent size
        assert {n: (int(v.dimensions[0].start), v.causality) for n, v in arrays.items()} == expected[name], name
        assert all(len(v.dimensions) == 1 and v.type == "Float64" for v in arrays.values())


def test_array_start_values_are_complete(fmi3_fmus, rig):
    """Every element of an array's start value (pythonfmu3 0.3.4 alone writes a long one as its first
    character); the thermal curve torques start at the rig's measured Stribeck table."""
    from ballscrew_rig.friction_curve import FrictionCurve

    measured = FrictionCurve.measured(rig)
    for name in FMU_NAMES:
        for var in _variables(fmi3_fmus[name]).values():
            if var.dimensions and var.start is not None:
                assert len(var.start.split()) == int(var.dimensions[0].start), var.name
    thermal = _variables(fmi3_fmus["BallScrewThermal"])
    torque = np.array(thermal["nut_friction_curve.torque"].start.split(), dtype=float)
    speed = np.array(thermal["nut_friction_curve.speed"].start.split(), dtype=float)
    # 16 significant digits in the XML: relative 1e-15
    np.testing.assert_allclose(torque, measured.torques_Nm, rtol=1e-15, atol=0.0)
    np.testing.assert_allclose(speed, measured.speeds_rad_s, rtol=1e-15, atol=0.0)


def test_names_and_units_as_in_fmi2(fmi3_fmus, built_fmus):
    """Every FMI 2.0 variable is an FMI 3.0 scalar of the same name, causality, variability, unit and
    display unit, or element i of the FMI 3.0 array whose name it has without its index, with that
    array's unit and display unit; FMI 3.0 adds only the independent variable ``time`` [s]."""
    for name in FMU_NAMES:
        v3, v2 = _variables(fmi3_fmus[name]), _variables(built_fmus[name])
        elements: dict[str, list[int]] = {}
        for n2, var2 in v2.items():
            if n2 in v3 and not v3[n2].dimensions:
                var3 = v3[n2]
                assert (var3.causality, var3.variability, var3.unit, var3.displayUnit) == \
                       (var2.causality, var2.variability, var2.unit, var2.displayUnit), n2
                continue
            array = ELEMENT_INDEX.sub("", n2)
            assert array in v3 and v3[array].dimensions, n2
            assert (v3[array].causality, v3[array].unit, v3[array].displayUnit) == \
                   (var2.causality, var2.unit, var2.displayUnit), n2
            elements.setdefault(array, []).append(int(ELEMENT_INDEX.search(n2).group(1)))
        arrays = {n: int(v.dimensions[0].start) for n, v in v3.items() if v.dimensions}
        assert {a: sorted(i) for a, i in elements.items()} == {a: list(range(1, n + 1)) for a, n in arrays.items()}
        scalars3 = {n for n, v in v3.items() if not v.dimensions}
        assert scalars3 - set(v2) == {"time"}
        assert (v3["time"].causality, v3["time"].unit) == ("independent", "s")
        assert all(v.unit for v in v3.values() if v.type == "Float64" and v.causality in ("input", "output")), name


def test_unit_definitions_and_display_units(fmi3_fmus):
    from fmpy import read_model_description

    for name in FMU_NAMES:
        md = read_model_description(str(fmi3_fmus[name]))
        units = {u.name: {d.name: d for d in u.displayUnits} for u in md.unitDefinitions}
        # Celsius: K - 273.15 (definition); rpm: rad/s * 60 / (2 pi); mm, um: m * 1e3, 1e6
        assert units["K"]["degC"].factor == 1.0 and units["K"]["degC"].offset == -273.15
        assert math.isclose(units["rad/s"]["rpm"].factor, 60.0 / (2.0 * math.pi), rel_tol=1e-15)
        assert (units["m"]["mm"].factor, units["m"]["um"].factor) == (1e3, 1e6)
        v3 = _variables(fmi3_fmus[name])
        assert (v3["spindle.T"].unit, v3["spindle.T"].displayUnit) == ("K", "degC")
        assert (v3["nut_friction_curve.speed"].unit, v3["nut_friction_curve.speed"].displayUnit) == ("rad/s", "rpm")
        assert (v3["nut_position"].unit, v3["nut_position"].displayUnit) == ("m", "mm")
    mech = _variables(fmi3_fmus["BallScrewMechanical"])
    assert (mech["displacement"].unit, mech["displacement"].displayUnit) == ("m", "um")
    assert (mech["ball.semi_axis_a"].unit, mech["ball.semi_axis_a"].displayUnit) == ("m", "mm")


def test_initial_unknowns_and_default_experiment(fmi3_fmus):
    """FMI 3.0 ModelStructure: an InitialUnknown for every output but the constant ones (initial exact:
    the friction-curve speeds); the thermal outputs depend on no input (they are states)."""
    from fmpy import read_model_description

    for name in FMU_NAMES:
        md = read_model_description(str(fmi3_fmus[name]))
        outputs = [u.variable.name for u in md.outputs]
        assert outputs == [v.name for v in md.modelVariables if v.causality == "output"]
        assert [u.variable.name for u in md.initialUnknowns] == \
               [n for n in outputs if n != "nut_friction_curve.speed"]
        assert md.defaultExperiment.stopTime == "10800"
        if name == "BallScrewThermal":
            assert all(u.dependencies == [] for u in md.outputs)


def test_instantiation_token_for_the_native_loader(fmi3_fmus):
    from fmpy import read_model_description

    for name in FMU_NAMES:
        md = read_model_description(str(fmi3_fmus[name]))
        token = zipfile.ZipFile(fmi3_fmus[name]).read("resources/model_guid.txt").decode().strip()
        assert md.guid and token == md.guid, name  # FMPy's guid is FMI 3's instantiationToken


def test_embedded_front_end_and_requirements(fmi3_fmus, tmp_path):
    """The entry module declares the slave class as pythonfmu3's own class finder looks for it; the
    FMI 3.0 front end is vendored, the FMI 2.0 one is not; pythonfmu3 is embedded, no requirement."""
    from pythonfmu3.builder import get_class_name

    for name in FMU_NAMES:
        with zipfile.ZipFile(fmi3_fmus[name]) as zf:
            names = set(zf.namelist())
            entry = zf.read("resources/slavemodule.txt").decode().strip()
            text = zf.read(f"resources/{entry}.py").decode()
            requirements = zf.read("resources/requirements.txt").decode()
        (tmp_path / f"{entry}.py").write_text(text)
        assert get_class_name(tmp_path / f"{entry}.py") == name
        assert f"resources/{entry}_src/ballscrew_slave/guard.py" in names
        assert "resources/pythonfmu3/fmi3slave.py" in names
        assert "pythonfmu" not in requirements and "numpy>=" in requirements
    mech = zipfile.ZipFile(fmi3_fmus["BallScrewMechanical"]).namelist()
    assert not any("ballscrew_thermal" in n for n in mech)  # never imports thermal code


def test_native_loader_beside_pythonfmu3s_library(fmi3_fmus):
    """binaries/x86_64-linux/<id>.so is the native loader; pythonfmu3's own library (byte for byte the
    one pythonfmu3 ships) is kept beside it as libpythonfmu3-export.so (interfaces_14.md §5)."""
    from pathlib import Path

    import pythonfmu3

    shipped = (Path(pythonfmu3.__file__).parent / "resources" / "binaries" / "x86_64-linux"
               / "libpythonfmu-export.so").read_bytes()
    for name in FMU_NAMES:
        with zipfile.ZipFile(fmi3_fmus[name]) as zf:
            assert zf.read("binaries/x86_64-linux/libpythonfmu3-export.so") == shipped
            assert zf.read(f"binaries/x86_64-linux/{name}.so") != shipped
            assert "resources/python_environment.txt" in zf.namelist()


def test_rebuilt_only_when_stale_and_versions_independent(fmi3_fmus, tmp_path, rig_path):
    from ballscrew_cosim.fmi import build as fmu_build

    folder = next(iter(fmi3_fmus.values())).parent.parent
    before = {n: p.stat().st_mtime_ns for n, p in fmi3_fmus.items()}
    again = fmu_build.build_fmus(folder, fmi_version=3)
    assert again == fmi3_fmus
    assert {n: p.stat().st_mtime_ns for n, p in again.items()} == before  # up to date: untouched
    fmi2 = fmu_build.build_fmus(folder, fmi_version=2)  # the FMI 2.0 FMUs of the same folder ...
    assert {p.parent for p in fmi2.values()} == {folder}
    assert {n: p.stat().st_mtime_ns for n, p in fmu_build.build_fmus(folder, fmi_version=3).items()} == before
    assert fmu_build.sources_hash(rig_path, 3) != fmu_build.sources_hash(rig_path, 2)  # ... have their own hash
    changed = tmp_path / "rig.yaml"
    changed.write_text(rig_path.read_text() + "\n# changed\n")
    assert fmu_build.sources_hash(changed, 3) != fmu_build.sources_hash(rig_path, 3)
    # each version's hash covers its own front end and slave modules
    modules3 = set().union(*(m for m in fmu_build.embedded_files(3).values()))
    modules2 = set().union(*(m for m in fmu_build.embedded_files(2).values()))
    assert {"ballscrew_slave.guard", "ballscrew_thermal.fmi3_slave", "ballscrew_mechanical.fmi3_slave"} <= modules3
    assert not modules3 & {"ballscrew_thermal.fmi2_slave", "ballscrew_mechanical.fmi2_slave"}
    assert "ballscrew_slave.guard" in modules2 and "ballscrew_thermal.fmi3_slave" not in modules2


def test_cli_fmi_version(tmp_path, capsys):
    from ballscrew_cosim.cli import main

    assert main(["build-fmus", "--out", str(tmp_path / "fmus"), "--fmi-version", "4"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--fmi-version '4'" in err and "allowed: 2, 3" in err
    assert not (tmp_path / "fmus").exists()  # refused before anything was written


def test_two_builds_in_one_process_run_their_own_code(fmi3_fmus, tmp_path, rig_path):
    """Build B differs from A only by a rig comment (another content hash, so other module names):
    loaded together in one FMPy process, each instance runs the vendored modules of its own unpacked
    folder, and both give the same displacement (same rig, same code: exactly equal)."""
    import subprocess
    import sys
    import textwrap

    from ballscrew_cosim.fmi.build import build_fmus
    from helpers import ROOT

    variant = tmp_path / "rig_variant.yaml"
    variant.write_text(rig_path.read_text() + "\n# same rig, another build\n")
    fmus = {"a": fmi3_fmus["BallScrewMechanical"],
            "b": build_fmus(tmp_path / "b", rig_path=variant, fmi_version=3)["BallScrewMechanical"]}
    dirs = {}
    for key, fmu in fmus.items():
        zipfile.ZipFile(fmu).extractall(tmp_path / key)
        dirs[key] = str(tmp_path / key)
    code = textwrap.dedent(f"""
        import sys
        from pathlib import Path
        from helpers.fmu import fmu3_slave, instantiate3
        for key, folder in {dirs!r}.items():
            log = []
            slave, refs, logger = fmu3_slave(folder, "BallScrewMechanical", log, instance=key)
            instantiate3(slave, logger)
            slave.enterInitializationMode(startTime=0.0)
            slave.exitInitializationMode()
            slave.doStep(0.0, 300.0)
            vendor = (Path(folder) / "resources" / "slavemodule.txt").read_text().strip() + "_src"
            adapter = sys.modules[vendor + ".ballscrew_mechanical.fmu_adapter"].__file__
            print("RESULT", key, Path(adapter).is_relative_to(folder), repr(slave.getFloat64([refs["displacement"]])[0]))
            slave.terminate()
            slave.freeInstance()
        """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, cwd=ROOT / "tests",
                          check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    results = {line.split()[1]: line.split()[2:] for line in proc.stdout.splitlines() if line.startswith("RESULT")}
    assert results["a"][0] == results["b"][0] == "True"  # each ran the modules of its own folder
    assert math.isfinite(float(results["a"][1])) and results["a"][1] == results["b"][1]
    entries = {k: (tmp_path / k / "resources" / "slavemodule.txt").read_text() for k in dirs}
    assert entries["a"] != entries["b"]
