"""Mapping of thermal nodes to mechanical elements (thesis §6.3)."""
import numpy as np
import pytest

from ballscrew_mechanical.mapping import METHODS, map_to_elements, mapping_matrix
from ballscrew_rig import UserInputError

EDGES = np.linspace(-0.025, 0.025, 11)  # a nut of 10 elements, own frame


def _grid(nz=21, nr=4, z0=-0.025, z1=0.025):
    z, r = np.meshgrid(np.linspace(z0, z1, nz), np.linspace(0.020, 0.0315, nr))
    return np.c_[z.ravel(), r.ravel()]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("minimum_nodes", [1, 5, 30])
def test_constant_field_is_reproduced_exactly(method, minimum_nodes):
    # §6.3: every mapping is a weighted mean (rows sum to 1): a constant field maps exactly (1e-12 K)
    nodes = _grid()
    out = map_to_elements(method, EDGES, nodes, np.full(len(nodes), 301.7), minimum_nodes)
    np.testing.assert_allclose(out, 301.7, atol=1e-12)


def test_interpolation_reproduces_a_linear_field():
    # interpolation (fewer nodes than minimum_nodes in every element): linear in z is exact (1e-12)
    nodes = _grid(nz=7)
    T = 293.15 + 40.0 * nodes[:, 0]
    out = map_to_elements("interpolation", EDGES, nodes, T, 30)
    centres = 0.5 * (EDGES[1:] + EDGES[:-1])
    np.testing.assert_allclose(out, 293.15 + 40.0 * centres, atol=1e-12)


def test_node_average_reproduces_a_linear_field_with_nodes_symmetric_in_each_element():
    # node_average: the mean of the nodes in an element is exact for a linear field when the nodes
    # sit symmetrically about the element centre; interior elements without nodes are interpolated
    # (exact); beyond the last node the profile is held, so the end elements get nodes
    centres = 0.5 * (EDGES[1:] + EDGES[:-1])
    h = EDGES[1] - EDGES[0]
    with_nodes = centres[[0, 2, 4, 6, 8, 9]]
    z = np.concatenate([with_nodes - 0.3 * h, with_nodes + 0.3 * h])
    nodes = np.c_[np.repeat(z, 2), np.tile([0.02, 0.03], len(z))]
    T = 300.0 - 25.0 * nodes[:, 0]
    out = map_to_elements("node_average", EDGES, nodes, T, 30)
    np.testing.assert_allclose(out, 300.0 - 25.0 * centres, atol=1e-12)


def test_weighted_means_grow_the_window_and_v2_merges_equal_z():
    nodes = _grid(nz=21, nr=4)
    # one node per (z) column is inside each 5 mm element (2.5 mm spacing: 2-3 columns x 4 radii)
    M1 = mapping_matrix("weighted_mean", EDGES, nodes, 30)
    M2 = mapping_matrix("weighted_mean_v2", EDGES, nodes, 30)
    # at least 30 nodes take part in every element's mean
    assert np.all((M1 > 0).sum(axis=1) >= 30)
    # the grid has the same 4 radii at every z: averaging equal-z nodes first changes nothing here
    np.testing.assert_allclose(M1, M2, atol=1e-12)
    # radially varying temperature: v2 averages the column first, v1 weights every node: same here too
    T = 293.15 + 1000 * (nodes[:, 1] - 0.02) + 10 * nodes[:, 0]
    np.testing.assert_allclose(M1 @ T, M2 @ T, atol=1e-9)


def test_bad_inputs_raise_user_input_error():
    with pytest.raises(UserInputError, match="mapping"):
        mapping_matrix("nearest", EDGES, _grid(), 30)
    with pytest.raises(UserInputError, match="minimum_nodes"):
        mapping_matrix("interpolation", EDGES, _grid(), 0)
    with pytest.raises(UserInputError, match="coupling nodes"):
        mapping_matrix("interpolation", EDGES, np.zeros((5, 3)), 30)
    with pytest.raises(UserInputError, match="temperatures"):
        map_to_elements("interpolation", EDGES, _grid(), np.full(3, 300.0), 30)
