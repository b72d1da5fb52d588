"""3D Timoshenko beam elements along the screw axis, 6 DOF per node (thesis §2.1.1, §2.3.1).

DOFs per node: u_x, u_y, u_z, phi_x, phi_y, phi_z (translations [m], rotations [rad]). All elements
lie on the z axis (spindle and nuts are coaxial), so no coordinate transformation is needed.

Why Timoshenko: the nut bodies are short and thick (50 mm long, 63 mm across, elements of a few mm),
so shear deformation dominates their bending; for the slender spindle (L/d ~ 40) the shear term
vanishes (Phi -> 0) and the element is the Euler-Bernoulli one. For nodal loads the element is exact,
which the cantilever and simply-supported tests use.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

DOF_PER_NODE = 6
UX, UY, UZ, RX, RY, RZ = range(6)


@dataclass(frozen=True)
class Section:
    """Annular cross-section of one element (solid when inner_diameter_m = 0)."""

    outer_diameter_m: float
    inner_diameter_m: float = 0.0

    @property
    def area_m2(self) -> float:
        return np.pi / 4 * (self.outer_diameter_m ** 2 - self.inner_diameter_m ** 2)

    @property
    def second_moment_m4(self) -> float:
        """I = pi/64 (d_o^4 - d_i^4) [m^4]."""
        return np.pi / 64 * (self.outer_diameter_m ** 4 - self.inner_diameter_m ** 4)

    @property
    def polar_moment_m4(self) -> float:
        """J = 2 I for a circular section [m^4]."""
        return 2 * self.second_moment_m4

    def shear_coefficient(self, poisson: float) -> float:
        """Cowper's shear coefficient of a hollow circle (solid: 6(1+nu)/(7+6nu)) [-]."""
        m = self.inner_diameter_m / self.outer_diameter_m
        c = (1 + m ** 2) ** 2
        return 6 * (1 + poisson) * c / ((7 + 6 * poisson) * c + (20 + 12 * poisson) * m ** 2)


def element_stiffness(length_m: float, section: Section, youngs_modulus_Pa: float, poisson: float) -> np.ndarray:
    """12 x 12 stiffness of a Timoshenko beam element along z (Przemieniecki 1968, §5.6).

    Bending planes x-z (u_x, phi_y with du_x/dz = phi_y) and y-z (u_y, phi_x with du_y/dz = -phi_x);
    Phi = 12 E I / (kappa G A L^2); axial E A / L; torsion G J / L.
    """
    L, E = length_m, youngs_modulus_Pa
    G = E / (2 * (1 + poisson))
    A, I, J = section.area_m2, section.second_moment_m4, section.polar_moment_m4
    phi = 12 * E * I / (section.shear_coefficient(poisson) * G * A * L ** 2)
    c = E * I / ((1 + phi) * L ** 3)
    kb = c * np.array([[12, 6 * L, -12, 6 * L],
                       [6 * L, (4 + phi) * L ** 2, -6 * L, (2 - phi) * L ** 2],
                       [-12, -6 * L, 12, -6 * L],
                       [6 * L, (2 - phi) * L ** 2, -6 * L, (4 + phi) * L ** 2]])
    k = np.zeros((12, 12))
    # x-z plane: (ux_i, ry_i, ux_j, ry_j)
    idx = [UX, RY, 6 + UX, 6 + RY]
    k[np.ix_(idx, idx)] += kb
    # y-z plane: (uy_i, -rx_i, uy_j, -rx_j)
    idx = [UY, RX, 6 + UY, 6 + RX]
    s = np.array([1, -1, 1, -1])
    k[np.ix_(idx, idx)] += kb * np.outer(s, s)
    ka = E * A / L
    kt = G * J / L
    for d, kk in ((UZ, ka), (RZ, kt)):
        k[d, d] += kk
        k[6 + d, 6 + d] += kk
        k[d, 6 + d] -= kk
        k[6 + d, d] -= kk
    return k


