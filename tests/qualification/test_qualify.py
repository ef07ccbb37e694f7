"""``flight-diagrams qualify``: inputs checked before anything flies, artifact folders that stay under
``--out`` and are replaced whole, what a run did not rewrite marked, Ctrl-C without a traceback."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from qualification import artifacts, cli, reports
from qualification import rdd2 as rdd2_qualification
from qualification.checks import Check
from user_missions import user_mission

EXE = [sys.executable, "-m", "qualification.cli"]



def hold(folder, name: str, duration_s: float, **changes):
    """A user's CUBS2 altitude hold (the shipped altitude scenario, renamed, flown for ``duration_s``)."""
    return user_mission(folder, "cubs2", "altitude", name, **{"duration_s = 16.0": f"duration_s = {duration_s}",
                                                             'description = "Altitude hold at 3 m on a straight route"':
                                                             'description = "a user\'s altitude hold"', **changes})


def earlier_run(folder: Path, mission: str, passed: bool = True) -> None:
    """A mission folder as an earlier run left it: trace.csv, report.json/html and provenance.json."""
    folder.mkdir(parents=True, exist_ok=True)
    trace = artifacts.write_text(folder / "trace.csv", "time_s\n0\n")
    check = Check(mission, "earlier", passed, None, None, "", "", "an earlier run")
    reports.write_mission(folder, "rdd2", mission, [check], {}, description="earlier", extra_files=[trace])


def no_flight(monkeypatch, error=RuntimeError("integrator gave up")):
    """Make RDD2 missions fail to fly (raising ``error``); returns the list of missions asked to fly."""
    asked = []

    def fly(mission, **kwargs):
        asked.append(mission.name)
        raise error

    monkeypatch.setattr(rdd2_qualification.flight, "fly", fly)
    return asked


def stderr_lines(capsys) -> list[str]:
    return [line for line in capsys.readouterr().err.splitlines() if line.strip()]


# --- artifact paths ------------------------------------------------------------------------------


@pytest.mark.parametrize("part", ["/some/folder", "..", "a/b", "", ".", "x\\y"])
def test_artifact_paths_are_plain_names_under_the_root(tmp_path, part):
    with pytest.raises(ValueError, match="artifact paths stay under"):
        artifacts.under(tmp_path, "vehicles", part)
    assert artifacts.under(tmp_path, "vehicles", "truth") == tmp_path / "vehicles" / "truth"


def test_a_symlink_cannot_lead_artifacts_out_of_the_root(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "elsewhere").mkdir()
    os.symlink(tmp_path / "elsewhere", tmp_path / "out" / "vehicles")
    with pytest.raises(ValueError, match="outside .*out: artifact paths stay under"):
        artifacts.under(tmp_path / "out", "vehicles", "rdd2")


def test_a_mission_named_as_a_folder_never_reaches_the_folder(tmp_path, capsys):
    """A mission whose name was ``/some/folder`` used to make qualify cubs2 write there and delete its files."""
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "thesis.txt").write_text("years of work")
    path = hold(tmp_path, "evil", 2.0, **{'name = "evil"': f'name = "{victim}"'})
    assert cli.main(["qualify", "cubs2", "--mission", str(path), "--out", str(tmp_path / "out")]) == 2
    err = stderr_lines(capsys)
    assert len(err) == 1 and "evil.toml: mission.name must be an identifier" in err[0] and str(victim) in err[0]
    assert [p.name for p in victim.iterdir()] == ["thesis.txt"] and not (tmp_path / "out").exists()


# --- folders replaced whole, never merged ------------------------------------------------------


def test_a_failing_rerun_replaces_the_passing_report(tmp_path, monkeypatch, capsys):
    """After a pass, a rerun that cannot fly used to leave the old report.json (passed: true) beside the new
    summary. The mission folder is now replaced whole: its report fails, the old trace is gone."""
    folder = tmp_path / "vehicles" / "rdd2" / "truth"
    earlier_run(folder, "truth")
    asked = no_flight(monkeypatch)
    assert cli.main(["qualify", "rdd2", "--mission", "truth", "--out", str(tmp_path)]) == 1
    assert asked == ["truth"]
    report = json.loads((folder / "report.json").read_text())
    assert report["passed"] is False and report["checks"][0]["name"] == "flight"
    assert "integrator gave up" in report["checks"][0]["detail"]
    assert sorted(p.name for p in folder.iterdir()) == ["provenance.json", "report.html", "report.json"]
    summary = json.loads((tmp_path / "vehicles" / "rdd2" / "summary.json").read_text())
    assert summary["passed"] is False and summary["missions"]["truth"]["passed"] is False
    assert not [p for p in (tmp_path / "vehicles" / "rdd2").iterdir() if p.name.startswith(".")]  # no staging left


