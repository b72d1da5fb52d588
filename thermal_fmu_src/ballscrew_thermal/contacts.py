"""Contact surfaces (PINs) of the thermal bodies and the contacts between them (thesis §4.1, §4.2.2).

A PIN is a contact surface; its temperature is the area-weighted mean of its nodes, ``T_pin = w . T``
with ``w_i = int N_i dA / A``, and a heat flow into it is spread over its nodes by the same weights
(the area matrix B of Eq. 43). A contact conducts alpha A between two PINs (Eq. 44/45).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ballscrew_rig import UserInputError
from ballscrew_rig.vocabulary import THERMAL_PARAMETER_NAMES

from .geometry import Body, flange_span, socket_base_area_m2, socket_of

_ALPHA_UNIT = "_W_m2K"
PARAMETER_FIELDS = {name.removesuffix(_ALPHA_UNIT): name for name in THERMAL_PARAMETER_NAMES
                    if name.endswith(_ALPHA_UNIT)}
"""Table 4 name in rig.contacts (the coefficient without its unit) -> field of ThermalParameterSet."""


@dataclass
class Pin:
    """A contact surface: global node ids, normalised area weights (sum 1) and its mesh area [m^2]."""

    name: str
    nodes: np.ndarray
    weights: np.ndarray
    area_m2: float


@dataclass
class Contact:
    """Conductance between two PINs (thesis Eq. 44/45), or a PIN and the ground (b is None)."""

    name: str
    parameter: str
    a: Pin
    b: Pin | None
    area_m2: float


@dataclass
class Gap:
    """Air gap between a nut and its socket (thesis §4.1, Table 1 'Static Horizontal Gap')."""

    name: str
    a: Pin
    b: Pin
    area_m2: float
    width_m: float


@dataclass
class MovingContact:
    """Nut bore to spindle travel region: the moving PIN pair of §4.2.2."""

    nut: str
    pin: Pin
    length_m: float
    bore_area_m2: float
    offset_m: float


def make_pin(name: str, body: Body, offset: int, w_local: np.ndarray) -> Pin:
    """The PIN of the nodal area weights ``w_local`` [m^2] of ``body``, whose first node is ``offset``."""
    area = float(w_local.sum())
    if area <= 0:
        raise ValueError(f"contact surface '{name}' has no area in the mesh")
    idx = np.nonzero(w_local)[0]
    return Pin(name, idx + offset, w_local[idx] / area, area)


def _axial_span(body: Body, surf: str, rig) -> tuple[float, float] | None:
    """Axial span (local frame) of a cylindrical named surface, or None if not cylindrical."""
    if body.kind == "nut":
        nut = getattr(rig.nuts, body.name)
        if surf == "flange":
            return flange_span(nut)
        if surf in ("inner", "outer"):
            return (-nut.length_m / 2, nut.length_m / 2)
    if body.kind in ("socket", "support", "dummy") and surf in ("inner", "bore"):
        return (body.z_grid[0], body.z_grid[-1])
    if body.kind == "dummy" and surf == "outer":
        return (body.z_grid[0], body.z_grid[-1])
    return None


def _surface_local(rig, body: Body, surf: str, span: tuple[float, float] | None) -> np.ndarray:
    """Nodal area weights [m^2] of a named contact surface, restricted to an axial span (local)."""
    lo, hi = span if span is not None else (-np.inf, np.inf)
    r_in, r_out = body.r_grid[0], body.r_grid[-1]
    if body.kind == "nut":
        nut = getattr(rig.nuts, body.name)
        ri, ro = nut.inner_diameter_m / 2, nut.outer_diameter_m / 2
        half = nut.length_m / 2
        if surf == "inner":
            return body.surface_weights("-r", ri, lo, hi)
        if surf == "outer":
            return body.surface_weights("+r", ro, lo, hi)
        if surf == "flange":
            return body.surface_weights("+r", nut.flange_outer_diameter_m / 2, lo, hi)
        if surf == "face_far":
            return body.surface_weights("+z", half, ri, ro)
        if surf == "face_near":
            return body.surface_weights("-z", -half, ri, ro)
    if body.kind == "socket":
        if surf == "inner":
            return body.surface_weights("-r", r_in, lo, hi)
        if surf == "base":
            return body.surface_weights("+r", r_out)
    if body.kind == "table":
        if surf == "top":
            return body.surface_weights("+z", 0.0, -np.inf, table_patch_radius(rig, body))
        if surf == "guides":
            return body.surface_weights("-z", body.z_grid[0])
    if body.kind == "dummy":
        if surf == "inner":
            return body.surface_weights("-r", r_in, lo, hi)
        if surf == "outer":
            return body.surface_weights("+r", r_out, lo, hi)
    if body.kind == "support":
        if surf == "bore":
            return body.surface_weights("-r", r_in, lo, hi)
        if surf == "base":
            return body.surface_weights("+r", r_out)
    if body.kind == "spindle":
        sec = rig.spindle.section(surf)
        a, b = max(sec.z_start_m, lo), min(sec.z_end_m, hi)
        return body.surface_weights("+r", sec.outer_diameter_m / 2, a, b)
    raise UserInputError(f"rig key 'contacts': surface '{body.name}.{surf}' is unknown to the thermal model; "
                         "allowed: nut inner/outer/flange/face_near/face_far, socket inner/base, table top/guides, "
                         "dummy inner/outer, support bore/base, spindle <section name>")


def table_patch_radius(rig, body: Body) -> float:
    """Radius of the central patch of a table's equivalent disk its socket sits on [m]."""
    table = rig.tables[body.name]
    return math.sqrt(socket_base_area_m2(rig, table.carries) / math.pi)


