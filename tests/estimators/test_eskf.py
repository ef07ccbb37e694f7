"""ESKF pure functions and estimator: every test of estimation.md §5.14 (Tests/StrapdownESKFTests.mo and
Tests/OpticalFlowPlaneTests.mo) with its tolerance, plus finite-difference checks of every measurement Jacobian."""

from __future__ import annotations

import math

import numpy as np
import pytest
from truths import axis_angle_quaternion, central_difference, quat_to_matrix, rodrigues, skew

from estimators import eskf
from estimators.config import EstimatorConfig, InitialVariances, ProcessNoise, TerrainPlane
from estimators.error_state import inject, local_error, nominal_vector, range_to_plane
from estimators.records import GpsRecord, ImuRecord, MocapRecord, OpticalFlowRecord
from estimators.status import Outcome
from geometry import quaternion, se23
from systems import avionics

TOL = 1e-8
G_UNIT = np.array([0.0, 0.0, -9.81])
HOVER_F = np.array([0.0, 0.0, 9.81])


def unit_config():
    """The §5.14 setup: variances {pos 1.0, vel 0.5, att 0.1, gyro bias 0.01, accel bias 0.02}, generic noise."""
    return EstimatorConfig(
        sample_period_s=0.01, gravity_world_m_s2=G_UNIT,
        initial_variances=InitialVariances(1.0, 0.5, 0.1, 0.01, 0.02),
    )


@pytest.fixture
def filt():
    f = eskf.EskfEstimator(unit_config())
    f.initialize()
    return f


def hover(f, steps=1):
    for _ in range(steps):
        assert f.predict(ImuRecord(0.0, True, True, angular_velocity_body=np.zeros(3), specific_force_body=HOVER_F))


FD_NOMINAL = nominal_vector([1.0, -2.0, 0.5], [0.4, -0.2, 0.1], axis_angle_quaternion([0.2, -0.1, 0.3]),
                            [0.01, -0.02, 0.03], [0.1, -0.05, 0.02])
FD_OMEGA = np.array([0.5, -0.2, 0.4])
FD_FORCE = np.array([1.0, 0.3, 9.0])


# --- prediction ------------------------------------------------------------------------------


def test_hover_keeps_position_and_velocity(filt):
    hover(filt, 100)
    x = filt.nominal_state
    assert np.max(np.abs(x[0:6])) < TOL
    assert np.allclose(x[6:10], [1, 0, 0, 0], atol=TOL)


def test_transition_entries_at_hover():
    A = eskf.continuous_transition(np.zeros(3), HOVER_F)
    Phi = eskf.discrete_transition(A, 0.01)
    assert Phi[0, 3] == pytest.approx(0.01, abs=1e-6)     # Phi[1,4] (1-based)
    assert Phi[3, 7] == pytest.approx(0.0981, abs=1e-6)   # Phi[4,8]


def test_transition_matches_finite_differences_of_the_nominal_map():
    dt = 1e-3
    x1 = eskf.predict_nominal(FD_NOMINAL, FD_OMEGA, FD_FORCE, G_UNIT, dt)

    def propagated_error(e):
        return local_error(x1, eskf.predict_nominal(inject(FD_NOMINAL, e), FD_OMEGA, FD_FORCE, G_UNIT, dt))

    J = central_difference(propagated_error, np.zeros(15), h=1e-6)
    A = eskf.continuous_transition(FD_OMEGA - FD_NOMINAL[10:13], FD_FORCE - FD_NOMINAL[13:16])
    assert np.max(np.abs(J - eskf.discrete_transition(A, dt))) < 2e-5


def test_nominal_map_is_the_held_input_formula():
    """p, v, q of estimation.md §5.4 written out independently (closed-form coefficients at a large angle)."""
    dt = 0.3
    x = FD_NOMINAL
    w = (FD_OMEGA - x[10:13]) * 4.0
    f = FD_FORCE - x[13:16]
    x1 = eskf.predict_nominal(x, w + x[10:13], FD_FORCE, G_UNIT, dt)
    th = np.linalg.norm(w * dt)
    C1 = (1 - math.cos(th)) / th**2
    C2 = (th - math.sin(th)) / th**3
    C3 = (th**2 / 2 + math.cos(th) - 1) / th**4
    W = skew(w * dt)
    R0 = quat_to_matrix(x[6:10])
    v1 = x[3:6] + G_UNIT * dt + R0 @ (np.eye(3) + C1 * W + C2 * W @ W) @ f * dt
    p1 = x[0:3] + x[3:6] * dt + 0.5 * G_UNIT * dt**2 + R0 @ (0.5 * np.eye(3) + C2 * W + C3 * W @ W) @ f * dt**2
    assert np.allclose(x1[0:3], p1, atol=1e-12)
    assert np.allclose(x1[3:6], v1, atol=1e-12)
    assert np.allclose(quat_to_matrix(x1[6:10]), R0 @ rodrigues(w * dt), atol=1e-12)
    assert np.array_equal(x1[10:16], x[10:16])


