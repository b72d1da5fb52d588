"""The load jobs of the mechanical model: preprocessor (preload), Static Equilibrium, Static Implicit /
Static Explicit (MTPlus, thesis §2.3.1, Figs. 9, 10).

Each job takes the :class:`.model.MechanicalModel` (its options, structure and solver counters) and a
:class:`.configuration.Configuration`; sign convention: a positive axial load pushes the test nut towards
the motor (-z).
"""
from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla

from . import assembly, sensor, thermal_loads
from .beams import UZ
from .equilibrium import ConvergenceError, ball_forces, newton


def spacer_load(model, cfg, overlap_m: float, nR: int) -> np.ndarray:
    """The spacer's force pair for an overlap ``overlap_m`` [m] on the retained DOFs [N]."""
    f = np.zeros(nR)
    F = model.structure.spacer_stiffness_N_m * overlap_m
    f[cfg.spacer_tn] -= F
    f[cfg.spacer_cn] += F
    return f


def spacer_force(model, cfg, u, overlap_m) -> float:
    """Spacer compression force = preload force [N]."""
    return model.structure.spacer_stiffness_N_m * (overlap_m - (u[cfg.spacer_cn] - u[cfg.spacer_tn]))


def _newton(model, cfg, K, f, u0, label, **kwargs):
    return newton(cfg, K, f, u0, label, options=model.options, counts=model.solver_counts, **kwargs)


def preload_start(model, cfg) -> np.ndarray:
    """Start vector of the preload equilibrium: the previous configuration's (a state of the same
    problem: cold, preload only), else both nuts shifted by the single-ball Hertz approach under the
    preload. A warm state would carry the thermal expansion of the spindle (tens of um) into a solve
    without thermal loads, far outside Newton's basin."""
    rig, tn = model.rig, model.rig.nuts.test_nut
    bs = cfg.balls
    a0 = math.radians(tn.contact_angle_deg)
    helix = rig.spindle.thread.helix_angle_rad
    # always evaluated: it also sets the start of the balls' ellipticity iteration (warm start)
    _, _, Kc = bs.contact_constants(np.full(bs.n, a0))
    Q0 = rig.preload.force_N / (tn.balls * math.sin(a0) * math.cos(helix))
    delta_a = (Q0 / Kc.mean()) ** (2 / 3) / (math.sin(a0) * math.cos(helix))
    if model._last_state is not None:
        return assembly.remap(model.structure, cfg, *model._last_state)
    u0 = np.zeros(len(cfg.R))
    g2r = assembly.global_to_retained(model.n_dofs, cfg.R)
    for sign, name in ((-1.0, "nut"), (1.0, "counternut")):
        b = model.bodies[name]
        u0[g2r[b.dof(np.arange(b.n_nodes), UZ)]] = sign * delta_a
    return u0


def preload_equilibrium(model, cfg) -> None:
    """MTPlus Preprocessor + Static Equilibrium of the preload at the assembly temperature (Fig. 9, 10).

    The spacer first acts as a pair of forces equal to the preload (force controlled); the
    spacer overlap that gives exactly this force is then frozen, and from then on the spacer is
    the very stiff spring that carries the preload (§2.3.1). Sets the configuration's overlap and
    cold state, and the model's last preload state (the next configuration's start).
    """
    P = model.rig.preload.force_N
    u0 = preload_start(model, cfg)
    f = np.zeros(len(cfg.R))
    f[cfg.spacer_tn] -= P
    f[cfg.spacer_cn] += P
    # the preprocessor starts from a rough estimate: it gets at least 50 iterations
    u, *_ = _newton(model, cfg, cfg.S, f, u0, "Static Equilibrium (preload)",
                    max_iterations=max(50, model.options.max_iterations))
    cfg.spacer_overlap_m = P / model.structure.spacer_stiffness_N_m + (u[cfg.spacer_cn] - u[cfg.spacer_tn])
    cfg.u_cold[round(model.assembly_temperature_K, 9)] = u
    cfg.u_warm = u.copy()
    model._last_state = assembly.full_state(model.structure, cfg, u)


def static_equilibrium(model, cfg, element_T: dict, u_start):
    """Static Equilibrium (Fig. 10): preload and thermal loads, in ``thermal_increments`` steps.

    Returns u, ball state, iterations, residual [N], condensed thermal load, spacer elongation [m],
    global thermal load and the last tangent factor.
    """
    fR_th, f_glob, elong = thermal_loads.thermal_load(model, cfg, element_T)
    thermal_loads.set_radial_expansion(model, cfg, element_T)
    n_inc = model.options.thermal_increments
    u = u_start
    iters = 0
    res = 0.0
    st = factor = None
    for i in range(1, n_inc + 1):
        s = i / n_inc
        f = s * fR_th + spacer_load(model, cfg, cfg.spacer_overlap_m + s * elong, len(cfg.R))
        u, st, it, res, factor = _newton(model, cfg, cfg.S_spacer, f, u,
                                         f"Static Equilibrium (thermal increment {i}/{n_inc})", factor=factor,
                                         polish=i == n_inc)
        iters += it
    return u, st, iters, res, fR_th, elong, f_glob, factor


