"""Missions as data: the shipped files load, the global route projects onto the local box, and
every malformed file gives one error naming the file, the field and the value."""

import numpy as np
import pytest

from vehicles import missions

BOX = [(0, 0, 0), (0, 0, 2), (4, 0, 2), (4, 4, 2), (0, 4, 2), (0, 0, 2), (0, 0, 0.3), (0, 0, 0.1)]


def test_shipped_rdd2_missions():
    ms = missions.missions("rdd2")
    assert sorted(ms) == ["eskf_gps", "eskf_gps_bias", "eskf_gps_imu_nan", "eskf_gps_outage", "eskf_optical_flow",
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


@pytest.mark.parametrize("extra, message", [
    ("\n[sensors.gps]\nposition_covariance = 1.0\n",
     r"sensors.gps.position_covariance is not a setting of GpsConfig \(valid keys: period_s, position_covariance_m2"),
    ("\n[sensors.gps]\nperiod_s = -0.02\n", r"sensors.gps is not valid: GpsConfig.period_s must be"),
    ("\n[sensors.imu]\nperiod_s = 0.005\n", r"the IMU samples at the estimator tick: set estimator.period_s"),
    ("\n[sensors.radar]\nperiod_s = 0.1\n", r"sensors.radar is not a sensor; sensors: imu, gps, mocap, optical_flow"),
    ("\n[estimator]\nperiod = 0.01\n", r"estimator.period is not an estimator setting; valid keys: period_s"),
    ("\n[estimator]\nperiod_s = 0\n", r"estimator.period_s must be a number > 0 s, got 0"),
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
