"""The thermal network of the rig (thesis §4.1-4.2): bodies, contacts (PINs), gaps, convection
surfaces, heat-source distributions and virtual sensors, as vectors over the global node numbering
(bodies stacked in ``rig.component_names()`` order); matrices not yet scaled or combined.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ballscrew_rig.vocabulary import SENSOR_NAMES

from .assembly import body_matrices
from .contacts import Contact, Gap, MovingContact, build_contacts
from .free_surfaces import ConvectionSurface, build_free_surfaces
from .geometry import Body, build_bodies, dummy_for


@dataclass
class Network:
    """Meshes, unscaled FE matrices and the network elements of one rig (see :func:`build_network`)."""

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
    offsets, n = node_offsets(bodies)
    capacity, conductance = _stacked_matrices(rig, bodies)
    contacts, moving = build_contacts(rig, bodies, offsets)
    conv, gaps = build_free_surfaces(rig, bodies, offsets)
    on_surface, seg_matrix, seg_area = _travel_segments(rig, bodies["spindle"], n)
    if offsets["spindle"] != 0:
        raise ValueError("the spindle must be the first body")
    net = Network(rig, bodies, offsets, n, capacity, conductance, contacts, gaps, conv, moving, on_surface,
                  seg_matrix, seg_area, _dummy_source(rig, bodies, offsets, n, "fixed"),
                  _dummy_source(rig, bodies, offsets, n, "loose"), _nut_sources(moving, n))
    net.sensor_matrix, net.sensor_is_ambient = _sensor_matrix(rig, bodies, offsets, n)
    return net


def node_offsets(bodies: dict[str, Body]) -> tuple[dict[str, int], int]:
    """Global number of each body's first node, and the number of nodes."""
    offsets, n = {}, 0
    for name, b in bodies.items():
        offsets[name] = n
        n += b.n_nodes
    return offsets, n


def _stacked_matrices(rig, bodies: dict[str, Body]) -> tuple[np.ndarray, sp.csr_matrix]:
    """Lumped capacity [J/K] and conduction matrix A [W/K] of all bodies (steel of the rig file)."""
    steel = rig.steel
    rho_c = steel.density_kg_m3 * steel.specific_heat_J_kgK
    caps, blocks = [], []
    for b in bodies.values():
        c, a = body_matrices(b, steel.conductivity_W_mK, rho_c)
        caps.append(c)
        blocks.append(a)
    return np.concatenate(caps), sp.block_diag(blocks, format="csr")


def _travel_segments(rig, spindle: Body, n: int) -> tuple[np.ndarray, sp.csr_matrix, np.ndarray]:
    """The spindle's thread-surface nodes in the travel region (by position), the segment PIN
    matrix (segments, n) and the segment areas [m^2] (the spindle is the first body)."""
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
    return on_surface, sp.csr_matrix((vals, (rows, cols)), shape=(tr.segments, n)), np.array(seg_area)


def _dummy_source(rig, bodies: dict[str, Body], offsets: dict[str, int], n: int, bearing: str) -> np.ndarray:
    """Half of the bearing heat on the dummy's outer, half on its inner surface (thesis §4.2.1)."""
    name, _ = dummy_for(rig, bearing)
    body = bodies[name]
    q = np.zeros(n)
    for normal, r in (("-r", body.r_grid[0]), ("+r", body.r_grid[-1])):
        w = body.surface_weights(normal, r)
        q[offsets[name]:offsets[name] + body.n_nodes] += 0.5 * w / w.sum()
    return q


def _nut_sources(moving: list[MovingContact], n: int) -> dict[str, np.ndarray]:
    """Distribution (sum 1) of each nut's share of the nut-screw heat over its bore (§4.2.2)."""
    sources = {}
    for mc in moving:
        q = np.zeros(n)
        q[mc.pin.nodes] = mc.pin.weights
        sources[mc.nut] = q
    return sources


def _sensor_matrix(rig, bodies, offsets, n) -> tuple[sp.csr_matrix, np.ndarray]:
    """Virtual sensors T1..T18: bilinear interpolation weights of the FE nodes around each sensor
    point (the node group of thesis Table 3); T11/T12 are the ambient."""
    rows, cols, vals = [], [], []
    ambient = np.zeros(len(SENSOR_NAMES), dtype=bool)
    for k, sensor in enumerate(SENSOR_NAMES):
        s = rig.sensors[sensor]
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
    return sp.csr_matrix((vals, (rows, cols)), shape=(len(SENSOR_NAMES), n)), ambient
