"""The mechanical model of the ball-screw drive (thesis §2.3.1, Figs. 8-10, §6.1, §6.4.1).

Spindle, test nut and counter nut are Timoshenko beams (:mod:`.beams`); every ball links a point of
the spindle beam and a point of a nut beam (:mod:`.balls`, Tuellmann / Jones); the spacer between
test nut and counter nut is a very stiff spring that carries the preload; the support nut is not in
the mechanical model (§6.1). The spindle is held axially and radially at the fixed bearing (the pair
of ZKLF bearings: radially at both bearing centres, axially at the pair's centre), in torsion at the
motor coupling (z = 0), and radially at the loose bearing. The nuts are held against rotation about
the axis (anti-rotation by the socket and the table guides); everything else of the nuts is carried
by the balls.

The linear beam structure is condensed (Schur complement, sparse LU of the condensed part) onto the
DOFs the balls touch: the nut bodies and the spindle nodes under the nut system. The Newton iteration
then works on a small dense system, with all balls evaluated at once.

Sign conventions: z from the motor-side spindle end. A positive ``axial_load_N`` pushes the test nut
towards the motor (-z): it loads the test nut's balls and unloads the counter nut's. The reported
``displacement_m`` is positive when the test nut moves towards the motor relative to the screw
thread next to it (the thread point at the nut centre: spindle u_z - P phi_z / 2 pi), zero at the
cold, preloaded, unloaded state: what a sensor riding the thread at the nut reads, and the thesis'
comparison quantity (§3.2, §6.5). The spindle is held in torsion only at the motor coupling, so
under load it winds up between coupling and nut and the nut follows the thread;
``spindle_windup_m`` is that part (test nut relative to the spindle point under it, minus
``displacement_m``). ``sensor_displacement_m`` is what the rig's displacement sensor reads (rig
section ``displacement_sensor``, :meth:`sensor_reading`), in the same sign convention and zeroed at
the same state.

Temperatures: every element has the temperature mapped from the coupling nodes (thesis §6.3);
thermal strain is alpha (T - T_assembly), T_assembly the rig's ``assembly_temperature_degC`` at which
its dimensions and preload hold (MTPlus: its standard temperature 20 degC, §6.4.1). The cold
reference state (displacement and sensor reading zero) is the preloaded, unloaded rig at the
uniform ``initial_temperature_K``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from ballscrew_rig import UserInputError
from ballscrew_rig.friction_curve import FrictionCurve, friction_curve_speeds_rad_s, torque_on_curve_Nm

from . import beams, friction, mapping
from .balls import SCREW, ContactCharacteristics, contact_characteristics, evaluate_balls, helical_ball_set
from .beams import DOF_PER_NODE, RX, RY, RZ, UX, UY, UZ, BeamBody, Section
from .equilibrium import ConvergenceError, LoadStep, SolverCounts, TangentFactor, solve_equilibrium
from .hertz import reduced_compliance
from .options import MechanicalOptions
from .ring_compliance import ball_radial_compliance
from .rigid_ring import rigid_body_operator

COMPONENTS = ("spindle", "nut", "counternut")


@dataclass
class BallResults:
    """Per-ball arrays (balls ordered test nut first, then counter nut, each along +z).

    The contact characteristics have shape (n_balls, 2): column 0 (``SCREW``) is the ball-screw
    contact, column 1 (``NUT``) the ball-nut contact. Normal force and contact angle are the same for
    both contacts (ball equilibrium without inertia, Jones).
    """

    normal_force_N: np.ndarray
    contact_angle_rad: np.ndarray
    max_pressure_Pa: np.ndarray
    semi_axis_a_m: np.ndarray
    semi_axis_b_m: np.ndarray
    axial_position_m: np.ndarray   # (n,) ball centre z in the spindle frame
    angle_rad: np.ndarray          # (n,) helix angle theta of the ball
    nut_index: np.ndarray          # (n,) 0 test nut, 1 counter nut
    deformation_m: np.ndarray      # (n,) delta = |A| - A0 (negative: lost contact)
    ellipticity: np.ndarray        # (n, 2)

    @property
    def n(self) -> int:
        return len(self.axial_position_m)

    @property
    def in_contact(self) -> np.ndarray:
        return self.normal_force_N[:, SCREW] > 0


@dataclass
class MechanicalResult:
    """Result of :meth:`MechanicalModel.solve` (SI units)."""

    displacement_m: float
    preload_force_N: float
    nut_friction_torque_Nm: float
    sensor_displacement_m: float
    spindle_windup_m: float            # displacement of the test nut relative to the spindle under it minus
                                       # displacement_m: the thread's axial shift by the spindle's twist
    nut_friction_curve_Nm: np.ndarray  # (K,) at friction_curve_speeds_rad_s(rig)
    friction_components: dict
    balls: BallResults
    iterations: int
    residual_N: float
    axial_load_N: float
    nut_position_m: float
    spindle_speed_rad_s: float
    job: str
    load_steps: int
    element_temperatures_K: dict
    spindle_node_z_m: np.ndarray
    spindle_displacement_m: np.ndarray  # (n_nodes, 6)
    step_history: list = field(default_factory=list)  # (load_N, displacement_m, preload_N) per step


@dataclass
class _Configuration:
    """Everything that depends on the nut position (cached per position)."""

    nut_position_m: float
    balls: object
    ball_nut_index: np.ndarray
    R: np.ndarray              # retained global DOFs
    S: np.ndarray              # condensed stiffness without the axial spacer spring (dense)
    S_spacer: np.ndarray       # with it
    X: np.ndarray              # K_CC^-1 K_CR (dense, len(C) x len(R))
    C: np.ndarray
    lu_CC: object
    coef: np.ndarray           # (n, 3, 24) relative groove displacement operator
    idx: np.ndarray            # (n, 24) indices into R
    flat_idx: np.ndarray       # (n, 24*24) indices into the flattened R x R tangent
    T: np.ndarray | None       # rigid-body map q -> u_R (rigid_axial) or None
    disp_op: np.ndarray        # (len(R),) displacement output operator: thread at the test nut - test nut
    spacer_tn: int             # R index of the test-nut spacer face u_z
    spacer_cn: int
    load_tn: int               # R index of the test-nut centre u_z (external load)
    spacer_overlap_m: float = 0.0
    thermal_delta: np.ndarray | None = None   # (n, 3) radial thermal groove shift (option)
    u_cold: dict = field(default_factory=dict)   # initial temperature -> u_R
    sensor_cold: dict = field(default_factory=dict)   # initial temperature -> raw sensor reading
    u_warm: np.ndarray | None = None
    touch_op: np.ndarray | None = None          # (len(R),) test-nut u_z at the sensor's touch point
    under_nut_op: np.ndarray | None = None      # (len(R),) spindle u_z under the test-nut centre - test nut


class MechanicalModel:
    """Beam finite elements of spindle and nuts, every ball a Hertzian contact, preload spacer.

    Parameters
    ----------
    rig
        The shared rig (``ballscrew_rig.Rig``).
    options
        :class:`MechanicalOptions` (defaults if None).
    coupling_nodes
        Coupling nodes per component, ``{"spindle", "nut", "counternut"} -> (N, 2)`` arrays of (z, r)
        [m] (spindle frame for the spindle; own frame, origin at the axial centre, for the nuts), in
        the order of the thermal model's ``coupling_temperatures()``. Needed only when temperatures
        are passed to :meth:`solve`.
    """

    def __init__(self, rig, options: MechanicalOptions | None = None, coupling_nodes: dict | None = None):
        self.rig = rig
        self.options = options if options is not None else MechanicalOptions()
        if not isinstance(self.options, MechanicalOptions):
            raise UserInputError(f"options: value of type {type(self.options).__name__}; allowed: MechanicalOptions")
        steel = rig.steel
        self.E, self.nu, self.alpha_T = steel.youngs_modulus_Pa, steel.poisson_ratio, steel.thermal_expansion_1_K
        self.assembly_temperature_K = rig.assembly_temperature_K
        self.curve_speeds_rad_s = friction_curve_speeds_rad_s(rig)
        self._measured_curve = FrictionCurve.measured(rig).torques_Nm
        self._friction_reference: dict = {}
        self.thread = rig.spindle.thread
        self.thread_shift_per_rad_m = self.thread.lead_m / (2 * math.pi)
        self.tn, self.cn = rig.nuts.test_nut, rig.nuts.counter_nut
        self._build_bodies()
        self._build_constraints()
        self.coupling_nodes = self._check_coupling_nodes(coupling_nodes)
        self._mapping_cache: dict = {}
        self._configs: dict = {}
        self._condensed: dict = {}
        self._last_state: tuple | None = None
        self.solver_counts = SolverCounts()
        """Work of the equilibrium iterations since the model was built (diagnostics only)."""

    # ------------------------------------------------------------------ geometry and structure
    def _build_bodies(self) -> None:
        rig, o = self.rig, self.options
        sp = rig.spindle
        fixed = rig.bearing_dummies["fixed_bearing_dummy"]
        loose = rig.bearing_dummies["loose_bearing_dummy"]
        w = fixed.z_end_m - fixed.z_start_m
        self.fixed_bearing_z = (fixed.z_start_m + w / 4, fixed.z_end_m - w / 4)
        self.fixed_axial_z = 0.5 * (fixed.z_start_m + fixed.z_end_m)
        self.loose_bearing_z = 0.5 * (loose.z_start_m + loose.z_end_m)
        keys = [0.0, sp.length_m, *self.fixed_bearing_z, self.fixed_axial_z, self.loose_bearing_z]
        keys += [s.z_start_m for s in sp.sections]
        keys = np.unique(np.round(keys, 12))
        z = [keys[0]]
        for a, b in zip(keys[:-1], keys[1:]):
            n = max(1, int(math.ceil((b - a) / o.spindle_element_length_m - 1e-9)))
            z.extend(np.linspace(a, b, n + 1)[1:])
        z = np.array(z)
        sections = []
        for zc in 0.5 * (z[1:] + z[:-1]):
            s = next(s for s in sp.sections if s.z_start_m <= zc <= s.z_end_m)
            d = self.thread.root_diameter_m if s.name == "thread" else s.outer_diameter_m
            sections.append(Section(d))
        self.spindle = BeamBody("spindle", z, sections, 0)
        bodies = [self.spindle]
        first = self.spindle.n_dofs
        for name, nut in (("nut", self.tn), ("counternut", self.cn)):
            zl = np.linspace(-nut.length_m / 2, nut.length_m / 2, o.nut_elements + 1)
            secs = []
            for zc in 0.5 * (zl[1:] + zl[:-1]):
                in_flange = (zc > nut.length_m / 2 - nut.flange_length_m) if nut.flange_side == "far" else \
                    (zc < -nut.length_m / 2 + nut.flange_length_m)
                d_out = nut.flange_outer_diameter_m if in_flange else nut.outer_diameter_m
                secs.append(Section(d_out, nut.inner_diameter_m))
            b = BeamBody(name, zl, secs, first)
            first += b.n_dofs
            bodies.append(b)
        self.bodies = {b.name: b for b in bodies}
        self.n_dofs = first
        # spacer: test nut far face <-> counter nut near face
        tnb, cnb = self.bodies["nut"], self.bodies["counternut"]
        self.spacer_nodes = (tnb.n_nodes - 1, 0)
        k = rig.preload.spacer_stiffness_N_m
        r_sp = 0.25 * (self.tn.inner_diameter_m + self.tn.outer_diameter_m)
        extra = []
        for comp, kk in ((UX, k), (UY, k), (RX, k * r_sp ** 2 / 2), (RY, k * r_sp ** 2 / 2)):
            extra.append(beams.spring_triplets(tnb.dof(self.spacer_nodes[0], comp), cnb.dof(0, comp), kk))
        self.K_base = beams.assemble(bodies, self.n_dofs, self.E, self.nu, extra)
        self.spacer_stiffness = k
        self.spacer_dofs = (tnb.dof(self.spacer_nodes[0], UZ), cnb.dof(0, UZ))
        # ball templates (own frame of each nut): evenly along the helix, centred on the nut
        self.ball_local_z = {}
        for name, nut in (("nut", self.tn), ("counternut", self.cn)):
            n = nut.balls
            self.ball_local_z[name] = (-nut.turns * self.thread.lead_m / 2
                                       + (np.arange(n) + 0.5) * self.thread.lead_m / nut.balls_per_turn)
        self.compliance = reduced_compliance(self.E, self.nu)
        self.n_balls = self.tn.balls + self.cn.balls

    def _build_constraints(self) -> None:
        s = self.spindle
        node = lambda z: int(np.argmin(np.abs(s.node_z_m - z)))  # noqa: E731
        fixed = [s.dof(node(self.fixed_bearing_z[0]), UX), s.dof(node(self.fixed_bearing_z[0]), UY),
                 s.dof(node(self.fixed_bearing_z[1]), UX), s.dof(node(self.fixed_bearing_z[1]), UY),
                 s.dof(node(self.fixed_axial_z), UZ), s.dof(0, RZ),
                 s.dof(node(self.loose_bearing_z), UX), s.dof(node(self.loose_bearing_z), UY)]
        for name in ("nut", "counternut"):
            b = self.bodies[name]
            fixed.append(b.dof(int(np.argmin(np.abs(b.node_z_m))), RZ))
        self.constrained = np.array(sorted(fixed))
        free = np.ones(self.n_dofs, bool)
        free[self.constrained] = False
        self.free = free

    def _check_coupling_nodes(self, nodes):
        if nodes is None:
            return None
        if not isinstance(nodes, dict):
            raise UserInputError(f"coupling_nodes: value of type {type(nodes).__name__}; allowed: a dict with keys "
                                 f"{', '.join(COMPONENTS)}")
        out = {}
        for key in COMPONENTS:
            if key not in nodes:
                raise UserInputError(f"coupling_nodes: missing key '{key}'; allowed keys: {', '.join(COMPONENTS)}")
            a = np.asarray(nodes[key], float)
            if a.ndim != 2 or a.shape[1] != 2 or a.shape[0] == 0 or not np.all(np.isfinite(a)):
                raise UserInputError(f"coupling_nodes['{key}']: shape {a.shape}; allowed: a finite (N, 2) array of (z, r) [m]")
            out[key] = a
        extra = set(nodes) - set(COMPONENTS)
        if extra:
            raise UserInputError(f"coupling_nodes: unknown keys {sorted(extra)}; allowed: {', '.join(COMPONENTS)}")
        return out

    def element_edges(self, component: str) -> np.ndarray:
        """Element edges of a component in its own frame (spindle frame / nut centre frame) [m]."""
        return self.bodies[component].node_z_m

    # ------------------------------------------------------------------ per-position configuration
    def _ball_set(self, nut_position_m: float):
        lead = self.thread.lead_m
        z_tn = nut_position_m + self.ball_local_z["nut"]
        z_cn = nut_position_m + self.cn.center_offset_m + self.ball_local_z["counternut"]
        z = np.concatenate([z_tn, z_cn])
        theta = 2 * np.pi * z / lead
        flank = np.concatenate([np.ones(len(z_tn)), -np.ones(len(z_cn))])
        conf = np.concatenate([np.full(len(z_tn), self.tn.groove_conformity), np.full(len(z_cn), self.cn.groove_conformity)])
        if not (np.allclose(conf, conf[0]) and self.tn.contact_angle_deg == self.cn.contact_angle_deg):
            raise UserInputError("nuts.*.groove_conformity / contact_angle_deg: test nut and counter nut differ; "
                                 "allowed: the same value for both nuts")
        bs = helical_ball_set(z, theta, flank, ball_diameter_m=self.thread.ball_diameter_m,
                              pitch_diameter_m=self.thread.nominal_diameter_m,
                              conformity_screw=self.thread.groove_conformity, conformity_nut=conf[0],
                              contact_angle_deg=self.tn.contact_angle_deg,
                              helix_angle_rad=self.thread.helix_angle_rad, compliance_1_Pa=self.compliance)
        nut_index = np.concatenate([np.zeros(len(z_tn), int), np.ones(len(z_cn), int)])
        if self.options.ring_compliance:
            bs.ring_compliance_m_N = np.where(nut_index == 0, self.ring_compliance_m_N(self.tn),
                                              self.ring_compliance_m_N(self.cn))
        return bs, nut_index, z

    def ring_compliance_m_N(self, nut) -> float:
        """Radial compliance of the nut ring and the (solid) screw core behind one ball of ``nut``
        [m/N] (:func:`.ring_compliance.ball_radial_compliance`): contact radii d_m/2 +- D/2 cos(alpha0),
        the nut body's outer radius (the flange is left out: it covers a quarter of the test nut and
        stiffens only that part), loaded length = turns x lead."""
        th = self.thread
        half = 0.5 * th.ball_diameter_m * math.cos(math.radians(nut.contact_angle_deg))
        return ball_radial_compliance(balls=nut.balls, loaded_length_m=nut.turns * th.lead_m,
                                      youngs_modulus_Pa=self.E, poisson_ratio=self.nu,
                                      nut_contact_radius_m=0.5 * th.nominal_diameter_m + half,
                                      nut_outer_radius_m=0.5 * nut.outer_diameter_m,
                                      screw_contact_radius_m=0.5 * th.nominal_diameter_m - half)

    def _check_position(self, nut_position_m: float) -> None:
        thr = self.rig.spindle.section("thread")
        lo = nut_position_m - self.tn.length_m / 2
        hi = nut_position_m + self.cn.center_offset_m + self.cn.length_m / 2
        if not (math.isfinite(nut_position_m) and lo >= thr.z_start_m and hi <= thr.z_end_m):
            raise UserInputError(
                f"nut_position_m: value {nut_position_m!r}; allowed: test-nut centre z with the nut system on the "
                f"thread, {thr.z_start_m + self.tn.length_m / 2:.4f} .. "
                f"{thr.z_end_m - self.cn.center_offset_m - self.cn.length_m / 2:.4f} m")

    def _condense(self, spindle_nodes: tuple[int, int]):
        if spindle_nodes in self._condensed:
            return self._condensed[spindle_nodes]
        s = self.spindle
        retained = np.zeros(self.n_dofs, bool)
        retained[s.first_dof + DOF_PER_NODE * spindle_nodes[0]: s.first_dof + DOF_PER_NODE * (spindle_nodes[1] + 1)] = True
        retained[s.n_dofs:] = True
        R = np.flatnonzero(retained & self.free)
        C = np.flatnonzero(~retained & self.free)
        K = self.K_base
        K_CC = K[C][:, C].tocsc()
        K_CR = K[C][:, R].tocsc()
        lu = spla.splu(K_CC)
        nz = np.flatnonzero(np.diff(K_CR.indptr))
        X = np.zeros((len(C), len(R)))
        if len(nz):
            X[:, nz] = lu.solve(K_CR[:, nz].toarray())
        S = K[R][:, R].toarray() - K_CR.T @ X
        S = 0.5 * (S + S.T)
        out = (R, C, S, X, lu)
        if len(self._condensed) > 16:
            self._condensed.pop(next(iter(self._condensed)))
        self._condensed[spindle_nodes] = out
        return out

    def _configuration(self, nut_position_m: float) -> _Configuration:
        key = round(float(nut_position_m), 9)
        if key in self._configs:
            return self._configs[key]
        self._check_position(nut_position_m)
        bs, nut_index, z_ball = self._ball_set(nut_position_m)
        s = self.spindle
        e_s, w_s = s.locate(bs.centre_screw[:, 2])
        zpos_tn = nut_position_m
        zpos_cn = nut_position_m + self.cn.center_offset_m
        e_min = int(min(e_s.min(), s.locate([zpos_tn])[0][0]))
        e_max = int(max(e_s.max(), s.locate([zpos_tn])[0][0]))
        R, C, S, X, lu = self._condense((e_min, e_max + 1))
        g2r = -np.ones(self.n_dofs, int)
        g2r[R] = np.arange(len(R))
        n = bs.n
        arm_s = bs.centre_screw.copy()
        arm_s[:, 2] = 0.0
        arm_n = bs.centre_nut.copy()
        arm_n[:, 2] = 0.0
        Bs = rigid_body_operator(arm_s)   # (n, 3, 6)
        Bn = rigid_body_operator(arm_n)
        nut_centre = np.where(nut_index == 0, zpos_tn, zpos_cn)
        coef = np.zeros((n, 3, 24))
        gidx = np.zeros((n, 24), int)
        coef[:, :, 0:6] = (1 - w_s)[:, None, None] * Bs
        coef[:, :, 6:12] = w_s[:, None, None] * Bs
        gidx[:, 0:6] = s.dof(e_s, 0)[:, None] + np.arange(6)
        gidx[:, 6:12] = s.dof(e_s + 1, 0)[:, None] + np.arange(6)
        for k, name in enumerate(("nut", "counternut")):
            b = self.bodies[name]
            sel = nut_index == k
            e_n, w_n = b.locate(bs.centre_nut[sel, 2] - nut_centre[sel])
            coef[sel, :, 12:18] = -(1 - w_n)[:, None, None] * Bn[sel]
            coef[sel, :, 18:24] = -w_n[:, None, None] * Bn[sel]
            gidx[sel, 12:18] = b.dof(e_n, 0)[:, None] + np.arange(6)
            gidx[sel, 18:24] = b.dof(e_n + 1, 0)[:, None] + np.arange(6)
        idx = g2r[gidx]
        coef[np.broadcast_to((idx < 0)[:, None, :], coef.shape)] = 0.0
        idx = np.where(idx < 0, 0, idx)
        nR = len(R)
        flat_idx = (idx[:, :, None] * nR + idx[:, None, :]).reshape(n, -1)
        S_sp = S.copy()
        i_tn, i_cn = g2r[self.spacer_dofs[0]], g2r[self.spacer_dofs[1]]
        k = self.spacer_stiffness
        S_sp[i_tn, i_tn] += k
        S_sp[i_cn, i_cn] += k
        S_sp[i_tn, i_cn] -= k
        S_sp[i_cn, i_tn] -= k
        tnb = self.bodies["nut"]
        centre_node = int(np.argmin(np.abs(tnb.node_z_m)))
        load_tn = g2r[tnb.dof(centre_node, UZ)]
        e, w = s.locate([zpos_tn])
        under_nut_op = np.zeros(nR)   # spindle u_z under the test-nut centre minus the nut's u_z (MTPlus)
        under_nut_op[load_tn] -= 1.0
        under_nut_op[g2r[s.dof(e[0], UZ)]] += 1 - w[0]
        under_nut_op[g2r[s.dof(e[0] + 1, UZ)]] += w[0]
        # a right-hand thread (theta = 2 pi z / P) turned by phi_z moves axially by -P phi_z / (2 pi)
        # where it meets a non-rotating nut: the thread point next to the nut rides along
        disp_op = under_nut_op.copy()
        for node, weight in ((e[0], 1 - w[0]), (e[0] + 1, w[0])):
            i_rz = g2r[s.dof(node, RZ)]
            if i_rz >= 0:  # a held rotation does not move the thread
                disp_op[i_rz] -= weight * self.thread_shift_per_rad_m
        T = None
        if self.options.body_model == "rigid_axial":
            T = np.zeros((nR, 2))
            for k2, name in enumerate(("nut", "counternut")):
                b = self.bodies[name]
                rows = g2r[b.dof(np.arange(b.n_nodes), UZ)]
                T[rows, k2] = 1.0
        cfg = _Configuration(nut_position_m, bs, nut_index, R, S, S_sp, X, C, lu, coef, idx, flat_idx, T,
                             disp_op, i_tn, i_cn, load_tn)
        cfg.under_nut_op = under_nut_op
        touch_e, touch_w = tnb.locate([self.rig.displacement_sensor.touch_point_z_m])
        cfg.touch_op = np.zeros(nR)
        cfg.touch_op[g2r[tnb.dof(touch_e[0], UZ)]] += 1 - touch_w[0]
        cfg.touch_op[g2r[tnb.dof(touch_e[0] + 1, UZ)]] += touch_w[0]
        cfg.coefT = np.ascontiguousarray(coef.transpose(0, 2, 1))
        cfg.ball_z = z_ball
        self._preprocess(cfg)
        if len(self._configs) > 64:
            self._configs.pop(next(iter(self._configs)))
        self._configs[key] = cfg
        return cfg

    # ------------------------------------------------------------------ nonlinear pieces
    def _ball_forces(self, cfg: _Configuration, u: np.ndarray, tangent: bool):
        delta = np.einsum("nik,nk->ni", cfg.coef, u[cfg.idx])
        if cfg.thermal_delta is not None:
            delta = delta + cfg.thermal_delta
        st = evaluate_balls(cfg.balls, delta)
        nR = len(u)
        f = np.bincount(cfg.idx.ravel(), np.einsum("nik,ni->nk", cfg.coef, st.force_on_ball_pair).ravel(), nR)
        if not tangent:
            return st, f, None
        return st, f, self._ball_tangent(cfg, st)

    def _ball_tangent(self, cfg, st) -> np.ndarray:
        """Sum over balls of coef^T (dQe/dDelta) coef, scattered into the dense R x R matrix."""
        nR = len(cfg.R)
        blk = np.matmul(cfg.coefT, np.matmul(st.tangent, cfg.coef))
        return np.bincount(cfg.flat_idx.ravel(), blk.ravel(), nR * nR).reshape(nR, nR)

    def _newton(self, cfg, K, f_const, u0, label: str, max_iterations: int | None = None,
                factor: TangentFactor | None = None, polish: bool = True):
        """One load step's Newton iteration (:func:`.equilibrium.solve_equilibrium`), optionally
        starting with the tangent factor of the previous load step of the same solve; ``polish``
        False for an intermediate load step.

        Returns u, ball state, iterations, largest residual [N] and the last tangent factor.
        """
        o = self.options
        step = LoadStep(self, cfg, K, f_const, self.solver_counts)
        return solve_equilibrium(step, u0, label, tolerance_N=o.force_tolerance_N, factor=factor, polish=polish,
                                 max_iterations=o.max_iterations if max_iterations is None else max_iterations)

    # ------------------------------------------------------------------ loads
    def _spacer_load(self, cfg, overlap_m: float, nR: int) -> np.ndarray:
        f = np.zeros(nR)
        F = self.spacer_stiffness * overlap_m
        f[cfg.spacer_tn] -= F
        f[cfg.spacer_cn] += F
        return f

    def spacer_force(self, cfg, u, overlap_m) -> float:
        """Spacer compression force = preload force [N]."""
        return self.spacer_stiffness * (overlap_m - (u[cfg.spacer_cn] - u[cfg.spacer_tn]))

    def _preprocess(self, cfg: _Configuration) -> None:
        """MTPlus Preprocessor + Static Equilibrium of the preload at the assembly temperature (Fig. 9, 10).

        The spacer first acts as a pair of forces equal to the preload (force controlled); the
        spacer overlap that gives exactly this force is then frozen, and from then on the spacer is
        the very stiff spring that carries the preload (§2.3.1).
        """
        P = self.rig.preload.force_N
        nR = len(cfg.R)
        bs = cfg.balls
        a0 = math.radians(self.tn.contact_angle_deg)
        _, _, Kc = bs.contact_constants(np.full(bs.n, a0))
        Q0 = P / (self.tn.balls * math.sin(a0) * math.cos(self.thread.helix_angle_rad))
        delta_a = (Q0 / Kc.mean()) ** (2 / 3) / (math.sin(a0) * math.cos(self.thread.helix_angle_rad))
        u0 = np.zeros(nR)
        g2r = -np.ones(self.n_dofs, int)
        g2r[cfg.R] = np.arange(nR)
        if self._last_state is not None:
            u0 = self._remap(cfg, *self._last_state)
        else:
            for sign, name in ((-1.0, "nut"), (1.0, "counternut")):
                b = self.bodies[name]
                u0[g2r[b.dof(np.arange(b.n_nodes), UZ)]] = sign * delta_a
        f = np.zeros(nR)
        f[cfg.spacer_tn] -= P
        f[cfg.spacer_cn] += P
        # the preprocessor starts from a rough estimate: it gets at least 50 iterations
        u, *_ = self._newton(cfg, cfg.S, f, u0, "Static Equilibrium (preload)",
                             max(50, self.options.max_iterations))
        cfg.spacer_overlap_m = P / self.spacer_stiffness + (u[cfg.spacer_cn] - u[cfg.spacer_tn])
        cfg.u_cold[round(self.assembly_temperature_K, 9)] = u
        cfg.u_warm = u.copy()
        # the next configuration's preload equilibrium starts from this one: a state of the same
        # problem (cold, preload only). A warm state would carry the thermal expansion of the spindle
        # (tens of um) into a solve without thermal loads, far outside Newton's basin.
        self._last_state = self._full_state(cfg, u)

    def _full_state(self, cfg, u_R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nut DOFs and spindle field of a condensed state without thermal loads (for :meth:`_remap`)."""
        nut_range = np.arange(self.spindle.n_dofs, self.n_dofs)
        nut_R = np.searchsorted(cfg.R, nut_range)
        ok = (nut_R < len(cfg.R)) & (cfg.R[np.minimum(nut_R, len(cfg.R) - 1)] == nut_range)
        nut_dofs = np.zeros(nut_range.size)
        nut_dofs[ok] = u_R[nut_R[ok]]
        return nut_dofs, self._spindle_field(cfg, u_R, np.zeros(self.n_dofs)).ravel()

    def _remap(self, cfg, nut_dofs: np.ndarray, spindle_field: np.ndarray) -> np.ndarray:
        """Start vector for a configuration from a full previous state (warm start)."""
        full = np.zeros(self.n_dofs)
        full[: self.spindle.n_dofs] = spindle_field
        full[self.spindle.n_dofs:] = nut_dofs
        return full[cfg.R]

    def _set_radial_expansion(self, cfg, element_T: dict) -> None:
        """Radial groove shift alpha dT r and ball growth (option ``radial_thermal_expansion``)."""
        if not self.options.radial_thermal_expansion:
            cfg.thermal_delta = None
            cfg.balls.centre_distance_scale = 1.0
            return
        bs = cfg.balls
        e_s, _ = self.spindle.locate(bs.centre_screw[:, 2])
        dT_s = element_T["spindle"][e_s] - self.assembly_temperature_K
        dT_n = np.empty(bs.n)
        for k, name in enumerate(("nut", "counternut")):
            sel = cfg.ball_nut_index == k
            centre = cfg.nut_position_m + (self.cn.center_offset_m if k else 0.0)
            e_n, _ = self.bodies[name].locate(bs.centre_nut[sel, 2] - centre)
            dT_n[sel] = element_T[name][e_n] - self.assembly_temperature_K
        a = self.alpha_T
        # a point (x, y) of a cross-section moves radially by alpha dT (x, y)
        shift = a * (dT_s[:, None] * bs.centre_screw - dT_n[:, None] * bs.centre_nut)
        shift[:, 2] = 0.0
        cfg.thermal_delta = shift
        cfg.balls.centre_distance_scale = 1.0 + a * 0.5 * (dT_s + dT_n)

    def _thermal_load_R(self, cfg, element_T: dict):
        """Condensed thermal load (Eq. 56, 57) and the spacer's free thermal elongation."""
        f = np.zeros(self.n_dofs)
        for name, b in self.bodies.items():
            f += beams.thermal_load_vector(b, element_T[name], self.E, self.alpha_T, self.n_dofs,
                                           self.assembly_temperature_K)
        fR = f[cfg.R] - cfg.X.T @ f[cfg.C]
        T_sp = 0.5 * (element_T["nut"][-1] + element_T["counternut"][0])
        elong = self.alpha_T * (T_sp - self.assembly_temperature_K) * self.rig.preload.spacer_length_m
        return fR, f, elong

    def _element_temperatures(self, temperatures, initial_K) -> dict:
        """Element temperature = the mapped coupling temperature (thesis §6.3) [K]; None: every
        element at ``initial_K``."""
        out = {}
        if temperatures is None:
            for name, b in self.bodies.items():
                out[name] = np.full(len(b.sections), float(initial_K))
            return out
        if not isinstance(temperatures, dict) or set(temperatures) != set(COMPONENTS):
            raise UserInputError(f"temperatures: keys {sorted(temperatures) if isinstance(temperatures, dict) else temperatures!r}; "
                                 f"allowed: None or a dict with exactly the keys {', '.join(COMPONENTS)}")
        if self.coupling_nodes is None:
            raise UserInputError("temperatures: given, but the model has no coupling_nodes; allowed: pass "
                                 "coupling_nodes to MechanicalModel (coupling_node_table(rig))")
        for name in COMPONENTS:
            M = self.mapping_matrix(name)
            T = np.asarray(temperatures[name], float)
            mapping.check_temperatures(T, M.shape[1], f"temperatures['{name}']")
            out[name] = M @ T
        return out

    def mapping_matrix(self, component: str) -> np.ndarray:
        """Thermal-node -> element matrix of a component for the chosen mapping (cached)."""
        if component not in self._mapping_cache:
            self._mapping_cache[component] = mapping.mapping_matrix(
                self.options.mapping, self.element_edges(component), self.coupling_nodes[component],
                self.options.minimum_nodes)
        return self._mapping_cache[component]

    # ------------------------------------------------------------------ jobs
    def _static_equilibrium(self, cfg, element_T, u_start):
        """Static Equilibrium (Fig. 10): preload and thermal loads, in ``thermal_increments`` steps."""
        fR_th, f_glob, elong = self._thermal_load_R(cfg, element_T)
        self._set_radial_expansion(cfg, element_T)
        n_inc = self.options.thermal_increments
        u = u_start
        iters = 0
        res = 0.0
        st = factor = None
        for i in range(1, n_inc + 1):
            s = i / n_inc
            f = s * fR_th + self._spacer_load(cfg, cfg.spacer_overlap_m + s * elong, len(cfg.R))
            u, st, it, res, factor = self._newton(cfg, cfg.S_spacer, f, u,
                                                  f"Static Equilibrium (thermal increment {i}/{n_inc})", factor=factor,
                                                  polish=i == n_inc)
            iters += it
        return u, st, iters, res, fR_th, elong, f_glob, factor

    def _external_load_job(self, cfg, u_eq, f_eq, axial_load_N, job, steps, factor=None):
        """Static Implicit / Static Explicit (Fig. 10) from the Static Equilibrium state."""
        nR = len(cfg.R)
        e_load = np.zeros(nR)
        e_load[cfg.load_tn] = -1.0  # positive load pushes the test nut towards the motor (-z)
        u = u_eq
        iters = 0
        history = []
        st = None
        res = 0.0
        for k in range(1, steps + 1):
            F = axial_load_N * k / steps
            f = f_eq + F * e_load
            if job == "static_implicit":
                # secant predictor from the two previous steps (equal partial loads)
                start = u if k == 1 else 2 * u - (history[-2] if k > 2 else u_eq)
                u, st, it, res, factor = self._newton(cfg, cfg.S_spacer, f, start,
                                                      f"Static Implicit load step {k}/{steps} ({F:.6g} N)",
                                                      factor=factor, polish=k == steps)
                iters += it
            else:
                # tangent at the step's start, no iteration; the out-of-balance force of the state
                # reached is added to the next increment (equilibrium correction, Bathe, Finite
                # Element Procedures, §8.4.1), so the error does not accumulate over the steps
                st, fb, Jb = self._ball_forces(cfg, u, True)
                J = cfg.S_spacer + Jb
                F_prev = axial_load_N * (k - 1) / steps
                rhs = (axial_load_N / steps) * e_load + (f_eq + F_prev * e_load - cfg.S_spacer @ u - fb)
                if cfg.T is not None:
                    dq = np.linalg.solve(cfg.T.T @ J @ cfg.T, cfg.T.T @ rhs)
                    u = u + cfg.T @ dq
                else:
                    u = u + sla.cho_solve(sla.cho_factor(J, check_finite=False), rhs, check_finite=False)
                iters += 1
            history.append(u.copy())
        st, fb, _ = self._ball_forces(cfg, u, False)
        r = f_eq + axial_load_N * e_load - cfg.S_spacer @ u - fb
        if cfg.T is not None:
            r = cfg.T.T @ r
        res = float(np.max(np.abs(r)))
        tol = self.options.explicit_residual_tolerance_N
        if job == "static_explicit" and not res <= tol:
            # no iteration: the tangent of each step's start misses the stiffness change within the
            # step (contacts lifting off, the Hertz stiffening), and nothing corrects the drift
            raise ConvergenceError(
                f"mechanical model: Static Explicit with load_steps = {steps} ends {res:.4g} N out of "
                f"equilibrium at {axial_load_N:.6g} N (explicit_residual_tolerance_N = {tol:g} N; nut position "
                f"{cfg.nut_position_m:.4f} m); allowed: more load_steps, or load_job static_implicit")
        return u, st, iters, res, history

    # ------------------------------------------------------------------ public API
    def solve(self, temperatures: dict | None, axial_load_N: float = 0.0, spindle_speed_rad_s: float = 0.0,
              nut_position_m: float | None = None, *, initial_temperature_K: float | None = None,
              sensor_holder_temperature_K: float | None = None) -> MechanicalResult:
        """Static Equilibrium (preload + thermal loads), then the external-load job (Fig. 10).

        Parameters
        ----------
        temperatures
            Coupling temperatures per component [K] (order of ``coupling_nodes``), or None (cold:
            every element at ``initial_temperature_K``). Element temperature = the mapped
            temperature (§6.3); thermal strain relative to the rig's assembly temperature.
        axial_load_N
            External axial load on the test nut [N]; positive towards the motor (see module doc).
        spindle_speed_rad_s
            Spindle speed [rad/s] (signed; the friction uses |omega|).
        nut_position_m
            Test-nut centre z in the spindle frame [m]; default the middle of the travel region.
        initial_temperature_K
            Uniform temperature of the cold reference state, where displacement and sensor reading
            are zero [K]; default the rig's assembly temperature.
        sensor_holder_temperature_K
            Temperature of the displacement sensor's holder [K] (the master feeds mean(T3, T4), the
            outer support nut, thesis §3.2); default ``initial_temperature_K`` (no holder growth).
        """
        if nut_position_m is None:
            nut_position_m = self.default_nut_position_m
        initial_temperature_K = self.assembly_temperature_K if initial_temperature_K is None else initial_temperature_K
        holder = initial_temperature_K if sensor_holder_temperature_K is None else sensor_holder_temperature_K
        for key, val in (("axial_load_N", axial_load_N), ("spindle_speed_rad_s", spindle_speed_rad_s),
                         ("initial_temperature_K", initial_temperature_K),
                         ("sensor_holder_temperature_K", holder), ("nut_position_m", nut_position_m)):
            if not isinstance(val, (int, float, np.floating, np.integer)) or not math.isfinite(float(val)):
                raise UserInputError(f"{key}: value {val!r}; allowed: a finite number")
        if initial_temperature_K <= 0 or holder <= 0:
            raise UserInputError(f"initial_temperature_K / sensor_holder_temperature_K: values "
                                 f"{initial_temperature_K!r} / {holder!r}; allowed: > 0 K")
        element_T = self._element_temperatures(temperatures, float(initial_temperature_K))
        return self.solve_element_temperatures(element_T, float(axial_load_N), float(spindle_speed_rad_s),
                                               float(nut_position_m),
                                               initial_temperature_K=float(initial_temperature_K),
                                               sensor_holder_temperature_K=float(holder))

    @property
    def default_nut_position_m(self) -> float:
        """The middle of the travel region [m]."""
        tr = self.rig.spindle.travel_region
        return 0.5 * (tr.z_start_m + tr.z_end_m)

    def solve_element_temperatures(self, element_temperatures_K: dict, axial_load_N: float = 0.0,
                                   spindle_speed_rad_s: float = 0.0, nut_position_m: float | None = None, *,
                                   initial_temperature_K: float | None = None,
                                   load_job: str | None = None, load_steps: int | None = None,
                                   sensor_holder_temperature_K: float | None = None) -> MechanicalResult:
        """As :meth:`solve`, with the element temperatures given directly (scalars or arrays per body)."""
        if nut_position_m is None:
            nut_position_m = self.default_nut_position_m
        T0 = self.assembly_temperature_K if initial_temperature_K is None else float(initial_temperature_K)
        holder = T0 if sensor_holder_temperature_K is None else float(sensor_holder_temperature_K)
        element_T = {}
        for name, b in self.bodies.items():
            v = np.broadcast_to(np.asarray(element_temperatures_K[name], float), (len(b.sections),)).copy()
            element_T[name] = v
        reference_curve = self._friction_reference_curve(T0)
        cfg = self._configuration(nut_position_m)
        job = load_job or self.options.load_job
        steps = load_steps or self.options.load_steps
        u_ref = self._cold_reference(cfg, T0)
        u_eq, st, it_eq, res, fR_th, elong, f_th, factor = self._static_equilibrium(cfg, element_T, cfg.u_warm)
        cfg.u_warm = u_eq
        f_eq = fR_th + self._spacer_load(cfg, cfg.spacer_overlap_m + elong, len(cfg.R))
        iters = it_eq
        history_u = []
        u = u_eq
        if axial_load_N != 0.0:
            u, st, it, res, history_u = self._external_load_job(cfg, u_eq, f_eq, axial_load_N, job, steps, factor)
            iters += it
        d_ref = cfg.disp_op @ u_ref
        overlap = cfg.spacer_overlap_m + elong
        history = [(axial_load_N * (k + 1) / steps, float(cfg.disp_op @ uu - d_ref),
                    float(self.spacer_force(cfg, uu, overlap))) for k, uu in enumerate(history_u)]
        spindle_field = self._spindle_field(cfg, u, f_th)
        displacement = float(cfg.disp_op @ u - d_ref)
        windup = float(cfg.under_nut_op @ (u - u_ref)) - displacement
        ch = contact_characteristics(st)
        balls = BallResults(ch.normal_force_N, ch.contact_angle_rad, ch.max_pressure_Pa, ch.semi_axis_a_m,
                            ch.semi_axis_b_m, self._ball_z(cfg),
                            self._ball_theta(cfg), cfg.ball_nut_index, st.deformation_m, ch.ellipticity)
        curve = self._friction_curve(ch, element_T, reference_curve)
        _, components = self.friction(ch, spindle_speed_rad_s, element_T)
        return MechanicalResult(
            displacement_m=displacement, preload_force_N=float(self.spacer_force(cfg, u, overlap)),
            nut_friction_torque_Nm=torque_on_curve_Nm(self.curve_speeds_rad_s, curve, spindle_speed_rad_s),
            sensor_displacement_m=self.sensor_reading(cfg, u, spindle_field, T0, holder, displacement),
            spindle_windup_m=windup,
            nut_friction_curve_Nm=curve, friction_components=components, balls=balls, iterations=iters,
            residual_N=res, axial_load_N=axial_load_N, nut_position_m=nut_position_m,
            spindle_speed_rad_s=spindle_speed_rad_s, job=job, load_steps=steps, element_temperatures_K=element_T,
            spindle_node_z_m=self.spindle.node_z_m.copy(), spindle_displacement_m=spindle_field, step_history=history)

    # ------------------------------------------------------------------ displacement sensor
    def _thread_axial_displacement_m(self, z_m: float, spindle_field: np.ndarray) -> float:
        """Axial displacement of the thread where a non-rotating nut at ``z_m`` meets it [m]:
        u_z - P phi_z / (2 pi) of the spindle there (right-hand thread, theta = 2 pi z / P)."""
        u_z = float(np.interp(z_m, self.spindle.node_z_m, spindle_field[:, UZ]))
        phi_z = float(np.interp(z_m, self.spindle.node_z_m, spindle_field[:, RZ]))
        return u_z - self.thread_shift_per_rad_m * phi_z

    def _sensor_raw(self, cfg, u_R: np.ndarray, spindle_field: np.ndarray) -> float:
        """Thread under the support nut's centre minus the test nut's u_z at the touch point [m]
        (positive: the test nut moved towards the motor relative to the support nut). The support
        nut is not in the mechanical model (§6.1) and carries no load: it rides the thread, so it
        follows the thread's axial motion, spindle twist included
        (:meth:`_thread_axial_displacement_m`)."""
        z_support = cfg.nut_position_m + self.rig.nuts.support_nut.center_offset_m
        return self._thread_axial_displacement_m(z_support, spindle_field) - float(cfg.touch_op @ u_R)

    def sensor_reading(self, cfg, u_R: np.ndarray, spindle_field: np.ndarray, initial_temperature_K: float,
                       holder_temperature_K: float, displacement_m: float) -> float:
        """What the rig's displacement sensor reads [m], zero at the cold unloaded reference state.

        ``mount: thread_at_test_nut``: ``displacement_m``, the test nut relative to the thread next
        to it (thesis §3.2, §6.5). ``mount: support_nut`` (a holder on a support nut, thesis §3.1,
        Fig. 19): s = [thread(z_support) - u_z,test nut(touch point)] - [the same at the reference]
        + alpha_h (T_h - T_initial) L_h: the holder (length L_h, expansion alpha_h) grows from the
        support nut towards the test nut, which the sensor reads as the test nut moving towards the
        motor; at the reference the holder is at the initial temperature. Same sign as
        ``displacement_m``.
        """
        sensor = self.rig.displacement_sensor
        if sensor.mount == "thread_at_test_nut":
            return displacement_m
        key = round(initial_temperature_K, 9)
        holder_alpha = self.rig.materials[sensor.holder_material].thermal_expansion_1_K
        growth = holder_alpha * (holder_temperature_K - initial_temperature_K) * sensor.holder_length_m
        return self._sensor_raw(cfg, u_R, spindle_field) - cfg.sensor_cold[key] + growth

    # ------------------------------------------------------------------ friction curve
    def _friction_model_curve(self, ch, element_T: dict, friction_model: str) -> np.ndarray:
        """A friction model's nut friction torque at every curve speed [N m] (K,), all speeds in one call."""
        return friction.nut_friction_torque(self, ch, self.curve_speeds_rad_s, element_T,
                                            friction_model=friction_model)[0]

    def _friction_reference_curve(self, initial_temperature_K: float) -> np.ndarray | None:
        """M_model(reference, omega_k) of the scaling model (None without scaling): no external
        load, cold preload at the initial temperature, nut at the middle of the travel (solved once
        per initial temperature)."""
        scaling = self.options.friction_scaling
        if self.options.friction_model != "stribeck_table" or scaling == "none":
            return None
        key = round(initial_temperature_K, 9)
        if key not in self._friction_reference:
            cfg = self._configuration(self.default_nut_position_m)
            u_ref = self._cold_reference(cfg, initial_temperature_K)
            element_T = {n: np.full(len(b.sections), initial_temperature_K) for n, b in self.bodies.items()}
            self._set_radial_expansion(cfg, element_T)
            st, _, _ = self._ball_forces(cfg, u_ref, False)
            self._friction_reference[key] = self._friction_model_curve(contact_characteristics(st), element_T, scaling)
        return self._friction_reference[key]

    def _friction_curve(self, ch, element_T: dict, reference_curve: np.ndarray | None) -> np.ndarray:
        """The nut friction torque curve at ``curve_speeds_rad_s`` for this contact state [N m] (K,).

        ``stribeck_table``: the measured table, times M_model(state)/M_model(reference) with
        ``friction_scaling`` steinert | olaru; ``steinert`` / ``olaru``: the model's torque.
        """
        o = self.options
        if o.friction_model != "stribeck_table":
            return self._friction_model_curve(ch, element_T, o.friction_model)
        if reference_curve is None:
            return self._measured_curve.copy()
        return self._measured_curve * self._friction_model_curve(ch, element_T, o.friction_scaling) / reference_curve

    def _ball_z(self, cfg):
        """Ball-centre z in the spindle frame [m]."""
        return cfg.ball_z

    def _ball_theta(self, cfg):
        """Helix angle theta of each ball, 2 pi z / P [rad]."""
        return 2 * np.pi * cfg.ball_z / self.thread.lead_m

    def _spindle_field(self, cfg, u_R, f_global) -> np.ndarray:
        """All spindle nodal displacements (n_nodes, 6), recovered from the condensed solution.

        The condensed DOFs carry only thermal loads (no balls there): u_C = K_CC^-1 f_C - X u_R.
        """
        full = np.zeros(self.n_dofs)
        full[cfg.R] = u_R
        full[cfg.C] = cfg.lu_CC.solve(f_global[cfg.C]) - cfg.X @ u_R
        return full[: self.spindle.n_dofs].reshape(-1, DOF_PER_NODE)

    def _cold_reference(self, cfg, initial_temperature_K: float) -> np.ndarray:
        """Preloaded, unloaded state at the uniform initial temperature (cached per temperature),
        with its raw sensor reading."""
        key = round(initial_temperature_K, 9)
        if key not in cfg.u_cold or key not in cfg.sensor_cold:
            element_T = {n: np.full(len(b.sections), initial_temperature_K) for n, b in self.bodies.items()}
            u_start = cfg.u_cold[round(self.assembly_temperature_K, 9)]
            if key in cfg.u_cold:
                u, f_glob = cfg.u_cold[key], self._thermal_load_R(cfg, element_T)[1]
            else:
                u, *_, f_glob, _ = self._static_equilibrium(cfg, element_T, u_start)
            cfg.u_cold[key] = u
            cfg.sensor_cold[key] = self._sensor_raw(cfg, u, self._spindle_field(cfg, u, f_glob))
        return cfg.u_cold[key]

    def friction(self, ch: ContactCharacteristics, spindle_speed_rad_s: float, element_T: dict):
        """Nut friction torque [N m] and its components of the chosen friction model at one speed
        (the components of the result; its torque is read from the friction curve)."""
        return friction.nut_friction_torque(self, ch, spindle_speed_rad_s, element_T)

    # ------------------------------------------------------------------ sweeps
    def load_sweep(self, axial_loads_N, temperatures=None, nut_position_m=None, spindle_speed_rad_s=0.0, *,
                   initial_temperature_K=None, load_job=None, load_steps=None,
                   sensor_holder_temperature_K=None) -> list[MechanicalResult]:
        """Displacement against axial load: one :meth:`solve` per load (each from the equilibrium)."""
        T0 = self.assembly_temperature_K if initial_temperature_K is None else float(initial_temperature_K)
        out = []
        for F in axial_loads_N:
            element_T = self._element_temperatures(temperatures, T0)
            out.append(self.solve_element_temperatures(element_T, float(F), spindle_speed_rad_s, nut_position_m,
                                                       initial_temperature_K=T0, load_job=load_job,
                                                       load_steps=load_steps,
                                                       sensor_holder_temperature_K=sensor_holder_temperature_K))
        return out
