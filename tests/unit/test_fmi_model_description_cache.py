"""The per-process cache of parsed modelDescriptions (ballscrew_cosim.fmi.backend.model_description):
one parse per version of a file, a new parse when the file changes (FMPy's parser is the reference)."""
from __future__ import annotations

import os
import zipfile

from ballscrew_cosim.fmi.backend import model_description

XML = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="m" guid="{{00000000-0000-0000-0000-00000000000{k}}}">
  <CoSimulation modelIdentifier="m"/>
  <ModelVariables>
    <ScalarVariable name="{name}" valueReference="0" causality="output" variability="continuous" initial="exact">
      <Real start="1"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1"/></Outputs></ModelStructure>
</fmiModelDescription>
"""


def _write(path, k: int, name: str, mtime_ns: int) -> None:
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", XML.format(k=k, name=name))
    os.utime(path, ns=(mtime_ns, mtime_ns))


def test_a_file_is_parsed_once_and_again_when_it_changes(tmp_path):
    fmu = tmp_path / "m.fmu"
    _write(fmu, 1, "x", 1_700_000_000_000_000_000)
    first = model_description(fmu)
    assert [v.name for v in first.modelVariables] == ["x"] and first.guid.endswith("1}")
    assert model_description(fmu) is first
    _write(fmu, 2, "y", 1_700_000_001_000_000_000)        # rebuilt: another guid and variable
    second = model_description(fmu)
    assert second is not first and [v.name for v in second.modelVariables] == ["y"] and second.guid.endswith("2}")
