"""Options of the mechanical model (docs/interfaces.md): a frozen pydantic object.

Values the rig file does not hold (mesh sizes, solver tolerances, the ball-to-ball force of the
Olaru model, the limiting shear stress of the drilling EHD moment) are documented defaults here.
"""
from __future__ import annotations

from typing import Any, Literal

from ballscrew_rig import UserInputError
from ballscrew_rig.validation import StrictModel, describe_validation_error
from ballscrew_rig.vocabulary import (
    FrictionModel,
    FrictionParameters,
    FrictionScaling,
    LoadJob,
    MappingMethod,
)
from pydantic import ConfigDict, Field, ValidationError

BodyModel = Literal["elastic_beams", "rigid_axial"]


class MechanicalOptions(StrictModel):
    """How the mechanical model is set up and solved.

    Parameters
    ----------
    mapping
        Thermal nodes -> mechanical elements (thesis §6.3).
    minimum_nodes
        Minimum-nodes parameter of the mappings (thesis §6.3, Fig. 44: 30).
    friction_model
        Source of the nut friction torque: the measured Stribeck table, Steinert or Olaru (§2.3.2).
    friction_parameters
        ``literature`` (Tables 8, 9) or ``adjusted`` (slide/Coulomb friction 0.13, Olaru mu_0 0.1; §5).
    load_job
        External-load job of Fig. 10: ``static_implicit`` (equilibrium iterated each step) or
        ``static_explicit`` (tangent stiffness updated per step, no iteration, equilibrium correction).
    load_steps
        Number of partial loads of the external-load job.
    body_model
        ``elastic_beams`` (default) or ``rigid_axial``: verification mode with a rigid, fixed spindle
        and rigid nuts that only translate axially (the textbook preload model).
    spindle_element_length_m
        Target element length of the spindle beam (assumed: 5 mm = the thermal PIN width, §4.2.2).
    nut_elements
        Beam elements per nut body (assumed).
    force_tolerance_N
        Newton force criterion: largest residual force [N] (and moment [N m]).
    max_iterations
        Newton iterations per load step before the step fails.
    thermal_increments
        Temperature change applied in this many increments in Static Equilibrium (UH style); the
        elastic model gives the same equilibrium for any number.
    ball_to_ball_force_N
        Olaru's ball-to-ball force FB (assumed: the thesis calls it a constant of the model, no value).
    limiting_shear_stress_coefficient
        Limiting shear stress tau_L = c p of the lubricant, caps the fluid shear in the drilling
        EHD moment (assumed 0.05, Bair & Winer 1979 range 0.03-0.1 for mineral oils).
    lubricant_temperature_K
        Oil temperature for the friction models; None = mean temperature of the test-nut elements.
    radial_thermal_expansion
        True (default): the grooves also move radially by alpha_T dT r (dT from the rig's assembly
        temperature) and the ball geometry (A0) grows with the mean of the two bodies'
        temperatures, so that a uniform temperature is exactly force free. False (as MTPlus,
        §6.4.1): temperatures act only through the axial thermal forces.
    ring_compliance
        True (default): the thick-ring (Lame) radial compliance of the nut (internal pressure) and
        the screw core (external pressure) in series with every ball's Hertz contact
        (:mod:`.ring_compliance`). False (as MTPlus): rigid rings, only the Hertz contacts give.
    friction_scaling
        With ``friction_model`` ``stribeck_table``: ``none`` (the measured curve) or the measured
        curve times M_model(state, omega) / M_model(reference, omega) of Steinert or Olaru, the
        reference being no external load at the cold preload (the state the curve was measured in;
        :mod:`.friction_scaling`). Ignored by the friction models ``steinert`` / ``olaru`` themselves.
    explicit_residual_tolerance_N
        Static Explicit takes no equilibrium iterations (each step's out-of-balance force is
        carried into the next); its final largest force residual must stay below this [N] or the
        solve fails with :class:`ConvergenceError` (assumed 1 N: on the shipped rig a 1 N residual
        leaves the displacement within 0.1 % and the preload within about 1 % of Static Implicit).
    """

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)

    mapping: MappingMethod = "weighted_mean_v2"
    minimum_nodes: int = Field(30, ge=1)
    friction_model: FrictionModel = "stribeck_table"
    friction_parameters: FrictionParameters = "literature"
    load_job: LoadJob = "static_implicit"
    load_steps: int = Field(5, ge=1, le=1000)
    body_model: BodyModel = "elastic_beams"
    spindle_element_length_m: float = Field(0.005, gt=1e-4, le=0.1)
    nut_elements: int = Field(10, ge=2, le=200)
    force_tolerance_N: float = Field(1e-3, gt=0)
    max_iterations: int = Field(50, ge=1)
    thermal_increments: int = Field(1, ge=1, le=1000)
    ball_to_ball_force_N: float = Field(0.1, ge=0)
    limiting_shear_stress_coefficient: float = Field(0.05, gt=0)
    lubricant_temperature_K: float | None = Field(None, gt=0)
    radial_thermal_expansion: bool = True
    ring_compliance: bool = True
    friction_scaling: FrictionScaling = "none"
    explicit_residual_tolerance_N: float = Field(1.0, gt=0)

    def __init__(self, **data: Any) -> None:
        try:
            super().__init__(**data)
        except ValidationError as exc:
            raise UserInputError(describe_validation_error(exc, type(self), "MechanicalOptions")) from None
