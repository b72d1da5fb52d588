"""Two builds of one FMU folder at once (two CLI runs, two test workers) build once: the second waits
on the folder's lock and then finds the first one's FMUs current (ballscrew_cosim.fmi.build)."""
from __future__ import annotations

import json
import threading
import time

import ballscrew_cosim.fmi.build as fmu_build


def test_two_builds_of_one_folder_run_the_build_once(tmp_path, monkeypatch):
    builds = []

    def slow_build(rig_path, digest, fmi_version, paths, stamp):
        builds.append(fmi_version)
        time.sleep(0.5)              # the other caller arrives while this one builds
        for p in paths.values():
            p.write_bytes(b"an fmu")
        stamp.write_text(json.dumps({"sha256": digest}))

    monkeypatch.setattr(fmu_build, "_build", slow_build)
    results = []
    callers = [threading.Thread(target=lambda: results.append(fmu_build.build_fmus(tmp_path))) for _ in range(2)]
    for c in callers:
        c.start()
    for c in callers:
        c.join(30)
    assert builds == [2] and len(results) == 2 and results[0] == results[1]
    assert all(p.read_bytes() == b"an fmu" for p in results[0].values())
    fmu_build.build_fmus(tmp_path, force=True)          # force builds even when current
    assert builds == [2, 2]
