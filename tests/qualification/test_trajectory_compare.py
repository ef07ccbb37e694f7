"""``flight-diagrams trajectory-compare`` and the canonical 7-column trajectory log.

Independent truths: synthetic logs with known constant offsets (position, altitude,
yaw across the +-pi wrap, time lags and start-time shifts) must give exactly those
errors; linear motion sampled at other timestamps must interpolate to zero error;
each limit must hold at its threshold and trip one ulp above it; the command line
must exit 0/1/2 with no traceback, and a bad input must leave the output folder
untouched. Expected values are written out from the spec's formulas (tooling.md
§10, §12), not computed with the module under test.
"""

import csv
import hashlib
import io
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from qualification import trajectory_compare as tc
from qualification import trajectory_log as tl
from qualification.trajectory_log import TrajectoryLog

EXE = [sys.executable, "-m", "qualification.cli", "trajectory-compare"]
HEADER = "time_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad"
OUTPUTS = sorted(["trajectory-comparison.png", "trajectory-position.png", "trajectory-attitude.png",
                  "trajectory-errors.png", "trajectory-comparison.json", "trajectory-comparison.md",
                  "trajectory-comparison.html"])


def wrap(a):
    """Independent wrap into (-pi, pi]: the textbook atan2 form."""
    return np.arctan2(np.sin(a), np.cos(a))


def write_csv(path, rows, header=HEADER):
    """Plain-text writer, independent of ``trajectory_log.write_log``."""
    with open(path, "w", newline="") as fh:
        fh.write(header + "\n")
        for row in rows:
            fh.write(",".join(repr(float(v)) for v in row) + "\n")
    return path


def gold_motion(t):
    """A turning, climbing flight whose yaw crosses +-pi at t = 5 s."""
    x = 20.0 * np.sin(0.2 * t)
    y = 8.0 * (1.0 - np.cos(0.2 * t)) + 0.5 * t
    z = 3.0 + 0.4 * np.sin(0.7 * t)
    roll = 0.3 * np.sin(0.5 * t)
    pitch = 0.1 * np.cos(0.3 * t)
    yaw = wrap(math.pi - 0.5 + 0.1 * t)
    return np.column_stack([t, x, y, z, roll, pitch, yaw])


@pytest.fixture
def gold_table():
    return gold_motion(np.linspace(0.0, 10.0, 501))


def log(table, source="<test>"):
    return TrajectoryLog.from_table(table, source)


# --- known offsets ------------------------------------------------------------------------


def test_constant_offsets_are_reported_exactly(gold_table):
    yaw = gold_table[:, 6]
    assert yaw.max() > 3.1 and yaw.min() < -3.1  # the gold log really crosses the wrap
    cand = gold_table.copy()
    cand[:, 0] += 1000.0  # a start-time shift: both logs are re-based, so it must not matter
    cand[:, 1] += 0.3  # 0.3 m east
    cand[:, 3] -= 0.2  # 0.2 m lower
    cand[:, 6] = wrap(yaw + 0.05)  # yaw +0.05 rad, crossing +-pi at a different instant
    assert np.any(np.abs(np.diff(cand[:, 6])) > 6.0)
    r = tc.compare(log(gold_table), log(cand))
    m = r.metrics
    tol = 1e-9
    assert m["x_mean_offset_m"] == pytest.approx(0.3, abs=tol)
    assert m["y_mean_offset_m"] == pytest.approx(0.0, abs=tol)
    assert m["z_mean_offset_m"] == pytest.approx(-0.2, abs=tol)
    assert m["horizontal_rmse_m"] == pytest.approx(0.3, abs=tol)
    assert m["horizontal_max_m"] == pytest.approx(0.3, abs=tol)
    assert m["altitude_rmse_m"] == pytest.approx(0.2, abs=tol)
    assert m["altitude_max_m"] == pytest.approx(0.2, abs=tol)
    for key in ("position_rmse_m", "position_p95_m", "position_max_m"):
        assert m[key] == pytest.approx(math.hypot(0.3, 0.2), abs=tol)
    yaw_deg = 0.05 * 180.0 / math.pi
    assert m["yaw_mean_offset_deg"] == pytest.approx(yaw_deg, abs=1e-7)
    assert m["yaw_max_deg"] == pytest.approx(yaw_deg, abs=1e-7)  # no 360-degree spike at the wrap
    assert m["roll_max_deg"] == pytest.approx(0.0, abs=1e-7)
    assert m["pitch_max_deg"] == pytest.approx(0.0, abs=1e-7)
    assert m["attitude_p95_deg"] == pytest.approx(yaw_deg, abs=1e-7)
    assert m["attitude_max_deg"] == pytest.approx(yaw_deg, abs=1e-7)
    assert m["duration_delta_s"] == pytest.approx(0.0, abs=1e-9)
    assert m["reference_duration_s"] == pytest.approx(10.0, abs=1e-12)
    assert m["samples_compared"] >= 500
    assert r.passed and r.failed == []


