"""Friction of the nut system: Steinert, Olaru and the measured Stribeck table (thesis §2.3.2, ch. 5).

Per ball and contact, arrays (n, 2) with columns SCREW, NUT; every model takes the spindle speed as a
float or an array of speeds (K,), evaluated in one call with the speed axes in front, the
speed-independent parts (contact geometry, Coulomb terms, the Roelands pressure field) once;
Steinert's model and the pure-rolling distance by the compiled kernels of :mod:`.friction_kernel`.
"""
from __future__ import annotations

import math

import numpy as np

from . import friction_kernel
from .balls import NUT, SCREW


# --------------------------------------------------------------------------- lubricant and geometry
def lubricant_dynamic_viscosity(lubricant, temperature_K):
    """eta_0(T) = rho nu_20 exp(-beta_nu (T - 293.15)) [Pa s]; beta_nu from the rig's 20/40 degC
    viscosities (Reynolds law)."""
    beta_nu = math.log(lubricant.kinematic_viscosity_20degC_mm2_s / lubricant.kinematic_viscosity_40degC_mm2_s) / 20.0
    nu = lubricant.kinematic_viscosity_20degC_mm2_s * 1e-6 * np.exp(-beta_nu * (temperature_K - 293.15))
    return lubricant.density_kg_m3 * nu


def rolling_radii(ball_diameter_m, pitch_diameter_m, conformity, contact_angle_rad, helix_angle_rad):
    """Effective radii R_x (rolling direction) and R_y (across) of the screw and nut contacts [m].

    Returns arrays (n, 2) [SCREW, NUT]. 1/R_x = 2/D +- (2/D) gamma/(1 -+ gamma) cos^2(lambda),
    1/R_y = 2/D - 1/(f D).
    """
    D = ball_diameter_m
    a = contact_angle_rad[:, SCREW]
    g = D * np.cos(a) / pitch_diameter_m
    c = math.cos(helix_angle_rad) ** 2
    inv_rx_s = 2 / D + (2 / D) * g / (1 - g) * c
    inv_rx_n = 2 / D - (2 / D) * g / (1 + g) * c
    Rx = np.stack([1 / inv_rx_s, 1 / inv_rx_n], axis=1)
    Ry = np.stack([1 / (2 / D - 1 / (f * D)) for f in conformity], axis=0) * np.ones_like(Rx)
    return Rx, Ry


def kinematics(ball_diameter_m, pitch_diameter_m, contact_angle_rad, omega_rad_s):
    """Ball kinematics of the bearing analogy; ``omega_rad_s`` a float or an array of speeds.

    Screw = inner ring turning at omega, nut = outer ring at rest, pure rolling at both contacts with
    the ball's rotation axis perpendicular to the line of contact (assumed: the thesis gives no
    kinematics; helix, gyroscopic and raceway control neglected): gamma = D cos(alpha)/d_m, orbit
    omega_c = omega (1 - gamma)/2, ball rotation omega_R = omega d_m/(2D) (1 - gamma^2), entrainment
    speed u = d_m/4 (1 - gamma^2) |omega| (Harris & Kotzalas §8). The drilling (spin) speeds come
    from the screw's and the orbit's rotation about the axis: (omega - omega_c) sin(alpha) at the
    screw, omega_c sin(alpha) at the nut. A friction moment M on a ball costs the spindle M times the
    ratio of the ball's speed to the spindle speed (Steinert's transmission ratios, Eq. 14, 15, 24,
    25): power balance, finite at omega -> 0.

    Returns
    -------
    entrainment_speed_m_s (..., n) (the speed axes of omega first), rolling_ratio (n,) = omega_R / omega,
    spin_ratio (n, 2) = omega_B / omega
    """
    D, dm = ball_diameter_m, pitch_diameter_m
    a = contact_angle_rad[:, SCREW]
    g = D * np.cos(a) / dm
    roll = dm / (2 * D) * (1 - g ** 2)
    orbit = (1 - g) / 2
    spin = np.stack([(1 - orbit) * np.sin(a), orbit * np.sin(a)], axis=1)
    u = dm / 4 * (1 - g ** 2) * np.abs(np.asarray(omega_rad_s, float))[..., None]
    return u, roll, np.abs(spin)


