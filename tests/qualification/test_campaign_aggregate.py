"""Campaign statistics against independent values (scipy.stats), the journal that --resume reads, the
progress line."""

import io
import json

import numpy as np
import pytest
from scipy import stats

from qualification.campaign import aggregate, journal, progress


@pytest.mark.parametrize("passed,runs", [(0, 1), (0, 10), (1, 10), (5, 10), (10, 10), (97, 100), (1234, 2000)])
def test_wilson_interval_is_scipys(passed, runs):
    ci = stats.binomtest(passed, runs).proportion_ci(confidence_level=0.95, method="wilson")
    assert aggregate.wilson(passed, runs) == pytest.approx((ci.low, ci.high), abs=1e-12)


def test_wilson_interval_is_where_the_score_test_stops_rejecting():
    # |p_hat - p| = z sqrt(p (1 - p) / n) at both ends: the definition of the score interval
    for k, n in ((3, 17), (40, 41)):
        for p in aggregate.wilson(k, n):
            assert abs(k / n - p) == pytest.approx(stats.norm.ppf(0.975) * np.sqrt(p * (1 - p) / n), rel=1e-9)


def _row(run, status="passed", **columns):
    return {"run": run, "status": status, "error": "", "failed_criteria": "" if status == "passed" else "x",
            "wall_time_s": 1.0, "mission_file": f"missions/run_{run:05d}.toml", **columns}


def test_pass_rates_count_errors_as_failures_and_criteria_where_evaluated():
    rows = [_row(0, **{"criterion.a.passed": True}), _row(1, "failed", **{"criterion.a.passed": False}),
            _row(2, "error"), _row(3, **{"criterion.a.passed": True, "criterion.b.passed": True})]
    rates = aggregate.pass_rates(rows)
    assert rates["overall"]["passed"] == 2 and rates["overall"]["runs"] == 4 and rates["errors"] == 1
    assert (rates["criteria"]["a"]["passed"], rates["criteria"]["a"]["runs"]) == (2, 3)
    assert (rates["criteria"]["b"]["passed"], rates["criteria"]["b"]["runs"]) == (1, 1)
    assert rates["criteria"]["a"]["wilson_95"] == list(aggregate.wilson(2, 3))


def test_pooled_nees_and_nis_bands_are_the_chi_square_of_the_pooled_dof():
    means, samples = [5.1, 6.7, 6.2], [8.0, 10.5, 7.25]
    nis, corrections = [0.95, 1.10, 1.02], [700, 690, 705]
    rows = [_row(i, **{"criterion.nees_mean.value": m, "metric.consistency_samples.nees": s,
                       "criterion.nis_mean_dof6.value": v, "metric.consistency_samples.nis_dof6": c,
                       "criterion.nis_mean_dof6.passed": True})
            for i, (m, s, v, c) in enumerate(zip(means, samples, nis, corrections))]
    rows.append(_row(3, "error"))  # a run without the statistic does not count
    pooled = aggregate.pooled(rows)
    total = sum(samples)
    nees = pooled["nees"]
    assert nees["runs"] == 3 and nees["pooled_dof"] == 6 * total
    assert nees["mean"] == pytest.approx(np.dot(means, samples) / total, rel=1e-15)
    assert nees["band_95"] == pytest.approx([stats.chi2.ppf(0.025, 6 * total) / total,
                                             stats.chi2.ppf(0.975, 6 * total) / total], rel=1e-12)
    n = sum(corrections)
    assert pooled["nis_dof6"]["band_95"] == pytest.approx([stats.chi2.ppf(0.025, 6 * n) / (6 * n),
                                                          stats.chi2.ppf(0.975, 6 * n) / (6 * n)], rel=1e-12)
    assert pooled["nis_dof6"]["mean"] == pytest.approx(np.dot(nis, corrections) / n, rel=1e-15)
    # the pooled band is the one a simulated consistent filter's pooled mean falls in 95 % of the time
    rng = np.random.default_rng(4)
    sims = sum(rng.chisquare(6 * s, 20_000) for s in samples) / total
    lo, hi = nees["band_95"]
    assert abs(np.mean((sims >= lo) & (sims <= hi)) - 0.95) < 0.01


