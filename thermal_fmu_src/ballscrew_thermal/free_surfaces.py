"""The free surfaces of the thermal bodies and the nut-socket air gaps, per ``rig.convection`` (thesis
§4.1, Table 1): nodal area distribution, real area, characteristic lengths and motion of each surface.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .contacts import Gap, build_gap, table_patch_radius
from .geometry import Body, socket_base_area_m2, socket_of


@dataclass
class ConvectionSurface:
    """A free surface losing heat to ambient air: nodal distribution (sum 1), real area, Table 1 cases."""

    name: str
    nodes: np.ndarray
    weights: np.ndarray
    area_m2: float
    moving_case: str
    still_case: str
    moving_length_m: float
    still_length_m: float
    motion: str  # "spindle" (rotates with omega), "nut" (travels with the nut) or "none"


def build_free_surfaces(rig, bodies: dict[str, Body],
                        offsets: dict[str, int]) -> tuple[list[ConvectionSurface], list[Gap]]:
    """The convection surfaces and the air gaps of ``rig.convection``, in its order (surfaces with no
    free area left are dropped)."""
    gaps: list[Gap] = []
    conv: list[ConvectionSurface] = []
    gap_components = {c.component for c in rig.convection if c.surface == "gap"}
    contact_faces = set()
    for c in rig.contacts:
        for side in c.between:
            contact_faces.add(side)
    for entry in rig.convection:
        if entry.surface == "gap":
            gaps.append(build_gap(rig, bodies, offsets, entry.component))
            continue
        body = bodies[entry.component]
        w, area, lm, ls, motion = _convection_surface(rig, body, entry, gap_components, contact_faces)
        if area <= 0 or not np.any(w > 0):
            continue
        idx = np.nonzero(w)[0]
        conv.append(ConvectionSurface(f"{entry.component}.{entry.surface}", idx + offsets[entry.component],
                                      w[idx] / w.sum(), area, entry.moving, entry.still, lm, ls, motion))
    return conv, gaps


def characteristic_length(case: str, diameter: float, height: float, plate: float, along: float) -> float:
    """The length [m] a Table 1 case's correlation takes, from the surface's dimensions [m]."""
    return {"rotating_cylinder": diameter, "horizontal_cylinder": diameter, "horizontal_cylinder_inside": diameter,
            "moving_cylinder": along, "moving_plane_lengthwise": along, "vertical_plane": height,
            "inclined_plane": height, "horizontal_plane_up": plate, "horizontal_plane_down": plate,
            "horizontal_gap": height}[case]


def _convection_surface(rig, body: Body, entry, gap_components, contact_faces):
    """Nodal area weights, real area, characteristic lengths (moving, still) and motion of a free surface."""
    w, area, dims, motion = _SURFACES[body.kind](rig, body, entry.surface, gap_components, contact_faces)
    return (w, area, characteristic_length(entry.moving, **dims), characteristic_length(entry.still, **dims), motion)


def _spindle_surface(rig, body: Body, surf: str, gap_components, contact_faces):
    d_thread = rig.spindle.section("thread").outer_diameter_m
    if surf == "outer":
        w = body.surface_weights("+r")
        for d in rig.bearing_dummies.values():  # bearing seats are contacts, not free surfaces
            w -= body.surface_weights("+r", None, d.z_start_m, d.z_end_m)
        w = np.clip(w, 0, None)
    else:
        w = body.surface_weights("+z") + body.surface_weights("-z")
    dims = {"diameter": d_thread, "height": d_thread, "plate": d_thread / 4, "along": d_thread}
    return w, float(w.sum()), dims, "spindle"


def _nut_surface(rig, body: Body, surf: str, gap_components, contact_faces):
    comp = body.name
    nut = getattr(rig.nuts, comp)
    ri, ro, half = nut.inner_diameter_m / 2, nut.outer_diameter_m / 2, nut.length_m / 2
    if surf == "outer":
        w = body.surface_weights("+r", ro)
        if comp in gap_components:  # the part inside the socket is the gap, not a free surface
            _, sock = socket_of(rig, comp)
            lo = sock.center_offset_m - sock.length_m / 2 - nut.center_offset_m
            hi = sock.center_offset_m + sock.length_m / 2 - nut.center_offset_m
            w = w - body.surface_weights("+r", ro, lo, hi)
        if f"{comp}.outer" in contact_faces:
            w = 0 * w
    else:
        w = np.zeros(body.n_nodes)
        if f"{comp}.face_near" not in contact_faces:
            w += body.surface_weights("-z", -half, ri, ro)
        if f"{comp}.face_far" not in contact_faces:
            w += body.surface_weights("+z", half, ri, ro)
    w = np.clip(w, 0, None)
    dims = {"diameter": 2 * ro, "height": 2 * ro, "plate": (ro - ri) / 2, "along": nut.length_m}
    return w, float(w.sum()), dims, "nut"


def _socket_surface(rig, body: Body, surf: str, gap_components, contact_faces):
    comp = body.name
    sock = rig.sockets[comp]
    if surf == "outer":
        w = body.surface_weights("+r", body.r_grid[-1])
        area = float(w.sum()) - socket_base_area_m2(rig, comp)
    else:
        w = body.surface_weights("-z", body.z_grid[0]) + body.surface_weights("+z", body.z_grid[-1])
        area = float(w.sum())
    dims = {"diameter": sock.outer_diameter_m, "height": sock.outer_diameter_m,
            "plate": sock.outer_diameter_m / 4, "along": sock.length_m}
    return w, area, dims, "nut"


def _table_surface(rig, body: Body, surf: str, gap_components, contact_faces):
    t = rig.tables[body.name]
    r_out = body.r_grid[-1]
    top, plate = t.width_m * t.length_m, t.width_m * t.length_m / (2 * (t.width_m + t.length_m))
    if surf == "top":
        w = body.surface_weights("+z", 0.0, table_patch_radius(rig, body), np.inf)
        area = top - socket_base_area_m2(rig, t.carries)
    elif surf == "bottom":
        w = body.surface_weights("-z", body.z_grid[0])
        area = top - t.guide_contact_area_m2
    else:
        w = body.surface_weights("+r", r_out)
        area = 2 * (t.width_m + t.length_m) * t.thickness_m
    dims = {"diameter": 2 * r_out, "height": t.thickness_m, "plate": plate, "along": t.length_m}
    return w, area, dims, "nut"


def _support_surface(rig, body: Body, surf: str, gap_components, contact_faces):
    s = rig.supports[body.name]
    r_out = body.r_grid[-1]
    plate = s.width_m * s.length_m / (2 * (s.width_m + s.length_m))
    if surf == "top":
        w, area = body.surface_weights("+r", r_out), s.width_m * s.length_m
    elif surf == "sides":
        w, area = body.surface_weights("+r", r_out), 2 * s.height_m * s.length_m
    else:
        w = body.surface_weights("-z", body.z_grid[0]) + body.surface_weights("+z", body.z_grid[-1])
        area = 2 * (s.width_m * s.height_m - math.pi / 4 * s.bore_diameter_m ** 2)
    dims = {"diameter": 2 * r_out, "height": s.height_m, "plate": plate, "along": s.length_m}
    return w, area, dims, "none"


def _dummy_surface(rig, body: Body, surf: str, gap_components, contact_faces):
    r_in, r_out = body.r_grid[0], body.r_grid[-1]
    w = body.surface_weights("-z", body.z_grid[0]) + body.surface_weights("+z", body.z_grid[-1])
    dims = {"diameter": 2 * r_out, "height": 2 * r_out, "plate": (r_out - r_in) / 2, "along": 2 * r_out}
    return w, float(w.sum()), dims, "none"


_SURFACES = {"spindle": _spindle_surface, "nut": _nut_surface, "socket": _socket_surface, "table": _table_surface,
             "support": _support_surface, "dummy": _dummy_surface}
"""Body kind -> (nodal area weights [m^2], real area [m^2], dimensions [m], motion) of its free surfaces."""
