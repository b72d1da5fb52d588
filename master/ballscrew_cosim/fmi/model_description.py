"""The builders' modelDescription.xml post-processed with lxml, FMI 2.0 and 3.0 in one pass: unit
definitions with display units, units on every real variable, the initial unknowns of
``ModelStructure`` (FMI 2.0 §2.2.8, FMI 3.0 §2.4.8), a default experiment, and the GUID /
instantiation token copied to ``resources/model_guid.txt`` for the native loader's check.
"""
from __future__ import annotations

import os
import time
import zipfile
from pathlib import Path
from typing import Any, Callable

from ballscrew_rig.units import KELVIN_OFFSET_K, RAD_S_TO_RPM

from .variables import MECHANICAL_FMU, MECHANICAL_OUTPUT_FMI, THERMAL_FMU

NO_DIRECT_FEEDTHROUGH = (THERMAL_FMU,)
"""FMUs whose outputs depend on no input of the same step (``dependencies=""``)."""
GUID_FILE = "resources/model_guid.txt"
TOKEN_ATTRIBUTE = {2: "guid", 3: "instantiationToken"}
"""The attribute the native loader checks against fmi2Instantiate's GUID / fmi3InstantiateCoSimulation's token."""

# unit name -> (base-unit exponents, [(display unit, factor, offset)])
UNIT_DEFINITIONS = {
    "K": ({"K": 1}, [("degC", 1.0, -KELVIN_OFFSET_K)]),
    "rad/s": ({"rad": 1, "s": -1}, [("rpm", RAD_S_TO_RPM, 0.0)]),
    "rad/s2": ({"rad": 1, "s": -2}, [("rpm/s", RAD_S_TO_RPM, 0.0)]),
    "rad": ({"rad": 1}, [("deg", 180.0 / 3.141592653589793, 0.0)]),
    "m": ({"m": 1}, [("mm", 1000.0, 0.0), ("um", 1.0e6, 0.0)]),
    "N": ({"kg": 1, "m": 1, "s": -2}, []),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, []),
    "W": ({"kg": 1, "m": 2, "s": -3}, []),
    "J": ({"kg": 1, "m": 2, "s": -2}, []),
    "s": ({"s": 1}, [("min", 1.0 / 60.0, 0.0), ("h", 1.0 / 3600.0, 0.0)]),
    "Pa": ({"kg": 1, "m": -1, "s": -2}, [("MPa", 1.0e-6, 0.0)]),
    "W/(m2.K)": ({"kg": 1, "s": -3, "K": -1}, []),
    "1": ({}, []),
}
DEFAULT_DISPLAY = {"K": "degC", "rad/s": "rpm", "rad": "deg", "Pa": "MPa"}
DISPLAY_OVERRIDES = {("m", MECHANICAL_OUTPUT_FMI["displacement_m"]): "um"}
"""(unit, variable name) -> display unit where it is not the unit's default (lengths: mm)."""
DEFAULT_EXPERIMENT = {THERMAL_FMU: {"startTime": "0", "stopTime": "10800", "stepSize": "1"},
                      MECHANICAL_FMU: {"startTime": "0", "stopTime": "10800", "stepSize": "300"}}




def _fmi2_reals(variables: Any, units: dict[str, str]) -> list[tuple[Any, str, str | None]]:
    """(``Real`` element, name, unit) of every ScalarVariable; reals not in ``units`` get none."""
    return [(sv.find("Real"), sv.get("name"), units.get(sv.get("name"))) for sv in variables.findall("ScalarVariable")
            if sv.find("Real") is not None]


def _fmi3_reals(variables: Any, units: dict[str, str]) -> list[tuple[Any, str, str | None]]:
    """(``Float64`` element, name, unit); one not in ``units`` (the front end's own ``time``) keeps its unit."""
    return [(var, var.get("name"), units.get(var.get("name"), var.get("unit"))) for var in variables.findall("Float64")]


def _fmi2_initial_unknowns(structure: Any, variables: Any, name: str) -> None:
    """``ModelStructure/InitialUnknowns/Unknown index=`` (1-based ScalarVariable index)."""
    from lxml import etree

    for old in structure.findall("InitialUnknowns"):
        structure.remove(old)
    outputs = structure.find("Outputs")
    initial = etree.SubElement(structure, "InitialUnknowns")
    scalars = variables.findall("ScalarVariable")
    if outputs is not None:
        for unknown in outputs.findall("Unknown"):
            if name in NO_DIRECT_FEEDTHROUGH:
                unknown.set("dependencies", "")
            if computed_at_initialisation(scalars[int(unknown.get("index")) - 1]):
                etree.SubElement(initial, "Unknown", index=unknown.get("index"))


def _fmi3_initial_unknowns(structure: Any, variables: Any, name: str) -> None:
    """``ModelStructure/InitialUnknown valueReference=`` after every ``Output`` (the FMUs have no
    ContinuousStateDerivative, ClockedState or EventIndicator)."""
    from lxml import etree

    for old in structure.findall("InitialUnknown"):
        structure.remove(old)
    by_reference = {var.get("valueReference"): var for var in variables}
    for output in structure.findall("Output"):
        if name in NO_DIRECT_FEEDTHROUGH:
            output.set("dependencies", "")
        if computed_at_initialisation(by_reference[output.get("valueReference")]):
            etree.SubElement(structure, "InitialUnknown", valueReference=output.get("valueReference"))


