"""The result of one run in Python: :class:`RunResult` (tables as pandas DataFrames, the summary as
the typed :class:`RunSummary`, figures) and its folder, written and read back.

:func:`ballscrew_cosim.simulate` returns one; :meth:`RunResult.to_folder` writes the files of
``ballscrew run`` (the CLI writes them through the same :meth:`RunResult.write_files`) and
:meth:`RunResult.from_folder` reads a run folder back. Units are in the names: ``time_s``,
``T1_degC``, ``displacement_warm_um``, ``preload_force_N``.
"""
from __future__ import annotations

import copy
import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ballscrew_rig import UserInputError

from .inputs import SUMMARY, read_summary

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from ..coupling.master import CouplingResult
    from ..scenario import Scenario

TIMESERIES, EXCHANGES, RESOLVED, PLOT_DIR = "timeseries.csv", "exchanges.csv", "scenario.resolved.yaml", "plots"
CSV_FLOAT_FORMAT = "%.10g"
"""Ten significant digits in the CSVs: below the solvers' tolerances, and a CSV read back and
written again is the same text."""


@dataclass(frozen=True)
class RunSummary:
    """``summary.json`` as typed fields (these fields are its keys). Displacements in
    um, forces in N, temperatures in degC, heat flows in W, torques in N m; None where a run with
    constant temperatures has no thermal model. :meth:`to_dict` gives the file's mapping exactly."""

    scenario: str
    coupling: str
    exchange_steps: int
    backend: str
    fmi_version: int | None
    duration_s: float
    load_case_nut_positions_m: dict[str, float]
    displacement_sensor: str
    load_cases: list[dict[str, Any]]
    sensors_degC: dict[str, float | None] | None
    nut_friction_torque_Nm: dict[str, Any]
    heat_flows_W: dict[str, float | None] | None
    energy_balance_error: float | None
    stored_energy_J: float | None
    mechanical_solves: int
    warnings: list[str]
    wall_time_s: float
    uncertainty: dict[str, Any] | None = None
    """The prediction band's settings and checks (:mod:`ballscrew_cosim.calibration.mechanical.prediction_band`); None without a band."""
    _data: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str = "summary") -> RunSummary:
        """The typed summary of a ``summary.json`` mapping (kept as it is for :meth:`to_dict`).

        Raises
        ------
        UserInputError
            A key of the summary is missing.
        """
        names = [f.name for f in dataclasses.fields(cls) if f.name != "_data"]
        missing = [n for n in names if n not in data and n != "uncertainty"]
        if missing:
            raise UserInputError(f"{where}: missing key(s) {', '.join(missing)}; allowed: a summary.json written by "
                                 "ballscrew run of this version")
        values = {n: copy.deepcopy(data.get(n)) for n in names}
        return cls(**values, _data=copy.deepcopy(data))

    def to_dict(self) -> dict[str, Any]:
        """The mapping written to ``summary.json`` (key order included)."""
        return copy.deepcopy(self._data)


@dataclass
class LiveRun:
    """What only a run in this process has: the coupling's result, for the plots of the folder."""

    scenario: Scenario
    coupling: CouplingResult
    coupling_nodes: dict[str, Any]
    bands: dict[str, Any] | None


