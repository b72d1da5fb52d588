"""The thermal network of the rig: bodies, contacts (PINs), gaps, convection surfaces, sources, sensors.

Everything is expressed as vectors over the global node numbering (bodies stacked in
``rig.component_names()`` order). A PIN (thesis §4) is a contact surface; its temperature is the
area-weighted mean of its nodes, ``T_pin = w . T`` with ``w_i = int N_i dA / A``. A heat flow Q into a
PIN is spread over its nodes by the same weights (the area matrix B of Eq. 43).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ballscrew_rig import UserInputError

from .assembly import body_matrices
from .geometry import Body, build_bodies, dummy_for, flange_span, socket_base_area_m2, socket_of

PARAMETER_FIELDS = {
    "alpha_nut_screw": "alpha_nut_screw_W_m2K", "alpha_nut_counternut": "alpha_nut_counternut_W_m2K",
    "alpha_nut_socket": "alpha_nut_socket_W_m2K", "alpha_socket_support": "alpha_socket_support_W_m2K",
    "alpha_bearings_spindle": "alpha_bearings_spindle_W_m2K",
    "alpha_bearings_supports": "alpha_bearings_supports_W_m2K", "alpha_sink": "alpha_sink_W_m2K",
}
"""Table 4 name in rig.contacts -> field of ThermalParameterSet."""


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


@dataclass
class MovingContact:
    """Nut bore to spindle travel region: the moving PIN pair of §4.2.2."""

    nut: str
    pin: Pin
    length_m: float
    bore_area_m2: float
    offset_m: float


@dataclass
class Network:
    rig: object
    bodies: dict[str, Body]
    offsets: dict[str, int]
    n_nodes: int
    capacity_J_K: np.ndarray
    conductance: sp.csr_matrix
    contacts: list[Contact]
    gaps: list[Gap]
    convection: list[ConvectionSurface]
    moving: list[MovingContact]
    travel_nodes: np.ndarray          # spindle surface nodes in the travel region, by position
    segment_matrix: sp.csr_matrix     # (segments, nodes): segment PIN means from T
    segment_area_m2: np.ndarray
    fixed_source: np.ndarray          # distribution (sum 1) of the fixed-bearing heat
    loose_source: np.ndarray
    nut_sources: dict[str, np.ndarray] = field(default_factory=dict)
    sensor_matrix: sp.csr_matrix | None = None
    sensor_is_ambient: np.ndarray | None = None


def _pin(name: str, body: Body, offset: int, w_local: np.ndarray) -> Pin:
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
            return body.surface_weights("+z", 0.0, -np.inf, _table_patch_radius(rig, body))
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


def _table_patch_radius(rig, body: Body) -> float:
    table = rig.tables[body.name]
    return math.sqrt(socket_base_area_m2(rig, table.carries) / math.pi)


AREA_OVERRIDES = {
    ("socket", "base"): lambda rig, body: socket_base_area_m2(rig, body.name),
    ("table", "top"): lambda rig, body: socket_base_area_m2(rig, rig.tables[body.name].carries),
    ("table", "guides"): lambda rig, body: rig.tables[body.name].guide_contact_area_m2,
    ("support", "base"): lambda rig, body: rig.supports[body.name].base_contact_area_m2,
}
"""Contact areas of the equivalent bodies: the real areas, not the equivalent mesh's."""


MAX_CACHED_NETWORKS = 4
"""Rigs whose network :func:`network_of` keeps per process (the oldest is dropped first)."""
_NETWORKS: dict[int, tuple[object, Network]] = {}


def network_of(rig) -> Network:
    """:func:`build_network` of ``rig``, built once per rig object in a process and shared.

    The network is a pure function of the rig, and a ``Rig`` is frozen; a calibration builds one
    ``ThermalModel`` per parameter set (thousands for one rig), and the meshes and finite-element
    matrices were most of a model's construction. The entry keeps the rig alive, so its ``id`` is
    not reused while cached. The shared network is read-only by contract (nothing writes into it).
    """
    entry = _NETWORKS.get(id(rig))
    if entry is not None and entry[0] is rig:
        return entry[1]
    net = build_network(rig)
    if len(_NETWORKS) >= MAX_CACHED_NETWORKS:
        _NETWORKS.pop(next(iter(_NETWORKS)))
    _NETWORKS[id(rig)] = (rig, net)
    return net


