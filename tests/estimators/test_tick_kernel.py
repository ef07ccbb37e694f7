"""The compiled tick bookkeeping (:mod:`estimators.tick_kernel`) against the generic functions, to 1e-12 relative.

Random states, rates, GPS fixes and optical-flow samples to a tilted plane (every correction mode and
outcome: accepted, gate, non-finite measurement, unusable covariance, boresight parallel to the plane),
UKF sigma states, random IMU windows on both sides of every landed-mode threshold,
covariances inside and beyond the variance limits, finite and non-finite arrays.
"""

from __future__ import annotations

import math

import numpy as np

from estimators import eskf, tick_kernel, ukf
from estimators.config import TerrainPlane
from estimators.error_state import FINITE_LIMIT, FLOW_BORESIGHT_BODY, finite
from estimators.status import Outcome, navigation_estimate
from estimators.strapdown import landed_test
from systems import avionics

from filter_cases import random_covariance, random_state, relative

GRAVITY = np.array([0.0, 0.0, -9.80665])
MODES = {"joint": tick_kernel.GPS_JOINT, "position": tick_kernel.GPS_POSITION, "velocity": tick_kernel.GPS_VELOCITY}


def test_publication_reproduces_navigation_estimate():
    rng = np.random.default_rng(11)
    for k in range(200):
        x = random_state(rng)
        x[6:10] *= (1.0, 0.5, 3.0)[k % 3]  # the record normalises an unnormalised quaternion
        w, f = rng.normal(0, 1, 3), rng.normal(0, 10, 3)
        t, valid, seq = float(rng.uniform(0, 100)), bool(k % 2), k
        want = navigation_estimate(x, w, f, GRAVITY, t, valid, seq)
        got = np.empty(avionics.NAVIGATION_ESTIMATE.size)
        assert tick_kernel.publish(x, w, f, GRAVITY, t, valid, float(seq), FINITE_LIMIT, got)
        assert relative(got, want) < 1e-12


def test_publication_refuses_what_the_generic_publishes_as_invalid():
    rng = np.random.default_rng(12)
    out = np.zeros(avionics.NAVIGATION_ESTIMATE.size)
    for index, value in ((0, np.nan), (4, np.inf), (8, 2e30), (12, np.nan), (15, -np.inf)):
        x = random_state(rng)
        x[index] = value
        assert navigation_estimate(x, np.zeros(3), np.zeros(3), GRAVITY, 1.0, True)[1] == 0.0  # generic: invalid
        assert not tick_kernel.publish(x, np.zeros(3), np.zeros(3), GRAVITY, 1.0, True, 0.0, FINITE_LIMIT, out)
    x = random_state(rng)
    x[6:10] = 1e-7  # |q|^2 below 1e-12
    assert navigation_estimate(x, np.zeros(3), np.zeros(3), GRAVITY, 1.0, True)[1] == 0.0
    assert not tick_kernel.publish(x, np.zeros(3), np.zeros(3), GRAVITY, 1.0, True, 0.0, FINITE_LIMIT, out)
    assert not out.any()  # untouched


def _fix(rng, k):
    p, v = rng.normal(0, 5, 3), rng.normal(0, 2, 3)
    B = rng.normal(size=(3, 3))
    Sp, Sv = 0.1 * B @ B.T + 0.01 * np.eye(3), 0.01 * np.eye(3) + 0.001 * np.outer(B[0], B[0])
    case = k % 7
    if case == 4:
        p[1] = np.nan
    elif case == 5:
        Sv = Sv.copy()
        Sv[2, 0] = np.inf
    elif case == 6:
        v[0] = 1e31
    return p, v, Sp, Sv


def _same_measurement(got, want) -> None:
    """``(r, H, R)`` equal to 1e-12, the same NaN and infinities where the generic measurement has them."""
    for g, w in zip(got, want):
        w = np.asarray(w, dtype=float)
        assert g.shape == w.shape
        finite_entries = np.isfinite(w)
        np.testing.assert_array_equal(g[~finite_entries], w[~finite_entries])
        if finite_entries.any():
            assert relative(g[finite_entries], w[finite_entries]) < 1e-12


