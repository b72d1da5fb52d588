"""The test rig as typed data: one description that the thermal and the mechanical model read.

The YAML file stores every number as ``{value: ..., source: ...}`` with the unit in the key
(``length_m``). :func:`load_rig` checks that every number has a source, strips the sources into
:attr:`Rig.sources` (dotted key -> source) and validates the plain values into frozen pydantic
objects, so model code reads ``rig.spindle.length_m`` as a float in SI units.
"""
from __future__ import annotations

import math
from functools import cached_property
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, PrivateAttr, field_validator, model_validator

from .safe_yaml import UserInputError, load_yaml_mapping
from .units import RAD_S_TO_RPM, degC_to_K
from .validation import StrictModel, validate_or_raise
from .vocabulary import SENSOR_NAMES

PosFloat = Field(gt=0, allow_inf_nan=False)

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


class Material(StrictModel):
    density_kg_m3: float = PosFloat
    specific_heat_J_kgK: float = PosFloat
    conductivity_W_mK: float = PosFloat
    youngs_modulus_Pa: float = PosFloat
    poisson_ratio: float = Field(gt=0, lt=0.5)
    thermal_expansion_1_K: float = PosFloat


class Lubricant(StrictModel):
    designation: str
    density_kg_m3: float = PosFloat
    kinematic_viscosity_20degC_mm2_s: float = PosFloat
    kinematic_viscosity_40degC_mm2_s: float = PosFloat
    pressure_viscosity_coefficient_1_Pa: float = PosFloat
    thermal_conductivity_W_mK: float = PosFloat
    temperature_viscosity_coefficient_1_K: float = PosFloat


class SpindleSection(StrictModel):
    name: str
    z_start_m: float = Field(ge=0, allow_inf_nan=False)
    z_end_m: float = PosFloat
    outer_diameter_m: float = PosFloat


class Thread(StrictModel):
    nominal_diameter_m: float = PosFloat
    root_diameter_m: float = PosFloat
    lead_m: float = PosFloat
    ball_diameter_m: float = PosFloat
    groove_conformity: float = Field(gt=0.5, lt=1.0)
    contact_angle_deg: float = Field(gt=0, lt=90)
    groove_depth_length_m: float = PosFloat

    @property
    def helix_angle_rad(self) -> float:
        """Lead angle of the helix at the nominal diameter, atan(P / (pi d_m)) [rad]."""
        return math.atan(self.lead_m / (math.pi * self.nominal_diameter_m))

    @property
    def helix_length_per_turn_m(self) -> float:
        """Length of one helix turn at the nominal diameter [m]."""
        return math.hypot(math.pi * self.nominal_diameter_m, self.lead_m)


class TravelRegion(StrictModel):
    z_start_m: float = PosFloat
    z_end_m: float = PosFloat
    segments: int = Field(gt=0)

    @property
    def segment_edges_m(self) -> list[float]:
        """Axial edges of the equal-area segments, in position order (never by name) [m]."""
        n, a, b = self.segments, self.z_start_m, self.z_end_m
        return [a + (b - a) * i / n for i in range(n + 1)]


class Spindle(StrictModel):
    length_m: float = PosFloat
    sections: list[SpindleSection]
    thread: Thread
    travel_region: TravelRegion

    @model_validator(mode="after")
    def _sections_tile_spindle(self) -> "Spindle":
        z = 0.0
        for s in self.sections:
            if abs(s.z_start_m - z) > 1e-12 or s.z_end_m <= s.z_start_m:
                raise ValueError(f"section '{s.name}' spans {s.z_start_m}..{s.z_end_m} m; allowed: sections "
                                 f"that follow each other from 0 to length_m without gaps (expected start {z})")
            z = s.z_end_m
        if abs(z - self.length_m) > 1e-12:
            raise ValueError(f"sections end at {z} m; allowed: they end at length_m = {self.length_m}")
        thread = self.section("thread")
        tr = self.travel_region
        if not (thread.z_start_m <= tr.z_start_m < tr.z_end_m <= thread.z_end_m):
            raise ValueError("travel_region must lie within the thread section")
        return self

    def section(self, name: str) -> SpindleSection:
        for s in self.sections:
            if s.name == name:
                return s
        raise KeyError(name)

    def volume_m3(self) -> float:
        return sum(math.pi / 4 * s.outer_diameter_m ** 2 * (s.z_end_m - s.z_start_m) for s in self.sections)

    def free_surface_m2(self) -> float:
        """Outer cylinders plus the two end faces plus the annular shoulders [m^2]."""
        area = sum(math.pi * s.outer_diameter_m * (s.z_end_m - s.z_start_m) for s in self.sections)
        d = [0.0] + [s.outer_diameter_m for s in self.sections] + [0.0]
        area += sum(math.pi / 4 * abs(d[i + 1] ** 2 - d[i] ** 2) for i in range(len(d) - 1))
        return area