def _explicit_step(cfg, u, load_step: np.ndarray, out_of_balance: np.ndarray) -> np.ndarray:
    """One Static Explicit step: the tangent at the step's start, no iteration; the out-of-balance
    force of the state reached is added to the increment (equilibrium correction, Bathe, Finite
    Element Procedures, §8.4.1), so the error does not accumulate over the steps."""
    _, fb, Jb = ball_forces(cfg, u, True)
    J = cfg.S_spacer + Jb
    rhs = load_step + (out_of_balance - cfg.S_spacer @ u - fb)
    if cfg.T is not None:
        dq = np.linalg.solve(cfg.T.T @ J @ cfg.T, cfg.T.T @ rhs)
        return u + cfg.T @ dq
    return u + sla.cho_solve(sla.cho_factor(J, check_finite=False), rhs, check_finite=False)


def _check_explicit_residual(model, cfg, res: float, axial_load_N: float, steps: int) -> None:
    """Refuse a Static Explicit result out of equilibrium by more than ``explicit_residual_tolerance_N``:
    the tangent of each step's start misses the stiffness change within the step (contacts lifting
    off, the Hertz stiffening), and nothing corrects the drift."""
    tol = model.options.explicit_residual_tolerance_N
    if not res <= tol:
        raise ConvergenceError(
            f"mechanical model: Static Explicit with load_steps = {steps} ends {res:.4g} N out of "
            f"equilibrium at {axial_load_N:.6g} N (explicit_residual_tolerance_N = {tol:g} N; nut position "
            f"{cfg.nut_position_m:.4f} m); allowed: more load_steps, or load_job static_implicit")


def external_load_job(model, cfg, u_eq, f_eq, axial_load_N, *, job, steps, factor=None):
    """Static Implicit / Static Explicit (Fig. 10) from the Static Equilibrium state ``u_eq`` under
    the load ``f_eq``, in ``steps`` equal load steps. Returns u, ball state, iterations, residual [N]
    and the state after each step."""
    e_load = np.zeros(len(cfg.R))
    e_load[cfg.load_tn] = -1.0  # positive load pushes the test nut towards the motor (-z)
    u = u_eq
    iters = 0
    history = []
    for k in range(1, steps + 1):
        F = axial_load_N * k / steps
        if job == "static_implicit":
            # secant predictor from the two previous steps (equal partial loads)
            start = u if k == 1 else 2 * u - (history[-2] if k > 2 else u_eq)
            u, _, it, _, factor = _newton(model, cfg, cfg.S_spacer, f_eq + F * e_load, start,
                                          f"Static Implicit load step {k}/{steps} ({F:.6g} N)",
                                          factor=factor, polish=k == steps)
            iters += it
        else:
            F_prev = axial_load_N * (k - 1) / steps
            u = _explicit_step(cfg, u, (axial_load_N / steps) * e_load, f_eq + F_prev * e_load)
            iters += 1
        history.append(u.copy())
    st, fb, _ = ball_forces(cfg, u, False)
    r = f_eq + axial_load_N * e_load - cfg.S_spacer @ u - fb
    if cfg.T is not None:
        r = cfg.T.T @ r
    res = float(np.max(np.abs(r)))
    if job == "static_explicit":
        _check_explicit_residual(model, cfg, res, axial_load_N, steps)
    return u, st, iters, res, history


def cold_reference(model, cfg, initial_temperature_K: float) -> np.ndarray:
    """Preloaded, unloaded state at the uniform initial temperature (cached per temperature),
    with its raw sensor reading."""
    key = round(initial_temperature_K, 9)
    if key not in cfg.u_cold or key not in cfg.sensor_cold:
        element_T = thermal_loads.uniform(model.bodies, initial_temperature_K)
        u_start = cfg.u_cold[round(model.assembly_temperature_K, 9)]
        if key in cfg.u_cold:
            u, f_glob = cfg.u_cold[key], thermal_loads.thermal_load(model, cfg, element_T)[1]
        else:
            u, *_, f_glob, _ = static_equilibrium(model, cfg, element_T, u_start)
        cfg.u_cold[key] = u
        field = assembly.spindle_field(model.structure, cfg, u, f_glob)
        cfg.sensor_cold[key] = sensor.sensor_raw(model.rig, model.spindle, cfg, u, field)
    return cfg.u_cold[key]
