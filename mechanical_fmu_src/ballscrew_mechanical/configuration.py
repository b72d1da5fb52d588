"""Everything of the mechanical model that depends on the nut position (thesis §2.3.1, Figs. 8-10).

Every ball links a point of the spindle beam and a point of a nut beam (:mod:`.balls`, Tuellmann /
Jones): its relative groove displacement is a linear map of the 24 DOFs of the four nodes around it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from ballscrew_rig import UserInputError

from . import sensor
from .assembly import Condensation, Structure, global_to_retained
from .balls import helical_ball_set
from .beams import UZ
from .rigid_ring import rigid_body_operator
from .ring_compliance import ball_radial_compliance


@dataclass
class Configuration:
    """The condensed problem at one nut position, and the states solved on it (cached per position)."""

    nut_position_m: float
    balls: object
    ball_nut_index: np.ndarray
    ball_z: np.ndarray         # (n,) ball centre z in the spindle frame
    R: np.ndarray              # retained global DOFs
    C: np.ndarray
    S: np.ndarray              # condensed stiffness without the axial spacer spring (dense)
    S_spacer: np.ndarray       # with it
    X: object                  # K_CC^-1 K_CR (assembly.CondensedCoupling)
    lu_CC: object
    coef: np.ndarray           # (n, 3, 24) relative groove displacement operator (contiguous)
    idx: np.ndarray            # (n, 24) indices into R (int64, contiguous)
    T: np.ndarray | None       # rigid-body map q -> u_R (rigid_axial) or None
    spacer_tn: int             # R index of the test-nut spacer face u_z
    spacer_cn: int
    load_tn: int               # R index of the test-nut centre u_z (external load)
    disp_op: np.ndarray        # (len(R),) displacement output: thread at the test nut - test nut
    under_nut_op: np.ndarray   # (len(R),) spindle u_z under the test-nut centre - test nut
    touch_op: np.ndarray       # (len(R),) test-nut u_z at the sensor's touch point
    spacer_overlap_m: float = 0.0
    thermal_delta: np.ndarray | None = None   # (n, 3) radial thermal groove shift (option)
    u_cold: dict = field(default_factory=dict)   # initial temperature -> u_R
    sensor_cold: dict = field(default_factory=dict)   # initial temperature -> raw sensor reading
    u_warm: np.ndarray | None = None
    ball_elements: tuple[np.ndarray, np.ndarray] | None = None
    """(n,) element of the spindle under each ball's screw centre and of its nut under its nut
    centre (:func:`.thermal_loads.set_radial_expansion`; a function of the configuration only)."""
    band_layout: object | None = None
    """The band order of the retained DOFs (:func:`.banded_tangent.band_layout`; a function of the
    configuration only)."""


def ring_compliance_m_N(nut, thread, youngs_modulus_Pa: float, poisson_ratio: float) -> float:
    """Radial compliance of the nut ring and the (solid) screw core behind one ball of ``nut``
    [m/N] (:func:`.ring_compliance.ball_radial_compliance`): contact radii d_m/2 +- D/2 cos(alpha0),
    the nut body's outer radius (the flange is left out: it covers a quarter of the test nut and
    stiffens only that part), loaded length = turns x lead."""
    half = 0.5 * thread.ball_diameter_m * math.cos(math.radians(nut.contact_angle_deg))
    return ball_radial_compliance(balls=nut.balls, loaded_length_m=nut.turns * thread.lead_m,
                                  youngs_modulus_Pa=youngs_modulus_Pa, poisson_ratio=poisson_ratio,
                                  nut_contact_radius_m=0.5 * thread.nominal_diameter_m + half,
                                  nut_outer_radius_m=0.5 * nut.outer_diameter_m,
                                  screw_contact_radius_m=0.5 * thread.nominal_diameter_m - half)


def _ball_local_z(nut, lead_m: float) -> np.ndarray:
    """Ball centres of a nut in its own frame [m]: evenly along the helix, centred on the nut."""
    return -nut.turns * lead_m / 2 + (np.arange(nut.balls) + 0.5) * lead_m / nut.balls_per_turn


def check_position(rig, nut_position_m: float) -> None:
    """Refuse a test-nut centre z with the nut system (partly) off the thread."""
    tn, cn = rig.nuts.test_nut, rig.nuts.counter_nut
    thr = rig.spindle.section("thread")
    lo = nut_position_m - tn.length_m / 2
    hi = nut_position_m + cn.center_offset_m + cn.length_m / 2
    if not (math.isfinite(nut_position_m) and lo >= thr.z_start_m and hi <= thr.z_end_m):
        raise UserInputError(
            f"nut_position_m: value {nut_position_m!r}; allowed: test-nut centre z with the nut system on the "
            f"thread, {thr.z_start_m + tn.length_m / 2:.4f} .. "
            f"{thr.z_end_m - cn.center_offset_m - cn.length_m / 2:.4f} m")


def ball_set(rig, options, nut_position_m: float, *, compliance_1_Pa: float, youngs_modulus_Pa: float,
             poisson_ratio: float):
    """Both nuts' balls at their helical positions (test nut on the +z flank, counter nut on the -z
    flank): the ball set, each ball's nut index (0 test nut, 1 counter nut) and its centre z [m]."""
    thread, tn, cn = rig.spindle.thread, rig.nuts.test_nut, rig.nuts.counter_nut
    z_tn = nut_position_m + _ball_local_z(tn, thread.lead_m)
    z_cn = nut_position_m + cn.center_offset_m + _ball_local_z(cn, thread.lead_m)
    z = np.concatenate([z_tn, z_cn])
    theta = 2 * np.pi * z / thread.lead_m
    flank = np.concatenate([np.ones(len(z_tn)), -np.ones(len(z_cn))])
    conf = np.concatenate([np.full(len(z_tn), tn.groove_conformity), np.full(len(z_cn), cn.groove_conformity)])
    if not (np.allclose(conf, conf[0]) and tn.contact_angle_deg == cn.contact_angle_deg):
        raise UserInputError("nuts.*.groove_conformity / contact_angle_deg: test nut and counter nut differ; "
                             "allowed: the same value for both nuts")
    bs = helical_ball_set(z, theta, flank, ball_diameter_m=thread.ball_diameter_m,
                          pitch_diameter_m=thread.nominal_diameter_m,
                          conformity_screw=thread.groove_conformity, conformity_nut=conf[0],
                          contact_angle_deg=tn.contact_angle_deg,
                          helix_angle_rad=thread.helix_angle_rad, compliance_1_Pa=compliance_1_Pa)
    nut_index = np.concatenate([np.zeros(len(z_tn), int), np.ones(len(z_cn), int)])
    if options.ring_compliance:
        bs.ring_compliance_m_N = np.where(
            nut_index == 0, ring_compliance_m_N(tn, thread, youngs_modulus_Pa, poisson_ratio),
            ring_compliance_m_N(cn, thread, youngs_modulus_Pa, poisson_ratio))
    return bs, nut_index, z