class Nut(StrictModel):
    center_offset_m: float = Field(allow_inf_nan=False)
    length_m: float = PosFloat
    inner_diameter_m: float = PosFloat
    outer_diameter_m: float = PosFloat
    flange_outer_diameter_m: float = PosFloat
    flange_length_m: float = Field(ge=0, allow_inf_nan=False)
    flange_side: Literal["near", "far"]
    turns: int = Field(gt=0)
    balls_per_turn: int = Field(gt=0)
    groove_conformity: float = Field(gt=0.5, lt=1.0)
    contact_angle_deg: float = Field(gt=0, lt=90)

    @model_validator(mode="after")
    def _geometry(self) -> "Nut":
        if not self.inner_diameter_m < self.outer_diameter_m <= self.flange_outer_diameter_m:
            raise ValueError("allowed: inner_diameter_m < outer_diameter_m <= flange_outer_diameter_m")
        if self.flange_length_m >= self.length_m:
            raise ValueError("allowed: flange_length_m < length_m")
        return self

    @property
    def balls(self) -> int:
        return self.turns * self.balls_per_turn

    def volume_m3(self) -> float:
        body = math.pi / 4 * (self.outer_diameter_m ** 2 - self.inner_diameter_m ** 2) * self.length_m
        flange = math.pi / 4 * (self.flange_outer_diameter_m ** 2 - self.outer_diameter_m ** 2) * self.flange_length_m
        return body + flange

    def free_surface_m2(self) -> float:
        """Outer cylinder, flange rim and the faces (bore excluded: it is the nut-screw contact) [m^2]."""
        outer = math.pi * self.outer_diameter_m * (self.length_m - self.flange_length_m)
        rim = math.pi * self.flange_outer_diameter_m * self.flange_length_m
        faces = math.pi / 4 * (self.outer_diameter_m ** 2 - self.inner_diameter_m ** 2) \
            + math.pi / 4 * (self.flange_outer_diameter_m ** 2 - self.inner_diameter_m ** 2)
        return outer + rim + faces

    def bore_area_m2(self) -> float:
        return math.pi * self.inner_diameter_m * self.length_m


class Nuts(StrictModel):
    test_nut: Nut
    counter_nut: Nut
    support_nut: Nut

    @field_validator("test_nut")
    @classmethod
    def _test_nut_is_origin(cls, v: Nut) -> Nut:
        if v.center_offset_m != 0.0:
            raise ValueError("allowed: 0 (the nut position is the test nut's centre)")
        return v


class Preload(StrictModel):
    force_N: float = PosFloat
    spacer_stiffness_N_m: float = PosFloat
    spacer_length_m: float = PosFloat


SensorMount = Literal["thread_at_test_nut", "support_nut"]
"""What the displacement sensor reads the test nut against: the screw thread next to the test nut
(the thesis' comparison quantity, §3.2 and §6.5) or a support nut on the same thread that carries
the sensor's holder (thesis §3.1, Fig. 19)."""


class LoadTestApparatus(StrictModel):
    """How the rig's load test applies its force (thesis §3.1: hydraulic actuators on a second ball
    screw, load sensors between actuator and test nut).

    ``force_offset_N``: force measured by the load sensor but not reaching the test nut's balls
    (guide friction of the test-nut table, a zero offset of the load sensor): the nut carries
    ``F - force_offset_N`` when the test reads ``F``.
    """

    force_offset_N: float = Field(default=0.0, ge=-1.0e5, le=1.0e5, allow_inf_nan=False)

    def nut_load_N(self, applied_load_N: float) -> float:
        """Axial load on the test nut's balls for a load-test reading ``applied_load_N`` [N]."""
        return float(applied_load_N) - self.force_offset_N