def test_a_time_lag_on_linear_motion_is_a_position_error():
    v, lag = 2.0, 0.15
    t = np.linspace(0.0, 8.0, 161)
    gold = np.column_stack([t, v * t, np.zeros_like(t), np.full_like(t, 5.0), 0 * t, 0 * t, 0 * t])
    late = gold.copy()
    late[:, 1] = v * (t - lag)  # the candidate is where the gold was `lag` seconds earlier
    m = tc.compare(log(gold), log(late)).metrics
    assert m["position_rmse_m"] == pytest.approx(v * lag, abs=1e-12)
    assert m["x_mean_offset_m"] == pytest.approx(-v * lag, abs=1e-12)
    assert m["altitude_rmse_m"] == 0.0


def test_a_shorter_candidate_is_compared_over_the_overlap_and_flagged_by_duration(gold_table):
    short = gold_table[gold_table[:, 0] <= 9.7 + 1e-12]
    m = tc.compare(log(gold_table), log(short)).metrics
    assert m["candidate_duration_s"] == pytest.approx(9.7)
    assert m["duration_delta_s"] == pytest.approx(0.3)
    assert m["overlap_s"] == pytest.approx(9.7)
    assert m["samples_compared"] == int(np.sum(gold_table[:, 0] <= m["overlap_s"]))
    assert m["position_max_m"] == pytest.approx(0.0, abs=1e-12)
    r = tc.compare(log(gold_table), log(short))
    assert r.failed == ["duration"]
    # a longer candidate: its tail is ignored, every gold sample is compared
    m = tc.compare(log(short), log(gold_table)).metrics
    assert m["samples_compared"] == short.shape[0]
    assert m["duration_delta_s"] == pytest.approx(0.3)


# --- interpolation ------------------------------------------------------------------------


def test_linear_motion_sampled_elsewhere_interpolates_to_zero_error():
    """Position and yaw linear in time (yaw crossing +-pi twice), candidate on an irregular grid."""
    rng = np.random.default_rng(7)

    def linear(t):
        return np.column_stack([t, 1.5 * t - 2.0, -0.7 * t, 2.0 + 0.25 * t,
                                0.02 * t - 0.1, -0.03 * t, wrap(3.0 + 0.8 * t)])

    gold = linear(np.linspace(0.0, 10.0, 201))
    inner = np.sort(rng.uniform(0.0, 10.0, 57))
    cand = linear(np.concatenate([[0.0], inner, [10.0]]))
    assert cand[1:-1, 0].tolist() != gold[1:-1, 0].tolist()
    m = tc.compare(log(gold), log(cand)).metrics
    assert m["position_max_m"] < 1e-12
    assert m["attitude_max_deg"] < 1e-9
    assert m["samples_compared"] == 201


def test_interpolate_clamps_and_takes_the_short_way_round_the_wrap():
    t = np.array([0.0, 1.0, 3.0])
    values = np.array([[0.0, math.pi - 0.1], [2.0, -math.pi + 0.1], [6.0, -math.pi + 0.3]])
    q = np.array([-1.0, 0.0, 0.25, 0.5, 1.0, 2.0, 3.0, 9.0])
    out = tc.interpolate(t, values, q, angle_columns=(1,))
    np.testing.assert_allclose(out[:, 0], [0.0, 0.0, 0.5, 1.0, 2.0, 4.0, 6.0, 6.0], atol=1e-15)
    expected = wrap(np.array([math.pi - 0.1, math.pi - 0.1, math.pi - 0.05, math.pi,
                              -math.pi + 0.1, -math.pi + 0.2, -math.pi + 0.3, -math.pi + 0.3]))
    np.testing.assert_allclose(wrap(out[:, 1] - expected), 0.0, atol=1e-14)
    assert abs(out[3, 1]) == pytest.approx(math.pi, abs=1e-14)  # the naive average would be 0
    assert np.all(np.abs(out[:, 1]) <= math.pi)


