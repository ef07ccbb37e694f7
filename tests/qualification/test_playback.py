"""``flight-diagrams playback``: the Meshcat page of a mission, flown or replayed from a trace (fast tier).

The page's scene commands are msgpack blobs in ``data:`` URIs; the tests decode the base64 and
look for the Meshcat paths in the bytes. The browser tests (tests/browser) render the pages.
"""

import base64
import re

import numpy as np
import pytest

from qualification import cli, playback, reports
from qualification.checks import Check
from qualification.traces import Trace
from vehicles.missions import mission
from user_missions import user_mission

BLOB = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)')
SCENE_PATHS = ("/flight/vehicle/model", "/flight/trail/seg000", "/flight/reference", "/flight/waypoints/wp00",
               "/flight/ground", "/flight/ground_grid")


def scene_bytes(page: str) -> bytes:
    """Every Meshcat command of a StaticHtml page, concatenated (msgpack bytes)."""
    blobs = BLOB.findall(page)
    assert blobs, "no embedded Meshcat commands"
    return b"".join(base64.b64decode(b) for b in blobs)


def synthetic_columns(vehicle: str, duration_s: float = 2.0, step_s: float = 0.01):
    """A short, plausible trace of ``vehicle``: a climbing, yawing vehicle (and its reference for RDD2)."""
    t = np.arange(round(duration_s / step_s) + 1) * step_s
    yaw = 0.5 * t
    columns = ["time_s"] + list(playback.POSITION) + list(playback.ATTITUDE)
    data = [t, 0.5 * t, 0.2 * t, 0.1 + 0.5 * t, np.cos(yaw / 2), 0 * t, 0 * t, np.sin(yaw / 2)]
    if vehicle == "rdd2":
        columns += list(playback.REFERENCE) + ["controller.rotor_command.1"]
        data += [0.5 * t + 0.05, 0.2 * t, 0.1 + 0.5 * t, np.full_like(t, 0.4)]
    else:
        columns += ["surrogate.controls.throttle"]
        data += [np.full_like(t, 0.6)]
    return columns, np.column_stack(data)


def write_trace(path, vehicle="rdd2", **kwargs):
    columns, data = synthetic_columns(vehicle, **kwargs)
    Trace(tuple(columns), data).write_csv(path)
    return path


def assert_self_contained(page: str):
    """No external resource the page needs to render: every script inline, every fetch a data: URI."""
    assert not re.search(r"<(script|link|img|iframe)\b[^>]*\b(src|href)\s*=\s*['\"]?(https?:)?//", page, re.I)
    assert "<script src" not in page.lower()
    fetched = re.findall(r'fetch\("([^"]{0,40})', page)
    assert fetched and all(f.startswith("data:") for f in fetched), {f for f in fetched if not f.startswith("data:")}


def test_replay_from_a_trace_csv_writes_a_self_contained_page(tmp_path, capsys):
    trace = write_trace(tmp_path / "trace.csv", "rdd2")
    out = tmp_path / "pages" / "truth.html"
    assert cli.main(["playback", "rdd2/truth", "--trace", str(trace), "--out", str(out)]) == 0
    assert str(out) in capsys.readouterr().out
    page = out.read_text()
    assert 1.5e6 < len(page) < 6e6
    assert_self_contained(page)
    scene = scene_bytes(page)
    for path in SCENE_PATHS + ("/flight/reference_marker",):
        assert path.encode() in scene, path
    for part in ("rotor1", "rotor2", "rotor3", "rotor4", "arm1", "body"):
        assert f"/flight/vehicle/model/{part}".encode() in scene, part
    assert b"/flight/vehicle" in scene and b"set_animation" in scene  # the poses are an animation
    waypoints = len(mission("rdd2", "truth").waypoints_enu_m)
    assert f"/flight/waypoints/wp{waypoints - 1:02d}".encode() in scene
    assert f"/flight/waypoints/wp{waypoints:02d}".encode() not in scene
    assert "<title>RDD2 truth: flight-diagrams playback</title>" in page
    assert "61 frames at 30 fps" in page  # 2 s decimated from 100 Hz to 30 fps
    assert f"replayed from {trace}" in page
    assert list(tmp_path.joinpath("pages").iterdir()) == [out]  # no temporary left behind


