"""The built FMUs: valid for FMPy, units and structure in modelDescription.xml, embedded files,
rebuilt only when a source or the rig changes."""
from __future__ import annotations

import json
import zipfile

from lxml import etree


def test_fmpy_validate_reports_no_problem(built_fmus):
    from fmpy.validation import validate_fmu

    for name, path in built_fmus.items():
        assert validate_fmu(str(path)) == [], name


def _md(path):
    with zipfile.ZipFile(path) as zf:
        return etree.fromstring(zf.read("modelDescription.xml"))


def test_units_initial_unknowns_and_default_experiment(built_fmus):
    for name, path in built_fmus.items():
        root = _md(path)
        units = {u.get("name"): u for u in root.find("UnitDefinitions")}
        assert units["K"].find("DisplayUnit").get("name") == "degC"
        assert float(units["K"].find("DisplayUnit").get("offset")) == -273.15
        assert "rpm" in [d.get("name") for d in units["rad/s"].findall("DisplayUnit")]
        assert {"mm", "um"} <= {d.get("name") for d in units["m"].findall("DisplayUnit")}
        outputs = [u.get("index") for u in root.find("ModelStructure/Outputs")]
        initial = [u.get("index") for u in root.find("ModelStructure/InitialUnknowns")]
        scalars = root.find("ModelVariables").findall("ScalarVariable")
        # FMI 2.0 §2.2.8: every output but those with initial = exact (constant ones: the friction curve speeds)
        exact = {i for i in outputs if scalars[int(i) - 1].get("variability") == "constant"
                 or scalars[int(i) - 1].get("initial") == "exact"}
        assert outputs and initial == [i for i in outputs if i not in exact]
        assert root.find("DefaultExperiment").get("stopTime") == "10800"
        variables = root.find("ModelVariables").findall("ScalarVariable")
        for sv in variables:
            assert sv.get("description"), sv.get("name")
            real = sv.find("Real")
            if real is not None and sv.get("causality") in ("input", "output"):
                assert real.get("unit"), sv.get("name")
        by_name = {sv.get("name"): sv for sv in variables}
        assert by_name["spindle.T[1]"].find("Real").get("displayUnit") == "degC"
        assert by_name["spindle_speed"].find("Real").get("unit") == "rad/s"
    mech = {sv.get("name"): sv for sv in _md(built_fmus["BallScrewMechanical"]).find("ModelVariables")}
    assert mech["displacement"].find("Real").get("displayUnit") == "um"
    assert "ball[168].max_pressure" in mech


def test_embedded_files_and_requirements(built_fmus, rig_path):
    for name, path in built_fmus.items():
        with zipfile.ZipFile(path) as zf:
            names = set(zf.namelist())
            assert "resources/requirements.txt" in names
            assert "numpy>=1.26" in zf.read("resources/requirements.txt").decode()
            assert zf.read("resources/rig.yaml") == rig_path.read_bytes()
            table = json.loads(zf.read("resources/coupling_nodes.json"))
            assert set(table) >= {"spindle", "nut", "counternut", "balls", "rig_sha256"}
            entry = zf.read("resources/slavemodule.txt").decode().strip()
            assert entry.startswith(f"{name}_") and f"resources/{entry}.py" in names
            assert f"resources/{entry}_src/ballscrew_rig/rig.py" in names
    mech_names = set(zipfile.ZipFile(built_fmus["BallScrewMechanical"]).namelist())
    assert not any("ballscrew_thermal" in n for n in mech_names)  # never imports thermal code
    assert any(n.endswith("_src/ballscrew_mechanical/model.py") for n in mech_names)
    assert not any(n.endswith("ballscrew_mechanical/plots.py") for n in mech_names)  # not reached by the slave


def test_coupling_table_matches_the_thermal_model(built_fmus, rig):
    import numpy as np
    from ballscrew_thermal import coupling_node_table

    table = json.loads(zipfile.ZipFile(built_fmus["BallScrewThermal"]).read("resources/coupling_nodes.json"))
    for key, nodes in coupling_node_table(rig).items():
        assert np.array_equal(np.asarray(table[key]), np.asarray(nodes, dtype=float).reshape(-1, 2))


def test_rebuilt_only_when_stale(built_fmus, tmp_path, rig_path):
    from ballscrew_cosim.fmi import build as fmu_build

    folder = next(iter(built_fmus.values())).parent
    before = {n: p.stat().st_mtime_ns for n, p in built_fmus.items()}
    again = fmu_build.build_fmus(folder)
    assert {n: p.stat().st_mtime_ns for n, p in again.items()} == before  # up to date: untouched
    changed = tmp_path / "rig.yaml"
    changed.write_text(rig_path.read_text() + "\n# changed\n")
    assert fmu_build.sources_hash(changed) != fmu_build.sources_hash(rig_path)
