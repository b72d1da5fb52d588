"""The linear structure of the mechanical model: beam bodies, supports, preload spacer, condensation
(thesis §2.3.1, Figs. 8, 9, §6.1).

Spindle, test nut and counter nut are Timoshenko beams (:mod:`.beams`); the spacer between the nuts is a
very stiff spring; the support nut is not in the model (§6.1). The structure is condensed (Schur
complement, sparse LU of the condensed part) onto the DOFs the balls touch.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg as spla
from scipy.linalg.lapack import dpbtrs

from ballscrew_rig.band_matrix import band_cholesky, upper_band

from . import beams
from .beams import DOF_PER_NODE, RX, RY, RZ, UX, UY, UZ, BeamBody, Section


@dataclass
class Structure:
    """Bodies, stiffness and supports of the drive (global DOFs: spindle first, then test nut, counter nut)."""

    spindle: BeamBody
    bodies: dict               # name -> BeamBody ("spindle", "nut", "counternut")
    n_dofs: int
    K_base: object             # sparse stiffness of the beams and the spacer's lateral and tilt springs
    free: np.ndarray           # (n_dofs,) bool: not held by a support
    spacer_stiffness_N_m: float
    spacer_dofs: tuple         # global u_z of the test nut's far face and the counter nut's near face


@dataclass
class CondensedCoupling:
    """X = K_CC^-1 K_CR (len(C) x len(R)) by its non-zero columns: only the retained DOFs next to
    condensed ones (the ends of the retained spindle range, 12 of the WZL rig's 256) couple with the
    condensed DOFs, so the products with X take 1/20 of the dense ones."""

    columns: np.ndarray        # (k,) the retained DOFs with a non-zero column
    values: np.ndarray         # (len(C), k) those columns of X
    n_retained: int

    def times(self, u_R: np.ndarray) -> np.ndarray:
        """X u_R (len(C),)."""
        return self.values @ u_R[self.columns]

    def transpose_times(self, f_C: np.ndarray) -> np.ndarray:
        """X^T f_C (len(R),)."""
        out = np.zeros(self.n_retained)
        out[self.columns] = self.values.T @ f_C
        return out


class CondensedFactor:
    """Factor of K_CC with ``solve(b)`` (1-D or 2-D b): the band Cholesky (``dpbtrf``) when K_CC is
    a band of half-bandwidth at most :data:`BAND_LIMIT` in its natural order (the condensed DOFs
    are the spindle's nodes outside the retained range, two beam chains: half-bandwidth 11 for the
    WZL rig, a solve 48 us against 115 us of SuperLU), else SuperLU's sparse LU."""

    BAND_LIMIT = 32

    def __init__(self, K_CC) -> None:
        band = upper_band(K_CC)
        self._band = self._lu = None
        if band.shape[0] - 1 <= self.BAND_LIMIT:
            try:
                self._band = band_cholesky(band)
            except np.linalg.LinAlgError:
                pass
        if self._band is None:
            self._lu = spla.splu(K_CC.tocsc())

    def solve(self, b: np.ndarray) -> np.ndarray:
        """K_CC^-1 b."""
        if self._lu is not None:
            return self._lu.solve(b)
        x, info = dpbtrs(self._band, b, lower=0)
        if info != 0:
            raise ValueError(f"dpbtrs: illegal value in argument {-info}")
        return x


@dataclass
class Condensation:
    """The structure condensed onto the retained DOFs ``R`` (the condensed ones ``C``)."""

    R: np.ndarray
    C: np.ndarray
    S: np.ndarray              # condensed stiffness K_RR - K_RC K_CC^-1 K_CR (dense)
    X: CondensedCoupling       # K_CC^-1 K_CR
    lu_CC: CondensedFactor


def _spindle_body(rig, element_length_m: float) -> tuple[BeamBody, tuple, float, float]:
    """The spindle beam (root diameter in the thread) with nodes at every section start and support,
    and the support positions [m]: the fixed bearing pair's two centres, its axial centre, the loose bearing."""
    sp = rig.spindle
    fixed = rig.bearing_dummies["fixed_bearing_dummy"]
    loose = rig.bearing_dummies["loose_bearing_dummy"]
    w = fixed.z_end_m - fixed.z_start_m
    fixed_bearing_z = (fixed.z_start_m + w / 4, fixed.z_end_m - w / 4)
    fixed_axial_z = 0.5 * (fixed.z_start_m + fixed.z_end_m)
    loose_bearing_z = 0.5 * (loose.z_start_m + loose.z_end_m)
    keys = [0.0, sp.length_m, *fixed_bearing_z, fixed_axial_z, loose_bearing_z]
    keys += [s.z_start_m for s in sp.sections]
    keys = np.unique(np.round(keys, 12))
    z = [keys[0]]
    for a, b in itertools.pairwise(keys):
        n = max(1, math.ceil((b - a) / element_length_m - 1e-9))
        z.extend(np.linspace(a, b, n + 1)[1:])
    z = np.array(z)
    sections = []
    for zc in 0.5 * (z[1:] + z[:-1]):
        s = next(s for s in sp.sections if s.z_start_m <= zc <= s.z_end_m)
        d = sp.thread.root_diameter_m if s.name == "thread" else s.outer_diameter_m
        sections.append(Section(d))
    return BeamBody("spindle", z, sections, 0), fixed_bearing_z, fixed_axial_z, loose_bearing_z


def _nut_body(name: str, nut, n_elements: int, first_dof: int) -> BeamBody:
    """A nut as an annulus beam in its own frame (origin at its axial centre), the flange at its side."""
    zl = np.linspace(-nut.length_m / 2, nut.length_m / 2, n_elements + 1)
    secs = []
    for zc in 0.5 * (zl[1:] + zl[:-1]):
        in_flange = (zc > nut.length_m / 2 - nut.flange_length_m) if nut.flange_side == "far" else \
            (zc < -nut.length_m / 2 + nut.flange_length_m)
        d_out = nut.flange_outer_diameter_m if in_flange else nut.outer_diameter_m
        secs.append(Section(d_out, nut.inner_diameter_m))
    return BeamBody(name, zl, secs, first_dof)


def _held_dofs(spindle: BeamBody, bodies: dict, supports: tuple) -> np.ndarray:
    """Global DOFs held by the supports: spindle u_x, u_y at both fixed bearing centres, u_z at the
    pair's centre, phi_z at the motor coupling (z = 0), u_x, u_y at the loose bearing; each nut's
    phi_z at its centre (anti-rotation by the socket and the table guides)."""
    fixed_bearing_z, fixed_axial_z, loose_bearing_z = supports

    def node(z: float) -> int:
        return int(np.argmin(np.abs(spindle.node_z_m - z)))

    fixed = [spindle.dof(node(fixed_bearing_z[0]), UX), spindle.dof(node(fixed_bearing_z[0]), UY),
             spindle.dof(node(fixed_bearing_z[1]), UX), spindle.dof(node(fixed_bearing_z[1]), UY),
             spindle.dof(node(fixed_axial_z), UZ), spindle.dof(0, RZ),
             spindle.dof(node(loose_bearing_z), UX), spindle.dof(node(loose_bearing_z), UY)]
    for name in ("nut", "counternut"):
        b = bodies[name]
        fixed.append(b.dof(int(np.argmin(np.abs(b.node_z_m))), RZ))
    return np.array(sorted(fixed))


def build_structure(rig, options, youngs_modulus_Pa: float, poisson_ratio: float) -> Structure:
    """Bodies, supports and the assembled stiffness; the spacer couples the facing nut ends laterally
    and in tilt here (both nuts sit in one socket), axially in the condensed stiffness."""
    spindle, *supports = _spindle_body(rig, options.spindle_element_length_m)
    bodies = [spindle]
    first = spindle.n_dofs
    for name, nut in (("nut", rig.nuts.test_nut), ("counternut", rig.nuts.counter_nut)):
        b = _nut_body(name, nut, options.nut_elements, first)
        first += b.n_dofs
        bodies.append(b)
    by_name = {b.name: b for b in bodies}
    tnb, cnb = by_name["nut"], by_name["counternut"]
    spacer_node = tnb.n_nodes - 1   # test nut far face <-> counter nut near face (node 0)
    k = rig.preload.spacer_stiffness_N_m
    tn = rig.nuts.test_nut
    r_sp = 0.25 * (tn.inner_diameter_m + tn.outer_diameter_m)
    extra = []
    for comp, kk in ((UX, k), (UY, k), (RX, k * r_sp ** 2 / 2), (RY, k * r_sp ** 2 / 2)):
        extra.append(beams.spring_triplets(tnb.dof(spacer_node, comp), cnb.dof(0, comp), kk))
    K = beams.assemble(bodies, first, youngs_modulus_Pa, poisson_ratio, extra)
    free = np.ones(first, bool)
    free[_held_dofs(spindle, by_name, tuple(supports))] = False
    return Structure(spindle, by_name, first, K, free, k, (tnb.dof(spacer_node, UZ), cnb.dof(0, UZ)))


def condense(structure: Structure, spindle_nodes: tuple[int, int]) -> Condensation:
    """Condense onto the nut bodies and the spindle nodes ``spindle_nodes[0] .. spindle_nodes[1]``."""
    s = structure.spindle
    retained = np.zeros(structure.n_dofs, bool)
    retained[s.first_dof + DOF_PER_NODE * spindle_nodes[0]: s.first_dof + DOF_PER_NODE * (spindle_nodes[1] + 1)] = True
    retained[s.n_dofs:] = True
    R = np.flatnonzero(retained & structure.free)
    C = np.flatnonzero(~retained & structure.free)
    K = structure.K_base
    K_CC = K[C][:, C].tocsc()
    K_CR = K[C][:, R].tocsc()
    lu = CondensedFactor(K_CC)
    nz = np.flatnonzero(np.diff(K_CR.indptr))
    X = np.zeros((len(C), len(R)))
    if len(nz):
        X[:, nz] = lu.solve(K_CR[:, nz].toarray())
    S = K[R][:, R].toarray() - K_CR.T @ X
    S = 0.5 * (S + S.T)
    return Condensation(R, C, S, CondensedCoupling(nz, np.ascontiguousarray(X[:, nz]), len(R)), lu)


def spindle_field(structure: Structure, cfg, u_R: np.ndarray, f_global: np.ndarray) -> np.ndarray:
    """All spindle nodal displacements (n_nodes, 6), recovered from the condensed solution.

    The condensed DOFs carry only thermal loads (no balls there): u_C = K_CC^-1 f_C - X u_R.
    """
    full = np.zeros(structure.n_dofs)
    full[cfg.R] = u_R
    full[cfg.C] = cfg.lu_CC.solve(f_global[cfg.C]) - cfg.X.times(u_R)
    return full[: structure.spindle.n_dofs].reshape(-1, DOF_PER_NODE)


def full_state(structure: Structure, cfg, u_R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nut DOFs and spindle field of a condensed state without thermal loads (for :func:`remap`)."""
    nut_range = np.arange(structure.spindle.n_dofs, structure.n_dofs)
    nut_R = np.searchsorted(cfg.R, nut_range)
    ok = (nut_R < len(cfg.R)) & (cfg.R[np.minimum(nut_R, len(cfg.R) - 1)] == nut_range)
    nut_dofs = np.zeros(nut_range.size)
    nut_dofs[ok] = u_R[nut_R[ok]]
    return nut_dofs, spindle_field(structure, cfg, u_R, np.zeros(structure.n_dofs)).ravel()


def remap(structure: Structure, cfg, nut_dofs: np.ndarray, spindle_dofs: np.ndarray) -> np.ndarray:
    """Start vector for a configuration from a full previous state (warm start)."""
    full = np.zeros(structure.n_dofs)
    full[: structure.spindle.n_dofs] = spindle_dofs
    full[structure.spindle.n_dofs:] = nut_dofs
    return full[cfg.R]


def global_to_retained(n_dofs: int, R: np.ndarray) -> np.ndarray:
    """Index of each global DOF in ``R`` (-1: not retained)."""
    g2r = -np.ones(n_dofs, int)
    g2r[R] = np.arange(len(R))
    return g2r
