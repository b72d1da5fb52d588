"""The test rig as typed data: one description that the thermal and the mechanical model read.

The YAML file stores every number as ``{value: ..., source: ...}`` with the unit in the key
(``length_m``). :func:`load_rig` checks that every number has a source, strips the sources into
:attr:`Rig.sources` (dotted key -> source) and validates the plain values into frozen pydantic
objects, so model code reads ``rig.spindle.length_m`` as a float in SI units.
"""
from __future__ import annotations

from functools import cached_property
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, PrivateAttr, model_validator

from .overlay import apply_overlay
from .paths import shipped_rigs
from .rig_checks import check_rig
from .rig_drive import Bearings, DisplacementSensor, FrictionParameters, LoadTestApparatus, Preload, StribeckTable
from .rig_geometry import BearingDummy, Lubricant, Material, Nuts, Socket, Spindle, Support, Table
from .rig_thermal import ThermalMesh, ThermalParameterSets
from .safe_yaml import UserInputError, load_yaml_mapping
from .units import degC_to_K
from .validation import StrictModel, validate_or_raise
from .vocabulary import SENSOR_NAMES, THERMAL_PARAMETER_NAMES

# Keys whose value is a name or a choice, not a measured number: they need no source.
DESCRIPTIVE_KEYS = frozenset({
    "name", "designation", "component", "holds", "carries", "bearing", "flange_side", "parameter",
    "between", "surface", "moving", "still", "source_note", "mount", "holder_material",
})

ConvectionCase = Literal[
    "rotating_cylinder", "moving_cylinder", "moving_plane_lengthwise", "horizontal_cylinder",
    "horizontal_cylinder_inside", "vertical_plane", "horizontal_plane_up", "horizontal_plane_down",
    "inclined_plane", "horizontal_gap",
]
"""Convection correlations of thesis Table 1 (moving: forced; still: free)."""


def strip_sources(data: Any, path: str = "", sources: dict[str, str] | None = None) -> tuple[Any, dict[str, str]]:
    """Replace every ``{value, source}`` leaf by its value, collecting the sources.

    Raises
    ------
    UserInputError
        A number (or list of numbers) without a source, or a source that is not a non-empty string.
    """
    sources = {} if sources is None else sources
    if isinstance(data, dict):
        if set(data) == {"value", "source"}:
            src = data["source"]
            if not isinstance(src, str) or not src.strip():
                raise UserInputError(f"rig key '{path}': 'source' is {src!r}; allowed: a non-empty string")
            sources[path] = src
            return data["value"], sources
        if "value" in data or "source" in data:
            raise UserInputError(
                f"rig key '{path}': has keys {sorted(data)}; allowed: exactly 'value' and 'source' for a number")
        out = {}
        for key, val in data.items():
            sub = f"{path}.{key}" if path else str(key)
            if key in DESCRIPTIVE_KEYS:
                out[key] = val
            else:
                out[key], _ = strip_sources(val, sub, sources)
        return out, sources
    if isinstance(data, list):
        return [strip_sources(v, f"{path}[{i}]", sources)[0] for i, v in enumerate(data)], sources
    if isinstance(data, (int, float)) and not isinstance(data, bool):
        raise UserInputError(f"rig key '{path}': value {data!r} has no source; allowed: {{value: {data!r}, source: '...'}}")
    return data, sources


class Sensor(StrictModel):
    component: str
    z_m: float | None = None
    r_m: float | None = None
    x_m: float | None = None
    y_m: float | None = None
    source_note: str | None = None


ContactParameter = Literal[tuple(name.removesuffix("_W_m2K") for name in THERMAL_PARAMETER_NAMES
                                 if name.startswith("alpha_"))]
"""The heat transfer coefficient of a contact: a thermal parameter ``alpha_*`` without its unit."""


class Contact(StrictModel):
    name: str
    parameter: ContactParameter
    between: tuple[str, str]


class ConvectionSurface(StrictModel):
    component: str
    surface: str
    moving: ConvectionCase
    still: ConvectionCase


