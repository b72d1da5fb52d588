"""Independent closed form of the spacer-preloaded double nut (oracle of the cold load curve and the
thermal preload change).

Model: each nut half is Z balls with equal mechanical loads (rigid ring: one ball's exact Jones geometry,
Hertz constant K(alpha) of the verified contact functions; optionally a Lame ring spring c_r in
series, hand formula here), the balls' load introduced uniformly over the half's ball zone of
length l = turns x lead. The spindle (root diameter), the nut bodies (bore, body and flange
diameters) and the spacer spring are bars in series between the two halves (1D, axial only; no
bending, torsion or shear lag).

Kinematics: rel(z) = u_screw(z) - u_nut(z) along the nut system. Half 1 (test nut, loaded when the
nut moves towards -z relative to the screw) has the axial approach a1 = mean_1(rel) + t, half 2 (the
counter nut, opposite flank) a2 = -mean_2(rel) + t, means over the ball zones, t the thermal offset
of the screw and nut curvature centres (below). rel'(z) = N_s/EA_s - N_n/EA_n + alpha (dT_s - dT_n)
with the bar forces N of the loads (external F at the test-nut centre towards -z, reacted at the
fixed bearing on the motor side; ball loads F1 = F + F2 and F2 spread over the zones), and rel jumps
by -N_n/k_spacer across the spacer. So a1 + a2 = I0 - [mean_2 - mean_1](R) with R = int rel', I0 the
interference frozen at assembly (F = 0, F1 = F2 = P, no thermal load), and F_h = F_hertz(a_h).
The test nut's reported displacement is rel(0) - rel_ref(0) = a1 + [R(0) - mean_1(R)] - (same at
the reference), plus the spindle's twist under the torque F p / (2 pi) (power balance of a
frictionless screw) from the motor coupling to the nut, which moves the helix under the nut.
The part of any relative shift along the helix (groove) direction moves the curvature centres along
their own locus and loads no ball: an axial shift x counts as x cos(lambda) in the groove's normal
plane.

Thermal terms (uniform dT_s spindle, dT_n nuts and spacer, from the assembly temperature):
- axial: the nut chain grows by alpha dT_n, the spindle by alpha dT_s per length: [mean_2 -
  mean_1] of alpha (dT_s - dT_n) z is alpha (dT_s - dT_n) L_c, L_c = the distance of the two zone
  centres (the counter nut's centre offset); and each half's curvature centres sit e_s = (f_s - 1/2)
  D sin(alpha0) and e_n = (f_n - 1/2) D sin(alpha0) axially from the ball centre, so each approach
  gains t = alpha (dT_s e_s + dT_n e_n);
- along each ball zone the thermal strain mismatch alpha (dT_s - dT_n) makes the balls' approaches
  differ linearly about the half's mean (the half's force is summed ball by ball);
- radial (option): the screw's curvature centre (radius r_cs) moves out by alpha dT_s r_cs, the
  nut's (r_cn) by alpha dT_n r_cn: a radial interference alpha (dT_s r_cs - dT_n r_cn) along e_r;
  the ball (and A0 with it) grows by alpha (dT_s + dT_n)/2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ballscrew_mechanical.balls import helical_ball_set
from ballscrew_mechanical.hertz import reduced_compliance


def lame_ball_compliance(rig, nut) -> float:
    """Hand Lame formulas: nut ring u = p a/E ((b^2+a^2)/(b^2-a^2) + nu) under internal pressure, solid
    screw u = p c (1 - nu)/E under external pressure, p = Z Q_r / (2 pi r L) -> c_r = u / Q_r [m/N]."""
    th, E, nu = rig.spindle.thread, rig.steel.youngs_modulus_Pa, rig.steel.poisson_ratio
    h = 0.5 * th.ball_diameter_m * math.cos(math.radians(nut.contact_angle_deg))
    a, b, c = 0.5 * th.nominal_diameter_m + h, 0.5 * nut.outer_diameter_m, 0.5 * th.nominal_diameter_m - h
    L = nut.turns * th.lead_m
    u_nut = (nut.balls / (2 * math.pi * a * L)) * a / E * ((b * b + a * a) / (b * b - a * a) + nu)
    u_screw = (nut.balls / (2 * math.pi * c * L)) * c * (1 - nu) / E
    return u_nut + u_screw


@dataclass
class Thermal:
    dT_spindle: float = 0.0
    dT_nut: float = 0.0
    radial: bool = False


class DoubleNut:
    def __init__(self, rig, ring: bool, thermal: Thermal | None = None, n_grid: int = 40001):
        self.rig = rig
        self.thermal = thermal or Thermal()
        th, nut, cn = rig.spindle.thread, rig.nuts.test_nut, rig.nuts.counter_nut
        self.Z = nut.balls
        z_balls = (np.arange(nut.balls) + 0.5) * th.lead_m / nut.balls_per_turn
        t_ = thermal or Thermal()
        self.g = rig.steel.thermal_expansion_1_K * (t_.dT_spindle - t_.dT_nut) * (z_balls - z_balls.mean())
        self.alpha = rig.steel.thermal_expansion_1_K
        self.c_ring = lame_ball_compliance(rig, nut) if ring else 0.0
        self.bs = helical_ball_set(np.array([0.0]), np.array([0.0]), 1.0, ball_diameter_m=th.ball_diameter_m,
                                   pitch_diameter_m=th.nominal_diameter_m, conformity_screw=th.groove_conformity,
                                   conformity_nut=nut.groove_conformity, contact_angle_deg=nut.contact_angle_deg,
                                   helix_angle_rad=th.helix_angle_rad,
                                   compliance_1_Pa=reduced_compliance(rig.steel.youngs_modulus_Pa,
                                                                      rig.steel.poisson_ratio))
        self.A0 = (th.groove_conformity + nut.groove_conformity - 1) * th.ball_diameter_m
        s0 = math.sin(math.radians(nut.contact_angle_deg))
        t = self.thermal
        a = self.alpha
        self.t_off = a * (t.dT_spindle * (th.groove_conformity - 0.5) + t.dT_nut * (nut.groove_conformity - 0.5)) \
            * th.ball_diameter_m * s0
        if t.radial:
            r_cs = math.hypot(*self.bs.centre_screw[0, :2])
            r_cn = math.hypot(*self.bs.centre_nut[0, :2])
            self.radial_shift = a * (t.dT_spindle * r_cs - t.dT_nut * r_cn)
            self.scale = 1 + a * 0.5 * (t.dT_spindle + t.dT_nut)
        else:
            self.radial_shift, self.scale = 0.0, 1.0
        # bars along z (test-nut centre = 0)
        E = rig.steel.youngs_modulus_Pa
        self.l = nut.turns * th.lead_m
        self.Lc = cn.center_offset_m
        self.z = np.linspace(-nut.length_m / 2, cn.center_offset_m + cn.length_m / 2, n_grid)
        z = self.z
        area = lambda d_out, d_in=0.0: math.pi / 4 * (d_out ** 2 - d_in ** 2)  # noqa: E731
        self.EA_s = E * area(th.root_diameter_m)
        in_tn = z <= nut.length_m / 2
        in_cn = z >= cn.center_offset_m - cn.length_m / 2
        flange = in_tn & (z > nut.length_m / 2 - nut.flange_length_m)
        EA_n = np.full(z.shape, np.inf)
        EA_n[in_tn] = E * area(nut.outer_diameter_m, nut.inner_diameter_m)
        EA_n[flange] = E * area(nut.flange_outer_diameter_m, nut.inner_diameter_m)
        EA_n[in_cn] = E * area(cn.outer_diameter_m, cn.inner_diameter_m)
        self.EA_n = EA_n
        self.k_spacer = rig.preload.spacer_stiffness_N_m
        self.z_spacer = nut.length_m / 2
        self.zone1 = np.abs(z) <= self.l / 2
        self.zone2 = np.abs(z - cn.center_offset_m) <= self.l / 2
        self.i0 = int(np.argmin(np.abs(z)))
        P = rig.preload.force_N
        cold = DoubleNut.__new__(DoubleNut)
        cold.__dict__.update(self.__dict__)
        cold.t_off, cold.radial_shift, cold.scale, cold.g = 0.0, 0.0, 1.0, np.zeros(self.Z)
        self.a_ref = cold.approach(P)
        R = self._R(0.0, P, P)
        self.I0 = 2 * self.a_ref + (R[self.zone2].mean() - R[self.zone1].mean())
        self.centre_ref = R[self.i0] - R[self.zone1].mean()

    # ---------------------------------------------------------------- one half: Z balls, Jones geometry
    def _balls(self, axial_m, w_m):
        """Q, A, |A| of the half's balls (arrays over balls) in one ball's frame (all balls alike)."""
        bs = self.bs
        # the axial shift's part along the helix moves the centres along the groove (no load): only
        # axial_m cos(lambda) along the normal plane's axial direction e_a counts
        e_a, e_r = bs.axial_dir[0], bs.radial_dir[0]
        A = self.A0 * bs.normal0[0] + (self.radial_shift - w_m)[:, None] * e_r + (axial_m * e_a[2])[:, None] * e_a
        L = np.linalg.norm(A, axis=1)
        alpha = np.arctan2(np.abs(A @ e_a), A @ e_r)
        *_, K = bs.contact_constants(alpha)
        Q = K * np.maximum(L - self.A0 * self.scale, 0.0) ** 1.5
        return Q, A, L

    def half_force(self, approach_m: float) -> float:
        """Axial force of the half's Z balls at a mean axial approach (including the thermal offset)
        [N]. Ball i sees approach + g_i: the thermal strain mismatch alpha (dT_s - dT_n) along the
        ball zone (g_i = alpha (dT_s - dT_n)(z_i - z_mean), zero when cold); with the ring spring its
        radial give w_i = c_r Q_i e_i.e_r by fixed-point iteration (contraction c_r dQ/ddelta ~ 0.1)."""
        axial = approach_m + self.g
        w = np.zeros(self.Z)
        if self.c_ring > 0:
            for _ in range(60):
                Q, A, L = self._balls(axial, w)
                w_new = self.c_ring * Q * (A @ self.bs.radial_dir[0]) / L
                if np.max(np.abs(w_new - w)) < 1e-16:
                    w = w_new
                    break
                w = w_new
        Q, A, L = self._balls(axial, w)
        return float(np.sum(Q * A[:, 2] / L))

    def approach(self, force_N: float) -> float:
        return brentq(lambda a: self.half_force(a) - force_N, -2e-5, 1e-4, xtol=1e-16, rtol=1e-13)

    # ---------------------------------------------------------------- bars
    def _R(self, F, F1, F2) -> np.ndarray:
        z, l = self.z, self.l
        s1 = np.clip(z + l / 2, 0, l) / l
        s2 = np.clip(z - (self.Lc - l / 2), 0, l) / l
        N_n = -F1 * s1 + F * (z > 0) + F2 * s2
        N_s = -(F - F1 * s1 + F2 * s2)
        d = N_s / self.EA_s - np.where(np.isfinite(self.EA_n), N_n / self.EA_n, 0.0)
        R = np.concatenate([[0.0], np.cumsum(0.5 * (d[1:] + d[:-1]) * np.diff(z))])
        jump = -N_n[np.argmin(np.abs(z - self.z_spacer))] / self.k_spacer
        return R + np.where(z > self.z_spacer, jump, 0.0)

    def spindle_torsion_displacement(self, F: float, nut_position_m: float) -> float:
        """Axial shift of the nut along the helix from the spindle's twist [m].

        A frictionless screw carries the torque T = F p / (2 pi) (power balance) from the nut to
        its torsional support, the motor coupling at z = 0; the twist phi = T int dz / (G J) at the
        nut moves the helix under the (rotation-held) nut system by phi p / (2 pi)."""
        sp, th = self.rig.spindle, self.rig.spindle.thread
        G = self.rig.steel.youngs_modulus_Pa / (2 * (1 + self.rig.steel.poisson_ratio))
        flex = 0.0
        for sec in sp.sections:
            d = th.root_diameter_m if sec.name == "thread" else sec.outer_diameter_m
            length = max(0.0, min(sec.z_end_m, nut_position_m) - sec.z_start_m)
            flex += length / (G * math.pi * d ** 4 / 32)
        lead_2pi = th.lead_m / (2 * math.pi)
        return F * lead_2pi ** 2 * flex

    def solve(self, F: float) -> tuple[float, float]:
        """(preload = counter-nut force F2 [N], test-nut displacement [m]) at the external load F
        (nut at the middle of the travel; the displacement includes the spindle's twist)."""
        th_axial = self.alpha * (self.thermal.dT_spindle - self.thermal.dT_nut) * self.Lc

        def residual(F2):
            R = self._R(F, F + F2, F2)
            a1, a2 = self.approach(F + F2), self.approach(F2)
            return (a1 - self.t_off) + (a2 - self.t_off) + (R[self.zone2].mean() - R[self.zone1].mean()) \
                + th_axial - self.I0

        P = self.rig.preload.force_N
        F2 = brentq(residual, 1e-3 * P, 3 * P, xtol=1e-9)
        R = self._R(F, F + F2, F2)
        tr = self.rig.spindle.travel_region
        disp = (self.approach(F + F2) - self.t_off + R[self.i0] - R[self.zone1].mean()) \
            - (self.a_ref + self.centre_ref) + self.spindle_torsion_displacement(F, 0.5 * (tr.z_start_m + tr.z_end_m))
        return F2, disp
