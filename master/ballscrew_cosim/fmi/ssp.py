"""``ballscrew export-ssp``: the UH coupling of a scenario as an SSP 1.0 package.

The package holds both FMUs (``resources/*.fmu``) of the scenario's FMI version (``fmu.fmi_version``),
one SSV parameter file per component and ``SystemStructure.ssd`` with plain one-to-one connections:
coupling temperatures thermal -> mechanical, the nut friction torque curve mechanical -> thermal
(the friction feedback of issue 11: :func:`curve_points`), and the cycle's nut position and peak
speed thermal -> mechanical.

FMI 3.0 FMUs (issue 14): SSP 1.0 (and 1.1) connectors have no dimension (their types are Real,
Integer, Boolean, String, Enumeration, Binary, each one value), and a connector is named after the
FMU variable it stands for. An FMI 3.0 array is one variable (``spindle.T``, 576 values), and its
elements are no variables at all, so per-element connectors (``spindle.T[1]``, as for FMI 2.0)
would name nothing in the FMU. The option taken: one ``ssc:Real`` connector per array, named after
the array variable, connected array to array (``spindle.T`` -> ``spindle.T``); its size is the
FMU's (``<Dimension start>`` in both modelDescriptions, equal by construction). This stays valid
against the SSP 1.0 schema; a tool must move the whole array through such a connection. A plain SSP has no signal source, so the thermal FMU runs in its internal-cycle mode
(it follows the scenario's pendulum cycle itself, the discretisation of ``ballscrew run``). The
mechanical FMU's ``sensor_holder_temperature`` (our master: the mean of T3 and T4) stays at its
start value, the initial temperature: a one-to-one connection cannot form a mean, and only the
MTPlus displacement and the preload are observed here.

Where the tools look (read in their sources):

- communication step: ``ssd:DefaultExperiment`` (start and stop time, :func:`package_experiment`)
  carries the OSP annotation ``osp:Algorithm/osp:FixedStepAlgorithm baseStepSize`` = the scenario's
  exchange step (NUH: the thermal increment, one step past the duration), which
  libcosim's ``from_ssp_file`` reads (libcosim ``src/cosim/ssp/ssp_parser.cpp``). SSP 1.0 has no
  standard step attribute; FMPy and ecos take the step as an argument (:func:`default_experiment`).
- parameters: both SSV files hold one ParameterSet of the same name (:data:`PARAMETER_SET`) with
  the FMU variable names. libcosim applies the first binding of each component; ecos merges the
  sets of all components by name and applies them at ``init(parameter_set=PARAMETER_SET)``
  (ecos ``src/ecos/ssp/ssp.cpp``); FMPy's ``simulate_ssp`` applies no binding (only its
  ``parameter_set`` argument, names ``component.variable``).
- start: libcosim and ecos pass the FMUs' initial outputs (the initial temperature) to the inputs
  before the first step. FMPy's ``simulate_ssp`` sets every connector to 0.0 and reads no start
  value, so its first mechanical solve sees 0 K and reports NaN: harmless with the unscaled
  Stribeck table, whose package does not connect the curve (:func:`curve_points`); with feedback the
  NaN curve reaches the thermal FMU, which refuses it, so such a package does not run in FMPy's
  runner (nor could it: the friction sources and scalings are strings, which FMPy cannot set:
  :func:`fmpy_parameter_set`).
- observed outputs: the virtual sensors and the mechanical results are unconnected output
  connectors, so tools that record connectors (FMPy) report them.
"""
from __future__ import annotations

import math
import zipfile
from pathlib import Path

from lxml import etree

from ballscrew_rig import UserInputError
from ballscrew_rig.vocabulary import SENSOR_NAMES

from ballscrew_rig.friction_curve import friction_curve_speeds_rad_s

from .backend import (FloatVariable, coupling_variables, curve_variable, mechanical_parameters_fmi,
                      read_coupling_table, thermal_parameters_fmi)
from ..coupling.protocol import COUPLING_COMPONENTS
from ..output_folder import is_no_space, no_space_error
from ..scenario import Scenario

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
THERMAL, MECHANICAL = "thermal", "mechanical"
FMU_NAMES = {THERMAL: "BallScrewThermal", MECHANICAL: "BallScrewMechanical"}
PARAMETER_SET = "scenario"
SENSORS = list(SENSOR_NAMES)
OBSERVED_OUTPUTS = {THERMAL: SENSORS, MECHANICAL: ["displacement", "preload_force"]}


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def package_experiment(scenario: Scenario) -> tuple[float, float]:
    """(stop time, fixed communication step) [s] of the scenario's package: (duration, exchange step);
    NUH: (duration + h, h) with h the thermal time increment (``duration / ceil(duration / increment)``).

    The tools step both FMUs and then transfer the outputs (Jacobi), so the mechanics shows the
    temperatures and the nut position of one step before. NUH's one exchange as the step showed the
    cold mechanics at the stop time. NUH does not feed friction back and the thermal FMU follows the
    cycle exactly on its increment grid whatever the step, so the package steps at the increment and
    ends one increment after the duration: a host run to the stop time shows the warm mechanics of
    NUH exactly (the temperatures and position at the duration); the thermal outputs at the stop time
    are one increment later, those at the duration are the row before. The mechanics is solved once
    per increment on the way. With friction feedback the thermal FMU then gets the curve every
    increment (UH at the increment), where ``ballscrew run``'s NUH holds the cold curve over the run.
    """
    if scenario.coupling.algorithm == "nuh":
        step = scenario.duration_s / math.ceil(scenario.duration_s / scenario.thermal.time_increment_s - 1e-9)
        return scenario.duration_s + step, step
    return float(scenario.duration_s), scenario.duration_s / scenario.exchange_steps


