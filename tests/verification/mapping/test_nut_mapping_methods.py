"""The thermal-to-mechanical mappings of thesis §6.3 (Fig. 44) on the real nuts.

Nodes: the shipped rig's coupling node table (``ballscrew_thermal.coupling_node_table``: every
node of the test nut and of the counter nut, (z, r) in the nut's own frame). Elements: the
mechanical model's nut beam elements (``MechanicalModel.element_edges``, 10 x 5 mm). The matrices
come from the mechanical model (``MechanicalModel.mapping_matrix`` -> ``ballscrew_mechanical.mapping``).

Each method is checked against a hand computation written from the §6.3 text with plain numpy
over the node table, and the methods are shown to differ as §6.3 describes:

- node average: the mean of the nodes inside the element (local: a field confined to one node
  column changes no other element);
- weighted mean: the window grows by one element length per side until it holds minimum_nodes
  nodes, then an inverse-distance weighted mean over them (a neighbourhood: smooths, pulls the end
  elements inwards);
- Weighted Mean V2: the same window, but the nodes of one z are averaged into one node first
  (differs from the weighted mean where the node count per z varies: the test nut's flange).

Closed forms below use the mesh of the shipped rig (thermal_mesh: nut 2.5 mm axial, 6 mm radial):
node columns every s = 2.5 mm, 3 nodes per column in the nut body, 6 under the test-nut flange
(z >= 10 mm); the weight floor is h/4 = s/2 (h = 5 mm element length), so in units of s a column
at k columns from the element centre weighs 1/k (k >= 1) and the centre column 2.
"""
from __future__ import annotations

import numpy as np
import pytest

from ballscrew_mechanical.model import MechanicalModel
from ballscrew_mechanical.options import MechanicalOptions
from ballscrew_thermal import ThermalModel, coupling_node_table

TOL = 1e-9
"""[m] a node this close to an element edge is on it and counts in both elements (§6.3: nodes contained
in the element's length, edges included); far below the 2.5 mm node spacing."""

COMPONENT_BODY = {"nut": "test_nut", "counternut": "counter_nut"}
T0, G = 300.0, 40.0
"""Base temperature [K] and axial gradient [K/m] of the linear test field: 2 K over the 50 mm nut."""
S = 0.0025
"""Axial node spacing of the shipped nut mesh [m] (rig thermal_mesh.nut_axial_element_m)."""


def harmonic(n: int) -> float:
    return sum(1.0 / k for k in range(1, n + 1))


@pytest.fixture(scope="module")
def nodes(rig):
    return coupling_node_table(rig)


@pytest.fixture(scope="module")
def matrices(rig, nodes):
    """(component, method, minimum_nodes) -> (element edges, mapping matrix) from the mechanical model."""
    cache = {}

    def get(component, method, minimum_nodes=30):
        key = (component, method, minimum_nodes)
        if key not in cache:
            model = MechanicalModel(rig, MechanicalOptions(mapping=method, minimum_nodes=minimum_nodes),
                                    coupling_nodes=nodes)
            cache[key] = model.element_edges(component), model.mapping_matrix(component)
        return cache[key]

    return get


# -- hand computations from the §6.3 text (plain numpy over the node table) ----------------------

def hand_node_average(edges, zr, T):
    """§6.3 Node Average: mean of the nodes in the element's length (every element of the shipped
    nuts holds nodes, so the interpolation fallback is never used; asserted). Coordinates are
    compared with the tolerance of ``mapping.EDGE_TOLERANCE_M`` (a node on an edge is in both elements)."""
    z = zr[:, 0]
    out = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        inside = (z >= lo - TOL) & (z <= hi + TOL)
        assert inside.sum() >= 3
        out.append(T[inside].mean())
    return np.array(out)


def hand_window(z, lo, hi, minimum_nodes):
    """§6.3 Weighted Mean search space: [lo, hi] widened by the element length per side, step by
    step, until it holds minimum_nodes nodes or all of them."""
    h = hi - lo
    a, b = lo, hi
    while np.count_nonzero((z >= a - TOL) & (z <= b + TOL)) < minimum_nodes and not (a <= z.min() and b >= z.max()):
        a, b = a - h, b + h
    return a, b


