"""``flight-diagrams mission-report``: live runs, receipted replay, trace and receipt validation, dirty-tree labels.

Most tests replay small synthetic traces with receipts generated here, or fly a
fake ``diagrams.flight.fly``; two tests fly the real missions for 1-2 s.
Every refusal must be one stderr line, exit 2, no traceback, and write nothing.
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

from qualification import cli, mission_report, provenance
from qualification.mission_report import MODES, TRACE_COLUMNS
from user_missions import user_mission

REV = "0123456789abcdef0123456789abcdef01234567"
PREFIX = "flight-diagrams mission-report: "


# --- helpers -----------------------------------------------------------------------------------


@pytest.fixture
def git(monkeypatch):
    """A fake checkout: ``git.state`` is what git_state returns, ``git.tracked`` whether the mission file is tracked."""

    class Git:
        states = [{"revision": REV, "dirty": False, "dirty_files": []}]
        tracked = True
        calls = 0

    def git_state():
        Git.calls += 1
        return dict(Git.states[min(Git.calls - 1, len(Git.states) - 1)])

    monkeypatch.setattr(provenance, "git_state", git_state)
    monkeypatch.setattr(provenance, "_git", lambda *args: "" if Git.tracked else None)
    return Git


def synthetic(stop=1.0, step=0.005, mode="gps", error_m=0.1) -> np.ndarray:
    """A well-formed selected trace: a climb along x with the estimate ``error_m`` east of the truth."""
    n = int(round(stop / step)) + 1
    t = np.arange(n) * step
    data = np.zeros((n, len(TRACE_COLUMNS)))
    col = {c: i for i, c in enumerate(TRACE_COLUMNS)}
    data[:, 0] = t
    for prefix in ("plant.state.position_world", "reference.position_world", "estimator.position_world"):
        data[:, col[f"{prefix}.x"]] = 0.5 * t
        data[:, col[f"{prefix}.z"]] = 1.0
    data[:, col["estimator.position_world.x"]] += error_m
    data[:, col["mission.mission_phase"]] = (t >= 0.5).astype(float)
    for name in ("estimator.valid", "estimator_status.initialized", "estimator_status.prediction_accepted",
                 *MODES[mode].aiding_signals):
        data[:, col[name]] = 1.0
    data[-3:, col["estimator_status.correction_outcome"]] = 3.0  # three gate rejections at the end
    data[-3:, col["estimator_status.consecutive_rejected_corrections"]] = [1, 2, 3]
    for i in range(1, 5):
        data[:, col[f"controller.rotor_command.{i}"]] = 0.5
    return data


def csv_text(data, columns=TRACE_COLUMNS) -> bytes:
    """The trace as another producer would write it (repr floats, LF line ends)."""
    buf = io.StringIO(newline="")
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    writer.writerows([repr(float(v)) for v in row] for row in data)
    return buf.getvalue().encode()


def receipt_for(raw_csv: bytes, mode="gps", stop=1.0, step=0.005, dirty=False, **changes) -> dict:
    _, path, rel = mission_report.mission_file(MODES[mode])
    receipt = mission_report.make_receipt(MODES[mode], rel, provenance.sha256(path), REV, dirty, stop, step,
                                          hashlib.sha256(raw_csv).hexdigest())
    receipt.update(changes)
    return receipt


def replay(tmp_path, raw_csv: bytes, receipt, mode="gps", *extra):
    """Run ``mission-report <mode> --replay ... --receipt ...`` in-process; returns (rc, stdout, stderr, out)."""
    inputs = tmp_path / "in"
    inputs.mkdir(exist_ok=True)
    (inputs / "trace.csv").write_bytes(raw_csv)
    (inputs / "receipt.json").write_bytes(receipt if isinstance(receipt, bytes) else json.dumps(receipt).encode())
    out = tmp_path / "out"
    argv = ["mission-report", mode, "--replay", str(inputs / "trace.csv"), "--receipt", str(inputs / "receipt.json"),
            "--out", str(out), *(extra or ("--stop-time", "1"))]
    return (*_main(argv), out)


def _main(argv):
    old_out, old_err = sys.stdout, sys.stderr
    sys.stdout, sys.stderr = io.StringIO(), io.StringIO()
    try:
        rc = cli.main(argv)
        return rc, sys.stdout.getvalue(), sys.stderr.getvalue()
    finally:
        sys.stdout, sys.stderr = old_out, old_err


def assert_refused(rc, err, out, fragment):
    assert rc == 2
    assert err.startswith(PREFIX) and fragment in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists(), "a refused report must write nothing"


def edit_row(data, row, column, value):
    data = data.copy()
    data[row, TRACE_COLUMNS.index(column)] = value
    return data


# --- the output grid ---------------------------------------------------------------------------


def test_default_grid_is_45_s_at_5_ms_with_9001_samples():
    assert mission_report.output_grid() == (45.0, 0.005, 9001)
    assert mission_report.output_grid(2.0, 0.01) == (2.0, 0.01, 201)


@pytest.mark.parametrize("args, fragment", [
    (["--step", "0.007"], "--step must be a multiple of 0.005 s, got 0.007"),
    (["--step", "0.0025"], "--step must be a multiple of 0.005 s"),
    (["--step", "0"], "--step must be a finite number > 0 s"),
    (["--step", "-0.005"], "--step must be a finite number > 0 s"),
    (["--step", "nan"], "--step must be a finite number > 0 s"),
    (["--stop-time", "inf"], "--stop-time must be a finite number > 0 s"),
    (["--stop-time", "2.0025"], "--stop-time must be a multiple of --step 0.005 s, got 2.0025"),
    (["--stop-time", "1", "--step", "0.015"], "--stop-time must be a multiple of --step 0.015 s"),
    (["--stop-time", "0.005", "--step", "0.01"], "must not exceed --stop-time"),
    (["--stop-time", "1e12"], "--stop-time must be at most 3600 s (the longest mission), got 1000000000000.0"),
    (["--stop-time", "3600.005"], "--stop-time must be at most 3600 s"),
    (["--replay", "trace.csv"], "--drake-csv needs --drake-receipt"),
    (["--receipt", "receipt.json"], "--drake-receipt needs --drake-csv"),
])
def test_bad_grid_or_half_a_replay_is_refused_before_anything_runs(tmp_path, args, fragment):
    out = tmp_path / "out"
    rc, _, err = _main(["mission-report", "gps", "--out", str(out), *args])
    assert_refused(rc, err, out, fragment)


def test_the_longest_grid_is_checked_before_anything_is_allocated(monkeypatch):
    """``--stop-time 1e12`` used to try to allocate 1.4 PiB and exit 1 with a traceback."""
    assert mission_report.output_grid(3600.0, 0.005) == (3600.0, 0.005, 720001)
    monkeypatch.setattr(mission_report, "MAX_SAMPLES", 100)
    with pytest.raises(ValueError, match=r"--stop-time 1.0 s at --step 0.005 s gives 201 samples, at most 100"):
        mission_report.output_grid(1.0, 0.005)


def test_the_console_refuses_a_huge_stop_time_in_one_line(tmp_path):
    run = subprocess.run([sys.executable, "-m", "qualification.cli", "mission-report", "gps", "--stop-time", "1e12",
                          "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=300)
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert run.stderr.strip().splitlines() == [
        f"{PREFIX}--stop-time must be at most 3600 s (the longest mission), got 1000000000000.0"]
    assert not (tmp_path / "out").exists()


def test_abbreviated_options_are_usage_errors():
    with pytest.raises(SystemExit) as exc:
        _main(["mission-report", "gps", "--stop-t", "2"])
    assert exc.value.code == 2


# --- replay: success ---------------------------------------------------------------------------


def test_replay_renders_every_artifact_from_a_receipted_trace(git, tmp_path):
    raw = csv_text(synthetic())
    receipt = receipt_for(raw)
    rc, stdout, err, out = replay(tmp_path, raw, receipt)
    assert rc == 0, err
    names = sorted(p.name for p in out.iterdir())
    assert names == ["drake-receipt.json", "drake-selected.csv", "rdd2-gps-mission.html", "rdd2-gps-mission.png",
                     "report.json"]
    # the receipted trace and its receipt are kept byte for byte, so the output folder replays again
    assert (out / "drake-selected.csv").read_bytes() == raw
    assert json.loads((out / "drake-receipt.json").read_text()) == receipt
    report = json.loads((out / "report.json").read_text())
    assert report["schema"] == "rdd2-mission-trace-report-v1"
    assert "not flight acceptance" in report["purpose"]
    assert report["revision_label"] == REV and report["source_tree"]["clean"] is True
    drake = report["engines"]["drake"]
    assert drake["trace_validation"] == {"start_time_s": 0.0, "end_time_s": 1.0, "samples": 201,
                                         "strictly_increasing_time": True, "cadence_s": 0.005, "finite": True,
                                         "complete_coverage": True}
    m = drake["metrics"]
    assert m["samples"] == 201 and m["final_time_s"] == 1.0
    assert m["maximum_absolute_navigation_error_m"] == pytest.approx(0.1)
    assert m["rms_navigation_error_m"] == pytest.approx(0.1)
    assert m["final_position_m"] == {"east": 0.5, "north": 0.0, "up": 1.0}
    assert m["active_samples"] == 101
    obs = drake["observations"]
    assert obs["innovation_gate_rejected_samples"] == 3 and obs["maximum_consecutive_rejected_corrections"] == 3
    assert obs["gps_position_correction_accepted_samples"] == 201
    assert obs["gps_velocity_correction_accepted_samples"] == 201
    assert obs["estimate_valid_at_end"] is True
    diag = drake["diagnostics"]["established_model_navigation_error_metric"]
    assert diag["criterion_m"] == 0.5 and diag["within_criterion"] is True
    assert diag["observed_maximum_m"] == pytest.approx(0.1)
    assert report["comparison"] == {"available": False, "metrics": {},
                                    "scope": "single engine (drake); no cross-engine comparison"}
    prov = report["provenance"]
    assert prov["drake"]["source"] == "receipted_csv_replay"
    assert prov["drake"]["csv_sha256"] == receipt["csv_sha256"]
    assert prov["drake"]["receipt_sha256"] == hashlib.sha256((tmp_path / "in" / "receipt.json").read_bytes()).hexdigest()
    assert prov["artifacts"]["rdd2-gps-mission.png"] == provenance.sha256(out / "rdd2-gps-mission.png")
    assert prov["versions"]["drake"] and prov["versions"]["executable"] == sys.executable
    assert report["reporter_python"]["sha256"] == provenance.sha256(report["reporter_python"]["resolved_path"])
    page = (out / "rdd2-gps-mission.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and "data:image/png;base64," in page
    assert "not flight acceptance or mission qualification" in page and "Machine-readable report" in page
    assert "&quot;schema&quot;: &quot;rdd2-mission-trace-report-v1&quot;" in page
    assert (out / "rdd2-gps-mission.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"wrote {out / 'report.json'}" in stdout and "scope: trace report" in stdout
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]


def test_optical_replay_reports_drift_without_a_threshold(git, tmp_path):
    raw = csv_text(synthetic(mode="optical", error_m=3.0))
    rc, _, err, out = replay(tmp_path, raw, receipt_for(raw, mode="optical"), "optical")
    assert rc == 0, err
    drake = json.loads((out / "report.json").read_text())["engines"]["drake"]
    assert drake["metrics"]["terminal_absolute_position_drift_m"] == pytest.approx(3.0)
    assert drake["metrics"]["maximum_absolute_position_drift_m"] == pytest.approx(3.0)
    diag = drake["diagnostics"]
    assert list(diag) == ["absolute_position_observability"]
    assert diag["absolute_position_observability"]["threshold_m"] is None
    assert "within_criterion" not in json.dumps(diag)
    assert drake["observations"]["optical_flow_correction_accepted_samples"] == 201
    assert (out / "rdd2-optical-mission.png").exists()


def test_gps_diagnostic_is_reported_not_enforced(git, tmp_path):
    raw = csv_text(synthetic(error_m=0.75))
    rc, _, err, out = replay(tmp_path, raw, receipt_for(raw))
    assert rc == 0, err  # no verdict: a trace outside the diagnostic still gets its report
    diag = json.loads((out / "report.json").read_text())["engines"]["drake"]["diagnostics"]
    assert diag["established_model_navigation_error_metric"]["within_criterion"] is False


def test_a_dirty_receipt_is_labelled_dirty_on_replay(git, tmp_path):
    raw = csv_text(synthetic())
    rc, stdout, err, out = replay(tmp_path, raw, receipt_for(raw, dirty=True))
    assert rc == 0, err
    report = json.loads((out / "report.json").read_text())
    assert report["revision_label"] == f"{REV}-dirty" and report["source_tree"]["clean"] is False
    assert f"revision: {REV}-dirty" in stdout
    assert f"revision: {REV}-dirty" in (out / "rdd2-gps-mission.html").read_text()


def test_replay_into_its_own_folder_keeps_the_receipt_valid(git, tmp_path):
    raw = csv_text(synthetic())
    rc, _, err, out = replay(tmp_path, raw, receipt_for(raw))
    assert rc == 0, err
    rc, _, err = _main(["mission-report", "gps", "--replay", str(out / "drake-selected.csv"),
                        "--receipt", str(out / "drake-receipt.json"), "--out", str(out), "--stop-time", "1"])
    assert rc == 0, err
    assert (out / "drake-selected.csv").read_bytes() == raw


def test_replay_at_another_step(git, tmp_path):
    raw = csv_text(synthetic(stop=1.0, step=0.01))
    rc, _, err, out = replay(tmp_path, raw, receipt_for(raw, step=0.01), "gps", "--stop-time", "1", "--step", "0.01")
    assert rc == 0, err
    assert json.loads((out / "report.json").read_text())["engines"]["drake"]["trace_validation"]["samples"] == 101


# --- replay: malformed traces ------------------------------------------------------------------

GOOD = synthetic()


def _raw_with_line(index, text):
    lines = csv_text(GOOD).decode().splitlines(keepends=True)
    lines[index] = text
    return "".join(lines).encode()


@pytest.mark.parametrize("raw, fragment", [
    (b"", "empty file (no header row)"),
    (b"\n" + csv_text(GOOD).split(b"\n", 1)[1], "row 1 (the header) is blank"),
    (csv_text(GOOD).split(b"\n", 1)[0] + b"\n", "no data rows"),
    (b"\xff\xfe" + csv_text(GOOD), "not UTF-8 text"),
    (_raw_with_line(3, "0.01,abc" + ",0" * (len(TRACE_COLUMNS) - 2) + "\n"),
     "row 4, column 'plant.state.position_world.x': 'abc' is not a number"),
    (_raw_with_line(3, "0.01,1_0" + ",0" * (len(TRACE_COLUMNS) - 2) + "\n"), "'1_0' is not a number"),
    (_raw_with_line(3, "0.01,\n"), "row 4 has 2 fields, the header has 25"),
    (_raw_with_line(5, ""), "cadence must be exactly 0.005 s; row 6 is 0.01"),
    (csv_text(edit_row(GOOD, 7, "estimator.position_world.y", math.nan)),
     "row 9, column 'estimator.position_world.y': value nan is not finite"),
    (csv_text(edit_row(GOOD, 2, "controller.rotor_command.3", math.inf)), "value inf is not finite"),
    (csv_text(edit_row(GOOD, 0, "time_s", 1e-6)), "time must start at 0 s"),
    (csv_text(np.vstack([GOOD[:11], GOOD[10:-1]])), "time must increase strictly; row 13 has time_s 0.05 after 0.05"),
    (csv_text(edit_row(GOOD, 20, "time_s", 0.09)), "time must increase strictly"),
    (csv_text(edit_row(GOOD, 20, "time_s", 0.1 + 2e-9)), "cadence must be exactly 0.005 s; row 22"),
    (csv_text(GOOD[:-1]), "incomplete coverage: 200 samples ending at 0.995 s, expected 201 samples"),
    (csv_text(np.vstack([GOOD, GOOD[-1:] + np.eye(1, len(TRACE_COLUMNS)) * 0.005])), "incomplete coverage: 202"),
    (csv_text(GOOD, ("t",) + TRACE_COLUMNS[1:]), "the header does not match the receipt's columns"),
    (csv_text(GOOD[:, :-1], TRACE_COLUMNS[:-1]), "the header does not match the receipt's columns"),
], ids=["empty", "blank-header", "header-only", "not-utf8", "not-a-number", "underscore-number", "short-row",
        "missing-row", "nan", "inf", "late-start", "duplicate-event-row", "backwards", "jitter", "truncated",
        "overlong", "renamed-time", "missing-column"])
def test_malformed_traces_are_refused_with_one_line_and_nothing_written(git, tmp_path, raw, fragment):
    rc, _, err, out = replay(tmp_path, raw, receipt_for(raw))
    assert_refused(rc, err, out, fragment)
    assert "trace.csv" in err


# --- replay: malformed or mismatched receipts --------------------------------------------------

RAW = csv_text(GOOD)


@pytest.mark.parametrize("receipt, fragment", [
    (b"{not json", "receipt.json: not a JSON document"),
    (b"[1, 2]", "must be a JSON object, got list"),
    (b"\xff", "not a JSON document"),
    ({k: v for k, v in receipt_for(RAW).items() if k != "csv_sha256"}, "missing field(s) csv_sha256"),
    (receipt_for(RAW, extra="x"), "unknown field(s) extra"),
    (receipt_for(RAW, schema="rdd2-mission-trace-receipt-v2"), "schema must be 'rdd2-mission-trace-receipt-v1'"),
    (receipt_for(RAW, engine="omc"), "engine must be 'drake', got 'omc'"),
    (receipt_for(RAW, mode="optical"), "mode must be 'gps', got 'optical'"),
    (receipt_for(RAW, model="ukf_gps"), "model must be 'eskf_gps'"),
    (receipt_for(RAW, mission_file="vehicles/rdd2/missions/ukf_gps.toml"), "mission_file must be"),
    (receipt_for(RAW, mission_sha256="0" * 64), "mission_sha256 does not match vehicles/rdd2/missions/eskf_gps.toml"),
    (receipt_for(RAW, mission_sha256="A" * 64), "mission_sha256 must be 64 lowercase hexadecimal digits"),
    (receipt_for(RAW, compiler={"name": "Drake", "identity": "drake==0.0.1", "revision": "0.0.1"}),
     "compiler must be exactly"),
    (receipt_for(RAW, compiler={**mission_report.compiler_identity(), "extra": 1}), "compiler must be exactly"),
    (receipt_for(RAW, model_revision="f" * 40), f"is not the checkout revision '{REV}'"),
    (receipt_for(RAW, model_revision=None), "is not the checkout revision"),
    (receipt_for(RAW, model_dirty="no"), "model_dirty must be true or false"),
    (receipt_for(RAW, model_dirty=None), "model_dirty must be true or false"),
    (receipt_for(RAW, stop_time_s=True), "stop_time_s must be a finite number, got True"),
    (receipt_for(RAW, stop_time_s="1.0"), "stop_time_s must be a finite number"),
    (json.dumps(receipt_for(RAW, stop_time_s=math.nan)).encode(), "stop_time_s must be a finite number, got nan"),
    (receipt_for(RAW, stop_time_s=10 ** 400), "stop_time_s must be a finite number, got 1000"),
    (receipt_for(RAW, stop_time_s=2.0), "stop_time_s is 2.0 but 1.0 was requested (pass --stop-time 2.0"),
    (receipt_for(RAW, step_s=0.01), "step_s is 0.01 but 0.005 was requested"),
    (receipt_for(RAW, step_s=0.005 + 1e-9), "step_s is"),
    (receipt_for(RAW, csv_sha256=hashlib.sha256(RAW + b"\n").hexdigest()), "csv_sha256 does not match the trace CSV"),
    (receipt_for(RAW, csv_sha256=hashlib.sha256(RAW).hexdigest().upper()), "csv_sha256 must be 64 lowercase"),
    (receipt_for(RAW, csv_sha256=123), "csv_sha256 must be 64 lowercase"),
    (receipt_for(RAW, columns=list(TRACE_COLUMNS[:-1])), "columns are not this reporter's selected columns"),
    (receipt_for(RAW, columns="time_s"), "columns must be a list of column names"),
], ids=["not-json", "array", "not-utf8", "missing-key", "extra-key", "schema", "engine", "mode", "model",
        "mission-file", "mission-digest", "mission-digest-case", "compiler-version", "compiler-extra-key",
        "revision", "revision-null", "dirty-text", "dirty-null", "stop-bool", "stop-text", "stop-nan", "stop-huge",
        "stop-mismatch",
        "step-mismatch", "step-near-miss", "csv-digest", "csv-digest-case", "csv-digest-type", "columns", "columns-type"])
def test_mismatched_receipts_are_refused_with_one_line_and_nothing_written(git, tmp_path, receipt, fragment):
    rc, _, err, out = replay(tmp_path, RAW, receipt)
    assert_refused(rc, err, out, fragment)


def test_a_trace_edited_after_its_receipt_is_refused(git, tmp_path):
    receipt = receipt_for(RAW)
    edited = csv_text(edit_row(GOOD, 50, "plant.state.position_world.x", 0.3))
    rc, _, err, out = replay(tmp_path, edited, receipt)
    assert_refused(rc, err, out, "csv_sha256 does not match the trace CSV")


def test_missing_inputs_are_one_line_errors(git, tmp_path):
    out = tmp_path / "out"
    rc, _, err = _main(["mission-report", "gps", "--replay", str(tmp_path / "nope.csv"),
                        "--receipt", str(tmp_path / "nope.json"), "--out", str(out)])
    assert_refused(rc, err, out, "nope.csv: no such file")
    rc, _, err = _main(["mission-report", "gps", "--replay", str(tmp_path), "--receipt", str(tmp_path),
                        "--out", str(out)])
    assert_refused(rc, err, out, "is a folder, not a file")


def test_a_refused_replay_leaves_an_existing_report_folder_untouched(git, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.json").write_text("previous report\n")
    rc, _, err, _ = replay(tmp_path, RAW, receipt_for(RAW, engine="omc"))
    assert rc == 2
    assert sorted(p.name for p in out.iterdir()) == ["report.json"]
    assert (out / "report.json").read_text() == "previous report\n"


def test_an_error_while_committing_leaves_no_partial_artifact(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    files = {"drake-selected.csv": b"time_s\n0\n", "drake-receipt.json": b"{}", "report.json": None}
    with pytest.raises(TypeError):
        mission_report._commit(out, files)
    assert list(out.iterdir()) == []


def test_refusals_print_no_traceback_from_the_console(git, tmp_path):
    (tmp_path / "t.csv").write_bytes(RAW)
    (tmp_path / "r.json").write_text("[]")
    out = subprocess.run([sys.executable, "-m", "qualification.cli", "mission-report", "gps", "--replay",
                          str(tmp_path / "t.csv"), "--receipt", str(tmp_path / "r.json"), "--out",
                          str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [f"{PREFIX}{tmp_path / 'r.json'}: must be a JSON object, got list"]
    assert not (tmp_path / "out").exists()


# --- live runs with a fake flight: the dirty-tree rule -----------------------------------------


@pytest.fixture
def fake_fly(monkeypatch):
    """``diagrams.flight.fly`` replaced by a synthetic trace on the requested grid (with an extra column)."""
    from diagrams import flight as rdd2_diagrams

    calls = []

    def fly(mission, duration_s=None, noise=True, seed=None, progress=None):
        calls.append((mission, duration_s))
        data = synthetic(duration_s, mission.output_step_s, "optical" if "optical" in mission.name else "gps")
        columns = ("time_s", "imu.extra") + TRACE_COLUMNS[1:]
        return None, columns, np.column_stack([data[:, :1], np.zeros(len(data)), data[:, 1:]]), 0.25

    monkeypatch.setattr(rdd2_diagrams, "fly", fly)
    return calls


def live(tmp_path, mode="gps", *extra):
    out = tmp_path / "out"
    rc, stdout, err = _main(["mission-report", mode, "--out", str(out), "--stop-time", "1", *extra])
    return rc, stdout, err, out


def test_live_run_flies_the_mission_on_the_requested_grid_and_writes_a_replayable_receipt(git, fake_fly, tmp_path):
    rc, stdout, err, out = live(tmp_path, "gps", "--step", "0.01")
    assert rc == 0, err
    (mission, duration), = fake_fly
    assert mission.name == "eskf_gps" and mission.output_step_s == 0.01 and duration == 1.0
    receipt = json.loads((out / "drake-receipt.json").read_text())
    assert list(receipt) == list(mission_report.RECEIPT_KEYS)
    assert receipt["engine"] == "drake" and receipt["mode"] == "gps" and receipt["model"] == "eskf_gps"
    assert receipt["mission_file"] == "vehicles/rdd2/missions/eskf_gps.toml"
    assert receipt["stop_time_s"] == 1.0 and receipt["step_s"] == 0.01
    assert receipt["model_revision"] == REV and receipt["model_dirty"] is False
    assert receipt["csv_sha256"] == provenance.sha256(out / "drake-selected.csv")
    assert receipt["columns"] == list(TRACE_COLUMNS)
    with open(out / "drake-selected.csv", newline="") as fh:
        assert tuple(next(csv.reader(fh))) == TRACE_COLUMNS
    report = json.loads((out / "report.json").read_text())
    assert report["revision_label"] == REV and report["source_tree"]["changed_during_run"] is False
    assert report["provenance"]["drake"]["source"] == "simulation"
    assert report["provenance"]["drake"]["seed"] == mission.seed
    assert report["provenance"]["artifacts"]["drake-receipt.json"] == provenance.sha256(out / "drake-receipt.json")
    assert f"revision: {REV}\n" in stdout
    # the folder replays without simulating
    fake_fly.clear()
    rc, _, err = _main(["mission-report", "gps", "--replay", str(out / "drake-selected.csv"), "--receipt",
                        str(out / "drake-receipt.json"), "--stop-time", "1", "--step", "0.01",
                        "--out", str(tmp_path / "again")])
    assert rc == 0, err
    assert not fake_fly
    again = json.loads((tmp_path / "again" / "report.json").read_text())
    assert again["engines"] == report["engines"]


def test_a_dirty_tree_is_never_labelled_as_the_clean_revision(git, fake_fly, tmp_path):
    git.states = [{"revision": REV, "dirty": True, "dirty_files": ["vehicles/rdd2/missions/eskf_gps.toml"]}]
    rc, stdout, err, out = live(tmp_path)
    assert rc == 0, err
    report = json.loads((out / "report.json").read_text())
    assert report["revision_label"] == f"{REV}-dirty" and report["source_tree"]["clean"] is False
    assert report["source_tree"]["before"]["dirty_files"] == ["vehicles/rdd2/missions/eskf_gps.toml"]
    assert json.loads((out / "drake-receipt.json").read_text())["model_dirty"] is True
    assert f"revision: {REV}-dirty" in stdout
    assert f"revision: {REV}-dirty" in (out / "rdd2-gps-mission.html").read_text()


def test_an_untracked_mission_file_makes_the_tree_dirty(git, fake_fly, tmp_path):
    git.tracked = False
    rc, _, err, out = live(tmp_path, "optical")
    assert rc == 0, err
    tree = json.loads((out / "report.json").read_text())["source_tree"]
    assert tree["before"]["dirty_files"] == ["vehicles/rdd2/missions/eskf_optical_flow.toml (not tracked)"]
    assert tree["label"] == f"{REV}-dirty"


def test_a_tree_that_changes_during_the_run_is_reported_as_such(git, fake_fly, tmp_path):
    git.states = [{"revision": REV, "dirty": False, "dirty_files": []},
                  {"revision": REV, "dirty": True, "dirty_files": ["estimators/eskf.py"]}]
    rc, stdout, err, out = live(tmp_path)
    assert rc == 0, err
    report = json.loads((out / "report.json").read_text())
    assert report["source_tree"]["changed_during_run"] is True
    assert report["revision_label"] == f"{REV}-dirty (source tree changed during the run)"
    assert report["source_tree"]["after"]["dirty_files"] == ["estimators/eskf.py"]
    assert json.loads((out / "drake-receipt.json").read_text())["model_dirty"] is True
    assert "changed during the run" in stdout


def test_a_commit_during_the_run_is_reported_as_a_change(git, fake_fly, tmp_path):
    git.states = [{"revision": REV, "dirty": False, "dirty_files": []},
                  {"revision": "f" * 40, "dirty": False, "dirty_files": []}]
    rc, _, err, out = live(tmp_path)
    assert rc == 0, err
    report = json.loads((out / "report.json").read_text())
    assert report["source_tree"]["changed_during_run"] is True and report["source_tree"]["clean"] is False


def test_outside_a_checkout_the_revision_is_unknown(git, fake_fly, tmp_path):
    git.states = [{"revision": None, "dirty": None, "dirty_files": []}]
    rc, _, err, out = live(tmp_path)
    assert rc == 0, err
    receipt = json.loads((out / "drake-receipt.json").read_text())
    assert receipt["model_revision"] is None and receipt["model_dirty"] is None
    assert json.loads((out / "report.json").read_text())["revision_label"].startswith("unknown revision")


def test_a_bad_live_trace_is_refused_before_anything_is_written(git, monkeypatch, tmp_path):
    from diagrams import flight as rdd2_diagrams

    def fly(mission, duration_s=None, **_):
        data = synthetic(duration_s, mission.output_step_s)
        return None, TRACE_COLUMNS, np.vstack([data[:5], data[4:-1]]), 0.0  # a duplicate event row

    monkeypatch.setattr(rdd2_diagrams, "fly", fly)
    rc, _, err, out = live(tmp_path)
    assert_refused(rc, err, out, "eskf_gps trace: time must increase strictly")


def test_a_failed_simulation_is_one_line(git, monkeypatch, tmp_path):
    from diagrams import flight as rdd2_diagrams

    def fly(*_, **__):
        raise RuntimeError("integrator\nfailed")

    monkeypatch.setattr(rdd2_diagrams, "fly", fly)
    rc, _, err, out = live(tmp_path)
    assert_refused(rc, err, out, "simulation of eskf_gps failed: integrator failed")


# --- the real missions (short) -----------------------------------------------------------------


def test_real_gps_mission_report_and_replay_from_the_console(git, tmp_path):
    out = tmp_path / "gps"
    run = subprocess.run([sys.executable, "-m", "qualification.cli", "mission-report", "gps", "--stop-time", "2",
                          "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    report = json.loads((out / "report.json").read_text())
    tree = report["source_tree"]
    rev = tree["revision"]
    if tree["changed_during_run"]:
        assert report["revision_label"].endswith("-dirty (source tree changed during the run)")
    elif rev is not None:
        dirty = tree["before"]["dirty"] or tree["after"]["dirty"]
        assert report["revision_label"] == (f"{rev}-dirty" if dirty else rev)
        assert tree["clean"] is (not dirty)
    drake = report["engines"]["drake"]
    assert drake["trace_validation"]["samples"] == 401
    assert drake["observations"]["estimate_initialized_at_end"] is True
    assert drake["observations"]["gps_position_correction_accepted_samples"] > 0
    assert 0.0 < drake["metrics"]["maximum_absolute_navigation_error_m"] < 0.5
    assert drake["metrics"]["final_position_m"]["up"] > 0.5  # climbing towards 2 m at t = 2 s
    assert report["provenance"]["drake"]["source"] == "simulation"
    # replay at the receipted revision (pinned: other commits may land while the suite runs) ...
    receipt = json.loads((out / "drake-receipt.json").read_text())
    git.states = [{"revision": receipt["model_revision"], "dirty": False, "dirty_files": []}]
    # ... needs the receipted grid ...
    args = ["mission-report", "gps", "--replay", str(out / "drake-selected.csv"),
            "--receipt", str(out / "drake-receipt.json"), "--out", str(tmp_path / "replay")]
    rc, _, err = _main(args)
    assert_refused(rc, err, tmp_path / "replay", "pass --stop-time 2.0 to replay this trace")
    # ... and then reproduces the observations without simulating
    rc, _, err = _main(args + ["--stop-time", "2"])
    assert rc == 0, err
    replayed = json.loads((tmp_path / "replay" / "report.json").read_text())
    assert replayed["engines"] == report["engines"]
    assert replayed["provenance"]["drake"]["source"] == "receipted_csv_replay"


def test_real_optical_mission_report(tmp_path):
    out = tmp_path / "optical"
    rc, stdout, err = _main(["mission-report", "optical", "--stop-time", "1", "--out", str(out)])
    assert rc == 0, err
    report = json.loads((out / "report.json").read_text())
    drake = report["engines"]["drake"]
    assert drake["trace_validation"]["samples"] == 201
    assert "terminal_absolute_position_drift_m" in drake["metrics"]
    assert drake["diagnostics"]["absolute_position_observability"]["threshold_m"] is None
    assert report["aiding"] == "optical flow" and report["model"] == "eskf_optical_flow"
    assert "wrote" in stdout


# --- a user's own mission file -------------------------------------------------------------------


def gps_mission(tmp_path, name="my_gps", **changes):
    """A user's copy of the shipped eskf_gps mission under another name (and ``changes``: old text -> new text)."""
    return user_mission(tmp_path, "rdd2", "eskf_gps", name, **changes)


