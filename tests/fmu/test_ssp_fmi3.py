"""``ballscrew export-ssp`` with the FMI 3.0 FMUs (scenario key ``fmu.fmi_version: 3``).

No SSP tool here runs an FMI 3.0 package (tried with these packages, docs/fmu.md "SSP"): FMPy's
``simulate_ssp`` instantiates every FMU as FMI 2.0 (``FMU2Slave``: "Cannot find shared library
binaries/linux64/..."), OSP libcosim (libcosimpy 0.0.6, FMI Library) refuses it ("Unsupported FMI
version"), and ecos (ecospy 0.7.2) loads FMI 3.0 FMUs but moves one value per Float64 variable
(``nValues`` = the number of value references), which our FMUs refuse for the arrays with an error
naming both counts, and ecos steps on with zeros. So these tests check that the package is well
formed, against the SSP 1.0 schema and against the FMUs it packs, and that it is the same coupling
as the FMI 2.0 package, which three tools run equal to our master (tests/cosim/test_ssp_tools.py):

- the SSD and both SSV files validate against the SSP 1.0 schemas (FMPy's reader, validate=True);
- both components are the FMI 3.0 FMUs, every connector names a variable of its FMU with the
  connector's kind as causality and type Float64, and every connection joins an output to an input
  of the same size (an array to an array: SSP 1.0 connectors have no dimension, fmi/ssp.py says why);
- with the arrays written out as their FMI 2.0 element scalars, the connections, the connectors,
  the parameter sets and the default experiment are exactly those of the FMI 2.0 package.
"""
from __future__ import annotations

import zipfile

import pytest
from helpers.fmu import fmus_of_version
from helpers.scenarios import scenario_variant
from lxml import etree

from ballscrew_cosim.coupling.other_tools import export_ssp
from ballscrew_cosim.fmi.ssp import FMU_NAMES, MECHANICAL, NS, THERMAL, default_experiment

pytestmark = [pytest.mark.slow, pytest.mark.fmu]


@pytest.fixture(scope="module")
def scenario(quick_scenario):
    """quick.yaml in 5 UH exchanges with friction feedback (so the friction curve array is connected)."""
    return scenario_variant(quick_scenario, coupling__method="uh", coupling__exchange_steps=5,
                            friction__scaling="steinert")


@pytest.fixture(scope="module")
def packages(scenario, built_fmus, tmp_path_factory) -> dict[int, object]:
    """The SSP package of each FMI version (FMI 3.0: ``fmu.fmi_version: 3``)."""
    folder = tmp_path_factory.mktemp("ssp3")
    fmus = {2: built_fmus, 3: fmus_of_version(3)}
    return {v: export_ssp(scenario_variant(scenario, fmu__fmi_version=v), folder / f"quick_fmi{v}.ssp", fmus=fmus[v])
            for v in (2, 3)}


def _ssd(path) -> etree._Element:
    with zipfile.ZipFile(path) as zf:
        return etree.fromstring(zf.read("SystemStructure.ssd"))


def _packed_variables(path) -> dict[str, dict]:
    """Component -> FMU variable name -> fmpy ModelVariable, read from the FMUs inside the package."""
    from fmpy import read_model_description

    out = {}
    with zipfile.ZipFile(path) as zf:
        for component, fmu in FMU_NAMES.items():
            with zf.open(f"resources/{fmu}.fmu") as fh:
                md = read_model_description(fh)
            assert md.fmiVersion == "3.0", (component, md.fmiVersion)
            out[component] = {v.name: v for v in md.modelVariables}
    return out


def _size(variable) -> int:
    """Values of an FMI 3.0 variable: the product of its fixed dimensions (1: a scalar)."""
    n = 1
    for dim in variable.dimensions:
        n *= int(dim.start)
    return n


def _connectors(root) -> dict[str, list[tuple[str, str, str]]]:
    """Component -> (connector name, kind, type element) in document order."""
    return {c.get("name"): [(k.get("name"), k.get("kind"), etree.QName(k[0]).localname)
                            for k in c.iterfind("ssd:Connectors/ssd:Connector", NS)]
            for c in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS)}


def _connections(root) -> list[tuple[str, str, str, str]]:
    return [(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
            for c in root.iterfind("ssd:System/ssd:Connections/ssd:Connection", NS)]


def test_package_validates_against_the_ssp_schema(packages):
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(packages[3]), validate=True)  # the SSD and both SSV files, SSP 1.0 schemas
    assert [c.name for c in ssd.system.elements] == [THERMAL, MECHANICAL]
    assert [c.source for c in ssd.system.elements] == [f"resources/{FMU_NAMES[c]}.fmu" for c in (THERMAL, MECHANICAL)]


def test_connectors_name_fmu_variables_and_connections_join_equal_sizes(packages):
    variables = _packed_variables(packages[3])
    root = _ssd(packages[3])
    for component, connectors in _connectors(root).items():
        for name, kind, kind_type in connectors:
            var = variables[component].get(name)
            assert var is not None, (component, name)
            assert (var.causality, var.type, kind_type) == (kind, "Float64", "Real"), (component, name)
    arrays = 0
    for a, ac, b, bc in _connections(root):
        start, end = variables[a][ac], variables[b][bc]
        assert (start.causality, end.causality) == ("output", "input"), (a, ac, b, bc)
        assert _size(start) == _size(end), (ac, _size(start), _size(end))
        arrays += _size(start) > 1
    # source: the coupling (docs/fmu.md): spindle.T, nut.T, counternut.T and the fed-back friction curve
    assert arrays == 4


def _as_fmi2(name: str, size: int) -> list[str]:
    """The FMI 2.0 scalars of an FMI 3.0 variable (the element names of docs/fmu.md)."""
    return [name] if size == 1 else [f"{name}[{i + 1}]" for i in range(size)]


def test_same_coupling_as_the_fmi2_package(packages):
    """Arrays written out element by element, the FMI 3.0 package is the FMI 2.0 one (exact)."""
    variables = _packed_variables(packages[3])
    fmi3, fmi2 = _ssd(packages[3]), _ssd(packages[2])
    expanded = [(a, ea, b, eb) for a, ac, b, bc in _connections(fmi3)
                for ea, eb in zip(_as_fmi2(ac, _size(variables[a][ac])), _as_fmi2(bc, _size(variables[b][bc])))]
    assert expanded == _connections(fmi2)
    connectors = {c: [(e, kind, t) for name, kind, t in conns for e in _as_fmi2(name, _size(variables[c][name]))]
                  for c, conns in _connectors(fmi3).items()}
    assert connectors == _connectors(fmi2)
    assert default_experiment(packages[3]) == default_experiment(packages[2]) == (300.0, 60.0)  # quick.yaml / 5
    with zipfile.ZipFile(packages[3]) as z3, zipfile.ZipFile(packages[2]) as z2:
        for component in (THERMAL, MECHANICAL):
            assert z3.read(f"resources/{component}.ssv") == z2.read(f"resources/{component}.ssv"), component


def test_parameters_of_the_sets_are_fmu_parameters_of_their_type(packages):
    from fmpy.ssp.ssd import read_ssd

    variables = _packed_variables(packages[3])
    types = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
    checked = 0
    for comp in read_ssd(str(packages[3])).system.elements:
        for binding in comp.parameterBindings:
            for values in binding.parameterValues:
                for p in values.parameters:
                    var = variables[comp.name][p.name]
                    assert var.causality in ("parameter", "input") and var.type == types[p.type], (comp.name, p.name)
                    checked += 1
    assert checked >= 20, checked  # thermal: the Table 4/5 parameters and the cycle; mechanical: the options
