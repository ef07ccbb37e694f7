"""The flight-diagrams command line: doctor, selfcheck, and usage errors (exit 2, no traceback)."""

import subprocess
import sys

import pytest

from qualification import cli, doctor

EXE = [sys.executable, "-m", "qualification.cli"]


def run(*args):
    return subprocess.run(EXE + list(args), capture_output=True, text=True, timeout=120)


def test_doctor_reports_versions_and_exits_zero():
    import numpy
    from importlib.metadata import version

    out = run("doctor")
    assert out.returncode == 0, out.stdout + out.stderr
    assert f"drake        {version('drake')}" in out.stdout
    assert f"numpy        {numpy.__version__}" in out.stdout
    assert "python       3." in out.stdout
    for tool in ("ray", "chromium", "pythonfmu3", "fmpy"):
        assert tool in out.stdout
    assert "core usable: yes" in out.stdout


def test_doctor_names_a_missing_core_dependency(monkeypatch, capsys):
    fake = doctor.Component("no_such_module_xyz", "no-such-dist", "pip install no-such-dist", True)
    monkeypatch.setattr(doctor, "COMPONENTS", doctor.COMPONENTS + (fake,))
    assert doctor.run() == 1
    out = capsys.readouterr().out
    assert "missing required no-such-dist: install it with `pip install no-such-dist`" in out


def test_selfcheck_passes():
    out = run("selfcheck")
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.strip().splitlines()[-1].endswith(" passed, 0 failed")
    assert "FAIL" not in out.stdout


def test_selfcheck_fails_when_an_identity_breaks(monkeypatch, capsys):
    from qualification import selfcheck

    monkeypatch.setattr(selfcheck, "checks", lambda: [("broken identity", 1.0, 1e-12), ("fine", 0.0, 1e-12)])
    assert selfcheck.run() == 1
    assert "1 passed, 1 failed" in capsys.readouterr().out


@pytest.mark.parametrize("args", [[], ["no-such-command"], ["doctor", "--bogus"]])
def test_usage_errors_exit_2_without_traceback(args):
    out = run(*args)
    assert out.returncode == 2
    assert "usage: flight-diagrams" in out.stderr
    assert "Traceback" not in out.stderr


def test_main_returns_the_exit_code():
    assert cli.main(["selfcheck"]) == 0


def test_qualify_refuses_bad_selections_with_one_line():
    for args, message in ((["qualify", "rdd2", "--mission", "loop"], "rdd2 has no mission 'loop'"),
                          (["qualify", "all", "--mission", "truth"], "--mission needs a single vehicle")):
        out = run(*args)
        assert out.returncode == 2
        assert message in out.stderr and "Traceback" not in out.stderr
        assert len(out.stderr.strip().splitlines()) == 1