def test_a_users_mission_file_is_reported_and_replayed(git, fake_fly, tmp_path):
    path = gps_mission(tmp_path)
    out = tmp_path / "out"
    rc, stdout, err = _main(["mission-report", str(path), "--out", str(out), "--stop-time", "1"])
    assert rc == 0, err
    (mission, duration), = fake_fly
    assert mission.name == "my_gps" and duration == 1.0 and mission.output_step_s == 0.005
    receipt = json.loads((out / "drake-receipt.json").read_text())
    assert receipt["mode"] == "gps" and receipt["model"] == "my_gps" and receipt["mission_file"] == str(path)
    assert receipt["mission_sha256"] == provenance.sha256(path)
    assert receipt["model_dirty"] is True  # a file outside the package sources is not the revision
    report = json.loads((out / "report.json").read_text())
    assert report["revision_label"] == f"{REV}-dirty"
    assert any("(outside the project)" in f for f in report["source_tree"]["before"]["dirty_files"])
    assert sorted(p.name for p in out.iterdir()) == ["drake-receipt.json", "drake-selected.csv",
                                                     "rdd2-my_gps-mission.html", "rdd2-my_gps-mission.png", "report.json"]
    assert "RDD2 my_gps mission report" in (out / "rdd2-my_gps-mission.html").read_text()
    fake_fly.clear()
    rc, _, err = _main(["mission-report", str(path), "--replay", str(out / "drake-selected.csv"), "--receipt",
                        str(out / "drake-receipt.json"), "--stop-time", "1", "--out", str(tmp_path / "again")])
    assert rc == 0, err
    assert not fake_fly
    # the shipped gps mode does not accept the user's receipt
    rc, _, err = _main(["mission-report", "gps", "--replay", str(out / "drake-selected.csv"), "--receipt",
                        str(out / "drake-receipt.json"), "--stop-time", "1", "--out", str(tmp_path / "other")])
    assert_refused(rc, err, tmp_path / "other", "model must be 'eskf_gps', got 'my_gps'")


