"""The sensor plot shows every virtual sensor exactly once (thesis §3.2: T1..T18)."""
from ballscrew_rig.vocabulary import SENSOR_GROUPS
from ballscrew_cosim.coupling.protocol import SENSOR_NAMES


def test_every_sensor_in_exactly_one_panel():
    shown = [name for _, names in SENSOR_GROUPS for name in names]
    assert sorted(shown) == sorted(SENSOR_NAMES) and len(shown) == 18
