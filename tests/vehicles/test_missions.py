"""Missions as data: the shipped files load, the global route projects onto the local box, and
every malformed file gives one error naming the file, the field and the value; a file sets the plant as
built ([vehicle]) and its initial pose ([initial]), while the controller keeps the design's gains."""

import math

import numpy as np
import pytest

from vehicles import missions, registry
from vehicles.rdd2 import params

BOX = [(0, 0, 0), (0, 0, 2), (4, 0, 2), (4, 4, 2), (0, 4, 2), (0, 0, 2), (0, 0, 0.3), (0, 0, 0.1)]


def test_shipped_rdd2_missions():
    ms = missions.missions("rdd2")
    assert sorted(ms) == ["eskf_gps", "eskf_gps_bias", "eskf_gps_imu_nan", "eskf_gps_outage", "eskf_gps_wind", "eskf_optical_flow",
                          "eskf_optical_flow_dropout", "truth", "ukf_gps", "ukf_optical_flow"]
    for m in ms.values():
        assert m.duration_s == 45.0 and m.output_step_s == 0.005 and m.seed == 20260818
        w = np.asarray(m.waypoints_enu_m)
        distinct = w[np.r_[True, np.any(np.abs(np.diff(w, axis=0)) > 1e-6, axis=1)]]  # a repeated waypoint is a hover
        np.testing.assert_allclose(distinct, BOX, atol=1e-6)  # the global box projects back to the local one
    assert not ms["truth"].noise_enabled and ms["eskf_gps"].noise_enabled
    assert ms["eskf_gps"].frame == "global" and ms["eskf_gps"].waypoints_authored[2][1] != 4.0
    assert ms["ukf_optical_flow"].estimator == "ukf" and ms["ukf_optical_flow"].navigation_source == "optical_flow"
    assert ms["eskf_optical_flow"].initial_position_error_m == (0.08, -0.06, 0.04)


def test_shipped_cubs2_scenarios():
    ms = missions.missions("cubs2")
    assert sorted(ms) == ["altitude", "heading", "mission", "pattern", "pattern_wind", "takeoff"]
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
        ("duration_s = 45.0", "duration_s = -1.0", r"mission.duration_s must be within \(0, 3600\] s, got -1.0"),
        ("lat_deg = 40.0", "lat_deg = 91.0", r"route.origin.lat_deg must be within \[-90, 90\] degrees, got 91.0"),
        ("waypoints = [[0, 0, 0], [0, 0, 2]]", "waypoints = [[0, 0, 0]]", r"route.waypoints must be a list of at least 2"),
        ("waypoints = [[0, 0, 0], [0, 0, 2]]", "waypoints = [[0, 0, 0], [0, 0]]", r"route.waypoints\[1\] must be a list of 3 numbers"),
        ("seed = 1", "seed = -3", r"noise.seed must be an integer in \[0, 2\^64\), got -3"),
        ("enabled = true", 'enabled = "yes"', r"noise.enabled must be true or false, got 'yes'"),
        ('vehicle = "rdd2"', 'vehicle = "blimp"', r"mission.vehicle must be one of cubs2, rdd2, got 'blimp'"),
        ("[noise]\nenabled = true\nseed = 1\n", "", r"noise is missing"),
        ("duration_s = 45.0", "duration_s = 5.0\noutput_step_s = 8.0", r"output_step_s must not exceed duration_s"),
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


