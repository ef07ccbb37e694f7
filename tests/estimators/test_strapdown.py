"""The common interface: configuration and record checks (ValueError naming the field), status layout, and the
per-tick steps of both filters (estimation.md §5.13 and §6.6): seeding, freshness, the ladder, anchors, counters,
NaN and invalid samples rejected and counted, never fused."""

from __future__ import annotations

import numpy as np
import pytest

from estimators import eskf, ukf
from estimators.config import (
    EstimatorConfig,
    InitialVariances,
    MeasurementNoise,
    ProcessNoise,
    RecoveryLadder,
    ResetPolicy,
    TerrainPlane,
    VarianceLimits,
)
from estimators.error_state import innovation_test_ratio
from estimators.records import (
    AIDING,
    AIDING_SENSORS,
    SENSORS,
    GpsRecord,
    ImuRecord,
    MocapRecord,
    OpticalFlowRecord,
    Source,
)
from estimators.status import ESTIMATOR_STATUS, EstimatorStatus, Outcome
from estimators.system import StrapdownEstimatorSystem
from systems import avionics

G = (0.0, 0.0, -9.81)
HOVER = ImuRecord(0.0, True, True, angular_velocity_body=np.zeros(3), specific_force_body=[0.0, 0.0, 9.81])
FILTERS = [eskf.EskfEstimator, ukf.UkfEstimator]
NO_RESET = ResetPolicy(rejection_time_s=1e9, velocity_rejection_time_s=1e9)
"""The ladder tests: no reset to the aiding sensor (estimators.config.ResetPolicy)."""


def cfg(**kw):
    base = dict(sample_period_s=0.01, gravity_world_m_s2=G)
    base.update(kw)
    return EstimatorConfig(**base)


def gps(p=(0.0, 0.0, 0.0), v=(0.0, 0.0, 0.0), fresh=True, valid=True, pos=True, vel=True, Sp=0.25, Sv=0.01, t=0.0):
    return GpsRecord(t, valid, fresh, pos, vel, position_world=p, velocity_world=v, position_covariance_world=Sp * np.eye(3), velocity_covariance_world=Sv * np.eye(3))


def mocap(p=(0.0, 0.0, 0.0), q=(1.0, 0, 0, 0), fresh=True, valid=True, S=1e-3):
    return MocapRecord(0.0, valid, fresh, position_world=p, attitude=q, position_covariance_world=S * np.eye(3), attitude_covariance_body=S * np.eye(3))


def flow(v=(0.0, 0.0), rho=1.0, fresh=True, valid=True):
    return OpticalFlowRecord(0.0, valid, fresh, velocity_body=v, velocity_covariance_body=0.01 * np.eye(2), ground_distance_m=rho, ground_distance_variance_m2=0.0025, integration_time_s=0.01, quality=1.0)


# --- bad input ------------------------------------------------------------------------------


@pytest.mark.parametrize("kwargs, field", [
    (dict(sample_period_s=0.0), "sample_period_s"),
    (dict(sample_period_s=-0.01), "sample_period_s"),
    (dict(sample_period_s=float("nan")), "sample_period_s"),
    (dict(gravity_world_m_s2=(0, 0)), "gravity_world_m_s2"),
    (dict(initial_attitude=(0, 0, 0, 0)), "initial_attitude"),
    (dict(initial_position_world_m=(0, np.nan, 0)), "initial_position_world_m"),
    (dict(innovation_gate=float("inf")), "innovation_gate"),
    (dict(process_noise="loud"), "process_noise"),
])
def test_config_errors_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        EstimatorConfig(**kwargs)