VERSION_PARTS: dict[int, tuple[Callable[..., Any], Callable[..., None]]] = {
    2: (_fmi2_reals, _fmi2_initial_unknowns), 3: (_fmi3_reals, _fmi3_initial_unknowns)}
"""FMI version -> (its real variables with their units, its initial unknowns): where the two differ."""


def postprocess_model_description(fmu: Path, name: str, units: dict[str, str], fmi_version: int) -> None:
    """Units, display units, initial unknowns and DefaultExperiment in an FMU's modelDescription.xml.

    Parameters
    ----------
    fmu
        The built FMU, rewritten in place.
    name
        Model identifier.
    units
        Variable name -> unit (``ballscrew_slave.spec.unit_of``).
    fmi_version
        2 or 3.
    """
    from lxml import etree

    reals, initial_unknowns = VERSION_PARTS[fmi_version]
    entries = _zip_entries(fmu)
    root = etree.fromstring(entries["modelDescription.xml"], etree.XMLParser(remove_blank_text=True))
    variables = root.find("ModelVariables")
    used_units: set[str] = set()
    for element, var_name, unit in reals(variables, units):
        if unit is not None:
            _set_unit(element, var_name, unit)
            used_units.add(unit)
    _put_units_and_experiment(root, name, used_units)
    initial_unknowns(root.find("ModelStructure"), variables, name)
    entries["modelDescription.xml"] = etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")
    entries[GUID_FILE] = root.get(TOKEN_ATTRIBUTE[fmi_version]).encode() + b"\n"
    _write_zip(fmu, entries)


def display_unit(name: str, unit: str) -> str | None:
    """Display unit of a variable (FMI 2.0 and 3.0 alike): the unit's default, lengths in mm but
    :data:`DISPLAY_OVERRIDES`; None: the unit itself."""
    return DISPLAY_OVERRIDES.get((unit, name), "mm" if unit == "m" else DEFAULT_DISPLAY.get(unit))


def _set_unit(element, name: str, unit: str) -> None:
    """``unit`` and ``displayUnit`` attributes of a ``Real`` (FMI 2.0) or ``Float64`` (FMI 3.0) element."""
    element.set("unit", unit)
    display = display_unit(name, unit)
    if display:
        element.set("displayUnit", display)


def _put_units_and_experiment(root, name: str, used_units: set[str]) -> None:
    """``UnitDefinitions`` (after ``CoSimulation``) and ``DefaultExperiment`` (after ``LogCategories``):
    the element order and the unit schema are the same in FMI 2.0 and 3.0."""
    from lxml import etree

    for old in root.findall("UnitDefinitions"):
        root.remove(old)
    units_el = etree.Element("UnitDefinitions")
    for unit in sorted(used_units):
        exps, displays = UNIT_DEFINITIONS[unit]
        u = etree.SubElement(units_el, "Unit", name=unit)
        etree.SubElement(u, "BaseUnit", **{k: str(v) for k, v in exps.items()})
        for dname, factor, offset in displays:
            attrs = {"name": dname, "factor": repr(factor)}
            if offset:
                attrs["offset"] = repr(offset)
            etree.SubElement(u, "DisplayUnit", **attrs)
    root.find("CoSimulation").addnext(units_el)

    for old in root.findall("DefaultExperiment"):
        root.remove(old)
    anchor = root.find("LogCategories") if root.find("LogCategories") is not None else units_el
    anchor.addnext(etree.Element("DefaultExperiment", **DEFAULT_EXPERIMENT[name]))


def _zip_entries(fmu: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(fmu) as zf:
        return {i.filename: zf.read(i.filename) for i in zf.infolist()}


def _write_zip(fmu: Path, entries: dict[str, bytes]) -> None:
    tmp = fmu.with_suffix(".tmp")
    try:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            for fname, data in entries.items():
                info = zipfile.ZipInfo(fname, date_time=time.localtime()[:6])
                info.compress_type = zipfile.ZIP_DEFLATED
                # rw-r--r-- (rwxr-xr-x for the shared libraries): unpacked, the umask decides (writestr's 0600 did not)
                info.external_attr = (0o755 if fname.endswith(".so") else 0o644) << 16
                zf.writestr(info, data)
        os.replace(tmp, fmu)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def computed_at_initialisation(variable) -> bool:
    """Whether an output belongs to the initial unknowns of ``ModelStructure`` (FMI 2.0 §2.2.8, the
    same rule in FMI 3.0: the outputs with ``initial`` approx or calculated; an output's default is
    calculated, exact if constant). ``variable``: a ``ScalarVariable`` (FMI 2.0) or a typed variable
    element such as ``Float64`` (FMI 3.0)."""
    default = "exact" if variable.get("variability") == "constant" else "calculated"
    return variable.get("initial", default) in ("approx", "calculated")
