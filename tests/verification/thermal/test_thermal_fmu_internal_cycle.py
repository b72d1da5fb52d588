"""The thermal FMU's internal-cycle mode is ``ThermalModel.simulate`` stepped chunk by chunk: the
friction curve comes in as ``nut_friction_curve.torque[k]`` (start values: the measured
Stribeck table) at the constant outputs ``nut_friction_curve.speed[k]``."""
from __future__ import annotations

import math
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from ballscrew_rig import PendulumCycle
from ballscrew_rig.friction_curve import FRICTION_CURVE_VARIABLE, FrictionCurve, friction_curve_speeds_rad_s
from ballscrew_rig.vocabulary import SENSOR_NAMES
from ballscrew_thermal import ThermalModel

pytestmark = [pytest.mark.slow, pytest.mark.fmu]

RPM = 2 * math.pi / 60
STEP_S = 7.0
"""Communication step: 7 thermal increments, so the cycle's ramps and dwells fall inside steps."""


def _cycle(rig) -> PendulumCycle:
    return PendulumCycle(0.5, 500 * RPM, 356 * RPM, 0.5, rig.nut_center_range_m()[0], rig.spindle.thread.lead_m)


def _cycle_parameters(cycle: PendulumCycle) -> dict:
    return {"internal_cycle": True, "cycle_travel_length": cycle.travel_length_m,
            "cycle_max_speed": cycle.max_speed_rad_s, "cycle_acceleration": cycle.acceleration_rad_s2,
            "cycle_dwell": cycle.dwell_s, "cycle_start_position": cycle.start_position_m}


def test_curve_variables_are_the_rig_curve(built_fmus, rig):
    """K inputs nut_friction_curve.torque[k] [N.m] whose start values are FrictionCurve.measured (the
    measured table at the curve speeds, exact), K constant outputs nut_friction_curve.speed[k]
    [rad/s] = friction_curve_speeds_rad_s(rig) (to the 16 digits modelDescription.xml keeps); no
    parameter internal_stribeck_friction any more."""
    md = read_model_description(str(built_fmus["BallScrewThermal"]))
    by_name = {v.name: v for v in md.modelVariables}
    speeds = friction_curve_speeds_rad_s(rig)
    measured = FrictionCurve.measured(rig)
    assert "internal_stribeck_friction" not in by_name
    for k in range(speeds.size):
        torque, speed = by_name[f"{FRICTION_CURVE_VARIABLE}.torque[{k + 1}]"], by_name[f"{FRICTION_CURVE_VARIABLE}.speed[{k + 1}]"]
        assert (torque.causality, speed.causality, speed.variability) == ("input", "output", "constant")
        assert float(torque.start) == pytest.approx(measured.torques_Nm[k], rel=1e-15)
        assert float(speed.start) == pytest.approx(speeds[k], rel=1e-15)
    assert f"{FRICTION_CURVE_VARIABLE}.torque[{speeds.size + 1}]" not in by_name


@pytest.mark.parametrize("scale", [None, "steep"])
def test_internal_cycle_mode_equals_simulate(built_fmus, rig, scale, tmp_path):
    """fmpy simulate_fmu in internal-cycle mode (7 s communication steps, 210 s) against one
    ThermalModel.simulate of the same cycle and curve: every sensor at every communication point to
    1e-9 K. scale None: the start values (the measured curve); "steep": curve inputs set to a torque
    rising 4x over the curve speeds (the FMU follows its inputs, not the rig's table). The FMU is
    unpacked whole (simulate_fmu of the .fmu file unpacks only binaries and resources, and the
    loader reads modelDescription.xml for the GUID)."""
    cycle = _cycle(rig)
    measured = FrictionCurve.measured(rig)
    curve = measured if scale is None else \
        FrictionCurve(measured.speeds_rad_s, measured.torques_Nm * np.linspace(1.0, 4.0, measured.speeds_rad_s.size))
    start = _cycle_parameters(cycle)
    if scale is not None:
        start.update({f"{FRICTION_CURVE_VARIABLE}.torque[{k + 1}]": float(v) for k, v in enumerate(curve.torques_Nm)})
    duration = 30 * STEP_S
    zipfile.ZipFile(built_fmus["BallScrewThermal"]).extractall(tmp_path)
    res = simulate_fmu(str(tmp_path), start_time=0.0, stop_time=duration, output_interval=STEP_S,
                       start_values=start, output=list(SENSOR_NAMES), fmi_type="CoSimulation")
    model = ThermalModel(rig, rig.thermal_parameters.calibrated, time_increment_s=1.0)
    log = model.simulate(cycle, duration, curve, 293.15, record_every_s=STEP_S)
    assert np.allclose(res["time"], log["time_s"], rtol=0, atol=1e-9)
    diff = max(np.abs(res[s] - log[s].to_numpy()).max() for s in SENSOR_NAMES)
    assert diff < 1e-9, diff
    assert log["T1"].iloc[-1] - log["T1"].iloc[0] > 0.01       # heated: the comparison means something
