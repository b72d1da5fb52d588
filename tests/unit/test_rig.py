"""The rig file: every number has a source, derived counts agree, geometry is plausible.

References: thesis Table 9 (168 balls), §4.2.2 (156 equal-area segments).
"""
from __future__ import annotations

import math

import pytest
import yaml

from ballscrew_rig import UserInputError, load_rig
from ballscrew_rig.rig import DESCRIPTIVE_KEYS, strip_sources


def _leaves_without_source(node, path=""):
    """Numbers in the raw YAML that are not inside a {value, source} pair."""
    if isinstance(node, dict):
        if set(node) == {"value", "source"}:
            return [] if isinstance(node["source"], str) and node["source"].strip() else [path]
        out = []
        for k, v in node.items():
            if k not in DESCRIPTIVE_KEYS:
                out += _leaves_without_source(v, f"{path}.{k}")
        return out
    if isinstance(node, list):
        return [p for i, v in enumerate(node) for p in _leaves_without_source(v, f"{path}[{i}]")]
    if isinstance(node, (int, float)) and not isinstance(node, bool):
        return [path]
    return []


def test_every_number_has_a_source(rig_path):
    raw = yaml.safe_load(rig_path.read_text())
    assert _leaves_without_source(raw) == []  # every value carries a source


def test_sources_use_the_documented_vocabulary(rig):
    prefixes = ("thesis", "catalogue", "assumed", "calibrated", "definition")
    bad = {k: v for k, v in rig.sources.items() if not v.startswith(prefixes)}
    assert bad == {}  # test_rig.md: thesis / catalogue / assumed / calibrated


def test_number_without_source_is_refused():
    with pytest.raises(UserInputError, match=r"spindle.length_m.*has no source"):
        strip_sources({"spindle": {"length_m": 1.5}})


def test_balls_per_nut_times_two_is_168(rig):
    assert rig.nuts.test_nut.balls == rig.nuts.counter_nut.balls == 84
    assert rig.balls_total == 168  # thesis Table 9: 168 loaded balls


def test_lead_and_helix_are_consistent(rig):
    th = rig.spindle.thread
    # helix angle from lead and nominal diameter: tan(phi) = P / (pi d_m)
    assert math.tan(th.helix_angle_rad) == pytest.approx(th.lead_m / (math.pi * th.nominal_diameter_m), rel=1e-12)
    for nut in (rig.nuts.test_nut, rig.nuts.counter_nut, rig.nuts.support_nut):
        # the balls of one turn fit on one helix turn (no overlap of 6 mm balls)
        assert nut.balls_per_turn * th.ball_diameter_m <= th.helix_length_per_turn_m
        # ... but fill it (no more than one ball missing: a loaded turn of a recirculating nut)
        assert (nut.balls_per_turn + 1) * th.ball_diameter_m > th.helix_length_per_turn_m
        # the loaded turns fit inside the nut body: turns x lead <= length
        assert nut.turns * th.lead_m <= nut.length_m
    # contact angles and conformities agree between screw and nuts
    assert rig.nuts.test_nut.contact_angle_deg == th.contact_angle_deg


def test_ball_tracks_across_spacer_19_mm_apart(rig):
    """Thesis §6.5: balls next to the preload spring near 1231 and 1250 mm (19 mm apart)."""
    th = rig.spindle.thread
    gap = rig.nuts.counter_nut.center_offset_m - rig.nuts.test_nut.turns * th.lead_m
    assert gap == pytest.approx(0.019, abs=1e-9)


def test_156_segments_tile_the_travel_region(rig):
    tr = rig.spindle.travel_region
    edges = tr.segment_edges_m
    assert len(edges) == tr.segments + 1 == 157  # thesis §4.2.2
    assert edges[0] == tr.z_start_m and edges[-1] == pytest.approx(tr.z_end_m, abs=1e-15)
    widths = [b - a for a, b in zip(edges, edges[1:])]
    assert min(widths) > 0  # in position order, strictly increasing (thesis Table 2 trap)
    d = rig.spindle.section("thread").outer_diameter_m
    areas = [math.pi * d * w for w in widths]
    assert max(areas) - min(areas) < 1e-12 * max(areas)  # equal area
    assert sum(widths) == pytest.approx(tr.z_end_m - tr.z_start_m, rel=1e-12)  # no gap, no overlap


def test_nut_system_fits_in_travel_region(rig):
    lo, hi = rig.nut_center_range_m()
    assert hi - lo >= 0.5  # room for the 500 mm pendulum travel of the reference scenarios


