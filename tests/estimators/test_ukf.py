"""Manifold UKF: every test of estimation.md §6.7 (Tests/StrapdownUKFTests.mo) with its tolerance, the sigma-point
constants, the vectorised manifold primitives against their single-state forms, and agreement with the ESKF."""

from __future__ import annotations

import math

import numpy as np
import pytest
from truths import axis_angle_quaternion

from estimators import _manifold as M
from estimators import eskf, ukf
from estimators.config import EstimatorConfig, InitialVariances, ProcessNoise, TerrainPlane
from estimators.error_state import inject, local_error, nominal_vector
from estimators.records import GpsRecord, ImuRecord, MocapRecord, OpticalFlowRecord
from estimators.status import Outcome
from geometry import quaternion
from systems import avionics

G_UNIT = np.array([0.0, 0.0, -9.81])
HOVER_F = np.array([0.0, 0.0, 9.81])
PERTURBATION = np.array([0.01, -0.02, 0.03, 0.04, -0.05, 0.06, 0.01, -0.015, 0.02, 0.001, -0.002, 0.003,
                         -0.004, 0.005, -0.006])


def ukf_config(**kw):
    """The §6.7 setup: mission prior variances, generic noise, init at p = {0.1, -0.1, 1.0}, identity."""
    base = dict(sample_period_s=0.01, gravity_world_m_s2=G_UNIT, initial_position_world_m=(0.1, -0.1, 1.0),
                initial_variances=InitialVariances(0.04, 0.01, 0.007615435494667714, 1e-5, 1e-3))
    base.update(kw)
    return EstimatorConfig(**base)


@pytest.fixture
def filt():
    f = ukf.UkfEstimator(ukf_config())
    f.initialize()
    return f


def test_sigma_constants():
    assert ukf.SIGMA_COUNT == 31
    assert ukf.LAMBDA == 0.0
    assert ukf.SIGMA_SCALE == pytest.approx(3.872983346207417, abs=1e-15)
    assert ukf.CENTRAL_MEAN_WEIGHT == 0.0
    assert ukf.SIGMA_WEIGHT == pytest.approx(1 / 30, abs=1e-17)
    assert ukf.CENTRAL_COVARIANCE_WEIGHT == 2.0


def test_sigma_tangents_reconstruct_the_covariance(filt):
    rng = np.random.default_rng(0)
    A = rng.normal(size=(15, 15))
    for P in (filt.covariance, A @ A.T * 0.01 + 1e-3 * np.eye(15)):
        sigma, ok = ukf.sigma_tangents(P)
        assert ok and sigma.shape == (31, 15)
        assert np.array_equal(sigma[0], np.zeros(15))
        assert np.allclose(sigma[1:16], -sigma[16:], atol=0)
        assert np.max(np.abs(ukf.SIGMA_WEIGHT * sigma[1:].T @ sigma[1:] - P)) < 1e-10


def test_negative_pivot_fails(filt):
    P = filt.covariance
    P[0, 0] = -1.0
    _, ok = ukf.sigma_tangents(P)
    assert not ok
    x, P2, ok = ukf.predict(filt.nominal_state, P, np.zeros(3), HOVER_F, G_UNIT, 0.01,
                            eskf.input_noise_covariance(ProcessNoise()))
    assert not ok and np.array_equal(P2, P)
    assert not ukf.sigma_tangents(np.full((15, 15), np.nan))[1]


def test_inject_local_error_round_trip(filt):
    x = filt.nominal_state
    assert np.max(np.abs(local_error(x, inject(x, PERTURBATION)) - PERTURBATION)) < 1e-8
    batch = M.local_error(x, M.inject(x, PERTURBATION[None, :]))[0]
    assert np.max(np.abs(batch - PERTURBATION)) < 1e-8


def test_hover_prediction(filt):
    x0 = filt.nominal_state
    assert filt.predict(ImuRecord(0.0, True, True, angular_velocity_body=np.zeros(3), specific_force_body=HOVER_F))
    x1, P1 = filt.nominal_state, filt.covariance
    assert np.max(np.abs(x1[0:3] - x0[0:3])) < 1e-6
    assert abs(float(x1[6:10] @ x1[6:10]) - 1.0) < 1e-10
    assert np.max(np.abs(P1 - P1.T)) < 1e-10


def test_hover_prediction_needs_the_tangent_mean(filt):
    """A naive world-frame average of the propagated sigma positions sags (review note of §6.7); the manifold mean does not."""
    x0 = filt.nominal_state
    chi, _, _ = ukf.sigma_points(x0, filt.covariance)
    chi = M.predict_nominal(chi, np.zeros(3), HOVER_F, G_UNIT, 0.01)
    naive = ukf.SIGMA_WEIGHT * chi[1:, 0:3].sum(axis=0)
    assert abs(naive[2] - x0[2]) > 1e-6
    assert np.max(np.abs(ukf.manifold_mean(chi)[0:3] - x0[0:3])) < 1e-12


