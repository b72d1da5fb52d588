"""The lumped stand-in thermal model of the calibration tests (``model: helpers.lumped_model:LumpedTestModel``).

Cheap, with the call interface of ``ballscrew_thermal.ThermalModel.simulate``, and dependent on
every calibration parameter: enough to test the calibration machinery (swarm, Dask, checkpoints,
twin experiments), never physics of record.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy import linalg

from ballscrew_rig import PendulumCycle, Rig, ThermalParameterSet
from ballscrew_rig.units import RAD_S_TO_RPM


class LumpedTestModel:
    """Stand-in thermal model for tests of the calibration machinery (not physics of record).

    Ten lumped bodies (Biot << 1), each C_i dT_i/dt = sum_j G_ij (T_j - T_i) + h A_i (T_amb - T_i) + Q_i,
    stepped by implicit Euler with the fixed ``time_increment_s``. Heat inputs: fixed bearings
    ``fix_bearing_factor * M_fix |omega|``, loose bearings ``loose_bearing_factor * M_0 |omega|``
    (Palmgren, d_M^3, test_rig.md errata), nut-screw ``nut_screw_factor * M_nut |omega|`` (half into
    the nuts, half into the spindle), with |omega| the exact mean over each increment. Contact
    conductances are alpha * A with the parameter of the contact; ``internal_conduction``
    multiplies the spindle's axial conduction k A / L. Convection h = 10 W/m^2K (assumed).
    Same call interface as ``ballscrew_thermal.ThermalModel.simulate``.
    """

    BODIES = ("fixed_support", "loose_support", "spindle_fixed", "spindle_mid", "spindle_loose",
              "test_nut", "counter_nut", "socket", "table", "support_nut")
    SENSORS = {"T1": {"test_nut": 1.0}, "T2": {"test_nut": 0.8, "counter_nut": 0.2},
               "T3": {"support_nut": 1.0}, "T4": {"support_nut": 0.9, "table": 0.1},
               "T5": {"table": 0.7, "socket": 0.3}, "T6": {"table": 1.0}, "T7": {"table": 0.8, "ambient": 0.2},
               "T8": {"table": 0.4, "ambient": 0.6}, "T9": {"socket": 1.0}, "T10": {"socket": 0.8, "test_nut": 0.2},
               "T11": {"ambient": 1.0}, "T12": {"ambient": 1.0},
               "T13": {"loose_support": 1.0}, "T14": {"loose_support": 0.8, "spindle_loose": 0.2},
               "T15": {"fixed_support": 1.0}, "T16": {"fixed_support": 0.85, "spindle_fixed": 0.15},
               "T17": {"spindle_mid": 1.0}, "T18": {"spindle_mid": 0.7, "spindle_fixed": 0.3}}
    CONVECTION_W_m2K = 10.0

    def __init__(self, rig: Rig, params: ThermalParameterSet, time_increment_s: float = 1.0,
                 initial_temperature_K: float = 293.15) -> None:
        self.rig, self.params, self.dt = rig, params, float(time_increment_s)
        self.T0 = float(initial_temperature_K)
        steel = rig.steel
        rc = steel.density_kg_m3 * steel.specific_heat_J_kgK
        sp = rig.spindle
        d_s = sp.thread.nominal_diameter_m
        third = sp.length_m / 3.0
        vol = {
            "fixed_support": rig.component_volume_m3("fixed_bearing_support"),
            "loose_support": rig.component_volume_m3("loose_bearing_support"),
            "spindle_fixed": sp.volume_m3() / 3, "spindle_mid": sp.volume_m3() / 3,
            "spindle_loose": sp.volume_m3() / 3,
            "test_nut": rig.component_volume_m3("test_nut"), "counter_nut": rig.component_volume_m3("counter_nut"),
            "socket": rig.component_volume_m3("test_nut_socket"), "table": rig.component_volume_m3("test_nut_table"),
            "support_nut": rig.component_volume_m3("support_nut")}
        area = {
            "fixed_support": rig.component_free_surface_m2("fixed_bearing_support"),
            "loose_support": rig.component_free_surface_m2("loose_bearing_support"),
            "spindle_fixed": sp.free_surface_m2() / 3, "spindle_mid": sp.free_surface_m2() / 3,
            "spindle_loose": sp.free_surface_m2() / 3,
            "test_nut": rig.component_free_surface_m2("test_nut"),
            "counter_nut": rig.component_free_surface_m2("counter_nut"),
            "socket": rig.component_free_surface_m2("test_nut_socket"),
            "table": rig.component_free_surface_m2("test_nut_table"),
            "support_nut": rig.component_free_surface_m2("support_nut")}
        idx = {b: i for i, b in enumerate(self.BODIES)}
        self._idx = idx
        n = len(self.BODIES)
        cap = np.array([rc * vol[b] for b in self.BODIES])
        p = params
        dummy_f = rig.bearing_dummies["fixed_bearing_dummy"]
        a_bear = math.pi * dummy_f.inner_diameter_m * (dummy_f.z_end_m - dummy_f.z_start_m)
        nut = rig.nuts.test_nut
        a_bore = nut.bore_area_m2()
        a_face = math.pi / 4 * (nut.outer_diameter_m ** 2 - nut.inner_diameter_m ** 2)
        sock = rig.sockets["test_nut_socket"]
        a_sock = math.pi * sock.inner_diameter_m * nut.length_m
        a_table = sock.outer_diameter_m * sock.length_m
        base_f = rig.supports["fixed_bearing_support"].base_contact_area_m2
        base_l = rig.supports["loose_bearing_support"].base_contact_area_m2
        g_axial = p.internal_conduction * steel.conductivity_W_mK * math.pi / 4 * d_s ** 2 / third
        # series bearing-dummy path: dummy-spindle and dummy-support contacts
        g_bear = 1.0 / (1.0 / (p.alpha_bearings_spindle_W_m2K * a_bear) + 1.0 / (p.alpha_bearings_supports_W_m2K * 2 * a_bear))
        links = [("fixed_support", "spindle_fixed", g_bear), ("loose_support", "spindle_loose", g_bear),
                 ("spindle_fixed", "spindle_mid", g_axial), ("spindle_mid", "spindle_loose", g_axial),
                 ("test_nut", "spindle_mid", p.alpha_nut_screw_W_m2K * a_bore),
                 ("counter_nut", "spindle_mid", p.alpha_nut_screw_W_m2K * a_bore),
                 ("support_nut", "spindle_mid", p.alpha_nut_screw_W_m2K * rig.nuts.support_nut.bore_area_m2()),
                 ("test_nut", "counter_nut", p.alpha_nut_counternut_W_m2K * a_face),
                 ("test_nut", "socket", p.alpha_nut_socket_W_m2K * a_sock),
                 ("counter_nut", "socket", p.alpha_nut_socket_W_m2K * a_sock),
                 ("socket", "table", p.alpha_socket_support_W_m2K * a_table),
                 ("support_nut", "table", p.alpha_socket_support_W_m2K * 0.5 * a_table)]
        K = np.zeros((n, n))
        for a, b, g in links:
            i, j = idx[a], idx[b]
            K[i, i] += g
            K[j, j] += g
            K[i, j] -= g
            K[j, i] -= g
        self._g_amb = np.array([self.CONVECTION_W_m2K * area[b] for b in self.BODIES])
        self._g_amb[idx["fixed_support"]] += p.alpha_sink_W_m2K * base_f
        self._g_amb[idx["loose_support"]] += p.alpha_sink_W_m2K * base_l
        K += np.diag(self._g_amb)
        self._cap = cap
        self._lu = linalg.lu_factor(np.diag(cap / self.dt) + K)
        lb = rig.bearings.loose
        self._m_fix = rig.bearings.fixed.reference_torque_Nm * p.fix_bearing_factor
        self._loose = (lb.count * lb.f0 * lb.mean_diameter_mm ** 3 * p.loose_bearing_factor,
                       lb.grease_base_oil_viscosity_mm2_s)
        self.T = np.full(n, self.T0)
        self.time_s = 0.0

    def _loose_torque_Nm(self, omega: float) -> float:
        """Palmgren no-load torque of the loose bearings [N m] (test_rig.md errata, d_M^3)."""
        c, nu = self._loose
        nn = nu * abs(omega) * RAD_S_TO_RPM
        if nn <= 0:
            return 0.0
        return 1e-10 * c * (nn ** (2.0 / 3.0) if nn >= 2000 else 160.0)

    def sensor_values(self) -> dict[str, float]:
        out = {}
        for name, weights in self.SENSORS.items():
            out[name] = sum(w * (self._amb if b == "ambient" else self.T[self._idx[b]]) for b, w in weights.items())
        return out

    def simulate(self, cycle: PendulumCycle, duration_s: float, nut_friction_torque_Nm,
                 ambient_temperature_K: float, record_every_s: float) -> pd.DataFrame:
        """Run ``duration_s`` from the current state; table of T1..T18 [K] every ``record_every_s``."""
        self._amb = float(ambient_temperature_K)
        idx = self._idx
        steps = int(round(duration_s / self.dt))
        every = max(1, int(round(record_every_s / self.dt)))
        rows = [(self.time_s, self.sensor_values())]
        q = np.zeros(len(self.BODIES))
        grid = self.dt * np.arange(steps + 1)
        mean_speed = np.diff(np.asarray(cycle.angle_travelled(grid))) / self.dt
        torque = (np.asarray(nut_friction_torque_Nm(mean_speed), dtype=float) if callable(nut_friction_torque_Nm)
                  else np.full(steps, float(nut_friction_torque_Nm)))
        mnut_all = torque * self.params.nut_screw_factor
        for k in range(1, steps + 1):
            t0 = self.time_s
            w = float(mean_speed[k - 1])
            q[:] = 0.0
            q[idx["fixed_support"]] = self._m_fix * w
            q[idx["loose_support"]] = self._loose_torque_Nm(w) * w
            q_nut = mnut_all[k - 1] * w
            q[idx["test_nut"]] += 0.25 * q_nut
            q[idx["counter_nut"]] += 0.25 * q_nut
            q[idx["spindle_mid"]] += 0.5 * q_nut
            rhs = self._cap / self.dt * self.T + q + self._g_amb * self._amb
            self.T = linalg.lu_solve(self._lu, rhs)
            self.time_s = t0 + self.dt
            if k % every == 0:
                rows.append((self.time_s, self.sensor_values()))
        frame = pd.DataFrame([r[1] for r in rows])
        frame.insert(0, "time_s", [r[0] for r in rows])
        return frame