@pytest.mark.parametrize("extra, message", [
    ("\n[sensors.gps]\nposition_covariance = 1.0\n",
     r"sensors.gps.position_covariance is not a setting of GpsConfig \(valid keys: period_s, position_covariance_m2"),
    ("\n[sensors.gps]\nperiod_s = -0.02\n", r"sensors.gps.period_s must be within \[0.0001, 10\] s, got -0.02"),
    ("\n[sensors.gps]\nposition_covariance_m2 = -1.0\n", r"sensors.gps is not valid: GpsConfig.position_covariance_m2"),
    ("\n[sensors.imu]\nperiod_s = 0.005\n", r"the IMU samples at the estimator tick: set estimator.period_s"),
    ("\n[sensors.radar]\nperiod_s = 0.1\n", r"sensors.radar is not a sensor; sensors: imu, gps, mocap, optical_flow"),
    ("\n[estimator]\nperiod = 0.01\n", r"estimator.period is not an estimator setting; valid keys: period_s"),
    ("\n[estimator]\nperiod_s = 0\n", r"estimator.period_s must be within \[0.0001, 10\] s, got 0"),
    ("\n[estimator.initial_variances]\nposition = 1.0\n", r"estimator.initial_variances.position is not a variance"),
    ("\n[fault]\nkind = 'gps'\n", r"fault is not a known key \(valid here: .*\); did you mean 'route'\?|fault is not a known key"),
    ("", None),
])
def test_overrides_and_unknown_keys_are_checked_at_load(tmp_path, extra, message):
    path = tmp_path / "m.toml"
    path.write_text(BASE + extra)
    if message is None:
        missions.load(path)
        return
    with pytest.raises(missions.MissionError, match=f"m.toml: .*{message}"):
        missions.load(path)


