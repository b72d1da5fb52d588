"""The built FMUs of each FMI version: valid for FMPy, units and structure in modelDescription.xml,
embedded files, the token of the native loader, rebuilt only when a source or the rig changes (and
never because of a build of the other version); FMI 3.0: arrays with the sizes of the coupling table
and the rig, the same names and units as the FMI 2.0 scalars."""
from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import textwrap
import zipfile

import numpy as np
import pytest
from helpers import ROOT
from helpers.fmu import fmus_of_version

pytestmark = [pytest.mark.slow, pytest.mark.subprocess, pytest.mark.fmu]

FMU_NAMES = ("BallScrewThermal", "BallScrewMechanical")
ELEMENT_INDEX = re.compile(r"\[(\d+)\]")
LIBRARY = {2: "pythonfmu", 3: "pythonfmu3"}


@pytest.fixture(scope="module")
def fmi3_fmus():
    return fmus_of_version(3)


def _md(fmu):
    from fmpy import read_model_description

    return read_model_description(str(fmu))


def _variables(fmu):
    return {v.name: v for v in _md(fmu).modelVariables}


def _scalar(version: int, array: str, element: int = 1) -> str:
    """The name of element ``element`` of an array variable: FMI 3 the array itself, FMI 2 its scalar
    (docs/fmu.md: ``spindle.T[i]``, ``ball[j].<field>``)."""
    if version == 3:
        return array
    if array.startswith("ball."):
        return f"ball[{element}].{array[len('ball.'):]}"
    return f"{array}[{element}]"


def test_fmpy_validate_reports_no_problem(fmus):
    from fmpy.validation import validate_fmu

    for name in FMU_NAMES:
        assert validate_fmu(str(fmus[name])) == [], name  # FMPy: XML schema, structure, units


def test_unit_definitions_and_display_units(fmus, version):
    for name in FMU_NAMES:
        md = _md(fmus[name])
        units = {u.name: {d.name: d for d in u.displayUnits} for u in md.unitDefinitions}
        # Celsius: K - 273.15 (definition); rpm: rad/s * 60 / (2 pi); mm, um: m * 1e3, 1e6
        assert units["K"]["degC"].factor == 1.0 and units["K"]["degC"].offset == -273.15
        assert math.isclose(units["rad/s"]["rpm"].factor, 60.0 / (2.0 * math.pi), rel_tol=1e-15)
        assert (units["m"]["mm"].factor, units["m"]["um"].factor) == (1e3, 1e6)
        variables = {v.name: v for v in md.modelVariables}
        for var in variables.values():
            assert var.description, var.name
            if var.type in ("Real", "Float64") and var.causality in ("input", "output"):
                assert var.unit, var.name
        expected = {_scalar(version, "spindle.T"): ("K", "degC"), "spindle_speed": ("rad/s", None),
                    _scalar(version, "nut_friction_curve.speed"): ("rad/s", "rpm"), "nut_position": ("m", "mm")}
        for n, (unit, display) in expected.items():
            assert variables[n].unit == unit and display in (None, variables[n].displayUnit), (name, n)
    mech = _variables(fmus["BallScrewMechanical"])
    assert (mech["displacement"].unit, mech["displacement"].displayUnit) == ("m", "um")
    semi_axis = mech[_scalar(version, "ball.semi_axis_a")]
    assert (semi_axis.unit, semi_axis.displayUnit) == ("m", "mm")
    assert _scalar(version, "ball.max_pressure", 168) in mech  # the rig's 168 balls


def test_initial_unknowns_and_default_experiment(fmus, version):
    """ModelStructure: an InitialUnknown for every output but the constant ones (initial exact: the
    friction-curve speeds, FMI 2.0 §2.2.8, FMI 3.0 §2.4.8); the thermal outputs depend on no input."""
    for name in FMU_NAMES:
        md = _md(fmus[name])
        outputs = [u.variable for u in md.outputs]
        assert [v.name for v in outputs] == [v.name for v in md.modelVariables if v.causality == "output"]
        exact = [v.name for v in outputs if v.variability == "constant" or v.initial == "exact"]
        assert {ELEMENT_INDEX.sub("", n) for n in exact} == {"nut_friction_curve.speed"}
        assert [u.variable.name for u in md.initialUnknowns] == [v.name for v in outputs if v.name not in exact]
        assert md.defaultExperiment.stopTime == "10800"
        if name == "BallScrewThermal" and version == 3:
            assert all(u.dependencies == [] for u in md.outputs)


