"""Axisymmetric (r, z) geometry and meshes of the thermal bodies, from the rig file alone (thesis §4.1).

Every body is a union of rectangles in its own (r, axial) half plane, tiled by a tensor grid of
bilinear quadrilaterals whose lines pass through every geometric edge and every end of a contact
surface, so that each contact surface (PIN) is a set of whole element edges. No matrices are built
here, so :func:`coupling_node_table` can tell the mechanical model where the coupling nodes are.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

NUT_NAMES = ("test_nut", "counter_nut", "support_nut")
COUPLING_BODIES = {"spindle": "spindle", "nut": "test_nut", "counternut": "counter_nut"}
"""Interface key -> body name of the coupling temperatures (docs/interfaces.md)."""

_TOL = 1e-9


def subdivide(breaks, max_size_m: float, refinement: int, fixed: dict | None = None) -> np.ndarray:
    """Grid through every break: each interval cut into ceil(length / max_size) * refinement pieces.

    ``fixed`` maps an interval's left break (rounded to 1e-9 m) to a fixed count of pieces (before
    refinement), used for the spindle segments.
    """
    b = np.unique(np.round(np.asarray(breaks, dtype=float), 9))
    pts = [b[0]]
    for a, c in zip(b[:-1], b[1:]):
        n = None if fixed is None else fixed.get(round(float(a), 9))
        if n is None:
            n = max(1, math.ceil((c - a) / max_size_m - 1e-9))
        n *= refinement
        pts.extend(a + (c - a) * np.arange(1, n + 1) / n)
    return np.array(pts)


@dataclass
class Body:
    """One thermal body: a masked tensor grid of bilinear quads in its (r, axial) half plane.

    Attributes
    ----------
    nodes
        (N, 2) node coordinates (r, axial) in the local frame [m], numbered axial-major.
    quads
        (E, 4) node ids of each element, counter-clockwise in (r, axial).
    origin_m
        Axial position of the local origin in the spindle frame [m]; for bodies that move with the
        nuts it is the offset from the nut position (test-nut centre).
    """

    name: str
    kind: str
    r_grid: np.ndarray
    z_grid: np.ndarray
    rectangles: list
    origin_m: float = 0.0
    moves_with_nut: bool = False
    vertical_axis: bool = False
    element_mask: np.ndarray = field(init=False)
    node_id: np.ndarray = field(init=False)
    nodes: np.ndarray = field(init=False)
    quads: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        rc = 0.5 * (self.r_grid[:-1] + self.r_grid[1:])
        zc = 0.5 * (self.z_grid[:-1] + self.z_grid[1:])
        mask = np.zeros((rc.size, zc.size), dtype=bool)
        for r0, r1, z0, z1 in self.rectangles:
            mask |= ((rc > r0 - _TOL) & (rc < r1 + _TOL))[:, None] & ((zc > z0 - _TOL) & (zc < z1 + _TOL))[None, :]
        self.element_mask = mask
        used = np.zeros((self.r_grid.size, self.z_grid.size), dtype=bool)
        used[:-1, :-1] |= mask
        used[1:, :-1] |= mask
        used[:-1, 1:] |= mask
        used[1:, 1:] |= mask
        node_id = -np.ones(used.shape, dtype=np.int64)
        order = np.argwhere(used.T)  # axial-major: (j, i)
        node_id[order[:, 1], order[:, 0]] = np.arange(order.shape[0])
        self.node_id = node_id
        self.nodes = np.column_stack([self.r_grid[order[:, 1]], self.z_grid[order[:, 0]]])
        ei, ej = np.nonzero(mask)
        self.quads = np.column_stack([node_id[ei, ej], node_id[ei + 1, ej], node_id[ei + 1, ej + 1],
                                      node_id[ei, ej + 1]])

    @property
    def n_nodes(self) -> int:
        return self.nodes.shape[0]

    # -- boundary facets ------------------------------------------------------------------------
    def facets(self) -> dict:
        """Boundary edges: node pairs, outward normal ('+r', '-r', '+z', '-z'), the constant
        coordinate, the span (lo, hi) along the edge and the nodal area weights int N_i 2 pi r ds."""
        m = self.element_mask
        nr, nz = m.shape
        pad = np.zeros((nr + 2, nz + 2), dtype=bool)
        pad[1:-1, 1:-1] = m
        out = {"nodes": [], "normal": [], "pos": [], "lo": [], "hi": [], "weights": []}
        sides = {
            "-r": (pad[:-2, 1:-1], lambda i, j: ((i, j), (i, j + 1))),
            "+r": (pad[2:, 1:-1], lambda i, j: ((i + 1, j), (i + 1, j + 1))),
            "-z": (pad[1:-1, :-2], lambda i, j: ((i, j), (i + 1, j))),
            "+z": (pad[1:-1, 2:], lambda i, j: ((i, j + 1), (i + 1, j + 1))),
        }
        for normal, (neighbour, corners) in sides.items():
            ii, jj = np.nonzero(m & ~neighbour)
            for i, j in zip(ii, jj):
                (ia, ja), (ib, jb) = corners(i, j)
                ra, za, rb, zb = self.r_grid[ia], self.z_grid[ja], self.r_grid[ib], self.z_grid[jb]
                if normal in ("-r", "+r"):
                    if ra <= _TOL:
                        continue  # the axis is no surface
                    length = zb - za
                    w = (math.pi * ra * length, math.pi * ra * length)
                    pos, lo, hi = ra, za, zb
                else:
                    length = rb - ra
                    w = (2 * math.pi * length * (ra / 3 + rb / 6), 2 * math.pi * length * (ra / 6 + rb / 3))
                    pos, lo, hi = za, ra, rb
                out["nodes"].append((self.node_id[ia, ja], self.node_id[ib, jb]))
                out["normal"].append(normal)
                out["pos"].append(pos)
                out["lo"].append(lo)
                out["hi"].append(hi)
                out["weights"].append(w)
        return {k: np.array(v) for k, v in out.items()}

    def surface_weights(self, normal: str, pos: float | None = None, lo: float = -np.inf, hi: float = np.inf,
                        pos_min: float = -np.inf, pos_max: float = np.inf) -> np.ndarray:
        """Nodal area weights [m^2] of the boundary edges with this outward normal whose constant
        coordinate equals ``pos`` (or lies in [pos_min, pos_max]) and whose midpoint lies in [lo, hi]."""
        f = self._facets_cached()
        mid = 0.5 * (f["lo"] + f["hi"])
        sel = (f["normal"] == normal) & (mid >= lo - _TOL) & (mid <= hi + _TOL)
        sel &= (f["pos"] >= pos_min - _TOL) & (f["pos"] <= pos_max + _TOL)
        if pos is not None:
            sel &= np.abs(f["pos"] - pos) < 1e-7
        w = np.zeros(self.n_nodes)
        if sel.any():
            np.add.at(w, f["nodes"][sel].ravel(), f["weights"][sel].ravel())
        return w

    def _facets_cached(self) -> dict:
        if not hasattr(self, "_facet_cache"):
            self._facet_cache = self.facets()
        return self._facet_cache

    def locate(self, r: float, z: float) -> tuple[np.ndarray, np.ndarray]:
        """Node ids and bilinear weights of the point (r, z) (clamped into the grid; the nearest node
        if the point lies outside the body)."""
        rg, zg = self.r_grid, self.z_grid
        r = min(max(r, rg[0]), rg[-1])
        z = min(max(z, zg[0]), zg[-1])
        i = int(np.clip(np.searchsorted(rg, r, side="right") - 1, 0, rg.size - 2))
        j = int(np.clip(np.searchsorted(zg, z, side="right") - 1, 0, zg.size - 2))
        if self.element_mask[i, j]:
            xi = (r - rg[i]) / (rg[i + 1] - rg[i])
            eta = (z - zg[j]) / (zg[j + 1] - zg[j])
            ids = np.array([self.node_id[i, j], self.node_id[i + 1, j], self.node_id[i + 1, j + 1], self.node_id[i, j + 1]])
            w = np.array([(1 - xi) * (1 - eta), xi * (1 - eta), xi * eta, (1 - xi) * eta])
            keep = w > 1e-14
            return ids[keep], w[keep]
        d = np.hypot(self.nodes[:, 0] - r, self.nodes[:, 1] - z)
        return np.array([int(np.argmin(d))]), np.array([1.0])


def support_outer_radius_m(support) -> float:
    """Outer radius of the equivalent annulus of a bearing support with its real volume [m]."""
    rb = support.bore_diameter_m / 2
    return math.sqrt(support.volume_m3() / (math.pi * support.length_m) + rb * rb)


def table_radius_m(table) -> float:
    """Radius of the equivalent disk of a table with its real top area W L [m]."""
    return math.sqrt(table.width_m * table.length_m / math.pi)


def socket_base_area_m2(rig, socket_name: str) -> float:
    """Contact area of a nut socket's flat base on its table [m^2] (equivalent-body assumption)."""
    return rig.thermal_mesh.socket_base_contact_width_m * rig.sockets[socket_name].length_m


