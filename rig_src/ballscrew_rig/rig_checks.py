"""Geometry consistency of a rig: what each section's schema alone cannot see.

The rig's schema checks each value (positive lengths, angles in range) and each
section (spindle sections tile the spindle, a nut's bore is inside its body). These checks relate the
sections to each other, so that an impossible rig is a user mistake (exit 2) before any model runs:
the thread's root inside its nominal diameter, the nut bores around the screw, the balls on their
helix turns, the test and counter nut one ball set (as the mechanical model requires), the nuts side by side
without overlap and together shorter than the travel region, the sockets around their nuts, the
bearing dummies on the spindle and in their supports, every sensor on or inside its body, and a
thermal mesh of bounded size. Each message names the rig key, its value and what is allowed.
"""
from __future__ import annotations

import math
from typing import Any

from .safe_yaml import UserInputError

GEOMETRY_TOLERANCE_M = 1e-6
"""Slack of the fit checks (bore against screw, dummy against journal) [m]: far below any machining
tolerance, above the rounding of millimetre values written in metres."""
SENSOR_TOLERANCE_M = 0.002
"""How far a sensor may lie outside its body's surface [m]: a thermocouple bead with its glue or
clamp is 1-2 mm."""
MIN_ELEMENT_SIZE_M = 1e-4
"""Smallest thermal element size [m]: 0.1 mm, well below the thinnest wall of a rig (a few mm)."""
MAX_THERMAL_ELEMENTS = 200_000
"""Most elements of the thermal mesh (estimated from the sizes): the shipped mesh has 662, its
8-fold refinement (``refinement: 8``) 42 368; each element costs memory in the banded factor and
time in every increment."""
NUT_NAMES = ("test_nut", "counter_nut", "support_nut")


def check_rig(rig: Any, where: str) -> None:
    """All checks of this module on a validated rig.

    Parameters
    ----------
    rig
        A :class:`ballscrew_rig.Rig` (validated section by section).
    where
        The file, for messages (``rig file '...'``).

    Raises
    ------
    UserInputError
        The first inconsistency, naming the rig key, its value and what is allowed.
    """
    for check in (_thread, _nut_bores, _ball_tracks, _nut_pair, _nuts_side_by_side, _nut_system_fits_travel, _sockets, _bearing_seats,
                  _blocks, _sensors, _displacement_sensor, _mesh):
        problem = check(rig)
        if problem is not None:
            key, value, allowed = problem
            raise UserInputError(f"{where}: key '{key}' has value {_num(value)}; allowed: {allowed}")


def _num(value: Any) -> str:
    return f"{value:.6g}" if isinstance(value, float) else repr(value)


def _mm(x_m: float) -> str:
    return f"{x_m * 1e3:.6g} mm"


def _nuts(rig: Any) -> dict[str, Any]:
    return {name: getattr(rig.nuts, name) for name in NUT_NAMES}


def _thread_section(rig: Any) -> Any:
    return rig.spindle.section("thread")


def _thread(rig: Any):
    th = rig.spindle.thread
    if not th.root_diameter_m < th.nominal_diameter_m:
        return ("spindle.thread.root_diameter_m", th.root_diameter_m,
                f"less than spindle.thread.nominal_diameter_m = {_mm(th.nominal_diameter_m)} (the groove bottom "
                "lies inside the pitch circle of the balls)")
    section = _thread_section(rig)
    if not th.root_diameter_m < section.outer_diameter_m:
        return ("spindle.thread.root_diameter_m", th.root_diameter_m,
                f"less than the thread section's outer_diameter_m = {_mm(section.outer_diameter_m)}")
    return None


def _nut_bores(rig: Any):
    screw = _thread_section(rig).outer_diameter_m
    for name, nut in _nuts(rig).items():
        if nut.inner_diameter_m < screw - GEOMETRY_TOLERANCE_M:
            return (f"nuts.{name}.inner_diameter_m", nut.inner_diameter_m,
                    f"at least the screw's outer diameter {_mm(screw)} (spindle.sections 'thread'): the nut bore "
                    "surrounds the screw")
    return None


def _ball_tracks(rig: Any):
    th = rig.spindle.thread
    for name, nut in _nuts(rig).items():
        if nut.balls_per_turn * th.ball_diameter_m > th.helix_length_per_turn_m * (1 + 1e-9):
            return (f"nuts.{name}.balls_per_turn", nut.balls_per_turn,
                    f"at most {int(th.helix_length_per_turn_m / th.ball_diameter_m)}: balls of "
                    f"{_mm(th.ball_diameter_m)} side by side on one helix turn of {_mm(th.helix_length_per_turn_m)}")
        if nut.turns * th.lead_m > nut.length_m * (1 + 1e-9):
            return (f"nuts.{name}.turns", nut.turns,
                    f"at most length_m / spindle.thread.lead_m = {int(nut.length_m / th.lead_m + 1e-9)}: the loaded "
                    "turns lie inside the nut body")
    return None