@pytest.mark.parametrize("make, field", [
    (lambda: ProcessNoise(gyroscope_rad2_s=-1e-5), "process_noise.gyroscope_rad2_s"),
    (lambda: ProcessNoise(accelerometer_m2_s3=0.0), "process_noise.accelerometer_m2_s3"),
    (lambda: ProcessNoise(gyroscope_bias_rad2_s3=[[1, 2, 0], [2, 1, 0], [0, 0, 1]]), "process_noise.gyroscope_bias"),
    (lambda: ProcessNoise(accelerometer_bias_m2_s5=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]), "must be symmetric"),
    (lambda: ProcessNoise(gyroscope_rad2_s=np.eye(2)), "process_noise.gyroscope_rad2_s"),
    (lambda: InitialVariances(position_m2=[1, 0, 1]), "initial_variances.position_m2"),
    (lambda: InitialVariances(attitude_rad2=-0.1), "initial_variances.attitude_rad2"),
    (lambda: InitialVariances(velocity_m2_s2=[1, 1]), "initial_variances.velocity_m2_s2"),
    (lambda: VarianceLimits(position_m2=0.0), "variance_limits.position_m2"),
    (lambda: TerrainPlane([0, 0, 2.0]), "terrain_plane.normal_world"),
    (lambda: MeasurementNoise(gps_position_m2=-np.eye(3)), "measurement_noise.gps_position_m2"),
    (lambda: MeasurementNoise(optical_flow_velocity_m2_s2=np.eye(3)), "measurement_noise.optical_flow_velocity"),
    (lambda: MeasurementNoise(optical_flow_range_m2=0.0), "measurement_noise.optical_flow_range_m2"),
    (lambda: RecoveryLadder(covariance_inflate_window_s=0.0), "recovery.covariance_inflate_window_s"),
    (lambda: RecoveryLadder(aiding_divergent_window_s=0.5), "recovery.aiding_divergent_window_s"),
])
def test_covariance_and_period_errors_name_the_field(make, field):
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        make()


@pytest.mark.parametrize("make, field", [
    (lambda: ImuRecord(0.0, True, True, angular_velocity_body=[1.0, 2.0], specific_force_body=[0, 0, 9.8]), "ImuRecord.angular_velocity_body"),
    (lambda: ImuRecord(0.0, True, True, angular_velocity_body=np.zeros(3), specific_force_body=np.zeros(4)), "ImuRecord.specific_force_body"),
    (lambda: ImuRecord([0.0, 1.0], True, True), "ImuRecord.timestamp_s"),
    (lambda: GpsRecord(position_covariance_world=np.eye(2)), "GpsRecord.position_covariance_world"),
    (lambda: MocapRecord(attitude=[1, 0, 0]), "MocapRecord.attitude"),
    (lambda: OpticalFlowRecord(velocity_body=[1.0, 2.0, 3.0]), "OpticalFlowRecord.velocity_body"),
    (lambda: OpticalFlowRecord(velocity_covariance_body=np.eye(3)), "OpticalFlowRecord.velocity_covariance"),
    (lambda: ImuRecord.from_sample(np.zeros(avionics.IMU_SAMPLE.size + 1), True), "imu_sample"),
    (lambda: GpsRecord.from_sample(np.zeros(5), True), "gps_sample"),
])
def test_record_size_errors_name_the_field(make, field):
    with pytest.raises(ValueError, match=field):
        make()


def test_estimator_rejects_a_non_config():
    with pytest.raises(ValueError, match="config"):
        eskf.EskfEstimator({"sample_period_s": 0.01})
    with pytest.raises(ValueError, match="dt"):
        eskf.EskfEstimator(cfg()).predict(HOVER, dt=0.0)


def test_record_values_are_not_checked_and_matrices_accept_row_major():
    r = GpsRecord(0.0, True, True, True, True, position_world=[np.nan, 0, 0], velocity_world=[0, 0, 0], position_covariance_world=np.arange(9.0), velocity_covariance_world=np.eye(3).ravel())
    assert r.position_covariance_world.shape == (3, 3) and r.position_covariance_world[0, 1] == 1.0
    with pytest.raises(ValueError):
        r.position_world[0] = 1.0  # read-only


def test_records_from_avionics_samples():
    v = avionics.GPS_SAMPLE.pack(
        timestamp_s=1.5, valid=1.0, sequence=7, position_valid=1.0, velocity_valid=0.0, geodetic=[40, -86, 180],
        position_world=[1, 2, 3], velocity_world=[4, 5, 6], position_covariance_world=np.eye(3).ravel() * 0.25,
        velocity_covariance_world=np.eye(3).ravel() * 0.01)
    r = GpsRecord.from_sample(v, fresh=True)
    assert (r.timestamp_s, r.valid, r.fresh, r.position_valid, r.velocity_valid) == (1.5, True, True, True, False)
    assert np.array_equal(r.position_world, [1, 2, 3]) and r.position_covariance_world[1, 1] == 0.25
    f = avionics.OPTICAL_FLOW_SAMPLE.pack(
        timestamp_s=0.1, valid=1.0, sequence=1, flow_rate=[0.1, 0.2], velocity_body=[0.3, 0.4],
        velocity_covariance_body=[0.01, 0, 0, 0.02], ground_distance_m=2.0, ground_distance_variance_m2=0.0025,
        integration_time_s=0.01, quality=1.0)
    rf = OpticalFlowRecord.from_sample(f, fresh=False)
    assert rf.velocity_covariance_body[1, 1] == 0.02 and rf.ground_distance_m == 2.0 and not rf.fresh


