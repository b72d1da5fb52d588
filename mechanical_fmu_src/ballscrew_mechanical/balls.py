"""Ball contacts by the Tuellmann / Jones approach for angular-contact ball bearings (thesis §2.3.1).

Every ball links a curvature centre of the screw groove and one of the nut groove; Q = K(alpha)
delta^(3/2) with the series Hertz constant of both contacts (:mod:`.hertz`), optionally with the ring
compliance in series (:mod:`.ring_compliance`). Vectorised over the balls.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import ball_kernel, hertz

SCREW, NUT = 0, 1
"""Column of the screw (ball-screw) and nut (ball-nut) contact in the per-contact arrays."""


@dataclass
class BallSet:
    """Geometry of a set of balls (arrays over balls; SI units).

    Every ball links two groove curvature centres, one fixed to the screw (inner) groove, one to the
    nut (outer) groove. Unloaded and without clearance their distance is A0 = (f_s + f_n - 1) D along
    the nominal contact normal n0 (Jones 1960; Harris & Kotzalas §7). When the bodies move, the
    centres move with their cross-sections; the new centre distance vector
    A = (A0 - c/2) n0 + Delta gives the contact deformation delta = |A| - A0 (> 0 compresses the
    ball), the loaded contact angle (the direction of A in the groove's normal plane) and,
    quasi-statically (no ball inertia), the same normal force Q on both contacts,
    Q = K(alpha) delta^(3/2). A ball with delta <= 0 carries nothing. The ball pushes the screw with
    -Q e and the nut with +Q e, e = A / |A|. With ring compliance, behind every ball the nut ring and
    the screw core give radially under the ball's radial load Q_r = Q e.e_r, a linear spring c_r in
    series with the Hertz contact: A = A0 n0 + Delta - c_r Q_r e_r, solved per ball for Q_r.

    Attributes
    ----------
    normal0
        (n, 3) nominal contact normal n0, from the nut (outer) curvature centre to the screw
        (inner) curvature centre; its component along ``axial_dir`` is + or - sin(alpha0).
    radial_dir, axial_dir
        (n, 3) unit vectors of the groove's normal plane: radial (away from the axis) and the
        axial direction of that plane (e_z cos(lambda) - e_t sin(lambda) for a helix).
    centre_screw, centre_nut
        (n, 3) positions of the curvature centres in the unloaded state [m].
    ball_diameter_m, pitch_diameter_m, conformity_screw, conformity_nut, helix_angle_rad
        Groove geometry (scalars).
    compliance_1_Pa
        (1 - nu1^2)/E1 + (1 - nu2^2)/E2 [1/Pa].
    clearance_m
        Diametral clearance (0 for a preloaded nut) [m].
    """

    normal0: np.ndarray
    radial_dir: np.ndarray
    axial_dir: np.ndarray
    centre_screw: np.ndarray
    centre_nut: np.ndarray
    ball_diameter_m: float
    pitch_diameter_m: float
    conformity_screw: float
    conformity_nut: float
    helix_angle_rad: float
    compliance_1_Pa: float
    clearance_m: float = 0.0
    centre_distance_scale: np.ndarray | float = 1.0
    """Per-ball factor on A0: 1 + alpha_T dT of the ball with radial thermal expansion, else 1."""
    ring_compliance_m_N: np.ndarray | float = 0.0
    """Per-ball radial compliance c_r of nut ring and screw core [m/N] (option ``ring_compliance``), else 0."""

    @property
    def n(self) -> int:
        return self.normal0.shape[0]

    def kernel_frame(self) -> ball_kernel.BallFrame:
        """The per-ball arrays as :func:`.ball_kernel.evaluate_ball_contacts` reads them (float64,
        contiguous), made again only when one of the attributes they come from was replaced (the
        equilibrium evaluates the balls several times per solve; ``centre_distance_scale`` is
        replaced once per solve)."""
        sources = (self.normal0, self.radial_dir, self.axial_dir, self.centre_distance_scale, self.ring_compliance_m_N)
        cached = self.__dict__.get("_frame")
        if cached is not None and all(a is b for a, b in zip(cached[0], sources)):
            return cached[1]
        per_ball = lambda x: np.ascontiguousarray(np.broadcast_to(np.asarray(x, dtype=float), (self.n,)))
        vectors = lambda x: np.ascontiguousarray(x, dtype=float)
        frame = ball_kernel.BallFrame(vectors(self.normal0), vectors(self.radial_dir), vectors(self.axial_dir),
                                      per_ball(self.centre_distance_scale), per_ball(self.ring_compliance_m_N))
        self.__dict__["_frame"] = (sources, frame)
        return frame

    @property
    def centre_distance0_m(self) -> float:
        """A0 = (f_s + f_n - 1) D [m]."""
        return (self.conformity_screw + self.conformity_nut - 1.0) * self.ball_diameter_m

    def contact_constants(self, contact_angle_rad):
        """Hertz geometry of both contacts and the series constant K(alpha) [N/m^1.5].

        The ellipticity of the screw and the nut contacts of all balls is solved in one call,
        started from the last call's (:func:`.hertz.ellipticity_exact`)."""
        eta = self.compliance_1_Pa
        sr_s, F_s = hertz.groove_curvatures(self.ball_diameter_m, self.pitch_diameter_m,
                                            self.conformity_screw, contact_angle_rad, True,
                                            self.helix_angle_rad)
        sr_n, F_n = hertz.groove_curvatures(self.ball_diameter_m, self.pitch_diameter_m,
                                            self.conformity_nut, contact_angle_rad, False,
                                            self.helix_angle_rad)
        n = np.size(sr_s)
        ks = getattr(self, "_k_start", None)
        if ks is not None and ks[0].shape != np.shape(sr_s):
            ks = None
        g = hertz.contact_geometry(np.concatenate([np.ravel(sr_s), np.ravel(sr_n)]),
                                   np.concatenate([np.ravel(F_s), np.ravel(F_n)]), eta,
                                   None if ks is None else np.concatenate(ks[:2]))
        g_s, g_n = (hertz.ContactGeometry(g.sum_rho_1_m[sl], g.ellipticity[sl], g.K[sl], g.E[sl], eta)
                    for sl in (slice(0, n), slice(n, 2 * n)))
        self._k_start = (g_s.ellipticity, g_n.ellipticity)
        return g_s, g_n, hertz.combined_stiffness(g_s.stiffness_N_m1_5, g_n.stiffness_N_m1_5)


@dataclass
class BallState:
    """Result of one evaluation of all balls (arrays over balls)."""

    deformation_m: np.ndarray      # delta = |A| - A0 (negative: lost contact)
    normal_force_N: np.ndarray     # Q
    contact_angle_rad: np.ndarray  # loaded contact angle alpha
    direction: np.ndarray          # (n, 3) e = A/|A|
    force_on_ball_pair: np.ndarray  # (n, 3) Q e: force on the nut = -force on the screw
    tangent: np.ndarray            # (n, 3, 3) d(Q e)/d(Delta)
    geometry_screw: hertz.ContactGeometry
    geometry_nut: hertz.ContactGeometry
    ring_deflection_m: np.ndarray | float = 0.0  # (n,) c_r Q_r: radial give of nut ring + screw core


def evaluate_balls(bs: BallSet, relative_displacement) -> BallState:
    """Normal forces, contact angles and tangent of every ball for given groove displacements.

    Compiled: :func:`.ball_kernel.evaluate_ball_contacts`, started from the last call's ellipticities.

    Parameters
    ----------
    bs
        Ball geometry.
    relative_displacement
        (n, 3) Delta = u_screw(centre_s) - u_nut(centre_n) [m]; its component along the groove
        (helix) direction does not load the ball: the curvature-centre locus of a groove is the
        helix (a circle in a bearing, Jones' torus), and a relative displacement along the groove
        direction t = e_a x e_r moves a centre along its own locus.

    Returns
    -------
    BallState
        With ring compliance (two passes: K at the angle of the rigid-ring geometry, then at the
        angle with the ring give), the contact angle is that of the second pass. The tangent
        d(Qe)/dDelta = Q'(delta) e e^T + Q/|A| (I - e e^T) - Q/|A| t t^T (the normal-plane
        projection) with Q' = 1.5 K delta^0.5; with the ring spring c_r in series
        T0 (I + c e_r e_r^T T0)^-1 by Sherman-Morrison. The slow change of K with the contact angle
        is left out of the tangent (it only slows the Newton iteration slightly; the residual is exact).
    """
    n = bs.n
    out = ball_kernel.BallContacts.empty(n)
    # the start values of the ellipticity: each pass's own of the last call (four arrays), or the
    # two of BallSet.contact_constants for both passes; none: Hamrock-Brewe (zeros)
    ks = getattr(bs, "_k_start", None)
    if ks is not None and np.shape(ks[0]) == (n,):
        out.first_pass_k[:] = ks[:2]
        out.ring_pass_k[:] = ks[2:] if len(ks) == 4 else ks
    ball_kernel.evaluate_ball_contacts(bs.kernel_frame(), ball_kernel.groove_constants(bs),
                                       np.ascontiguousarray(relative_displacement, dtype=float), out)
    g = out.geometry
    bs._k_start = (*out.first_pass_k, *out.ring_pass_k)     # rows of this call's own arrays (no one writes them)
    eta = bs.compliance_1_Pa
    g_s, g_n = (hertz.ContactGeometry(g[c, 0], g[c, 1], g[c, 2], g[c, 3], eta) for c in (SCREW, NUT))
    Q = out.normal_force_N
    return BallState(out.deformation_m, Q, out.contact_angle_rad, out.direction, Q[:, None] * out.direction,
                     out.tangent, g_s, g_n, out.ring_deflection_m)


@dataclass
class ContactCharacteristics:
    """Per ball and per contact (columns SCREW, NUT): the Hertz characteristics (thesis Fig. 33)."""

    normal_force_N: np.ndarray     # (n, 2)
    contact_angle_rad: np.ndarray  # (n, 2)
    semi_axis_a_m: np.ndarray      # (n, 2) across the rolling direction
    semi_axis_b_m: np.ndarray      # (n, 2) along the rolling direction
    max_pressure_Pa: np.ndarray    # (n, 2)
    ellipticity: np.ndarray        # (n, 2) a/b
    approach_m: np.ndarray         # (n, 2) Hertz approach of each contact


def contact_characteristics(state: BallState) -> ContactCharacteristics:
    """Semi-axes and maximum pressure of both contacts of every ball."""
    Q = state.normal_force_N
    two = lambda x, y: np.stack([x, y], axis=1)
    g_s, g_n = state.geometry_screw, state.geometry_nut
    both = hertz.ContactGeometry(two(g_s.sum_rho_1_m, g_n.sum_rho_1_m), two(g_s.ellipticity, g_n.ellipticity),
                                 two(g_s.K, g_n.K), two(g_s.E, g_n.E), g_s.compliance_1_Pa)
    a, b, p, d = hertz.contact_ellipse(both, Q[:, None])     # both contacts in one call (elementwise)
    return ContactCharacteristics(two(Q, Q), two(state.contact_angle_rad, state.contact_angle_rad), a, b, p,
                                  both.ellipticity, d)


def helical_ball_set(z_m, angle_rad, flank_sign, *, ball_diameter_m, pitch_diameter_m, conformity_screw,
                     conformity_nut, contact_angle_deg, helix_angle_rad, compliance_1_Pa) -> BallSet:
    """Balls of a ball screw at their helical positions.

    Parameters
    ----------
    z_m, angle_rad
        Axial coordinate and angle theta of each ball centre on the helix (z = z0 + P theta / 2pi).
    flank_sign
        +1 or -1 per ball: the flank that carries it. +1: the nut is pushed towards +z by the balls
        (n0 has a +axial component), -1 the opposite. The test nut and the counter nut of a spacer
        preloaded pair load opposite flanks.
    """
    th = np.asarray(angle_rad, float)
    z = np.asarray(z_m, float)
    s = np.asarray(flank_sign, float) * np.ones_like(z)
    lam = helix_angle_rad
    e_r = np.stack([np.cos(th), np.sin(th), np.zeros_like(th)], axis=1)
    e_t = np.stack([-np.sin(th), np.cos(th), np.zeros_like(th)], axis=1)
    e_z = np.tile([0.0, 0.0, 1.0], (len(th), 1))
    e_a = np.cos(lam) * e_z - np.sin(lam) * e_t
    a0 = np.deg2rad(contact_angle_deg)
    n0 = np.cos(a0) * e_r + (s * np.sin(a0))[:, None] * e_a
    D = ball_diameter_m
    centre_ball = 0.5 * pitch_diameter_m * e_r + z[:, None] * e_z
    c_s = centre_ball + (conformity_screw - 0.5) * D * n0
    c_n = centre_ball - (conformity_nut - 0.5) * D * n0
    return BallSet(n0, e_r, e_a, c_s, c_n, D, pitch_diameter_m, conformity_screw, conformity_nut, lam,
                   compliance_1_Pa)