def flange_span(nut) -> tuple[float, float]:
    """Axial span of a nut's flange in the nut frame [m]."""
    half = nut.length_m / 2
    if nut.flange_side == "far":
        return half - nut.flange_length_m, half
    return -half, -half + nut.flange_length_m


def dummy_for(rig, bearing: str) -> tuple[str, object]:
    for name, d in rig.bearing_dummies.items():
        if d.bearing == bearing:
            return name, d
    raise KeyError(bearing)


def socket_of(rig, nut_name: str) -> tuple[str, object] | tuple[None, None]:
    for name, s in rig.sockets.items():
        if nut_name in s.holds:
            return name, s
    return None, None


def build_bodies(rig) -> dict[str, Body]:
    """All thermal bodies of the rig, in ``rig.component_names()`` order, meshed per ``rig.thermal_mesh``.

    Bodies of revolution about the spindle axis: the stepped spindle, the test, counter and support
    nuts (with flanges), the nut sockets and the bearing dummies; the bearing supports and the tables
    are equivalent bodies (:func:`_support_bodies`, :func:`_table_bodies`). Local frames: spindle and
    bearing dummies use the spindle frame (z from the motor-side end); nuts, sockets and supports have
    their origin at their own axial centre; a table's axial coordinate is y (up), from -thickness
    (bottom) to 0 (top), and r is the horizontal distance from the socket axis.
    """
    mesh = rig.thermal_mesh
    bodies: dict[str, Body] = {"spindle": _spindle_body(rig, mesh)}
    for build in (_nut_bodies, _socket_bodies, _table_bodies, _support_bodies, _dummy_bodies):
        bodies.update(build(rig, mesh))
    order = rig.component_names()
    missing = [n for n in order if n not in bodies]
    if missing:
        raise ValueError(f"no thermal body for components {missing}")
    return {n: bodies[n] for n in order}