def test_status_vector_round_trip():
    s = EstimatorStatus(initialized=True, correction_outcome=3, correction_source=2, correction_dimension=6,
                        normalized_innovation_squared=40.5, anchor_source=2, accepted_counts=(5, 0, 3, 0),
                        rejected_counts=(0, 0, 1, 0), invalid_counts=(1, 2, 3, 4),
                        innovation_test_ratios=(0.0, 1.125, 0.0), rejection_elapsed_s=0.02)
    v = s.to_vector()
    assert v.shape == (ESTIMATOR_STATUS.size,)
    assert EstimatorStatus.from_vector(v) == s
    assert ESTIMATOR_STATUS.unpack(v).innovation_test_ratios[1] == 1.125


# --- ESKF step -------------------------------------------------------------------------------


def test_eskf_initialisation_tick_seeds_from_gps_and_does_not_correct():
    f = eskf.EskfEstimator(cfg(initial_position_world_m=(0.08, -0.06, 0.04)))
    s = f.step(False, HOVER, gps=gps(p=(1.0, 2.0, 3.0)))
    assert s.initialized and not s.prediction_accepted
    assert s.correction_source == 0 and s.correction_outcome == 0
    assert np.array_equal(f.nominal_state[0:3], [1, 2, 3])
    assert s.anchor_source == Source.GPS
    assert np.array_equal(f.covariance, np.diag(f.config.initial_variances.diagonal()))
    s = f.step(False, HOVER, gps=gps(p=(1.0, 2.0, 3.0)))
    assert s.prediction_accepted and s.gps_position_correction_accepted and s.gps_velocity_correction_accepted


def test_eskf_seeds_from_mocap_position_and_attitude_and_falls_back_to_parameters():
    q = np.array([0.9, 0.1, -0.2, 0.3])
    f = eskf.EskfEstimator(cfg())
    f.step(False, HOVER, mocap=mocap(p=(4, 5, 6), q=q, fresh=False), gps=gps(p=(1, 2, 3)))
    assert np.array_equal(f.nominal_state[0:3], [4, 5, 6])
    assert np.allclose(f.nominal_state[6:10], q / np.linalg.norm(q))
    f = eskf.EskfEstimator(cfg(initial_position_world_m=(7, 8, 9)))
    f.step(False, HOVER, mocap=mocap(q=(0, 0, 0, 1e-5)), gps=gps(p=(1, 2, np.nan)))
    assert np.array_equal(f.nominal_state[0:3], [7, 8, 9])


def test_eskf_fuses_a_sample_only_when_fresh():
    f = eskf.EskfEstimator(cfg())
    f.step(False, HOVER)
    s = f.step(False, HOVER, gps=gps(p=(0.1, 0, 0), fresh=True))
    assert s.correction_source == Source.GPS and s.accepted_counts[2] == 1
    x = f.nominal_state
    stale = ImuRecord(0.0, True, False, angular_velocity_body=np.zeros(3), specific_force_body=[0, 0, 9.81])
    s = f.step(False, stale, gps=gps(p=(0.1, 0, 0), fresh=False))
    assert s.correction_source == 0 and not s.prediction_accepted
    assert np.array_equal(f.nominal_state, x)  # valid, finite, not fresh: state and covariance held


def test_eskf_gps_fallbacks():
    f = eskf.EskfEstimator(cfg())
    f.step(False, HOVER)
    s = f.step(False, HOVER, gps=gps(vel=False))
    assert s.correction_dimension == 3 and s.gps_position_correction_accepted and not s.gps_velocity_correction_accepted
    s = f.step(False, HOVER, gps=gps(pos=False))
    assert s.correction_dimension == 3 and s.gps_velocity_correction_accepted and not s.gps_position_correction_accepted
    s = f.step(False, HOVER, gps=gps(pos=False, vel=False), optical_flow=flow())
    assert s.correction_source == Source.OPTICAL_FLOW  # a GPS with neither part falls through


def test_eskf_priority_mocap_before_gps_before_flow():
    f = eskf.EskfEstimator(cfg())
    f.step(False, HOVER)
    assert f.step(False, HOVER, mocap=mocap(), gps=gps(), optical_flow=flow()).correction_source == Source.MOCAP
    s = f.step(False, HOVER, mocap=mocap(valid=False), gps=gps(), optical_flow=flow())
    assert s.correction_source == Source.GPS
    s = f.step(False, HOVER, mocap=mocap(valid=False), gps=gps(valid=False), optical_flow=flow())
    assert s.correction_source == Source.OPTICAL_FLOW