def _nut_pair(rig: Any):
    """The mechanical model's one ball-set geometry for the preloaded pair (ballscrew_mechanical.model)."""
    tn, cn = rig.nuts.test_nut, rig.nuts.counter_nut
    for key in ("groove_conformity", "contact_angle_deg"):
        if getattr(cn, key) != getattr(tn, key):
            return (f"nuts.counter_nut.{key}", getattr(cn, key),
                    f"the test nut's value {getattr(tn, key):g} (the preloaded pair is one ball set)")
    return None


def _span(nut: Any) -> tuple[float, float]:
    """Axial extent of a nut relative to the test-nut centre [m]."""
    return nut.center_offset_m - nut.length_m / 2, nut.center_offset_m + nut.length_m / 2


def _nuts_side_by_side(rig: Any):
    nuts = sorted(_nuts(rig).items(), key=lambda item: item[1].center_offset_m)
    for (left_name, left), (right_name, right) in zip(nuts, nuts[1:]):
        gap = _span(right)[0] - _span(left)[1]
        if gap < -GEOMETRY_TOLERANCE_M:
            least = left.center_offset_m + (left.length_m + right.length_m) / 2
            moving = right_name if right_name != "test_nut" else left_name
            if moving == right_name:
                return (f"nuts.{right_name}.center_offset_m", right.center_offset_m,
                        f"at least {least:.6g} m: {right_name} would overlap {left_name} by {_mm(-gap)} (centre "
                        "distance at least half the sum of the two lengths)")
            return (f"nuts.{left_name}.center_offset_m", left.center_offset_m,
                    f"at most {right.center_offset_m - (left.length_m + right.length_m) / 2:.6g} m: {left_name} "
                    f"would overlap {right_name} by {_mm(-gap)} (centre distance at least half the sum of the two "
                    "lengths)")
    return None


def _nut_system_fits_travel(rig: Any):
    spans = [_span(n) for n in _nuts(rig).values()]
    system = max(b for _, b in spans) - min(a for a, _ in spans)
    tr = rig.spindle.travel_region
    if system > tr.z_end_m - tr.z_start_m + GEOMETRY_TOLERANCE_M:
        return ("spindle.travel_region", f"{tr.z_start_m:g} to {tr.z_end_m:g} m",
                f"a region at least as long as the nut system ({_mm(system)} from the first nut's start to the last "
                f"nut's end, nuts.*.center_offset_m and length_m), here {_mm(tr.z_end_m - tr.z_start_m)}")
    return None


def _sockets(rig: Any):
    nuts = _nuts(rig)
    for name, sock in rig.sockets.items():
        if not sock.inner_diameter_m < sock.outer_diameter_m:
            return (f"sockets.{name}.inner_diameter_m", sock.inner_diameter_m,
                    f"less than its outer_diameter_m = {_mm(sock.outer_diameter_m)}")
        for held in sock.holds:
            if held not in nuts:
                return (f"sockets.{name}.holds", sock.holds, f"names of nuts ({', '.join(NUT_NAMES)})")
            body = nuts[held].outer_diameter_m
            if sock.inner_diameter_m < body - GEOMETRY_TOLERANCE_M:
                return (f"sockets.{name}.inner_diameter_m", sock.inner_diameter_m,
                        f"at least the outer_diameter_m of the nut it holds, {held}: {_mm(body)}")
    return None


def _spindle_diameter_over(rig: Any, z0: float, z1: float) -> float:
    """Largest spindle diameter over the axial span z0..z1 [m]."""
    return max((s.outer_diameter_m for s in rig.spindle.sections if s.z_start_m < z1 and s.z_end_m > z0),
               default=0.0)


def _bearing_seats(rig: Any):
    length = rig.spindle.length_m
    for name, d in rig.bearing_dummies.items():
        key = f"bearing_dummies.{name}"
        if not d.z_start_m < d.z_end_m <= length + GEOMETRY_TOLERANCE_M:
            return (f"{key}.z_end_m", d.z_end_m,
                    f"greater than z_start_m = {d.z_start_m:g} m and at most spindle.length_m = {length:g} m")
        if not d.inner_diameter_m < d.outer_diameter_m:
            return (f"{key}.inner_diameter_m", d.inner_diameter_m, f"less than outer_diameter_m = {_mm(d.outer_diameter_m)}")
        journal = _spindle_diameter_over(rig, d.z_start_m, d.z_end_m)
        if d.inner_diameter_m < journal - GEOMETRY_TOLERANCE_M:
            return (f"{key}.inner_diameter_m", d.inner_diameter_m,
                    f"at least the spindle diameter under it, {_mm(journal)} (spindle.sections)")
        for sname, sup in rig.supports.items():
            if sup.bearing == d.bearing and sup.bore_diameter_m < d.outer_diameter_m - GEOMETRY_TOLERANCE_M:
                return (f"supports.{sname}.bore_diameter_m", sup.bore_diameter_m,
                        f"at least the outer_diameter_m of the {d.bearing} bearing dummy {name}: {_mm(d.outer_diameter_m)}")
    return None