def build_network(rig) -> Network:
    """Meshes, matrices and the thermal network of the rig (matrices not yet scaled or combined)."""
    bodies = build_bodies(rig)
    offsets, n = {}, 0
    for name, b in bodies.items():
        offsets[name] = n
        n += b.n_nodes
    steel = rig.steel
    rho_c = steel.density_kg_m3 * steel.specific_heat_J_kgK
    caps, blocks = [], []
    for b in bodies.values():
        c, a = body_matrices(b, steel.conductivity_W_mK, rho_c)
        caps.append(c)
        blocks.append(a)
    capacity = np.concatenate(caps)
    conductance = sp.block_diag(blocks, format="csr")

    def origin(body: Body) -> float:
        return body.origin_m

    # -- fixed contacts and moving nut-screw contacts ----------------------------------------------
    contacts: list[Contact] = []
    moving: list[MovingContact] = []
    for c in rig.contacts:
        (ca, sa), side_b = c.between[0].split(".", 1), c.between[1]
        body_a = bodies[ca]
        if side_b == "spindle.travel_region":
            nut = getattr(rig.nuts, ca)
            w = _surface_local(rig, body_a, sa, None)
            moving.append(MovingContact(ca, _pin(f"{c.name}.a", body_a, offsets[ca], w), nut.length_m,
                                        nut.bore_area_m2(), nut.center_offset_m))
            continue
        if side_b == "ground":
            w = _surface_local(rig, body_a, sa, None)
            pin_a = _pin(f"{c.name}.a", body_a, offsets[ca], w)
            area = AREA_OVERRIDES.get((body_a.kind, sa), lambda r, b: pin_a.area_m2)(rig, body_a)
            contacts.append(Contact(c.name, c.parameter, pin_a, None, area))
            continue
        cb, sb = side_b.split(".", 1)
        body_b = bodies[cb]
        span_a, span_b = _axial_span(body_a, sa, rig), _axial_span(body_b, sb, rig)
        if body_b.kind == "spindle":
            span_b = None
        if span_a is not None and (span_b is not None or body_b.kind == "spindle"):
            # co-axial cylindrical surfaces: restrict both to their common axial span (common frame)
            ga = (span_a[0] + origin(body_a), span_a[1] + origin(body_a))
            gb = (span_b[0] + origin(body_b), span_b[1] + origin(body_b)) if span_b else ga
            lo, hi = max(ga[0], gb[0]), min(ga[1], gb[1])
            wa = _surface_local(rig, body_a, sa, (lo - origin(body_a), hi - origin(body_a)))
            wb = _surface_local(rig, body_b, sb, (lo - origin(body_b), hi - origin(body_b)))
        else:
            wa = _surface_local(rig, body_a, sa, None)
            wb = _surface_local(rig, body_b, sb, None)
        pin_a = _pin(f"{c.name}.a", body_a, offsets[ca], wa)
        pin_b = _pin(f"{c.name}.b", body_b, offsets[cb], wb)
        area = min(pin_a.area_m2, pin_b.area_m2)
        for body, s in ((body_a, sa), (body_b, sb)):
            if (body.kind, s) in AREA_OVERRIDES:
                area = AREA_OVERRIDES[(body.kind, s)](rig, body)
        contacts.append(Contact(c.name, c.parameter, pin_a, pin_b, area))

    # -- convection surfaces and gaps --------------------------------------------------------------
    gaps: list[Gap] = []
    conv: list[ConvectionSurface] = []
    gap_components = {c.component for c in rig.convection if c.surface == "gap"}
    contact_faces = set()
    for c in rig.contacts:
        for side in c.between:
            contact_faces.add(side)
    for entry in rig.convection:
        body = bodies[entry.component]
        off = offsets[entry.component]
        name = f"{entry.component}.{entry.surface}"
        if entry.surface == "gap":
            nut = getattr(rig.nuts, entry.component)
            sname, sock = socket_of(rig, entry.component)
            lo = max(-nut.length_m / 2, sock.center_offset_m - sock.length_m / 2 - nut.center_offset_m)
            hi = min(nut.length_m / 2, sock.center_offset_m + sock.length_m / 2 - nut.center_offset_m)
            wa = body.surface_weights("+r", nut.outer_diameter_m / 2, lo, hi)
            sb = bodies[sname]
            shift = nut.center_offset_m - sock.center_offset_m
            wb = sb.surface_weights("-r", sock.inner_diameter_m / 2, lo + shift, hi + shift)
            pa, pb = _pin(name, body, off, wa), _pin(f"{sname}.inner(gap)", sb, offsets[sname], wb)
            gaps.append(Gap(name, pa, pb, min(pa.area_m2, pb.area_m2),
                            (sock.inner_diameter_m - nut.outer_diameter_m) / 2))
            continue
        w, area, lm, ls, motion = _convection_surface(rig, body, entry, gap_components, contact_faces)
        if area <= 0 or not np.any(w > 0):
            continue
        idx = np.nonzero(w)[0]
        conv.append(ConvectionSurface(name, idx + off, w[idx] / w.sum(), area, entry.moving, entry.still,
                                      lm, ls, motion))

    # -- spindle travel region: segments in position order ---------------------------------------
    spindle = bodies["spindle"]
    r_thread = rig.spindle.section("thread").outer_diameter_m / 2
    tr = rig.spindle.travel_region
    on_surface = np.nonzero((np.abs(spindle.nodes[:, 0] - r_thread) < 1e-9)
                            & (spindle.nodes[:, 1] > tr.z_start_m - 1e-9) & (spindle.nodes[:, 1] < tr.z_end_m + 1e-9))[0]
    on_surface = on_surface[np.argsort(spindle.nodes[on_surface, 1], kind="stable")]
    edges = np.array(tr.segment_edges_m)
    rows, cols, vals, seg_area = [], [], [], []
    for k in range(tr.segments):
        w = spindle.surface_weights("+r", r_thread, edges[k], edges[k + 1])
        idx = np.nonzero(w)[0]
        rows += [k] * idx.size
        cols += list(idx)
        vals += list(w[idx] / w.sum())
        seg_area.append(w.sum())
    seg_matrix = sp.csr_matrix((vals, (rows, cols)), shape=(tr.segments, n))  # spindle offset is 0
    if offsets["spindle"] != 0:
        raise ValueError("the spindle must be the first body")

    # -- heat-source distributions ------------------------------------------------------------------
    def dummy_source(bearing: str) -> np.ndarray:
        """Half of the bearing heat on the dummy's outer, half on its inner surface (thesis §4.2.1)."""
        name, _ = dummy_for(rig, bearing)
        body = bodies[name]
        q = np.zeros(n)
        for normal, r in (("-r", body.r_grid[0]), ("+r", body.r_grid[-1])):
            w = body.surface_weights(normal, r)
            q[offsets[name]:offsets[name] + body.n_nodes] += 0.5 * w / w.sum()
        return q

    nut_sources = {}
    for mc in moving:
        q = np.zeros(n)
        q[mc.pin.nodes] = mc.pin.weights
        nut_sources[mc.nut] = q

    net = Network(rig, bodies, offsets, n, capacity, conductance, contacts, gaps, conv, moving, on_surface,
                  seg_matrix, np.array(seg_area), dummy_source("fixed"), dummy_source("loose"), nut_sources)
    net.sensor_matrix, net.sensor_is_ambient = _sensor_matrix(rig, bodies, offsets, n)
    return net