def test_gps_measurement_reproduces_the_generic_one():
    rng = np.random.default_rng(13)
    outcomes = set()
    for k in range(300):
        x, P = random_state(rng), random_covariance(rng)
        p, v, Sp, Sv = _fix(rng, k)
        if k % 7 < 2:  # a fix near the state: accepted
            p = x[0:3] + rng.normal(0, 0.2, 3) if np.all(np.isfinite(p)) else p
            v = x[3:6] + rng.normal(0, 0.05, 3) if np.all(np.isfinite(v)) else v
        mode = ("joint", "position", "velocity")[k % 3]
        want = eskf.gps_measurement(x, p, v, Sp, Sv, mode)
        m = want.residual.shape[0]
        got = np.empty(m), np.zeros((m, 15)), np.zeros((m, m))
        tick_kernel.gps_measurement(x, p, v, Sp, Sv, MODES[mode], FINITE_LIMIT, *got)
        _same_measurement(got, want)
        outcomes.add(int(eskf.correct_linear(x, P, *got, (6.0, 0.0, 1.0)[k % 3]).outcome))
    assert outcomes == {Outcome.ACCEPTED, Outcome.REJECTED_GATE, Outcome.REJECTED_NON_FINITE,
                        Outcome.REJECTED_COVARIANCE}


LANDED_LIMITS = dict(gyroscope_limit=0.05, std_factor=2.0, maximum_height=0.3, maximum_speed=0.05)


def _window(rng, n, noise, rate, speed):
    a = np.empty((n, 9))
    a[:, 0:3] = rng.normal(0, rate, (n, 3))
    a[:, 3:6] = np.array([0.0, 0.0, 9.81]) + rng.normal(0, noise, (n, 3))
    a[:, 6:9] = rng.normal(0, speed, (n, 3))
    return a


def test_landed_test_reproduces_the_generic_statistics():
    rng = np.random.default_rng(14)
    sigma, gyro_sigma = np.array([0.05, 0.06, 0.04]), np.array([0.003, 0.002, 0.004])
    up = np.array([0.0, 0.0, 1.0])
    verdicts = set()
    for k in range(600):
        n = (25, 50, 7)[k % 3]
        a = _window(rng, n, (0.02, 0.05, 0.2)[k % 3], (0.005, 0.01, 0.04, 0.2)[k % 4], (0.005, 0.01, 0.02, 0.03, 0.1)[k % 5])
        x = random_state(rng)
        x[6:10] = [1.0, 0.0, 0.0, 0.0] if k % 2 else x[6:10] * np.sign(x[6]) * [1.0, 0.02, 0.02, 0.02]
        x[6:10] /= np.linalg.norm(x[6:10])
        x[10:13] = rng.normal(0, 0.01, 3)
        stationary = bool(k % 2)
        ref = np.array([0.0, 0.0, 9.81]) + rng.normal(0, 0.05, 3) if stationary else np.zeros(3)
        f = a[-1, 3:6] + (rng.normal(0, 0.2, 3) if k % 7 == 0 else 0.0)
        w = a[-1, 0:3]
        height = float(rng.uniform(-0.1, 0.4))
        want = landed_test(a, stationary, tuple(ref) if stationary else (), f, w, x, up, height, sigma, gyro_sigma,
                           **LANDED_LIMITS)
        out = ref.copy()
        landed, drop = tick_kernel.landed_test(a, stationary, ref, f, w, x, up, height, sigma, gyro_sigma,
                                               LANDED_LIMITS["gyroscope_limit"], LANDED_LIMITS["std_factor"],
                                               LANDED_LIMITS["maximum_height"], LANDED_LIMITS["maximum_speed"], 5,
                                               out)
        assert (landed, drop) == want[:2]
        if landed or stationary:
            assert relative(out, want[2]) < 1e-12
        verdicts.add((stationary, landed, drop))
    assert {(False, True, False), (False, False, False), (True, True, False), (True, False, False),
            (True, True, True), (True, False, True)} <= verdicts


def test_window_append_keeps_the_newest_rows():
    rng = np.random.default_rng(15)
    window = np.empty((0, 9))
    rows = []
    for k in range(12):
        w, f, v = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        rows.append(np.concatenate([w, f, v]))
        window = tick_kernel.window_append(window, 5, w, f, v)
        np.testing.assert_array_equal(window, np.array(rows[-5:]))


def test_limit_covariance_reproduces_the_generic_one():
    rng = np.random.default_rng(16)
    bounds = np.array(eskf.EskfEstimator().config.variance_limits.diagonal())
    changed = set()
    for k in range(200):
        P = random_covariance(rng, scale=(0.01, 10.0, 100.0)[k % 3])
        want = eskf.limit_covariance(P, bounds)
        out = np.zeros((15, 15))
        above = tick_kernel.limit_covariance(P, bounds, out)
        assert above == bool((np.diagonal(P) > bounds).any())
        assert relative(out if above else P, want) < 1e-12
        changed.add(above)
    assert changed == {True, False}