def retained_spindle_nodes(structure: Structure, bs, nut_position_m: float) -> tuple[int, int]:
    """The spindle nodes kept in the condensed problem: the elements under the balls and the test-nut centre."""
    s = structure.spindle
    e_s, _ = s.locate(bs.centre_screw[:, 2])
    e_min = int(min(e_s.min(), s.locate([nut_position_m])[0][0]))
    e_max = int(max(e_s.max(), s.locate([nut_position_m])[0][0]))
    return e_min, e_max + 1


def _ball_operator(structure: Structure, bs, nut_index, nut_centre, g2r):
    """(coef (n, 3, 24), idx (n, 24)): each ball's relative groove displacement as coef @ u_R[idx],
    linear interpolation of the two neighbouring nodes of each body, rigid cross-section (u + phi x r)."""
    s = structure.spindle
    e_s, w_s = s.locate(bs.centre_screw[:, 2])
    n = bs.n
    arm_s = bs.centre_screw.copy()
    arm_s[:, 2] = 0.0
    arm_n = bs.centre_nut.copy()
    arm_n[:, 2] = 0.0
    Bs = rigid_body_operator(arm_s)   # (n, 3, 6)
    Bn = rigid_body_operator(arm_n)
    coef = np.zeros((n, 3, 24))
    gidx = np.zeros((n, 24), int)
    coef[:, :, 0:6] = (1 - w_s)[:, None, None] * Bs
    coef[:, :, 6:12] = w_s[:, None, None] * Bs
    gidx[:, 0:6] = s.dof(e_s, 0)[:, None] + np.arange(6)
    gidx[:, 6:12] = s.dof(e_s + 1, 0)[:, None] + np.arange(6)
    for k, name in enumerate(("nut", "counternut")):
        b = structure.bodies[name]
        sel = nut_index == k
        e_n, w_n = b.locate(bs.centre_nut[sel, 2] - nut_centre[sel])
        coef[sel, :, 12:18] = -(1 - w_n)[:, None, None] * Bn[sel]
        coef[sel, :, 18:24] = -w_n[:, None, None] * Bn[sel]
        gidx[sel, 12:18] = b.dof(e_n, 0)[:, None] + np.arange(6)
        gidx[sel, 18:24] = b.dof(e_n + 1, 0)[:, None] + np.arange(6)
    idx = g2r[gidx]
    coef[np.broadcast_to((idx < 0)[:, None, :], coef.shape)] = 0.0
    return coef, np.where(idx < 0, 0, idx)