def hand_weighted_mean(edges, zr, T, minimum_nodes, merge_equal_z: bool):
    """§6.3 Weighted Mean (merge_equal_z False) and Weighted Mean V2 (True): inverse-distance weights
    1 / max(|z - z_c|, h/4) over the nodes (V2: over the per-z means) of the window."""
    z = zr[:, 0]
    out = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        a, b = hand_window(z, lo, hi, minimum_nodes)
        zc, h = 0.5 * (lo + hi), hi - lo
        sel = (z >= a - TOL) & (z <= b + TOL)
        zs, Ts = z[sel], T[sel]
        if merge_equal_z:
            columns = {}
            for zi, Ti in zip(np.round(zs, 9), Ts):
                columns.setdefault(zi, []).append(Ti)
            zs = np.array(list(columns))
            Ts = np.array([np.mean(v) for v in columns.values()])
        w = 1.0 / np.maximum(np.abs(zs - zc), h / 4)
        out.append(np.sum(w * Ts) / np.sum(w))
    return np.array(out)


def hand(method, edges, zr, T, minimum_nodes=30):
    if method == "node_average":
        return hand_node_average(edges, zr, T)
    return hand_weighted_mean(edges, zr, T, minimum_nodes, merge_equal_z=(method == "weighted_mean_v2"))


def fields(zr):
    """Non-uniform fields on the nodes [K]: linear axial, one hot node column (z = -17.5 mm, a
    localised source in the bore), a radial gradient (bore hotter), and a hot flange rim."""
    z, r = zr[:, 0], zr[:, 1]
    return {
        "linear": T0 + G * z,
        "hot_column": T0 + np.where(np.abs(z + 0.0175) < 1e-6, 1.0, 0.0),
        "radial": T0 + 100.0 * (0.0315 - r),
        "hot_rim": T0 + np.where(r > 0.0316, 1.0, 0.0) + 10.0 * z,
    }


# -- tests ------------------------------------------------------------------------------------------

def test_shipped_nuts_have_at_least_twice_the_default_minimum_nodes(rig, nodes):
    # >= 2 x minimum_nodes (default 30, MechanicalOptions and the scenario) so that
    # minimum_nodes selects a neighbourhood; measured 84 (test nut) and 63 (counter nut)
    minimum = MechanicalOptions().minimum_nodes
    assert minimum == 30
    assert len(nodes["nut"]) >= 2 * minimum and len(nodes["counternut"]) >= 2 * minimum
    # the table the FMUs expose is the thermal model's own coupling-temperature order and count
    temps = ThermalModel(rig, rig.thermal_parameters.calibrated).coupling_temperatures()
    for key, body in COMPONENT_BODY.items():
        assert temps[key].shape == (len(nodes[key]),)
        nut = getattr(rig.nuts, body)
        z, r = nodes[key][:, 0], nodes[key][:, 1]
        assert np.all(np.abs(z) <= nut.length_m / 2 + 1e-12)
        assert np.all((r >= nut.inner_diameter_m / 2 - 1e-12) & (r <= nut.flange_outer_diameter_m / 2 + 1e-12))
        assert len(np.unique(np.round(nodes[key], 9), axis=0)) == len(nodes[key])  # no duplicate nodes


@pytest.mark.parametrize("component", ["nut", "counternut"])
@pytest.mark.parametrize("method", ["weighted_mean", "weighted_mean_v2"])
def test_weighted_means_use_a_neighbourhood_not_the_whole_nut(rig, nodes, matrices, component, method):
    # §6.3: the window grows until it holds minimum_nodes (30) nodes: on the shipped mesh it stops
    # inside the nut, so every element averages at least 30 nodes but not all of them
    _, M = matrices(component, method)
    used_nodes = (np.abs(M) > 0).sum(axis=1)
    n = len(nodes[component])
    if method == "weighted_mean":
        assert np.all(used_nodes >= 30), used_nodes
    assert np.all(used_nodes < n), used_nodes
    # a coarser nut mesh (12.5 mm axial, 12 mm radial: 18 / 10 nodes < 30): every element
    # averages the whole nut
    old = rig.model_copy(update={"thermal_mesh": rig.thermal_mesh.model_copy(
        update={"nut_axial_element_m": 0.0125, "nut_radial_element_m": 0.012})})
    old_nodes = coupling_node_table(old)
    assert (len(old_nodes["nut"]), len(old_nodes["counternut"])) == (18, 10)
    M_old = MechanicalModel(old, MechanicalOptions(mapping=method), coupling_nodes=old_nodes).mapping_matrix(component)
    assert np.all((np.abs(M_old) > 0).sum(axis=1) == len(old_nodes[component]))


