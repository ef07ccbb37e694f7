"""Estimators that recover, and the estimator API (the findings of the recovery issue), for the ESKF and the UKF.

Every scenario is a synthetic stream with an analytic truth: a vehicle at rest (on the ground or hovering) or
in uniform rotation and constant acceleration, the IMU and GPS noise of RDD2's sensors drawn from numpy's
Generator, faults applied by hand. Each test checks a number against that truth:

* on the ground, an accelerometer fault no longer sinks the estimate (it sank 9.7 m with 185 GPS fixes
  rejected before the landed mode): the landed mode holds it within 0.2 m, and no fix is rejected;
* NaN GPS, then a +5 m GPS bias, then good GPS: the bias is never adopted (the velocity part keeps aiding)
  and the first good fix after it is accepted;
* a first fix 100 m from the configured start: both filters reset to GPS after the policy's 5 s (the UKF
  accepted none of 193 fixes before) or start from the fix when asked to;
* the persistent-rejection reset by count, the status saying why a fix was rejected;
* records that take vectors by keyword, IMU intervals from the samples' timestamps, the standard gravity,
  and the fixed-lag wrapper refusing samples stamped on another clock.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from estimators import eskf, ukf
from estimators.config import EstimatorConfig, InitialVariances, ProcessNoise, ResetPolicy, StationaryDetection
from estimators.fixed_lag import FixedLagEstimator
from estimators.records import NO_GPS, GpsRecord, ImuRecord, Source
from estimators.status import Outcome
from systems.rigid_body import STANDARD_GRAVITY_M_S2

G = STANDARD_GRAVITY_M_S2
T = 0.02
FILTERS = [eskf.EskfEstimator, ukf.UkfEstimator]
PRIOR = InitialVariances(0.04, 0.01, 0.007615435494667714, 1e-5, 1e-3)  # RDD2's
GPS_INDEX = 1  # position of GPS in the per-aiding-source status vectors


def config(**kw) -> EstimatorConfig:
    base = dict(sample_period_s=T, initial_position_world_m=(0.0, 0.0, 0.1), initial_variances=PRIOR)
    base.update(kw)
    return EstimatorConfig(**base)


def at_rest(cls, cfg, seconds, position=(0.0, 0.0, 0.1), accel_bias=lambda t: np.zeros(3), gps_offset=None,
            gps_nan=lambda t: False, seed=1, gps_from=0.0):
    """Feed a vehicle at rest at ``position``: RDD2's IMU noise (1e-5 rad^2/s, 1e-3 m^2/s^3 at 50 Hz) and GPS
    (0.5 m, 0.1 m/s), with an accelerometer fault ``accel_bias(t)`` and GPS faults. Returns per-tick
    ``(t, nominal, status)``."""
    rng = np.random.default_rng(seed)
    f = cls(cfg)
    sa, sg = math.sqrt(1e-3 / T), math.sqrt(1e-5 / T)
    out = []
    for k in range(int(round(seconds / T)) + 1):
        t = k * T
        imu = ImuRecord(t, True, True, angular_velocity_body=rng.normal(0.0, sg, 3),
                        specific_force_body=np.array([0.0, 0.0, G]) + accel_bias(t) + rng.normal(0.0, sa, 3))
        p = np.asarray(position) + rng.normal(0.0, 0.5, 3) + (np.zeros(3) if gps_offset is None else gps_offset(t))
        v = rng.normal(0.0, 0.1, 3)
        if gps_nan(t):
            p = np.full(3, np.nan)
        gps = GpsRecord(t, True, True, True, True, position_world=p, velocity_world=v,
                        position_covariance_world=0.25 * np.eye(3), velocity_covariance_world=0.01 * np.eye(3))
        if t < gps_from - 1e-9:
            gps = NO_GPS
        status = f.step(False, imu, gps=gps)
        out.append((t, f.nominal_state, status))
    return out


# --- locked out on the ground ---------------------------------------------------------------------------


@pytest.mark.parametrize("cls", FILTERS)
def test_landed_mode_holds_the_vertical_estimate_through_an_accelerometer_fault(cls):
    """-2 m/s^2 on the accelerometer's z for 2 s while the vehicle rests at z = 0.1 m: without the landed
    mode and the reset policy the estimate sinks metres below the ground while the gate rejects a hundred
    valid fixes in a row (the finding); the velocity reset alone bounds it to a metre; with the landed mode
    the estimate stays within 0.2 m of the truth and no fix is rejected. Without the fault, the landed mode
    changes nothing."""
    fault = lambda t: np.array([0.0, 0.0, -2.0]) if 5.0 <= t < 7.0 else np.zeros(3)  # noqa: E731
    no_reset = ResetPolicy(rejection_time_s=1e9, velocity_rejection_time_s=1e9)
    off = at_rest(cls, config(stationary=StationaryDetection(enabled=False), reset=no_reset), 12.0,
                  accel_bias=fault)
    z_off = np.array([x[2] for _, x, _ in off])
    assert z_off.min() < -4.0
    assert max(s.gps_consecutive_rejections for _, _, s in off) > 100
    reset_only = at_rest(cls, config(stationary=StationaryDetection(enabled=False)), 12.0, accel_bias=fault)
    assert np.max(np.abs(np.array([x[2] for _, x, _ in reset_only]) - 0.1)) < 1.0
    assert reset_only[-1][2].reset_counts[GPS_INDEX] >= 1
    on = at_rest(cls, config(), 12.0, accel_bias=fault)
    z_on = np.array([x[2] for _, x, _ in on])
    assert np.max(np.abs(z_on - 0.1)) < 0.2
    last = on[-1][2]
    assert last.rejected_counts[2] == 0 and last.stationary
    quiet = at_rest(cls, config(), 4.0)
    unwatched = at_rest(cls, config(stationary=StationaryDetection(enabled=False)), 4.0)
    assert quiet[-1][2].stationary and quiet[-1][2].ground_hold_ticks == 0
    np.testing.assert_array_equal([x for _, x, _ in quiet], [x for _, x, _ in unwatched])
    # landed from the first full window on, but held only while the accelerometer shows the resting vehicle
    # falling (the 2 s of the fault): with the GPS accepted and the IMU sane the filter is left alone
    assert sum(s.stationary for _, _, s in on) > 0.9 * (12.0 - 0.5) / T
    assert 0.9 * 2.0 / T <= last.ground_hold_ticks <= 1.2 * 2.0 / T


# --- adopts a bias, then rejects the truth ----------------------------------------------------------------


@pytest.mark.parametrize("cls", FILTERS)
def test_a_gps_bias_after_a_nan_burst_is_never_adopted_and_good_fixes_are_accepted_at_once(cls):
    """Hovering at 10 m: NaN GPS for 8-10 s, +5 m east for 10-12 s, good GPS after. Before, the filter took
    the bias (4.35 m error) and rejected good fixes for 1.8 s; now the joint fixes are refused while the
    velocity part keeps aiding, the error stays under 0.5 m, and the first good fix is accepted."""
    bias = lambda t: np.array([5.0, 0.0, 0.0]) if 10.0 <= t < 12.0 else np.zeros(3)  # noqa: E731
    out = at_rest(cls, config(initial_position_world_m=(0.0, 0.0, 10.0)), 16.0, position=(0.0, 0.0, 10.0),
                  gps_offset=bias, gps_nan=lambda t: 8.0 <= t < 10.0)
    t = np.array([o[0] for o in out])
    err = np.array([np.linalg.norm(x[0:3] - [0.0, 0.0, 10.0]) for _, x, _ in out])
    assert np.max(err[t > 2.0]) < 0.5
    during = [s for tk, _, s in out if 10.0 + T < tk < 12.0]
    assert all(s.last_outcomes[GPS_INDEX] == Outcome.REJECTED_GATE for s in during)
    assert all(s.gps_velocity_correction_accepted and not s.gps_position_correction_accepted for s in during)
    after = [s for tk, _, s in out if tk >= 12.0 + T]
    assert all(s.gps_position_correction_accepted for s in after)
    assert out[-1][2].reset_counts[GPS_INDEX] == 0
    nan = [s for tk, _, s in out if 8.0 + T < tk < 10.0]
    assert all(s.last_outcomes[GPS_INDEX] in (Outcome.REJECTED_NON_FINITE, Outcome.REJECTED_COVARIANCE) for s in nan)
    assert all(s.gate_rejection_runs[GPS_INDEX] == 0 for s in nan)  # bad data is no evidence of divergence


# --- the first fix far from the configured start ------------------------------------------------------------


@pytest.mark.parametrize("cls", FILTERS)
def test_a_first_fix_100_m_away_is_reached_by_the_reset_or_started_from(cls):
    """Before, the UKF accepted 0 of 193 fixes in 10 s (the ESKF seeded from the first one). Now both reset
    to GPS when its fixes have been refused for the policy's 5 s, and accept the rest; with
    ``initialize_on_first_fix`` both start at the fix (position and velocity) and accept every fix."""
    where = (100.0, 0.0, 0.1)
    out = at_rest(cls, config(), 10.0, position=where, gps_from=T)  # no fix on the initialisation tick
    resets = [tk for tk, _, s in out if s.reset_source == Source.GPS]
    assert len(resets) == 1 and 5.0 - T <= resets[0] - T <= 5.0 + 2 * T
    assert np.linalg.norm(out[-1][1][0:3] - where) < 0.5
    after = [s for tk, _, s in out if tk > resets[0]]
    assert sum(s.gps_position_correction_accepted for s in after) >= len(after) - 1
    first = at_rest(cls, config(initialize_on_first_fix=True), 10.0, position=where, gps_from=T)
    assert not first[0][2].initialized and first[1][2].initialized
    assert np.linalg.norm(first[1][1][0:3] - where) < 2.0  # the first fix itself (0.5 m noise per axis)
    assert sum(s.gps_position_correction_accepted for _, _, s in first[2:]) == len(first) - 2
    assert first[-1][2].reset_counts[GPS_INDEX] == 0


def test_initialize_on_first_fix_waits_for_a_fix():
    f = eskf.EskfEstimator(config(initialize_on_first_fix=True))
    imu = ImuRecord(0.0, True, True, angular_velocity_body=np.zeros(3), specific_force_body=[0.0, 0.0, G])
    s = f.step(False, imu, gps=NO_GPS)
    assert not s.initialized and not f.initialized
    fix = GpsRecord(0.02, True, True, True, True, position_world=[3.0, 4.0, 5.0], velocity_world=[1.0, 0.0, 0.0])
    s = f.step(False, dataclasses.replace(imu, timestamp_s=0.02), gps=fix)
    assert s.initialized
    np.testing.assert_array_equal(f.nominal_state[0:6], [3.0, 4.0, 5.0, 1.0, 0.0, 0.0])


# --- the reset policy and the status ------------------------------------------------------------------------


@pytest.mark.parametrize("cls", FILTERS)
def test_reset_after_n_consecutive_rejections_takes_the_fix(cls):
    f = cls(config(reset=ResetPolicy(rejections=10), initial_position_world_m=(0.0, 0.0, 10.0)))
    imu = lambda k: ImuRecord(k * T, True, True, angular_velocity_body=np.zeros(3),  # noqa: E731
                              specific_force_body=[0.0, 0.0, G])
    f.step(False, imu(0))
    fix = dict(position_world=[50.0, 0.0, 10.0], velocity_world=[0.0, 0.0, 0.0],
               position_covariance_world=0.01 * np.eye(3), velocity_covariance_world=0.01 * np.eye(3))
    sources = []
    for k in range(1, 12):
        s = f.step(False, imu(k), gps=GpsRecord(k * T, True, True, True, True, **fix))
        sources.append(s.reset_source)
    assert sources.index(Source.GPS) == 9 and sources.count(Source.GPS) == 1  # on the 10th rejection
    assert s.reset_counts[GPS_INDEX] == 1 and s.gps_position_correction_accepted
    # the reset takes the fix and its covariance (0.01 m^2 per axis); the next fix halves it
    assert np.linalg.norm(f.nominal_state[0:3] - [50.0, 0.0, 10.0]) < 0.01
    np.testing.assert_allclose(np.diag(f.navigation_covariance_local()), 0.01 / 2, rtol=0.05)


@pytest.mark.parametrize("cls", FILTERS)
def test_the_status_says_why_a_fix_was_rejected(cls):
    """A 10 m jump east against a converged filter: gate rejection, the NIS above the limit it had to stay
    under, and the largest normalised residual on the position row, 10 m / sqrt(S_00)."""
    rng = np.random.default_rng(1)
    f = cls(config(initial_position_world_m=(0.0, 0.0, 10.0)))
    imu = lambda k: ImuRecord(k * T, True, True, angular_velocity_body=np.zeros(3),  # noqa: E731
                              specific_force_body=[0.0, 0.0, G])
    fix = lambda k, p: GpsRecord(k * T, True, True, True, True, position_world=p,  # noqa: E731
                                 velocity_world=np.zeros(3), position_covariance_world=0.25 * np.eye(3),
                                 velocity_covariance_world=0.01 * np.eye(3))
    for k in range(100):
        f.step(False, imu(k), gps=fix(k, [0.0, 0.0, 10.0] + rng.normal(0.0, 0.5, 3)))
    before = f.snapshot()
    f.predict(imu(100))
    S00 = f.covariance[0, 0] + 0.25  # the innovation variance of the east row (level, yaw 0: body = world)
    predicted = f.nominal_state[0]
    f.restore(before)
    s = f.step(False, imu(100), gps=fix(100, [10.0, 0.0, 10.0]))
    assert s.last_outcomes[GPS_INDEX] == Outcome.REJECTED_GATE
    assert s.last_gate_limits[GPS_INDEX] == 6.0 * 6
    assert s.last_normalized_innovation_squared[GPS_INDEX] > s.last_gate_limits[GPS_INDEX]
    assert s.largest_residual_rows[GPS_INDEX] == 0
    assert s.largest_normalized_residuals[GPS_INDEX] == pytest.approx((10.0 - predicted) / math.sqrt(S00),
                                                                       rel=0.02)
    assert s.gate_rejection_runs[GPS_INDEX] == 1 and s.gps_velocity_correction_accepted


# --- the estimator API ----------------------------------------------------------------------------------


@pytest.mark.parametrize("make, message", [
    (lambda: ImuRecord(9.18, [0.01, 0, 0], [0, 0, 9.81]), r"ImuRecord\.valid must be a bool"),
    (lambda: ImuRecord(9.18, np.array([0.01, 0, 0]), np.array([0, 0, 9.81])), r"ImuRecord\.valid must be a bool"),
    (lambda: GpsRecord(1.0, [1.0, 2.0, 3.0], [0.0, 0.0, 0.0]), r"GpsRecord\.valid must be a bool"),
    (lambda: ImuRecord(0.0, True, "yes"), r"ImuRecord\.fresh must be a bool"),
    (lambda: GpsRecord(0.0, True, True, 2), r"GpsRecord\.position_valid must be a bool"),
    (lambda: ImuRecord(0.0, True, True, angular_velocity_body=np.zeros((3, 2))), r"ImuRecord\.angular_velocity_body"),
])
def test_records_name_the_field_a_wrong_value_landed_in(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_records_take_vectors_by_keyword_only_and_name_non_finite_fields():
    with pytest.raises(TypeError):
        ImuRecord(0.0, True, True, [0.01, 0, 0], [0, 0, 9.81])
    imu = ImuRecord(9.18, True, True, angular_velocity_body=[0.01, 0, 0], specific_force_body=[0, 0, 9.81])
    assert imu.angular_velocity_body.tolist() == [0.01, 0.0, 0.0] and imu.specific_force_body[2] == 9.81
    rec = GpsRecord(0.0, True, True, True, True, position_world=[0.0, 0.0, 0.0], velocity_world=[np.nan, 0, 0])
    assert rec.non_finite_fields() == ("velocity_world",)
    assert ImuRecord(np.inf).non_finite_fields() == ("timestamp_s",)


def test_the_default_gravity_is_the_standard_one():
    assert STANDARD_GRAVITY_M_S2 == 9.80665  # CGPM 1901, the project's standard
    assert tuple(EstimatorConfig().gravity_world_m_s2) == (0.0, 0.0, -9.80665)


@pytest.mark.parametrize("cls", FILTERS)
def test_step_integrates_the_intervals_between_sample_timestamps(cls):
    """An irregular 12 s log (665 of 2028 intervals 8 ms, the rest 5 ms) of a constant world acceleration,
    level, from rest at 10 m: the end state is the analytic ``p = p0 + a t^2 / 2``, ``v = a t`` at the last
    stamp (a fixed 5 ms period would cover 10.1 s)."""
    rng = np.random.default_rng(3)
    intervals = np.full(2027, 0.005)
    intervals[rng.choice(2027, 665, replace=False)] = 0.008
    stamps = np.concatenate([[0.0], np.cumsum(intervals)])
    a = np.array([0.4, -0.2, 0.1])
    wz = 0.0
    tiny = 1e-12  # a tight prior and little process noise: the UKF's sigma points stay close to the mean
    cfg = config(sample_period_s=0.005, initial_position_world_m=(0.0, 0.0, 10.0),
                 initial_variances=InitialVariances(tiny, tiny, tiny, tiny, tiny),
                 process_noise=ProcessNoise(tiny, tiny, tiny, tiny))
    f = cls(cfg)
    seen = []
    for t in stamps:
        yaw = wz * t
        c, s = math.cos(yaw), math.sin(yaw)
        Rt = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # world to body
        status = f.step(False, ImuRecord(t, True, True, angular_velocity_body=[0.0, 0.0, wz],
                                         specific_force_body=Rt @ (a + [0.0, 0.0, G])))
        seen.append(status.imu_interval_s)
    t_end = stamps[-1]
    assert t_end > 12.0
    np.testing.assert_allclose(seen[1:], intervals, rtol=0, atol=1e-12)
    tol = 1e-6
    np.testing.assert_allclose(f.nominal_state[0:3], [0.0, 0.0, 10.0] + 0.5 * a * t_end ** 2, atol=tol)
    np.testing.assert_allclose(f.nominal_state[3:6], a * t_end, atol=tol)
    assert f.snapshot().time_s == t_end
    assert not f.status.stationary  # a constant acceleration at 10 m is not a landing


def test_a_stamp_that_does_not_advance_integrates_the_configured_period():
    f = eskf.EskfEstimator(config())
    imu = ImuRecord(1.0, True, True, angular_velocity_body=np.zeros(3), specific_force_body=[0.0, 0.0, G])
    f.step(False, imu)
    assert f.step(False, imu).imu_interval_s == T  # same stamp: the period
    assert f.step(False, dataclasses.replace(imu, timestamp_s=1.0 + 2 * T)).imu_interval_s == T
    assert f.step(False, dataclasses.replace(imu, timestamp_s=1.0 + 5 * T)).imu_interval_s == pytest.approx(3 * T)


def test_fixed_lag_refuses_records_stamped_on_another_clock_or_rebases_them():
    """Fixes stamped 9 s ahead of the IMU clock: before, 175 waited in the queue and were fused 9 s late; now
    every one is refused and counted, nothing waits. With ``clock_offset_s = -9`` they are the undelayed run."""
    def run(offset_stamp, clock_offset_s):
        w = FixedLagEstimator(eskf.EskfEstimator(config(initial_position_world_m=(0.0, 0.0, 10.0))),
                              clock_offset_s=clock_offset_s)
        for k in range(200):
            imu = ImuRecord(k * T, True, True, angular_velocity_body=np.zeros(3), specific_force_body=[0.0, 0.0, G])
            fix = GpsRecord(k * T + offset_stamp, True, True, True, True, position_world=[0.3, 0.0, 10.0],
                            velocity_world=np.zeros(3))
            w.tick(False, imu, gps=fix)
        return w

    late = run(9.0, 0.0)
    st = late.fixed_lag_status
    assert st.pending_count == 0 and st.aiding_refused_clock_count == 200
    assert late.status.accepted_counts[2] == 0
    rebased, plain = run(9.0, -9.0), run(0.0, 0.0)
    assert rebased.fixed_lag_status.aiding_refused_clock_count == 0
    np.testing.assert_allclose(rebased.estimate(), plain.estimate(), atol=1e-12)