class DisplacementSensor(StrictModel):
    """The axial displacement sensor (LVDT) that reads the test nut (thesis §3.1-3.2).

    ``mount`` ``support_nut``: the holder is clamped at the support nut's centre and reaches the
    test nut's touch point; ``holder_length_m`` is the holder length between the clamp and the
    sensor tip (its thermal growth is in the reading), ``holder_material`` a key of ``materials``,
    ``touch_point_z_m`` the touch point in the test nut's own frame (origin at its centre).
    ``thread_at_test_nut``: the test nut relative to the thread next to it (holder values unused).
    """

    mount: SensorMount
    holder_length_m: float = PosFloat
    holder_material: str
    touch_point_z_m: float = Field(allow_inf_nan=False)


class Socket(StrictModel):
    holds: list[str]
    center_offset_m: float = Field(allow_inf_nan=False)
    length_m: float = PosFloat
    inner_diameter_m: float = PosFloat
    outer_diameter_m: float = PosFloat

    def volume_m3(self) -> float:
        return math.pi / 4 * (self.outer_diameter_m ** 2 - self.inner_diameter_m ** 2) * self.length_m

    def free_surface_m2(self) -> float:
        return math.pi * self.outer_diameter_m * self.length_m \
            + 2 * math.pi / 4 * (self.outer_diameter_m ** 2 - self.inner_diameter_m ** 2)


class Table(StrictModel):
    carries: str
    width_m: float = PosFloat
    length_m: float = PosFloat
    thickness_m: float = PosFloat
    guide_contact_area_m2: float = PosFloat

    def volume_m3(self) -> float:
        return self.width_m * self.length_m * self.thickness_m

    def free_surface_m2(self) -> float:
        """Top, sides and bottom less the guide carriages [m^2]."""
        top = self.width_m * self.length_m
        sides = 2 * (self.width_m + self.length_m) * self.thickness_m
        return 2 * top + sides - self.guide_contact_area_m2


class Support(StrictModel):
    bearing: Literal["fixed", "loose"]
    width_m: float = PosFloat
    height_m: float = PosFloat
    length_m: float = PosFloat
    bore_diameter_m: float = PosFloat
    base_contact_area_m2: float = PosFloat

    def volume_m3(self) -> float:
        return self.width_m * self.height_m * self.length_m - math.pi / 4 * self.bore_diameter_m ** 2 * self.length_m

    def free_surface_m2(self) -> float:
        faces = 2 * (self.width_m * self.height_m - math.pi / 4 * self.bore_diameter_m ** 2)
        box = 2 * self.height_m * self.length_m + 2 * self.width_m * self.length_m
        return faces + box - self.base_contact_area_m2


class BearingDummy(StrictModel):
    bearing: Literal["fixed", "loose"]
    z_start_m: float = PosFloat
    z_end_m: float = PosFloat
    inner_diameter_m: float = PosFloat
    outer_diameter_m: float = PosFloat

    def volume_m3(self) -> float:
        return math.pi / 4 * (self.outer_diameter_m ** 2 - self.inner_diameter_m ** 2) * (self.z_end_m - self.z_start_m)

    def free_surface_m2(self) -> float:
        return 2 * math.pi / 4 * (self.outer_diameter_m ** 2 - self.inner_diameter_m ** 2)


class FixedBearing(StrictModel):
    designation: str
    count: int = Field(gt=0)
    reference_torque_Nm: float = PosFloat


class LooseBearing(StrictModel):
    designation: str
    count: int = Field(gt=0)
    f0: float = PosFloat
    mean_diameter_mm: float = PosFloat
    grease_base_oil_viscosity_mm2_s: float = PosFloat


class Bearings(StrictModel):
    fixed: FixedBearing
    loose: LooseBearing


class Sensor(StrictModel):
    component: str
    z_m: float | None = None
    r_m: float | None = None
    x_m: float | None = None
    y_m: float | None = None
    source_note: str | None = None


class Contact(StrictModel):
    name: str
    parameter: Literal[
        "alpha_nut_screw", "alpha_nut_counternut", "alpha_nut_socket", "alpha_socket_support",
        "alpha_bearings_spindle", "alpha_bearings_supports", "alpha_sink"]
    between: tuple[str, str]


class ConvectionSurface(StrictModel):
    component: str
    surface: str
    moving: ConvectionCase
    still: ConvectionCase


