"""Campaigns that fly: the local pool and Ray give identical rows, a run that raises is a row with its
message, a run replayed alone with its printed command gives its row again, --resume redoes nothing that
finished."""

import json
import os
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from qualification import cli
from qualification.campaign import engine, executors, runner, spec

CAMPAIGN = """[campaign]
name = "mini"
mission = "rdd2/eskf_gps"
runs = 8
seed = 11
duration_s = 4.0

[dispersions]
mass_kg = { distribution = "normal", mean = 2.0, std = 0.08, low = 1.8, high = 2.2 }
# 0.09 kg m^2 breaks the triangle inequality of the inertia: those runs raise when their mission loads
inertia_zz_kg_m2 = { distribution = "choice", values = [0.04, 0.042, 0.09], weights = [2, 2, 1] }
imu_gyro_bias_rad_s = { distribution = "normal", mean = 0.0, std = 0.003 }
noise_seed = { distribution = "integer", low = 0, high = 4294967295 }
gps_outage_start_s = { distribution = "uniform", low = 1.5, high = 3.0 }
gps_outage_length_s = { distribution = "choice", values = [0.0, 0.5] }
"""


def _without_wall_time(rows) -> str:
    """The rows without their wall times, as JSON text (so that NaN equals NaN)."""
    return json.dumps([{k: v for k, v in r.items() if k != "wall_time_s"} for r in sorted(rows, key=lambda r: r["run"])],
                      sort_keys=True)


def _rows(folder: Path):
    return [json.loads(line) for line in (folder / "rows.jsonl").read_text().splitlines()]


@pytest.fixture(scope="module")
def local_campaign(tmp_path_factory):
    folder = tmp_path_factory.mktemp("campaign")
    (folder / "mini.toml").write_text(CAMPAIGN)
    campaign = spec.load(folder / "mini.toml")
    code = engine.run(campaign, folder / "local", "local", workers=2)
    return campaign, folder, code


@pytest.mark.slow
def test_local_pool_rows_errors_and_outputs(local_campaign):
    campaign, folder, code = local_campaign
    rows = _rows(folder / "local")
    assert sorted(r["run"] for r in rows) == list(range(8)) and code == 0
    inertia = [r["param.inertia_zz_kg_m2"] for r in rows]
    errors = [r for r in rows if r["status"] == "error"]
    assert {r["run"] for r in errors} == {r["run"] for r in rows if r["param.inertia_zz_kg_m2"] == 0.09}
    assert 0 < len(errors) < 8 and 0.09 in inertia
    for r in errors:  # the message of what raised, naming the run's file and the field
        assert f"missions/run_{r['run']:05d}.toml: vehicle.inertia_kg_m2 has principal moments" in r["error"]
    flown = [r for r in rows if r["status"] != "error"]
    assert all("criterion.takeoff.value" in r and r["wall_time_s"] > 0 for r in flown)
    def present(rs):  # the Parquet table has every column in every row (null where a run lacks it)
        return [{k: v for k, v in r.items() if v is not None} for r in rs]

    table = pq.read_table(folder / "local" / "rows.parquet").to_pylist()
    assert _without_wall_time(present(table)) == _without_wall_time(present(rows))
    summary = json.loads((folder / "local" / "summary.json").read_text())
    assert summary["pass_rates"]["overall"]["runs"] == 8 and summary["pass_rates"]["errors"] == len(errors)
    page = (folder / "local" / "report.html").read_text()
    assert "data:image/png;base64," in page and "flight-diagrams qualify rdd2 --mission" in page


@pytest.mark.slow
def test_ray_gives_the_rows_of_the_local_pool(local_campaign):
    ray = pytest.importorskip("ray")
    campaign, folder, _ = local_campaign
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        engine.run(campaign, folder / "ray", "ray", workers=2)
    finally:
        ray.shutdown()
    assert _without_wall_time(_rows(folder / "ray")) == _without_wall_time(_rows(folder / "local"))