@dataclass
class BeamBody:
    """A straight body of beam elements on the z axis.

    Attributes
    ----------
    name
        "spindle", "nut" (test nut) or "counternut".
    node_z_m
        Node coordinates in the body's own frame [m] (spindle: spindle frame; nuts: origin at the
        nut's axial centre).
    sections
        One :class:`Section` per element.
    first_dof
        Global index of the body's first DOF.
    """

    name: str
    node_z_m: np.ndarray
    sections: list[Section]
    first_dof: int = 0

    @property
    def n_nodes(self) -> int:
        return len(self.node_z_m)

    @property
    def n_dofs(self) -> int:
        return DOF_PER_NODE * self.n_nodes

    @property
    def element_length_m(self) -> np.ndarray:
        return np.diff(self.node_z_m)

    @property
    def element_centre_m(self) -> np.ndarray:
        return 0.5 * (self.node_z_m[1:] + self.node_z_m[:-1])

    @functools.cached_property
    def element_area_m2(self) -> np.ndarray:
        """Cross-section area of every element [m^2] (the sections do not change: computed once)."""
        return np.array([s.area_m2 for s in self.sections])

    def dof(self, node: int | np.ndarray, component: int) -> int | np.ndarray:
        return self.first_dof + DOF_PER_NODE * np.asarray(node) + component

    def locate(self, z_m):
        """Element index and linear weight w of coordinates z (clipped to the body)."""
        z = np.asarray(z_m, float)
        e = np.clip(np.searchsorted(self.node_z_m, z, side="right") - 1, 0, self.n_nodes - 2)
        w = (z - self.node_z_m[e]) / (self.node_z_m[e + 1] - self.node_z_m[e])
        return e, np.clip(w, 0.0, 1.0)

    def stiffness_triplets(self, youngs_modulus_Pa: float, poisson: float):
        """COO rows, cols, values of the assembled body stiffness (global DOF numbers)."""
        rows, cols, vals = [], [], []
        L = self.element_length_m
        for e, sec in enumerate(self.sections):
            k = element_stiffness(L[e], sec, youngs_modulus_Pa, poisson)
            d = self.first_dof + DOF_PER_NODE * e + np.arange(12)
            rows.append(np.repeat(d, 12))
            cols.append(np.tile(d, 12))
            vals.append(k.ravel())
        return np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)


def assemble(bodies, n_dofs: int, youngs_modulus_Pa: float, poisson: float, extra=()) -> sp.csr_matrix:
    """Sparse global stiffness of all bodies plus extra (rows, cols, vals) triplets."""
    parts = [b.stiffness_triplets(youngs_modulus_Pa, poisson) for b in bodies] + list(extra)
    r = np.concatenate([p[0] for p in parts])
    c = np.concatenate([p[1] for p in parts])
    v = np.concatenate([p[2] for p in parts])
    return sp.coo_matrix((v, (r, c)), shape=(n_dofs, n_dofs)).tocsr()


def spring_triplets(dof_a: int, dof_b: int, stiffness: float):
    """Two-node spring k (u_a - u_b)^2 / 2 as COO triplets."""
    return (np.array([dof_a, dof_b, dof_a, dof_b]), np.array([dof_a, dof_b, dof_b, dof_a]),
            np.array([stiffness, stiffness, -stiffness, -stiffness]))


def thermal_load_vector(body: BeamBody, element_temperature_K, youngs_modulus_Pa: float,
                        expansion_1_K: float, n_dofs: int, reference_K: float = 293.15) -> np.ndarray:
    """Thermic Load Substitutes on the axial DOFs (thesis Eq. 55-57).

    Each element carries the thermal force F_T = E alpha_T A (T_e - T_ref) (Eq. 56; the model passes
    T_ref = the rig's assembly temperature, 20 degC = the MTPlus standard temperature) as a pair of equal and opposite nodal forces that stretch it:
    -F_T at its first node, +F_T at its second. At a node the two adjacent elements give
    F_T,n-1 - F_T,n: this is Eq. 57 with TE = E alpha_T A. Applying the temperature change in
    increments (the columns of the Thermic Load array) and summing gives the same vector.
    """
    dT = np.asarray(element_temperature_K, float) - reference_K
    F = youngs_modulus_Pa * expansion_1_K * body.element_area_m2 * dT
    nodal = np.zeros(len(F) + 1)
    nodal[:-1] -= F
    nodal[1:] += F
    f = np.zeros(n_dofs)
    f[body.dof(0, UZ): body.dof(len(F), UZ) + 1: DOF_PER_NODE] = nodal
    return f
