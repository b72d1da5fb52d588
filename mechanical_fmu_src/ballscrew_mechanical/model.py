"""The mechanical model of the ball-screw drive (thesis §2.3.1, Figs. 8-10, §6.1, §6.4.1): a facade over
:mod:`.assembly` (bodies, supports, condensation), :mod:`.configuration` (per nut position),
:mod:`.load_jobs` and :mod:`.equilibrium` (preload, thermal and external loads, Newton),
:mod:`.thermal_loads`, :mod:`.sensor` and :mod:`.friction_scaling`.
"""
from __future__ import annotations

import math

import numpy as np
from ballscrew_rig import UserInputError
from ballscrew_rig.friction_curve import (
    FrictionCurve,
    friction_curve_speeds_rad_s,
    torque_on_curve_Nm,
)

from . import (
    assembly,
    configuration,
    friction,
    friction_scaling,
    load_jobs,
    mapping,
    sensor,
    thermal_loads,
)
from .balls import ContactCharacteristics, contact_characteristics
from .equilibrium import SolverCounts
from .hertz import reduced_compliance
from .options import MechanicalOptions
from .results import MechanicalResult, ball_results


def _remember(cache: dict, key, value, limit: int) -> None:
    """Put ``value`` in ``cache`` under ``key``, first dropping the oldest entry of a cache over ``limit``."""
    if len(cache) > limit:
        cache.pop(next(iter(cache)))
    cache[key] = value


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
        self._friction_reference: dict = {}   # initial temperature -> reference friction curve
        self.structure = assembly.build_structure(rig, self.options, self.E, self.nu)
        self.spindle, self.bodies, self.n_dofs = self.structure.spindle, self.structure.bodies, self.structure.n_dofs
        self.compliance = reduced_compliance(self.E, self.nu)
        self.n_balls = rig.nuts.test_nut.balls + rig.nuts.counter_nut.balls
        self.coupling_nodes = thermal_loads.check_coupling_nodes(coupling_nodes)
        self._mapping_cache: dict = {}
        self._configs: dict = {}      # nut position -> Configuration
        self._condensed: dict = {}    # retained spindle nodes -> Condensation
        self._last_state: tuple | None = None   # the last preload state (start of the next configuration's)
        self.solver_counts = SolverCounts()
        """Work of the equilibrium iterations since the model was built (diagnostics only)."""

    def element_edges(self, component: str) -> np.ndarray:
        """Element edges of a component in its own frame (spindle frame / nut centre frame) [m]."""
        return self.bodies[component].node_z_m

    def mapping_matrix(self, component: str) -> np.ndarray:
        """Thermal-node -> element matrix of a component for the chosen mapping (cached)."""
        if component not in self._mapping_cache:
            self._mapping_cache[component] = mapping.mapping_matrix(
                self.options.mapping, self.element_edges(component), self.coupling_nodes[component],
                self.options.minimum_nodes)
        return self._mapping_cache[component]

    def ring_compliance_m_N(self, nut) -> float:
        """Radial compliance of the nut ring and the screw core behind one ball of ``nut`` [m/N]
        (:func:`.configuration.ring_compliance_m_N`)."""
        return configuration.ring_compliance_m_N(nut, self.rig.spindle.thread, self.E, self.nu)

    @property
    def default_nut_position_m(self) -> float:
        """The middle of the travel region [m]."""
        tr = self.rig.spindle.travel_region
        return 0.5 * (tr.z_start_m + tr.z_end_m)

    def _condensation(self, spindle_nodes: tuple[int, int]) -> assembly.Condensation:
        if spindle_nodes not in self._condensed:
            _remember(self._condensed, spindle_nodes, assembly.condense(self.structure, spindle_nodes), 16)
        return self._condensed[spindle_nodes]

    def _configuration(self, nut_position_m: float) -> configuration.Configuration:
        """The configuration at a nut position with its preload equilibrium (cached per position)."""
        key = round(float(nut_position_m), 9)
        if key in self._configs:
            return self._configs[key]
        configuration.check_position(self.rig, nut_position_m)
        balls = configuration.ball_set(self.rig, self.options, nut_position_m, compliance_1_Pa=self.compliance,
                                       youngs_modulus_Pa=self.E, poisson_ratio=self.nu)
        nodes = configuration.retained_spindle_nodes(self.structure, balls[0], nut_position_m)
        cfg = configuration.build_configuration(self.rig, self.options, self.structure, nut_position_m, balls=balls,
                                                condensed=self._condensation(nodes))
        load_jobs.preload_equilibrium(self, cfg)
        _remember(self._configs, key, cfg, 64)
        return cfg

    def _element_temperatures(self, temperatures, initial_K: float) -> dict:
        mapping_matrix = self.mapping_matrix if self.coupling_nodes is not None else None
        return thermal_loads.element_temperatures(self.bodies, temperatures, initial_K, mapping_matrix)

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
            External axial load on the test nut [N]; positive towards the motor (-z).
        spindle_speed_rad_s
            Spindle speed [rad/s] (signed; the friction uses |omega|).
        nut_position_m
            Test-nut centre z in the spindle frame [m]; default the middle of the travel region.
        initial_temperature_K
            Uniform temperature of the cold reference state, where displacement and sensor reading
            are zero [K] (:mod:`.sensor`); default the rig's assembly temperature.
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
        element_T = thermal_loads.per_element(self.bodies, element_temperatures_K)
        reference_curve = friction_scaling.reference_curve(self, T0)
        cfg = self._configuration(nut_position_m)
        job = load_job or self.options.load_job
        steps = load_steps or self.options.load_steps
        u_ref = load_jobs.cold_reference(self, cfg, T0)
        u, st, iters, res, fR_th, elong, f_th, factor = load_jobs.static_equilibrium(self, cfg, element_T, cfg.u_warm)
        cfg.u_warm = u
        overlap = cfg.spacer_overlap_m + elong
        history_u = []
        if axial_load_N != 0.0:
            f_eq = fR_th + load_jobs.spacer_load(self, cfg, overlap, len(cfg.R))
            u, st, it, res, history_u = load_jobs.external_load_job(self, cfg, u, f_eq, axial_load_N, job=job,
                                                                    steps=steps, factor=factor)
            iters += it
        d_ref = cfg.disp_op @ u_ref
        history = [(axial_load_N * (k + 1) / steps, float(cfg.disp_op @ uu - d_ref),
                    float(load_jobs.spacer_force(self, cfg, uu, overlap))) for k, uu in enumerate(history_u)]
        spindle_field = assembly.spindle_field(self.structure, cfg, u, f_th)
        displacement, windup = sensor.displacement_and_windup(cfg, u, u_ref)
        ch = contact_characteristics(st)
        curve = self._friction_curve(ch, element_T, reference_curve)
        _, components = self.friction(ch, spindle_speed_rad_s, element_T)
        reading = sensor.sensor_reading(self.rig, self.spindle, cfg, u, spindle_field, initial_temperature_K=T0,
                                        holder_temperature_K=holder, displacement_m=displacement)
        return MechanicalResult(
            displacement_m=displacement, preload_force_N=float(load_jobs.spacer_force(self, cfg, u, overlap)),
            nut_friction_torque_Nm=torque_on_curve_Nm(self.curve_speeds_rad_s, curve, spindle_speed_rad_s),
            sensor_displacement_m=reading, spindle_windup_m=windup, nut_friction_curve_Nm=curve,
            friction_components=components, balls=ball_results(cfg, st, ch, self.rig.spindle.thread.lead_m),
            iterations=iters, residual_N=res, axial_load_N=axial_load_N, nut_position_m=nut_position_m,
            spindle_speed_rad_s=spindle_speed_rad_s, job=job, load_steps=steps, element_temperatures_K=element_T,
            spindle_node_z_m=self.spindle.node_z_m.copy(), spindle_displacement_m=spindle_field, step_history=history)

    def _friction_curve(self, ch, element_T: dict, reference_curve: np.ndarray | None) -> np.ndarray:
        """The nut friction torque curve at ``curve_speeds_rad_s`` [N m] (:func:`.friction_scaling.curve`)."""
        return friction_scaling.curve(self, ch, element_T, reference_curve)

    def friction(self, ch: ContactCharacteristics, spindle_speed_rad_s: float, element_T: dict):
        """Nut friction torque [N m] and its components of the chosen friction model at one speed
        (the components of the result; its torque is read from the friction curve)."""
        return friction.nut_friction_torque(self, ch, spindle_speed_rad_s, element_T)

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
