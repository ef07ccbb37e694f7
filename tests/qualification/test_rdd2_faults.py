"""Faults as mission data in ``qualify rdd2``, and the statistics behind the fault and consistency criteria.

* The dead-reckoning formula of the fault bound (the strapdown error equations integrated by hand) against
  the ESKF's own discrete propagation at hover.
* The effectively independent ticks of a mean NEES (the linear-time double sum) against a Monte Carlo of the
  linear error process it describes, and the chi-square bands against sampled means.
* The shipped fault missions flown in full (slow): each report names its fault window, the navigation error
  in the window stays inside its bound and is back under the navigation limit within the stated time, every
  other criterion passes; the same criteria fail on a trace whose estimate adopted the +5 m GPS bias (what
  the filter did before), so they can tell.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.stats import chi2

from diagrams import flight
from estimators import eskf
from qualification import consistency as stats
from qualification import rdd2
from qualification.traces import Trace
from vehicles import missions

G = 9.80665


def test_the_dead_reckoning_formula_is_the_filter_models_propagation_at_hover():
    """sigma_p^2(t) of the docstring against P_xx of the ESKF's discrete propagation (third-order transition,
    Simpson process noise) over 10 s of hover at 50 Hz from uncorrelated initial errors: within 0.5 %."""
    T, seconds = 0.02, 10.0
    q = dict(gyroscope=1e-5, accelerometer=1e-3, gyroscope_bias=1e-8, accelerometer_bias=1e-6)
    s0 = dict(position=0.05, velocity=0.03, attitude=0.004, gyroscope_bias=1e-3, accelerometer_bias=0.01)
    from estimators.config import ProcessNoise

    A = eskf.continuous_transition(np.zeros(3), np.array([0.0, 0.0, G]))
    Phi = eskf.discrete_transition(A, T)
    GQG = eskf.input_noise_covariance(ProcessNoise(q["gyroscope"], q["accelerometer"], q["gyroscope_bias"],
                                                   q["accelerometer_bias"]))
    Qd = eskf.discrete_process_covariance(A, GQG, T)
    P = np.diag(np.repeat([s0["position"], s0["velocity"], s0["attitude"], s0["gyroscope_bias"],
                           s0["accelerometer_bias"]], 3) ** 2)
    times, xx = [], []
    for k in range(1, int(round(seconds / T)) + 1):
        P = Phi @ P @ Phi.T + Qd
        times.append(k * T)
        xx.append(P[0, 0])
    closed = rdd2.dead_reckoning_variance(np.array(times), G, s0, q)
    np.testing.assert_allclose(xx, closed, rtol=5e-3)
    assert closed[-1] > 100 * closed[0]  # the terms that grow with time dominate: a real test of them


def test_effective_samples_match_a_monte_carlo_of_the_linear_error_process():
    """RDD2's GPS-aided filter at hover (its prior, IMU densities, GPS noise at 50 Hz) over 300 ticks: the
    variance of the mean 6-dof NEES over 600 simulated error histories is 2 n / N_eff (sampling error of a
    variance from 600 runs: 6 %; allowed 20 %), and far above the 2 n / N of independent ticks."""
    from estimators.config import InitialVariances, ProcessNoise

    T, N, runs = 0.02, 300, 600
    A = eskf.continuous_transition(np.zeros(3), np.array([0.0, 0.0, G]))
    Phi = eskf.discrete_transition(A, T)
    Qd = eskf.discrete_process_covariance(A, eskf.input_noise_covariance(ProcessNoise()), T)
    H = eskf.gps_jacobian()
    R = np.diag([0.25] * 3 + [0.01] * 3)
    P0 = InitialVariances(0.04, 0.01, 0.007615435494667714, 1e-5, 1e-3).matrix()
    F, P = stats.kalman_sequence(((Phi, Qd, H, R) for _ in range(N)), P0)
    n_eff = stats.nees_effective_samples(F, P)
    assert 3.0 < n_eff < N / 10
    rng = np.random.default_rng(11)
    n = P0.shape[0]
    e = rng.standard_normal((runs, n)) @ np.linalg.cholesky(P0).T
    Lq, Lr = np.linalg.cholesky(Qd), np.linalg.cholesky(R)
    Pm = P0
    mean = np.zeros(runs)
    for k in range(N):
        Pp = Phi @ Pm @ Phi.T + Qd
        K = np.linalg.solve(H @ Pp @ H.T + R, H @ Pp).T
        e = (e @ Phi.T + rng.standard_normal((runs, n)) @ Lq.T) @ (np.eye(n) - K @ H).T \
            - (rng.standard_normal((runs, 6)) @ Lr.T) @ K.T
        Pm = P[k]
        mean += np.einsum("ri,ij,rj->r", e[:, :6], np.linalg.inv(Pm[:6, :6]), e[:, :6]) / N
    assert mean.mean() == pytest.approx(6.0, rel=0.1)
    assert mean.var(ddof=1) == pytest.approx(12.0 / n_eff, rel=0.2)


def test_chi_square_and_proportion_bands_hold_their_probability():
    rng = np.random.default_rng(4)
    alpha, m, N = 0.05, 3, 200
    lo, hi = stats.chi_square_mean_band(m, N, alpha)
    means = rng.chisquare(m, (20000, N)).mean(axis=1)
    assert np.mean((means < lo) | (means > hi)) == pytest.approx(alpha, abs=0.006)
    lo, hi = stats.proportion_band(0.95, 400, alpha)
    fractions = rng.binomial(400, 0.95, 20000) / 400
    assert np.mean((fractions < lo) | (fractions > hi)) < 1.5 * alpha
    assert stats.correlation_bound(2500, 0.05) == pytest.approx(1.959964 / 50, rel=1e-6)
    assert stats.variance_ratio_band(1001, 0.05) == pytest.approx(tuple(chi2.ppf([0.025, 0.975], 1000) / 1000))


# --- the fault missions, flown ---------------------------------------------------------------------------

FAULT_MISSIONS = ["eskf_gps_outage", "eskf_gps_bias", "eskf_gps_imu_nan", "eskf_optical_flow_dropout"]


@pytest.fixture(scope="module")
def flown():
    cache = {}

    def get(name):
        if name not in cache:
            f = flight.fly(missions.mission("rdd2", name))
            cache[name] = (f.built, Trace(f.columns, f.data))
        return cache[name]
    return get


def test_the_fault_missions_are_shipped_as_data():
    ms = missions.missions("rdd2")
    assert set(FAULT_MISSIONS) <= set(ms)
    outage = ms["eskf_gps_outage"].faults["gps_outage"]
    assert (outage.sensor, outage.kind, outage.end_s - outage.start_s) == ("gps", "dropout", 10.0)
    bias = ms["eskf_gps_bias"].faults["gps_bias"]
    assert bias.kind == "bias_step" and bias.value[:3] == (5.0, 0.0, 0.0)
    assert ms["eskf_gps_imu_nan"].faults["imu_nan"].kind == "nan"
    assert ms["eskf_optical_flow_dropout"].faults["flow_dropout"].sensor == "optical_flow"
    assert not any(ms[n].faults for n in ("truth", "eskf_gps", "ukf_gps", "eskf_optical_flow", "ukf_optical_flow"))


@pytest.mark.slow
@pytest.mark.parametrize("name", FAULT_MISSIONS)
def test_a_fault_mission_qualifies_and_its_report_names_the_window(name, flown):
    built, trace = flown(name)
    checks, metrics = rdd2.mission_checks(name, built, trace)
    failed = [c for c in checks if not c.passed]
    assert not failed, [(c.name, c.describe()) for c in failed]
    (fault_name, fault), = built.mission.faults.items()
    stage = f"fault_{fault_name}"
    window = next(c for c in checks if c.name == f"{stage}_window")
    assert f"{fault.sensor} {fault.kind} from {fault.start_s:g} s to {fault.end_s:g} s" in window.detail
    entry, = metrics["faults"]
    assert entry["name"] == fault_name and entry["recovery_s"] <= rdd2.FAULT_RECOVERY_S
    # the truth: the error in the window, recomputed from the trace, is what the report says and is bounded
    t = trace.time_s
    error = np.linalg.norm(trace.columns_with_prefix("estimator.position_world")
                           - trace.columns_with_prefix("plant.state.position_world"), axis=1)
    T = built.estimator.sample_period_s
    inside = (t - T >= fault.start_s - 1e-9) & (t - T < fault.end_s - 1e-9) & (np.abs(t / T - np.round(t / T)) < 1e-7)
    assert entry["max_error_m"] == pytest.approx(float(np.max(error[inside])))
    if name == "eskf_gps_bias":
        assert entry["max_error_m"] < 0.5  # before: the filter took the bias (4.35 m)


@pytest.mark.slow
def test_the_fault_criteria_fail_an_estimate_that_adopted_the_bias(flown):
    """The bias mission's trace with the estimate moved 5 m east inside the window (what the filter did
    before: it took the jump): the bound check fails, and so does the recovery if the jump outlasts it."""
    built, trace = flown("eskf_gps_bias")
    fault = built.mission.faults["gps_bias"]
    data = np.array(trace.data)
    t = data[:, 0]
    col = trace.columns.index("estimator.position_world.x")
    data[(t >= fault.start_s + 0.5) & (t < fault.end_s + 2.5), col] += 4.35
    adopted = Trace(trace.columns, data)
    checks = {c.name: c for c in rdd2.fault_checks("adopted", built, adopted, adopted.column("mission.mission_phase") > 0.5)[0]}
    assert not checks["fault_gps_bias_error_within_bound"].passed
    assert not checks["fault_gps_bias_recovery"].passed


@pytest.mark.slow
def test_qualify_writes_the_fault_windows_into_the_report(tmp_path):
    from qualification import cli

    code = cli.main(["qualify", "rdd2", "--mission", "eskf_gps_bias", "--out", str(tmp_path)])
    folder = tmp_path / "vehicles" / "rdd2"
    report = json.loads((folder / "eskf_gps_bias" / "report.json").read_text())
    assert code == 0 and report["passed"]
    assert report["metrics"]["faults"][0]["name"] == "gps_bias"
    assert {c["name"] for c in report["checks"]} >= {"fault_gps_bias_window", "fault_gps_bias_error_within_bound",
                                                      "fault_gps_bias_recovery"}
    summary = json.loads((folder / "summary.json").read_text())
    assert not any("vs_truth_baseline" in c["name"] for c in summary.get("checks", []))


def test_a_fault_mission_skips_the_cross_mission_comparisons():
    ms = missions.missions("rdd2")
    cols = ("time_s", "plant.state.position_world.x", "plant.state.position_world.y", "plant.state.position_world.z")
    far = Trace(cols, np.column_stack([np.arange(10.0), np.full((10, 3), 50.0)]))
    near = Trace(cols, np.column_stack([np.arange(10.0), np.zeros((10, 3))]))
    checks = rdd2.cross_checks({"truth": near, "eskf_gps_outage": far, "eskf_gps": near},
                               {k: ms[k] for k in ("truth", "eskf_gps_outage", "eskf_gps")})
    names = [c.name for c in checks]
    assert "eskf_gps_vs_truth_baseline" in names and "eskf_gps_outage_vs_truth_baseline" not in names