def test_noise_input_matrix_exact():
    G = np.zeros((15, 12))
    G[3:6, 3:6] = -np.eye(3)
    G[6:9, 0:3] = -np.eye(3)
    G[9:12, 6:9] = np.eye(3)
    G[12:15, 9:12] = np.eye(3)
    assert np.array_equal(eskf.noise_input_matrix(), G)


def test_process_noise_matrix_block_order():
    pn = ProcessNoise()
    Q = eskf.process_noise_matrix(pn)
    assert np.array_equal(np.diag(Q), np.repeat([1e-5, 1e-3, 1e-8, 1e-6], 3))
    assert np.count_nonzero(Q - np.diag(np.diag(Q))) == 0


def test_process_covariance_with_zero_transition_is_dt_gqg():
    dt = 0.01
    GQG = eskf.input_noise_covariance(ProcessNoise())
    G, Qc = eskf.noise_input_matrix(), ProcessNoise().matrix()
    assert np.allclose(GQG, G @ Qc @ G.T, atol=0, rtol=0)
    Qd = eskf.discrete_process_covariance(np.zeros((15, 15)), GQG, dt)
    assert np.max(np.abs(Qd - dt * GQG)) < 1e-20


def test_process_covariance_is_simpsons_rule():
    dt = 0.05
    A = eskf.continuous_transition(FD_OMEGA, FD_FORCE)
    GQG = eskf.input_noise_covariance(ProcessNoise())
    Ph, P1 = eskf.discrete_transition(A, dt / 2), eskf.discrete_transition(A, dt)
    expected = dt / 6 * (GQG + 4 * Ph @ GQG @ Ph.T + P1 @ GQG @ P1.T)
    Qd = eskf.discrete_process_covariance(A, GQG, dt)
    assert np.allclose(Qd, 0.5 * (expected + expected.T), rtol=1e-13, atol=1e-22)
    assert np.array_equal(Qd, Qd.T)


def test_predict_covariance_is_phi_p_phi_plus_qd(filt):
    P0 = filt.covariance
    x0 = filt.nominal_state
    GQG = eskf.input_noise_covariance(ProcessNoise())
    x1, P1 = eskf.predict(x0, P0, FD_OMEGA, FD_FORCE, G_UNIT, 0.01, GQG)
    A = eskf.continuous_transition(FD_OMEGA - x0[10:13], FD_FORCE - x0[13:16])
    Phi = eskf.discrete_transition(A, 0.01)
    expected = Phi @ P0 @ Phi.T + eskf.discrete_process_covariance(A, GQG, 0.01)
    assert np.allclose(P1, expected, rtol=1e-14, atol=1e-16)
    assert np.array_equal(P1, P1.T)


# --- reset, trust region -------------------------------------------------------------------------

DELTA = np.array([0.08, -0.04, 0.03, -0.02, 0.05, 0.01, 0.12, -0.07, 0.09])


def test_right_jacobian_matches_finite_differences():
    X = se23.exp(DELTA)
    Xinv = se23.inverse(X)
    J = central_difference(lambda e: se23.log(Xinv @ se23.exp(DELTA + e)), np.zeros(9), h=1e-6)
    assert np.max(np.abs(J - eskf.reset_jacobian(np.concatenate([DELTA, np.zeros(6)])))) < 2e-6


def test_blockwise_reset_equals_dense_product():
    P = np.diag(unit_config().initial_variances.diagonal())
    P[0, 9] = P[9, 0] = 0.004
    J9 = eskf.reset_jacobian(DELTA)
    J = np.eye(15)
    J[:9, :9] = J9
    dense = J @ P @ J.T
    assert np.allclose(eskf.conjugate_reset(J9, P), 0.5 * (dense + dense.T), atol=1e-15)