class StribeckTable(StrictModel):
    """The measured nut friction torque over spindle speed (thesis §6.4)."""

    speed_rpm: list[float]
    torque_Nm: list[float]

    def torque_Nm_at(self, spindle_speed_rad_s):
        """Nut friction torque [N m] at |speed| (a float or an array of speeds [rad/s]): linear in
        the table, held constant beyond its ends."""
        torque = np.interp(np.abs(spindle_speed_rad_s) * RAD_S_TO_RPM, self.speed_rpm, self.torque_Nm)
        return float(torque) if np.ndim(torque) == 0 else torque

    @model_validator(mode="after")
    def _monotonic(self) -> "StribeckTable":
        s = self.speed_rpm
        if len(s) < 2 or len(s) != len(self.torque_Nm):
            raise ValueError("allowed: at least two points and as many torques as speeds")
        if any(b <= a for a, b in zip(s, s[1:])) or s[0] < 0:
            raise ValueError("allowed: speeds >= 0 in strictly increasing order")
        if any(not (t > 0 and math.isfinite(t)) for t in self.torque_Nm):
            raise ValueError("allowed: positive finite torques")
        return self


class SteinertParameters(StrictModel):
    B: float = PosFloat
    C: float = PosFloat
    roughness_ball_um: float = PosFloat
    roughness_groove_um: float = PosFloat
    slide_friction: float = PosFloat
    slide_friction_adjusted: float = PosFloat
    coulomb_friction: float = PosFloat
    coulomb_friction_adjusted: float = PosFloat
    damping_constant: float = PosFloat


class OlaruParameters(StrictModel):
    B: float = PosFloat
    C: float = PosFloat
    roughness_ball_um: float = PosFloat
    roughness_groove_um: float = PosFloat
    mu_0: float = PosFloat
    mu_0_adjusted: float = PosFloat
    mu_min: float = PosFloat
    ball_friction: float = PosFloat
    slide_friction: float = PosFloat


class FrictionParameters(StrictModel):
    steinert: SteinertParameters
    olaru: OlaruParameters


class ThermalParameterSet(StrictModel):
    """The calibration parameters of thesis Tables 4 and 5 (one set)."""

    fix_bearing_factor: float = PosFloat
    loose_bearing_factor: float = PosFloat
    nut_screw_factor: float = PosFloat
    internal_conduction: float = PosFloat
    alpha_bearings_spindle_W_m2K: float = PosFloat
    alpha_bearings_supports_W_m2K: float = PosFloat
    alpha_sink_W_m2K: float = PosFloat
    alpha_nut_screw_W_m2K: float = PosFloat
    alpha_nut_counternut_W_m2K: float = PosFloat
    alpha_nut_socket_W_m2K: float = PosFloat
    alpha_socket_support_W_m2K: float = PosFloat


class ThermalParameterSets(StrictModel):
    literature: ThermalParameterSet
    calibrated: ThermalParameterSet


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
        from .overlay import apply_overlay
        raw = apply_overlay(raw, overlay)
    plain, sources = strip_sources(raw)
    # a value from the overlay is named with the overlay: that is the file the user must change
    where = f"rig file '{path}'" + (f" with overlay '{overlay}'" if overlay is not None else "")
    rig = validate_or_raise(Rig, plain, where)
    from .rig_checks import check_rig  # geometry across sections
    check_rig(rig, where)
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
    from .paths import shipped_rigs

    return shipped_rigs()[DEFAULT_RIG_NAME]


class ThermalMesh(StrictModel):
    """Mesh settings of the axisymmetric thermal finite-element model (issue 3).

    Element sizes are upper bounds [m]: every interval between geometric edges is cut into
    ``ceil(length / size)`` equal elements, times ``refinement`` (a uniform refinement factor).
    In the spindle's travel region there are ``refinement`` elements per surface segment.
    ``socket_base_contact_width_m`` is a property of the equivalent bodies: the flat base of a nut
    socket on its table (contact area = width x socket length).
    """

    refinement: int = Field(ge=1, le=8)
    spindle_radial_element_m: float = PosFloat
    spindle_axial_element_m: float = PosFloat
    nut_radial_element_m: float = PosFloat
    nut_axial_element_m: float = PosFloat
    socket_radial_element_m: float = PosFloat
    socket_axial_element_m: float = PosFloat
    bearing_dummy_radial_element_m: float = PosFloat
    bearing_dummy_axial_element_m: float = PosFloat
    support_radial_element_m: float = PosFloat
    support_axial_element_m: float = PosFloat
    table_radial_element_m: float = PosFloat
    table_thickness_element_m: float = PosFloat
    socket_base_contact_width_m: float = PosFloat


Rig.model_rebuild()
