"""The replay's estimator feed on a synthetic flight with exact IMU samples and delayed noiseless GPS fixes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qualification.replay import compare, feed
from synthetic_flight import YAW, flight

WINDOW = (3.0, 6.5)


def _error(run, log):
    truth = compare.align(log.truth, log, run.origin, 0.0)
    return compare.differences(compare.run_track(run), truth, WINDOW)


@pytest.fixture(scope="module")
def delayed():
    return flight(delay_s=0.1)


@pytest.fixture(scope="module")
def compensated(delayed):
    return feed.replay(delayed, "eskf", 0.1, initial_yaw_rad=YAW, progress=False)


def test_delay_compensation_tracks_truth_and_beats_fusing_on_arrival(delayed, compensated):
    on_arrival = feed.replay(delayed, "eskf", 0.0, initial_yaw_rad=YAW, progress=False)
    good, late = _error(compensated, delayed), _error(on_arrival, delayed)
    assert good["position_m"]["rms"] < 0.03
    assert good["velocity_m_s"]["rms"] < 0.05
    assert good["attitude_deg"]["rms"] < 0.5
    # fusing a fix captured 0.1 s ago as if it were now drags the estimate behind a vehicle moving at up to 3.5 m/s
    assert late["position_m"]["rms"] > 3.0 * good["position_m"]["rms"]
    assert compensated.fusion_horizon_s >= 0.1 + feed.HORIZON_JITTER_MARGIN_S
    counts = compensated.counts()
    assert counts["used"] == counts["presented"] == len(delayed.gps)


@pytest.mark.slow
def test_the_ukf_replays_the_same_way(delayed):
    run = feed.replay(delayed, "ukf", 0.1, initial_yaw_rad=YAW, progress=False)
    assert _error(run, delayed)["position_m"]["rms"] < 0.03


def test_an_outlier_fix_is_rejected_and_explained():
    log = flight(duration_s=5.0, delay_s=0.0, outlier=40)
    run = feed.replay(log, "eskf", 0.0, initial_yaw_rad=YAW, progress=False)
    bad = run.fixes[40]
    assert bad.status in ("rejected", "partial")
    assert "innovation gate" in bad.reason and bad.nis > bad.gate
    # 30 m up against a 0.08 m accuracy: the up position is the largest residual, by hundreds of sigma
    assert bad.largest_sigma > 100.0 and "up position" in bad.reason
    others = [f for i, f in enumerate(run.fixes) if i != 40]
    assert all(f.status in ("accepted", "initialised") for f in others)


def test_irregular_imu_intervals_are_integrated_as_they_are(delayed, compensated):
    # the samples alternate 4 and 6 ms: the estimate is stamped with each sample's own time, and dead reckoning at
    # rest (before 2 s) does not drift
    run = compensated
    assert np.all(np.isin(run.time_s, delayed.imu.time_s))
    assert set(np.round(np.diff(run.time_s), 6)) == {0.004, 0.006}
    early = run.time_s < 1.9
    assert np.max(np.abs(run.velocity_world[early])) < 1e-3


def test_the_start_and_origin_are_the_first_fix(delayed, compensated):
    run = compensated
    g = delayed.gps
    assert run.start_s == pytest.approx(g.time_s[0] - 0.1)
    assert (run.origin.lat_deg, run.origin.lon_deg) == (g.latitude_deg[0], g.longitude_deg[0])
    assert run.config_notes["initial_attitude"]["yaw_deg"] == pytest.approx(math.degrees(YAW), abs=1e-6)


def test_a_fix_captured_before_the_window_is_refused_and_explained():
    import dataclasses

    log = flight(duration_s=4.0, delay_s=0.1)
    capture = np.full(len(log.gps), np.nan)
    capture[20] = log.gps.time_s[20] - 0.5  # an exact capture time older than the 0.2 s window
    log = dataclasses.replace(log, gps=dataclasses.replace(log.gps, capture_time_s=capture))
    run = feed.replay(log, "eskf", 0.1, initial_yaw_rad=YAW, progress=False)
    assert run.fixes[20].status == "refused" and "older than the fixed-lag window" in run.fixes[20].reason
    assert run.fixes[20].capture_s == pytest.approx(log.gps.time_s[20] - 0.5)  # exact: no delay subtracted
    assert all(f.status in ("accepted", "initialised") for i, f in enumerate(run.fixes) if i != 20)