def _blocks(rig: Any):
    for name, sup in rig.supports.items():
        if not sup.bore_diameter_m < min(sup.width_m, sup.height_m):
            return (f"supports.{name}.bore_diameter_m", sup.bore_diameter_m,
                    f"less than width_m and height_m ({_mm(min(sup.width_m, sup.height_m))}): the bore lies inside the block")
        if sup.base_contact_area_m2 > sup.width_m * sup.length_m * (1 + 1e-9):
            return (f"supports.{name}.base_contact_area_m2", sup.base_contact_area_m2,
                    f"at most width_m x length_m = {sup.width_m * sup.length_m:.6g} m^2")
    for name, table in rig.tables.items():
        if table.guide_contact_area_m2 > table.width_m * table.length_m * (1 + 1e-9):
            return (f"tables.{name}.guide_contact_area_m2", table.guide_contact_area_m2,
                    f"at most width_m x length_m = {table.width_m * table.length_m:.6g} m^2")
    return None


def _sensor_box(rig: Any, component: str) -> tuple[str, dict[str, tuple[float, float]], str] | None:
    """(frame, {coordinate: (low, high)}, description) of a body's extent in its sensor frame."""
    if component == "spindle":
        sp = rig.spindle
        return "rz", {"z_m": (0.0, sp.length_m), "r_m": (0.0, max(s.outer_diameter_m for s in sp.sections) / 2)}, \
            "the spindle (z from 0 to length_m, r up to the section's radius)"
    nuts = _nuts(rig)
    if component in nuts:
        n = nuts[component]
        return "rz", {"z_m": (-n.length_m / 2, n.length_m / 2),
                      "r_m": (n.inner_diameter_m / 2, max(n.outer_diameter_m, n.flange_outer_diameter_m) / 2)}, \
            f"{component} (z from its centre, r from its bore to its outer or flange radius)"
    if component in rig.sockets:
        s = rig.sockets[component]
        return "rz", {"z_m": (-s.length_m / 2, s.length_m / 2), "r_m": (s.inner_diameter_m / 2, s.outer_diameter_m / 2)}, \
            f"{component} (z from its centre, r from its bore to its outer radius)"
    if component in rig.bearing_dummies:
        d = rig.bearing_dummies[component]
        return "rz", {"z_m": (d.z_start_m, d.z_end_m), "r_m": (d.inner_diameter_m / 2, d.outer_diameter_m / 2)}, \
            f"{component} (z in the spindle frame, r from its bore to its outer radius)"
    if component in rig.tables:
        t = rig.tables[component]
        return "xyz", {"x_m": (-t.width_m / 2, t.width_m / 2), "y_m": (-t.thickness_m, 0.0),
                       "z_m": (-t.length_m / 2, t.length_m / 2)}, \
            f"{component} (origin at the centre of its top face, y down to -thickness_m)"
    if component in rig.supports:
        s = rig.supports[component]
        return "xyz", {"x_m": (-s.width_m / 2, s.width_m / 2), "y_m": (-s.height_m, s.height_m),
                       "z_m": (-s.length_m / 2, s.length_m / 2)}, \
            f"{component} (origin on its bore axis, outside the bore)"
    return None


def _sensors(rig: Any):
    tol = SENSOR_TOLERANCE_M
    for name, s in rig.sensors.items():
        box = _sensor_box(rig, s.component)
        if box is None:  # ambient
            continue
        frame, extent, what = box
        for coord, (lo, hi) in extent.items():
            value = getattr(s, coord)
            if value is None:
                if frame == "rz":
                    return (f"sensors.{name}.{coord}", None, f"a number: a sensor on {s.component} needs z_m and r_m")
                continue
            if not math.isfinite(value) or not lo - tol <= value <= hi + tol:
                return (f"sensors.{name}.{coord}", value,
                        f"{lo:.6g} to {hi:.6g} m, on or inside {what}, within {_mm(tol)}")
        if s.component == "spindle":
            radius = _spindle_diameter_over(rig, s.z_m, s.z_m) / 2 or max(x.outer_diameter_m for x in rig.spindle.sections) / 2
            if s.r_m > radius + tol:
                return (f"sensors.{name}.r_m", s.r_m, f"at most the spindle radius at z_m = {s.z_m:g} m, "
                        f"{radius:.6g} m (within {_mm(tol)})")
        if s.component in rig.supports:
            bore = rig.supports[s.component].bore_diameter_m / 2
            r = math.hypot(s.x_m or 0.0, s.y_m or 0.0)
            if r < bore - tol:
                return (f"sensors.{name}.x_m", s.x_m, f"a point outside the bore of {s.component}: hypot(x_m, y_m) "
                        f"= {r:.6g} m, at least the bore radius {bore:.6g} m (within {_mm(tol)})")
    return None