@pytest.mark.slow
def test_a_run_replayed_alone_gives_its_row(local_campaign, tmp_path, capsys):
    campaign, folder, _ = local_campaign
    row = next(r for r in _rows(folder / "local") if r["status"] != "error")
    command = json.loads((folder / "local" / "summary.json").read_text())["worst"]
    printed = next(w["command"] for w in command if w["run"] == row["run"])
    assert printed.startswith("flight-diagrams qualify rdd2 --mission ")
    argv = printed.split()[1:] + ["--out", str(tmp_path)]
    assert cli.main(argv) in (0, 1)
    report = json.loads((tmp_path / "vehicles" / "rdd2" / f"mini_{row['run']:05d}" / "report.json").read_text())
    assert len(report["checks"]) == sum(k.endswith(".passed") for k in row)
    for check in report["checks"]:
        value = check["value"]
        value = float(value) if isinstance(value, str) else value
        assert row[f"criterion.{check['name']}.value"] == value or value != value, check["name"]
        assert row[f"criterion.{check['name']}.passed"] is check["passed"], check["name"]


class _InProcess:
    """An executor running the rows in this process; it stops (Ctrl-C) after ``stop_after`` rows."""

    def __init__(self, stop_after=None, seen=None):
        self.workers, self.stop_after, self.seen = 1, stop_after, seen if seen is not None else []

    def rows(self, tasks):
        for i, task in enumerate(tasks):
            if i == self.stop_after:
                raise KeyboardInterrupt
            self.seen.append(task["run"])
            yield runner.run(task)

    def close(self):
        pass


def test_resume_redoes_nothing_that_finished(tmp_path, monkeypatch):
    # every run raises when its mission loads (fast); the journal does not care what a row holds
    (tmp_path / "c.toml").write_text(CAMPAIGN.replace("values = [0.04, 0.042, 0.09], weights = [2, 2, 1]",
                                                      "values = [0.09]"))
    campaign = spec.load(tmp_path / "c.toml")
    out = tmp_path / "out"
    monkeypatch.setattr(executors, "executor", lambda *a: _InProcess(stop_after=3))
    with pytest.raises(KeyboardInterrupt):
        engine.run(campaign, out, "local", workers=1)
    before = (out / "rows.jsonl").read_text()
    assert [json.loads(line)["run"] for line in before.splitlines()] == [0, 1, 2]
    with pytest.raises(ValueError, match="already holds a campaign journal"):
        engine.run(campaign, out, "local", workers=1)
    seen = []
    monkeypatch.setattr(executors, "executor", lambda *a: _InProcess(seen=seen))
    assert engine.run(campaign, out, "local", workers=1, resume=True) == 0
    assert seen == [3, 4, 5, 6, 7]
    assert (out / "rows.jsonl").read_text().startswith(before)
    rows = pq.read_table(out / "rows.parquet").to_pylist()
    assert [r["run"] for r in rows] == list(range(8)) and all(r["status"] == "error" for r in rows)
    seen.clear()
    engine.run(campaign, out, "local", workers=1, runs=10, resume=True)  # more runs: only the new ones fly
    assert seen == [8, 9]


def test_the_command_line_reports_a_bad_campaign_in_one_line(tmp_path, capsys):
    (tmp_path / "c.toml").write_text(CAMPAIGN.replace("mass_kg = {", "mass_kilograms = {"))
    assert cli.main(["campaign", str(tmp_path / "c.toml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "c.toml: dispersions.mass_kilograms is not a known key" in err
    (tmp_path / "d.toml").write_text(CAMPAIGN)
    assert cli.main(["campaign", str(tmp_path / "d.toml"), "--executor", "dask", "--out", str(tmp_path / "o")]) == 2
    assert "--executor must be one of local, ray, got 'dask'" in capsys.readouterr().err
    assert not os.path.exists(tmp_path / "o")
