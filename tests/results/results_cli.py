"""Helpers of the results tests: the ``ballscrew`` CLI as a subprocess, and a run of quick.yaml."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import yaml
from helpers import ROOT

CHANGED = {"thermal": {"parameter_overrides": {"nut_screw_factor": 1.1}}, "mechanics": {"preload_N": 2600.0}}
"""The changed candidate: 10 % more nut heat and a 2600 N preload (quick.yaml has the rig's 2500 N)."""


def ballscrew(*args: str, cwd: Path | None = None, check: bool = False) -> subprocess.CompletedProcess:
    """The ``ballscrew`` CLI as a user runs it (a subprocess), output captured."""
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    env.pop("BALLSCREW_TRACEBACK", None)
    proc = subprocess.run([sys.executable, "-m", "ballscrew_cosim.cli", *args], capture_output=True, text=True, check=False,
                          cwd=cwd, env=env, timeout=600)
    if check and proc.returncode != 0:
        raise AssertionError(f"ballscrew {' '.join(args)} -> {proc.returncode}\n{proc.stdout}\n{proc.stderr}")
    return proc


def run_quick(tmp: Path, name: str, changes: dict) -> Path:
    """quick.yaml with plots and ``changes`` (section -> keys), run by the CLI into ``tmp/name``."""
    doc = yaml.safe_load((ROOT / "scenarios" / "quick.yaml").read_text())
    doc["outputs"]["plots"] = True
    for section, values in changes.items():
        doc.setdefault(section, {}).update(values)
    scenario = tmp / f"{name}.yaml"
    scenario.write_text(yaml.safe_dump(doc))
    out = tmp / name
    ballscrew("run", str(scenario), "--backend", "inprocess", "--no-progress", "--out", str(out), check=True)
    return out
