"""The mechanical FMU's result is a function of its inputs, not of what it solved before: the same
final inputs on a fresh instance and on one that has solved other states give the same
displacement and preload to 1e-9 relative (the Newton iteration is polished to round-off past the
force criterion, so the start vector does not show). Through FMPy, as a host meets the FMU, and
on the model objects."""
from __future__ import annotations

import numpy as np
import pytest

from ballscrew_cosim.coupling.protocol import COUPLING_COMPONENTS
from ballscrew_cosim.coupling.sides import make_sides
from ballscrew_cosim.coupling.fmu_sides import make_fmu_sides

pytestmark = [pytest.mark.slow, pytest.mark.fmu]

REL = 1e-9


def _temperatures(thermal, dT: float) -> dict:
    """The thermal side's coupling temperatures, warmed by a profile of ``dT`` along each component."""
    base = thermal.coupling_temperatures()
    return {k: base[k] + dT * np.linspace(0.5, 1.0, len(base[k])) for k in COUPLING_COMPONENTS}


def _solve(mechanical, temps, load_N, position_m):
    mechanical.set_inputs(temps, load_N, 52.36, position_m, 293.15)
    return mechanical.solve(balls=False)


@pytest.mark.parametrize("backend", ["fmu", "inprocess"])
def test_the_same_inputs_give_the_same_result_whatever_came_before(built_fmus, quick_scenario, backend):
    fmu_dir = next(iter(built_fmus.values())).parent

    def sides():
        if backend == "fmu":
            return make_fmu_sides(quick_scenario, fmu_dir)[:2]
        return make_sides(quick_scenario, backend)[:2]

    z = quick_scenario.cycle().nut_position(0.0)
    fresh_thermal, fresh = sides()
    used_thermal, used = sides()
    try:
        final = _temperatures(fresh_thermal, 4.0)
        a = _solve(fresh, final, 2000.0, z + 0.1)
        _solve(used, _temperatures(used_thermal, 1.0), 0.0, z)           # other states first
        _solve(used, _temperatures(used_thermal, 7.0), 5000.0, z + 0.05)
        b = _solve(used, final, 2000.0, z + 0.1)
        assert b.displacement_m == pytest.approx(a.displacement_m, rel=REL)
        assert b.preload_force_N == pytest.approx(a.preload_force_N, rel=REL)
        assert b.spindle_windup_m == pytest.approx(a.spindle_windup_m, rel=1e-6)
    finally:
        for side in (fresh_thermal, fresh, used_thermal, used):
            side.close()