def _convection_surface(rig, body: Body, entry, gap_components, contact_faces):
    """Nodal area weights, real area, characteristic lengths (moving, still) and motion of a free surface."""
    comp, surf = entry.component, entry.surface
    r_in, r_out = body.r_grid[0], body.r_grid[-1]
    z0, z1 = body.z_grid[0], body.z_grid[-1]

    def char_length(case: str, diameter: float, height: float, plate: float, along: float) -> float:
        return {"rotating_cylinder": diameter, "horizontal_cylinder": diameter, "horizontal_cylinder_inside": diameter,
                "moving_cylinder": along, "moving_plane_lengthwise": along, "vertical_plane": height,
                "inclined_plane": height, "horizontal_plane_up": plate, "horizontal_plane_down": plate,
                "horizontal_gap": height}[case]

    if body.kind == "spindle":
        motion = "spindle"
        d_thread = rig.spindle.section("thread").outer_diameter_m
        if surf == "outer":
            w = body.surface_weights("+r")
            for d in rig.bearing_dummies.values():  # bearing seats are contacts, not free surfaces
                w -= body.surface_weights("+r", None, d.z_start_m, d.z_end_m)
            w = np.clip(w, 0, None)
        else:
            w = body.surface_weights("+z") + body.surface_weights("-z")
        area = float(w.sum())
        dims = dict(diameter=d_thread, height=d_thread, plate=d_thread / 4, along=d_thread)
    elif body.kind == "nut":
        motion = "nut"
        nut = getattr(rig.nuts, comp)
        ri, ro, half = nut.inner_diameter_m / 2, nut.outer_diameter_m / 2, nut.length_m / 2
        if surf == "outer":
            w = body.surface_weights("+r", ro)
            if comp in gap_components:  # the part inside the socket is the gap, not a free surface
                sname, sock = socket_of(rig, comp)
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
        area = float(w.sum())
        dims = dict(diameter=2 * ro, height=2 * ro, plate=(ro - ri) / 2, along=nut.length_m)
    elif body.kind == "socket":
        motion = "nut"
        sock = rig.sockets[comp]
        if surf == "outer":
            w = body.surface_weights("+r", r_out)
            area = float(w.sum()) - socket_base_area_m2(rig, comp)
        else:
            w = body.surface_weights("-z", z0) + body.surface_weights("+z", z1)
            area = float(w.sum())
        dims = dict(diameter=sock.outer_diameter_m, height=sock.outer_diameter_m,
                    plate=sock.outer_diameter_m / 4, along=sock.length_m)
    elif body.kind == "table":
        motion = "nut"
        t = rig.tables[comp]
        top, plate = t.width_m * t.length_m, t.width_m * t.length_m / (2 * (t.width_m + t.length_m))
        patch = _table_patch_radius(rig, body)
        if surf == "top":
            w = body.surface_weights("+z", 0.0, patch, np.inf)
            area = top - socket_base_area_m2(rig, t.carries)
        elif surf == "bottom":
            w = body.surface_weights("-z", z0)
            area = top - t.guide_contact_area_m2
        else:
            w = body.surface_weights("+r", r_out)
            area = 2 * (t.width_m + t.length_m) * t.thickness_m
        dims = dict(diameter=2 * r_out, height=t.thickness_m, plate=plate, along=t.length_m)
    elif body.kind == "support":
        motion = "none"
        s = rig.supports[comp]
        plate = s.width_m * s.length_m / (2 * (s.width_m + s.length_m))
        if surf == "top":
            w, area = body.surface_weights("+r", r_out), s.width_m * s.length_m
        elif surf == "sides":
            w, area = body.surface_weights("+r", r_out), 2 * s.height_m * s.length_m
        else:
            w = body.surface_weights("-z", z0) + body.surface_weights("+z", z1)
            area = 2 * (s.width_m * s.height_m - math.pi / 4 * s.bore_diameter_m ** 2)
        dims = dict(diameter=2 * r_out, height=s.height_m, plate=plate, along=s.length_m)
    elif body.kind == "dummy":
        motion = "none"
        w = body.surface_weights("-z", z0) + body.surface_weights("+z", z1)
        area = float(w.sum())
        dims = dict(diameter=2 * r_out, height=2 * r_out, plate=(r_out - r_in) / 2, along=2 * r_out)
    else:  # pragma: no cover
        raise ValueError(body.kind)
    return (w, area, char_length(entry.moving, **dims), char_length(entry.still, **dims), motion)


def _sensor_matrix(rig, bodies, offsets, n) -> tuple[sp.csr_matrix, np.ndarray]:
    """Virtual sensors T1..T18: bilinear interpolation weights of the FE nodes around each sensor
    point (the node group of thesis Table 3); T11/T12 are the ambient."""
    rows, cols, vals = [], [], []
    ambient = np.zeros(18, dtype=bool)
    for k in range(18):
        s = rig.sensors[f"T{k + 1}"]
        if s.component == "ambient":
            ambient[k] = True
            continue
        body = bodies[s.component]
        if body.kind == "table":
            r, z = math.hypot(s.x_m or 0.0, s.z_m or 0.0), (s.y_m or 0.0)
        elif body.kind == "support":
            r, z = math.hypot(s.x_m or 0.0, s.y_m or 0.0), (s.z_m or 0.0)
        else:
            r, z = s.r_m, s.z_m
        ids, w = body.locate(r, z)
        rows += [k] * len(ids)
        cols += list(ids + offsets[s.component])
        vals += list(w)
    return sp.csr_matrix((vals, (rows, cols)), shape=(18, n)), ambient