@pytest.mark.parametrize("cls", FILTERS)
def test_nan_and_invalid_samples_are_rejected_counted_and_never_fused(cls):
    f = cls(cfg())
    f.step(False, HOVER)
    f.step(False, HOVER)
    before = f.snapshot()
    f.predict(HOVER)  # what coasting on the held (last finite) sample over one period gives
    x, P = f.nominal_state, f.covariance
    f.restore(before)
    nan_imu = ImuRecord(0.02, True, True, angular_velocity_body=[np.nan, 0, 0], specific_force_body=[0, 0, 9.81])
    s = f.step(False, nan_imu, gps=gps(p=(np.nan, 0, 0)))
    code = Outcome.REJECTED_NON_FINITE if cls is eskf.EskfEstimator else Outcome.REJECTED_COVARIANCE
    assert s.correction_outcome == code and s.correction_source == Source.GPS
    assert s.imu_payload_held and not s.prediction_accepted
    assert s.rejected_counts == (1, 0, 1, 0)
    # the NaN sample is not fused: the filter coasts over its interval on the held payload, and its
    # covariance grows by that prediction
    assert s.imu_interval_s == 0.01
    np.testing.assert_array_equal(f.nominal_state, x)
    np.testing.assert_array_equal(f.covariance, P)
    assert f.covariance[0, 0] > before.covariance[0, 0]
    est = avionics.NAVIGATION_ESTIMATE.unpack(f.estimate())
    assert est.valid == 1.0 and np.all(np.isfinite(f.estimate()))
    assert est.timestamp_s == 0.0  # the held (last finite) IMU payload
    s = f.step(False, HOVER, mocap=mocap(p=(np.inf, 0, 0)), gps=gps(Sp=np.nan))
    assert s.correction_source == Source.MOCAP and not s.mocap_correction_accepted
    s = f.step(False, HOVER, gps=gps(Sp=np.nan))
    assert s.correction_outcome == Outcome.REJECTED_COVARIANCE
    s = f.step(False, ImuRecord(0.0, False, True), mocap=mocap(valid=False), gps=gps(valid=False),
               optical_flow=flow(valid=False))
    assert s.invalid_counts == (1, 1, 1, 1) and s.correction_source == 0
    assert s.rejected_counts == (1, 1, 2, 0)
    assert s.gps_consecutive_rejections == 2 and s.mocap_consecutive_rejections == 1
    assert np.all(np.isfinite(f.covariance)) and np.array_equal(f.covariance, f.covariance.T)
    np.linalg.cholesky(f.covariance)


def test_eskf_recovery_ladder_inflates_then_declares_divergence():
    T = 0.01
    f = eskf.EskfEstimator(cfg(sample_period_s=T, reset=NO_RESET))
    f.step(False, HOVER)
    far = gps(p=(1e3, 0, 0), v=(1e3, 0, 0), Sp=1e-4, Sv=1e-4)  # always gated out
    stages, elapsed = [], []
    for _ in range(600):
        s = f.step(False, HOVER, gps=far)
        stages.append(s.recovery_stage)
        elapsed.append(s.rejection_elapsed_s)
        assert s.correction_outcome == Outcome.REJECTED_GATE
    stages = np.array(stages)
    first1, first2 = np.argmax(stages == 1), np.argmax(stages == 2)
    # the first tick latches the anchor (clock cleared); then E grows by T per rejection and the ladder
    # reads the previous tick's E: stage 1 from E >= 1 s, stage 2 from E >= 5 s
    assert elapsed[0] == 0.0
    assert elapsed[first1 - 1] >= 1.0 > elapsed[first1 - 2] and first1 in (101, 102)
    assert elapsed[first2 - 1] >= 5.0 > elapsed[first2 - 2] and np.all(stages[first2:] == 2)
    assert np.all(stages[first1:first2] == 1) and np.all(stages[:first1] == 0)
    assert s.consecutive_rejected_corrections == 599 and s.anchor_source == Source.GPS
    # the position/velocity variances were inflated towards their limits, attitude and biases were not
    assert f.covariance[0, 0] > 100.0 and f.covariance[0, 0] <= 1e4 * (1 + 1e-12)
    assert f.covariance[6, 6] < 1.0
    # an accepted anchor correction clears the clock
    s = f.step(False, HOVER, gps=gps(p=(0, 0, 0)))
    assert s.gps_position_correction_accepted
    s = f.step(False, HOVER)
    assert s.recovery_stage == 0 and s.rejection_elapsed_s == pytest.approx(T)


