"""The rig's bodies as typed data: materials, lubricant, spindle and thread, nuts, sockets,
tables, supports and bearing dummies (thesis §3.1, Tables 2 and 3); each body gives its volume and
free surface to the thermal model.
"""
from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, field_validator, model_validator

from .validation import PosFloat, StrictModel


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
