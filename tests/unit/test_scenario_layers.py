"""The scenario and the rig data sit below the run stage, and each choice they share is one
definition in ``ballscrew_rig.vocabulary`` (the layering and the vocabulary rules of the code)."""
import ast
from pathlib import Path
from typing import get_args

import pytest

ROOT = Path(__file__).resolve().parents[2]
ABOVE_THE_SCENARIO = ("run", "cli", "api", "results", "sweep", "calibration", "uncertainty", "plots",
                      "output_folder")


def _imported(path: Path, package: str) -> set[str]:
    """Absolute names of every import in ``path`` (function bodies included), ``package`` its package."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            base = package.split(".")[:len(package.split(".")) - node.level + 1] if node.level else []
            module = ".".join(base + ([node.module] if node.module else []))
            names.add(module)
            names.update(f"{module}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
    return names


@pytest.mark.parametrize("path", sorted((ROOT / "master/ballscrew_cosim/scenario").glob("*.py")), ids=lambda p: p.name)
def test_the_scenario_imports_nothing_above_it(path):
    # the scenario package (layer 4) may import the coupling, the models and the rig, never a stage above it
    upward = sorted(name for name in _imported(path, "ballscrew_cosim.scenario")
                    if any(name == f"ballscrew_cosim.{up}" or name.startswith(f"ballscrew_cosim.{up}.")
                           for up in ABOVE_THE_SCENARIO))
    assert upward == []


@pytest.mark.parametrize("path", sorted((ROOT / "rig_src/ballscrew_rig").glob("*.py")), ids=lambda p: p.name)
def test_the_rig_package_imports_nothing_of_ours(path):
    ours = sorted(name for name in _imported(path, "ballscrew_rig")
                  if name.split(".")[0] in ("ballscrew_cosim", "ballscrew_thermal", "ballscrew_mechanical"))
    assert ours == []


def test_thermal_parameters_are_the_vocabulary():
    from ballscrew_cosim.scenario import ThermalSettings
    from ballscrew_rig.rig import Contact
    from ballscrew_rig.rig_thermal import ThermalParameterSet, ThermalParameterSets
    from ballscrew_rig.vocabulary import THERMAL_PARAMETER_NAMES, THERMAL_PARAMETER_SETS

    assert tuple(ThermalParameterSet.model_fields) == THERMAL_PARAMETER_NAMES and len(THERMAL_PARAMETER_NAMES) == 11
    assert set(ThermalParameterSets.model_fields) == set(THERMAL_PARAMETER_SETS) == {"literature", "calibrated"}
    overrides = ThermalSettings.model_fields["parameter_overrides"].annotation
    assert get_args(get_args(overrides)[0]) == THERMAL_PARAMETER_NAMES
    assert get_args(ThermalSettings.model_fields["parameters"].annotation) == THERMAL_PARAMETER_SETS
    # a contact's coefficient is an alpha_* parameter without its unit suffix (thesis Table 5)
    contact = get_args(Contact.model_fields["parameter"].annotation)
    assert {f"{name}_W_m2K" for name in contact} == {n for n in THERMAL_PARAMETER_NAMES if n.startswith("alpha_")}


def test_every_backend_option_offers_the_vocabulary():
    from ballscrew_cosim.cli import build_parser
    from ballscrew_rig.vocabulary import BACKENDS, DEFAULT_BACKEND

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for command, default in (("run", DEFAULT_BACKEND), ("convergence", "inprocess"), ("regress", None)):
        option = next(a for a in sub.choices[command]._actions if a.dest == "backend")
        assert tuple(option.choices) == BACKENDS and option.default == default, command