def test_percentile_and_rmse_follow_the_spec_definitions():
    e = [4.0, 1.0, 3.0, 2.0]  # sorted 1 2 3 4; index 0.95 * 3 = 2.85 -> 3 + 0.85 * (4 - 3)
    assert tc.percentile(e, 0.95) == pytest.approx(3.85, abs=1e-15)
    assert tc.rmse(e) == pytest.approx(math.sqrt(30.0 / 4.0), abs=1e-15)
    assert math.isnan(tc.percentile([], 0.95)) and math.isnan(tc.rmse([]))


# --- limits -------------------------------------------------------------------------------


def test_default_limits_are_the_specs():
    assert tc.Limits() == tc.Limits(duration_delta_s=0.25, position_rmse_m=1.0, position_p95_m=2.0,
                                    altitude_rmse_m=0.5, attitude_p95_deg=15.0)


def dyadic_pair(dx=0.0, dz=0.0, droll=0.0, t_end=10.0, cand_t_end=None):
    """Gold and candidate on a dyadic grid (every difference exact in binary floating point)."""
    t = np.arange(41) * 0.25
    gold = np.column_stack([t, 0.125 * np.arange(41), np.full(41, 1.0), np.full(41, 4.0),
                            np.zeros(41), np.zeros(41), np.zeros(41)])
    cand = gold.copy()
    cand[:, 1] += dx
    cand[:, 3] += dz
    cand[:, 4] += droll
    if cand_t_end is not None:
        cand[-1, 0] = cand_t_end
    return log(gold), log(cand)


TINY = 2.0**-40  # above the rounding of the grid (|x| < 8, ulp 2^-50), far below any limit's meaning


@pytest.mark.parametrize("check, kwargs, above", [
    ("duration", dict(cand_t_end=10.25), dict(cand_t_end=math.nextafter(10.25, 11.0))),
    ("position_rmse", dict(dx=1.0), dict(dx=1.0 + TINY)),
    ("position_p95", dict(dx=2.0), dict(dx=2.0 + TINY)),
    ("altitude_rmse", dict(dz=-0.5), dict(dz=-0.5 - TINY)),
])
def test_each_limit_holds_at_its_default_threshold_and_trips_just_above_it(check, kwargs, above):
    at = tc.compare(*dyadic_pair(**kwargs))
    metric, limit = tc.CHECKS[check]
    assert at.metrics[metric] == getattr(tc.Limits(), limit)  # exactly at the threshold
    assert at.checks[check] is True
    over = tc.compare(*dyadic_pair(**above))
    assert over.metrics[metric] > getattr(tc.Limits(), limit)
    assert over.checks[check] is False and not over.passed


def test_attitude_limit_is_inclusive():
    r = tc.compare(*dyadic_pair(droll=0.2))
    p95 = r.metrics["attitude_p95_deg"]
    assert p95 == pytest.approx(0.2 * 180 / math.pi, abs=1e-9)
    assert tc.compare(*dyadic_pair(droll=0.2), tc.Limits(attitude_p95_deg=p95)).checks["attitude_p95"]
    below = tc.Limits(attitude_p95_deg=math.nextafter(p95, 0.0))
    assert not tc.compare(*dyadic_pair(droll=0.2), below).checks["attitude_p95"]


@pytest.mark.parametrize("bad", [-1e-9, math.nan, math.inf])
def test_limits_must_be_finite_and_nonnegative(bad):
    with pytest.raises(ValueError, match="--position-rmse-max-m"):
        tc.Limits(position_rmse_m=bad)
    assert tc.Limits(position_rmse_m=0.0).position_rmse_m == 0.0


# --- the log contract ---------------------------------------------------------------------