def test_what_a_run_did_not_rewrite_is_marked(tmp_path, monkeypatch, capsys):
    vehicle = tmp_path / "vehicles" / "rdd2"
    earlier_run(vehicle / "eskf_gps", "eskf_gps")
    no_flight(monkeypatch)
    assert cli.main(["qualify", "rdd2", "--mission", "truth", "--out", str(tmp_path)]) == 1
    summary = json.loads((vehicle / "summary.json").read_text())
    assert list(summary["not_rewritten"]) == ["eskf_gps"]
    assert summary["not_rewritten"]["eskf_gps"]["passed"] is True and summary["not_rewritten"]["eskf_gps"]["kind"] == "folder"
    assert "## Not rewritten by this run" in (vehicle / "summary.md").read_text()
    assert "eskf_gps/: from an earlier run" in (vehicle / "summary.md").read_text()
    assert "Not rewritten by this run" in (vehicle / "summary.html").read_text()
    assert "rdd2: not rewritten by this run (from earlier runs, not covered by this summary): eskf_gps" in \
        capsys.readouterr().out
    assert json.loads((vehicle / "eskf_gps" / "report.json").read_text())["passed"] is True  # left as it was


def test_a_folder_with_files_no_run_wrote_is_refused_before_flying(tmp_path, monkeypatch, capsys):
    folder = tmp_path / "vehicles" / "rdd2" / "truth"
    earlier_run(folder, "truth")
    (folder / "notes.txt").write_text("mine")
    asked = no_flight(monkeypatch)
    assert cli.main(["qualify", "rdd2", "--mission", "truth", "--out", str(tmp_path)]) == 2
    err = stderr_lines(capsys)
    assert len(err) == 1 and "holds files that no flight-diagrams run wrote (notes.txt)" in err[0]
    assert asked == [] and (folder / "notes.txt").read_text() == "mine"
    assert json.loads((folder / "report.json").read_text())["passed"] is True


def test_commit_checks_everything_before_moving_anything(tmp_path):
    target, stage = tmp_path / "target", tmp_path / "stage"
    for name in ("a", "b"):
        (stage / name).mkdir(parents=True)
        (stage / name / "new.txt").write_text("new")
    (target / "b").mkdir(parents=True)
    (target / "b" / "own.txt").write_text("not from a run")
    with pytest.raises(ValueError, match=r"target/b holds files that no flight-diagrams run wrote \(own.txt\)"):
        artifacts.commit(stage, target)
    assert sorted(p.name for p in target.iterdir()) == ["b"] and (target / "b" / "own.txt").is_file()
    (target / "b" / "own.txt").unlink()
    assert artifacts.commit(stage, target) == ["a", "b"]
    assert (target / "a" / "new.txt").is_file() and (target / "b" / "new.txt").is_file()
    assert sorted(p.name for p in target.iterdir()) == ["a", "b"]


# --- seeds and noise options ------------------------------------------------------------------


@pytest.mark.parametrize("seed", ["-1", str(2 ** 70), str(2 ** 64)])
def test_a_seed_outside_0_to_2_64_is_refused_before_anything_flies(tmp_path, monkeypatch, capsys, seed):
    """``--seed -1`` used to fly and exit 1 with a FAIL summary (RDD2) or exit 0 (CUBS2)."""
    asked = no_flight(monkeypatch)
    for vehicle in ("rdd2", "cubs2", "all"):
        assert cli.main(["qualify", vehicle, "--seed", seed, "--out", str(tmp_path)]) == 2
        err = stderr_lines(capsys)
        assert err == [f"flight-diagrams qualify: --seed must be an integer in [0, 2^64), got {seed}"]
    assert asked == [] and not (tmp_path / "vehicles").exists()