def test_a_users_mission_defaults_to_its_own_duration_and_step(git, fake_fly, tmp_path, monkeypatch):
    path = gps_mission(tmp_path, "short_gps", **{"duration_s = 45.0": "duration_s = 2.0",
                                                  "output_step_s = 0.005": "output_step_s = 0.01"})
    monkeypatch.chdir(tmp_path)
    rc, _, err = _main(["mission-report", str(path)])
    assert rc == 0, err
    (mission, duration), = fake_fly
    assert duration == 2.0 and mission.output_step_s == 0.01
    out = tmp_path / "artifacts" / "vehicles" / "rdd2" / "mission-report" / "short_gps"
    assert json.loads((out / "report.json").read_text())["engines"]["drake"]["trace_validation"]["samples"] == 201


@pytest.mark.parametrize("changes, fragment", [
    ({"output_step_s = 0.005": "output_step_s = 1e-9"}, "mission.output_step_s must be within [0.0001, 10] s"),
    ({'name = "my_gps"': 'name = "/tmp/elsewhere"'}, "mission.name must be an identifier"),
    ({'source = "gps"': 'source = "truth"'}, "navigation.source must be optical_flow or gps for a mission report"),
    ({"[noise]": "[noise]\nsed = 1"}, "noise.sed is not a known key"),
])
def test_a_users_mission_is_validated_like_the_shipped_ones(git, fake_fly, tmp_path, changes, fragment):
    path = gps_mission(tmp_path, **changes)
    out = tmp_path / "out"
    rc, _, err = _main(["mission-report", str(path), "--out", str(out)])
    assert_refused(rc, err, out, fragment)
    assert not fake_fly


