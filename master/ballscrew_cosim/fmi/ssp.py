"""An SSP 1.0 package of two FMUs in the UH coupling: ``SystemStructure.ssd`` with plain one-to-one
connections, one SSV parameter file per component, both FMUs in ``resources/``.

SSP 1.0 connectors have no dimension and are named after the FMU variable they stand for, so an
FMI 3.0 array (``spindle.T``, one variable) is one ``ssc:Real`` connector joined array to array,
an FMI 2.0 array one connector per element scalar (``spindle.T[1]``); both stay valid against the
SSP 1.0 schema. Where the tools look for the step, parameters and start values: :func:`write_ssp`.
"""
from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

from lxml import etree

from ballscrew_slave.variables import THERMAL_CYCLE_OUTPUTS
from ballscrew_rig.vocabulary import SENSOR_NAMES

from ..files import is_no_space, no_space_error
from .calls import FloatVariable
from .variables import MECHANICAL_FMU, MECHANICAL_OUTPUT_FMI, THERMAL_FMU, coupling_variables, curve_variable

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
THERMAL, MECHANICAL = "thermal", "mechanical"
FMU_NAMES = {THERMAL: THERMAL_FMU, MECHANICAL: MECHANICAL_FMU}
PARAMETER_SET = "scenario"
SENSORS = list(SENSOR_NAMES)
OBSERVED_OUTPUTS = {THERMAL: SENSORS,
                    MECHANICAL: [MECHANICAL_OUTPUT_FMI["displacement_m"], MECHANICAL_OUTPUT_FMI["preload_force_N"]]}


@dataclass(frozen=True)
class CoupledSystem:
    """What a package of the two FMUs holds besides the FMUs."""

    name: str
    """System structure name."""
    description: str
    node_counts: dict[str, int]
    """Coupling nodes per component (the table embedded in the FMUs)."""
    curve_points: int
    """Nut friction curve torques connected mechanical -> thermal (0: the curve is not connected)."""
    fmi_version: int
    stop_time_s: float
    step_s: float
    """Fixed communication step [s]."""
    parameters: dict[str, dict[str, object]]
    """Component -> FMU variable -> parameter (or input start) value."""


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def connector_names(variable: FloatVariable, fmi_version: int) -> tuple[str, ...]:
    """The connectors of a variable: FMI 3.0 one per variable (an array too), FMI 2.0 one per scalar."""
    return (variable.name,) if fmi_version == 3 else variable.fmi2_names


def connections(node_counts: dict[str, int], curve_points: int,
                fmi_version: int = 2) -> list[tuple[str, str, str, str]]:
    """(start element, start connector, end element, end connector) of the UH coupling
    (``curve_points``: K, the number of friction curve speeds of the rig; 0: the curve is not connected)."""
    temperatures = [n for v in coupling_variables(node_counts) for n in connector_names(v, fmi_version)]
    curve = connector_names(curve_variable("torque", curve_points), fmi_version) if curve_points else ()
    out = [(THERMAL, name, MECHANICAL, name) for name in temperatures]
    out += [(MECHANICAL, name, THERMAL, name) for name in curve]
    out += [(THERMAL, output, MECHANICAL, mechanical_input) for output, mechanical_input, _, _ in THERMAL_CYCLE_OUTPUTS]
    return out


def connectors(node_counts: dict[str, int], curve_points: int,
               fmi_version: int = 2) -> dict[str, list[tuple[str, str]]]:
    """(name, kind) of every connector per component: the coupling ones, then the observed outputs."""
    out: dict[str, list[tuple[str, str]]] = {THERMAL: [], MECHANICAL: []}
    for a, ac, b, bc in connections(node_counts, curve_points, fmi_version):
        out[a].append((ac, "output"))
        out[b].append((bc, "input"))
    for name, outputs in OBSERVED_OUTPUTS.items():
        out[name] += [(o, "output") for o in outputs]
    return out