class Rig(StrictModel):
    """The whole test rig (SI units; see the YAML file for every value's source)."""

    name: str
    assembly_temperature_degC: float = Field(gt=-273.15, allow_inf_nan=False)
    """Temperature at which the rig's dimensions and preload hold; thermal strain is relative to it."""
    materials: dict[str, Material]
    lubricant: Lubricant
    spindle: Spindle
    nuts: Nuts
    preload: Preload
    displacement_sensor: DisplacementSensor
    load_test: LoadTestApparatus = Field(default_factory=LoadTestApparatus)
    sockets: dict[str, Socket]
    tables: dict[str, Table]
    supports: dict[str, Support]
    bearing_dummies: dict[str, BearingDummy]
    bearings: Bearings
    sensors: dict[str, Sensor]
    contacts: list[Contact]
    convection: list[ConvectionSurface]
    stribeck_table: StribeckTable
    friction: FrictionParameters
    thermal_parameters: ThermalParameterSets
    thermal_mesh: ThermalMesh

    _sources: dict[str, str] = PrivateAttr(default_factory=dict)
    _path: Path | None = PrivateAttr(default=None)

    @property
    def sources(self) -> dict[str, str]:
        """Dotted key -> source string, for every number of the rig file."""
        return self._sources

    @property
    def path(self) -> Path | None:
        return self._path

    @property
    def steel(self) -> Material:
        return self.materials["steel"]

    @property
    def assembly_temperature_K(self) -> float:
        """:attr:`assembly_temperature_degC` in kelvin."""
        return degC_to_K(self.assembly_temperature_degC)

    @model_validator(mode="after")
    def _cross_references(self) -> "Rig":
        expected = set(SENSOR_NAMES)
        if set(self.sensors) != expected:
            missing = sorted(expected - set(self.sensors), key=lambda s: int(s[1:]))
            extra = sorted(set(self.sensors) - expected)
            raise ValueError(f"sensors must be exactly T1..T18; missing {missing}, unexpected {extra}")
        if self.displacement_sensor.holder_material not in self.materials:
            raise ValueError(f"displacement_sensor.holder_material: value {self.displacement_sensor.holder_material!r}; "
                             f"allowed: one of the materials {sorted(self.materials)}")
        components = set(self.component_names()) | {"ambient"}
        for name, s in self.sensors.items():
            if s.component not in components:
                raise ValueError(f"sensor {name} sits on unknown component '{s.component}'")
        for c in self.convection:
            if c.component not in components:
                raise ValueError(f"convection surface on unknown component '{c.component}'")
        for c in self.contacts:
            for side in c.between:
                comp = side.split(".")[0]
                if comp not in components | {"ground"}:
                    raise ValueError(f"contact '{c.name}' names unknown component '{comp}'")
        return self

    def component_names(self) -> list[str]:
        """All thermal bodies, in a fixed order."""
        return (["spindle"] + list(type(self.nuts).model_fields) + list(self.sockets) + list(self.tables)
                + list(self.supports) + list(self.bearing_dummies))

    def component_volume_m3(self, name: str) -> float:
        return self._component(name).volume_m3()

    def component_mass_kg(self, name: str) -> float:
        return self.component_volume_m3(name) * self.steel.density_kg_m3

    def component_free_surface_m2(self, name: str) -> float:
        return self._component(name).free_surface_m2()

    def _component(self, name: str) -> Any:
        if name == "spindle":
            return self.spindle
        for group in (dict(self.nuts), self.sockets, self.tables, self.supports, self.bearing_dummies):
            if name in group:
                return group[name]
        raise KeyError(name)

    @cached_property
    def balls_total(self) -> int:
        """Loaded balls of the nut-screw interface (test nut + counter nut; thesis Table 9: 168)."""
        return self.nuts.test_nut.balls + self.nuts.counter_nut.balls

    def nut_center_range_m(self) -> tuple[float, float]:
        """Test-nut centre positions for which every nut stays inside the travel region [m]."""
        left = min(n.center_offset_m - n.length_m / 2 for n in dict(self.nuts).values())
        right = max(n.center_offset_m + n.length_m / 2 for n in dict(self.nuts).values())
        tr = self.spindle.travel_region
        return tr.z_start_m - left, tr.z_end_m - right

    def parking_position_m(self) -> float:
        """Where the test nut stands when no cycle says otherwise [m]: the motor-side end of
        :meth:`nut_center_range_m`, where a pendulum cycle starts by default and where a load test
        before the run is made."""
        return self.nut_center_range_m()[0]


def load_rig(path: Path | str, overlay: Path | str | None = None) -> Rig:
    """Load and validate a rig YAML file; ``overlay``: a rig overlay file whose values replace the
    rig's (:mod:`ballscrew_rig.overlay`, e.g. calibrated mechanical values).

    Raises
    ------
    UserInputError
        Anything wrong with the file, with one message naming the key, the value and what is allowed.
    """
    path = Path(path)
    raw = load_yaml_mapping(path, "rig")
    if overlay is not None:
        raw = apply_overlay(raw, overlay)
    plain, sources = strip_sources(raw)
    # a value from the overlay is named with the overlay: that is the file the user must change
    where = f"rig file '{path}'" + (f" with overlay '{overlay}'" if overlay is not None else "")
    rig = validate_or_raise(Rig, plain, where)
    check_rig(rig, where)  # geometry across sections
    rig._sources = sources
    rig._path = path.resolve()
    return rig


_RIG_CACHE: dict[bytes, Rig] = {}


def load_rig_cached(path: Path | str) -> Rig:
    """:func:`load_rig`, parsed once per file content (a ``Rig`` is frozen, so users may share it;
    the FMU slaves use this: many instances of one FMU in a process read the same rig)."""
    data = Path(path).read_bytes()
    rig = _RIG_CACHE.get(data)
    if rig is None:
        rig = _RIG_CACHE[data] = load_rig(path)
    return rig


DEFAULT_RIG_NAME = "wzl_test_rig"


def default_rig_path() -> Path:
    """The WZL test rig shipped with the package (``ballscrew_rig/rigs/wzl_test_rig.yaml``; the rig
    the FMUs embed by default). Scenarios name it as ``rig: wzl_test_rig``."""
    return shipped_rigs()[DEFAULT_RIG_NAME]