def hamrock_dowson_groups(eta0, u, Rx, Q, E_eff, alpha_p):
    """U = eta_0 u/(E' R_x), W = Q/(E' R_x^2), G = alpha_p E' (Hamrock & Dowson 1981) [-]."""
    U = eta0 * u / (E_eff * Rx)
    W = np.maximum(Q, 1e-300) / (E_eff * Rx ** 2)
    return U, W, alpha_p * E_eff


def pure_rolling_distance(a_m, ball_diameter_m):
    """Distance d of the pure-rolling points from the contact centre, root of Eq. 17 in (0, a) [m].

    d^5 - 5/3 d^3 (D^2 + a^2) + 5 d D^2 a^2 - 5/3 D^2 a^3 = 0 with D the ball diameter
    (the thesis' d_omega in Eq. 17 is the ball diameter). In y = d / a and e = (a / D)^2 this is
    g(y) = e y^5 - 5/3 (1 + e) y^3 + 5 y - 5/3 = 0, with g(0) < 0 < g(1) for e < 1 and g' > 0 on
    (0, 1): Newton from the Heathcote value y = 0.347 (e -> 0) converges monotonically (g is concave
    there) to round-off in a few steps, all contacts at once. About 0.347 a.
    """
    a = np.ascontiguousarray(a_m, dtype=float)
    d = np.empty_like(a)
    friction_kernel.pure_rolling_distance(a.reshape(-1), float(ball_diameter_m), d.reshape(-1))
    return d


def lubricant_film_factor(composite_roughness_m):
    """Lambda_Factor of Eq. 6 from the composite roughness R_q [-]."""
    rq = composite_roughness_m * 1e6
    return 5.0 if rq > 0.1 else (3.0 if rq > 0.025 else 2.0)


def _per_speed(x, speed_shape, axes):
    """Sum of ``x`` over its per-ball ``axes``, one value per speed (broadcast to ``speed_shape``);
    a float for a single speed (``speed_shape`` ())."""
    total = np.broadcast_to(np.sum(x, axis=axes), speed_shape)
    return float(total) if total.ndim == 0 else total.copy()


# --------------------------------------------------------------------------- Steinert
def steinert(ch, omega_rad_s, *, ball_diameter_m, pitch_diameter_m, conformity, helix_angle_rad, E_eff,
             lubricant, lubricant_temperature_K, params, adjusted: bool, limiting_shear_coefficient: float):
    """Steinert (1995) friction adapted to the ball screw (thesis Eq. 3-9, 13-25).

    ``omega_rad_s`` a float or an array of speeds (K,) [rad/s]. Returns the total torque on the spindle
    [N m], a dict of its parts (``hysteresis`` M_Aref, ``rolling`` M_Bref, ``drilling`` M_Cref and their
    Coulomb / EHD parts; floats for one speed, arrays (K,) for K) and per-contact diagnostics
    (``mixing_factor`` lambda, ``film_thickness_m`` h, ``film_density`` Lambda; (n, 2), or (K, n, 2)).

    Notes
    -----
    - Eq. 3 as printed (4.3 U^0.68 W^-0.073 G^0.49 (1 - exp(-1.28 a/b)), R = R_x).
    - Eq. 9 is applied with the film density Lambda (as printed with Lambda_Factor lambda would not
      change with speed, contrary to Fig. 35): lambda = exp(-B Lambda^C) in the mixed regime, 1 in the
      boundary regime (Lambda = 0), 0 in the hydrodynamic regime (Lambda > Lambda_Factor, Eq. 7).
    - Eq. 16 gives the net Coulomb rolling force; its magnitude is used.
    - Eq. 22 is used in the form (pi^2/8) mu p_max a^2 b = (3 pi/16) mu Q a, which is the printed one
      for a circular contact (a = b) and stays proportional to Q for an ellipse.

    The equations per contact and speed are evaluated by the compiled
    :func:`friction_kernel.steinert_speeds`, all speeds in one call.
    """
    speeds = np.abs(np.asarray(omega_rad_s, float))
    flat = np.ascontiguousarray(speeds.reshape(-1))
    contacts, constants, (U1, W, G) = _steinert_inputs(
        ch, ball_diameter_m=ball_diameter_m, pitch_diameter_m=pitch_diameter_m, conformity=conformity,
        helix_angle_rad=helix_angle_rad, E_eff=E_eff, lubricant=lubricant, eta0=lubricant_dynamic_viscosity(
            lubricant, lubricant_temperature_K), params=params, adjusted=adjusted, c_L=limiting_shear_coefficient)
    sums, (h, film_density, lam, phi_T) = friction_kernel.steinert_speeds(flat, contacts, constants)
    out = {name: float(x[0]) if speeds.ndim == 0 else x.reshape(speeds.shape).copy()
           for name, x in zip(friction_kernel.PARTS, sums)}
    diagnostics = {"mixing_factor": _speeds_first(lam, speeds.shape), "film_thickness_m": _speeds_first(h, speeds.shape),
                   "film_density": _speeds_first(film_density, speeds.shape),
                   "thermal_reduction": _speeds_first(phi_T, speeds.shape), "U": U1 * speeds[..., None, None], "W": W, "G": G}
    return out["hysteresis"] + out["rolling"] + out["drilling"], out, diagnostics