def _spindle_body(rig, mesh) -> Body:
    """The stepped spindle; one axial element per travel-region segment (before refinement)."""
    sp = rig.spindle
    edges = sp.travel_region.segment_edges_m
    zb = [0.0, sp.length_m] + [s.z_end_m for s in sp.sections] + list(edges)
    for d in rig.bearing_dummies.values():
        zb += [d.z_start_m, d.z_end_m]
    fixed = {round(e, 9): 1 for e in edges[:-1]}
    z_grid = subdivide(zb, mesh.spindle_axial_element_m, mesh.refinement, fixed)
    radii = sorted({s.outer_diameter_m / 2 for s in sp.sections})
    r_grid = subdivide([0.0] + radii, mesh.spindle_radial_element_m, mesh.refinement)
    rects = [(0.0, s.outer_diameter_m / 2, s.z_start_m, s.z_end_m) for s in sp.sections]
    return Body("spindle", "spindle", r_grid, z_grid, rects)


def _nut_bodies(rig, mesh) -> dict[str, Body]:
    """The nuts with their flanges, cut where their socket ends (nut frame)."""
    bodies = {}
    for name in NUT_NAMES:
        nut = getattr(rig.nuts, name)
        half = nut.length_m / 2
        rects = [(nut.inner_diameter_m / 2, nut.outer_diameter_m / 2, -half, half)]
        zb = [-half, half]
        rb = [nut.inner_diameter_m / 2, nut.outer_diameter_m / 2]
        if nut.flange_length_m > 0 and nut.flange_outer_diameter_m > nut.outer_diameter_m:
            f0, f1 = flange_span(nut)
            rects.append((nut.outer_diameter_m / 2, nut.flange_outer_diameter_m / 2, f0, f1))
            zb += [f0, f1]
            rb.append(nut.flange_outer_diameter_m / 2)
        _, sock = socket_of(rig, name)
        if sock is not None:
            for e in (sock.center_offset_m - sock.length_m / 2, sock.center_offset_m + sock.length_m / 2):
                if -half < e - nut.center_offset_m < half:
                    zb.append(e - nut.center_offset_m)
        bodies[name] = Body(name, "nut", subdivide(rb, mesh.nut_radial_element_m, mesh.refinement),
                            subdivide(zb, mesh.nut_axial_element_m, mesh.refinement), rects,
                            origin_m=nut.center_offset_m, moves_with_nut=True)
    return bodies


