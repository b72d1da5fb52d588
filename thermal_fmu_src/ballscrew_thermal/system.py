"""The immutable thermal system of one rig, parameter set and increment (thesis Eq. 43-45, §4.1-4.2).

:func:`build_system` assembles K once (conduction, fixed contacts, air gaps and convection at their
reference values, the sink), reorders it (reverse Cuthill-McKee) and factorises MB + dt K; every
array of the system is read-only and in that order (``ThermalModel``'s Notes give the scheme).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import reverse_cuthill_mckee

from ballscrew_rig import UserInputError

from .air import air_property_rows
from .convection import CASE_CODES, FORCED_EXPONENT, h_horizontal_gap, heat_transfer_coefficient
from .geometry import COUPLING_BODIES
from .kernel import NODE_ROWS, NUT_ROWS
from .moving_contact import mean_overlap
from .contacts import PARAMETER_FIELDS
from .network import Network, network_of
from .solver import BandedCholesky

REFERENCE_DELTA_T_K = 2.0
"""Surface-to-air temperature difference at which the reference convection coefficients are taken."""
MAX_EXPLICIT_NUMBER = 0.5
"""Upper bound of dt * G / C of the explicitly treated (lagged) conductances."""
SPEED_SAMPLES = 4
"""In ``simulate``, convection coefficients are the mean over this many speed samples per increment
(midpoints of equal sub-intervals)."""
MAX_CACHED_FACTORS = 8
"""Factorisations kept per system (the main increment's always)."""


def _frozen(a):
    """``a`` as a read-only array (or sparse matrix with read-only arrays)."""
    if sp.issparse(a):
        for part in (a.data, a.indices, a.indptr):
            part.flags.writeable = False
        return a
    a = np.asarray(a)
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class Convection:
    """The free surfaces (S of them) and their Table 1 cases.

    ``weights`` (S, n) is W: row i the area weights of surface i's nodes (sum 1), so W T are the
    surface temperatures; ``nodal_ref`` = W^T (h_ref A) [W/K] the reference convection in K. Surfaces
    fall into kinds of equal (speed scale, forced exponent): surface speed = scale |omega| (spindle
    1, nuts and tables lead / 2 pi, still 0), h_forced = h(unit speed) speed^exponent.
    """

    area_m2: np.ndarray          # (S,) real free area A [m^2]
    h_ref: np.ndarray            # (S,) reference coefficient h_ref [W/(m^2 K)]
    weights: sp.csr_matrix       # (S, n) W
    weights_T: sp.csr_matrix     # (n, S) W^T
    nodal_ref: np.ndarray        # (n,) W^T (h_ref A) [W/K]
    kind: np.ndarray             # (S,) int64 kind of each surface
    kind_scale: np.ndarray       # (kinds,) surface speed per |omega| [m/rad, or 1 for rad/s]
    kind_exponent: np.ndarray    # (kinds,) forced exponent [-]
    cases: np.ndarray            # (2, S) int64 convection.CASE_CODES of the still and moving case
    lengths: np.ndarray          # (2, S) characteristic lengths of the still and moving case [m]


@dataclass(frozen=True)
class NutContacts:
    """The moving nut-screw contacts (§4.2.2): nut bores against the spindle segments under them."""

    offset_m: np.ndarray               # (nuts,) centre offset from the test nut [m]
    length_m: np.ndarray               # (nuts,) nut length L [m]
    conductance_per_m: np.ndarray      # (nuts,) alpha_nut_screw A_bore / L [W/(K m)]
    heat_share: np.ndarray             # (nuts,) share of Q_ns by loaded ball count [-]
    source: np.ndarray                 # (n,) nut-bore distribution of the nut half of Q_ns [-]
    kernel_rows: np.ndarray            # (4, nuts) kernel.NUT_ROWS
    segment_lo_m: np.ndarray           # (segments,) segment starts [m]
    segment_hi_m: np.ndarray           # (segments,) segment ends [m]
    segment_grid: np.ndarray           # (2,) first segment start and (equal) segment length [m]
    position_range_m: tuple[float, float]   # allowed test-nut centre [m]

    @property
    def n_segments(self) -> int:
        return self.segment_lo_m.size

    @property
    def n_nuts(self) -> int:
        return self.offset_m.size


@dataclass(frozen=True)
class ThermalSystem:
    """Meshes, matrices, factorisation, contacts, sources and sensors of one rig, parameter set and
    increment (built by :func:`build_system`; all arrays in the solver's node order, read-only).

    Attributes
    ----------
    time_increment_s, initial_temperature_K, convection_update_interval_s, nut_path_samples
        The settings of ``ThermalModel`` (see there).
    perm, inv
        Solver order: solver node i is network node perm[i]; network node j is solver node inv[j].
    stiffness
        K [W/K] (CSC).
    capacity
        Lumped MB [J/K].
    contact_matrix
        The fixed contacts' part of K [W/K] (CSR).
    contact_conductance_W_K
        alpha A of every fixed contact [W/K] by name.
    ground
        Sink conductance of every node to the ambient [W/K].
    pins, pins_T
        P (pins x n): the spindle segments, the nut bores, then both sides of every gap; and P^T.
    operators
        CSR arrays (indptr, indices, data) of P and W for the compiled kernels.
    node_rows
        (7, n) kernel.NODE_ROWS with the base_source row zero (the stepper fills its copy).
    gap_reference_W_K, gap_table
        Reference gap conductances [W/K]; (3, gaps) width [m], area [m^2], reference [W/K].
    sensor_matrix, sensor_is_ambient
        (18, n) interpolation of T1..T18; the ambient sensors (T11, T12).
    coupling_index
        Solver node indices of the coupling bodies, by interface key.
    """

    rig: object
    params: object
    network: Network
    time_increment_s: float
    initial_temperature_K: float
    convection_update_interval_s: float
    nut_path_samples: int
    perm: np.ndarray
    inv: np.ndarray
    stiffness: sp.csc_matrix
    capacity: np.ndarray
    contact_matrix: sp.csr_matrix
    contact_conductance_W_K: dict
    ground: np.ndarray
    fixed_source: np.ndarray
    loose_source: np.ndarray
    pins: sp.csr_matrix
    pins_T: sp.csr_matrix
    operators: tuple
    node_rows: np.ndarray
    gap_reference_W_K: np.ndarray
    gap_table: np.ndarray
    sensor_matrix: sp.csr_matrix
    sensor_is_ambient: np.ndarray
    coupling_index: dict
    convection: Convection
    nuts: NutContacts
    speed_samples: int = SPEED_SAMPLES
    _factors: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def n_nodes(self) -> int:
        return self.capacity.size

    @property
    def air_rows(self) -> np.ndarray:
        """The air table of the compiled correlations (``air.air_property_rows``)."""
        return air_property_rows()

    def factor(self, dt: float) -> BandedCholesky:
        """Banded Cholesky factor of MB + dt K (memoised per increment length, 1e-12 s)."""
        key = round(dt, 12)
        f = self._factors.get(key)
        if f is None:
            if len(self._factors) >= MAX_CACHED_FACTORS:
                main = round(self.time_increment_s, 12)
                self._factors.pop(next(k for k in self._factors if k != main))
            f = BandedCholesky(sp.diags(self.capacity) + dt * self.stiffness)
            _frozen(f.factor)
            self._factors[key] = f
        return f

    def mean_overlap(self, path: np.ndarray) -> np.ndarray:
        """Time-mean overlap length [m] of each nut with each spindle segment over each increment,
        (B, nuts, segments), from the test-nut centre ``path`` (B, S+1) at S+1 equally spaced times of
        each increment (S = 0: at rest); see :func:`ballscrew_thermal.moving_contact.nut_overlap` (the
        function the time loop uses)."""
        nuts = self.nuts
        return mean_overlap(np.ascontiguousarray(path, dtype=float), nuts.offset_m, 0.5 * nuts.length_m,
                            float(nuts.segment_grid[0]), float(nuts.segment_grid[1]), nuts.n_segments)


def build_system(rig, params, time_increment_s: float, initial_temperature_K: float,
                 convection_update_interval_s: float, nut_path_samples: int) -> ThermalSystem:
    """Assemble and factorise the system (arguments checked by the caller, see ``ThermalModel``).

    Raises
    ------
    UserInputError
        The increment makes the lagged nut-screw conductance unstable (dt G / C >
        :data:`MAX_EXPLICIT_NUMBER` at the smallest segment capacity).
    """
    net = network_of(rig)
    n = net.n_nodes
    t0 = float(initial_temperature_K)
    _check_convection_cases(net)
    contact_terms, ground, contact_conductance = _contact_terms(net, params)
    gap_reference, gap_terms = _gap_terms(net, t0)
    contact_matrix = _sum_of_terms(contact_terms + gap_terms, n)
    reference = _shared(("reference", t0), net, lambda: _reference_convection(net, t0))
    stiffness = (params.internal_conduction * net.conductance + contact_matrix + sp.diags(reference[3])).tocsr()

    # band-reducing order; everything below lives in this order
    perm = reverse_cuthill_mckee(sp.csr_matrix(stiffness), symmetric_mode=True).astype(np.int64)
    inv = np.empty_like(perm)
    inv[perm] = np.arange(n)
    capacity = net.capacity_J_K[perm].copy()
    convection, (seg, pins, pins_T, operators) = _shared(("operators", t0, perm.tobytes()), net,
                                                         lambda: _ordered_operators(rig, net, reference, perm, inv))
    nuts = _nut_contacts(rig, params, net, perm)
    node = {"capacity": capacity, "fixed_source": net.fixed_source[perm], "loose_source": net.loose_source[perm],
            "nut_source": nuts.source, "base_source": np.zeros(n), "conv_ref": convection.nodal_ref,
            "ground": ground[perm]}
    _check_lag_stability(time_increment_s, params, seg, capacity, nuts)
    system = ThermalSystem(
        rig=rig, params=params, network=net, time_increment_s=float(time_increment_s), initial_temperature_K=t0,
        convection_update_interval_s=float(convection_update_interval_s), nut_path_samples=nut_path_samples,
        perm=_frozen(perm), inv=_frozen(inv), stiffness=_frozen(stiffness[perm][:, perm].tocsc()),
        capacity=_frozen(capacity), contact_matrix=_frozen(contact_matrix[perm][:, perm].tocsr()),
        contact_conductance_W_K=contact_conductance, ground=_frozen(node["ground"]),
        fixed_source=_frozen(node["fixed_source"]), loose_source=_frozen(node["loose_source"]),
        pins=pins, pins_T=pins_T, operators=operators,
        node_rows=_frozen(np.array([node[name] for name in NODE_ROWS])),
        gap_reference_W_K=_frozen(gap_reference), gap_table=_frozen(_gap_table(net, gap_reference)),
        sensor_matrix=_frozen(net.sensor_matrix[:, perm].tocsr()), sensor_is_ambient=_frozen(net.sensor_is_ambient),
        coupling_index={key: _frozen(inv[net.offsets[name] + np.arange(net.bodies[name].n_nodes)])
                        for key, name in COUPLING_BODIES.items()},
        convection=convection, nuts=nuts)
    system.factor(system.time_increment_s)
    return system


MAX_SHARED = 16
"""Entries of :func:`_shared` kept per process (the oldest is dropped first)."""
_SHARED: dict[tuple, tuple] = {}


def _shared(key: tuple, net: Network, build):
    """``build()``, made once per (network, ``key``) in a process and shared by the systems built on it.

    What depends only on the network, the initial temperature and the node order (the reference
    convection, the reordered PIN and convection operators) is the same for every parameter set of a
    calibration whose contacts give the stiffness the same pattern (the order is a function of the
    pattern only): about 3.5 ms of a 2 x 6 ms model build. The order itself is part of the key, so a
    different pattern builds its own. The entry keeps the network alive, so its ``id`` is not reused
    while cached; the shared arrays are read-only.
    """
    full = (id(net), *key)
    entry = _SHARED.get(full)
    if entry is not None and entry[0] is net:
        return entry[1]
    value = build()
    if len(_SHARED) >= MAX_SHARED:
        _SHARED.pop(next(iter(_SHARED)))
    _SHARED[full] = (net, value)
    return value


def _ordered_operators(rig, net: Network, reference: tuple, perm: np.ndarray, inv: np.ndarray) -> tuple:
    """The :class:`Convection` and the (read-only) segment rows, P, P^T and compiled-loop operators
    of :func:`_pin_operators` in the order ``perm`` (``inv`` its inverse)."""
    convection = _convection(rig, net, reference, perm)
    seg, pins, operators = _pin_operators(net, perm, inv, convection.weights)
    # the segment rows with sorted indices (a copy, after P is built from them): the stability
    # check's abs() would otherwise sort the shared matrix in place
    return convection, (_frozen(seg.sorted_indices()), _frozen(pins), _frozen(pins.T.tocsr()), operators)


def _rank_one(idx: np.ndarray, vec: np.ndarray, g: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rows, cols, values) of the conductance g vec vec^T on the nodes ``idx`` [W/K]."""
    return np.repeat(idx, idx.size), np.tile(idx, idx.size), g * np.outer(vec, vec).ravel()


def _sum_of_terms(terms: list[tuple[np.ndarray, np.ndarray, np.ndarray]], n: int) -> sp.csr_matrix:
    """The (n, n) sum of the :func:`_rank_one` terms (duplicates added in order)."""
    rows, cols, vals = zip(*terms)
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))


def _contact_terms(net: Network, params) -> tuple[list, np.ndarray, dict]:
    """The fixed contacts (Eq. 44/45 between PIN means): their matrix terms, the sink conductance of
    every node to the ground [W/K] and alpha A of every contact by name [W/K]."""
    terms, ground, conductance = [], np.zeros(net.n_nodes), {}
    for c in net.contacts:
        g = getattr(params, PARAMETER_FIELDS[c.parameter]) * c.area_m2
        conductance[c.name] = g
        if c.b is None:
            terms.append(_rank_one(c.a.nodes, c.a.weights, g))
            ground[c.a.nodes] += g * c.a.weights
        else:
            idx = np.concatenate([c.a.nodes, c.b.nodes])
            terms.append(_rank_one(idx, np.concatenate([c.a.weights, -c.b.weights]), g))
    return terms, ground, conductance


def _gap_terms(net: Network, t0: float) -> tuple[np.ndarray, list]:
    """The air gaps at their reference conductance (0.5 K across at ``t0``) [W/K] and their matrix terms."""
    gap_reference = np.array([h_horizontal_gap(gp.width_m, t0 + 0.5, t0) * gp.area_m2 for gp in net.gaps])
    terms = []
    for gp, g in zip(net.gaps, gap_reference):
        idx = np.concatenate([gp.a.nodes, gp.b.nodes])
        terms.append(_rank_one(idx, np.concatenate([gp.a.weights, -gp.b.weights]), g))
    return gap_reference, terms


def _gap_table(net: Network, gap_reference: np.ndarray) -> np.ndarray:
    """(3, gaps): width [m], area [m^2] and reference conductance [W/K] of every gap."""
    return np.array([[float(gp.width_m) for gp in net.gaps], [float(gp.area_m2) for gp in net.gaps],
                     gap_reference.tolist()]).reshape(3, len(net.gaps))


def _check_convection_cases(net: Network) -> None:
    """Every surface's Table 1 cases known to the correlations, else UserInputError."""
    for s in net.convection:
        for case in (s.still_case, s.moving_case):
            if case not in CASE_CODES:
                raise UserInputError(f"rig key 'convection': surface '{s.name}' case '{case}'; allowed: "
                                     f"{', '.join(sorted(CASE_CODES))} (horizontal_gap only on a nut's 'gap')")


def _reference_convection(net: Network, t0: float) -> tuple[np.ndarray, np.ndarray, sp.csr_matrix, np.ndarray]:
    """Convection at its reference coefficient (still air, surface :data:`REFERENCE_DELTA_T_K` above
    ``t0``), in network order: areas A [m^2], h_ref [W/(m^2 K)], W and W^T (h_ref A) [W/K]."""
    conv_area = np.array([s.area_m2 for s in net.convection])
    conv_h_ref = np.array([heat_transfer_coefficient(s.still_case, s.still_length_m, 0.0, t0 + REFERENCE_DELTA_T_K, t0)
                           for s in net.convection])
    cw_rows = np.concatenate([np.full(s.nodes.size, k) for k, s in enumerate(net.convection)])
    cw_cols = np.concatenate([s.nodes for s in net.convection])
    cw_vals = np.concatenate([s.weights for s in net.convection])
    conv_weights = sp.csr_matrix((cw_vals, (cw_rows, cw_cols)), shape=(len(net.convection), net.n_nodes))
    return conv_area, conv_h_ref, conv_weights, conv_weights.T @ (conv_h_ref * conv_area)


def _convection(rig, net: Network, reference: tuple, perm: np.ndarray) -> Convection:
    """The :class:`Convection` of the :func:`_reference_convection` ``reference``, in solver order.

    Surfaces are grouped into kinds of equal (speed scale, forced exponent), so that the power of
    the speed is taken once per kind in the schedule."""
    conv_area, conv_h_ref, conv_weights, conv_ref = reference
    conv_weights = conv_weights[:, perm].tocsr()
    lead_factor = rig.spindle.thread.lead_m / (2.0 * math.pi)
    scale = [1.0 if s.motion == "spindle" else lead_factor if s.motion == "nut" else 0.0 for s in net.convection]
    kinds = list(zip(scale, [FORCED_EXPONENT.get(s.moving_case, 0.0) for s in net.convection]))
    unique = sorted(set(kinds))
    return Convection(
        area_m2=_frozen(conv_area), h_ref=_frozen(conv_h_ref), weights=_frozen(conv_weights),
        weights_T=_frozen(conv_weights.T.tocsr()), nodal_ref=_frozen(np.asarray(conv_ref)[perm]),
        kind=_frozen(np.array([unique.index(k) for k in kinds], dtype=np.int64)),
        kind_scale=_frozen(np.array([k[0] for k in unique])), kind_exponent=_frozen(np.array([k[1] for k in unique])),
        cases=_frozen(np.array([[CASE_CODES[s.still_case] for s in net.convection],
                                [CASE_CODES[s.moving_case] for s in net.convection]], dtype=np.int64)),
        lengths=_frozen(np.array([[float(s.still_length_m) for s in net.convection],
                                  [float(s.moving_length_m) for s in net.convection]])))


def _pin_operators(net: Network, perm: np.ndarray, inv: np.ndarray,
                   conv_weights: sp.csr_matrix) -> tuple[sp.csr_matrix, sp.csr_matrix, tuple]:
    """The spindle-segment rows, P (segments, nut bores, both sides of every gap) and the CSR arrays
    of P and W for the compiled loop, in solver order."""
    seg = net.segment_matrix[:, perm]

    def pin_row(pin) -> sp.csr_matrix:
        return sp.csr_matrix((pin.weights, (np.zeros(pin.nodes.size, int), inv[pin.nodes])), shape=(1, net.n_nodes))

    pins = sp.vstack([seg] + [pin_row(mc.pin) for mc in net.moving]
                     + [pin_row(side) for gp in net.gaps for side in (gp.a, gp.b)]).tocsr()
    # fixed dtypes: one specialisation of kernel.run_increments serves every model
    operators = tuple(_frozen(np.ascontiguousarray(a, dtype=d)) for m in (pins, conv_weights) for a, d in
                      ((m.indptr, np.int64), (m.indices, np.int64), (m.data, np.float64)))
    return seg, pins, operators


def _nut_contacts(rig, params, net: Network, perm: np.ndarray) -> NutContacts:
    """The moving contacts: geometry, conductance per metre of overlap, heat shares (§4.2.2)."""
    edges = np.array(rig.spindle.travel_region.segment_edges_m)
    offset = np.array([mc.offset_m for mc in net.moving])
    length = np.array([mc.length_m for mc in net.moving])
    conductance_per_m = np.array([params.alpha_nut_screw_W_m2K * mc.bore_area_m2 / mc.length_m for mc in net.moving])
    balls = {"test_nut": rig.nuts.test_nut.balls, "counter_nut": rig.nuts.counter_nut.balls}
    total_balls = sum(balls.values())
    # share of the nut-screw heat per nut: by loaded ball count; the support nut is not in the
    # friction torque (no heat), it only conducts
    share = np.array([balls.get(mc.nut, 0) / total_balls for mc in net.moving])
    source = sum(share[j] * net.nut_sources[mc.nut][perm] for j, mc in enumerate(net.moving))
    rows = {"offset": offset, "half_length": 0.5 * length, "conductance_per_m": conductance_per_m,
            "heat_share_per_m": share / length}
    return NutContacts(
        offset_m=_frozen(offset), length_m=_frozen(length), conductance_per_m=_frozen(conductance_per_m),
        heat_share=_frozen(share), source=_frozen(source), kernel_rows=_frozen(np.array([rows[k] for k in NUT_ROWS])),
        segment_lo_m=_frozen(edges[:-1]), segment_hi_m=_frozen(edges[1:]),
        segment_grid=_frozen(np.array([edges[0], float(edges[1] - edges[0])])),
        position_range_m=rig.nut_center_range_m())


def _check_lag_stability(time_increment_s: float, params, seg: sp.csr_matrix, capacity: np.ndarray,
                         nuts: NutContacts) -> None:
    """dt G / C of the lagged nut-screw conductance at the smallest segment capacity within
    :data:`MAX_EXPLICIT_NUMBER`, else UserInputError."""
    cap_seg = np.asarray(abs(seg) @ capacity) / np.maximum(np.asarray(abs(seg).sum(axis=1)).ravel(), 1)
    g_seg = nuts.conductance_per_m.max(initial=0.0) * float(nuts.segment_grid[1])
    number = time_increment_s * g_seg / max(cap_seg.min(), 1e-30)
    if number > MAX_EXPLICIT_NUMBER:
        raise UserInputError(
            f"time_increment_s = {time_increment_s}: the lagged nut-screw conductance would be unstable "
            f"(dt G / C = {number:.3g}); allowed: time_increment_s <= "
            f"{MAX_EXPLICIT_NUMBER * cap_seg.min() / g_seg:.3g} s for alpha_nut_screw "
            f"{params.alpha_nut_screw_W_m2K} W/m^2K")