def test_attitude_trust_region_scales_the_gain_rows(filt):
    x, P = filt.nominal_state, filt.covariance
    r = np.array([0.0, 0.0, 1.0])
    H = np.zeros((3, 15))
    H[:, 6:9] = np.eye(3)
    R = 0.01 * np.eye(3)
    res = eskf.correct_linear(x, P, r, H, R)
    assert res.outcome == Outcome.ACCEPTED
    # the unscaled correction would be 0.1 / 0.11 = 0.909 rad
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    assert np.linalg.norm((K @ r)[6:9]) == pytest.approx(0.1 / 0.11, rel=1e-12)
    K[6:9] *= 0.15 / np.linalg.norm((K @ r)[6:9])
    delta = K @ r
    assert np.linalg.norm(delta[6:9]) == pytest.approx(0.15, abs=1e-12)
    F = np.eye(15) - K @ H
    Pj = F @ P @ F.T + K @ R @ K.T
    J = np.eye(15)
    J[:9, :9] = se23.right_jacobian(delta[:9])
    assert np.allclose(res.nominal, inject(x, delta), atol=TOL)
    assert np.allclose(res.covariance, J @ Pj @ J.T, atol=TOL)


# --- corrections -------------------------------------------------------------------------------


def gps(p=(1.0, 0.0, 0.0), v=(0.5, 0.0, 0.0), Sp=0.01, Sv=0.02, pos=True, vel=True):
    return GpsRecord(0.0, True, True, pos, vel, position_world=p, velocity_world=v, position_covariance_world=Sp * np.eye(3), velocity_covariance_world=Sv * np.eye(3))


def test_gps_position_then_velocity_accepted(filt):
    hover(filt)
    rep = filt.correct(gps(), gate=0.0, mode="position")
    assert rep.outcome == Outcome.ACCEPTED and rep.dimension == 3
    assert 0.0 < filt.nominal_state[0] < 1.0
    rep = filt.correct(gps(), gate=0.0, mode="velocity")
    assert rep.outcome == Outcome.ACCEPTED
    assert 0.0 < filt.nominal_state[0] < 1.0
    assert 0.0 < filt.nominal_state[3] < 0.5


def test_gps_joint_default_and_nis(filt):
    hover(filt)
    P = filt.covariance
    rep = filt.correct(gps(), gate=0.0)
    assert rep.dimension == 6 and rep.accepted
    S = P[:6, :6] + np.diag([0.01] * 3 + [0.02] * 3)
    r = np.array([1.0, 0, 0, 0.5, 0, 0])
    assert rep.nis == pytest.approx(r @ np.linalg.solve(S, r), rel=1e-12)


def test_mocap_accepted_and_published_attitude(filt):
    q_m = axis_angle_quaternion([0.0, 0.0, 0.1])
    rec = MocapRecord(0.0, True, True, position_world=np.zeros(3), attitude=q_m, position_covariance_world=0.001 * np.eye(3), attitude_covariance_body=0.001 * np.eye(3))
    assert filt.correct(rec, gate=0.0).outcome == Outcome.ACCEPTED
    est = filt.estimate()
    u = avionics.NAVIGATION_ESTIMATE.unpack(est)
    assert u.euler_rpy[2] == pytest.approx(0.1, abs=1e-2)
    assert np.allclose(u.rotation_world_body.reshape(3, 3), quat_to_matrix(u.attitude), atol=1e-8)
    assert np.allclose(u.rotation_world_body.reshape(3, 3), quat_to_matrix(filt.nominal_state[6:10]), atol=1e-8)


def test_mocap_sign_flipped_quaternion_gives_the_same_residual():
    x = FD_NOMINAL
    q = axis_angle_quaternion([0.05, -0.02, 0.3])
    r1 = eskf.mocap_residual(x, [1, 2, 3], q)
    r2 = eskf.mocap_residual(x, [1, 2, 3], -q)
    assert np.allclose(r1, r2, atol=1e-15)
    assert np.allclose(eskf.mocap_residual(x, x[0:3], x[6:10]), 0.0, atol=1e-15)
    assert np.allclose(eskf.mocap_residual(x, x[0:3], -x[6:10]), 0.0, atol=1e-15)