def _speeds_first(x, speed_shape):
    """A film array of :func:`friction_kernel.steinert_speeds` (speed axis last, (..., K)) with the
    speed axes in front, ``speed_shape`` + (...) (a view)."""
    return x.transpose((x.ndim - 1, *range(x.ndim - 1))).reshape(speed_shape + x.shape[:-1])


def _steinert_inputs(ch, *, ball_diameter_m, pitch_diameter_m, conformity, helix_angle_rad, E_eff, lubricant, eta0,
                     params, adjusted: bool, c_L: float):
    """The contacts and constants of :func:`friction_kernel.steinert_speeds` for the contact state
    ``ch`` and the Hamrock-Dowson groups (U_1 (n, 2) at unit spindle speed, W (n, 2), G): R_x
    (:func:`rolling_radii`), the entrainment speed at unit speed and the transmission ratios
    (:func:`kinematics`), d (Eq. 17), R_q and Lambda_Factor (Eq. 6)."""
    D = ball_diameter_m
    alpha_p = lubricant.pressure_viscosity_coefficient_1_Pa
    Rx, _Ry = rolling_radii(D, pitch_diameter_m, conformity, ch.contact_angle_rad, helix_angle_rad)
    u1, roll_ratio, spin_ratio = kinematics(D, pitch_diameter_m, ch.contact_angle_rad, 1.0)   # u = u1 |omega|
    U1, W, G = hamrock_dowson_groups(eta0, u1[:, None], Rx, ch.normal_force_N, E_eff, alpha_p)
    c = np.ascontiguousarray
    contacts = friction_kernel.SteinertContacts(
        c(ch.normal_force_N, float), c(ch.semi_axis_a_m, float), c(ch.semi_axis_b_m, float), c(ch.max_pressure_Pa, float),
        c(ch.ellipticity, float), c(Rx), c(U1), c(W), c(u1), pure_rolling_distance(ch.semi_axis_a_m, D), c(roll_ratio),
        c(spin_ratio))
    rq = math.hypot(params.roughness_ball_um, params.roughness_groove_um) * 1e-6
    constants = friction_kernel.SteinertConstants(
        float(G), float(eta0), float(alpha_p), float(lubricant.temperature_viscosity_coefficient_1_K),
        float(lubricant.thermal_conductivity_W_mK), rq, float(lubricant_film_factor(rq)), float(params.B), float(params.C),
        float(D), float(params.slide_friction_adjusted if adjusted else params.slide_friction),
        float(params.coulomb_friction_adjusted if adjusted else params.coulomb_friction), float(params.damping_constant),
        float(c_L))
    return contacts, constants, (U1, W, G)


