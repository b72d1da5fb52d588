"""What the mechanical model reports as displacement, and what the rig's sensor reads (thesis §3.1, §3.2, §6.5).

``displacement_m``: the test nut relative to the screw thread at its centre (spindle u_z - P phi_z / 2 pi),
positive towards the motor; ``spindle_windup_m``: the thread's axial shift by the spindle's twist; the
sensor reading of rig section ``displacement_sensor``. All zero at the cold, preloaded, unloaded state.
"""
from __future__ import annotations

import math

import numpy as np

from .beams import RZ, UZ


def thread_shift_per_rad_m(thread) -> float:
    """Axial shift of a right-hand thread (theta = 2 pi z / P) turned by one radian, P / (2 pi) [m]."""
    return thread.lead_m / (2 * math.pi)


def output_operators(rig, structure, g2r: np.ndarray, nut_position_m: float, load_tn: int) -> dict:
    """Row operators on the retained DOFs (``g2r``: global -> R index): ``under_nut_op`` (spindle u_z
    under the test-nut centre minus the nut's u_z, MTPlus), ``disp_op`` (the thread point there instead
    of the spindle axis) and ``touch_op`` (the test nut's u_z at the sensor's touch point)."""
    s, tnb = structure.spindle, structure.bodies["nut"]
    nR = int(np.max(g2r)) + 1
    e, w = s.locate([nut_position_m])
    under_nut_op = np.zeros(nR)
    under_nut_op[load_tn] -= 1.0
    under_nut_op[g2r[s.dof(e[0], UZ)]] += 1 - w[0]
    under_nut_op[g2r[s.dof(e[0] + 1, UZ)]] += w[0]
    # a right-hand thread (theta = 2 pi z / P) turned by phi_z moves axially by -P phi_z / (2 pi)
    # where it meets a non-rotating nut: the thread point next to the nut rides along
    disp_op = under_nut_op.copy()
    for node, weight in ((e[0], 1 - w[0]), (e[0] + 1, w[0])):
        i_rz = g2r[s.dof(node, RZ)]
        if i_rz >= 0:  # a held rotation does not move the thread
            disp_op[i_rz] -= weight * thread_shift_per_rad_m(rig.spindle.thread)
    touch_e, touch_w = tnb.locate([rig.displacement_sensor.touch_point_z_m])
    touch_op = np.zeros(nR)
    touch_op[g2r[tnb.dof(touch_e[0], UZ)]] += 1 - touch_w[0]
    touch_op[g2r[tnb.dof(touch_e[0] + 1, UZ)]] += touch_w[0]
    return {"disp_op": disp_op, "under_nut_op": under_nut_op, "touch_op": touch_op}


def displacement_and_windup(cfg, u_R: np.ndarray, u_ref: np.ndarray) -> tuple[float, float]:
    """``displacement_m`` and ``spindle_windup_m`` of state ``u_R`` against the reference ``u_ref`` [m]."""
    displacement = float(cfg.disp_op @ u_R - cfg.disp_op @ u_ref)
    return displacement, float(cfg.under_nut_op @ (u_R - u_ref)) - displacement


def thread_axial_displacement_m(rig, spindle, z_m: float, spindle_field: np.ndarray) -> float:
    """Axial displacement of the thread where a non-rotating nut at ``z_m`` meets it [m]:
    u_z - P phi_z / (2 pi) of the spindle there (right-hand thread, theta = 2 pi z / P)."""
    u_z = float(np.interp(z_m, spindle.node_z_m, spindle_field[:, UZ]))
    phi_z = float(np.interp(z_m, spindle.node_z_m, spindle_field[:, RZ]))
    return u_z - thread_shift_per_rad_m(rig.spindle.thread) * phi_z


def sensor_raw(rig, spindle, cfg, u_R: np.ndarray, spindle_field: np.ndarray) -> float:
    """Thread under the support nut's centre minus the test nut's u_z at the touch point [m]
    (positive: the test nut moved towards the motor relative to the support nut). The support
    nut is not in the mechanical model (§6.1) and carries no load: it rides the thread, so it
    follows the thread's axial motion, spindle twist included."""
    z_support = cfg.nut_position_m + rig.nuts.support_nut.center_offset_m
    return thread_axial_displacement_m(rig, spindle, z_support, spindle_field) - float(cfg.touch_op @ u_R)


def sensor_reading(rig, spindle, cfg, u_R: np.ndarray, spindle_field: np.ndarray, *, initial_temperature_K: float,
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
    sensor = rig.displacement_sensor
    if sensor.mount == "thread_at_test_nut":
        return displacement_m
    key = round(initial_temperature_K, 9)
    holder_alpha = rig.materials[sensor.holder_material].thermal_expansion_1_K
    growth = holder_alpha * (holder_temperature_K - initial_temperature_K) * sensor.holder_length_m
    return sensor_raw(rig, spindle, cfg, u_R, spindle_field) - cfg.sensor_cold[key] + growth