def fmu_start_values(fmu_path: Path) -> dict[str, str]:
    """Start value (as written in modelDescription.xml) of every FMU variable that has one: FMI 2.0
    ``<ScalarVariable><Real start>``, FMI 3.0 ``<Float64 start>`` or (String) ``<String><Start value>``."""
    with zipfile.ZipFile(fmu_path) as zf:
        root = etree.fromstring(zf.read("modelDescription.xml"))
    out = {}
    for v in root.find("ModelVariables"):
        if not isinstance(v.tag, str):  # a comment
            continue
        typed = v[0] if v.tag == "ScalarVariable" else v
        start = typed.find("Start")
        value = typed.get("start") if start is None else start.get("value")
        if value is not None:
            out[v.get("name")] = value
    return out


def _ssv_literal(value: object) -> tuple[str, str]:
    """(SSV type element, value attribute) of a Python parameter value."""
    if isinstance(value, bool):
        return "Boolean", "true" if value else "false"
    if isinstance(value, int):
        return "Integer", str(value)
    if isinstance(value, float):
        return "Real", repr(value)
    return "String", str(value)


def _ssv(values: dict[str, object], start_values: dict[str, str]) -> bytes:
    """The SSV parameter set of one component.

    String values equal to the FMU's start value are left out: FMPy's runner cannot set strings.
    """
    root = etree.Element(_q("ssv", "ParameterSet"), nsmap={"ssv": NS["ssv"]}, version="1.0", name=PARAMETER_SET)
    params = etree.SubElement(root, _q("ssv", "Parameters"))
    for key, value in values.items():
        kind, literal = _ssv_literal(value)
        if kind == "String" and start_values.get(key) == literal:
            continue
        p = etree.SubElement(params, _q("ssv", "Parameter"), name=key)
        etree.SubElement(p, _q("ssv", kind), value=literal)
    return etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")


def _component(elements: etree._Element, name: str, kinds: list[tuple[str, str]]) -> None:
    """One FMU component: its connectors and the binding of its SSV file."""
    comp = etree.SubElement(elements, _q("ssd", "Component"), name=name, type="application/x-fmu-sharedlibrary",
                            source=f"resources/{FMU_NAMES[name]}.fmu")
    conns = etree.SubElement(comp, _q("ssd", "Connectors"))
    for cname, kind in kinds:
        etree.SubElement(etree.SubElement(conns, _q("ssd", "Connector"), name=cname, kind=kind), _q("ssc", "Real"))
    bindings = etree.SubElement(comp, _q("ssd", "ParameterBindings"))
    etree.SubElement(bindings, _q("ssd", "ParameterBinding"), type="application/x-ssp-parameter-set",
                     source=f"resources/{name}.ssv")


def _default_experiment(root: etree._Element, duration_s: float, step_s: float) -> None:
    """Start and stop time, and the fixed communication step as the OSP algorithm annotation."""
    experiment = etree.SubElement(root, _q("ssd", "DefaultExperiment"), startTime="0.0", stopTime=repr(duration_s))
    annotation = etree.SubElement(etree.SubElement(experiment, _q("ssd", "Annotations")), _q("ssc", "Annotation"),
                                  type="com.opensimulationplatform")
    algorithm = etree.SubElement(annotation, _q("osp", "Algorithm"))
    etree.SubElement(algorithm, _q("osp", "FixedStepAlgorithm"), baseStepSize=repr(step_s))


def _ssd(system: CoupledSystem) -> bytes:
    root = etree.Element(_q("ssd", "SystemStructureDescription"), nsmap=dict(NS), version="1.0",
                         name=f"ballscrew_{system.name}")
    system_el = etree.SubElement(root, _q("ssd", "System"), name="ballscrew_uh", description=system.description)
    elements = etree.SubElement(system_el, _q("ssd", "Elements"))
    for name, kinds in connectors(system.node_counts, system.curve_points, system.fmi_version).items():
        _component(elements, name, kinds)
    connections_el = etree.SubElement(system_el, _q("ssd", "Connections"))
    for a, ac, b, bc in connections(system.node_counts, system.curve_points, system.fmi_version):
        etree.SubElement(connections_el, _q("ssd", "Connection"), startElement=a, startConnector=ac,
                         endElement=b, endConnector=bc)
    _default_experiment(root, system.stop_time_s, system.step_s)
    return etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")