def flow_record(v=(0.5, 0.0), rho=1.0):
    return OpticalFlowRecord(0.0, True, True, velocity_body=v, velocity_covariance_body=0.01 * np.eye(2), ground_distance_m=rho, ground_distance_variance_m2=0.01, integration_time_s=0.01, quality=1.0)


def test_optical_flow_seed_correction():
    f = eskf.EskfEstimator(EstimatorConfig(
        sample_period_s=0.01, gravity_world_m_s2=G_UNIT, initial_velocity_world_m_s=(1.0, 0.0, 0.0),
        initial_variances=InitialVariances(1.0, 0.5, 0.1, 0.01, 0.02)))
    f.initialize()
    rep = f.correct(flow_record(), gate=0.0)
    assert rep.outcome == Outcome.ACCEPTED and rep.dimension == 3
    assert 0.5 < f.nominal_state[3] < 1.0


def test_disabled_gate_accepts_every_correction(filt):
    hover(filt)
    rec_m = MocapRecord(0.0, True, True, position_world=[30.0, 0, 0], attitude=[1, 0, 0, 0], position_covariance_world=1e-4 * np.eye(3), attitude_covariance_body=1e-4 * np.eye(3))
    for rec in (gps(p=(50.0, 0, 0)), rec_m, flow_record(v=(40.0, 0.0))):
        assert filt.correct(rec, gate=0.0).outcome == Outcome.ACCEPTED
    rep = filt.correct(gps(p=(500.0, 0, 0)), gate=6.0)
    assert rep.outcome == Outcome.REJECTED_GATE and rep.nis > 36


def test_gate_threshold_is_per_dof():
    P = np.eye(15)
    x = nominal_vector(np.zeros(3), np.zeros(3), [1, 0, 0, 0])
    H = eskf.gps_position_jacobian()
    R = np.eye(3)  # S = 2 I, NIS = |r|^2 / 2
    for nis, ok in ((17.99, True), (18.01, False)):
        r = np.array([math.sqrt(2 * nis), 0, 0])
        res = eskf.correct_linear(x, P, r, H, R, innovation_gate=6.0)
        assert (res.outcome == Outcome.ACCEPTED) is ok
        assert res.nis == pytest.approx(nis, rel=1e-12)


def test_rejection_codes_and_priority():
    x = FD_NOMINAL
    P = np.eye(15)
    H = eskf.gps_position_jacobian()
    good_r, good_R = np.ones(3), np.eye(3)
    cases = [
        (np.array([np.nan, 0, 0]), good_R, Outcome.REJECTED_NON_FINITE),
        (np.array([np.inf, 0, 0]), np.full((3, 3), np.nan), Outcome.REJECTED_NON_FINITE),  # 2 before 5
        (np.array([2e30, 0, 0]), good_R, Outcome.REJECTED_NON_FINITE),
        (good_r, np.diag([1.0, 0.0, 1.0]), Outcome.REJECTED_COVARIANCE),
        (good_r, np.diag([1.0, 1e31, 1.0]), Outcome.REJECTED_COVARIANCE),
        (good_r, np.full((3, 3), np.nan), Outcome.REJECTED_COVARIANCE),
        # admitted R, but S = P + R = [[2, 3, 0], [3, 2, 0], [0, 0, 2]] is indefinite: factorisation, NIS 0
        (good_r, np.array([[1.0, 3.0, 0], [3.0, 1.0, 0], [0, 0, 1.0]]), Outcome.REJECTED_FACTORIZATION),
    ]
    for r, R, code in cases:
        res = eskf.correct_linear(x, P, r, H, R, 6.0)
        assert res.outcome == code
        assert res.nis == 0.0
        assert np.array_equal(res.nominal, x)
        assert np.array_equal(res.covariance, P)


def test_joseph_update_equals_standard_form_with_optimal_gain(filt):
    hover(filt)
    x, P = filt.nominal_state, filt.covariance
    meas = eskf.gps_measurement(x, [0.1, 0, 0], [0.05, 0, 0], 0.01 * np.eye(3), 0.02 * np.eye(3))
    res = eskf.correct_linear(x, P, *meas)
    H, R = meas.jacobian, meas.covariance
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    delta = K @ meas.residual
    J = np.eye(15)
    J[:9, :9] = se23.right_jacobian(delta[:9])
    assert np.allclose(res.covariance, J @ ((np.eye(15) - K @ H) @ P) @ J.T, atol=1e-12)


