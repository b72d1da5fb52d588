"""Small FE helpers and the pendulum cycle of the thermal verification tests."""
from __future__ import annotations

import scipy.sparse as sp

from ballscrew_rig import PendulumCycle
from ballscrew_rig.units import RPM_TO_RAD_S
from ballscrew_thermal.assembly import body_matrices
from ballscrew_thermal.geometry import Body, subdivide


def pendulum(rig, rpm: float = 500.0) -> PendulumCycle:
    return PendulumCycle(0.5, rpm * RPM_TO_RAD_S, 100.0, 1.0, rig.nut_center_range_m()[0],
                         rig.spindle.thread.lead_m)


def annulus(r_in: float, r_out: float, z_len: float, n_r: int, n_z: int) -> Body:
    """A hollow cylinder meshed n_r x n_z (r_in may be 0: a solid rod)."""
    return Body("test", "test", subdivide([r_in, r_out], (r_out - r_in) / n_r, 1),
                subdivide([0.0, z_len], z_len / n_z, 1), [(r_in, r_out, 0.0, z_len)])


def steel_matrices(body: Body, k: float = 50.0, rho_c: float = 7850.0 * 470.0):
    cap, cond = body_matrices(body, k, rho_c)
    return cap, sp.csr_matrix(cond)