def default_experiment(ssp_path: Path) -> tuple[float, float]:
    """(stop time, fixed communication step) of an exported package, for tools that take them as arguments."""
    with zipfile.ZipFile(ssp_path) as zf:
        root = etree.fromstring(zf.read("SystemStructure.ssd"))
    experiment = root.find("ssd:DefaultExperiment", NS)
    algorithm = experiment.find(".//osp:FixedStepAlgorithm", NS)
    return float(experiment.get("stopTime")), float(algorithm.get("baseStepSize"))


def fmpy_parameter_set(ssp_path: Path):
    """The package's parameter sets as the one ``parameter_set`` FMPy's ``simulate_ssp`` takes.

    FMPy's runner applies no ParameterBinding, only that argument, with names
    ``component.variable``; its Boolean setter wants a Python bool (it turns any string into true)
    and it cannot set strings, so a scenario whose string parameters differ from the FMUs' start
    values (another mapping, friction model or load job) does not run in it.
    """
    from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd

    params = ParameterSet(name=PARAMETER_SET)
    for comp in read_ssd(str(ssp_path)).system.elements:
        for binding in comp.parameterBindings:
            for values in binding.parameterValues:
                params.parameters += [Parameter(name=f"{comp.name}.{p.name}", type=p.type,
                                                value=p.value == "true" if p.type == "Boolean" else p.value)
                                      for p in values.parameters]
    return params


def fmi_version_of(fmu_path: Path) -> str:
    """The ``fmiVersion`` attribute of an FMU's modelDescription.xml (``"2.0"``, ``"3.0"``)."""
    with zipfile.ZipFile(fmu_path) as zf:
        return etree.fromstring(zf.read("modelDescription.xml")).get("fmiVersion")


def write_ssp(system: CoupledSystem, out_path: Path, fmus: dict[str, Path]) -> Path:
    """Write the package (``out_path``, a previous file there is kept on failure) and return its path.

    Where the tools look (read in their sources):

    - communication step: ``ssd:DefaultExperiment`` (start and stop time) carries the OSP annotation
      ``osp:Algorithm/osp:FixedStepAlgorithm baseStepSize``, which libcosim's ``from_ssp_file`` reads
      (libcosim ``src/cosim/ssp/ssp_parser.cpp``); SSP 1.0 has no standard step attribute, FMPy and ecos
      take the step as an argument (:func:`default_experiment`).
    - parameters: both SSV files hold one ParameterSet named :data:`PARAMETER_SET` with the FMU variable
      names; libcosim applies the first binding of each component, ecos merges the sets by name
      (``init(parameter_set=PARAMETER_SET)``, ecos ``src/ecos/ssp/ssp.cpp``), FMPy's ``simulate_ssp``
      applies only its ``parameter_set`` argument (:func:`fmpy_parameter_set`).
    - start: libcosim and ecos pass the FMUs' initial outputs to the inputs before the first step; FMPy's
      runner sets every connector to 0.0 (a connected friction curve then reaches the thermal FMU as NaN).
    - observed outputs (:data:`OBSERVED_OUTPUTS`) are unconnected output connectors, which FMPy records.
    """
    tmp = out_path.with_suffix(".ssp.part")
    try:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("SystemStructure.ssd", _ssd(system))
            for name, fmu in FMU_NAMES.items():
                zf.write(fmus[fmu], f"resources/{fmu}.fmu")
                zf.writestr(f"resources/{name}.ssv", _ssv(system.parameters[name], fmu_start_values(fmus[fmu])))
        tmp.replace(out_path)
    except BaseException as exc:
        tmp.unlink(missing_ok=True)   # the previous package (if any) is kept as it was
        if is_no_space(exc):
            raise no_space_error(out_path, exc, "no part of the package is left; a previous file there is kept") \
                from None
        raise
    return out_path
