"""Thermal nodes -> mechanical beam elements (thesis §6.3, Fig. 44): four axial mappings as linear operators.

The element temperature the mechanics uses is the mapped temperature itself (§6.3); thermal strain is
relative to the rig's assembly temperature (:mod:`.thermal_loads`).
"""
from __future__ import annotations

from typing import get_args

import numpy as np
from ballscrew_rig import UserInputError
from ballscrew_rig.vocabulary import MappingMethod

METHODS = get_args(MappingMethod)
"""The mappings (thesis §6.3). *Nodes* are the thermal model's coupling nodes of one component, (z, r) [m]; *elements* the beam
elements of that component (edges ``element_edges_m`` in the same frame). All mappings are
axial: the beam element has one temperature per cross-section, so r only takes part in the
counting of nodes.

- ``interpolation``: mean of the nodes inside the element if there are at least
  ``minimum_nodes``, else the axial temperature profile (node temperatures averaged per z)
  linearly interpolated at the element centre (held constant beyond the first and last z).
- ``node_average``: the same with a minimum of one node.
- ``weighted_mean``: if fewer than ``minimum_nodes`` nodes lie in the element, the search window
  grows by one element length on each side until enough are found (or all nodes are in); then
  an inverse-distance weighted mean, weight 1 / max(|z - z_c|, h/4) (h: element length).
- ``weighted_mean_v2``: as ``weighted_mean``, but nodes at the same z are first averaged into
  one node before weighting (smoother, Fig. 44).
"""
EDGE_TOLERANCE_M = 1e-9
"""A node this close to an element edge [m] lies on it and counts in both elements (the thermal
grid and the element edges are computed separately and differ by round-off, ~1e-18 m)."""


def _profile_operator(z_m, tol_m=1e-9):
    """Unique sorted z and the (n_unique, N) matrix that averages node temperatures per z."""
    z = np.asarray(z_m, float)
    order = np.argsort(z, kind="stable")
    zs = z[order]
    new = np.concatenate([[True], np.diff(zs) > tol_m])
    group_sorted = np.cumsum(new) - 1
    group = np.empty_like(group_sorted)
    group[order] = group_sorted
    counts = np.bincount(group)
    G = np.zeros((len(counts), len(z)))
    G[group, np.arange(len(z))] = 1.0 / counts[group]
    return zs[new], G


def _interpolation_operator(x, xp):
    """(len(x), len(xp)) matrix of np.interp(x, xp, .) (held constant beyond the ends)."""
    P = np.zeros((len(x), len(xp)))
    if len(xp) == 1:
        P[:, 0] = 1.0
        return P
    xc = np.clip(x, xp[0], xp[-1])
    i = np.clip(np.searchsorted(xp, xc, side="right") - 1, 0, len(xp) - 2)
    w = (xc - xp[i]) / (xp[i + 1] - xp[i])
    rows = np.arange(len(x))
    P[rows, i] = 1 - w
    P[rows, i + 1] += w
    return P


def mapping_matrix(method: str, element_edges_m, node_zr_m, minimum_nodes: int = 30) -> np.ndarray:
    """(n_elements, N) matrix M with element temperatures = M @ node temperatures.

    Every mapping is linear in the node temperatures and depends on the coordinates only, so the
    matrix is built once per component and reused at every exchange step. Each row sums to 1,
    so a constant field is reproduced exactly.

    Parameters
    ----------
    method
        One of :data:`METHODS`.
    element_edges_m
        (n_el + 1,) increasing element edges [m] in the nodes' frame.
    node_zr_m
        (N, 2) node coordinates (z, r) [m].
    minimum_nodes
        Minimum-nodes parameter (>= 1).
    """
    if method not in METHODS:
        raise UserInputError(f"mapping: value {method!r}; allowed: {', '.join(METHODS)}")
    if not (isinstance(minimum_nodes, (int, np.integer)) and minimum_nodes >= 1):
        raise UserInputError(f"minimum_nodes: value {minimum_nodes!r}; allowed: an integer >= 1")
    zr = np.asarray(node_zr_m, float)
    if zr.ndim != 2 or zr.shape[1] != 2 or zr.shape[0] == 0 or not np.all(np.isfinite(zr)):
        raise UserInputError(f"coupling nodes: shape {zr.shape}; allowed: a finite (N, 2) array of (z, r), N >= 1")
    edges = np.asarray(element_edges_m, float)
    z = zr[:, 0]
    N = len(z)
    lo, hi = edges[:-1], edges[1:]
    centre, h = 0.5 * (lo + hi), hi - lo
    n_el = len(centre)
    tol = EDGE_TOLERANCE_M
    inside = (z[None, :] >= lo[:, None] - tol) & (z[None, :] <= hi[:, None] + tol)
    count = inside.sum(axis=1)
    pz, G = _profile_operator(z)
    if method in ("interpolation", "node_average"):
        need = minimum_nodes if method == "interpolation" else 1
        M = _interpolation_operator(centre, pz) @ G
        use_mean = count >= need
        M[use_mean] = inside[use_mean] / count[use_mean, None]
        return M
    # weighted means: grow the window per element until enough nodes are found
    M = np.zeros((n_el, N))
    zmin, zmax = z.min(), z.max()
    for e in range(n_el):
        a, b = lo[e], hi[e]
        while True:
            sel = (z >= a - tol) & (z <= b + tol)  # the count is over thermal nodes, as the thesis states
            if sel.sum() >= minimum_nodes or (a <= zmin and b >= zmax):
                break
            a, b = a - h[e], b + h[e]
        if method == "weighted_mean_v2":
            gsel = (pz >= a - tol) & (pz <= b + tol)
            w = 1.0 / np.maximum(np.abs(pz[gsel] - centre[e]), 0.25 * h[e])
            M[e] = (w / w.sum()) @ G[gsel]
        else:
            w = 1.0 / np.maximum(np.abs(z[sel] - centre[e]), 0.25 * h[e])
            M[e, sel] = w / w.sum()
    return M


def map_to_elements(method, element_edges_m, node_zr_m, node_temperature_K, minimum_nodes=30):
    """Temperature of every element from the node temperatures [K] (see :func:`mapping_matrix`)."""
    T = np.asarray(node_temperature_K, float)
    M = mapping_matrix(method, element_edges_m, node_zr_m, minimum_nodes)
    check_temperatures(T, M.shape[1])
    return M @ T


def check_temperatures(T, n_nodes: int, key: str = "temperatures") -> None:
    if T.shape != (n_nodes,):
        raise UserInputError(f"{key}: shape {T.shape}; allowed: ({n_nodes},), one value per coupling node")
    if not np.all(np.isfinite(T)) or np.any(T <= 0):
        raise UserInputError(f"{key}: contains nan, inf or values <= 0; allowed: finite temperatures in kelvin")
