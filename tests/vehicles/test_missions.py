"""Missions as data: the shipped files load, the global route projects onto the local box, and
every malformed file gives one error naming the file, the field and the value."""

import numpy as np
import pytest

from vehicles import missions

BOX = [(0, 0, 0), (0, 0, 2), (4, 0, 2), (4, 4, 2), (0, 4, 2), (0, 0, 2), (0, 0, 0.3), (0, 0, 0.1)]


def test_shipped_rdd2_missions():
    ms = missions.missions("rdd2")
    assert sorted(ms) == ["eskf_gps", "eskf_optical_flow", "truth", "ukf_gps", "ukf_optical_flow"]
    for m in ms.values():
        assert m.duration_s == 45.0 and m.output_step_s == 0.005 and m.seed == 20260818
        np.testing.assert_allclose(m.waypoints_enu_m, BOX, atol=1e-6)  # the global box projects back to the local one
    assert not ms["truth"].noise_enabled and ms["eskf_gps"].noise_enabled
    assert ms["eskf_gps"].frame == "global" and ms["eskf_gps"].waypoints_authored[2][1] != 4.0
    assert ms["ukf_optical_flow"].estimator == "ukf" and ms["ukf_optical_flow"].navigation_source == "optical_flow"
    assert ms["eskf_optical_flow"].initial_position_error_m == (0.08, -0.06, 0.04)


def test_shipped_cubs2_scenarios():
    ms = missions.missions("cubs2")
    assert sorted(ms) == ["altitude", "heading", "mission", "pattern", "takeoff"]
    assert [ms[k].duration_s for k in ("takeoff", "altitude", "heading", "pattern", "mission")] == [9, 16, 24, 70, 40]
    assert ms["pattern"].logic == "pattern" and ms["mission"].logic == "laps"
    assert ms["heading"].initial_attitude_wxyz[3] == pytest.approx(-0.24740395925452294)


BASE = """[mission]
name = "m"
vehicle = "rdd2"
duration_s = 45.0

[navigation]
source = "gps"
estimator = "eskf"

[noise]
enabled = true
seed = 1

[route]
frame = "local"
origin = { lat_deg = 40.0, lon_deg = -86.0, alt_m = 180.0 }
waypoints = [[0, 0, 0], [0, 0, 2]]
"""


@pytest.mark.parametrize(
    "old,new,message",
    [
        ('source = "gps"', 'source = "radar"', r"navigation.source must be one of truth, optical_flow, gps, got 'radar'"),
        ("duration_s = 45.0", "duration_s = -1.0", r"mission.duration_s must be > 0, got -1.0"),
        ("lat_deg = 40.0", "lat_deg = 91.0", r"route.origin.lat_deg must be within \[-90, 90\] degrees, got 91.0"),
        ("waypoints = [[0, 0, 0], [0, 0, 2]]", "waypoints = [[0, 0, 0]]", r"route.waypoints must be a list of at least 2"),
        ("waypoints = [[0, 0, 0], [0, 0, 2]]", "waypoints = [[0, 0, 0], [0, 0]]", r"route.waypoints\[1\] must be a list of 3 numbers"),
        ("seed = 1", "seed = -3", r"noise.seed must be a non-negative integer, got -3"),
        ("enabled = true", 'enabled = "yes"', r"noise.enabled must be true or false, got 'yes'"),
        ('vehicle = "rdd2"', 'vehicle = "blimp"', r"mission.vehicle must be one of cubs2, rdd2, got 'blimp'"),
        ("[noise]\nenabled = true\nseed = 1\n", "", r"noise is missing"),
        ("duration_s = 45.0", "duration_s = 45.0\noutput_step_s = 50.0", r"output_step_s must not exceed duration_s"),
    ],
)
def test_malformed_files_name_file_field_value(tmp_path, old, new, message):
    path = tmp_path / "bad.toml"
    assert old in BASE
    path.write_text(BASE.replace(old, new))
    with pytest.raises(missions.MissionError, match=f"bad.toml: .*{message}"):
        missions.load(path)
    good = tmp_path / "good.toml"
    good.write_text(BASE)
    assert missions.load(good).navigation_source == "gps"


def test_unreadable_files_and_unknown_names(tmp_path):
    with pytest.raises(missions.MissionError, match="no such mission file"):
        missions.load(tmp_path / "absent.toml")
    (tmp_path / "broken.toml").write_text("[mission\nname = ")
    with pytest.raises(missions.MissionError, match="broken.toml: not valid TOML"):
        missions.load(tmp_path / "broken.toml")
    with pytest.raises(missions.MissionError, match="rdd2 has no mission 'loop'; available: "):
        missions.mission("rdd2", "loop")
    with pytest.raises(missions.MissionError, match="unknown vehicle 'boat'; vehicles: cubs2, rdd2"):
        missions.missions("boat")