def _with_spacer(S: np.ndarray, i_tn: int, i_cn: int, k: float) -> np.ndarray:
    """The condensed stiffness with the axial spacer spring of stiffness ``k`` between R indices i_tn, i_cn."""
    S_sp = S.copy()
    S_sp[i_tn, i_tn] += k
    S_sp[i_cn, i_cn] += k
    S_sp[i_tn, i_cn] -= k
    S_sp[i_cn, i_tn] -= k
    return S_sp


def _rigid_axial_map(structure: Structure, g2r, nR: int) -> np.ndarray:
    """q -> u_R of ``body_model: rigid_axial``: each nut moves as one body along z."""
    T = np.zeros((nR, 2))
    for k, name in enumerate(("nut", "counternut")):
        b = structure.bodies[name]
        T[g2r[b.dof(np.arange(b.n_nodes), UZ)], k] = 1.0
    return T


def build_configuration(rig, options, structure: Structure, nut_position_m: float, *, balls: tuple,
                        condensed: Condensation) -> Configuration:
    """The configuration at ``nut_position_m`` of the ball set ``balls`` = (ball set, nut index, ball
    z) on ``condensed`` (before its preload equilibrium)."""
    bs, nut_index, z_ball = balls
    g2r = global_to_retained(structure.n_dofs, condensed.R)
    nR = len(condensed.R)
    nut_centre = np.where(nut_index == 0, nut_position_m, nut_position_m + rig.nuts.counter_nut.center_offset_m)
    coef, idx = _ball_operator(structure, bs, nut_index, nut_centre, g2r)
    i_tn, i_cn = g2r[structure.spacer_dofs[0]], g2r[structure.spacer_dofs[1]]
    tnb = structure.bodies["nut"]
    load_tn = g2r[tnb.dof(int(np.argmin(np.abs(tnb.node_z_m))), UZ)]
    ops = sensor.output_operators(rig, structure, g2r, nut_position_m, load_tn)
    T = _rigid_axial_map(structure, g2r, nR) if options.body_model == "rigid_axial" else None
    return Configuration(
        nut_position_m=nut_position_m, balls=bs, ball_nut_index=nut_index, ball_z=z_ball, R=condensed.R,
        C=condensed.C, S=condensed.S, S_spacer=_with_spacer(condensed.S, i_tn, i_cn, structure.spacer_stiffness_N_m),
        X=condensed.X, lu_CC=condensed.lu_CC, coef=np.ascontiguousarray(coef, dtype=float),
        idx=np.ascontiguousarray(idx, dtype=np.int64), T=T, spacer_tn=i_tn, spacer_cn=i_cn, load_tn=load_tn, **ops)