def test_cubs2_is_a_high_wing_aircraft_and_the_route_is_its_reference(tmp_path):
    trace = write_trace(tmp_path / "trace.csv", "cubs2")
    out = tmp_path / "pattern.html"
    assert cli.main(["playback", "pattern", "--trace", str(trace), "--out", str(out), "--fps", "10"]) == 0
    page = out.read_text()
    scene = scene_bytes(page)
    for part in ("wing", "fuselage", "stabilizer", "fin", "propeller", "wheel_left", "wheel_right", "tailwheel"):
        assert f"/flight/vehicle/model/{part}".encode() in scene, part
    assert b"rotor1" not in scene and b"/flight/reference_marker" not in scene
    for path in SCENE_PATHS:
        assert path.encode() in scene, path
    assert "21 frames at 10 fps" in page and "reference route" in page


def test_the_vehicle_is_enlarged_only_as_the_scene_needs():
    shown = playback.flight(mission("cubs2", "altitude"), Trace(*_tuple(synthetic_columns("cubs2"))))
    assert "true size" not in playback.render(shown)  # a 180 m route: a 0.6 m aircraft is drawn larger
    assert "true size" in playback.render(shown, vehicle_scale=1.0)
    small = playback.Flight("rdd2", "truth", shown.time_s, shown.position, shown.attitude, None,
                            np.zeros((2, 3)), "test")
    assert "vehicle true size" in playback.render(small)


def _tuple(columns_data):
    columns, data = columns_data
    return tuple(columns), data


@pytest.mark.parametrize("spec", ["rdd2/truth", "cubs2/altitude"])
def test_flying_a_mission_writes_its_page(tmp_path, spec):
    out = tmp_path / "flown.html"
    assert cli.main(["playback", spec, "--duration", "0.5", "--out", str(out)]) == 0
    page = out.read_text()
    assert_self_contained(page)
    scene = scene_bytes(page)
    for path in SCENE_PATHS:
        assert path.encode() in scene, path
    assert "simulated 0.5 s" in page and "16 frames at 30 fps" in page