@pytest.mark.parametrize("component", ["nut", "counternut"])
@pytest.mark.parametrize("method", ["node_average", "weighted_mean", "weighted_mean_v2"])
@pytest.mark.parametrize("field", ["linear", "hot_column", "radial", "hot_rim"])
def test_each_method_equals_the_hand_computation(nodes, matrices, component, method, field):
    # independent implementation of the §6.3 text above; round-off only (1e-12 K)
    edges, M = matrices(component, method)
    zr = nodes[component]
    T = fields(zr)[field]
    np.testing.assert_allclose(M @ T, hand(method, edges, zr, T), rtol=0, atol=1e-12)


@pytest.mark.parametrize("component", ["nut", "counternut"])
def test_node_average_is_local_and_the_weighted_means_spread(nodes, matrices, component):
    # a field confined to the node column z = -17.5 mm (centre of element 1, [-20, -15] mm; 3 bore-to-
    # outer nodes of the 9 in that element)
    zr = nodes[component]
    T = fields(zr)["hot_column"]
    rise = {m: matrices(component, m)[1] @ T - T0 for m in ("node_average", "weighted_mean", "weighted_mean_v2")}
    # node average: element 1 gets 3/9 = 1/3 K (closed form), every other element exactly nothing
    np.testing.assert_allclose(rise["node_average"][1], 1.0 / 3.0, atol=1e-12)
    np.testing.assert_allclose(np.delete(rise["node_average"], 1), 0.0, atol=1e-12)
    for m in ("weighted_mean", "weighted_mean_v2"):
        # element 0 ([-25, -20] mm): window [-25, 0] mm, 11 columns at k = 1, 0 (floor: 2), 1 .. 9
        # spacings from its centre, the hot column at k = 2: share (1/2) / (3 + H_9) = 0.0858 K (1e-12)
        np.testing.assert_allclose(rise[m][0], 0.5 / (3.0 + harmonic(9)), atol=1e-12)
        # the neighbourhood: at least 3 elements besides element 1 see more than 0.03 K (measured
        # 0.038-0.086 K), where the node average gives exactly 0
        assert np.count_nonzero(np.delete(rise[m], 1) > 0.03) >= 3, rise[m]


@pytest.mark.parametrize("component", ["nut", "counternut"])
def test_weighted_means_pull_the_end_elements_inwards_on_a_linear_field(nodes, matrices, component):
    zr = nodes[component]
    T = fields(zr)["linear"]
    edges = matrices(component, "node_average")[0]
    zc = 0.5 * (edges[:-1] + edges[1:])
    avg = matrices(component, "node_average")[1] @ T
    # node average at the first element: columns -25, -22.5, -20 mm, 3 nodes each, symmetric about the
    # centre -> exactly the centre value T0 + G z_c (1e-12)
    np.testing.assert_allclose(avg[0], T0 + G * zc[0], atol=1e-12)
    # weighted means: window [-25, 0] mm (the nut end clips it): columns at k = -1, 0, 1 .. 9 spacings
    # from the centre, weights 1, 2, 1/1 .. 1/9: mean offset s (-1 + 9) / (3 + H_9) = +3.43 mm
    inward = S * 8.0 / (3.0 + harmonic(9))
    for m in ("weighted_mean", "weighted_mean_v2"):
        wm = matrices(component, m)[1] @ T
        np.testing.assert_allclose(wm[0], T0 + G * (zc[0] + inward), atol=1e-12)
        # §6.3 / Fig. 44: the weighted means smooth the profile: 0.137 K warmer than the node average
        # at the cold end of a 2 K gradient; stated bound 0.1 K (5 % of the nut's span)
        assert wm[0] - avg[0] > 0.1
        # and the span of element temperatures along the nut is smaller by more than 0.1 K
        assert np.ptp(avg) - np.ptp(wm) > 0.1, (np.ptp(avg), np.ptp(wm))