def test_below_is_finite_of_one_array():
    rng = np.random.default_rng(17)
    for k in range(100):
        a = rng.normal(0, 1e29, (3, 3) if k % 2 else 6)
        if k % 3 == 0:
            a.flat[k % a.size] = (np.nan, np.inf, -np.inf, 1e30, -2e30)[k % 5]
        assert tick_kernel.below(a, FINITE_LIMIT) == finite(a)
        assert tick_kernel.below(a[::2], FINITE_LIMIT) == finite(a[::2])  # strided views too


FLOW_PLANE = TerrainPlane((0.0, 0.6, 0.8), 0.3)
PARALLEL = np.array([math.cos(0.5 * math.atan2(0.8, 0.6)), math.sin(0.5 * math.atan2(0.8, 0.6)), 0.0, 0.0])
"""An attitude whose nadir boresight R (0, 0, -1) = (0, 0.8, -0.6) is parallel to :data:`FLOW_PLANE`."""


def _flow_case(rng, k):
    x, P = random_state(rng), random_covariance(rng)
    if k % 2:
        x[6:10] = [1.0, 0.0, 0.0, 0.0] + rng.normal(0, 0.05, 4)  # nearly level: the boresight meets the plane
        x[6:10] /= np.linalg.norm(x[6:10])
        x[2] = abs(x[2]) + 0.5
    R = eskf._attitude_matrix(x)
    v_b = R.T @ x[3:6]
    v = v_b[0:2] + rng.normal(0, (0.05, 1.0)[k % 2 == 0], 2)
    rho = float(rng.uniform(0.5, 10.0))
    B = rng.normal(size=(2, 2))
    Sv, sr = 0.01 * B @ B.T + 0.01 * np.eye(2), 0.01
    case = k % 9
    if case == 6:
        v[1] = np.nan
    elif case == 7:
        sr = np.inf
    elif case == 8:
        x[6:10] = PARALLEL
    return x, P, v, Sv, rho, sr


def test_flow_measurement_reproduces_the_generic_one():
    rng = np.random.default_rng(18)
    plane = FLOW_PLANE
    outcomes = set()
    for k in range(300):
        x, P, v, Sv, rho, sr = _flow_case(rng, k)
        want = eskf.optical_flow_measurement(x, v, Sv, rho, sr, plane)
        got = np.empty(3), np.zeros((3, 15)), np.zeros((3, 3))
        tick_kernel.flow_measurement(x, v, Sv, rho, sr, plane.normal_world, plane.offset_m, FLOW_BORESIGHT_BODY,
                                     FINITE_LIMIT, *got)
        _same_measurement(got, want)
        outcomes.add(int(eskf.correct_linear(x, P, *got, (6.0, 0.0, 1.0)[k % 3]).outcome))
    assert outcomes == {Outcome.ACCEPTED, Outcome.REJECTED_GATE, Outcome.REJECTED_NON_FINITE,
                        Outcome.REJECTED_COVARIANCE}
    x = random_state(rng)
    x[6:10] = PARALLEL
    assert np.isnan(eskf.optical_flow_residual(x, [0.0, 0.0], 1.0, plane)).all()  # the parallel case is NaN


def test_flow_sigma_measurements_reproduce_the_generic_ones():
    rng = np.random.default_rng(19)
    plane = FLOW_PLANE
    for k in range(100):
        x, P = random_state(rng), random_covariance(rng, scale=0.05)
        chi, _, ok = ukf.sigma_points(x, P)
        assert ok
        if k % 10 == 0:
            chi[3, 6:10] = PARALLEL
        want, want_ok = ukf.optical_flow_sigma_measurements(chi, plane)
        got = np.empty((chi.shape[0], 3))
        got_ok = tick_kernel.flow_sigma_measurements(chi, plane.normal_world, plane.offset_m, FLOW_BORESIGHT_BODY, got)
        assert got_ok == want_ok
        assert relative(got[:, 0:2], want[:, 0:2]) < 1e-12
        if want_ok:
            assert relative(got[:, 2], want[:, 2]) < 1e-12
        else:
            assert np.isnan(got[:, 2]).all()
            assert k % 10 == 0
