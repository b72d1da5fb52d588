"""What a run on the FMUs reads or derives once per process instead of at every instantiation, and
the proof that each shortcut gives what the full way gives:

- :func:`ballscrew_cosim.files.cached_per_file_version`: one read per version of a file, a new read
  when the file is replaced or changed, no caching of a file changed in the last two seconds;
- :func:`ballscrew_cosim.files.stat_signature` and the cached :func:`~ballscrew_cosim.fmi.build.sources_hash`
  (oracle: the hash worked out afresh, ``_sources_hash``);
- the FMI function signatures FMPy reads once per class (oracle: FMPy's own ``_loadFunctions`` on a
  plain FMPy slave of the same FMU);
- the prepared integer getter (oracle: FMPy's ``getInteger`` / ``getInt32``).
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from ballscrew_cosim.files import (
    RECENT_CHANGE_NS,
    cached_per_file_version,
    stat_signature,
)

OLD_NS = 1_700_000_000_000_000_000
"""A modification time long past (2023): outside the recent-change window."""


def _reader():
    reads: list[str] = []

    @cached_per_file_version(maxsize=4)
    def read(path: str) -> str:
        reads.append(path)
        return Path(path).read_text()

    return read, reads


def _write(path: Path, text: str, mtime_ns: int) -> None:
    path.write_text(text)
    os.utime(path, ns=(mtime_ns, mtime_ns))


def test_a_file_is_read_once_per_version(tmp_path):
    read, reads = _reader()
    f = tmp_path / "a.txt"
    _write(f, "one", OLD_NS)
    assert read(f) == "one" and read(str(f)) == "one" and len(reads) == 1
    _write(f, "two", OLD_NS + 1_000_000)          # changed in place: same size and inode, new time
    assert read(f) == "two" and len(reads) == 2
    new = tmp_path / "b.txt"
    _write(new, "six", OLD_NS + 1_000_000)
    os.replace(new, f)                             # moved into place with the same size and time: new inode
    assert read(f) == "six" and len(reads) == 3


def test_a_recently_changed_file_is_read_every_time(tmp_path):
    """Within the recent-change window two versions may share a time stamp: no cache."""
    read, reads = _reader()
    f = tmp_path / "a.txt"
    f.write_text("one")                            # modified now
    assert read(f) == "one" and read(f) == "one" and len(reads) == 2
    f.write_text("two")                            # same size, maybe the same clock tick
    assert read(f) == "two"


def test_stat_signature_sees_a_new_file_in_a_folder(tmp_path):
    f = tmp_path / "m.py"
    _write(f, "x = 1\n", OLD_NS)
    os.utime(tmp_path, ns=(OLD_NS, OLD_NS))
    before = stat_signature([f])
    assert before is not None and stat_signature([f]) == before
    (tmp_path / "n.py").write_text("y = 2\n")      # the folder's time changes (and is recent)
    assert stat_signature([f]) is None
    os.utime(tmp_path, ns=(OLD_NS + 5, OLD_NS + 5))
    assert stat_signature([f]) not in (None, before)
    assert stat_signature([tmp_path / "gone.py"]) is None
    assert RECENT_CHANGE_NS >= 1_000_000_000       # longer than any file system's time-stamp tick


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_the_cached_sources_hash_is_the_hash_worked_out_afresh(tmp_path, rig_path, fmi_version):
    from ballscrew_cosim.fmi import build

    rig = tmp_path / "rig.yaml"
    text = rig_path.read_text()
    _write(rig, text, OLD_NS)
    os.utime(tmp_path, ns=(OLD_NS, OLD_NS))
    first = build.sources_hash(rig, fmi_version)
    assert first == build._sources_hash(rig, fmi_version)[0]
    assert build.sources_hash(rig, fmi_version) == first
    _write(rig, text.replace("\n", " \n", 1), OLD_NS + 1_000_000)   # another rig: another hash
    changed = build.sources_hash(rig, fmi_version)
    assert changed != first and changed == build._sources_hash(rig, fmi_version)[0]


@pytest.fixture(scope="module", params=[2, 3])
def fmu_pair(request, project_root):
    from ballscrew_cosim.fmi.build import build_fmus

    return request.param, build_fmus(project_root / "fmus", fmi_version=request.param)


@pytest.mark.fmu
def test_fmi_signatures_read_once_are_fmpys_own(fmu_pair, tmp_path):
    """The second instance's functions carry the signatures FMPy's ``_loadFunctions`` gives a plain
    FMPy slave of the same FMU (argument names, argument types, result type, every function)."""
    import fmpy.fmi2
    import fmpy.fmi3
    from ballscrew_cosim.fmi.backend import FmuInstance, model_description, unpacked_dir

    version, paths = fmu_pair
    fmu = paths["BallScrewThermal"]
    md, folder = model_description(fmu), unpacked_dir(fmu)
    plain_class = fmpy.fmi2.FMU2Slave if version == 2 else fmpy.fmi3.FMU3Slave
    plain = plain_class(guid=md.guid, unzipDirectory=str(folder), modelIdentifier=md.coSimulation.modelIdentifier)
    instances = [FmuInstance(fmu, f"thermal{i}", folder) for i in range(2)]
    try:
        second = instances[1].fmu._functions
        assert set(second) == set(plain._functions) and f"fmi{version}DoStep" in second
        for name, function in plain._functions.items():
            mine = second[name]
            assert (mine.argnames, mine.argtypes, mine.restype) == \
                (function.argnames, function.argtypes, function.restype), name
        assert isinstance(instances[1].fmu, plain_class)   # FMPy's class, its methods unchanged
    finally:
        for inst in instances:
            inst.close()


@pytest.mark.fmu
def test_the_prepared_integer_getter_reads_what_fmpy_reads(fmu_pair, quick_scenario):
    """solver_iterations / solver_status after a solve: the prepared getter against FMPy's own call."""
    from ballscrew_cosim.coupling.fmu_parameters import mechanical_parameters_fmi
    from ballscrew_cosim.fmi.backend import FmuInstance, unpacked_dir

    version, paths = fmu_pair
    fmu = paths["BallScrewMechanical"]
    scenario = quick_scenario.with_fmi_version(version)
    inst = FmuInstance(fmu, "mechanical", unpacked_dir(fmu))
    try:
        inst.set_parameters(mechanical_parameters_fmi(scenario))
        inst.initialize(0.0, scenario.duration_s)
        names = ["solver_iterations", "solver_status"]
        getter = inst.integer_getter(names)
        inst.real_setter(["axial_load"])([1000.0])                  # a load case: Newton iterates
        assert np.isfinite(inst.real_getter(["displacement"])())   # the read solves the mechanics
        fmpy_values = inst.fmu.getInteger([inst.vr[n] for n in names]) if version == 2 else \
            inst.fmu.getInt32([inst.vr[n] for n in names])
        assert getter() == list(fmpy_values) and fmpy_values[0] > 0 and fmpy_values[1] == 0
    finally:
        inst.close()