@pytest.mark.parametrize("name, mass_range_kg", [
    ("spindle", (12.0, 16.0)),            # rho pi/4 d^2 L ~ 7850 * pi/4 * 0.04^2 * 1.32 + journals
    ("test_nut", (0.5, 3.0)),             # catalogue 40 x 10 flange nuts weigh about 1-2 kg
    ("counter_nut", (0.3, 3.0)),
    ("support_nut", (0.5, 3.0)),
    ("test_nut_socket", (2.0, 20.0)),
    ("test_nut_table", (5.0, 40.0)),
    ("fixed_bearing_support", (5.0, 30.0)),
    ("loose_bearing_support", (3.0, 30.0)),
    ("fixed_bearing_dummy", (0.5, 3.0)),  # ZKLF3080 catalogue mass 0.95 kg each, two of them
    ("loose_bearing_dummy", (0.2, 1.0)),  # 6206 catalogue mass 0.2 kg each, two of them
])
def test_masses_positive_and_plausible(rig, name, mass_range_kg):
    lo, hi = mass_range_kg
    assert lo <= rig.component_mass_kg(name) <= hi


def test_surfaces_positive_for_every_component(rig):
    for name in rig.component_names():
        area = rig.component_free_surface_m2(name)
        volume = rig.component_volume_m3(name)
        assert area > 0 and volume > 0
        # surface-to-volume ratio between a 0.5 m cube (12/m) and a 5 mm plate (400/m)
        assert 5.0 < area / volume < 500.0, name


def test_rig_info_prints_masses(rig_path, capsys):
    from ballscrew_cosim.cli import main

    assert main(["rig-info", str(rig_path)]) == 0
    out = capsys.readouterr().out
    assert "spindle" in out and "168" in out and "mass [kg]" in out


def test_rig_with_bad_value_names_key(tmp_path, rig_path):
    text = rig_path.read_text().replace("force_N: {value: 2500.0", "force_N: {value: -5.0")
    bad = tmp_path / "rig.yaml"
    bad.write_text(text)
    with pytest.raises(UserInputError, match=r"preload.force_N.*-5.0.*greater than 0"):
        load_rig(bad)


def test_every_assumed_value_gives_its_reason(rig):
    """test_rig.md: an assumed value is a modelling decision a user can see: it says why."""
    bare = sorted(k for k, v in rig.sources.items()
                  if v.startswith("assumed") and len(v.partition(":")[2].strip()) < 8)
    assert bare == []


# -- impossible rigs: ballscrew_rig.rig_checks ------------------------------------------
def _rig_with(tmp_path, rig_path, edits):
    """A copy of the shipped rig with ``edits`` (dotted key -> new value) applied to {value, source} leaves."""
    raw = yaml.safe_load(rig_path.read_text())
    for key, value in edits.items():
        node = raw
        *parents, last = key.split(".")
        for part in parents:
            node = node[part]
        node[last]["value"] = value
    path = tmp_path / "rig.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


@pytest.mark.parametrize("edits, key, words", [
    # root 41 mm > nominal 40 mm: the groove bottom outside the ball pitch circle
    ({"spindle.thread.root_diameter_m": 0.041}, "spindle.thread.root_diameter_m", "less than spindle.thread.nominal"),
    # a 30 mm bore around the 40 mm screw
    ({"nuts.test_nut.inner_diameter_m": 0.030}, "nuts.test_nut.inner_diameter_m", "at least the screw's outer diameter 40"),
    # counter nut centre 30 mm from the test nut's: two 50 mm nuts overlap by 20 mm
    ({"nuts.counter_nut.center_offset_m": 0.030}, "nuts.counter_nut.center_offset_m", "overlap test_nut by 20 mm"),
    # a sensor 100 m away from its nut
    ({"sensors.T1.z_m": 100.0}, "sensors.T1.z_m", "on or inside test_nut"),
    ({"sensors.T17.r_m": 0.5}, "sensors.T17.r_m", "on or inside the spindle"),
    ({"sensors.T5.x_m": -100.0}, "sensors.T5.x_m", "on or inside test_nut_table"),
    # a 1 m test nut in the 0.78 m travel region
    ({"nuts.test_nut.length_m": 1.0, "nuts.counter_nut.center_offset_m": 0.6, "nuts.support_nut.center_offset_m": -0.6},
     "spindle.travel_region", "at least as long as the nut system"),
    # a 1e-6 m element: MemoryError before the fix; the bound has its reason
    ({"thermal_mesh.spindle_axial_element_m": 1e-6}, "thermal_mesh.spindle_axial_element_m", "at least 0.0001 m"),
    # 0.2 mm x 0.3 mm spindle elements: 100 radial x (156 + 2467) axial = 262 300 elements
    ({"thermal_mesh.spindle_radial_element_m": 2e-4, "thermal_mesh.spindle_axial_element_m": 3e-4},
     "thermal_mesh.spindle_radial_element_m", "at most 200000 elements"),
    # 22 balls of 6 mm need 132 mm, one helix turn at d_m = 40 mm, lead 10 mm is 126.1 mm
    ({"nuts.test_nut.balls_per_turn": 22}, "nuts.test_nut.balls_per_turn", "at most 21"),
    # 6 turns of 10 mm lead in a 50 mm nut
    ({"nuts.counter_nut.turns": 6}, "nuts.counter_nut.turns", "at most length_m / spindle.thread.lead_m = 5"),
    # the mechanical model refused this only at run time (ballscrew_mechanical.model._ball_set)
    ({"nuts.counter_nut.contact_angle_deg": 40.0}, "nuts.counter_nut.contact_angle_deg", "the test nut's value 45"),
    # bore of an 80 mm support wider than the 150 mm block is impossible (negative volume)
    ({"supports.fixed_bearing_support.bore_diameter_m": 0.2}, "supports.fixed_bearing_support.bore_diameter_m",
     "the bore lies inside the block"),
])
def test_impossible_rig_is_refused_naming_the_key(tmp_path, rig_path, edits, key, words):
    with pytest.raises(UserInputError) as info:
        load_rig(_rig_with(tmp_path, rig_path, edits))
    message = str(info.value)
    assert f"key '{key}'" in message and words in message and "allowed:" in message and "\n" not in message