def test_gps_correction(filt):
    x0, P0 = filt.nominal_state, filt.covariance
    rec = GpsRecord(0.0, True, True, True, True, position_world=[0.0, 0.0, 1.0], velocity_world=np.zeros(3), position_covariance_world=0.01 * np.eye(3),
                    velocity_covariance_world=0.0025 * np.eye(3))
    rep = filt.correct(rec, gate=0.0)
    assert rep.outcome == Outcome.ACCEPTED and rep.dimension == 6
    x1, P1 = filt.nominal_state, filt.covariance
    assert abs(x1[0]) < abs(x0[0])
    assert P1[0, 0] < P0[0, 0] and P1[3, 3] < P0[3, 3]
    assert rep.nis >= 0.0
    assert np.all(np.isfinite(P1))


def test_gps_agrees_with_the_eskf_in_the_linear_regime():
    """With identity attitude and a GPS-only update, measurement and state are linear in the tangent: the two filters coincide."""
    cfg = ukf_config()
    e, u = eskf.EskfEstimator(cfg), ukf.UkfEstimator(cfg)
    e.initialize()
    u.initialize()
    rec = GpsRecord(0.0, True, True, True, True, position_world=[0.2, -0.3, 1.1], velocity_world=[0.1, 0.05, 0.0], position_covariance_world=0.01 * np.eye(3),
                    velocity_covariance_world=0.0025 * np.eye(3))
    re, ru = e.correct(rec, gate=0.0), u.correct(rec, gate=0.0)
    assert ru.nis == pytest.approx(re.nis, rel=1e-9)
    assert np.allclose(u.nominal_state, e.nominal_state, atol=1e-9)
    assert np.allclose(u.covariance, e.covariance, atol=1e-10)


def test_mocap_and_flow_corrections_accepted():
    u = ukf.UkfEstimator(ukf_config(initial_velocity_world_m_s=(1.0, 0.0, 0.0)))
    u.initialize()
    q_m = axis_angle_quaternion([0.0, 0.0, 0.05])
    rep = u.correct(MocapRecord(0.0, True, True, position_world=[0.1, -0.1, 1.0], attitude=-q_m, position_covariance_world=1e-3 * np.eye(3), attitude_covariance_body=1e-3 * np.eye(3)),
                    gate=0.0)
    assert rep.accepted and rep.dimension == 6
    yaw = avionics.NAVIGATION_ESTIMATE.unpack(u.estimate()).euler_rpy[2]
    assert 0.0 < yaw < 0.05
    rep = u.correct(OpticalFlowRecord(0.0, True, True, velocity_body=[0.5, 0.0], velocity_covariance_body=0.01 * np.eye(2), ground_distance_m=1.0, ground_distance_variance_m2=0.01, integration_time_s=0.01, quality=1.0),
                    gate=0.0)
    assert rep.accepted and rep.dimension == 3
    assert 0.5 < u.nominal_state[3] < 1.0


def test_unscented_rejection_codes(filt):
    x, P = filt.nominal_state, filt.covariance
    bad_values = GpsRecord(0.0, True, True, True, True, position_world=[np.nan, 0, 1], velocity_world=np.zeros(3), position_covariance_world=np.eye(3), velocity_covariance_world=np.eye(3))
    bad_cov = GpsRecord(0.0, True, True, True, True, position_world=[0, 0, 1], velocity_world=np.zeros(3), position_covariance_world=np.zeros((3, 3)), velocity_covariance_world=np.eye(3))
    far = GpsRecord(0.0, True, True, True, True, position_world=[100.0, 0, 1], velocity_world=np.zeros(3), position_covariance_world=0.01 * np.eye(3), velocity_covariance_world=np.eye(3))
    assert filt.correct(bad_values).outcome == Outcome.REJECTED_COVARIANCE  # the seed UKF has no code 2
    assert filt.correct(bad_cov).outcome == Outcome.REJECTED_COVARIANCE
    rep = filt.correct(far, gate=6.0)
    assert rep.outcome == Outcome.REJECTED_GATE and rep.nis > 36
    assert np.array_equal(filt.nominal_state, x) and np.array_equal(filt.covariance, P)
    broken = filt.snapshot()
    bad_P = P.copy()
    bad_P[0, 0] = -1.0
    filt.restore(broken.with_fields(covariance=bad_P))
    assert filt.correct(far).outcome == Outcome.REJECTED_FACTORIZATION


