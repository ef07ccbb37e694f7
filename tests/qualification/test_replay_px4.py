"""Acceptance of ``flight-diagrams replay`` on the two PX4 SITL sample logs (slow: the fixed-lag UKF runs ~1 min).

* ``sample_px4_events.ulg`` (a 2 m hop): over the window where EKF2 is valid and the vehicle airborne, the
  ESKF and the UKF agree with EKF2 within 0.25 m RMS position, 0.15 m/s RMS velocity and 1 deg RMS attitude, and
  the delay-compensated ESKF is closer to EKF2 than the one fusing fixes on arrival.
* ``sample_logging_tagged_and_default_params.ulg`` (at rest, simulator truth): each estimator's error against
  truth is at most 1.5 x EKF2's plus 0.2 m, 0.1 m/s and 0.5 deg.
* Both: at least 90 % of the presented GPS fixes fused, every other one explained.
"""

from __future__ import annotations

import html
import json

import numpy as np
import pytest
from pyulog import ULog

from px4_logs import AT_REST, HOP
from qualification import cli

pytestmark = pytest.mark.slow
KEYS = ("position_m", "velocity_m_s", "attitude_deg")


def _replay(log, out, *extra):
    assert cli.main(["replay", str(log), "--estimator", "both", "--out", str(out), *extra]) == 0
    return json.loads((out / "replay.json").read_text())


@pytest.fixture(scope="module")
def hop(tmp_path_factory):
    out = tmp_path_factory.mktemp("hop") / "replay"
    return _replay(HOP, out, "--window", "airborne"), out


@pytest.fixture(scope="module")
def at_rest(tmp_path_factory):
    out = tmp_path_factory.mktemp("rest") / "replay"
    return _replay(AT_REST, out), out


def test_the_hop_window_is_airborne_and_ekf2_valid(hop):
    report, _ = hop
    raw = ULog(str(HOP), ["vehicle_land_detected", "vehicle_local_position"])
    data = {d.name: d.data for d in raw.data_list}
    ld, lp = data["vehicle_land_detected"], data["vehicle_local_position"]
    t = (ld["timestamp"].astype(np.int64) - raw.start_timestamp) / 1e6
    airborne = np.flatnonzero(~ld["landed"].astype(bool))
    tl = (lp["timestamp_sample"].astype(np.int64) - raw.start_timestamp) / 1e6
    valid = tl[lp["xy_valid"].astype(bool) & lp["z_valid"].astype(bool)]
    assert report["window_s"] == pytest.approx([max(t[airborne[0]], valid[0]), min(t[airborne[-1] + 1], valid[-1])])
    assert report["gps_delay_s"] == pytest.approx(0.11) and report["gps_delay_source"] == "EKF2_GPS_DELAY"


@pytest.mark.parametrize("estimator", ["eskf", "ukf"])
def test_the_estimators_agree_with_ekf2_on_the_hop(hop, estimator):
    d = hop[0]["differences"][f"{estimator} vs EKF2"]
    assert d["position_m"]["rms"] <= 0.25
    assert d["velocity_m_s"]["rms"] <= 0.15
    assert d["attitude_deg"]["rms"] <= 1.0
    assert d["position_m"]["samples"] > 100  # EKF2 publishes at 10 Hz over the 11 s window


def test_delay_compensation_brings_the_eskf_closer_to_ekf2(hop):
    diffs = hop[0]["differences"]
    compensated, on_arrival = diffs["eskf vs EKF2"], diffs["eskf-uncompensated vs EKF2"]
    assert compensated["position_m"]["rms"] < on_arrival["position_m"]["rms"]
    assert compensated["velocity_m_s"]["rms"] < on_arrival["velocity_m_s"]["rms"]


def test_ekf2_is_aligned_at_its_origin(hop):
    report, _ = hop
    raw = ULog(str(HOP), ["vehicle_local_position"])
    lp = raw.data_list[0].data
    ref_alt = float(lp["ref_alt"][lp["ref_timestamp"] > 0][0])
    aligned = [a for a in report["alignment"] if a["track"] == "EKF2" and a["offset_m"] is not None]
    # EKF2 measures heights from its own origin (ref_alt), the replay from the first fix: a point's EKF2 height
    # exceeds the replay's by (first fix - ref_alt), which the offset measured on the fixes finds
    assert aligned[0]["offset_m"][2] == pytest.approx(report["origin"]["alt_m"] - ref_alt, abs=0.02)


@pytest.mark.parametrize("estimator", ["eskf", "ukf"])
def test_the_estimators_error_against_truth_is_bounded_by_ekf2s(at_rest, estimator):
    diffs = at_rest[0]["differences"]
    ekf2 = diffs["EKF2 vs truth"]
    ours = diffs[f"{estimator} vs truth"]
    for key, margin in zip(KEYS, (0.2, 0.1, 0.5)):
        assert ours[key]["rms"] <= 1.5 * ekf2[key]["rms"] + margin, key
        assert ours[key]["samples"] > 10


@pytest.mark.parametrize("which", ["hop", "at_rest"])
def test_gps_fixes_are_fused_or_explained(request, which):
    report, out = request.getfixturevalue(which)
    for name, counts in report["gps"]["runs"].items():
        assert counts["used_fraction"] >= 0.9, name
        for fix in report["gps"]["not_used"][name]:
            assert fix["reason"], fix
            assert html.escape(fix["reason"]) in (out / "report.html").read_text()


def test_trajectory_compare_reads_the_replay_logs(hop, tmp_path):
    _, out = hop
    rc = cli.main(["trajectory-compare", str(out / "trajectory-ekf2.csv"), str(out / "trajectory-eskf.csv"),
                   str(out / "trajectory-ukf.csv"), "--no-time-shift", "--out", str(tmp_path / "cmp")])
    assert rc == 0


def test_truth_alignment_matches_its_published_origin_horizontally(at_rest):
    (truth,) = [a for a in at_rest[0]["alignment"] if a["track"] == "truth"]
    # the simulator publishes its origin (ref_lat, ref_lon; altitude 0, not the GPS's): the offset measured on the
    # fixes agrees with the geodetic one horizontally to the fixes' 1e-7 deg (1 cm) resolution
    assert truth["offset_m"][:2] == pytest.approx(truth["published_origin_offset_m"][:2], abs=0.01)
    assert abs(truth["published_origin_offset_m"][2]) > 400.0 and abs(truth["offset_m"][2]) < 0.1