def test_eskf_stage_one_is_exclusive_to_the_present_anchor():
    f = eskf.EskfEstimator(cfg(reset=NO_RESET))
    f.step(False, HOVER)
    far = gps(p=(1e3, 0, 0), v=(1e3, 0, 0), Sp=1e-4, Sv=1e-4)
    for _ in range(150):
        s = f.step(False, HOVER, gps=far)
    assert s.recovery_stage == 1
    held = gps(p=(1e3, 0, 0), v=(1e3, 0, 0), Sp=1e-4, Sv=1e-4, fresh=False)
    s = f.step(False, HOVER, gps=held, optical_flow=flow())
    # GPS is the anchor present (seen within 0.5 s, and it outranks flow): the new flow sample is not allowed
    assert s.recovery_stage == 1 and s.correction_source == 0
    s = f.step(False, HOVER, mocap=mocap(), gps=far)
    # a new mocap sample makes mocap the anchor present this tick, so it is allowed (and outranks GPS)
    assert s.correction_source == Source.MOCAP and s.anchor_source == Source.MOCAP
    g = eskf.EskfEstimator(cfg())
    g.step(False, HOVER)
    g.step(False, HOVER, gps=gps())
    assert g.step(False, HOVER, gps=gps(fresh=False), optical_flow=flow()).correction_source == Source.OPTICAL_FLOW


def test_eskf_anchor_latch_and_frozen_clock():
    f = eskf.EskfEstimator(cfg())
    f.step(False, HOVER)
    s = f.step(False, HOVER, gps=gps(p=(1e3, 0, 0), v=(1e3, 0, 0), Sp=1e-4, Sv=1e-4))
    assert s.rejection_elapsed_s == 0.0 and s.anchor_source == Source.GPS  # the anchor changed: cleared
    s = f.step(False, HOVER, gps=gps(p=(1e3, 0, 0), v=(1e3, 0, 0), Sp=1e-4, Sv=1e-4))
    assert s.rejection_elapsed_s == pytest.approx(0.01) and s.consecutive_rejected_corrections == 1
    for _ in range(49):  # stale timer <= 0.5 s: the anchor is still present, the clock runs
        s = f.step(False, HOVER)
    e = s.rejection_elapsed_s
    assert e == pytest.approx(0.5)
    s = f.step(False, HOVER)  # still present: 0.5 s since the last sample
    e = s.rejection_elapsed_s
    for _ in range(100):  # no anchor present: the clock is frozen, the latched anchor stays
        s = f.step(False, HOVER)
    assert s.anchor_source == Source.GPS and s.rejection_elapsed_s == e
    s = f.step(False, HOVER, optical_flow=flow())
    assert s.anchor_source == Source.OPTICAL_FLOW and s.rejection_elapsed_s == 0.0  # anchor changed


def test_eskf_reset_reinitialises_and_clears_counters():
    f = eskf.EskfEstimator(cfg())
    f.step(False, HOVER)
    f.step(False, HOVER, gps=gps(p=(1e3, 0, 0), v=(1e3, 0, 0), Sp=1e-4, Sv=1e-4))
    s = f.step(True, HOVER, gps=gps(p=(5, 5, 5), fresh=False))
    assert not s.prediction_accepted and s.gps_consecutive_rejections == 0
    assert np.array_equal(f.nominal_state[0:3], [5, 5, 5])


def test_eskf_variance_limits_hold_every_tick():
    f = eskf.EskfEstimator(cfg(variance_limits=VarianceLimits(position_m2=2.0)))
    f.step(False, HOVER)
    for _ in range(3000):
        f.step(False, ImuRecord(0.0, True, True, angular_velocity_body=[np.nan, 0, 0], specific_force_body=[0, 0, 9.81]))
    assert np.all(np.diag(f.covariance)[0:3] <= 2.0 * (1 + 1e-12))


# --- UKF step -----------------------------------------------------------------------------------