def test_nut_longer_than_travel_no_inverted_range(tmp_path, rig_path):
    """Before the fix: 'allowed: within 1480.0 to 260.0 mm' (an inverted range); now the rig itself is refused."""
    path = _rig_with(tmp_path, rig_path, {"nuts.test_nut.length_m": 1.0, "nuts.counter_nut.center_offset_m": 0.6,
                                          "nuts.support_nut.center_offset_m": -0.6})
    with pytest.raises(UserInputError, match=r"nut system \(1250 mm.*here 780 mm") as info:
        load_rig(path)  # from -0.6 - 0.025 to 0.6 + 0.025 m (the two 50 mm nuts' ends); travel 480..1260 mm
    assert "within" not in str(info.value)


def test_sensor_on_the_surface_is_accepted(rig):
    """T1 lies exactly on the test nut's outer surface (r = 31.5 mm = 63 mm / 2): on a body counts as inside."""
    assert rig.sensors["T1"].r_m == pytest.approx(rig.nuts.test_nut.outer_diameter_m / 2, abs=1e-12)


def test_sensor_within_tolerance_outside_is_accepted(tmp_path, rig_path):
    from ballscrew_rig.rig_checks import SENSOR_TOLERANCE_M

    r = 0.020 + 0.9 * SENSOR_TOLERANCE_M   # just outside the 40 mm thread (T17 at z = 0.87 m), within tolerance
    assert load_rig(_rig_with(tmp_path, rig_path, {"sensors.T17.r_m": r})).sensors["T17"].r_m == r
    with pytest.raises(UserInputError, match="sensors.T17.r_m.*on or inside the spindle"):
        load_rig(_rig_with(tmp_path, rig_path, {"sensors.T17.r_m": 0.020 + 1.1 * SENSOR_TOLERANCE_M}))


def test_element_estimate_is_a_close_lower_bound_of_the_real_mesh(rig):
    """The bound on the mesh uses an estimate; the thermal model's own mesh (ballscrew_thermal.geometry)
    is the independent reference: never below the estimate, and within 10 % of it."""
    from ballscrew_rig.rig_checks import estimated_thermal_elements
    from ballscrew_thermal.geometry import build_bodies

    for refinement in (1, 3):
        r = rig.model_copy(update={"thermal_mesh": rig.thermal_mesh.model_copy(update={"refinement": refinement})})
        real = sum((b.r_grid.size - 1) * (b.z_grid.size - 1) for b in build_bodies(r).values())
        est = estimated_thermal_elements(r)
        assert est <= real <= 1.1 * est, (refinement, est, real)


@pytest.mark.slow
@pytest.mark.subprocess
def test_impossible_rig_via_cli_one_line_exit_2(tmp_path, rig_path):
    import subprocess
    import sys

    bad = _rig_with(tmp_path, rig_path, {"spindle.thread.root_diameter_m": 0.041})
    proc = subprocess.run([sys.executable, "-m", "ballscrew_cosim.cli", "rig-info", str(bad)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "spindle.thread.root_diameter_m" in proc.stderr
    assert "0.041" in proc.stderr