# --- measurement Jacobians against finite differences of the residuals ----------------------------

PLANE = TerrainPlane([0.2, -0.1, math.sqrt(0.95)], 0.3)


@pytest.mark.parametrize("which", ["gps", "mocap", "flow"])
def test_measurement_jacobians_match_residual_differences(which):
    """``r(x_hat [+] e) ~ r - H e`` with the true state ``x_hat [+] e``; the position residuals are resolved in
    the *nominal* body axes ``R_hat`` (fixed during one update), the rotation and flow residuals use the true state."""
    x = nominal_vector([1.0, -0.5, 4.0], [0.7, 0.2, -0.3], axis_angle_quaternion([0.1, -0.15, 0.4]))
    Rt = quat_to_matrix(x[6:10]).T
    p_m, v_m = np.array([1.0, 2.0, 3.0]), np.array([0.1, 0.2, 0.3])
    qm = axis_angle_quaternion([0.12, -0.1, 0.45])
    if which == "gps":
        def res(e):
            t = inject(x, e)
            return np.r_[Rt @ (p_m - t[0:3]), Rt @ (v_m - t[3:6])]
        H = eskf.gps_jacobian()
        assert np.allclose(res(np.zeros(15)), eskf.gps_measurement(x, p_m, v_m, np.eye(3), np.eye(3)).residual)
    elif which == "mocap":
        x = np.r_[x[:6], qm, x[10:]]  # the rotation rows are -I exactly where that residual vanishes
        Rt = quat_to_matrix(qm).T

        def res(e):
            t = inject(x, e)
            return np.r_[Rt @ (p_m - t[0:3]), quaternion.log(quaternion.product(quaternion.conjugate(t[6:10]), qm))]
        H = eskf.mocap_jacobian()
        assert np.allclose(res(np.zeros(15)), eskf.mocap_residual(x, p_m, qm))
    else:
        def res(e):
            return eskf.optical_flow_residual(inject(x, e), [0.3, -0.2], 3.0, PLANE)
        H = eskf.optical_flow_jacobian(x, PLANE)
    J = central_difference(res, np.zeros(15), h=1e-6)
    assert np.max(np.abs(J + H)) < 2e-5


def test_flat_plane_range_and_inclined_plane():
    q = np.array([1.0, 0, 0, 0])
    assert range_to_plane([0, 0, 2], q) == pytest.approx(2.0, abs=2e-5)
    inclined = [0.2, -0.1, math.sqrt(0.95)]
    # straight above the origin the nadir range to a plane through it does not depend on the tilt ...
    assert range_to_plane([0, 0, 2], q, inclined, 0.0) == pytest.approx(2.0, abs=1e-12)
    # ... off to the side it does: (d - n.p) / (n . ray)
    r_inc = range_to_plane([1.0, -0.5, 4.0], q, inclined, 0.3)
    assert r_inc == pytest.approx((0.3 - (0.2 + 0.05 + 4 * math.sqrt(0.95))) / -math.sqrt(0.95), abs=1e-12)
    assert r_inc > 0 and abs(r_inc - range_to_plane([1.0, -0.5, 4.0], q)) > 1e-6
    x = nominal_vector([0, 0, 2], [1, -0.5, 0.2], q)
    assert eskf.optical_flow_prediction(x)[2] == pytest.approx(2.0, abs=2e-5)


def test_range_jacobian_matches_finite_differences():
    x = nominal_vector([1.0, -0.5, 4.0], np.zeros(3), [1, 0, 0, 0])
    row = eskf.optical_flow_range_jacobian(x, PLANE)
    J = central_difference(lambda e: eskf.optical_flow_prediction(inject(x, e), PLANE)[2:3], np.zeros(15), h=1e-6)[0]
    idx = [0, 1, 2, 6, 7, 8]
    assert np.max(np.abs(J[idx] - row[idx])) < 2e-5
    assert np.max(np.abs(np.delete(row, idx))) == 0.0


def test_flow_parallel_boresight_is_rejected_as_non_finite():
    # a vertical plane n = (1, 0, 0) and a level camera looking down: n . ray = 0
    f = eskf.EskfEstimator(EstimatorConfig(terrain_plane=TerrainPlane([1.0, 0.0, 0.0], 5.0)))
    f.initialize()
    rep = f.correct(flow_record(), gate=0.0)
    assert rep.outcome == Outcome.REJECTED_NON_FINITE