def test_percentiles_and_worst_runs():
    rows = [_row(i, "passed" if i % 10 else "failed", **{"metric.max_navigation_error_m": float(i),
                                                         "criterion.landing_position.value": 0.01 * i})
            for i in range(101)]
    p = aggregate.percentiles(rows)
    assert p["max_navigation_error_m"]["p50"] == 50.0 and p["max_navigation_error_m"]["p100"] == 100.0
    assert p["landing_error_m"]["p95"] == pytest.approx(0.95) and p["max_tilt_deg"]["runs"] == 0
    worst = aggregate.worst(rows, "rdd2", __import__("pathlib").Path("out"))
    assert [w["run"] for w in worst[:3]] == [100, 90, 80]  # failed first, the largest error first
    assert worst[0]["command"] == "flight-diagrams qualify rdd2 --mission out/missions/run_00100.toml"


def test_drivers_rank_the_parameter_that_decides_failure_first():
    rng = np.random.default_rng(5)
    rows = []
    for i in range(60):
        mass, noise = rng.uniform(1.8, 2.2), rng.uniform(0, 1)
        rows.append(_row(i, "failed" if mass > 2.1 else "passed", **{"param.mass_kg": mass, "param.noise": noise,
                                                                      "param.noise_seed": int(rng.integers(1 << 32)),
                                                                      "metric.max_navigation_error_m": noise}))
    drivers = aggregate.drivers(rows)
    assert "noise_seed" not in [d["parameter"] for d in drivers]  # a seed has no order to correlate
    assert drivers[0]["parameter"] == "mass_kg" and drivers[0]["failed"] > 0.5
    noise = next(d for d in drivers if d["parameter"] == "noise")
    assert noise["max_navigation_error_m"] == pytest.approx(1.0)


def test_the_journal_keeps_complete_rows_and_drops_a_cut_line(tmp_path):
    identity = {"name": "c", "fingerprint": "f" * 64}
    book, earlier = journal.open_journal(tmp_path, identity, resume=False)
    assert earlier == []
    book.append({"run": 0, "status": "passed", "x": float("nan")})
    book.append({"run": 1, "status": "error"})
    book.close()
    with open(tmp_path / journal.JOURNAL, "a") as fh:
        fh.write('{"run": 2, "sta')  # killed mid-write
    with pytest.raises(ValueError, match="already holds a campaign journal .*--resume"):
        journal.open_journal(tmp_path, identity, resume=False)
    with pytest.raises(ValueError, match="holds campaign 'c' .*--resume continues the same campaign only"):
        journal.open_journal(tmp_path, {"name": "c", "fingerprint": "0" * 64}, resume=True)
    book, earlier = journal.open_journal(tmp_path, identity, resume=True)
    assert [r["run"] for r in earlier] == [0, 1] and np.isnan(earlier[0]["x"])
    book.append({"run": 2, "status": "passed"})
    book.close()
    lines = (tmp_path / journal.JOURNAL).read_text().splitlines()
    assert [json.loads(line)["run"] for line in lines] == [0, 1, 2]


def test_progress_line_counts_resumed_runs_and_estimates_the_rest(monkeypatch):
    clock = iter([100.0, 130.0, 130.0])
    monkeypatch.setattr(progress.time, "perf_counter", lambda: next(clock))
    stream = io.StringIO()
    bar = progress.ProgressBar(10, done=4, passed=3, stream=stream)
    bar.update({"status": "passed"})  # 1 run in 30 s this session, 5 left: 150 s
    assert "5/10 runs, pass rate  80.0% so far, ETA 2m30s" in stream.getvalue()