def test_a_misspelt_key_is_named_with_the_closest_valid_one(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(BASE.replace("duration_s = 45.0", "duraton_s = 45.0\nduration_s = 45.0"))
    with pytest.raises(missions.MissionError, match=r"mission.duraton_s is not a known key .*did you mean 'duration_s'\?"):
        missions.load(path)


def test_estimator_and_sensor_overrides_reach_what_flies(tmp_path):
    from diagrams import flight

    path = tmp_path / "m.toml"
    path.write_text(BASE + "\n[estimator]\nperiod_s = 0.01\ninnovation_gate = 9.0\n"
                    "[estimator.initial_variances]\nposition_m2 = 0.25\n"
                    "[sensors.optical_flow]\nground_distance_variance_m2 = 0.01\n")
    built = flight.build(missions.load(path))
    assert built.estimator.sample_period_s == 0.01 == built.sensor_suite.imu.period_s  # the GPS default would be 0.02
    assert built.estimator.innovation_gate == 9.0
    np.testing.assert_array_equal(built.estimator.initial_variances.position_m2, [0.25] * 3)
    np.testing.assert_array_equal(built.estimator.initial_variances.velocity_m2_s2, [0.01] * 3)  # RDD2's prior kept
    assert built.sensor_suite.optical_flow.ground_distance_variance_m2 == 0.01
    assert built.sensor_suite.gps.origin.lat_deg == 40.0  # the route's origin


def test_faults_are_mission_data_and_reach_the_sensors(tmp_path):
    from diagrams import flight
    from systems.sensor_suite import Fault

    path = tmp_path / "m.toml"
    path.write_text(BASE + '\n[faults.gps_outage]\nsensor = "gps"\nkind = "dropout"\nstart_s = 10.0\nend_s = 20.0\n'
                    '[faults.gps_jump]\nsensor = "gps"\nkind = "bias_step"\nstart_s = 25.0\nend_s = 30.0\n'
                    'value = [5.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n')
    m = missions.load(path)
    assert list(m.faults) == ["gps_outage", "gps_jump"]
    assert m.faults["gps_jump"] == Fault("bias_step", "gps", 25.0, 30.0, (5.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    built = flight.build(m)
    assert built.sensor_suite.faults_of("gps") == tuple(m.faults.values())


@pytest.mark.parametrize("table, message", [
    ('[faults.x]\nsensor = "radar"\nkind = "dropout"\nstart_s = 1.0\nend_s = 2.0\n', r"faults.x.sensor must be one of imu"),
    ('[faults.x]\nsensor = "gps"\nkind = "outage"\nstart_s = 1.0\nend_s = 2.0\n', r"faults.x.kind must be one of dropout"),
    ('[faults.x]\nsensor = "gps"\nkind = "dropout"\nstart_s = 3.0\nend_s = 2.0\n', r"faults.x.end_s must be > start_s"),
    ('[faults.x]\nsensor = "gps"\nkind = "dropout"\nstart_s = 3.0\nend_s = 99.0\n', r"faults.x.end_s must be .* <= mission.duration_s = 45.0 s"),
    ('[faults.x]\nsensor = "gps"\nkind = "bias_step"\nstart_s = 1.0\nend_s = 2.0\nvalue = [1.0, 2.0]\n',
     r"faults.x.value is not valid: .*must have 6 entries"),
    ('[faults.x]\nsensor = "gps"\nkind = "dropout"\nstart_s = 1.0\nend_s = 2.0\nmagnitude = 3.0\n',
     r"faults.x.magnitude is not a known key"),
])
def test_bad_faults_name_the_field(tmp_path, table, message):
    path = tmp_path / "m.toml"
    path.write_text(BASE + "\n" + table)
    with pytest.raises(missions.MissionError, match=f"m.toml: {message}"):
        missions.load(path)



# --- names, ranges and unreadable files ------------------------------------------------------------


def written(tmp_path, text: str, stem: str = "m"):
    path = tmp_path / f"{stem}.toml"
    path.write_text(text)
    return path


def refused(tmp_path, text: str, message: str, stem: str = "m") -> None:
    """Loading ``text`` as ``<stem>.toml`` is one MissionError: the file, then ``message`` (a regex)."""
    with pytest.raises(missions.MissionError, match=f"{stem}.toml: {message}"):
        missions.load(written(tmp_path, text, stem))


@pytest.mark.parametrize("name", ["/some/folder", "../escape", "", "Truth", "a b", "x" * 65, "gps.toml", "\u00e9t\u00e9"])
def test_a_mission_name_is_an_identifier_not_a_path(tmp_path, name):
    refused(tmp_path, BASE.replace('name = "m"', f"name = {name!r}".replace("'", '"')),
            r"mission.name must be an identifier \(\[a-z0-9_\]\+, 1 to 64 characters; it names the mission's "
            r"artifact folder\)")


ANTIPODE = "waypoints = [[40.0, -86.0, 180.0], [-40.0, 94.0, 180.0]]"


@pytest.mark.parametrize("old,new,message", [
    ("lon_deg = -86.0", "lon_deg = 999.0", r"route.origin.lon_deg must be within \[-180, 180\] degrees, got 999.0"),
    ("alt_m = 180.0", "alt_m = 1e5", r"route.origin.alt_m must be within \[-500, 10000\] m, got 100000.0"),
    ('frame = "local"\n', 'frame = "global"\n', r"route.waypoints\[0\] must be within 10000 m of the route origin, "
     r"got \[0.0, 0.0, 0.0\] \(8.7\d+e\+06 m away\)"),  # [0, 0, 0] read as latitude/longitude: far away
    ("waypoints = [[0, 0, 0], [0, 0, 2]]", "waypoints = [[0, 0, 0], [1e9, 0, 2]]",
     r"route.waypoints\[1\] must be within 10000 m of the route origin, got \[1000000000.0, 0.0, 2.0\]"),
    ("waypoints = [[0, 0, 0], [0, 0, 2]]", "waypoints = [[0, 0, 0], [0, 0, 1e300]]",
     r"route.waypoints\[1\] must be within 10000 m of the route origin, got \[0.0, 0.0, 1e\+300\] \(inf m away\)"),
    ("waypoints = [[0, 0, 0], [0, 0, 2]]", "waypoints = [[0, 0, 0], [0, 0, 2]]\nnominal_speed_m_s = 1e6",
     r"route.nominal_speed_m_s must be within \(0, 50\] m/s, got 1000000.0"),
    ("waypoints = [[0, 0, 0], [0, 0, 2]]", "waypoints = [[0, 0, 0], [0, 0, 2]]\narm_time_s = 1e9",
     r"route.arm_time_s must be within \[0, 3600\] s, got 1000000000.0"),
    ("waypoints = [[0, 0, 0], [0, 0, 2]]", "waypoints = [[0, 0, 0], [0, 0, 2]]\nminimum_segment_duration_s = 0",
     r"route.minimum_segment_duration_s must be within \(0, 3600\] s, got 0"),
    ("duration_s = 45.0", "duration_s = 1e300", r"mission.duration_s must be within \(0, 3600\] s, got 1e\+300"),
    ("duration_s = 45.0", "duration_s = 45.0\noutput_step_s = 1e-9",
     r"mission.output_step_s must be within \[0.0001, 10\] s, got 1e-09"),
    ("duration_s = 45.0", "duration_s = 3600.0\noutput_step_s = 1e-4",
     r"mission.output_step_s gives 36000001 output samples over duration_s = 3600 s \(at most 1000000\), got 0.0001"),
    ('name = "m"', 'name = "m"\ndescription = "' + "x" * 2001 + '"', r"mission.description must be at most 2000 characters"),
    ("seed = 1", "seed = 18446744073709551615", None),
    ("seed = 1", "seed = 1.5", r"noise.seed must be an integer in \[0, 2\^64\), got 1.5"),
    ("duration_s = 45.0", "duration_s = " + "9" * 400, r"mission.duration_s must be a finite number, got 9{400}"),
    ("waypoints = [[0, 0, 0], [0, 0, 2]]", "waypoints = [[0, 0, 0], [0, 0, " + "9" * 400 + "]]",
     r"route.waypoints\[1\]\[2\] must be a finite number"),
    ("seed = 1", "seed = " + "9" * 400, r"noise.seed must be an integer in \[0, 2\^64\)"),
    ('estimator = "eskf"', 'estimator = "eskf"\ninitial_position_error_m = [0, 1e3, 0]',
     r"navigation.initial_position_error_m\[1\] must be within \[-100, 100\] m, got 1000"),
])
def test_every_number_has_a_physical_range(tmp_path, old, new, message):
    """Longitude 999, a waypoint 1e9 m away, cruise at 1e6 m/s, a duration of 1e300 s used to load."""
    assert old in BASE
    if message is None:
        missions.load(written(tmp_path, BASE.replace(old, new)))
        return
    refused(tmp_path, BASE.replace(old, new), message)


@pytest.mark.parametrize("rows, message", [
    ("[[40.0, -86.0, 180.0], [-40.0, 94.0, 180.0]]",  # the antipode of the origin
     r"route.waypoints\[1\] must be within 10000 m of the route origin, got \[-40.0, 94.0, 180.0\] \(1.27\d+e\+07 m away\)"),
    ("[[40.0, -86.0, 180.0], [40.0, 999.0, 180.0]]", r"route.waypoints\[1\]\[1\] \(longitude\) must be within \[-180, 180\] degrees, got 999.0"),
    ("[[40.0, -86.0, 180.0], [40.0, -86.0, 2e4]]", r"route.waypoints\[1\]\[2\] \(altitude\) must be within \[-500, 10000\] m, got 20000.0"),
    ("[[40.0, -86.0, 180.0], [40.0001, -86.0, 182.0]]", None),
])
def test_global_waypoints_are_within_range_and_near_the_origin(tmp_path, rows, message):
    text = BASE.replace('frame = "local"', 'frame = "global"').replace("[[0, 0, 0], [0, 0, 2]]", rows)
    if message is None:
        np.testing.assert_allclose(missions.load(written(tmp_path, text)).waypoints_enu_m[1], [0.0, 11.1, 2.0], atol=0.05)
        return
    refused(tmp_path, text, message)


def test_the_seed_range_is_two_to_the_64():
    assert missions.valid_seed(2 ** 64 - 1) and not missions.valid_seed(2 ** 64) and not missions.valid_seed(-1)
    assert not missions.valid_seed(True) and not missions.valid_seed(3.0)
    with pytest.raises(ValueError, match=r"--seed must be an integer in \[0, 2\^64\), got 1180591620717411303424"):
        missions.check_seed("--seed", 2 ** 70)


@pytest.mark.parametrize("extra, message", [
    ("\n[sensors.gps]\nperiod_s = 1e300\n", r"sensors.gps.period_s must be within \[0.0001, 10\] s, got 1e\+300"),
    ("\n[sensors.gps]\nposition_covariance_m2 = [1.0, 1e300, 1.0]\n",
     r"sensors.gps.position_covariance_m2\[1\] must be within \[-1e\+06, 1e\+06\], got 1e\+300"),
    ("\n[estimator]\ninnovation_gate = 1e300\n", r"estimator.innovation_gate must be within \[-1e\+06, 1e\+06\]"),
    ("\n[estimator]\ninnovation_gate = " + "9" * 400 + "\n", r"estimator.innovation_gate must be within \[-1e\+06"),
    ("\n[estimator]\nperiod_s = 1e-9\n", r"estimator.period_s must be within \[0.0001, 10\] s, got 1e-09"),
    ("\n[estimator.initial_variances]\nposition_m2 = 1e12\n",
     r"estimator.initial_variances.position_m2 must be within \[-1e\+06, 1e\+06\], got 1000000000000.0"),
    ('\n[faults.x]\nsensor = "gps"\nkind = "bias_step"\nstart_s = 1.0\nend_s = 2.0\nvalue = 1e300\n',
     r"faults.x.value must be within \[-1e\+06, 1e\+06\], got 1e\+300"),
    ('\n[faults.x]\nsensor = "gps"\nkind = "dropout"\nstart_s = 1e300\nend_s = 2.0\n',
     r"faults.x.start_s must be within \[0, 45\] s, got 1e\+300"),
])
def test_override_and_fault_numbers_have_ranges(tmp_path, extra, message):
    refused(tmp_path, BASE + extra, message)


def test_binary_latin1_folder_and_huge_files_name_the_file(tmp_path):
    (tmp_path / "binary.toml").write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe")
    with pytest.raises(missions.MissionError, match=r"binary.toml: not UTF-8 text \(byte 0 is b'\\x89'\); "
                                                    r"a mission file is UTF-8 TOML"):
        missions.load(tmp_path / "binary.toml")
    (tmp_path / "latin1.toml").write_bytes(BASE.replace('name = "m"', 'name = "m"\ndescription = "caf\u00e9"')
                                           .encode("latin-1"))
    with pytest.raises(missions.MissionError, match=r"latin1.toml: not UTF-8 text \(byte \d+ is b'\\xe9'\)"):
        missions.load(tmp_path / "latin1.toml")
    (tmp_path / "folder.toml").mkdir()
    with pytest.raises(missions.MissionError, match=r"folder.toml: is a folder, not a mission file"):
        missions.load(tmp_path / "folder.toml")
    (tmp_path / "huge.toml").write_text(BASE + "#" * (1 << 20))
    with pytest.raises(missions.MissionError, match=r"huge.toml: larger than 1048576 bytes"):
        missions.load(tmp_path / "huge.toml")


def test_two_files_of_one_vehicle_cannot_share_a_name(tmp_path, monkeypatch):
    for stem in ("a", "b"):
        (tmp_path / f"{stem}.toml").write_text(BASE)
    monkeypatch.setattr(missions, "mission_paths", lambda vehicle: sorted(tmp_path.glob("*.toml")))
    with pytest.raises(missions.MissionError, match=r"b.toml: mission.name 'm' is already the name of .*a.toml"):
        missions.missions("rdd2")


@pytest.mark.parametrize("table, line", [
    ("[mission]", "[mission]\nspeed = 1"), ("[navigation]", "[navigation]\nspeed = 1"), ("[noise]", "[noise]\nspeed = 1"),
    ("[route]", "[route]\nspeed = 1"), ("origin = {", "origin = { speed = 1,"), ("", "[weather]\nwind = 1"),
])
def test_unknown_keys_in_every_multirotor_table(tmp_path, table, line):
    refused(tmp_path, BASE.replace(table, line, 1) if table else BASE + line,
            r"[a-z.]*(speed|weather) is not a known key \(valid here: ")


# --- the fixed-wing schema -----------------------------------------------------------------------

FIXED_WING = """[mission]
name = "fw"
vehicle = "cubs2"
description = "a user's fixed-wing scenario"
duration_s = 4.0
output_step_s = 0.02

[route]
waypoints = [[0.0, 0.0, 3.0], [30.0, 0.0, 3.0], [60.0, 0.0, 3.0]]
cruise_speed_m_s = 4.0
switching_distance_m = 3.0

[initial]
position_m = [0.0, 0.0, 3.0]
velocity_body_m_s = [4.0, 0.0, 0.0]
attitude_wxyz = [1.0, 0.0, 0.0, 0.0]

[logic]
kind = "none"
target_altitude_m = 3.0
"""


def test_a_fixed_wing_file_loads(tmp_path):
    m = missions.load(written(tmp_path, FIXED_WING, "fw"))
    assert isinstance(m, missions.FixedWingMission) and m.name == "fw" and m.cruise_speed_m_s == 4.0
    assert m.target_altitude_m == 3.0 and m.waypoints_enu_m.shape == (3, 3)


@pytest.mark.parametrize("table, key, hint", [
    ("[mission]", "duraton_s = 4.0", "did you mean 'duration_s'"),
    ("[route]", "cruise_speed = 4.0", "did you mean 'cruise_speed_m_s'"),
    ("[initial]", "positon_m = [0.0, 0.0, 3.0]", "did you mean 'position_m'"),
    ("[logic]", "target_altitude = 3.0", "did you mean 'target_altitude_m'"),
    ("[logic]", "laps = 2", None),
])
def test_unknown_keys_in_every_fixed_wing_table_name_the_valid_ones(tmp_path, table, key, hint):
    field = f"{table.strip('[]')}.{key.split(' ')[0]}"
    refused(tmp_path, FIXED_WING.replace(table, f"{table}\n{key}"),
            rf"{field} is not a known key \(valid here: [a-z_, ]+\)" + (rf"; {hint}\?" if hint else "$"), "fw")


def test_unknown_fixed_wing_tables_are_named(tmp_path):
    refused(tmp_path, FIXED_WING + "\n[navigation]\nsource = \"gps\"\n",
            r"navigation is not a known key \(valid here: initial, logic, mission, route, wind\)", "fw")
    refused(tmp_path, FIXED_WING.replace("[logic]", "[logik]"), r"logic is missing", "fw")


@pytest.mark.parametrize("old,new,message", [
    ("cruise_speed_m_s = 4.0", "cruise_speed_m_s = 1e6", r"route.cruise_speed_m_s must be within \(0, 100\] m/s, got 1000000.0"),
    ("switching_distance_m = 3.0", "switching_distance_m = 0.0", r"route.switching_distance_m must be within \(0, 10000\] m, got 0.0"),
    ("[60.0, 0.0, 3.0]]", "[6e4, 0.0, 3.0]]", r"route.waypoints\[2\] must be within 10000 m of the route origin, got \[60000.0, 0.0, 3.0\]"),
    ("position_m = [0.0, 0.0, 3.0]", "position_m = [0.0, -2e4, 3.0]", r"initial.position_m must be within 10000 m of the route origin"),
    ("velocity_body_m_s = [4.0, 0.0, 0.0]", "velocity_body_m_s = [1e6, 0.0, 0.0]",
     r"initial.velocity_body_m_s\[0\] must be within \[-100, 100\] m/s, got 1000000.0"),
    ("target_altitude_m = 3.0", "target_altitude_m = 1e6", r"logic.target_altitude_m must be within \[-500, 10000\] m, got 1000000.0"),
    ("duration_s = 4.0", "duration_s = 1e300", r"mission.duration_s must be within \(0, 3600\] s, got 1e\+300"),
    ('name = "fw"', 'name = "/some/folder"', r"mission.name must be an identifier"),
    ('name = "fw"', 'name = ""', r"mission.name must be an identifier"),
    ("output_step_s = 0.02", "output_step_s = 1e-9", r"mission.output_step_s must be within \[0.0001, 10\] s"),
])
def test_fixed_wing_ranges(tmp_path, old, new, message):
    assert old in FIXED_WING
    refused(tmp_path, FIXED_WING.replace(old, new), message, "fw")


def test_every_shipped_mission_is_within_the_ranges():
    from vehicles import registry

    for vehicle in registry.vehicles():
        for m in missions.missions(vehicle).values():
            assert missions.NAME_PATTERN.fullmatch(m.name)
            assert float(np.max(np.linalg.norm(m.waypoints_enu_m, axis=1))) <= missions.ROUTE_RADIUS_M


def test_windy_missions_carry_their_wind_tables():
    rdd2 = missions.mission("rdd2", "eskf_gps_wind")
    assert rdd2.wind.steady.velocity_m_s == (0.0, -5.0, 0.0) and rdd2.wind.turbulence is not None
    cubs2 = missions.mission("cubs2", "pattern_wind")
    assert cubs2.wind.steady.velocity_m_s == (0.0, -1.5, 0.0) and cubs2.wind.turbulence is not None
    assert missions.mission("rdd2", "eskf_gps").wind is None and missions.mission("cubs2", "pattern").wind is None


@pytest.mark.parametrize("table, message", [
    ("[wind.turbulence]\nmodel = \"karman\"\nlevel = \"light\"\n", r"wind\.turbulence\.model must be one of dryden"),
    ("[wind.turbulence]\nintensity_m_s = [1.0, -1.0, 1.0]\n", r"wind\.turbulence\.intensity_m_s\[1\] must be .*-1\.0"),
    ("[wind.steady]\nvelocity_m_s = [nan, 0.0, 0.0]\n", r"wind\.steady\.velocity_m_s\[0\] must be finite .*nan"),
    ("[wind]\nsteddy = 1\n", r"wind\.steddy is not a known key .*did you mean 'steady'"),
])
def test_bad_wind_tables_name_the_file_and_field(tmp_path, table, message):
    text = (missions.PACKAGE_ROOT / "cubs2" / "missions" / "pattern.toml").read_text() + "\n" + table
    path = tmp_path / "windy.toml"
    path.write_text(text)
    with pytest.raises(missions.MissionError, match=rf"windy\.toml: {message}"):
        missions.load(path)


# --- the plant as built ([vehicle]) and its initial pose ([initial]) ---------------------------------

def _load(tmp_path, extra: str):
    path = tmp_path / "m.toml"
    path.write_text(BASE.replace("duration_s = 45.0", "duration_s = 5.0") + extra)
    return missions.load(path)


def test_the_vehicle_and_initial_tables_reach_the_plant_and_the_filter(tmp_path):
    from diagrams import flight

    mission = _load(tmp_path, "\n[vehicle]\nmass_kg = 2.3\ninertia_kg_m2 = [0.025, 0.024, 0.045]\n"
                              "spin_up_time_constant_s = 0.015\n"
                              "\n[initial]\nposition_m = [0.4, -0.2, 0.12]\nyaw_rad = 0.5\n")
    built = flight.build(mission)
    plant = built["plant"].params
    assert plant.mass_kg == 2.3 and plant.spin_up_time_constant_s == 0.015
    np.testing.assert_array_equal(plant.inertia_kg_m2, np.diag([0.025, 0.024, 0.045]))
    # the rest of the plant is the vehicle's
    assert plant.thrust_coefficient_n_s2_rad2 == params.RDD2.thrust_coefficient_n_s2_rad2
    # the pose: position as written, yaw 0.5 rad about world z is the quaternion (cos 0.25, 0, 0, sin 0.25)
    quaternion = (math.cos(0.25), 0.0, 0.0, math.sin(0.25))
    np.testing.assert_allclose(built.initial_state[:3], [0.4, -0.2, 0.12])
    np.testing.assert_allclose(built.initial_state[6:10], quaternion, atol=1e-15)
    # the filter starts about that pose (plus the mission's prior error, zero here)
    np.testing.assert_allclose(built.estimator.initial_position_world_m, [0.4, -0.2, 0.12])
    np.testing.assert_allclose(built.estimator.initial_attitude, quaternion, atol=1e-15)
    # the controller is the design's: its law is tuned for the 2.0 kg vehicle, not the 2.3 kg plant
    assert built["controller"].log_linear.mass_kg == params.MASS_KG == 2.0
    assert missions.plant_parameters(mission, registry.vehicle("rdd2")).mass_kg == 2.3


def test_without_the_tables_the_plant_is_the_vehicles(tmp_path):
    mission = _load(tmp_path, "")
    rdd2 = registry.vehicle("rdd2")
    assert missions.plant_parameters(mission, rdd2) is rdd2.parameters
    assert mission.initial_position_m is None and mission.initial_yaw_rad == 0.0


@pytest.mark.parametrize("extra,message", [
    ("\n[vehicle]\nmas_kg = 2.0\n", r"vehicle.mas_kg is not a parameter of QuadrotorParameters .*did you mean 'mass_kg'"),
    ("\n[vehicle]\nmass_kg = -1.0\n", r"vehicle is not valid: .*mass_kg"),
    ("\n[vehicle]\nmass_kg = 1e9\n", r"vehicle.mass_kg must be within \[-1e\+06, 1e\+06\]"),
    ("\n[vehicle]\ninertia_kg_m2 = [0.02, 0.02, 0.05]\n",
     r"vehicle.inertia_kg_m2 has principal moments .* 0.05 exceeds the sum of the other two \(0.04\)"),
    ("\n[vehicle]\nspin_up_time_constant_s = 0.05\n", r"vehicle is not valid: spin_up_time_constant_s must be <="),
    ("\n[initial]\nposition_m = [0.0, 0.0, 0.05]\n", r"initial.position_m puts the lowest gear point 0.05 m below"),
    ("\n[initial]\nyaw_rad = 4.0\n", r"initial.yaw_rad must be within \[-3.14159, 3.14159\] rad, got 4.0"),
    ("\n[initial]\nposition_m = [20000.0, 0.0, 0.12]\n", r"initial.position_m must be within 10000 m of the route origin"),
    ("\n[initial]\nheading = 1.0\n", r"initial.heading is not a known key"),
])
def test_bad_vehicle_and_initial_tables_name_the_field(tmp_path, extra, message):
    with pytest.raises(missions.MissionError, match=f"m.toml: {message}"):
        _load(tmp_path, extra)


def test_the_triangle_inequality_holds_for_every_shipped_vehicle():
    # an independent statement of the physics: J = sum m (r.r I - r r^T) of point masses satisfies it
    rng = np.random.default_rng(3)
    for _ in range(200):
        r, m = rng.normal(size=(5, 3)), rng.uniform(0.1, 1.0, 5)
        J = sum(mi * (ri @ ri * np.eye(3) - np.outer(ri, ri)) for mi, ri in zip(m, r))
        moments = np.linalg.eigvalsh(J)
        assert np.all(moments <= (np.sum(moments) - moments) * (1 + 1e-12))
    moments = np.linalg.eigvalsh(params.RDD2.inertia_kg_m2)
    assert np.all(moments <= np.sum(moments) - moments)
