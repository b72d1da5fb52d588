"""A regression suite: scenarios with stored reference results.

A suite is a folder or a YAML file. A folder's ``suite.yaml`` is read if it is there, otherwise the
suite is every ``*.yaml`` in the folder but ``tolerances.yaml``, with references in ``reference/``
and tolerances from ``tolerances.yaml`` when it exists. A YAML file is a list of scenario files or a
mapping (:class:`SuiteFile`). Paths are relative to the suite file's folder.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml
from ballscrew_rig import UserInputError, load_yaml_mapping
from ballscrew_rig.paths import resolve_path
from ballscrew_rig.validation import StrictModel, validate_or_raise
from ballscrew_rig.vocabulary import DEFAULT_BACKEND, Backend
from pydantic import Field

SUITE_FILE = "suite.yaml"
TOLERANCES_FILE = "tolerances.yaml"
REFERENCE_DIR = "reference"
BASELINE_FILE = "baseline.json"
"""Written into each reference folder by ``--update``: which version wrote it, and when."""


class SuiteFile(StrictModel):
    """A suite file (``suite.yaml``)."""

    name: str = Field("regression", pattern=r"^[A-Za-z0-9_.-]+$", description="the suite's name (JUnit, HTML)")
    scenarios: list[str] = Field(min_length=1, description="scenario files, relative to this file")
    references: str = Field(REFERENCE_DIR, description="folder with one reference results folder per scenario "
                                                       "(named as the scenario file, without .yaml)")
    tolerances: str | None = Field(None, description="tolerance file over the defaults (see docs/ci.md)")
    backend: Backend = Field(DEFAULT_BACKEND, description="how the scenarios run (as ballscrew run)")


@dataclass(frozen=True)
class Suite:
    name: str
    base_dir: Path
    scenarios: dict[str, Path]          # case name (scenario file stem) -> scenario file
    references: Path
    tolerances: Path | None
    backend: str

    def reference(self, case: str) -> Path:
        return self.references / case


def _from_spec(spec: SuiteFile, base: Path, where: str) -> Suite:
    scenarios: dict[str, Path] = {}
    for entry in spec.scenarios:
        path = resolve_path(base, entry)
        if not path.is_file():
            raise UserInputError(f"{where}: key 'scenarios' has value '{entry}', which is not a file; allowed: "
                                 "scenario YAML files relative to the suite")
        if path.stem in scenarios:
            raise UserInputError(f"{where}: two scenarios are named '{path.stem}'; allowed: scenario files "
                                 "with different names (each names its reference folder)")
        scenarios[path.stem] = path
    tol = resolve_path(base, spec.tolerances) if spec.tolerances else None
    if tol is not None and not tol.is_file():
        raise UserInputError(f"{where}: key 'tolerances' has value '{spec.tolerances}', which is not a file; "
                             "allowed: a tolerance YAML file relative to the suite")
    return Suite(spec.name, base, scenarios, resolve_path(base, spec.references), tol, spec.backend)


def load_suite(path: Path | str) -> Suite:
    """Read a suite folder or file (exit 2 naming the key and value on any mistake)."""
    path = Path(path)
    if path.is_dir():
        if (path / SUITE_FILE).is_file():
            return load_suite(path / SUITE_FILE)
        files = sorted(p.name for p in path.glob("*.yaml") if p.name != TOLERANCES_FILE)
        if not files:
            raise UserInputError(f"suite '{path}' holds no scenario (*.yaml) file; allowed: a folder of scenario "
                                 f"files, or with a {SUITE_FILE}")
        tol = TOLERANCES_FILE if (path / TOLERANCES_FILE).is_file() else None
        return _from_spec(SuiteFile(name=_name(path.resolve().name), scenarios=files, tolerances=tol),
                          path.resolve(), f"suite '{path}'")
    if not path.is_file():
        raise UserInputError(f"suite '{path}' does not exist; allowed: a suite folder or a suite YAML file")
    where = f"suite '{path}'"
    raw = _read_list_or_mapping(path)
    if isinstance(raw, list):
        raw = {"name": _name(path.stem), "scenarios": raw}
    return _from_spec(validate_or_raise(SuiteFile, raw, where), path.resolve().parent, where)


def _name(text: str) -> str:
    return "".join(c if c.isalnum() or c in "_.-" else "_" for c in text) or "regression"


def _read_list_or_mapping(path: Path) -> dict | list:
    """A suite file: a YAML list of scenario files, or a mapping (read with the project's safe reader)."""
    try:
        head = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise UserInputError(f"suite '{path}' cannot be read as YAML ({str(exc).splitlines()[0]}); allowed: a "
                             "list of scenario files or a mapping with 'scenarios'") from None
    if isinstance(head, list):
        if not all(isinstance(x, str) for x in head) or not head:
            raise UserInputError(f"suite '{path}': a list must hold scenario file names; allowed: a non-empty "
                                 "list of strings")
        return head
    return load_yaml_mapping(path, "suite")