def drilling_ehd_moment(a, b, p_max, h, spin_speed, *, eta0, alpha_p, limiting_shear_coefficient):
    """EHD drilling moment, Eq. 23, integrated over the contact ellipse [N m].

    ``a``, ``b``, ``p_max`` per contact (n, 2) [m, m, Pa]; film thickness ``h`` [m] and drilling speed
    ``spin_speed`` [rad/s] (n, 2) or with speed axes in front (..., n, 2), as the result; ``eta0``
    [Pa s], ``alpha_p`` [1/Pa] the lubricant's, ``limiting_shear_coefficient`` c_L [-].

    M = 4 int_0^b int_0^{a sqrt(1-(x/b)^2)} tau (x^2+z^2)^(1/2) dz dx with the fluid shear
    tau = min(eta(p) omega_B r / h, c_L p) (Roelands viscosity, limiting shear stress c_L p after
    Bair & Winer 1979, Hertz pressure
    p = p_max sqrt(1 - (x/b)^2 - (z/a)^2)); without the cap this is Eq. 23 as printed
    (4 omega_B / h int int eta (x^2 + z^2)). Gauss-Legendre 12 x 12 in elliptic polar coordinates.

    All speeds from one quadrature field per contact: with s = omega_B / h, the point j of weight w_j
    is capped where s >= t_j = c_L p_j / (eta_j r_j), so with the points ordered by t,
    M(s) = 4 a b [sum_{t_j <= s} c_L p_j r_j w_j + s sum_{t_j > s} eta_j r_j^2 w_j]
    (h = 0: s = inf, all capped); compiled, :func:`friction_kernel.drilling_moments`.
    """
    a, b, p_max = np.broadcast_arrays(*(np.asarray(v, float) for v in (a, b, p_max)))
    h, spin_speed = np.asarray(h, float), np.asarray(spin_speed, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(h > 0, spin_speed / np.where(h > 0, h, 1.0), np.inf)
    shape = np.broadcast_shapes(s.shape, a.shape)
    s_flat = np.ascontiguousarray(np.broadcast_to(s, shape).reshape(-1, a.size).T)   # (contacts, speeds)
    flat = [np.ascontiguousarray(v).reshape(-1) for v in (a, b, p_max)]
    M = friction_kernel.drilling_moments(*flat, s_flat, (float(eta0), float(alpha_p), float(limiting_shear_coefficient)),
                                         a.shape[-1] if a.ndim else 1)
    return M.T.reshape(shape)


# --------------------------------------------------------------------------- Olaru
def olaru(ch, omega_rad_s, *, ball_diameter_m, pitch_diameter_m, conformity, helix_angle_rad, E_eff, lubricant,
          lubricant_temperature_K, params, adjusted: bool, groove_depth_length_m, ball_to_ball_force_N):
    """Olaru et al. (2005) friction torque of the ball screw (thesis Eq. 10-12, 26-31).

    ``omega_rad_s`` a float or an array of speeds (K,) [rad/s]; the torque and its parts are floats for
    one speed, arrays (K,) for K, the diagnostics (n, ...) or (K, n, ...).

    Per ball: film thickness h (Eq. 11, Hamrock-Dowson minimum film), mu_m = mu_0 exp(-B Lambda^C)
    bounded by [mu_min, mu_0] (Eq. 10), hydrodynamic rolling force FR (Eq. 26, k = R_x/R_y as the
    thesis defines it), curvature friction moment MC (Eq. 29, Y = d/a from Eq. 17, deformed radius
    R_d = 2 f D / (2 f + 1), Olaru et al. 2005), elastic hysteresis moment
    MER = 7.48e-7 (D/2)^0.33 Q^1.33 [1 - 3.519e-3 (k - 1)^0.8] N mm with D in mm, Q in N and k = a/b
    (Olaru et al. 2005 after Houpert), ball-to-ball moment MB = mu_b FB D/2, sliding forces FS
    (Eq. 27, 28), F = FR + FS (Eq. 30) and the spindle torque sum over balls of F_s R_s (Eq. 31;
    the screw contact carries all resistances through FS_s), R_s = d_m/2 - D/2 cos(alpha).
    """
    Q = ch.normal_force_N
    a, b = ch.semi_axis_a_m, ch.semi_axis_b_m
    D, dm, dW = ball_diameter_m, pitch_diameter_m, groove_depth_length_m
    kab = np.where(b > 0, a / np.where(b > 0, b, 1.0), ch.ellipticity)
    speed_shape = np.shape(omega_rad_s)
    Rx, Ry = rolling_radii(D, dm, conformity, ch.contact_angle_rad, helix_angle_rad)
    u, _, _ = kinematics(D, dm, ch.contact_angle_rad, omega_rad_s)                          # (..., n)
    eta0 = lubricant_dynamic_viscosity(lubricant, lubricant_temperature_K)
    U, W, G = hamrock_dowson_groups(eta0, u[..., None], Rx, Q, E_eff, lubricant.pressure_viscosity_coefficient_1_Pa)
    loaded = Q > 0
    h = 3.63 * Rx * U ** 0.66 * W ** -0.073 * G ** 0.49 * (1 - np.exp(-0.68 * kab))         # Eq. 11
    Lam = h / (math.hypot(params.roughness_ball_um, params.roughness_groove_um) * 1e-6)
    mu0 = params.mu_0_adjusted if adjusted else params.mu_0
    mu_m = np.clip(mu0 * np.exp(-params.B * Lam ** params.C), params.mu_min, mu0)           # Eq. 10
    k_rr = Rx / Ry
    FR = np.where(loaded, 2.86 * E_eff * Rx ** 2 * k_rr ** 0.348 * U ** 0.66 * W ** 0.47 * G ** 0.022, 0.0)  # Eq. 26
    Y = pure_rolling_distance(a, D) / np.where(a > 0, a, 1.0)
    f = np.array(conformity)[None, :]
    Rd = 2 * f * D / (2 * f + 1)
    MC = np.where(loaded, 0.1 * mu_m * Q * a ** 2 / Rd * (1 - 5 * Y ** 3 + 3 * Y ** 5), 0.0)  # Eq. 29
    MER = np.where(loaded, 7.48e-7 * (D * 1e3 / 2) ** 0.33 * Q ** 1.33
                   * (1 - 3.519e-3 * np.maximum(kab - 1, 0) ** 0.8) * 1e-3, 0.0)
    FB = ball_to_ball_force_N
    MB = params.ball_friction * FB * D / 2
    alpha = ch.contact_angle_rad[:, SCREW]
    common = (MC.sum(axis=-1) + MER.sum(axis=-1) + MB) / dW
    roll = (FR[..., SCREW] + FR[..., NUT]) * dW * np.cos(alpha) / dm
    FS_s = common + FR[..., NUT] + roll + FB / 2                                            # Eq. 27
    FS_n = common + FR[..., SCREW] - roll - FB / 2                                          # Eq. 28
    F_s = FR[..., SCREW] + FS_s                                                             # Eq. 30
    R_s = dm / 2 - D / 2 * np.cos(alpha)
    torque = _per_speed(F_s * R_s, speed_shape, -1)                                         # Eq. 31
    parts = {
        "hydrodynamic_rolling": (FR[..., SCREW] + FR[..., NUT] + roll) * R_s,
        "curvature": MC.sum(axis=-1) / dW * R_s,
        "elastic_hysteresis": MER.sum(axis=-1) / dW * R_s,
        "ball_to_ball": (MB / dW + FB / 2) * R_s,
    }
    comps = {name: _per_speed(x, speed_shape, -1) for name, x in parts.items()}
    diagnostics = {"friction_coefficient": mu_m, "film_thickness_m": h, "film_density": Lam,
                   "sliding_force_nut_N": FS_n, "sliding_force_screw_N": FS_s}
    return torque, comps, diagnostics


def nut_friction_torque(model, ch, omega_rad_s, element_T: dict, *, friction_model: str | None = None,
                        friction_parameters: str | None = None, details: bool = False):
    """Total nut friction torque [N m] and its components for the model's friction options.

    ``omega_rad_s`` a float or an array of speeds (K,) [rad/s], all evaluated in one call: the torque
    and each component are floats for one speed, arrays (K,) for K. ``friction_model`` /
    ``friction_parameters`` override the model's options; ``details`` adds the per-contact diagnostics.
    """
    o = model.options
    fm = friction_model or o.friction_model
    adjusted = (friction_parameters or o.friction_parameters) == "adjusted"
    rig = model.rig
    if fm == "stribeck_table":
        t = rig.stribeck_table.torque_Nm_at(omega_rad_s)
        out = (t, {"stribeck_table": t})
        return out + ({},) if details else out
    th = rig.spindle.thread
    T_oil = o.lubricant_temperature_K if o.lubricant_temperature_K is not None else float(np.mean(element_T["nut"]))
    kw = {"ball_diameter_m": th.ball_diameter_m, "pitch_diameter_m": th.nominal_diameter_m,
              "conformity": (th.groove_conformity, rig.nuts.test_nut.groove_conformity),
              "helix_angle_rad": th.helix_angle_rad, "E_eff": model.E / (1 - model.nu ** 2), "lubricant": rig.lubricant,
              "lubricant_temperature_K": T_oil}
    if fm == "steinert":
        t, comps, diag = steinert(ch, omega_rad_s, params=rig.friction.steinert, adjusted=adjusted,
                                  limiting_shear_coefficient=o.limiting_shear_stress_coefficient, **kw)
    else:
        t, comps, diag = olaru(ch, omega_rad_s, params=rig.friction.olaru, adjusted=adjusted,
                               groove_depth_length_m=th.groove_depth_length_m,
                               ball_to_ball_force_N=o.ball_to_ball_force_N, **kw)
    return (t, comps, diag) if details else (t, comps)