def _socket_bodies(rig, mesh) -> dict[str, Body]:
    """The nut sockets, cut at the ends and flanges of the nuts they hold (socket frame)."""
    bodies = {}
    for name, sock in rig.sockets.items():
        half = sock.length_m / 2
        zb = [-half, half]
        for nut_name in sock.holds:
            nut = getattr(rig.nuts, nut_name)
            c = nut.center_offset_m - sock.center_offset_m
            zb += [c - nut.length_m / 2, c + nut.length_m / 2]
            if nut.flange_length_m > 0:
                zb += [c + x for x in flange_span(nut)]
        zb = [z for z in zb if -half - _TOL <= z <= half + _TOL]
        rects = [(sock.inner_diameter_m / 2, sock.outer_diameter_m / 2, -half, half)]
        bodies[name] = Body(name, "socket", subdivide([sock.inner_diameter_m / 2, sock.outer_diameter_m / 2],
                                                      mesh.socket_radial_element_m, mesh.refinement),
                            subdivide(zb, mesh.socket_axial_element_m, mesh.refinement), rects,
                            origin_m=sock.center_offset_m, moves_with_nut=True)
    return bodies


def _table_bodies(rig, mesh) -> dict[str, Body]:
    """The tables (plates W x L x t under the sockets) as equivalent bodies: a disk of thickness t
    about a vertical axis through the socket, radius sqrt(W L / pi) (real volume, real top and bottom
    area); the socket sits on a central patch of the real socket base area."""
    bodies = {}
    for name, table in rig.tables.items():
        radius = table_radius_m(table)
        patch = math.sqrt(socket_base_area_m2(rig, table.carries) / math.pi)
        rects = [(0.0, radius, -table.thickness_m, 0.0)]
        bodies[name] = Body(name, "table", subdivide([0.0, min(patch, radius), radius], mesh.table_radial_element_m,
                                                     mesh.refinement),
                            subdivide([-table.thickness_m, 0.0], mesh.table_thickness_element_m, mesh.refinement),
                            rects, moves_with_nut=True, vertical_axis=True)
    return bodies


def _support_bodies(rig, mesh) -> dict[str, Body]:
    """The bearing supports (pillow blocks W x H x L with a bore) as equivalent bodies: an annulus
    about the spindle axis with the real bore and length and the outer radius of the real volume (so
    the real mass and heat capacity), centred on its bearing dummy."""
    bodies = {}
    for name, sup in rig.supports.items():
        _, dummy = dummy_for(rig, sup.bearing)
        centre = 0.5 * (dummy.z_start_m + dummy.z_end_m)
        half = sup.length_m / 2
        zb = [-half, half] + [z - centre for z in (dummy.z_start_m, dummy.z_end_m) if abs(z - centre) < half]
        rin, rout = sup.bore_diameter_m / 2, support_outer_radius_m(sup)
        bodies[name] = Body(name, "support", subdivide([rin, rout], mesh.support_radial_element_m, mesh.refinement),
                            subdivide(zb, mesh.support_axial_element_m, mesh.refinement), [(rin, rout, -half, half)],
                            origin_m=centre)
    return bodies


def _dummy_bodies(rig, mesh) -> dict[str, Body]:
    """The bearing dummies (spindle frame)."""
    bodies = {}
    for name, d in rig.bearing_dummies.items():
        rin, rout = d.inner_diameter_m / 2, d.outer_diameter_m / 2
        bodies[name] = Body(name, "dummy", subdivide([rin, rout], mesh.bearing_dummy_radial_element_m, mesh.refinement),
                            subdivide([d.z_start_m, d.z_end_m], mesh.bearing_dummy_axial_element_m, mesh.refinement),
                            [(rin, rout, d.z_start_m, d.z_end_m)])
    return bodies


def coupling_node_table(rig) -> dict[str, np.ndarray]:
    """Coupling nodes of the thermal model: (N, 2) arrays of (z, r) [m] per interface key.

    Keys "spindle" (spindle frame), "nut" (test nut) and "counternut" (counter nut), the latter two in
    the component's own frame (origin at its axial centre). Computed from the rig file alone (its
    ``thermal_mesh`` settings), without building matrices; the order is the order of
    ``ThermalModel.coupling_temperatures()``.
    """
    bodies = build_bodies(rig)
    return {key: bodies[name].nodes[:, ::-1].copy() for key, name in COUPLING_BODIES.items()}