# --- covariance guards --------------------------------------------------------------------------


def test_limit_covariance_two_sided_scaling():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(15, 15))
    P = A @ A.T + 15 * np.eye(15)
    bounds = np.full(15, 20.0)
    out = eskf.limit_covariance(P, bounds)
    d = np.diag(P)
    D = np.where(d > bounds, np.sqrt(bounds / d), 1.0)
    assert np.allclose(out, D[:, None] * P * D[None, :], rtol=1e-14)
    assert np.all(np.diag(out) <= bounds * (1 + 1e-14))
    corr = lambda M: M / np.sqrt(np.outer(np.diag(M), np.diag(M)))  # noqa: E731
    assert np.allclose(corr(out), corr(P), atol=1e-14)
    assert eskf.limit_covariance(np.eye(15), bounds) is not None
    assert np.array_equal(eskf.limit_covariance(np.eye(15), bounds), np.eye(15))


def test_inflate_covariance_only_position_velocity_and_capped():
    P = np.diag(np.r_[np.full(6, 1.0), np.full(9, 0.5)])
    P[0, 1] = P[1, 0] = 0.1
    bounds = np.r_[1.02, np.full(14, 100.0)]
    out = eskf.inflate_covariance(P, bounds, 0.01, 0.5)
    s2 = math.exp(2 * 0.01 / 0.5)
    assert out[0, 0] == pytest.approx(1.02)          # capped at the bound
    assert np.allclose(np.diag(out)[1:6], s2)         # x e^(2 dt / tau)
    assert np.array_equal(np.diag(out)[6:], np.diag(P)[6:])
    assert out[0, 1] == P[0, 1]                       # off-diagonals untouched


def test_hold_covariance_uses_the_zero_input_transition():
    GQG = eskf.input_noise_covariance(ProcessNoise())
    P = np.eye(15)
    out = eskf.hold_covariance(P, GQG, 0.02)
    A0 = eskf.continuous_transition(np.zeros(3), np.zeros(3))
    Phi = eskf.discrete_transition(A0, 0.02)
    assert np.allclose(out, Phi @ P @ Phi.T + eskf.discrete_process_covariance(A0, GQG, 0.02), rtol=1e-15)


# --- publication ------------------------------------------------------------------------------


def test_publication_fields_equal_their_sources():
    cfg = unit_config()
    f = eskf.EskfEstimator(cfg)
    q = axis_angle_quaternion([0.3, -0.2, 2.5])
    imu = ImuRecord(0.0, True, True, angular_velocity_body=[0.1, 0.2, 0.3], specific_force_body=[0.5, -0.4, 9.0])
    mocap = MocapRecord(0.0, True, True, position_world=[1.0, 2.0, 3.0], attitude=-q, position_covariance_world=0.01 * np.eye(3), attitude_covariance_body=0.01 * np.eye(3))
    f.tick(False, imu, mocap=mocap)  # initialisation tick, seeded from mocap
    imu2 = ImuRecord(1.25, True, True, angular_velocity_body=[0.1, 0.2, 0.3], specific_force_body=[0.5, -0.4, 9.0])
    est, status = f.tick(False, imu2)
    u = avionics.NAVIGATION_ESTIMATE.unpack(est)
    x = f.nominal_state
    R = quat_to_matrix(quaternion.canonical(x[6:10]))
    w_b = imu2.angular_velocity_body - x[10:13]
    assert u.valid == 1.0 and u.timestamp_s == 1.25
    assert np.array_equal(u.position_world, x[0:3]) and np.array_equal(u.velocity_world, x[3:6])
    assert np.allclose(u.attitude, quaternion.canonical(x[6:10]), atol=1e-15) and u.attitude[0] >= 0
    assert np.allclose(u.rotation_world_body.reshape(3, 3), R, atol=1e-15)
    assert np.allclose(u.angular_velocity_body, w_b, atol=1e-15)
    assert np.allclose(u.angular_velocity_world, R @ w_b, atol=1e-15)
    assert np.allclose(u.acceleration_world, R @ (imu2.specific_force_body - x[13:16]) + G_UNIT, atol=1e-14)
    yaw, pitch, roll = avionics.rotations.euler.from_matrix(R, "B321")
    assert np.allclose(u.euler_rpy, [roll, pitch, yaw], atol=1e-14)
    assert status.prediction_accepted