def test_write_then_read_round_trips_exactly(tmp_path, gold_table):
    path = tl.write_log(tmp_path / "a" / "trajectory.csv", log(gold_table))
    assert open(path).readline().strip() == HEADER
    back = tl.read_log(path, exact=True)
    np.testing.assert_array_equal(back.table(), gold_table)
    assert back.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    assert sorted(p.name for p in path.parent.iterdir()) == ["trajectory.csv"]


def test_extra_and_reordered_columns_are_accepted_unless_exact(tmp_path):
    path = tmp_path / "wide.csv"
    path.write_text("yaw_rad,airspeed,time_s,x_m,y_m,z_m,roll_rad,pitch_rad\n"
                    "0.5,9,0,1,2,3,0.1,0.2\n0.6,9,1,2,3,4,0.1,0.2\n")
    got = tl.read_log(path)
    np.testing.assert_array_equal(got.table(), [[0, 1, 2, 3, 0.1, 0.2, 0.5], [1, 2, 3, 4, 0.1, 0.2, 0.6]])
    with pytest.raises(ValueError, match="header must be exactly"):
        tl.read_log(path, exact=True)


MALFORMED = {
    "bad header": ("time,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad\n0,0,0,0,0,0,0\n1,0,0,0,0,0,0\n",
                   "missing time_s"),
    "repeated column": (HEADER + ",x_m\n0,0,0,0,0,0,0,0\n1,0,0,0,0,0,0,0\n", "repeats x_m"),
    "non-numeric": (HEADER + "\n0,0,0,0,0,0,0\n1,0,abc,0,0,0,0\n", "line 3: y_m is not a number: 'abc'"),
    "NaN": (HEADER + "\n0,0,0,0,0,0,0\n1,0,0,nan,0,0,0\n", "line 3: z_m must be finite"),
    "infinite": (HEADER + "\n0,0,0,0,0,0,0\n1,0,0,0,0,0,inf\n", "yaw_rad must be finite"),
    "non-increasing time": (HEADER + "\n0,0,0,0,0,0,0\n1,0,0,0,0,0,0\n1,0,0,0,0,0,0\n",
                            "line 4: time must increase strictly"),
    "decreasing time": (HEADER + "\n0,0,0,0,0,0,0\n-1,0,0,0,0,0,0\n", "time must increase strictly"),
    "too few rows": (HEADER + "\n0,0,0,0,0,0,0\n", "at least 2 data rows, got 1"),
    "ragged row": (HEADER + "\n0,0,0,0,0,0,0\n1,0,0,0,0,0\n", "line 3: 6 fields, but the header has 7"),
    "empty file": ("", "empty file"),
    "binary": (None, "not a UTF-8 text CSV"),
    "underscore": (HEADER + "\n0,0,0,0,0,0,0\n1_0,0,0,0,0,0,0\n", "line 3: time_s is not a number: '1_0'"),
    "huge value": (HEADER + "\n0,0,0,0,0,0,0\n1,1e300,0,0,0,0,0\n",
                   "line 3: x_m must be within [-1e+07, 1e+07] m, got 1e+300"),
    "huge angle": (HEADER + "\n0,0,0,0,0,0,0\n1,0,0,0,0,0,-2e4\n", "line 3: yaw_rad must be within [-10000, 10000] rad"),
    "huge time": (HEADER + "\n0,0,0,0,0,0,0\n1e300,0,0,0,0,0,0\n", "line 3: time_s must be within [-1e+10, 1e+10] s"),
    "hexadecimal": (HEADER + "\n0,0,0,0,0,0,0\n1,0x10,0,0,0,0,0\n", "line 3: x_m is not a number: '0x10'"),
    "non-ascii digit": (HEADER + "\n0,0,0,0,0,0,0\n1,\u0661,0,0,0,0,0\n", "line 3: x_m is not a number: '\u0661'"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_logs_are_refused_with_the_file_and_line(tmp_path, case):
    text, message = MALFORMED[case]
    path = tmp_path / "bad.csv"
    if text is None:
        path.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff")
    else:
        path.write_text(text)
    with pytest.raises(ValueError) as err:
        tl.read_log(path)
    assert message in str(err.value)
    assert str(path) in str(err.value)
    assert "\n" not in str(err.value)


def test_messages_print_plain_numbers(tmp_path):
    path = tmp_path / "flat.csv"
    path.write_text(HEADER + "\n0,0,0,0,0,0,0\n0.4,0,0,0,0,0,0\n0.4,0,0,0,0,0,0\n")
    with pytest.raises(ValueError) as err:
        tl.read_log(path)
    assert str(err.value) == f"{path}: line 4: time must increase strictly; time_s = 0.4 after 0.4"
    with pytest.raises(ValueError, match=r"sample 2: time must increase strictly; time_s = 0.4 after 0.4$"):
        TrajectoryLog(np.array([0.0, 0.4, 0.4]), np.zeros((3, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"sample 1: x_m must be within \[-1e\+07, 1e\+07\] m, got 1e\+300$"):
        TrajectoryLog(np.array([0.0, 1.0]), np.array([[0.0, 0, 0], [1e300, 0, 0]]), np.zeros((2, 3)))


def test_the_streaming_reader_equals_the_whole_text_parser_across_chunks(tmp_path, monkeypatch, gold_table):
    """Chunks of a few lines: the same table, digest and line numbers as one whole-text parse."""
    path = tmp_path / "gold.csv"
    text = HEADER + "\r\n\r\n" + "".join(",".join(repr(float(v)) for v in row) + ("\r\n" if i % 7 else "\n\n")
                                         for i, row in enumerate(gold_table))
    path.write_bytes(("\ufeff" + text).encode())
    monkeypatch.setattr(tl, "CHUNK_BYTES", 300)
    got = tl.read_log(path)
    np.testing.assert_array_equal(got.table(), gold_table)
    np.testing.assert_array_equal(tl.parse_log(text).table(), gold_table)
    assert got.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    lines = text.replace("\r\n", "\n").split("\n")
    k = lines.index(",".join(repr(float(v)) for v in gold_table[400]))  # a line far past the first chunk
    bad = list(lines)
    fields = bad[k].split(",")
    bad[k] = ",".join(fields[:2] + ["1_0"] + fields[3:])
    path.write_text("\n".join(bad))
    with pytest.raises(ValueError, match=rf"line {k + 1}: y_m is not a number: '1_0'"):
        tl.read_log(path)
    late = list(lines)
    late[k] = ",".join(["0.0"] + late[k].split(",")[1:])  # time goes back, in a later chunk
    path.write_text("\n".join(late))
    with pytest.raises(ValueError, match=rf"line {k + 1}: time must increase strictly; time_s = 0.0 after "):
        tl.read_log(path)


def test_a_big_log_is_read_in_chunks_with_bounded_memory(tmp_path):
    """A 40 MB log: the whole-text reader peaked at about 420 MB (and 22 s); the chunked one at about 65 MB."""
    import tracemalloc

    n = 300_000
    t = np.arange(n) * 0.01
    table = np.column_stack([t, 20 * np.sin(0.2 * t), 8 * np.cos(0.2 * t), 3 + np.sin(t), 0.3 * np.sin(t),
                             0.1 * np.cos(t), wrap(t)])
    path = tmp_path / "big.csv"
    with open(path, "w") as fh:
        fh.write(HEADER + "\n")
        np.savetxt(fh, table, delimiter=",", fmt="%.17g")
    assert path.stat().st_size > 35e6
    tracemalloc.start()
    try:
        got = tl.read_log(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    np.testing.assert_array_equal(got.table(), table)
    assert peak < 150e6, f"peak {peak / 1e6:.0f} MB"


def test_plots_thin_every_line_but_keep_its_spikes():
    t = np.arange(1_000_000) * 0.01
    y = np.sin(t)
    y[123_457] = 50.0  # one spike
    tt, yy = tc.thin(t, y)
    assert len(tt) <= tc.PLOT_POINTS + 2 and yy.max() == 50.0 and tt[0] == 0.0 and tt[-1] == t[-1]
    assert np.all(np.diff(tt) > 0) and yy.min() == pytest.approx(-1.0, abs=1e-6)
    assert tc.thin(t[:10], y[:10])[0].shape == (10,)
    idx = tc.stride(1_000_000)
    assert idx[0] == 0 and idx[-1] == 999_999 and len(idx) <= tc.PLOT_POINTS


# --- the start-time shift ------------------------------------------------------------------


def shifted_files(tmp_path, gold_table, shift=1000.0):
    gold = write_csv(tmp_path / "gold.csv", gold_table)
    later = gold_table.copy()
    later[:, 0] += shift
    return gold, write_csv(tmp_path / "later.csv", later)


def test_a_start_time_shift_is_warned_about(tmp_path, gold_table):
    """Logs at 0-10 s and 1000-1010 s used to pass silently (both re-based to 0)."""
    gold, later = shifted_files(tmp_path, gold_table)
    err = io.StringIO()
    assert tc.run(str(gold), [str(later)], tmp_path / "out", stream=io.StringIO(), warn_stream=err) == 0
    assert err.getvalue() == ("flight-diagrams trajectory-compare: warning: 'later' starts 1000 s after the gold log "
                              "(1000 s against 0 s); both were shifted to start at 0 s, so their times were compared "
                              "as simultaneous (--no-time-shift compares their own times)\n")
    report = json.loads((tmp_path / "out" / "trajectory-comparison.json").read_text())
    assert report["time_shift"] is True and report["comparisons"][0]["metrics"]["start_offset_s"] == 1000.0
    assert report["comparisons"][0]["warnings"][0].startswith("starts 1000 s after the gold log")
    assert report["comparisons"][0]["start_time_s"] == 1000.0
    assert "Warnings:" in (tmp_path / "out" / "trajectory-comparison.md").read_text()
    err = io.StringIO()  # a shift within the 1 ms tolerance is not worth a warning
    gold, near = shifted_files(tmp_path, gold_table, shift=5e-4)
    assert tc.run(str(gold), [str(near)], tmp_path / "out", stream=io.StringIO(), warn_stream=err) == 0
    assert err.getvalue() == ""


def test_without_the_time_shift_logs_compare_on_their_own_times(tmp_path, gold_table):
    g, c = log(gold_table), log(gold_table[gold_table[:, 0] >= 2.0 - 1e-12])  # starts 2 s late
    r = tc.compare(g, c, time_shift=False)
    assert r.metrics["duration_delta_s"] == pytest.approx(2.0) and r.metrics["overlap_s"] == pytest.approx(8.0)
    assert r.metrics["position_max_m"] == 0.0 and r.failed == ["duration"] and r.warnings == []
    shifted = tc.compare(g, c)  # re-based: the late start is compared as if it were the start
    assert shifted.metrics["position_max_m"] > 1.0 and shifted.warnings
    apart = gold_table.copy()
    apart[:, 0] += 1000.0
    with pytest.raises(ValueError, match=r"\(1000 to 1010 s\) and the gold log <test> \(0 to 10 s\) share no time"):
        tc.compare(g, log(apart), time_shift=False)


def test_cli_no_time_shift(tmp_path, gold_table):
    gold, later = shifted_files(tmp_path, gold_table)
    result = cli(gold, later, "--no-time-shift", "--out", tmp_path / "out")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip().splitlines() == [
        f"flight-diagrams trajectory-compare: {later} (1000 to 1010 s) and the gold log {gold} (0 to 10 s) share no "
        f"time: without --no-time-shift both are shifted to start at 0 s"]
    assert not (tmp_path / "out").exists()
    result = cli(gold, later, "--out", tmp_path / "out")
    assert result.returncode == 0 and "warning: 'later' starts 1000 s after the gold log" in result.stderr
    assert cli(gold, gold, "--no-time-shift", "--out", tmp_path / "same").returncode == 2  # duplicate labels
    result = cli(gold, f"again={gold}", "--no-time-shift", "--out", tmp_path / "same")
    assert result.returncode == 0 and result.stderr == ""
    assert json.loads((tmp_path / "same" / "trajectory-comparison.json").read_text())["time_shift"] is False


# --- the report, in process ---------------------------------------------------------------


def offset_files(tmp_path, gold_table, east=0.3):
    gold = write_csv(tmp_path / "gold.csv", gold_table)
    cand_table = gold_table.copy()
    cand_table[:, 1] += east
    cand_table[:, 3] -= 0.2
    cand_table[:, 6] = wrap(cand_table[:, 6] + 0.05)
    cand = write_csv(tmp_path / "sil.csv", cand_table)
    return gold, cand


def test_run_writes_the_report_with_metrics_limits_verdicts_and_digests(tmp_path, gold_table):
    gold, cand = offset_files(tmp_path, gold_table)
    far = gold_table.copy()
    far[:, 2] += 1.5  # 1.5 m north: fails the 1 m RMSE limit, passes the 2 m p95 limit
    far_path = write_csv(tmp_path / "far.csv", far)
    out = tmp_path / "report"
    stream = io.StringIO()
    assert tc.run(f"ref={gold}", [str(cand), f"bil={far_path}"], out, stream=stream) == 1
    assert sorted(p.name for p in out.iterdir()) == OUTPUTS
    report = json.loads((out / "trajectory-comparison.json").read_text())
    assert report["passed"] is False
    assert report["reference"]["label"] == "ref"
    assert report["reference"]["sha256"] == hashlib.sha256(gold.read_bytes()).hexdigest()
    assert report["limits"] == {"duration_delta_s": 0.25, "position_rmse_m": 1.0, "position_p95_m": 2.0,
                                "altitude_rmse_m": 0.5, "attitude_p95_deg": 15.0}
    sil, bil = report["comparisons"]
    assert (sil["label"], sil["passed"], bil["label"], bil["passed"]) == ("sil", True, "bil", False)
    assert sil["sha256"] == hashlib.sha256(cand.read_bytes()).hexdigest()
    assert sil["metrics"]["x_mean_offset_m"] == pytest.approx(0.3, abs=1e-9)
    assert sil["metrics"]["z_mean_offset_m"] == pytest.approx(-0.2, abs=1e-9)
    assert sil["metrics"]["yaw_mean_offset_deg"] == pytest.approx(math.degrees(0.05), abs=1e-7)
    assert set(sil["checks"]) == {"duration", "position_rmse", "position_p95", "altitude_rmse", "attitude_p95"}
    assert bil["checks"]["position_rmse"] is False and bil["checks"]["position_p95"] is True
    assert bil["failed"] == ["position_rmse"]
    assert bil["metrics"]["position_rmse_m"] == pytest.approx(1.5, abs=1e-12)
    md = (out / "trajectory-comparison.md").read_text()
    assert "Result: **FAIL**" in md and "| sil | PASS |" in md and "| bil | FAIL |" in md
    assert "position_rmse 1.5 > 1" in md
    page = (out / "trajectory-comparison.html").read_text()
    for name in tc.PLOT_NAMES:
        assert f'src="{name}"' in page
    text = stream.getvalue()
    assert "FAIL bil:" in text and "PASS sil:" in text


def test_plots_have_the_specified_size_and_are_not_blank(tmp_path, gold_table):
    import matplotlib.image as mpimg

    gold, cand = offset_files(tmp_path, gold_table)
    out = tmp_path / "plots"
    assert tc.run(str(gold), [str(cand)], out, stream=io.StringIO()) == 0
    sizes = {"trajectory-comparison.png": (2340, 2700), "trajectory-position.png": (1800, 1980),
             "trajectory-attitude.png": (1800, 1980), "trajectory-errors.png": (1800, 1980)}
    for name, shape in sizes.items():
        image = mpimg.imread(out / name)
        assert image.shape[:2] == shape, name  # inches x dpi 180 (tooling.md §10)
        assert image[..., :3].std() > 0.05


def test_duplicate_and_blank_labels_are_refused(tmp_path, gold_table):
    gold, cand = offset_files(tmp_path, gold_table)
    with pytest.raises(ValueError, match="labels must be unique"):
        tc.run(str(gold), [f"gold={cand}"], tmp_path / "x")
    with pytest.raises(ValueError, match="non-blank label"):
        tc.run(str(gold), [f" ={cand}"], tmp_path / "x")
    assert not (tmp_path / "x").exists()


# --- the command line ---------------------------------------------------------------------


def cli(*args):
    return subprocess.run(EXE + [str(a) for a in args], capture_output=True, text=True, timeout=300)


def test_cli_exit_codes_0_and_1_end_to_end(tmp_path, gold_table):
    gold, cand = offset_files(tmp_path, gold_table, east=1.2)  # 1.2 m east: RMSE about 1.22 m > 1 m
    out = tmp_path / "out"
    failing = cli(gold, cand, "--out", out)
    assert failing.returncode == 1, failing.stdout + failing.stderr
    assert "Traceback" not in failing.stderr
    assert sorted(p.name for p in out.iterdir()) == OUTPUTS
    assert json.loads((out / "trajectory-comparison.json").read_text())["comparisons"][0]["failed"] == [
        "position_rmse"]
    passing = cli(gold, cand, "--out", out, "--position-rmse-max-m", "1.3")
    assert passing.returncode == 0, passing.stdout + passing.stderr
    assert json.loads((out / "trajectory-comparison.json").read_text())["limits"]["position_rmse_m"] == 1.3
    assert sorted(p.name for p in out.iterdir()) == OUTPUTS  # no temporary files left behind
    assert "trajectory comparison against 'gold': PASS" in passing.stdout


def test_cli_help_states_the_default_limits():
    out = subprocess.run([sys.executable, "-m", "qualification.cli", "trajectory-compare", "--help"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0
    text = " ".join(out.stdout.split())
    for field, option, unit, _ in tc.LIMIT_OPTIONS:
        assert f"{option} LIMIT pass limit (default: {float(getattr(tc.Limits(), field))} {unit})" in text
    assert "default: artifacts/compare" in text


CLI_ERRORS = {
    "missing file": (lambda d, g, c: [g, d / "nope.csv"], "cannot read the trajectory log"),
    "bad limit": (lambda d, g, c: [g, c, "--altitude-rmse-max-m", "-1"], "--altitude-rmse-max-m must be >= 0"),
    "nan limit": (lambda d, g, c: [g, c, "--attitude-p95-max-deg", "nan"], "must be finite"),
    "duplicate labels": (lambda d, g, c: [g, f"gold={c}"], "labels must be unique"),
    "blank path": (lambda d, g, c: [g, "sil="], "non-blank label and path"),
}


def _malformed_args(text):
    def make(d, g, c):
        bad = d / "bad.csv"
        if text is None:
            bad.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff")
        else:
            bad.write_text(text)
        return [g, bad]

    return make


for _case, (_text, _message) in MALFORMED.items():
    CLI_ERRORS[_case] = (_malformed_args(_text), _message)


@pytest.mark.parametrize("case", sorted(CLI_ERRORS))
def test_cli_input_errors_exit_2_with_one_line_and_leave_no_artifact(tmp_path, gold_table, case):
    make_args, message = CLI_ERRORS[case]
    gold, cand = offset_files(tmp_path, gold_table)
    out = tmp_path / "out"
    result = cli(*make_args(tmp_path, gold, cand), "--out", out)
    assert result.returncode == 2, result.stdout + result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("flight-diagrams trajectory-compare: ")
    assert message in lines[0]
    assert not out.exists()  # nothing written, not even the folder


def test_cli_bad_input_leaves_an_existing_report_untouched(tmp_path, gold_table):
    gold, cand = offset_files(tmp_path, gold_table)
    out = tmp_path / "out"
    assert cli(gold, cand, "--out", out).returncode == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    bad = tmp_path / "bad.csv"
    bad.write_text(HEADER + "\n0,0,0,0,0,0,0\n0,0,0,0,0,0,0\n")
    result = cli(gold, bad, "--out", out)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_cli_usage_errors_exit_2():
    result = cli()  # no GOLD, no CANDIDATE
    assert result.returncode == 2
    assert "usage: flight-diagrams trajectory-compare" in result.stderr
    assert "Traceback" not in result.stderr


def test_a_log_with_extra_columns_round_trips_through_the_cli(tmp_path, gold_table):
    gold = write_csv(tmp_path / "gold.csv", gold_table)
    wide = tmp_path / "wide.csv"
    with open(wide, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["airspeed_m_s"] + HEADER.split(","))
        writer.writerows([[9.0] + [repr(float(v)) for v in row] for row in gold_table])
    result = cli(gold, f"same={wide}", "--out", tmp_path / "out")
    assert result.returncode == 0, result.stdout + result.stderr
    m = json.loads((tmp_path / "out" / "trajectory-comparison.json").read_text())["comparisons"][0]["metrics"]
    assert m["position_max_m"] == 0.0 and m["attitude_max_deg"] == pytest.approx(0.0, abs=1e-12)