def test_ukf_initialises_from_parameters_and_corrects_on_that_tick():
    u = ukf.UkfEstimator(cfg(initial_position_world_m=(0.08, -0.06, 0.04)))
    s = u.step(False, HOVER, gps=gps(p=(1.0, 2.0, 3.0), Sp=0.01))
    assert s.initialized and not s.prediction_accepted
    assert s.correction_source == Source.GPS and s.gps_position_correction_accepted
    assert s.gps_velocity_correction_accepted and s.anchor_source == Source.GPS
    assert 0.08 < u.nominal_state[0] < 1.0  # corrected from the parameter, not seeded from the fix


def test_ukf_gps_is_joint_only_and_counters_survive_reset():
    u = ukf.UkfEstimator(cfg())
    u.step(False, HOVER)
    s = u.step(False, HOVER, gps=gps(vel=False), optical_flow=flow())
    assert s.correction_source == Source.OPTICAL_FLOW  # no position-only fallback
    s = u.step(False, HOVER, gps=gps(p=(1e3, 0, 0), Sp=1e-4))
    assert s.gps_consecutive_rejections == 1 and s.consecutive_rejected_corrections == 1
    assert s.rejection_elapsed_s == pytest.approx(0.01) and s.recovery_stage == 0
    s = u.step(True, HOVER)
    assert s.gps_consecutive_rejections == 1 and s.anchor_source == 0
    assert u.correct(gps(vel=False)).dimension == 3  # the bare operation can still do a partial update


def test_interface_snapshot_restore_is_exact():
    for cls in FILTERS:
        f = cls(cfg())
        f.step(False, HOVER)
        snap = f.snapshot()
        f.step(False, HOVER, gps=gps(p=(0.3, 0, 0)))
        after = (f.nominal_state, f.covariance, f.status)
        f.restore(snap)
        assert f.snapshot() is snap
        f.step(False, HOVER, gps=gps(p=(0.3, 0, 0)))
        assert np.array_equal(f.nominal_state, after[0]) and np.array_equal(f.covariance, after[1])
        assert f.status == after[2]
        with pytest.raises(ValueError, match="snapshot"):
            f.restore({"nominal": 0})


def test_measurement_noise_override_replaces_the_sample_covariance():
    base = eskf.EskfEstimator(cfg())
    over = eskf.EskfEstimator(cfg(measurement_noise=MeasurementNoise(gps_position_m2=0.01)))
    for f in (base, over):
        f.initialize()
    rec = gps(p=(1.0, 0, 0), vel=False, Sp=np.nan)
    assert base.correct(rec).outcome == Outcome.REJECTED_COVARIANCE
    rep = over.correct(rec)
    assert rep.accepted and over.nominal_state[0] > 0.9


def test_test_ratio_definition():
    f = eskf.EskfEstimator(cfg())
    f.step(False, HOVER)
    s = f.step(False, HOVER, gps=gps(p=(1.0, 0, 0), vel=False))
    assert s.innovation_test_ratios[1] == pytest.approx(s.normalized_innovation_squared / (6.0 * 3))
    assert innovation_test_ratio(4.0, 2, 0.0) == 2.0


# --- the aiding-sensor table ---------------------------------------------------------------------------


def test_aiding_table_drives_records_status_and_ports():
    assert AIDING == ("mocap", "gps", "optical_flow") and SENSORS == ("imu",) + AIDING
    assert [int(s.source) for s in AIDING_SENSORS] == [1, 2, 3]
    names = [f.name for f in ESTIMATOR_STATUS.fields]
    for s in AIDING_SENSORS:
        assert f"{s.name}_consecutive_rejections" in names
        assert all(flag in names for flag, _ in s.flags)
        assert isinstance(s.invalid, s.record) and not s.invalid.valid and not s.invalid.fresh
    system = StrapdownEstimatorSystem(eskf.EskfEstimator(cfg()))
    ports = [system.get_input_port(i).get_name() for i in range(system.num_input_ports())]
    assert ports == ["imu_sample"] + [s.layout.name for s in AIDING_SENSORS] + ["reset"]
    assert system.gps_sample_port.get_name() == "gps_sample"


@pytest.mark.parametrize("filt", FILTERS)
def test_tick_takes_aiding_records_by_name(filt):
    f = filt(cfg())
    with pytest.raises(ValueError, match=r"aiding records are named \['mocap', 'gps', 'optical_flow'\], got 'flow'"):
        f.step(False, HOVER, flow=flow())
    with pytest.raises(ValueError, match="gps must be a GpsRecord, got OpticalFlowRecord"):
        f.step(False, HOVER, gps=flow())
    with pytest.raises(ValueError, match="mode of a gps correction must be one of"):
        f.correct(gps(), mode="pose")