AREA_OVERRIDES = {
    ("socket", "base"): lambda rig, body: socket_base_area_m2(rig, body.name),
    ("table", "top"): lambda rig, body: socket_base_area_m2(rig, rig.tables[body.name].carries),
    ("table", "guides"): lambda rig, body: rig.tables[body.name].guide_contact_area_m2,
    ("support", "base"): lambda rig, body: rig.supports[body.name].base_contact_area_m2,
}
"""Contact areas of the equivalent bodies: the real areas, not the equivalent mesh's."""


def build_contacts(rig, bodies: dict[str, Body], offsets: dict[str, int]) -> tuple[list[Contact], list[MovingContact]]:
    """The fixed contacts and the moving nut-screw contacts of ``rig.contacts``, in its order."""
    contacts: list[Contact] = []
    moving: list[MovingContact] = []
    for c in rig.contacts:
        ca, side_b = c.between[0].split(".", 1)[0], c.between[1]
        if side_b == "spindle.travel_region":
            moving.append(_moving_contact(rig, c, bodies[ca], offsets[ca]))
        elif side_b == "ground":
            contacts.append(_ground_contact(rig, c, bodies[ca], offsets[ca]))
        else:
            contacts.append(_pair_contact(rig, c, bodies, offsets))
    return contacts, moving


def _moving_contact(rig, c, body_a: Body, offset: int) -> MovingContact:
    """A nut's bore against the spindle's travel region (§4.2.2)."""
    sa = c.between[0].split(".", 1)[1]
    nut = getattr(rig.nuts, body_a.name)
    w = _surface_local(rig, body_a, sa, None)
    return MovingContact(body_a.name, make_pin(f"{c.name}.a", body_a, offset, w), nut.length_m,
                         nut.bore_area_m2(), nut.center_offset_m)


def _ground_contact(rig, c, body_a: Body, offset: int) -> Contact:
    """A surface conducting to the ground (at the ambient temperature)."""
    sa = c.between[0].split(".", 1)[1]
    w = _surface_local(rig, body_a, sa, None)
    pin_a = make_pin(f"{c.name}.a", body_a, offset, w)
    area = AREA_OVERRIDES.get((body_a.kind, sa), lambda r, b: pin_a.area_m2)(rig, body_a)
    return Contact(c.name, c.parameter, pin_a, None, area)


def _pair_contact(rig, c, bodies: dict[str, Body], offsets: dict[str, int]) -> Contact:
    """Two bodies' surfaces in contact; A is the smaller mesh area or an equivalent body's real area."""
    ca, sa = c.between[0].split(".", 1)
    cb, sb = c.between[1].split(".", 1)
    body_a, body_b = bodies[ca], bodies[cb]
    span_a, span_b = _axial_span(body_a, sa, rig), _axial_span(body_b, sb, rig)
    if body_b.kind == "spindle":
        span_b = None
    if span_a is not None and (span_b is not None or body_b.kind == "spindle"):
        # co-axial cylindrical surfaces: restrict both to their common axial span (common frame)
        oa, ob = body_a.origin_m, body_b.origin_m
        ga = (span_a[0] + oa, span_a[1] + oa)
        gb = (span_b[0] + ob, span_b[1] + ob) if span_b else ga
        lo, hi = max(ga[0], gb[0]), min(ga[1], gb[1])
        wa = _surface_local(rig, body_a, sa, (lo - oa, hi - oa))
        wb = _surface_local(rig, body_b, sb, (lo - ob, hi - ob))
    else:
        wa = _surface_local(rig, body_a, sa, None)
        wb = _surface_local(rig, body_b, sb, None)
    pin_a = make_pin(f"{c.name}.a", body_a, offsets[ca], wa)
    pin_b = make_pin(f"{c.name}.b", body_b, offsets[cb], wb)
    area = min(pin_a.area_m2, pin_b.area_m2)
    for body, s in ((body_a, sa), (body_b, sb)):
        if (body.kind, s) in AREA_OVERRIDES:
            area = AREA_OVERRIDES[(body.kind, s)](rig, body)
    return Contact(c.name, c.parameter, pin_a, pin_b, area)


def build_gap(rig, bodies: dict[str, Body], offsets: dict[str, int], component: str) -> Gap:
    """The air gap between nut ``component`` and its socket, over their common axial span."""
    body, name = bodies[component], f"{component}.gap"
    nut = getattr(rig.nuts, component)
    sname, sock = socket_of(rig, component)
    lo = max(-nut.length_m / 2, sock.center_offset_m - sock.length_m / 2 - nut.center_offset_m)
    hi = min(nut.length_m / 2, sock.center_offset_m + sock.length_m / 2 - nut.center_offset_m)
    wa = body.surface_weights("+r", nut.outer_diameter_m / 2, lo, hi)
    sb = bodies[sname]
    shift = nut.center_offset_m - sock.center_offset_m
    wb = sb.surface_weights("-r", sock.inner_diameter_m / 2, lo + shift, hi + shift)
    pa, pb = make_pin(name, body, offsets[component], wa), make_pin(f"{sname}.inner(gap)", sb, offsets[sname], wb)
    return Gap(name, pa, pb, min(pa.area_m2, pb.area_m2), (sock.inner_diameter_m - nut.outer_diameter_m) / 2)
