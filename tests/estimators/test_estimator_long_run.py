"""Robustness over long runs: NaN and invalid samples injected into IMU, GPS, mocap and flow streams are rejected and
counted, never fused, and the covariance stays exactly symmetric and positive definite at every tick (10^5 ESKF
ticks and 2 x 10^4 UKF ticks in the slow tier; a short run of both in the fast tier)."""

from __future__ import annotations

import numpy as np
import pytest

from estimators import eskf, ukf
from estimators.config import EstimatorConfig
from estimators.records import NO_FLOW, NO_GPS, NO_MOCAP, GpsRecord, ImuRecord, MocapRecord, OpticalFlowRecord
from estimators.status import Outcome

T = 0.01
NAN3 = np.array([np.nan, 0.0, 0.0])


def stream_tick(k: int, rng: np.random.Generator):
    """Hover with IMU noise; GPS every 5 ticks, flow every 2, mocap every 7; faults on fixed schedules."""
    imu = ImuRecord(k * T, True, True, angular_velocity_body=rng.normal(0, 0.03, 3), specific_force_body=np.array([0.0, 0.0, 9.81]) + rng.normal(0, 0.3, 3))
    gps = mocap = flow = None
    expect = dict(imu_rejected=0, invalid=np.zeros(4, int), rejected=np.zeros(4, int))
    if k % 101 == 3:
        imu = ImuRecord(k * T, True, True, angular_velocity_body=NAN3, specific_force_body=imu.specific_force_body)
        expect["imu_rejected"] = 1
    elif k % 89 == 5:
        imu = ImuRecord(k * T, False, True)
        expect["invalid"][0] = 1
    if k % 7 == 0:
        p = np.array([0.0, 0.0, 1.0]) + rng.normal(0, 0.03, 3)
        if k % 91 == 0:
            p = NAN3
        mocap = MocapRecord(k * T, True, True, position_world=p, attitude=[1.0, 0, 0, 0], position_covariance_world=1e-3 * np.eye(3), attitude_covariance_body=1e-3 * np.eye(3))
    elif k % 5 == 0:
        Sp = 0.25 * np.eye(3)
        valid = True
        if k % 95 == 0:
            Sp = np.full((3, 3), np.nan)
        elif k % 85 == 0:
            valid = False
        p = np.array([0.0, 0.0, 1.0]) + rng.normal(0, 0.5, 3)
        gps = GpsRecord(k * T, valid, True, True, True, position_world=p, velocity_world=rng.normal(0, 0.1, 3), position_covariance_world=Sp, velocity_covariance_world=0.01 * np.eye(3))
    elif k % 2 == 0:
        v = rng.normal(0, 0.1, 2)
        if k % 62 == 0:
            v = np.array([np.inf, 0.0])
        flow = OpticalFlowRecord(k * T, True, True, velocity_body=v, velocity_covariance_body=0.01 * np.eye(2), ground_distance_m=1.0 + rng.normal(0, 0.05), ground_distance_variance_m2=0.0025, integration_time_s=T, quality=1.0)
    return imu, mocap or NO_MOCAP, gps or NO_GPS, flow or NO_FLOW


def long_run(cls, ticks: int, seed: int = 0):
    cfg = EstimatorConfig(sample_period_s=T, gravity_world_m_s2=(0.0, 0.0, -9.81), initial_position_world_m=(0, 0, 1))
    f = cls(cfg)
    rng = np.random.default_rng(seed)
    nan_imu = invalid_imu = 0
    for k in range(ticks):
        imu, mocap, gps, flow = stream_tick(k, rng)
        nan_imu += int(imu.valid and not imu.is_finite())
        invalid_imu += int(not imu.valid)
        s = f.step(False, imu, mocap=mocap, gps=gps, optical_flow=flow)
        P = f.snapshot().covariance
        assert np.array_equal(P, P.T), k
        np.linalg.cholesky(P)  # raises if not positive definite
        if s.correction_outcome not in (Outcome.NOT_ATTEMPTED, Outcome.ACCEPTED):
            assert not (s.mocap_correction_accepted or s.gps_position_correction_accepted
                        or s.optical_flow_correction_accepted)
    assert np.all(np.isfinite(f.nominal_state))
    assert s.rejected_counts[0] == nan_imu and s.invalid_counts[0] == invalid_imu
    assert s.accepted_counts[0] == ticks - 1 - nan_imu - invalid_imu  # tick 0 initialises
    return f, s


@pytest.mark.parametrize("cls", [eskf.EskfEstimator, ukf.UkfEstimator])
def test_short_faulty_run_stays_spd_and_counts_every_fault(cls):
    f, s = long_run(cls, 3000)
    # each fault schedule produced rejections (non-finite mocap, GPS covariance, flow) and invalid GPS samples
    assert s.rejected_counts[1] >= 1 and s.rejected_counts[2] >= 1 and s.rejected_counts[3] >= 1
    assert s.invalid_counts[2] >= 1
    assert s.accepted_counts[1] > 300 and s.accepted_counts[2] > 300
    assert abs(f.nominal_state[2] - 1.0) < 0.1


@pytest.mark.slow
def test_eskf_covariance_spd_through_1e5_steps():
    f, s = long_run(eskf.EskfEstimator, 100_000, seed=1)
    assert s.accepted_counts[1] > 10_000 and s.accepted_counts[2] > 10_000


@pytest.mark.slow
def test_ukf_covariance_spd_through_2e4_steps():
    f, s = long_run(ukf.UkfEstimator, 20_000, seed=2)
    assert s.accepted_counts[1] > 2_000 and s.accepted_counts[2] > 2_000