def test_flight_reads_the_trace_columns():
    columns, data = synthetic_columns("rdd2")
    data[:, 4:8] *= 1.0004  # within the unit-norm tolerance: normalised
    shown = playback.flight(mission("rdd2", "truth"), Trace(tuple(columns), data), duration_s=1.0)
    assert shown.time_s[-1] == pytest.approx(1.0) and len(shown.time_s) == 101
    np.testing.assert_allclose(shown.position[:, 0], 0.5 * shown.time_s)
    np.testing.assert_allclose(np.linalg.norm(shown.attitude, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(shown.reference[:, 0], 0.5 * shown.time_s + 0.05)
    np.testing.assert_allclose(shown.waypoints, mission("rdd2", "truth").waypoints_enu_m)


def _malformed(tmp_path, kind):
    path = tmp_path / "trace.csv"
    columns, data = synthetic_columns("rdd2")
    text = ",".join(columns) + "\n" + "\n".join(",".join(f"{v:.9g}" for v in row) for row in data) + "\n"
    lines = text.splitlines()
    if kind == "empty":
        text = ""
    elif kind == "header only":
        text = lines[0] + "\n"
    elif kind == "not a number":
        text = "\n".join(lines[:5] + [lines[5].replace(lines[5].split(",")[2], "abc", 1)] + lines[6:])
    elif kind == "ragged row":
        text = "\n".join(lines[:5] + [lines[5] + ",1.0"] + lines[6:])
    elif kind == "missing attitude":
        keep = [i for i, c in enumerate(columns) if not c.startswith("plant.state.attitude")]
        text = "\n".join(",".join(line.split(",")[i] for i in keep) for line in lines)
    elif kind == "time not first":
        text = "\n".join(",".join(line.split(",")[1:] + line.split(",")[:1]) for line in lines)
    elif kind == "time goes back":
        text = "\n".join(lines[:6] + [lines[4]] + lines[6:])
    elif kind == "not a unit quaternion":
        cells = lines[3].split(",")
        cells[4] = "2.0"
        text = "\n".join(lines[:3] + [",".join(cells)] + lines[4:])
    elif kind == "nan position":
        cells = lines[3].split(",")
        cells[1] = "nan"
        text = "\n".join(lines[:3] + [",".join(cells)] + lines[4:])
    elif kind == "binary":
        path.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe")
        return path
    elif kind == "another vehicle's trace":
        return write_trace(path, "cubs2")
    path.write_text(text)
    return path


@pytest.mark.parametrize("kind", ["empty", "header only", "not a number", "ragged row", "missing attitude",
                                  "time not first", "time goes back", "not a unit quaternion", "nan position",
                                  "binary", "another vehicle's trace"])
def test_a_malformed_trace_is_one_line_exit_2_and_no_file(tmp_path, capsys, kind):
    trace = _malformed(tmp_path, kind)
    out = tmp_path / "out" / "page.html"
    assert cli.main(["playback", "rdd2/truth", "--trace", str(trace), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("flight-diagrams playback: ") and err.count("\n") == 1, err
    assert str(trace) in err or "trace" in err
    assert "Traceback" not in err
    assert not out.exists() and not (tmp_path / "out").exists()


@pytest.mark.parametrize("args, words", [
    (["rdd2/nope"], "rdd2 has no mission 'nope'"),
    (["nope"], "no vehicle has a mission 'nope'"),
    (["boat/truth"], "unknown vehicle 'boat'"),
    (["cubs2/truth"], "cubs2 has no mission 'truth'"),
    (["rdd2/truth", "--duration", "0"], "--duration must be > 0"),
    (["rdd2/truth", "--fps", "0"], "--fps must be within"),
    (["rdd2/truth", "--vehicle-scale", "-1"], "--vehicle-scale must be > 0"),
    (["rdd2/truth", "--trace", "/no/such/trace.csv"], "/no/such/trace.csv"),
])
def test_bad_input_is_one_line_exit_2_and_no_file(tmp_path, capsys, args, words):
    out = tmp_path / "page.html"
    assert cli.main(["playback", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("flight-diagrams playback: ") and err.count("\n") == 1, err
    assert words in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_out_must_not_be_a_folder(tmp_path, capsys):
    trace = write_trace(tmp_path / "trace.csv")
    assert cli.main(["playback", "rdd2/truth", "--trace", str(trace), "--out", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err


def test_write_mission_writes_links_and_receipts_the_playback(tmp_path):
    import json

    columns, data = synthetic_columns("rdd2")
    trace = Trace(tuple(columns), data)
    m = mission("rdd2", "truth")
    page = playback.for_report(m, trace)
    assert page is not None and page.startswith("<!DOCTYPE html>")
    checks = [Check("truth", "example", True, 1.0, 2.0, "<=", "m")]
    written = reports.write_mission(tmp_path, "rdd2", "truth", checks, {"x": 1.0}, trace, playback_html=page)
    assert tmp_path / "playback.html" in written
    assert (tmp_path / "playback.html").read_text() == page
    assert "href='playback.html'" in (tmp_path / "report.html").read_text()
    prov = json.loads((tmp_path / "provenance.json").read_text())
    assert prov["artifacts"]["playback.html"] == playback_sha(tmp_path / "playback.html")
    # without the hook nothing changes
    other = tmp_path / "plain"
    reports.write_mission(other, "rdd2", "truth", checks, {"x": 1.0}, trace)
    assert not (other / "playback.html").exists() and "href='playback.html'" not in (other / "report.html").read_text()


def playback_sha(path):
    import hashlib

    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_the_cubs2_page_draws_the_planned_path_and_rdd2_has_none():
    m = mission("cubs2", "pattern")
    columns, data = synthetic_columns("cubs2")
    shown = playback.flight(m, Trace(tuple(columns), data))
    # the outer loop's planned path: a closed loop around the 30 m x 20 m rectangle at 3 m
    assert shown.planned_path.shape[1] == 3 and np.allclose(shown.planned_path[:, 2], 3.0)
    assert shown.planned_path[:, 0].max() == pytest.approx(30.0, abs=0.3)
    assert b"/flight/planned_path" in scene_bytes(playback.render(shown))
    columns, data = synthetic_columns("rdd2")
    assert playback.flight(mission("rdd2", "truth"), Trace(tuple(columns), data)).planned_path is None


def test_for_report_never_fails_a_mission(capsys):
    m = mission("rdd2", "truth")
    assert playback.for_report(m, None) is None
    columns, data = synthetic_columns("rdd2")
    data[3, 1] = np.nan
    assert playback.for_report(m, Trace(tuple(columns), data)) is None
    assert "playback rdd2/truth: not written" in capsys.readouterr().err


# --- a user's own mission file -------------------------------------------------------------------


def user_file(tmp_path, vehicle="cubs2", name="my_hold", **changes):
    """A user's copy of a shipped mission (cubs2 altitude, rdd2 truth) under another name, with ``changes``."""
    shipped = {"cubs2": "altitude", "rdd2": "truth"}[vehicle]
    return user_mission(tmp_path / "user", vehicle, shipped, name, **changes)


def test_a_users_mission_file_is_flown_and_replayed(tmp_path, monkeypatch):
    path = user_file(tmp_path)
    out = tmp_path / "flown.html"
    assert cli.main(["playback", str(path), "--duration", "0.5", "--out", str(out)]) == 0
    page = out.read_text()
    assert "my_hold" in page and "simulated 0.5 s" in page
    trace = write_trace(tmp_path / "trace.csv", "rdd2")
    rdd2_path = user_file(tmp_path, "rdd2", "my_box")
    monkeypatch.chdir(tmp_path)
    assert cli.main(["playback", str(rdd2_path), "--trace", str(trace)]) == 0
    page = (tmp_path / "artifacts" / "playback" / "rdd2" / "my_box.html").read_text()
    assert "my_box" in page and f"replayed from {trace}" in page


@pytest.mark.parametrize("changes, words", [
    ({'name = "my_hold"': 'name = "../../escape"'}, "mission.name must be an identifier"),
    ({"duration_s = 16.0": "duration_s = 1e300"}, "mission.duration_s must be within (0, 3600] s, got 1e+300"),
    ({"output_step_s = 0.02": "output_step_s = 1e-9"}, "mission.output_step_s must be within [0.0001, 10] s"),
    ({"cruise_speed_m_s = 4.0": "cruise_speed_m_s = 1e6"}, "route.cruise_speed_m_s must be within (0, 100] m/s"),
    ({"[logic]": "[logic]\nlaps = 2"}, "logic.laps is not a known key"),
])
def test_a_users_mission_file_is_validated_like_the_shipped_ones(tmp_path, capsys, changes, words):
    path = user_file(tmp_path, **changes)
    out = tmp_path / "page.html"
    assert cli.main(["playback", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"flight-diagrams playback: {path}: ") and err.count("\n") == 1, err
    assert words in err and not out.exists()


def test_a_windy_trace_draws_the_wind_arrow_along_the_wind():
    columns, data = synthetic_columns("rdd2")
    wind = np.column_stack([np.full(len(data), 3.0), np.full(len(data), -4.0), np.zeros(len(data))])
    columns = list(columns) + list(playback.WIND)
    data = np.hstack([data, wind])
    shown = playback.flight(mission("rdd2", "truth"), Trace(tuple(columns), data), duration_s=1.0)
    np.testing.assert_array_equal(shown.wind[0], [3.0, -4.0, 0.0])
    pose, length = playback._wind_pose(shown.wind[0], shown.position[0], 0.1, 10.0)
    np.testing.assert_allclose(pose.rotation().matrix()[:, 0], [0.6, -0.8, 0.0], atol=1e-15)  # +x along the wind
    assert length == pytest.approx(0.5)  # 0.1 m per m/s of a 5 m/s wind
    page = playback.render(shown)
    assert "wind arrow" in page  # the caption names the arrow (the scene itself is packed)
    assert playback.flight(mission("rdd2", "truth"), Trace(*synthetic_columns("rdd2")), duration_s=1.0).wind is None
