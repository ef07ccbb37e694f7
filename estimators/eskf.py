"""The 15-state error-state Kalman filter with local right error on SE_2(3) (estimation.md §5).

Pure functions first, so verification code (reachable sets, linearised
analyses) can call every piece on its own:

* nominal discrete map :func:`predict_nominal` (the exact held-input strapdown
  step, :func:`geometry.se23.exp_mixed`);
* tangent transition :func:`continuous_transition` ``A(omega, f)``, noise input
  :func:`noise_input_matrix` ``G``, :func:`process_noise_matrix` ``Q_c``,
  :func:`discrete_transition` ``Phi(dt) = I + A dt + (A dt)^2/2 + (A dt)^3/6`` and
  the Simpson process covariance :func:`discrete_process_covariance`; together
  :func:`predict`;
* measurement maps (``*_prediction``), Jacobians (``*_jacobian``), covariances
  (``*_covariance``) and local residuals (``*_residual``) of GPS, mocap and the
  seed-era optical flow, bundled per sensor by ``*_measurement`` as ``(r, H, R)``;
* :func:`correct_linear`: NaN-safe admission, one Cholesky solve for gain and
  NIS, the chi-square gate, the attitude trust region, :func:`~estimators.error_state.inject`,
  the Joseph update with the (possibly scaled) gain and the reset
  ``P <- J_r(delta) P J_r(delta)^T`` (:func:`conjugate_reset`);
* the covariance guards :func:`limit_covariance`, :func:`inflate_covariance`,
  :func:`hold_covariance`.

The error is right-local, ``X = X_hat Exp(xi)``, ``xi = [rho_p, rho_v, phi]``
in body axes, biases additive; tangent order ``[dp, dv, phi, db_g, db_a]``.
It is an *error-state* filter, not an invariant EKF: the additive biases break
group-affinity, so ``A`` depends on the state through ``omega`` and ``f``.

:class:`EskfEstimator` is the per-tick step of estimation.md §5.13 over these
functions: admission, stale timers, anchor latch, the recovery ladder
(inflation, anchor exclusivity), initialisation with seeding, prediction or
covariance hold, variance limits, at most one correction (mocap, GPS joint,
GPS position, GPS velocity, optical flow), the rejection clock, publication. Its float
prediction and correction run the compiled :mod:`estimators.eskf_kernel` (the same
arithmetic as :func:`predict` and :func:`correct_linear`, tested against them).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from geometry import checks, linalg, quaternion, se23, so3

from . import eskf_kernel, tick_kernel
from .config import EstimatorConfig, ProcessNoise, TerrainPlane
from .error_state import (
    ACCEL_BIAS,
    ATTITUDE,
    ERR_ATTITUDE,
    FINITE_LIMIT,
    FLOW_BORESIGHT_BODY,
    GYRO_BIAS,
    MAX_ATTITUDE_CORRECTION_RAD,
    MINIMUM_SEED_QUATERNION_NORM,
    POSITION,
    PROCESS_NOISE_LENGTH,
    RANGE_DENOMINATOR_LIMIT,
    TANGENT_LENGTH,
    VELOCITY,
    covariance_usable,
    finite,
    gate_passes,
    inject,
    local_error,
    range_to_plane,
    residual_finite,
)
from .records import AIDING, AIDING_SENSORS, Source
from .status import (
    NOT_ATTEMPTED,
    Outcome,
    Recovery,
    consecutive_rejections,
    correction_report,
    pack_status,
    tally_correction,
)
from .strapdown import NO_WINDOW, EstimatorState, RejectionRuns, StrapdownEstimator, admit_imu, count_samples

__all__ = [
    "predict_nominal", "continuous_transition", "noise_input_matrix", "process_noise_matrix",
    "input_noise_covariance", "discrete_transition", "discrete_process_covariance", "predict",
    "hold_covariance", "limit_covariance", "inflate_covariance", "reset_jacobian", "conjugate_reset",
    "correct_linear", "LinearCorrection", "Measurement", "largest_normalized_residual",
    "gps_prediction", "gps_position_residual", "gps_velocity_residual", "gps_position_jacobian",
    "gps_velocity_jacobian", "gps_jacobian", "gps_position_covariance", "gps_velocity_covariance",
    "gps_measurement", "mocap_prediction", "mocap_residual", "mocap_jacobian", "mocap_covariance",
    "mocap_measurement", "optical_flow_prediction", "optical_flow_residual", "optical_flow_jacobian",
    "optical_flow_range_jacobian", "optical_flow_covariance", "optical_flow_measurement",
    "inject", "local_error", "range_to_plane", "EskfEstimator",
]

_I3 = np.eye(3)
_I15 = np.eye(TANGENT_LENGTH)

# --- the nominal map -------------------------------------------------------------------------


def predict_nominal(nominal, angular_velocity_measured, specific_force_measured, gravity_world, dt: float) -> np.ndarray:
    """One exact held-input strapdown step of the 16-entry nominal state (estimation.md §5.4).

    With ``omega = omega_m - b_g`` and ``f = f_m - b_a`` held over ``dt``:
    ``q1 = normalize(q0 Exp(omega dt))``, ``v1 = v0 + g dt + R0 (I + C1 W + C2 W^2) f dt``,
    ``p1 = p0 + v0 dt + g dt^2/2 + R0 (I/2 + C2 W + C3 W^2) f dt^2`` (``W = [omega dt]x``),
    computed as ``exp_mixed(X0, [0, f dt, omega dt], [0, g dt, 0], [[0, dt], [0, 0]])``.
    Biases are unchanged. A negative ``dt`` runs the map backwards.
    """
    x = np.asarray(nominal, dtype=float)
    w = (np.asarray(angular_velocity_measured, dtype=float) - x[GYRO_BIAS]) * dt
    f = (np.asarray(specific_force_measured, dtype=float) - x[ACCEL_BIAS]) * dt
    g = np.asarray(gravity_world, dtype=float) * dt
    q = x[ATTITUDE]
    X0 = se23.from_parts(quaternion.to_matrix(q), x[POSITION], x[VELOCITY])
    left = np.concatenate([np.zeros(3), f, w])
    right = np.concatenate([np.zeros(3), g, np.zeros(3)])
    X1 = se23.exp_mixed(X0, left, right, [[0.0, dt], [0.0, 0.0]])
    out = x.copy()
    out[POSITION] = X1[:3, 4]
    out[VELOCITY] = X1[:3, 3]
    out[ATTITUDE] = quaternion.normalize(quaternion.product(q, quaternion.exp(w)))
    return out


# --- tangent transition and process noise ---------------------------------------------------------


def _noise_input() -> np.ndarray:
    G = np.zeros((TANGENT_LENGTH, PROCESS_NOISE_LENGTH))
    G[3:6, 3:6] = -_I3   # velocity <- accelerometer noise
    G[6:9, 0:3] = -_I3   # attitude <- gyroscope noise
    G[9:12, 6:9] = _I3   # gyro bias <- its walk
    G[12:15, 9:12] = _I3  # accel bias <- its walk
    return checks.readonly(G)


_G = _noise_input()
_A_TEMPLATE = np.zeros((TANGENT_LENGTH, TANGENT_LENGTH))
_A_TEMPLATE[0:3, 3:6] = _I3
_A_TEMPLATE[3:6, 12:15] = -_I3
_A_TEMPLATE[6:9, 9:12] = -_I3
checks.readonly(_A_TEMPLATE)


def noise_input_matrix() -> np.ndarray:
    """``G`` (15x12), noise order ``[n_g, n_a, n_bg, n_ba]``: velocity ``-I n_a``, attitude ``-I n_g``, biases ``+I``."""
    return _G.copy()


def process_noise_matrix(process_noise: ProcessNoise) -> np.ndarray:
    """``Q_c = blockdiag(Q_g, Q_a, Q_bg, Q_ba)`` (12x12)."""
    return process_noise.matrix()


def input_noise_covariance(process_noise) -> np.ndarray:
    """``G Q_c G^T`` (15x15) from a :class:`~estimators.config.ProcessNoise` or a 12x12 ``Q_c``."""
    Qc = process_noise.matrix() if isinstance(process_noise, ProcessNoise) else np.asarray(process_noise, dtype=float)
    return linalg.symmetrize(_G @ Qc @ _G.T)


def continuous_transition(angular_velocity, specific_force) -> np.ndarray:
    """``A(omega, f)`` (15x15) of the right-local error, ``omega``, ``f`` bias-corrected (estimation.md §5.5).

    ``dp' = -[w]x dp + dv``; ``dv' = -[w]x dv - [f]x phi - db_a``; ``phi' = -[w]x phi - db_g``; biases constant.
    """
    A = _A_TEMPLATE.copy()
    W = -so3.hat(angular_velocity)
    A[0:3, 0:3] = W
    A[3:6, 3:6] = W
    A[6:9, 6:9] = W
    A[3:6, 6:9] = -so3.hat(specific_force)
    return A


def _transitions(A, dt: float):
    """``(Phi(dt), Phi(dt/2))`` from one set of powers of ``A dt``."""
    M = A * dt
    M2 = M @ M
    M3 = M2 @ M
    return _I15 + M + M2 / 2.0 + M3 / 6.0, _I15 + M / 2.0 + M2 / 8.0 + M3 / 48.0


def discrete_transition(A, dt: float) -> np.ndarray:
    """``Phi(dt) = I + A dt + (A dt)^2/2 + (A dt)^3/6`` (the reference's third-order polynomial)."""
    return _transitions(np.asarray(A, dtype=float), dt)[0]


def _simpson(Phi, Phi_half, GQG, dt: float) -> np.ndarray:
    return linalg.symmetrize((dt / 6.0) * (GQG + 4.0 * (Phi_half @ GQG @ Phi_half.T) + Phi @ GQG @ Phi.T))


def discrete_process_covariance(A, noise_covariance, dt: float) -> np.ndarray:
    """``Q_d = sym(dt/6 [GQG^T + 4 Phi(dt/2) GQG^T Phi(dt/2)^T + Phi(dt) GQG^T Phi(dt)^T])`` (Simpson's rule).

    ``noise_covariance`` is ``G Q_c G^T`` (:func:`input_noise_covariance`).
    """
    Phi, Phi_half = _transitions(np.asarray(A, dtype=float), dt)
    return _simpson(Phi, Phi_half, np.asarray(noise_covariance, dtype=float), dt)


def predict(nominal, covariance, angular_velocity_measured, specific_force_measured, gravity_world, dt: float,
            noise_covariance):
    """``(nominal, P)`` after one ESKF prediction: :func:`predict_nominal`, ``P <- sym(Phi P Phi^T + Q_d)``.

    ``A`` is evaluated with the bias-corrected rates of the state before the step.
    """
    x = np.asarray(nominal, dtype=float)
    w = np.asarray(angular_velocity_measured, dtype=float) - x[GYRO_BIAS]
    f = np.asarray(specific_force_measured, dtype=float) - x[ACCEL_BIAS]
    x1 = predict_nominal(x, angular_velocity_measured, specific_force_measured, gravity_world, dt)
    Phi, Phi_half = _transitions(continuous_transition(w, f), dt)
    Qd = _simpson(Phi, Phi_half, noise_covariance, dt)
    P = np.asarray(covariance, dtype=float)
    return x1, linalg.symmetrize(Phi @ P @ Phi.T + Qd)


# --- covariance guards ---------------------------------------------------------------------------


def hold_covariance(covariance, noise_covariance, dt: float, transitions=None) -> np.ndarray:
    """``sym(Phi0 P Phi0^T + Q_d)`` with ``A0 = A(0, 0)``: the covariance grows while the IMU is unusable.

    ``transitions`` optionally passes the cached ``(Phi0, Q_d0)``.
    """
    if transitions is None:
        A0 = continuous_transition(np.zeros(3), np.zeros(3))
        Phi0, Phi0_half = _transitions(A0, dt)
        transitions = (Phi0, _simpson(Phi0, Phi0_half, noise_covariance, dt))
    Phi0, Qd0 = transitions
    P = np.asarray(covariance, dtype=float)
    return linalg.symmetrize(Phi0 @ P @ Phi0.T + Qd0)


def limit_covariance(covariance, bounds) -> np.ndarray:
    """``D P D`` with ``D_i = sqrt(bound_i / P_ii)`` where ``P_ii > bound_i``, else 1 (keeps correlations and PSD)."""
    P = np.asarray(covariance, dtype=float)
    b = np.asarray(bounds, dtype=float)
    d = np.diagonal(P)
    if not (d > b).any():
        return P
    D = np.sqrt(b / np.maximum(d, b))
    return linalg.symmetrize(P * np.outer(D, D))


def inflate_covariance(covariance, bounds, dt: float, time_constant_s: float) -> np.ndarray:
    """Recovery stage 1: for the 6 position/velocity variances with ``0 < P_ii < bound_i``,
    ``P_ii += min((s^2 - 1) P_ii, bound_i - P_ii)`` with ``s = exp(dt / tau)``; off-diagonals untouched."""
    P = np.array(covariance, dtype=float)
    s2m1 = math.expm1(2.0 * dt / time_constant_s)
    for i in range(6):
        p, b = P[i, i], bounds[i]
        if 0.0 < p < b:
            P[i, i] = p + min(s2m1 * p, b - p)
    return P


# --- correction ----------------------------------------------------------------------------------

LinearCorrection = namedtuple("LinearCorrection", "nominal covariance outcome nis largest_residual largest_residual_row",
                              defaults=(0.0, 0))
"""Result of :func:`correct_linear`: corrected (or unchanged) nominal and covariance, outcome code, NIS, and the
largest normalised innovation ``|r_i| / sqrt(S_ii)`` with its row (0 when the innovation was not formed)."""


def largest_normalized_residual(residual, innovation_covariance):
    """``(max_i |r_i| / sqrt(S_ii), argmax)`` of an innovation and its covariance (``(0, 0)`` if ``S_ii <= 0``)."""
    d = np.diagonal(innovation_covariance)
    if not (d > 0.0).all():
        return 0.0, 0
    z = np.abs(np.asarray(residual, dtype=float)) / np.sqrt(d)
    i = int(np.argmax(z))
    return float(z[i]), i
Measurement = namedtuple("Measurement", "residual jacobian covariance")
"""``(r, H, R)`` of one measurement in the residual's axes."""


def reset_jacobian(delta) -> np.ndarray:
    """``J_r(delta[0:9])`` (9x9), the SE_2(3) right Jacobian of the injected correction."""
    return se23.right_jacobian(np.asarray(delta, dtype=float)[:9])


def conjugate_reset(J9, covariance) -> np.ndarray:
    """``sym(J P J^T)`` with ``J = blockdiag(J9, I6)``, computed blockwise."""
    P = np.asarray(covariance, dtype=float)
    J = np.asarray(J9, dtype=float)
    out = np.empty_like(P)
    A = J @ P[:9, :9] @ J.T
    B = J @ P[:9, 9:]
    out[:9, :9] = A
    out[:9, 9:] = B
    out[9:, :9] = B.T
    out[9:, 9:] = P[9:, 9:]
    return linalg.symmetrize(out)


def correct_linear(nominal, covariance, residual, jacobian, measurement_covariance, innovation_gate: float = 0.0):
    """The generic ESKF correction (estimation.md §5.9) -> :class:`LinearCorrection`.

    Admission: a residual entry not below 1e30 in magnitude -> code 2; a covariance
    diagonal outside (0, 1e30) or an entry not below 1e30 -> 5; then one Cholesky
    solve ``S [K^T | w] = [(P H^T)^T | r]`` of ``S = sym(H P H^T + R)`` (failure -> 4,
    NIS 0); ``NIS = r^T w``; gate ``NIS <= gate m`` (``gate <= 0`` disables; -> 3).
    Accepted: ``delta = K r``; if ``|delta_phi| > 0.15`` the attitude gain rows are
    scaled so it is 0.15 and ``delta`` recomputed; ``inject``; Joseph form with the
    same gain; reset ``P <- sym(J_r P J_r^T)``. Rejected: state and covariance unchanged.
    """
    x = np.asarray(nominal, dtype=float)
    P = np.asarray(covariance, dtype=float)
    r = np.asarray(residual, dtype=float)
    Rm = np.asarray(measurement_covariance, dtype=float)
    if not residual_finite(r):
        return LinearCorrection(x, P, Outcome.REJECTED_NON_FINITE, 0.0)
    if not covariance_usable(Rm):
        return LinearCorrection(x, P, Outcome.REJECTED_COVARIANCE, 0.0)
    H = np.asarray(jacobian, dtype=float)
    m = r.shape[0]
    PHt = P @ H.T
    S = linalg.symmetrize(H @ PHt + Rm)
    sol, ok = linalg.solve_spd(S, np.column_stack([PHt.T, r]))
    if not ok:
        return LinearCorrection(x, P, Outcome.REJECTED_FACTORIZATION, 0.0)
    w = sol[:, -1]
    nis = float(r @ w)
    worst = largest_normalized_residual(r, S)
    if not gate_passes(nis, m, innovation_gate):
        return LinearCorrection(x, P, Outcome.REJECTED_GATE, nis, *worst)
    K = sol[:, :-1].T
    delta = K @ r
    alpha = float(np.linalg.norm(delta[ERR_ATTITUDE]))
    if alpha > MAX_ATTITUDE_CORRECTION_RAD:
        K[ERR_ATTITUDE, :] *= MAX_ATTITUDE_CORRECTION_RAD / alpha
        delta = K @ r
    x1 = inject(x, delta)
    F = _I15 - K @ H
    P_post = linalg.symmetrize(linalg.joseph_update(F, P, K, Rm))
    return LinearCorrection(x1, conjugate_reset(reset_jacobian(delta), P_post), Outcome.ACCEPTED, nis, *worst)


# --- measurement models (residuals in the body axes of the local error) ------------------------


def _selector(rows: int, blocks) -> np.ndarray:
    H = np.zeros((rows, TANGENT_LENGTH))
    for i, col in enumerate(blocks):
        H[3 * i : 3 * i + 3, col : col + 3] = _I3
    return checks.readonly(H)


_H_GPS_POSITION = _selector(3, [0])
_H_GPS_VELOCITY = _selector(3, [3])
_H_GPS = _selector(6, [0, 3])
_H_MOCAP = _selector(6, [0, 6])
_NAN3 = checks.readonly(np.full(3, np.nan))
_NAN33 = checks.readonly(np.full((3, 3), np.nan))


def _rotate_covariance(R, cov) -> np.ndarray:
    """``R^T cov R``, or all-NaN (an unusable covariance) when an entry is not below 1e30."""
    c = np.asarray(cov, dtype=float)
    if not finite(c):
        return _NAN33
    return R.T @ c @ R


def _attitude_matrix(nominal) -> np.ndarray:
    return quaternion.to_matrix(nominal[ATTITUDE])


def gps_prediction(nominal) -> np.ndarray:
    """The GPS measurement map ``h(x) = [p; v]`` (world, 6)."""
    x = np.asarray(nominal, dtype=float)
    return np.concatenate([x[POSITION], x[VELOCITY]])


def _body_residual(R, estimate, measured) -> np.ndarray:
    """``R^T (m - estimate)``; NaN when the measurement is not finite."""
    m = np.asarray(measured, dtype=float)
    if not finite(m):
        return _NAN3.copy()
    return R.T @ (m - estimate)


def gps_position_residual(nominal, position_world) -> np.ndarray:
    """``R_hat^T (p_m - p_hat)`` (body axes); NaN when the measurement is not finite."""
    x = np.asarray(nominal, dtype=float)
    return _body_residual(_attitude_matrix(x), x[POSITION], position_world)


def gps_velocity_residual(nominal, velocity_world) -> np.ndarray:
    """``R_hat^T (v_m - v_hat)`` (body axes); NaN when the measurement is not finite."""
    x = np.asarray(nominal, dtype=float)
    return _body_residual(_attitude_matrix(x), x[VELOCITY], velocity_world)


def gps_position_jacobian() -> np.ndarray:
    """``H = [I3, 0, 0, 0, 0]`` (3x15)."""
    return _H_GPS_POSITION.copy()


def gps_velocity_jacobian() -> np.ndarray:
    """``H = [0, I3, 0, 0, 0]`` (3x15)."""
    return _H_GPS_VELOCITY.copy()


def gps_jacobian() -> np.ndarray:
    """Joint position and velocity (6x15)."""
    return _H_GPS.copy()


def gps_position_covariance(nominal, position_covariance_world) -> np.ndarray:
    """``R_hat^T Sigma_p R_hat``."""
    return _rotate_covariance(_attitude_matrix(np.asarray(nominal, dtype=float)), position_covariance_world)


def gps_velocity_covariance(nominal, velocity_covariance_world) -> np.ndarray:
    """``R_hat^T Sigma_v R_hat``."""
    return _rotate_covariance(_attitude_matrix(np.asarray(nominal, dtype=float)), velocity_covariance_world)


def gps_measurement(nominal, position_world, velocity_world, position_covariance_world, velocity_covariance_world,
                    mode: str = "joint") -> Measurement:
    """``(r, H, R)`` of a GPS fix; ``mode`` ``joint`` (6 rows), ``position`` or ``velocity`` (3 rows)."""
    x = np.asarray(nominal, dtype=float)
    R = _attitude_matrix(x)
    if mode == "position":
        return Measurement(_body_residual(R, x[POSITION], position_world), _H_GPS_POSITION,
                           _rotate_covariance(R, position_covariance_world))
    if mode == "velocity":
        return Measurement(_body_residual(R, x[VELOCITY], velocity_world), _H_GPS_VELOCITY,
                           _rotate_covariance(R, velocity_covariance_world))
    if mode != "joint":
        raise ValueError(f"mode must be 'joint', 'position' or 'velocity', got {mode!r}")
    cov = np.zeros((6, 6))
    cov[:3, :3] = _rotate_covariance(R, position_covariance_world)
    cov[3:, 3:] = _rotate_covariance(R, velocity_covariance_world)
    r = np.empty(6)
    r[:3] = _body_residual(R, x[POSITION], position_world)
    r[3:] = _body_residual(R, x[VELOCITY], velocity_world)
    return Measurement(r, _H_GPS, cov)


def mocap_prediction(nominal):
    """The mocap measurement map ``h(x) = (p, q)``."""
    x = np.asarray(nominal, dtype=float)
    return np.array(x[POSITION]), np.array(x[ATTITUDE])


def mocap_residual(nominal, position_world, attitude) -> np.ndarray:
    """``[R_hat^T (p_m - p_hat); Log(q_hat^-1 normalize(q_m))]`` (6; the shortest rotation, so ``-q_m`` gives the same).

    NaN when the measurement is not finite or its quaternion is shorter than 1e-3.
    """
    x = np.asarray(nominal, dtype=float)
    q = np.asarray(attitude, dtype=float)
    if not finite(q) or float(np.linalg.norm(q)) < MINIMUM_SEED_QUATERNION_NORM:
        return np.full(6, np.nan)
    phi = quaternion.log(quaternion.product(quaternion.conjugate(x[ATTITUDE]), quaternion.normalize(q)))
    return np.concatenate([gps_position_residual(x, position_world), phi])


def mocap_jacobian() -> np.ndarray:
    """``H``: position error (cols 0-2) and attitude error (cols 6-8), 6x15."""
    return _H_MOCAP.copy()


def mocap_covariance(nominal, position_covariance_world, attitude_covariance_body) -> np.ndarray:
    """``blockdiag(R_hat^T Sigma_p R_hat, Sigma_att)`` (6x6)."""
    cov = np.zeros((6, 6))
    cov[:3, :3] = gps_position_covariance(nominal, position_covariance_world)
    a = np.asarray(attitude_covariance_body, dtype=float)
    cov[3:, 3:] = a if finite(a) else _NAN33
    return cov


def mocap_measurement(nominal, position_world, attitude, position_covariance_world,
                      attitude_covariance_body) -> Measurement:
    """``(r, H, R)`` of a mocap pose."""
    return Measurement(mocap_residual(nominal, position_world, attitude), _H_MOCAP,
                       mocap_covariance(nominal, position_covariance_world, attitude_covariance_body))


def _range_denominator(R, plane: TerrainPlane) -> float:
    return float(plane.normal_world @ (R @ FLOW_BORESIGHT_BODY))


def optical_flow_prediction(nominal, plane: TerrainPlane = TerrainPlane()) -> np.ndarray:
    """The seed-era flow map ``h(x) = [(R^T v)[0:2]; range]`` (3); range NaN when the boresight is parallel to the plane."""
    x = np.asarray(nominal, dtype=float)
    R = _attitude_matrix(x)
    v_b = R.T @ x[VELOCITY]
    den = _range_denominator(R, plane)
    rho = (plane.offset_m - plane.normal_world @ x[POSITION]) / den if abs(den) > RANGE_DENOMINATOR_LIMIT else np.nan
    return np.array([v_b[0], v_b[1], rho])


def optical_flow_residual(nominal, velocity_body, ground_distance_m, plane: TerrainPlane = TerrainPlane()):
    """``[v_m - v_hat_b[0:2]; rho_m - rho_hat]``; NaN when a measurement is not finite or ``|n . ray| <= 1e-6``."""
    v = np.asarray(velocity_body, dtype=float)
    rho = float(ground_distance_m)
    h = optical_flow_prediction(nominal, plane)
    if not (finite(v) and abs(rho) < FINITE_LIMIT and np.isfinite(h[2])):
        return _NAN3.copy()
    return np.array([v[0] - h[0], v[1] - h[1], rho - h[2]])


def optical_flow_range_jacobian(nominal, plane: TerrainPlane = TerrainPlane()) -> np.ndarray:
    """``d rho / d xi`` (15): ``-n^T R / den`` on the position error, ``(rho/den) n^T R [b]x`` on the attitude error."""
    x = np.asarray(nominal, dtype=float)
    R = _attitude_matrix(x)
    n = plane.normal_world
    den = _range_denominator(R, plane)
    row = np.zeros(TANGENT_LENGTH)
    if abs(den) <= RANGE_DENOMINATOR_LIMIT:
        row[:] = np.nan
        return row
    rho = (plane.offset_m - n @ x[POSITION]) / den
    nR = n @ R
    row[0:3] = -nR / den
    row[6:9] = (rho / den) * (nR @ so3.hat(FLOW_BORESIGHT_BODY))
    return row


def optical_flow_jacobian(nominal, plane: TerrainPlane = TerrainPlane()) -> np.ndarray:
    """``H`` (3x15): rows 0-1 ``[0, I[0:2], [v_b]x[0:2], 0, 0]``, row 2 :func:`optical_flow_range_jacobian`."""
    x = np.asarray(nominal, dtype=float)
    v_b = _attitude_matrix(x).T @ x[VELOCITY]
    H = np.zeros((3, TANGENT_LENGTH))
    H[0, 3] = 1.0
    H[1, 4] = 1.0
    H[0:2, 6:9] = so3.hat(v_b)[0:2]
    H[2] = optical_flow_range_jacobian(x, plane)
    return H


def optical_flow_covariance(velocity_covariance_body, ground_distance_variance_m2) -> np.ndarray:
    """``blockdiag(Sigma_v (2x2), sigma_range^2)`` (3x3)."""
    cov = np.zeros((3, 3))
    cov[:2, :2] = velocity_covariance_body
    cov[2, 2] = ground_distance_variance_m2
    return cov


def optical_flow_measurement(nominal, velocity_body, velocity_covariance_body, ground_distance_m,
                             ground_distance_variance_m2, plane: TerrainPlane = TerrainPlane()) -> Measurement:
    """``(r, H, R)`` of a seed-era optical-flow sample (``H`` is NaN-free only when the residual is finite)."""
    r = optical_flow_residual(nominal, velocity_body, ground_distance_m, plane)
    H = optical_flow_jacobian(nominal, plane) if residual_finite(r) else np.zeros((3, TANGENT_LENGTH))
    return Measurement(r, H, optical_flow_covariance(velocity_covariance_body, ground_distance_variance_m2))


# --- the estimator ------------------------------------------------------------------------------

_GPS_MODES = {"joint": tick_kernel.GPS_JOINT, "position": tick_kernel.GPS_POSITION,
              "velocity": tick_kernel.GPS_VELOCITY}


class EskfEstimator(StrapdownEstimator):
    """The ESKF behind the :class:`~estimators.strapdown.StrapdownEstimator` interface (estimation.md §5.13).

    Per tick: admission (``valid`` and ``fresh``), stale timers, the anchor latch,
    the recovery ladder, then either initialisation (seed position from a usable
    mocap or GPS sample, attitude from mocap, else the parameters; no correction
    on that tick) or prediction (covariance hold when the IMU is not finite),
    ``limitCovariance``, at most one correction, and the rejection clock.
    """

    name = "eskf"
    kernel_modules = ("estimators.eskf_kernel", "estimators.tick_kernel", "estimators.common_tick")
    """The modules of the compiled kernels a tick runs (:mod:`systems.precompile` compiles them ahead)."""

    def __init__(self, config: EstimatorConfig | None = None):
        super().__init__(config)
        c = self.config
        self._gqg = checks.readonly(input_noise_covariance(c.process_noise))
        self._gravity = np.array(self._gravity, dtype=float)
        self._series = eskf_kernel.pack()
        T = self.sample_period_s
        A0 = continuous_transition(np.zeros(3), np.zeros(3))
        Phi0, Phi0_half = _transitions(A0, T)
        self._hold_transitions = (checks.readonly(Phi0), checks.readonly(_simpson(Phi0, Phi0_half, self._gqg, T)))
        self._limits = checks.readonly(c.variance_limits.diagonal())
        lad = c.recovery
        self._ladder = lad
        self._configured = all(
            math.isfinite(v) and v > 0.0
            for v in (lad.covariance_inflate_window_s, lad.covariance_inflate_time_constant_s,
                      lad.aiding_divergent_window_s, lad.aiding_stale_timeout_s)
        ) and lad.aiding_divergent_window_s > lad.covariance_inflate_window_s
        self._common_elapsed_s = lad.covariance_inflate_window_s if self._configured else -math.inf
        """A tick is common (:meth:`_fast_step`) while the anchor's rejection clock is below this: ladder stage 0."""

    # -- filter operations --

    def _predict(self, nominal, covariance, angular_velocity, specific_force, dt):
        # the compiled predict (estimators.eskf_kernel: the same arithmetic as predict, tested against it)
        x, P = np.empty(16), np.empty((TANGENT_LENGTH, TANGENT_LENGTH))
        eskf_kernel.predict(nominal, covariance, angular_velocity, specific_force, self._gravity, float(dt),
                            self._gqg, *self._series, x, P)
        return x, P, True

    def _hold(self, covariance, dt):
        cached = self._hold_transitions if dt == self.sample_period_s else None
        return hold_covariance(covariance, self._gqg, dt, cached)

    def _apply(self, nominal, covariance, meas: Measurement, source: int, gate: float):
        # the compiled correct_linear (estimators.eskf_kernel, tested against it); a rejection keeps the inputs
        x, P = np.empty(16), np.empty((TANGENT_LENGTH, TANGENT_LENGTH))
        outcome, nis, worst, row = eskf_kernel.correct(
            nominal, covariance, np.asarray(meas.residual, dtype=float), np.asarray(meas.jacobian, dtype=float),
            np.asarray(meas.covariance, dtype=float), float(gate), *self._series, x, P)
        if outcome != Outcome.ACCEPTED:
            x, P = nominal, covariance
        dim = meas.residual.shape[0]
        return x, P, correction_report(source, outcome, dim, nis, gate, worst, row)

    def _correct_mocap(self, nominal, covariance, record, gate, mode="pose"):
        Sp, Sa = self._measurement_covariances_mocap(record)
        meas = mocap_measurement(nominal, record.position_world, record.attitude, Sp, Sa)
        return self._apply(nominal, covariance, meas, Source.MOCAP, gate)

    def _gps_correction(self, nominal, covariance, record, Sp, Sv, gate, mode):
        # the compiled gps_measurement (estimators.tick_kernel, tested against it)
        m = 6 if mode == "joint" else 3
        r, H, Rm = np.empty(m), np.zeros((m, TANGENT_LENGTH)), np.zeros((m, m))
        tick_kernel.gps_measurement(nominal, record.position_world, record.velocity_world, np.asarray(Sp, dtype=float),
                                    np.asarray(Sv, dtype=float), _GPS_MODES[mode], FINITE_LIMIT, r, H, Rm)
        return self._apply(nominal, covariance, Measurement(r, H, Rm), Source.GPS, gate)

    def _correct_flow(self, nominal, covariance, record, gate, mode="flow"):
        # the compiled optical_flow_measurement (estimators.tick_kernel, tested against it)
        Sv, sr = self._measurement_covariances_flow(record)
        r, H, Rm = np.empty(3), np.zeros((3, TANGENT_LENGTH)), np.zeros((3, 3))
        plane = self._plane
        tick_kernel.flow_measurement(nominal, record.velocity_body, np.asarray(Sv, dtype=float),
                                     float(record.ground_distance_m), float(sr), plane.normal_world,
                                     float(plane.offset_m), FLOW_BORESIGHT_BODY, FINITE_LIMIT, r, H, Rm)
        return self._apply(nominal, covariance, Measurement(r, H, Rm), Source.OPTICAL_FLOW, gate)

    # -- the step --

    def _common_prediction(self, state, dt, imu):
        """The prediction of a common tick as in :meth:`_step`: propagated, held on the ground, the covariance
        limits applied."""
        x, P, _ = self._propagate(state.nominal, state.covariance, dt, imu.angular_velocity_body,
                                  imu.specific_force_body)
        x = self._held_on_ground(state, x)
        P_limited = np.empty((TANGENT_LENGTH, TANGENT_LENGTH))
        if tick_kernel.limit_covariance(P, self._limits, P_limited):
            P = P_limited
        return x, P, True

    def _step(self, reset, imu, aiding):
        s: EstimatorState = self._state
        T = self.sample_period_s
        lad = self._ladder
        # 1. admission: the IMU interval, the correction mode of each new aiding record (None: nothing to fuse)
        adm = admit_imu(s, imu, T)
        modes = [self._step_mode(i, rec) if rec.valid and rec.fresh else None for i, rec in enumerate(aiding)]
        delivered = [mode is not None and not rec.non_finite_fields() for rec, mode in zip(aiding, modes)]
        invalid, rejected = count_samples(s, imu, aiding, adm.finite)
        accepted = list(s.accepted_counts)
        ratios = list(s.test_ratios)
        # 2. stale timers (a non-finite sample is no delivery)
        stale = tuple(0.0 if d else st + T for st, d in zip(s.stale_s, delivered))
        # 3. anchor present this tick (the first source in priority order that is not stale), latched anchor
        timeout = lad.aiding_stale_timeout_s
        present = next((sensor.source for sensor, st in zip(AIDING_SENSORS, stale) if st <= timeout), Source.NONE)
        anchor = int(present) if present != Source.NONE else s.anchor_source
        anchor_changed = anchor != s.anchor_source
        returned = present != Source.NONE and s.stale_s[present - 1] > timeout  # back from an outage
        # 4. ladder (previous tick's elapsed time)
        live = self._configured and s.initialized and not reset
        inflate_now = live and s.elapsed_s >= lad.covariance_inflate_window_s
        divergent = live and s.elapsed_s >= lad.aiding_divergent_window_s
        stage = (Recovery.MISCONFIGURED if not self._configured else Recovery.AIDING_DIVERGENT if divergent
                 else Recovery.COVARIANCE_INFLATED if inflate_now else Recovery.NOMINAL)
        exclusive = stage == Recovery.COVARIANCE_INFLATED and present != Source.NONE

        x, P = s.nominal, s.covariance
        consecutive, elapsed = s.consecutive, s.elapsed_s
        src_c = list(s.source_consecutive)
        runs = RejectionRuns(s)
        reports = list(s.last_reports)
        predicted = integrated = held = False
        report = NOT_ATTEMPTED
        flags = {}
        reset_source = Source.NONE
        window, stationary, hold_count = s.imu_window, s.stationary, s.ground_hold_ticks
        reference = s.landed_reference
        last_aided = s.last_aided_s
        time_s = adm.time_s
        if not s.initialized or reset:
            # 5. initialisation with seeding from the first aiding record that can seed (no correction on this tick)
            init = self._initial_state(aiding, first_fix=True)
            initialized = init is not None
            if initialized:
                x, P = init[0], self._initial_covariance
            consecutive, elapsed = 0, 0.0
            src_c = [0] * len(AIDING)
            runs.clear()
            time_s = imu.timestamp_s if adm.finite and adm.usable else math.nan
            window, stationary, reference = NO_WINDOW, False, ()
        else:
            initialized = True
            # 6. prediction over the IMU interval, coasting on the held payload, or hold; limits
            if inflate_now:
                P = inflate_covariance(P, self._limits, T, lad.covariance_inflate_time_constant_s)
            if adm.usable:
                x, P, predicted = self._propagate(x, P, adm.interval_s, imu.angular_velocity_body,
                                                  imu.specific_force_body)
                x = self._held_on_ground(s, x)
                integrated = predicted
                accepted[0] += 1
            elif adm.coast:
                x, P = self._coast(s, x, P, adm)
                x = self._held_on_ground(s, x)
                integrated = True
            elif not adm.finite:
                P = hold_covariance(P, self._gqg, T, self._hold_transitions)
            P_limited = np.empty((TANGENT_LENGTH, TANGENT_LENGTH))  # the compiled limit_covariance (tick_kernel)
            if tick_kernel.limit_covariance(P, self._limits, P_limited):
                P = P_limited
            # 7. at most one correction: the first new record in priority order (only the anchor's when exclusive)
            evidence = 0
            for i, (sensor, rec, mode) in enumerate(zip(AIDING_SENSORS, aiding, modes)):
                if mode is not None and (not exclusive or present == sensor.source):
                    x, P, report, flags, evidence = self._fuse(i, x, P, rec, mode)
                    x, P, was_reset = self._reset_policy(i, x, P, rec, mode, evidence, runs, time_s)
                    if was_reset:
                        reset_source = sensor.source
                        flags.update(dict.fromkeys(sensor.modes[mode], True))
                    reports[i] = report
                    break
            attempted = report.source != Source.NONE
            fused = report.accepted or bool(flags)
            # 8. rejection clock (bad data is no rejection; an anchor back from an outage starts a new clock)
            if present == Source.NONE:
                pass
            elif anchor_changed or returned or reset_source != Source.NONE:
                consecutive, elapsed = 0, 0.0
            elif attempted and report.source == present and evidence != 0:
                if fused:
                    consecutive, elapsed = 0, 0.0
                else:
                    consecutive, elapsed = consecutive + 1, elapsed + T
            elif attempted and report.source == present and fused:
                consecutive, elapsed = 0, 0.0
            else:
                elapsed = elapsed + T
            if attempted:
                tally_correction(report, src_c, ratios, accepted, rejected)
            # 9. the landed mode
            last_aided, aided = self._aided(s, bool(flags), time_s)
            landed = self._landed_mode(s, x, P, imu, adm.usable, runs.rejecting, aided)
            x, P, window, stationary, reference = landed.nominal, landed.covariance, landed.window, \
                landed.stationary, landed.reference
            held = landed.held
            hold_count += int(held)
            x = checks.readonly(x) if x.flags.writeable else x
            P = checks.readonly(P) if P.flags.writeable else P
        status = pack_status(
            initialized=initialized, prediction_accepted=predicted, **flags,
            consecutive_rejected_corrections=consecutive, rejection_elapsed_s=elapsed,
            **consecutive_rejections(src_c),
            correction_outcome=int(report.outcome), correction_source=int(report.source),
            correction_dimension=report.dimension, normalized_innovation_squared=report.nis,
            recovery_stage=int(stage), imu_payload_held=not adm.finite, anchor_source=anchor,
            accepted_counts=tuple(accepted), rejected_counts=tuple(rejected), invalid_counts=tuple(invalid),
            innovation_test_ratios=tuple(ratios),
            **self._recovery_status(adm, integrated, reset_source, stationary, held, hold_count, reports,
                                    runs),
        )
        state = EstimatorState.make(
            nominal=x, covariance=P, initialized=initialized, consecutive=consecutive, elapsed_s=elapsed,
            source_consecutive=tuple(src_c), anchor_source=anchor, stale_s=stale,
            held_angular_velocity=adm.held_w, held_specific_force=adm.held_f, held_timestamp_s=adm.held_t,
            accepted_counts=tuple(accepted), rejected_counts=tuple(rejected), invalid_counts=tuple(invalid),
            test_ratios=tuple(ratios), tick_count=s.tick_count + 1, status_vector=checks.readonly(status),
            time_s=time_s, imu_window=window, stationary=stationary, landed_reference=reference, holding=held,
            last_aided_s=last_aided,
            ground_hold_ticks=hold_count,
            **runs.state_fields(),
            last_reports=tuple(reports),
        )
        self._state = state