def test_embedded_files_and_requirements(fmus, version, rig_path, tmp_path):
    """The slave's own modules (vendored: the front end, the rig), the FMI library, requirements of
    the third-party imports only; pythonfmu3's class finder finds the FMI 3.0 slave class."""
    for name in FMU_NAMES:
        with zipfile.ZipFile(fmus[name]) as zf:
            names = set(zf.namelist())
            requirements = zf.read("resources/requirements.txt").decode()
            assert "numpy>=1.26" in requirements and "pythonfmu" not in requirements
            assert zf.read("resources/rig.yaml") == rig_path.read_bytes()
            table = json.loads(zf.read("resources/coupling_nodes.json"))
            assert set(table) >= {"spindle", "nut", "counternut", "balls", "rig_sha256"}
            entry = zf.read("resources/slavemodule.txt").decode().strip()
            text = zf.read(f"resources/{entry}.py").decode()
        assert entry.startswith(f"{name}_") and entry.endswith(f"_fmi{version}")
        vendor = entry.rpartition("_fmi")[0] + "_src"  # build.vendor_package / build.entry_module
        assert {f"resources/{vendor}/ballscrew_rig/rig.py", f"resources/{vendor}/ballscrew_slave/guard.py",
                f"resources/{LIBRARY[version]}/fmi{version}slave.py"} <= names
        assert not any(n.startswith(f"resources/{LIBRARY[5 - version]}/") for n in names)  # not the other library
        if version == 3:
            from pythonfmu3.builder import get_class_name

            (tmp_path / f"{entry}.py").write_text(text)
            assert get_class_name(tmp_path / f"{entry}.py") == name
    mech_names = set(zipfile.ZipFile(fmus["BallScrewMechanical"]).namelist())
    assert not any("ballscrew_thermal" in n for n in mech_names)  # never imports thermal code
    assert any(n.endswith("_src/ballscrew_mechanical/model.py") for n in mech_names)
    assert not any(n.endswith("ballscrew_mechanical/plots.py") for n in mech_names)  # not reached by the slave


def test_coupling_table_matches_the_thermal_model(fmus, rig):
    from ballscrew_thermal import coupling_node_table

    table = json.loads(zipfile.ZipFile(fmus["BallScrewThermal"]).read("resources/coupling_nodes.json"))
    for key, nodes in coupling_node_table(rig).items():
        assert np.array_equal(np.asarray(table[key]), np.asarray(nodes, dtype=float).reshape(-1, 2))


def test_token_for_the_native_loader(fmus):
    for name in FMU_NAMES:
        token = zipfile.ZipFile(fmus[name]).read("resources/model_guid.txt").decode().strip()
        guid = _md(fmus[name]).guid
        assert guid and token == guid, name  # FMPy's guid is FMI 3's instantiationToken


def test_native_loader_beside_the_librarys_own(fmus, version):
    """<binary folder>/<id>.so is the native loader; the library's own binary (byte for byte the one
    pythonfmu(3) ships) is kept beside it."""
    import importlib
    from pathlib import Path

    from ballscrew_cosim.fmi.native import BINARY_FOLDER, KEPT_LIBRARY

    library = Path(importlib.import_module(LIBRARY[version]).__file__).parent
    shipped = (library / "resources" / BINARY_FOLDER[version] / "libpythonfmu-export.so").read_bytes()
    for name in FMU_NAMES:
        with zipfile.ZipFile(fmus[name]) as zf:
            assert zf.read(f"{BINARY_FOLDER[version]}/{KEPT_LIBRARY[version]}") == shipped
            assert zf.read(f"{BINARY_FOLDER[version]}/{name}.so") != shipped
            assert "resources/python_environment.txt" in zf.namelist()