def ssp_parameters(scenario: Scenario) -> dict[str, dict[str, object]]:
    """Parameter (and input start) values of both components for the scenario."""
    from ..coupling.master import friction_axial_load_N

    thermal = thermal_parameters_fmi(scenario)  # internal cycle on (thermal_cycle_parameters)
    mechanical = mechanical_parameters_fmi(scenario)
    mechanical["axial_load"] = friction_axial_load_N(scenario)
    return {THERMAL: thermal, MECHANICAL: mechanical}


def curve_points(scenario: Scenario) -> int:
    """How many ``nut_friction_curve.torque[k]`` the package connects: the rig's K curve speeds when
    the curve feeds back (``friction.scaling`` or a Steinert / Olaru source), else none: the unscaled
    measured table is the thermal FMU's start value of those inputs, the same curve the mechanical
    FMU would send (and FMPy's runner, which zeroes every connector before the first step, can run it)."""
    from ..coupling.plan import CouplingPlan

    return len(friction_curve_speeds_rad_s(scenario.rig_data)) if CouplingPlan.from_scenario(scenario).feeds_back else 0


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
    out += [(THERMAL, "cycle_nut_position", MECHANICAL, "nut_position"),
            (THERMAL, "cycle_peak_speed", MECHANICAL, "spindle_speed")]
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


def _ssd(scenario: Scenario, node_counts: dict[str, int], step_s: float) -> bytes:
    n_curve, version = curve_points(scenario), scenario.fmu.fmi_version
    root = etree.Element(_q("ssd", "SystemStructureDescription"), nsmap=dict(NS), version="1.0",
                         name=f"ballscrew_{scenario.name}")
    system = etree.SubElement(root, _q("ssd", "System"), name="ballscrew_uh",
                              description=scenario.description or scenario.name)
    elements = etree.SubElement(system, _q("ssd", "Elements"))
    for name, kinds in connectors(node_counts, n_curve, version).items():
        _component(elements, name, kinds)
    connections_el = etree.SubElement(system, _q("ssd", "Connections"))
    for a, ac, b, bc in connections(node_counts, n_curve, version):
        etree.SubElement(connections_el, _q("ssd", "Connection"), startElement=a, startConnector=ac,
                         endElement=b, endConnector=bc)
    _default_experiment(root, package_experiment(scenario)[0], step_s)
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


def export_ssp(scenario: Scenario, out_path: Path, fmus: dict[str, Path] | None = None) -> Path:
    """Write the SSP package of a scenario's UH coupling.

    Parameters
    ----------
    scenario
        The scenario; its exchange step (duration / exchange_steps; NUH: the thermal increment and one
        step past the duration, :func:`package_experiment`) is the communication step, its
        ``fmu.fmi_version`` the FMI version of the FMUs packed.
    out_path
        Target ``.ssp`` file.
    fmus
        FMU name -> path to pack (default: FMUs for the scenario's rig, built first if missing or stale).

    Returns
    -------
    Path
        ``out_path``.
    """
    from .backend import check_embedded_rig, fmu_dir_for, scenario_rig_file
    from .build import build_fmus

    out_path = Path(out_path)
    if out_path.suffix != ".ssp":
        raise UserInputError(f"output file '{out_path}'; allowed: a path ending in .ssp")
    if scenario.thermal.constant_temperatures_degC is not None:
        raise UserInputError("thermal.constant_temperatures_degC replaces the thermal FMU; allowed in an SSP export: "
                             "no constant temperatures (remove the key)")
    step = package_experiment(scenario)[1]
    if not math.isfinite(step) or step <= 0:  # pragma: no cover - the scenario schema forbids it
        raise UserInputError(f"exchange step {step}; allowed: > 0")
    try:
        out_path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserInputError(f"output folder '{out_path.parent}' cannot be created ({exc.strerror})") from None
    rig_file = scenario_rig_file(scenario)
    fmus = fmus or build_fmus(fmu_dir_for(rig_file), rig_path=rig_file, fmi_version=scenario.fmu.fmi_version)
    check_embedded_rig(scenario, fmus[FMU_NAMES[MECHANICAL]], rig_file)
    for fmu in FMU_NAMES.values():
        version = etree.fromstring(zipfile.ZipFile(fmus[fmu]).read("modelDescription.xml")).get("fmiVersion")
        if version != f"{scenario.fmu.fmi_version}.0":
            raise ValueError(f"{fmus[fmu]} is an FMI {version} FMU; the scenario's fmu.fmi_version is "
                             f"{scenario.fmu.fmi_version}")
    table = read_coupling_table(fmus[FMU_NAMES[MECHANICAL]])
    counts = {c: len(table[c]) for c in COUPLING_COMPONENTS}
    params = ssp_parameters(scenario)
    tmp = out_path.with_suffix(".ssp.part")
    try:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("SystemStructure.ssd", _ssd(scenario, counts, step))
            for name, fmu in FMU_NAMES.items():
                zf.write(fmus[fmu], f"resources/{fmu}.fmu")
                zf.writestr(f"resources/{name}.ssv", _ssv(params[name], fmu_start_values(fmus[fmu])))
        tmp.replace(out_path)
    except BaseException as exc:
        tmp.unlink(missing_ok=True)   # the previous package (if any) is kept as it was
        if is_no_space(exc):
            raise no_space_error(out_path, exc, "no part of the package is left; a previous file there is kept") \
                from None
        raise
    return out_path
