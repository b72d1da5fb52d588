"""Load tests are solved where the nut stands: the cold test where the cycle starts (the nut parked
before the run), the warm test where the cycle has the nut at the end of the run;
``load_cases.nut_position_m`` puts both at one position."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from ballscrew_cosim.coupling.plan import CouplingPlan
from ballscrew_cosim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]


def _scenario(tmp: Path, **changes):
    doc = yaml.safe_load((ROOT / "scenarios" / "quick.yaml").read_text())
    for key, value in changes.items():
        node = doc
        *path, leaf = key.split(".")
        for part in path:
            node = node.setdefault(part, {})
        node[leaf] = value
    path = tmp / "s.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return load_scenario(path)


@pytest.mark.parametrize("duration_s, start_mm", [(300.0, None), (437.0, 700.0), (10800.0, 660.0)])
def test_cold_at_the_cycle_start_warm_where_it_ends(tmp_path, duration_s, start_mm):
    changes = {"duration_s": duration_s, "outputs.record_every_s": 1.0}
    if start_mm is not None:
        changes["operating_cycle.start_position_mm"] = start_mm
    sc = _scenario(tmp_path, **changes)
    cycle = sc.cycle()
    cold, warm = sc.load_case_nut_positions_m
    # the pendulum cycle's own position function (ballscrew_rig.cycle, tested against its kinematics)
    assert cold == cycle.nut_position(0.0)
    assert warm == cycle.nut_position(duration_s)
    assert cold == pytest.approx(start_mm / 1000.0 if start_mm else sc.rig_data.parking_position_m(), abs=1e-12)
    plan = CouplingPlan.from_scenario(sc)
    assert (plan.cold_load_case_position_m, plan.warm_load_case_position_m) == (cold, warm)


def test_the_key_puts_both_tests_at_one_position(tmp_path):
    sc = _scenario(tmp_path, **{"load_cases.nut_position_m": 0.8})
    assert sc.load_case_nut_positions_m == (0.8, 0.8)


def test_the_nut_carries_the_load_less_the_rig_offset(tmp_path):
    """Rig ``load_test.force_offset_N`` F0: the nut's balls carry F - F0 of a load-sensor reading F."""
    overlay = tmp_path / "ov.yaml"
    overlay.write_text("values:\n  load_test.force_offset_N: {value: 150.0, source: 'assumed: test'}\n")
    sc = _scenario(tmp_path, rig_overlay=str(overlay))
    plan = CouplingPlan.from_scenario(sc)
    assert plan.nut_loads_N == tuple(f - 150.0 for f in plan.loads_N)
