"""Reading PX4 ULogs for the replay: times, frames, fields, references and bad input, against pyulog read directly."""

from __future__ import annotations

import numpy as np
import pytest
from pyulog import ULog

from px4_logs import AT_REST, HOP, without_topics
from qualification.replay import ulog_reader


@pytest.fixture(scope="module")
def hop():
    return ulog_reader.read(HOP), ULog(str(HOP))


def _topic(ulog, name):
    return next(d.data for d in ulog.data_list if d.name == name and d.multi_id == 0)


def test_times_are_signed_seconds_since_the_start():
    start = 1_000_000
    t = ulog_reader._seconds(np.array([999_000, 1_000_000, 1_250_000], dtype=np.uint64), start)
    assert t.tolist() == [-0.001, 0.0, 0.25]  # unsigned subtraction would wrap the first to ~1.8e13 s


def test_a_zero_timestamp_sample_falls_back_to_the_timestamp():
    data = {"timestamp": np.array([2_000_000, 3_000_000], dtype=np.uint64),
            "timestamp_sample": np.array([0, 2_900_000], dtype=np.uint64)}
    assert ulog_reader._sample_time(data, 1_000_000).tolist() == [1.0, 1.9]


def test_imu_and_gps_in_project_frames(hop):
    log, raw = hop
    sc = _topic(raw, "sensor_combined")
    assert len(log.imu) == len(sc["timestamp"])
    k = 100
    assert log.imu.specific_force_body[k] == pytest.approx(
        [sc["accelerometer_m_s2[0]"][k], -sc["accelerometer_m_s2[1]"][k], -sc["accelerometer_m_s2[2]"][k]])
    assert log.imu.angular_velocity_body[k] == pytest.approx(
        [sc["gyro_rad[0]"][k], -sc["gyro_rad[1]"][k], -sc["gyro_rad[2]"][k]])
    assert np.mean(log.imu.specific_force_body[:200, 2]) == pytest.approx(9.8, abs=0.1)  # at rest: +g on FLU z
    assert log.imu.period_s == pytest.approx(0.004)
    g = _topic(raw, "vehicle_gps_position")
    assert np.all(np.isnan(log.gps.capture_time_s))
    assert np.array_equal(log.gps.delay_stamp_s, log.gps.time_s)  # every timestamp_sample of this log is 0
    first = int(np.flatnonzero(g["fix_type"] >= 3)[0])
    assert log.gps.time_s[log.gps.usable][0] == pytest.approx((int(g["timestamp"][first]) - raw.start_timestamp) / 1e6)
    assert log.gps.velocity_world[first] == pytest.approx([g["vel_e_m_s"][first], g["vel_n_m_s"][first],
                                                           -g["vel_d_m_s"][first]])
    assert log.gps_delay_s == pytest.approx(raw.initial_parameters["EKF2_GPS_DELAY"] / 1000.0)


def test_ekf2_track_resets_and_airborne_interval(hop):
    log, raw = hop
    lp = _topic(raw, "vehicle_local_position")
    k = 200
    assert log.estimate.position_world[k] == pytest.approx([lp["y"][k], lp["x"][k], -lp["z"][k]])
    xy_valid = lp["xy_valid"].astype(bool) & lp["z_valid"].astype(bool)
    assert log.estimate.position_valid.tolist() == xy_valid.tolist()
    changes = np.flatnonzero(np.diff(lp["xy_reset_counter"].astype(int))) + 1
    reset_times = [r["time_s"] for r in log.estimate.resets if r["what"] == "horizontal position"]
    assert reset_times == pytest.approx([(int(lp["timestamp_sample"][i]) - raw.start_timestamp) / 1e6 for i in changes])
    assert len(np.unique(log.estimate.segment)) > 1
    ld = _topic(raw, "vehicle_land_detected")
    t = (ld["timestamp"].astype(np.int64) - raw.start_timestamp) / 1e6
    landed = ld["landed"].astype(bool)
    takeoff = t[np.flatnonzero(~landed)[0]]
    touchdown = t[np.flatnonzero(~landed)[-1] + 1]
    assert len(log.airborne_s) == 1 and log.airborne_s[0] == pytest.approx((takeoff, touchdown))


def test_older_gps_fields_and_truth_topics():
    log = ulog_reader.read(AT_REST)
    raw = ULog(str(AT_REST), ["vehicle_gps_position", "vehicle_local_position_groundtruth"])
    g = _topic(raw, "vehicle_gps_position")
    assert "latitude_deg" not in g  # this log has the older integer fields
    assert log.gps.latitude_deg[-1] == pytest.approx(g["lat"][-1] * 1e-7)
    assert log.gps.altitude_m[-1] == pytest.approx(g["alt_ellipsoid"][-1] * 1e-3)
    truth = _topic(raw, "vehicle_local_position_groundtruth")
    assert log.truth is not None and log.truth.time_s.size == len(truth["timestamp"])
    # the simulator's identity (level, nose North) is a 90 deg ENU heading (from East towards North)
    assert np.allclose(log.truth.attitude, [np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5)], atol=1e-6)
    assert log.survey["gps"]["timestamp_sample"] == "absent"


def test_not_a_ulog_truncated_and_missing_topics(tmp_path):
    bad = tmp_path / "notes.ulg"
    bad.write_text("a text file\n")
    with pytest.raises(ValueError, match="not a ULog file"):
        ulog_reader.read(bad)
    cut = tmp_path / "cut.ulg"
    cut.write_bytes(HOP.read_bytes()[:300_001])
    with pytest.raises(ValueError, match="truncated"):
        ulog_reader.read(cut)
    no_gps = without_topics(HOP, tmp_path / "no_gps.ulg", {"vehicle_gps_position", "sensor_gps"})
    with pytest.raises(ValueError, match="no vehicle_gps_position or sensor_gps data"):
        ulog_reader.read(no_gps)
    no_imu = without_topics(HOP, tmp_path / "no_imu.ulg", {"sensor_combined"})
    with pytest.raises(ValueError, match="no sensor_combined data"):
        ulog_reader.read(no_imu)
    assert len(ulog_reader.read(without_topics(HOP, tmp_path / "same.ulg", set())).imu) == 7783  # the editor is neutral


@pytest.mark.parametrize("offset, fill", [(800_000, 0xFF), (800_000, 0x00), (400_123, 0x41)])
def test_damaged_data_is_refused(tmp_path, capsys, offset, fill):
    data = bytearray(HOP.read_bytes())
    data[offset: offset + 1000] = bytes([fill]) * 1000
    damaged = tmp_path / "damaged.ulg"
    damaged.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="corrupt"):
        ulog_reader.read(damaged)
    assert capsys.readouterr().out == ""