@pytest.mark.parametrize("workers", ["0", "-3"])
def test_workers_below_one_are_refused_before_anything_flies(tmp_path, monkeypatch, capsys, workers):
    asked = no_flight(monkeypatch)
    assert cli.main(["qualify", "all", "--workers", workers, "--out", str(tmp_path)]) == 2
    assert stderr_lines(capsys) == [f"flight-diagrams qualify: --workers must be an integer >= 1, got {workers}"]
    assert asked == [] and not (tmp_path / "vehicles" / "rdd2").exists()


def test_cubs2_says_it_has_no_noise_when_seed_or_no_noise_is_given(tmp_path, monkeypatch, capsys):
    from qualification import cubs2 as qc

    def simulate(mission, label, progress):
        raise RuntimeError("not flown in this test")

    monkeypatch.setattr(qc, "_simulate", simulate)
    assert cli.main(["qualify", "cubs2", "--mission", "altitude", "--seed", "7", "--no-noise",
                     "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "cubs2: --seed 7 and --no-noise ignored: cubs2 has no sensor noise" in err
    intro = (tmp_path / "vehicles" / "cubs2" / "summary.md").read_text()
    assert "--seed 7 and --no-noise were given and ignored: CUBS2 has no sensor noise" in intro


# --- Ctrl-C -----------------------------------------------------------------------------------


def test_ctrl_c_is_one_line_exit_130_and_leaves_the_earlier_evidence(tmp_path, monkeypatch, capsys):
    folder = tmp_path / "vehicles" / "rdd2" / "truth"
    earlier_run(folder, "truth")
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    no_flight(monkeypatch, KeyboardInterrupt())
    assert cli.main(["qualify", "rdd2", "--mission", "truth", "--out", str(tmp_path)]) == 130
    assert stderr_lines(capsys) == ["flight-diagrams qualify: interrupted; nothing half-written was left behind"]
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
    assert sorted(p.name for p in (tmp_path / "vehicles" / "rdd2").iterdir()) == ["truth"]  # no staging, no summary


def test_sigint_during_a_flight_exits_130_without_a_traceback(tmp_path):
    path = hold(tmp_path, "hold", 600.0)
    proc = subprocess.Popen(EXE + ["qualify", "cubs2", "--mission", str(path), "--out", str(tmp_path / "out")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])})
    try:
        line = ""
        deadline = time.monotonic() + 120
        while "%" not in line and time.monotonic() < deadline:  # the progress lines: the flight has started
            line = proc.stderr.readline()
        assert "%" in line, "the flight never started"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert err.strip().splitlines()[-1] == "flight-diagrams qualify: interrupted; nothing half-written was left behind"
    assert artifacts.entries(tmp_path / "out" / "vehicles" / "cubs2") == []
    assert [p.name for p in (tmp_path / "out" / "vehicles" / "cubs2").iterdir()] == []


# --- a user's own mission file --------------------------------------------------------------------


def test_qualify_flies_a_users_mission_file(tmp_path, capsys):
    path = hold(tmp_path, "my_hold", 2.0)
    code = cli.main(["qualify", "cubs2", "--mission", str(path), "--out", str(tmp_path / "out")])
    assert code == 1  # a user's mission has no stage criteria of the reference: it fails that one check
    folder = tmp_path / "out" / "vehicles" / "cubs2" / "my_hold"
    report = json.loads((folder / "report.json").read_text())
    assert report["mission"] == "my_hold" and report["description"] == "a user's altitude hold"
    failed = [c["name"] for c in report["checks"] if not c["passed"]]
    assert failed == ["stage criteria"]
    assert (folder / "trace.csv").is_file() and artifacts.foreign_files(folder) == []
    bad = hold(tmp_path, "bad", 2.0, **{"cruise_speed_m_s = 4.0": "cruise_speed_m_s = 1e6"})
    capsys.readouterr()
    assert cli.main(["qualify", "cubs2", "--mission", str(bad), "--out", str(tmp_path / "out")]) == 2
    assert stderr_lines(capsys) == [f"flight-diagrams qualify: {bad}: route.cruise_speed_m_s must be within "
                                    f"(0, 100] m/s, got 1000000.0"]