def test_other_missions_and_modes_are_refused(git, fake_fly, tmp_path):
    from vehicles import missions

    out = tmp_path / "out"
    rc, _, err = _main(["mission-report", str(missions.PACKAGE_ROOT / "cubs2" / "missions" / "altitude.toml"),
                        "--out", str(out)])
    assert_refused(rc, err, out, "a fixed_wing mission (cubs2); the mission report is of multirotor missions")
    rc, _, err = _main(["mission-report", "radar", "--out", str(out)])
    assert_refused(rc, err, out, "mode must be one of optical, gps or a mission file (*.toml), got 'radar'")
    rc, _, err = _main(["mission-report", str(tmp_path / "absent.toml"), "--out", str(out)])
    assert_refused(rc, err, out, "absent.toml: no such mission file")
    assert not fake_fly


def test_a_real_flight_of_a_users_mission(tmp_path):
    path = gps_mission(tmp_path, "my_flow", **{'source = "gps"': 'source = "optical_flow"'})
    out = tmp_path / "out"
    rc, stdout, err = _main(["mission-report", str(path), "--stop-time", "0.5", "--out", str(out)])
    assert rc == 0, err
    report = json.loads((out / "report.json").read_text())
    assert report["model"] == "my_flow" and report["mode"] == "optical" and report["aiding"] == "optical flow"
    assert report["engines"]["drake"]["trace_validation"]["samples"] == 101