@dataclass
class RunResult:
    """One run: ``summary`` (typed), ``timeseries`` and ``exchanges`` (as in the CSVs) and
    ``resolved_scenario`` (``scenario.resolved.yaml``: every key with its default, and the versions)."""

    summary: RunSummary
    timeseries: pd.DataFrame
    exchanges: pd.DataFrame
    resolved_scenario: dict[str, Any]
    live: LiveRun | None = field(default=None, repr=False)
    plot_files: dict[str, bytes] = field(default_factory=dict, repr=False)
    """``plots/*`` of a folder read by :meth:`from_folder` (relative path -> bytes)."""

    @property
    def load_cases(self) -> pd.DataFrame:
        """One row per axial load: the columns of the summary's load cases (``axial_load_N``,
        ``displacement_cold_um``, ...); a band ``<q>_band`` as ``<q>_band_lo`` and ``<q>_band_hi``,
        its parts ``<q>_sigma_parts`` as ``<q>_sigma_<source>``."""
        import pandas as pd

        return pd.DataFrame([_flat_load_case(c) for c in self.summary.load_cases])

    # -- files ---------------------------------------------------------------------------------
    def write_files(self, folder: Path, report: bool = True) -> None:
        """Write the run's files into the (staging) folder ``folder``; ``report``: and ``report.html``."""
        import yaml

        from ..files import write_text_umask

        self.timeseries.to_csv(folder / TIMESERIES, index=False, float_format=CSV_FLOAT_FORMAT)
        self.exchanges.to_csv(folder / EXCHANGES, index=False, float_format=CSV_FLOAT_FORMAT)
        (folder / RESOLVED).write_text(yaml.safe_dump(self.resolved_scenario, sort_keys=False), encoding="utf-8")
        self._write_plots(folder / PLOT_DIR)
        write_text_umask(folder / SUMMARY, json.dumps(self.summary.to_dict(), indent=2, allow_nan=False) + "\n")
        if report:
            from .report import write_report

            write_report(folder)

    def _write_plots(self, plot_dir: Path) -> None:
        live = self.live
        if live is not None:
            outputs = live.scenario.outputs
            if outputs.plots or outputs.gif.enabled:
                from ..plots import write_plots

                write_plots(live.scenario, live.coupling, live.coupling_nodes, plot_dir, bands=live.bands)
            return
        for name, data in self.plot_files.items():
            (plot_dir / name).parent.mkdir(parents=True, exist_ok=True)
            (plot_dir / name).write_bytes(data)

    def to_folder(self, path: Path | str, report: bool = True) -> Path:
        """Write the files of ``ballscrew run`` into ``path`` (created, or replaced as a whole if it
        holds a previous run's files; :class:`~ballscrew_cosim.output_folder.OutputFolder`: nothing
        half-written, also on Ctrl-C); returns the folder.

        Raises
        ------
        UserInputError
            ``path`` is not a folder a run may write (it holds other files, cannot be written, is locked).
        """
        from ..output_folder import OutputFolder

        with OutputFolder(path) as folder:
            self.write_files(folder.staging, report=report)
            return folder.commit()

    @classmethod
    def from_folder(cls, path: Path | str) -> RunResult:
        """A run folder of ``ballscrew run`` (or :meth:`to_folder`) read back.

        Raises
        ------
        UserInputError
            ``path`` is not a run folder (a file of a run is missing or unreadable), named.
        """
        import pandas as pd
        import yaml

        folder = Path(path)
        if not folder.is_dir():
            raise UserInputError(f"results folder '{path}' is not a folder; allowed: a folder written by ballscrew run")
        where = f"results folder '{path}'"
        summary = RunSummary.from_dict(read_summary(folder / SUMMARY, "results folder"), f"{where}: {SUMMARY}")
        for name in (TIMESERIES, EXCHANGES, RESOLVED):
            if not (folder / name).is_file():
                raise UserInputError(f"{where} has no {name}; allowed: a folder written by ballscrew run")
        try:
            frames = [pd.read_csv(folder / name) for name in (TIMESERIES, EXCHANGES)]
            resolved = yaml.safe_load((folder / RESOLVED).read_text(encoding="utf-8")) or {}
        except (OSError, UnicodeDecodeError, ValueError, yaml.YAMLError) as exc:
            raise UserInputError(f"{where} cannot be read ({type(exc).__name__}: {str(exc).splitlines()[0]}); "
                                 "allowed: a folder written by ballscrew run") from None
        plots = {p.relative_to(folder / PLOT_DIR).as_posix(): p.read_bytes()
                 for p in sorted((folder / PLOT_DIR).rglob("*")) if p.is_file()}
        return cls(summary, frames[0], frames[1], resolved, plot_files=plots)

    # -- figures -------------------------------------------------------------------------------
    def plot_sensors(self) -> Figure:
        """The sensors T1-T18 over time [degC] (cf. thesis Fig. 32)."""
        from .figures import sensors_figure

        return sensors_figure(self.timeseries)

    def plot_displacement(self) -> Figure:
        """Displacement against load [um], cold and warm, with the band when there is one (cf. Fig. 48)."""
        from .figures import displacement_figure

        return displacement_figure(self.summary.to_dict())

    def plot_energy_balance(self) -> Figure:
        """Stored energy against heat in minus heat out, and the relative error, over time."""
        from .figures import energy_figure

        return energy_figure(self.timeseries)

    def plot_friction_torque(self) -> Figure:
        """Nut friction torque fed to the thermal model and the mechanical model's at the exchanges [N m]."""
        from .figures import friction_figure

        return friction_figure(self.timeseries, self.exchanges)


def _flat_load_case(case: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in case.items():
        if key.endswith("_band") and isinstance(value, list) and len(value) == 2:
            out[f"{key}_lo"], out[f"{key}_hi"] = value
        elif key.endswith("_sigma_parts") and isinstance(value, dict):
            stem = key.removesuffix("_parts")
            out.update({f"{stem}_{source}": v for source, v in value.items()})
        else:
            out[key] = value
    return out
