"""Rigid-ring ball-set solver: one rigid inner body against a fixed outer body (verification tool).

It uses the very contact functions of the beam model (:func:`.balls.evaluate_balls`), so the
ISO/TS 16281 bearing oracle and the rigid single-nut closed form check those functions. The inner
body has the generalised displacement q = (u_x, u_y, u_z, phi_x, phi_y, phi_z); a point p of it moves
by u + phi x p.
"""
from __future__ import annotations

import numpy as np

from .balls import BallSet, evaluate_balls


def rigid_body_operator(points) -> np.ndarray:
    """(n, 3, 6) map from q to the displacement u + phi x p of each point p."""
    p = np.asarray(points, float)
    n = p.shape[0]
    B = np.zeros((n, 3, 6))
    B[:, :, :3] = np.eye(3)
    # phi x p = -[p]x phi
    B[:, 0, 4], B[:, 0, 5] = p[:, 2], -p[:, 1]
    B[:, 1, 3], B[:, 1, 5] = -p[:, 2], p[:, 0]
    B[:, 2, 3], B[:, 2, 4] = p[:, 1], -p[:, 0]
    return B


def solve_rigid_ring(bs: BallSet, load, free_dofs=(0, 1, 2, 3, 4), q0=None, tol_N=1e-9, max_iter=200):
    """Displacement of the rigid inner body (screw / inner ring) under an external load.

    Parameters
    ----------
    bs
        Balls between the inner body (screw curvature centres) and the fixed outer body.
    load
        (6,) external force and moment on the inner body [N, N m].
    free_dofs
        Which components of q are free (the others stay 0).
    q0
        Start value; default a small displacement along the load.

    Returns
    -------
    q, state
        The converged displacement [m, rad] and the ball state.
    """
    load = np.asarray(load, float)
    free = np.array(free_dofs)
    B = rigid_body_operator(bs.centre_screw)[:, :, free]
    q = np.zeros(len(free)) if q0 is None else np.asarray(q0, float)[free].copy()
    if q0 is None:
        scale = np.where(free < 3, 1e-6, 1e-5)
        q = scale * np.sign(load[free] + 1e-300)
    f = load[free]

    def residual(qv):
        st = evaluate_balls(bs, np.einsum("nij,j->ni", B, qv))
        # ball pushes the inner body with -Q e
        return f - np.einsum("nij,ni->j", B, st.force_on_ball_pair), st

    r, st = residual(q)
    for _ in range(max_iter):
        if np.max(np.abs(r)) < tol_N:
            return _full(q, free), st
        J = np.einsum("nia,nij,njb->ab", B, st.tangent, B)
        J += 1e-12 * np.trace(J) / len(free) * np.eye(len(free)) + np.eye(len(free)) * 1e-3
        dq = np.linalg.solve(J, r)
        t = 1.0
        norm0 = np.linalg.norm(r)
        while True:
            r_new, st_new = residual(q + t * dq)
            if np.linalg.norm(r_new) < norm0 or t < 1e-6:
                break
            t *= 0.5
        q, r, st = q + t * dq, r_new, st_new
    raise RuntimeError(f"rigid-ring solver did not converge: residual {np.max(np.abs(r)):.3e} N")


def _full(q, free):
    out = np.zeros(6)
    out[free] = q
    return out


def radial_bearing(n_balls, ball_diameter_m, pitch_diameter_m, inner_groove_radius_m, outer_groove_radius_m,
                   compliance_1_Pa, *, contact_angle_deg=0.0, clearance_m=0.0) -> BallSet:
    """Ball set of a single-row ball bearing, ball 0 at azimuth 0 (the x axis)."""
    from .balls import helical_ball_set
    psi = 2 * np.pi * np.arange(n_balls) / n_balls
    bs = helical_ball_set(np.zeros(n_balls), psi, 1.0, ball_diameter_m=ball_diameter_m,
                          pitch_diameter_m=pitch_diameter_m,
                          conformity_screw=inner_groove_radius_m / ball_diameter_m,
                          conformity_nut=outer_groove_radius_m / ball_diameter_m,
                          contact_angle_deg=contact_angle_deg, helix_angle_rad=0.0,
                          compliance_1_Pa=compliance_1_Pa)
    bs.clearance_m = clearance_m
    return bs
