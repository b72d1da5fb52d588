"""Mechanical calibration files (``stage: mechanical``): rig values fitted to a cold load test."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd
from ballscrew_rig import UserInputError
from ballscrew_rig.overlay import numeric_keys
from ballscrew_rig.rig import load_rig
from ballscrew_rig.safe_yaml import check_input_path, load_yaml_mapping
from ballscrew_rig.validation import StrictModel
from pydantic import Field, model_validator

from ...scenario import InputFileWithRig, read_input_file

MECHANICAL_PREFIXES = ("nuts.test_nut.", "nuts.counter_nut.", "preload.", "materials.steel.youngs_modulus_Pa",
                       "materials.steel.poisson_ratio", "spindle.thread.", "load_test.")
"""Rig keys the mechanical model or the load test reads (MechanicalModel: spindle beam, nut bodies,
balls, spacer; the load test: the force that does not reach the nut)."""
NOT_FITTABLE = ("turns", "balls_per_turn", "center_offset_m", "z_start_m", "z_end_m", "lead_m")
"""Geometry that is counted or places bodies: not a calibration parameter."""
BOTH_NUTS = ("groove_conformity", "contact_angle_deg")
"""The model needs one value for both loaded nuts: these keys of the test nut set the counter nut too."""
MAX_POINTS = 10000
COLUMN_LIMITS = {"axial_load_N": 1.0e6, "displacement_um": 1.0e4, "nut_position_m": 100.0, "weight": 1.0e12}
"""Largest magnitude of each load-test column: a ball-screw load test is within 1 MN and 1 cm."""


STIFFNESS_KEYS = ("preload.force_N", "nuts.test_nut.contact_angle_deg", "nuts.test_nut.groove_conformity",
                  "spindle.thread.groove_conformity", "preload.spacer_stiffness_N_m",
                  "materials.steel.youngs_modulus_Pa", "load_test.force_offset_N")
"""Rig values that move a cold load curve alike (the Hertz stiffness and the offset): the report
names those a calibration holds at their sourced rig values."""
NOT_READ = ("spindle.thread.contact_angle_deg", "spindle.thread.groove_depth_length_m")
"""Keys under the prefixes that the mechanical model does not read (it takes the nuts' contact angle)."""


def is_mechanical(key: str) -> bool:
    return (key.startswith(MECHANICAL_PREFIXES) and key.rsplit(".", 1)[-1] not in NOT_FITTABLE
            and key not in NOT_READ)


def as_real(value: Any) -> float | None:
    """A rig value as a float if it is a real number (YAML reads 1.0e10 as text), else None."""
    if isinstance(value, (bool, int)):
        return None
    try:
        out = float(value)
    except (TypeError, ValueError):
        return None
    return out if np.isfinite(out) else None


class MechanicalBound(StrictModel):
    lower: float = Field(allow_inf_nan=False, description="smallest value (unit of the rig key)")
    upper: float = Field(allow_inf_nan=False, description="largest value")
    also: list[str] = Field(default_factory=list, description="further rig keys set to the same value (tied)")

    @model_validator(mode="after")
    def _ordered(self) -> MechanicalBound:
        if not self.lower < self.upper:
            raise ValueError(f"lower = {self.lower} is not below upper = {self.upper}; allowed: lower < upper")
        return self


class LoadTest(StrictModel):
    data: str = Field(min_length=1, description="CSV: axial_load_N, displacement_um[, nut_position_m][, weight]")
    nut_position_m: float | None = Field(
        default=None, allow_inf_nan=False,
        description="test-nut centre during the test [m from the motor-side spindle end] for rows without "
                    "nut_position_m; default: where the nut is parked before a run (the rig's parking position)")
    initial_temperature_degC: float = Field(default=20.0, ge=-50, le=100, allow_inf_nan=False,
                                            description="rig temperature during the cold test")


class FitSettings(StrictModel):
    starts: int = Field(default=3, ge=1, le=100, description="least-squares starts: the rig values + random points")
    seed: int = Field(default=0, ge=0, le=2 ** 63 - 1)
    max_evaluations: int = Field(default=200, ge=1, le=100000, description="residual evaluations per start (scipy max_nfev; the difference-Jacobian curves come on top)")
    tolerance: float = Field(default=1e-8, gt=0, lt=1, description="ftol = xtol = gtol of least_squares")
    correlation_limit: float = Field(default=0.95, gt=0, lt=1,
                                     description="|correlation| above which two parameters are called not separable")


class MechanicalCalibrationFile(InputFileWithRig):
    """One mechanical calibration stage.

    Notes
    -----
    A file names the parameters (dotted keys of mechanical rig values, with bounds, the load test's
    ``load_test.force_offset_N`` among them) and the measured cold load test (CSV: ``axial_load_N`` as
    the load sensor reads it, ``displacement_um``, optional ``nut_position_m`` and ``weight``).
    Validated like the thermal calibration files (pydantic, unknown key -> closest key,
    :class:`ballscrew_rig.UserInputError`, exit 2); paths are relative to the file.

    The model's value is what the rig's displacement sensor reads (rig section ``displacement_sensor``;
    the shipped rig: the test nut relative to the thread next to it), cold, zeroed at the unloaded
    state, with the load on the nut less the rig's ``load_test.force_offset_N``, and the nut where it is
    parked before a run (``load_test.nut_position_m``, default the rig's parking position, the start of
    a default cycle). Positive load pushes the test nut towards the motor.
    """

    stage: Literal["mechanical"]
    name: str = Field(min_length=1, max_length=200, pattern=r"^[A-Za-z0-9_.\-]+$")
    description: str = ""
    rig: str = Field(min_length=1, description="a shipped rig by name or a rig file, relative to this file")
    parameters: dict[str, MechanicalBound] = Field(description="dotted rig key -> bounds")
    load_test: LoadTest
    fit: FitSettings = Field(default_factory=FitSettings)
    model_options: dict[str, Any] = Field(default_factory=dict, description="ballscrew_mechanical.MechanicalOptions")
    output_dir: str | None = Field(default=None, description="default: results/<name>")

    @property
    def names(self) -> list[str]:
        return list(self.parameters)

    def data_path(self) -> Path:
        return (self._base_dir / self.load_test.data).resolve()

    def output_path(self) -> Path:
        return Path(self.output_dir) if self.output_dir else Path("results") / self.name

    def targets(self, name: str) -> list[str]:
        """Rig keys one parameter sets."""
        keys = [name, *self.parameters[name].also]
        leaf = name.rsplit(".", 1)[-1]
        if name.startswith("nuts.test_nut.") and leaf in BOTH_NUTS:
            keys.append(f"nuts.counter_nut.{leaf}")
        return list(dict.fromkeys(keys))


def read_load_test(path: Path | str) -> pd.DataFrame:
    """Read and check a cold load test: columns present, finite numbers, at least one row.

    Returns
    -------
    pandas.DataFrame
        ``axial_load_N``, ``displacement_um``, ``nut_position_m`` (NaN: middle of the travel),
        ``weight`` (1 if absent).

    Raises
    ------
    UserInputError
        Naming the file, the column and the rows (file line numbers, header = line 1).
    """
    from ..measured_data import _rows

    p = Path(path)
    check_input_path(p, "load test", "a CSV file with columns axial_load_N, displacement_um [, nut_position_m, weight]")
    try:
        raw = pd.read_csv(p, dtype=str, keep_default_na=False, skipinitialspace=True)
    except (pd.errors.ParserError, UnicodeDecodeError, pd.errors.EmptyDataError) as exc:
        raise UserInputError(f"load test '{p}': not a readable CSV file ({str(exc).splitlines()[0]}); allowed: a "
                             "header row axial_load_N,displacement_um and one row per load") from None
    raw.columns = [str(c).strip() for c in raw.columns]
    missing = [c for c in ("axial_load_N", "displacement_um") if c not in raw.columns]
    if missing:
        raise UserInputError(f"load test '{p}': missing column(s) {', '.join(missing)}; present: "
                             f"{', '.join(raw.columns) or '(none)'}; allowed: axial_load_N, displacement_um "
                             "[, nut_position_m, weight]")
    extra = [c for c in raw.columns if c not in ("axial_load_N", "displacement_um", "nut_position_m", "weight")]
    if extra:
        raise UserInputError(f"load test '{p}': unknown column(s) {', '.join(extra)}; allowed: axial_load_N, "
                             "displacement_um, nut_position_m, weight")
    if not 1 <= len(raw) <= MAX_POINTS:
        raise UserInputError(f"load test '{p}': {len(raw)} data rows; allowed: 1 to {MAX_POINTS}")
    out = {}
    for col in raw.columns:
        text = raw[col].str.strip()
        values = pd.to_numeric(text, errors="coerce").to_numpy(dtype=float)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise UserInputError(f"load test '{p}': column '{col}' has no finite number (NaN, empty or text, first "
                                 f"{text.iloc[bad[0]]!r}) in line(s) {_rows(bad)}; allowed: a finite number in "
                                 "every row")
        big = np.flatnonzero(np.abs(values) > COLUMN_LIMITS[col])
        if big.size:
            raise UserInputError(f"load test '{p}': column '{col}' has {text.iloc[big[0]]!r} in line(s) {_rows(big)}; "
                                 f"allowed: at most {COLUMN_LIMITS[col]:g} in magnitude")
        out[col] = values
    if "weight" in out:
        bad = np.flatnonzero(out["weight"] <= 0)
        if bad.size:
            raise UserInputError(f"load test '{p}': column 'weight' is <= 0 in line(s) {_rows(bad)}; allowed: "
                                 "weights > 0")
    df = pd.DataFrame(out)
    if "nut_position_m" not in df:
        df["nut_position_m"] = np.nan
    if "weight" not in df:
        df["weight"] = 1.0
    return df[["axial_load_N", "displacement_um", "nut_position_m", "weight"]]


def load_mechanical_calibration(path: Path | str) -> MechanicalCalibrationFile:
    """Read and validate a ``stage: mechanical`` calibration file and cross-check it against the rig
    and the load test (one message per mistake, :class:`UserInputError`)."""
    path = Path(path)
    cal = read_input_file(MechanicalCalibrationFile, path, "calibration")
    where = f"calibration '{path}'"
    if not cal.parameters:
        raise UserInputError(f"{where}: key 'parameters' is empty; allowed: at least one dotted rig key with bounds")
    load_rig(cal.rig_path)  # the rig's own checks, as `ballscrew validate` makes them
    raw_rig = load_yaml_mapping(cal.rig_path, "rig")
    known = numeric_keys(raw_rig)
    mechanical = sorted(k for k in known if is_mechanical(k))
    import difflib
    seen: dict[str, str] = {}
    for name in cal.names:
        for key in cal.targets(name):
            if key not in known:
                close = difflib.get_close_matches(key, mechanical, n=1, cutoff=0.6)
                hint = f" Did you mean '{close[0]}'?" if close else ""
                raise UserInputError(f"{where}: key 'parameters.{name}' names '{key}', which is not a number of the "
                                     f"rig file.{hint} allowed: a mechanical rig key, e.g. preload.force_N")
            if not is_mechanical(key):
                raise UserInputError(f"{where}: key 'parameters.{name}' names '{key}', which is not a mechanical rig "
                                     "value (the mechanical model does not read it); allowed: keys under "
                                     f"{', '.join(MECHANICAL_PREFIXES)} except {', '.join(NOT_FITTABLE)}")
            v = known[key]
            if as_real(v) is None:
                raise UserInputError(f"{where}: key 'parameters.{name}' names '{key}' = {v!r}; allowed: a real-valued "
                                     "rig key (not an integer or a list)")
            if key in seen:
                raise UserInputError(f"{where}: rig key '{key}' is set by both '{seen[key]}' and '{name}'; allowed: "
                                     "each rig key in one parameter")
            seen[key] = name
        b = cal.parameters[name]
        value = as_real(known[name])
        if not b.lower <= value <= b.upper:
            raise UserInputError(f"{where}: key 'parameters.{name}' spans {b.lower}..{b.upper}, but the rig value is "
                                 f"{value}; allowed: bounds that contain the rig value (the first start)")
    try:
        from ballscrew_mechanical import MechanicalOptions
        MechanicalOptions(**cal.model_options)
    except UserInputError as exc:
        raise UserInputError(f"{where}: key 'model_options': {exc}") from None
    data = read_load_test(cal.data_path())
    n, p = len(data), len(cal.parameters)
    if n <= p:
        raise UserInputError(f"{where}: load test '{cal.data_path()}' has {n} point(s) for {p} parameter(s); "
                             f"allowed: at least {p + 1} points (more points than parameters, for the residual "
                             "variance and the standard errors)")
    return cal