def test_rebuilt_only_when_stale_and_versions_independent(fmus, version, tmp_path, rig_path):
    from ballscrew_cosim.fmi import build as fmu_build

    folder = ROOT / "fmus"
    before = {n: p.stat().st_mtime_ns for n, p in fmus.items()}
    again = fmu_build.build_fmus(folder, fmi_version=version)
    assert again == fmus
    assert {n: p.stat().st_mtime_ns for n, p in again.items()} == before  # up to date: untouched
    fmu_build.build_fmus(folder, fmi_version=5 - version)  # the other version's FMUs of the same folder ...
    assert {n: p.stat().st_mtime_ns for n, p in fmu_build.build_fmus(folder, fmi_version=version).items()} == before
    assert fmu_build.sources_hash(rig_path, 3) != fmu_build.sources_hash(rig_path, 2)  # ... have their own hash
    changed = tmp_path / "rig.yaml"
    changed.write_text(rig_path.read_text() + "\n# changed\n")
    assert fmu_build.sources_hash(changed, version) != fmu_build.sources_hash(rig_path, version)
    # each version's hash covers the front end and the slave modules of both versions, which every
    # FMU vendors (one vendor package, and so one compiled-kernel cache, for both versions)
    modules = set().union(*fmu_build.embedded_files(version).values())
    assert {"ballscrew_slave.guard", "ballscrew_thermal.fmi2_slave", "ballscrew_thermal.fmi3_slave",
            "ballscrew_mechanical.fmi2_slave", "ballscrew_mechanical.fmi3_slave"} <= modules


def _expected_arrays(rig) -> dict[str, dict[str, tuple[int, str]]]:
    """Per FMU: array name -> (size, causality), the sizes from the thermal model's coupling-node
    table, the rig's friction-curve speeds and ball count, and the mechanical model's beam elements,
    none of them read from the FMU."""
    from ballscrew_mechanical import MechanicalModel, MechanicalOptions
    from ballscrew_rig.friction_curve import friction_curve_speeds_rad_s
    from ballscrew_rig.vocabulary import COUPLING_COMPONENTS
    from ballscrew_slave.variables import BALL_OUTPUTS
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


def test_fmi_3_with_the_arrays_of_the_coupling_table(fmi3_fmus, rig):
    expected = _expected_arrays(rig)
    for name in FMU_NAMES:
        md = _md(fmi3_fmus[name])
        assert md.fmiVersion == "3.0" and md.coSimulation.modelIdentifier == name
        arrays = {v.name: v for v in md.modelVariables if v.dimensions}
        # exactly these arrays, one fixed dimension each, of the independent size
        assert {n: (int(v.dimensions[0].start), v.causality) for n, v in arrays.items()} == expected[name], name
        assert all(len(v.dimensions) == 1 and v.type == "Float64" for v in arrays.values())


def test_fmi_3_array_start_values_are_complete(fmi3_fmus, rig):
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


def test_fmi_3_names_and_units_as_in_fmi2(fmi3_fmus, built_fmus):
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


def test_cli_fmi_version(tmp_path, capsys):
    from ballscrew_cosim.cli import main

    assert main(["build-fmus", "--out", str(tmp_path / "fmus"), "--fmi-version", "4"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--fmi-version '4'" in err and "allowed: 2, 3" in err
    assert not (tmp_path / "fmus").exists()  # refused before anything was written


def test_two_builds_of_the_same_code_share_one_vendor_package_in_one_process(fmi3_fmus, tmp_path, rig_path):
    """Build B differs from A only by a rig comment (another FMU, the same code, so the same module
    names, ``build.code_tag``): loaded together in one FMPy process, B's instance runs the modules A's
    loaded (from A's folder), and both give the same displacement (same rig, same code: exactly equal)."""
    from ballscrew_cosim.fmi.build import build_fmus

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
            vendor = (Path(folder) / "resources" / "slavemodule.txt").read_text().strip().rpartition("_fmi")[0] + "_src"
            adapter = sys.modules[vendor + ".ballscrew_mechanical.fmu_adapter"].__file__
            print("RESULT", key, Path(adapter).is_relative_to(folder), repr(slave.getFloat64([refs["displacement"]])[0]))
            slave.terminate()
            slave.freeInstance()
        """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, cwd=ROOT / "tests",
                          check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    results = {line.split()[1]: line.split()[2:] for line in proc.stdout.splitlines() if line.startswith("RESULT")}
    assert results["a"][0] == "True" and results["b"][0] == "False"  # B ran the modules A loaded
    assert math.isfinite(float(results["a"][1])) and results["a"][1] == results["b"][1]
    entries = {k: (tmp_path / k / "resources" / "slavemodule.txt").read_text() for k in dirs}
    assert entries["a"] == entries["b"]