def test_v2_differs_from_the_weighted_mean_where_the_flange_doubles_the_nodes_per_z(nodes, matrices):
    zr = nodes["nut"]
    counts = dict(zip(*np.unique(np.round(zr[:, 0], 9), return_counts=True)))
    assert {c for z, c in counts.items() if z < 0.01 - 1e-9} == {3} and {c for z, c in counts.items() if z > 0.01 - 1e-9} == {6}
    edges = matrices("nut", "weighted_mean")[0]
    zc = 0.5 * (edges[:-1] + edges[1:])
    T = fields(zr)["linear"]
    wm = matrices("nut", "weighted_mean")[1] @ T
    v2 = matrices("nut", "weighted_mean_v2")[1] @ T
    # element 4 ([-5, 0] mm): window [-15, 10] mm, 11 columns symmetric about the centre. V2 (one value
    # per column): exactly T0 + G z_c. Weighted mean: the column at +10 mm (k = 5) holds 6 nodes, the
    # others 3, so it counts twice: offset s * (1/5 * 5) / (sum_k w_k + 1/5), sum_k w_k = 2 H_5 + 2
    # -> +0.369 mm, 0.0148 K (1e-12)
    np.testing.assert_allclose(v2[4], T0 + G * zc[4], atol=1e-12)
    np.testing.assert_allclose(wm[4], T0 + G * (zc[4] + S * 1.0 / (2 * harmonic(5) + 2 + 0.2)), atol=1e-12)
    assert wm[4] - v2[4] > 0.01
    # a radial gradient (bore 1 K per 10 mm hotter): the flange rim nodes weigh in the weighted mean
    # node by node, in V2 only through their column's mean: they differ by more than 0.1 K in an
    # element near the flange (measured 0.130 K at element 6); far from the flange they agree
    T = fields(zr)["radial"]
    wm = matrices("nut", "weighted_mean")[1] @ T
    v2 = matrices("nut", "weighted_mean_v2")[1] @ T
    assert np.max(np.abs(wm - v2)) > 0.1
    np.testing.assert_allclose(wm[:4], v2[:4], atol=1e-12)


@pytest.mark.parametrize("field", ["linear", "hot_column", "radial", "hot_rim"])
def test_v2_equals_the_weighted_mean_on_the_counter_nut(nodes, matrices, field):
    # the counter nut has no flange: 3 nodes at every z, so merging the nodes of one z changes no
    # weight ratio (§6.3: V2 differs only through multiple nodes at one z); round-off only
    T = fields(nodes["counternut"])[field]
    np.testing.assert_allclose(matrices("counternut", "weighted_mean_v2")[1] @ T,
                               matrices("counternut", "weighted_mean")[1] @ T, rtol=0, atol=1e-12)


@pytest.mark.parametrize("component", ["nut", "counternut"])
@pytest.mark.parametrize("method", ["weighted_mean", "weighted_mean_v2"])
def test_minimum_nodes_at_least_the_node_count_averages_the_whole_nut(nodes, matrices, component, method):
    # consistency: with minimum_nodes >= N the window covers the whole nut in every element (the
    # behaviour of a mesh coarser than minimum_nodes): each element is the inverse-distance weighted mean over ALL nodes
    # (V2: all columns), not the arithmetic mean; hand computation with the window forced to the nut
    zr = nodes[component]
    n = len(zr)
    edges, M = matrices(component, method, n)
    assert np.all((np.abs(M) > 0).sum(axis=1) == n)
    np.testing.assert_allclose(matrices(component, method, 10 * n)[1], M, rtol=0, atol=1e-15)
    for name, T in fields(zr).items():
        np.testing.assert_allclose(M @ T, hand(method, edges, zr, T, minimum_nodes=n + 1), rtol=0, atol=1e-12)
    if component == "counternut":
        # closed form, linear field, element 0: all 21 columns, weights 1, 2, 1/1 .. 1/19:
        # offset s (-1 + 19) / (3 + H_19) = +6.87 mm (1e-12), against +3.43 mm with minimum_nodes = 30
        T = fields(zr)["linear"]
        zc0 = 0.5 * (edges[0] + edges[1])
        np.testing.assert_allclose((M @ T)[0], T0 + G * (zc0 + S * 18.0 / (3.0 + harmonic(19))), atol=1e-12)


@pytest.mark.parametrize("component", ["nut", "counternut"])
def test_node_average_counts_a_node_column_on_an_edge_in_both_elements(nodes, matrices, component):
    # §6.3 "nodes contained in the element's length": the columns at both edges and the centre, with
    # equal counts, are symmetric about the centre, so a linear field maps to T0 + G z_c exactly in
    # every element whose three columns hold the same number of nodes (1e-12)
    zr = nodes[component]
    edges, M = matrices(component, "node_average")
    zc = 0.5 * (edges[:-1] + edges[1:])
    counts = dict(zip(*np.unique(np.round(zr[:, 0], 9), return_counts=True)))
    symmetric = [e for e in range(len(zc)) if len({counts[round(float(z), 9)] for z in
                                                    (edges[e], zc[e], edges[e + 1])}) == 1]
    assert len(symmetric) >= 8
    np.testing.assert_allclose((M @ fields(zr)["linear"])[symmetric], T0 + G * zc[symmetric], atol=1e-12)
