"""The nut friction torque curve of a contact state (thesis §2.3.2, ch. 5).

``stribeck_table``: the rig's measured curve, times M_model(state) / M_model(reference) of the
``friction_scaling`` model (steinert | olaru; none: unscaled); ``steinert`` / ``olaru``: the model's
own torque. All at the speeds of ``ballscrew_rig.friction_curve.friction_curve_speeds_rad_s``.
"""
from __future__ import annotations

import numpy as np

from . import friction, load_jobs, thermal_loads
from .balls import contact_characteristics
from .equilibrium import ball_forces


def model_curve(model, ch, element_T: dict, friction_model: str) -> np.ndarray:
    """A friction model's nut friction torque at every curve speed [N m] (K,), all speeds in one call."""
    return friction.nut_friction_torque(model, ch, model.curve_speeds_rad_s, element_T,
                                        friction_model=friction_model)[0]


def reference_curve(model, initial_temperature_K: float) -> np.ndarray | None:
    """M_model(reference, omega_k) of the scaling model (None without scaling): no external
    load, cold preload at the initial temperature, nut at the middle of the travel (solved once
    per initial temperature, kept in ``model._friction_reference``)."""
    scaling = model.options.friction_scaling
    if model.options.friction_model != "stribeck_table" or scaling == "none":
        return None
    key = round(initial_temperature_K, 9)
    if key not in model._friction_reference:
        cfg = model._configuration(model.default_nut_position_m)
        u_ref = load_jobs.cold_reference(model, cfg, initial_temperature_K)
        element_T = thermal_loads.uniform(model.bodies, initial_temperature_K)
        thermal_loads.set_radial_expansion(model, cfg, element_T)
        st, _, _ = ball_forces(cfg, u_ref, False)
        model._friction_reference[key] = model_curve(model, contact_characteristics(st), element_T, scaling)
    return model._friction_reference[key]


def curve(model, ch, element_T: dict, reference: np.ndarray | None) -> np.ndarray:
    """The nut friction torque curve at ``model.curve_speeds_rad_s`` for the contact state ``ch``
    [N m] (K,); ``reference`` from :func:`reference_curve`."""
    o = model.options
    if o.friction_model != "stribeck_table":
        return model_curve(model, ch, element_T, o.friction_model)
    if reference is None:
        return model._measured_curve.copy()
    return model._measured_curve * model_curve(model, ch, element_T, o.friction_scaling) / reference
