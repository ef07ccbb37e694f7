"""``flight-diagrams replay``: the CSV schema end to end, the outputs, and bad input (exit 2, one line, nothing written)."""

from __future__ import annotations

import csv
import html
import json
import math

import numpy as np
import pytest

from px4_logs import HOP, without_topics
from qualification import cli
from qualification.trajectory_log import read_log
from synthetic_flight import YAW, flight

OUTLIER = 30
"""A fix moved 30 m up: the filters must refuse it and the report say why."""


def _write(path, header, rows):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)


def csv_folder(folder, log):
    """The synthetic flight in the README's CSV schema (column names spelled out here, independently)."""
    folder.mkdir()
    imu = log.imu
    _write(folder / "imu.csv", ["time_s", "gyro_x_rad_s", "gyro_y_rad_s", "gyro_z_rad_s", "accel_x_m_s2",
                                "accel_y_m_s2", "accel_z_m_s2"],
           np.column_stack([imu.time_s, imu.angular_velocity_body, imu.specific_force_body]).tolist())
    g = log.gps
    _write(folder / "gps.csv", ["time_s", "latitude_deg", "longitude_deg", "altitude_m", "velocity_east_m_s",
                                "velocity_north_m_s", "velocity_up_m_s", "horizontal_accuracy_m",
                                "vertical_accuracy_m", "speed_accuracy_m_s", "fix_type"],
           [[f"{x:.12f}" for x in row] for row in np.column_stack(
               [g.time_s, g.latitude_deg, g.longitude_deg, g.altitude_m, g.velocity_world, g.horizontal_accuracy_m,
                g.vertical_accuracy_m, g.speed_accuracy_m_s, g.fix_type])])
    t = log.truth
    _write(folder / "truth.csv", ["time_s", "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s", "qw", "qx", "qy", "qz"],
           np.column_stack([t.time_s, t.position_world, t.velocity_world, t.attitude]).tolist())
    return folder


@pytest.fixture(scope="module")
def replayed(tmp_path_factory):
    root = tmp_path_factory.mktemp("replay")
    folder = csv_folder(root / "flight", flight(delay_s=0.1, outlier=OUTLIER))
    out = root / "out"
    rc = cli.main(["replay", str(folder), "--estimator", "eskf", "--gps-delay", "0.1", "--initial-yaw",
                   str(math.degrees(YAW)), "--no-baseline", "--window", "3:6.5", "--out", str(out)])
    return rc, out


def test_a_csv_log_replays_against_its_truth(replayed):
    rc, out = replayed
    assert rc == 0
    report = json.loads((out / "replay.json").read_text())
    d = report["differences"]["eskf vs truth"]
    assert d["position_m"]["rms"] < 0.03 and d["velocity_m_s"]["rms"] < 0.05 and d["attitude_deg"]["rms"] < 0.5
    assert report["window_s"] == [3.0, 6.5]
    counts = report["gps"]["runs"]["eskf"]
    assert counts["presented"] - counts["used"] == 1
    (refused,) = report["gps"]["not_used"]["eskf"]
    assert refused["index"] == OUTLIER and "innovation gate" in refused["reason"]
    assert html.escape(refused["reason"]) in (out / "report.html").read_text()
    # the truth frame's origin is 5 m east and 2 m south of the first fix: the alignment finds it
    assert report["alignment"][0]["offset_m"] == pytest.approx([5.0, -2.0, 0.0], abs=1e-3)


def test_outputs_are_complete_and_readable(replayed, tmp_path):
    _, out = replayed
    names = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()}
    assert {"replay.json", "report.html", "provenance.json", "trajectory-eskf.csv", "trajectory-truth.csv",
            "plots/tracks.png", "plots/errors.png", "plots/innovations.png"} <= names
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") == 3 and "src='plots/" not in page
    eskf, truth = read_log(out / "trajectory-eskf.csv", exact=True), read_log(out / "trajectory-truth.csv", exact=True)
    assert abs(eskf.euler_rad[-1, 2] - YAW) < 0.01 and abs(truth.euler_rad[-1, 2] - YAW) < 1e-9
    rc = cli.main(["trajectory-compare", str(out / "trajectory-truth.csv"), str(out / "trajectory-eskf.csv"),
                   "--no-time-shift", "--out", str(tmp_path / "cmp")])
    assert rc == 0


def _refused(capsys, args, out):
    rc = cli.main(["replay", *args, "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert err.count("\n") == 0 and "Traceback" not in err
    assert not out.exists()
    return err


def test_bad_inputs_exit_2_with_one_line_and_write_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    text = tmp_path / "notes.ulg"
    text.write_text("not a log\n")
    assert "not a ULog file" in _refused(capsys, [str(text)], out)
    no_gps = without_topics(HOP, tmp_path / "no_gps.ulg", {"vehicle_gps_position", "sensor_gps"})
    assert "no vehicle_gps_position or sensor_gps" in _refused(capsys, [str(no_gps)], out)
    no_imu = without_topics(HOP, tmp_path / "no_imu.ulg", {"sensor_combined"})
    assert "no sensor_combined" in _refused(capsys, [str(no_imu)], out)
    assert "outside the log" in _refused(capsys, [str(HOP), "--window", "20:45"], out)
    assert "ends before the replay starts" in _refused(capsys, [str(HOP), "--window", "1:5"], out)
    assert "--fixed-lag 0.1 s is shorter" in _refused(capsys, [str(HOP), "--fixed-lag", "0.1"], out)
    cut = tmp_path / "cut.ulg"
    cut.write_bytes(HOP.read_bytes()[:500_000])
    assert "truncated" in _refused(capsys, [str(cut)], out)
    folder = tmp_path / "csvlog"
    folder.mkdir()
    _write(folder / "imu.csv", ["time_s", "gyro_x_rad_s"], [[0.0, 0.0], [0.01, 0.0]])
    _write(folder / "gps.csv", ["time_s"], [[0.0]])
    assert "missing columns" in _refused(capsys, [str(folder)], out)