def _displacement_sensor(rig: Any):
    """The LVDT's tip touches the test nut (its own frame, origin at the centre) and its holder is
    no longer than the spindle (thesis §3.1: the holder reaches from the support nut to the test nut)."""
    s, nut = rig.displacement_sensor, rig.nuts.test_nut
    half = nut.length_m / 2
    if not -half <= s.touch_point_z_m <= half:
        return ("displacement_sensor.touch_point_z_m", s.touch_point_z_m,
                f"a point of the test nut, -{half:.6g} to {half:.6g} m from its centre (nuts.test_nut.length_m / 2)")
    if s.holder_length_m > rig.spindle.length_m:
        return ("displacement_sensor.holder_length_m", s.holder_length_m,
                f"at most the spindle length {rig.spindle.length_m:.6g} m")
    if s.holder_material not in rig.materials:
        return ("displacement_sensor.holder_material", s.holder_material, f"a key of materials: {', '.join(rig.materials)}")
    return None


def _count(extent_m: float, size_m: float, refinement: int) -> int:
    return max(1, math.ceil(extent_m / size_m - 1e-9)) * refinement


def estimated_thermal_elements(rig: Any) -> int:
    """Elements of the thermal mesh estimated from the element sizes and the body extents (a lower
    bound of the mesh of ``ballscrew_thermal.geometry``, which also cuts at every edge)."""
    m, ref = rig.thermal_mesh, rig.thermal_mesh.refinement
    sp, tr = rig.spindle, rig.spindle.travel_region
    r_max = max(s.outer_diameter_m for s in sp.sections) / 2
    axial = tr.segments * ref + _count(sp.length_m - (tr.z_end_m - tr.z_start_m), m.spindle_axial_element_m, ref)
    total = _count(r_max, m.spindle_radial_element_m, ref) * axial
    for n in _nuts(rig).values():
        wall = (max(n.outer_diameter_m, n.flange_outer_diameter_m) - n.inner_diameter_m) / 2
        total += _count(wall, m.nut_radial_element_m, ref) * _count(n.length_m, m.nut_axial_element_m, ref)
    for s in rig.sockets.values():
        total += _count((s.outer_diameter_m - s.inner_diameter_m) / 2, m.socket_radial_element_m, ref) \
            * _count(s.length_m, m.socket_axial_element_m, ref)
    for d in rig.bearing_dummies.values():
        total += _count((d.outer_diameter_m - d.inner_diameter_m) / 2, m.bearing_dummy_radial_element_m, ref) \
            * _count(d.z_end_m - d.z_start_m, m.bearing_dummy_axial_element_m, ref)
    for s in rig.supports.values():
        total += _count((max(s.width_m, s.height_m) - s.bore_diameter_m) / 2, m.support_radial_element_m, ref) \
            * _count(s.length_m, m.support_axial_element_m, ref)
    for t in rig.tables.values():
        total += _count(math.sqrt(t.width_m * t.length_m / math.pi), m.table_radial_element_m, ref) \
            * _count(t.thickness_m, m.table_thickness_element_m, ref)
    return total


def _mesh(rig: Any):
    m = rig.thermal_mesh
    for key, value in m.model_dump().items():
        if key.endswith("_element_m") and value < MIN_ELEMENT_SIZE_M:
            return (f"thermal_mesh.{key}", value, f"at least {MIN_ELEMENT_SIZE_M:g} m (an element of 0.1 mm is far "
                    "below the thinnest wall of the rig)")
    n = estimated_thermal_elements(rig)
    if n > MAX_THERMAL_ELEMENTS:
        finest = min((k for k in m.model_dump() if k.endswith("_element_m")), key=lambda k: getattr(m, k))
        return (f"thermal_mesh.{finest}", getattr(m, finest),
                f"element sizes (and refinement = {m.refinement}) that give at most {MAX_THERMAL_ELEMENTS} elements "
                f"(these give about {n}: memory of the banded factor and time of every increment grow with it)")
    return None