def test_trust_region_applies_to_the_ukf():
    u = ukf.UkfEstimator(ukf_config(initial_variances=InitialVariances(0.04, 0.01, 0.1, 1e-5, 1e-3)))
    u.initialize()
    q_m = axis_angle_quaternion([0.0, 0.0, 1.0])
    rec = MocapRecord(0.0, True, True, position_world=[0.1, -0.1, 1.0], attitude=q_m, position_covariance_world=1e-2 * np.eye(3), attitude_covariance_body=1e-2 * np.eye(3))
    assert u.correct(rec, gate=0.0).accepted
    angle = np.linalg.norm(quaternion.log(u.nominal_state[6:10]))
    assert angle == pytest.approx(0.15, abs=1e-9)


# --- the vectorised primitives equal their single-state forms --------------------------------------


@pytest.mark.parametrize("scale", [1e-9, 1e-3, 0.05, 0.3, 1.2])
def test_batch_primitives_match_single_state(scale):
    rng = np.random.default_rng(int(scale * 1e9) % 1000)
    x = nominal_vector(rng.normal(size=3), rng.normal(size=3), quaternion.exp(rng.normal(size=3)),
                       0.01 * rng.normal(size=3), 0.1 * rng.normal(size=3))
    D = scale * rng.normal(size=(31, 15))
    D[0] = 0.0
    X = M.inject(x, D)
    single = np.array([inject(x, d) for d in D])
    single[:, 6:10] *= np.sign(np.sum(single[:, 6:10] * X[:, 6:10], axis=1))[:, None]  # inject's q has w >= 0
    assert np.max(np.abs(X - single)) < 1e-13
    assert np.max(np.abs(M.local_error(x, X) - np.array([local_error(x, xi) for xi in X]))) < 1e-12
    w, f, dt = rng.normal(size=3) * scale * 30, np.array([0.3, -0.2, 9.7]), 0.02
    assert np.max(np.abs(M.predict_nominal(X, w, f, G_UNIT, dt)
                         - np.array([eskf.predict_nominal(xi, w, f, G_UNIT, dt) for xi in X]))) < 1e-13
    Z = M.quat_to_matrix(X[:, 6:10])
    assert np.max(np.abs(Z - np.array([quaternion.to_matrix(q) for q in X[:, 6:10]]))) < 1e-15
    assert np.max(np.abs(M.quat_product(X[:, 6:10], X[::-1, 6:10])
                         - np.array([quaternion.product(a, b) for a, b in zip(X[:, 6:10], X[::-1, 6:10])]))) < 1e-15


def test_batch_log_near_pi_and_identity():
    q = np.array([[1.0, 0, 0, 0], [-1.0, 0, 0, 0], [0.0, 1.0, 0, 0], [1e-9, 0, 0, 1.0], [-0.3, 0.5, -0.6, 0.55]])
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    assert np.allclose(M.quat_log(q), np.array([quaternion.log(r) for r in q]), atol=1e-15)
    assert np.allclose(M.quat_exp(np.zeros((2, 3))), [[1, 0, 0, 0]] * 2, atol=0)


def test_sigma_flow_range_guard():
    cfg = ukf_config(terrain_plane=TerrainPlane([1.0, 0.0, 0.0], 3.0))
    u = ukf.UkfEstimator(cfg)
    u.initialize()
    rep = u.correct(OpticalFlowRecord(0.0, True, True, velocity_body=[0.0, 0.0], velocity_covariance_body=np.eye(2), ground_distance_m=1.0, ground_distance_variance_m2=0.01, integration_time_s=0.01, quality=1.0))
    assert rep.outcome == Outcome.REJECTED_COVARIANCE


def test_sigma_measurement_maps():
    x = nominal_vector([1.0, 2.0, 3.0], [0.5, -0.4, 0.1], axis_angle_quaternion([0.1, 0.2, -0.3]))
    chi, _, ok = ukf.sigma_points(x, 0.01 * np.eye(15))
    assert ok
    Z = ukf.optical_flow_sigma_measurements(chi)[0]
    for i in (0, 7, 30):
        assert np.allclose(Z[i], eskf.optical_flow_prediction(chi[i]), atol=1e-14)
    Zm = ukf.mocap_sigma_measurements(chi, x[6:10])
    assert np.allclose(Zm[0], np.r_[x[0:3], 0, 0, 0], atol=1e-15)
    assert np.allclose(Zm[5, 3:], local_error(x, chi[5])[6:9], atol=1e-14)
    assert math.isclose(np.linalg.norm(ukf.gps_sigma_measurements(chi)[0] - x[0:6]), 0.0, abs_tol=1e-15)
