"""The 31-point manifold unscented Kalman filter over the ESKF's state (estimation.md §6).

Same nominal state, tangent ordering, right-local error, sensors, process
noise, initialisation, terrain plane, innovation gate, attitude trust region
and reset as :mod:`estimators.eskf`, so the two filters are directly
comparable; only the propagation and the measurement update differ.

Sigma points: ``n = 15``, ``alpha = 1``, ``beta = 2``, ``kappa = 0`` so
``lambda = 0``; tangents ``sigma_0 = 0``, ``sigma_i = +-sqrt(15) L[:, i]`` with
``L`` the lower Cholesky factor of ``P``; mean weights ``W_0 = 0``,
``W_i = 1/30``; covariance weights ``W_0 = 2``, ``W_i = 1/30`` (they sum to 3,
the standard ``beta = 2`` form: not renormalised). Points are
``chi_i = x_hat [+] sigma_i`` (:func:`~estimators.error_state.inject`).

Prediction propagates all 31 points through the exact held-input map at once
(each with its own biases), takes the mean on the manifold by 4 fixed-point
iterations ``x <- x [+] sum W_i (chi_i [-] x)`` from the propagated central
point (the tangent mean; a world-frame average would sag by
``g (1 - cos theta) dt^2 / 2``), forms ``P = 2 e_0 e_0^T + sum W_i e_i e_i^T``,
and adds the ESKF's Simpson ``Q_d`` with ``A`` at the predicted mean.

Correction (:func:`correct_unscented`): ``z_bar = sum W_i Z_i``,
``S = R + 2 dZ_0 dZ_0^T + sum W_i dZ_i dZ_i^T``, ``P_xz = sum W_i e_i dZ_i^T``,
one Cholesky solve for ``K`` and the NIS, the gate, the 0.15 rad trust region,
``P <- sym(P - K P_xz^T - P_xz K^T + K S K^T)`` and the reset ``J_r P J_r^T``.

The 31 points are propagated, measured and averaged as one batch
(:mod:`estimators._manifold`); :class:`UkfEstimator` runs the compiled
:mod:`estimators.ukf_kernel` (the same arithmetic, tested against these functions). The attitude spread of the outer points is
``sqrt(15) sigma_att``; it must stay below pi (attitude variances below about
0.66 rad^2) for the tangent mean to be meaningful.
"""

from __future__ import annotations

import math

import numpy as np

from geometry import checks, linalg, quaternion

from . import _manifold as M
from . import common_tick, eskf, eskf_kernel, tick_kernel, ukf_kernel
from .config import EstimatorConfig, TerrainPlane
from .error_state import (
    ACCEL_BIAS,
    ATTITUDE,
    ERR_ATTITUDE,
    FLOW_BORESIGHT_BODY,
    GYRO_BIAS,
    MAX_ATTITUDE_CORRECTION_RAD,
    MINIMUM_SEED_QUATERNION_NORM,
    RANGE_DENOMINATOR_LIMIT,
    TANGENT_LENGTH,
    covariance_usable,
    finite,
    gate_passes,
    inject,
    residual_finite,
)
from .records import AIDING_SENSORS, Source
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
    "SIGMA_COUNT", "SIGMA_SCALE", "SIGMA_WEIGHT", "CENTRAL_MEAN_WEIGHT", "CENTRAL_COVARIANCE_WEIGHT",
    "MEAN_ITERATIONS", "sigma_tangents", "sigma_points", "manifold_mean", "predict", "gps_sigma_measurements",
    "mocap_sigma_measurements", "optical_flow_sigma_measurements", "correct_unscented", "UkfEstimator",
]

STATE_DIMENSION = TANGENT_LENGTH
SIGMA_COUNT = 2 * STATE_DIMENSION + 1
ALPHA, BETA, KAPPA = 1.0, 2.0, 0.0
LAMBDA = ALPHA * ALPHA * (STATE_DIMENSION + KAPPA) - STATE_DIMENSION
SIGMA_SCALE = math.sqrt(STATE_DIMENSION + LAMBDA)
"""``sqrt(n + lambda) = sqrt(15)``."""
SIGMA_WEIGHT = 1.0 / (2.0 * (STATE_DIMENSION + LAMBDA))
"""``W_i = 1/30`` for the 30 outer points (means and covariances)."""
CENTRAL_MEAN_WEIGHT = LAMBDA / (STATE_DIMENSION + LAMBDA)
"""``W_0^m = 0``: the central point is left out of every mean."""
CENTRAL_COVARIANCE_WEIGHT = LAMBDA / (STATE_DIMENSION + LAMBDA) + 1.0 - ALPHA * ALPHA + BETA
"""``W_0^c = 2``."""
MEAN_ITERATIONS = 4


def sigma_tangents(covariance):
    """``(sigma, ok)``: the 31 tangents as rows (31, 15), ``sigma_0 = 0``, then ``+sqrt(15) L[:, i]``, then ``-``.

    ``ok`` is False (and ``sigma`` zero) when ``sym(P)`` is not positive definite or not finite.
    """
    P = linalg.symmetrize(np.asarray(covariance, dtype=float))
    sigma = np.zeros((SIGMA_COUNT, STATE_DIMENSION))
    if not finite(P):
        return sigma, False
    try:
        L = np.linalg.cholesky(P)
    except np.linalg.LinAlgError:
        return sigma, False
    if not (np.all(np.isfinite(L)) and np.all(np.diagonal(L) > 0.0)):
        return sigma, False
    S = SIGMA_SCALE * L.T
    sigma[1 : STATE_DIMENSION + 1] = S
    sigma[STATE_DIMENSION + 1 :] = -S
    return sigma, True


def sigma_points(nominal, covariance):
    """``(chi, sigma, ok)``: the sigma states ``x_hat [+] sigma_i`` as rows (31, 16)."""
    sigma, ok = sigma_tangents(covariance)
    x = np.asarray(nominal, dtype=float)
    if not ok:
        return np.broadcast_to(x, (SIGMA_COUNT, x.size)).copy(), sigma, False
    return M.inject(x, sigma), sigma, True


def manifold_mean(points, iterations: int = MEAN_ITERATIONS) -> np.ndarray:
    """The weighted mean of 31 sigma states on the manifold, started at the central point (``points[0]``)."""
    chi = np.asarray(points, dtype=float)
    x = chi[0]
    outer = chi[1:]
    for _ in range(iterations):
        x = inject(x, SIGMA_WEIGHT * np.sum(M.local_error(x, outer), axis=0))
    return x


def _weighted_covariance(e0, e):
    return CENTRAL_COVARIANCE_WEIGHT * np.outer(e0, e0) + SIGMA_WEIGHT * (e.T @ e)


def predict(nominal, covariance, angular_velocity_measured, specific_force_measured, gravity_world, dt: float,
            noise_covariance):
    """``(nominal, P, ok)`` after one unscented prediction; ``ok`` False (inputs returned) if ``P`` is not SPD."""
    x = np.asarray(nominal, dtype=float)
    P = np.asarray(covariance, dtype=float)
    chi, _, ok = sigma_points(x, P)
    if not ok:
        return x, P, False
    chi = M.predict_nominal(chi, angular_velocity_measured, specific_force_measured, gravity_world, dt)
    mean = manifold_mean(chi)
    e = M.local_error(mean, chi)
    P_pred = _weighted_covariance(e[0], e[1:])
    w = np.asarray(angular_velocity_measured, dtype=float) - mean[GYRO_BIAS]
    f = np.asarray(specific_force_measured, dtype=float) - mean[ACCEL_BIAS]
    Qd = eskf.discrete_process_covariance(eskf.continuous_transition(w, f), noise_covariance, dt)
    return mean, linalg.symmetrize(P_pred + Qd), True


# --- sigma measurement maps ---------------------------------------------------------------------


def gps_sigma_measurements(points) -> np.ndarray:
    """``Z_i = [p_i; v_i]`` (world) of every sigma state: (31, 6)."""
    chi = np.asarray(points, dtype=float)
    return np.array(chi[:, 0:6])


def mocap_sigma_measurements(points, reference_attitude) -> np.ndarray:
    """``Z_i = [p_i; Log(q_ref^-1 q_i)]``: (31, 6)."""
    chi = np.asarray(points, dtype=float)
    q_ref = np.asarray(reference_attitude, dtype=float)
    Z = np.empty((chi.shape[0], 6))
    Z[:, 0:3] = chi[:, 0:3]
    Z[:, 3:6] = M.quat_log(M.quat_product(M.quat_conjugate(q_ref), chi[:, 6:10]))
    return Z


def optical_flow_sigma_measurements(points, plane: TerrainPlane = TerrainPlane()):
    """``(Z, ok)``: ``Z_i = [(R_i^T v_i)[0:2]; range_i]`` (31, 3); ``ok`` False if a boresight is parallel to the plane."""
    chi = np.asarray(points, dtype=float)
    R = M.quat_to_matrix(chi[:, 6:10])
    Z = np.empty((chi.shape[0], 3))
    Z[:, 0:2] = (chi[:, None, 3:6] @ R)[:, 0, 0:2]  # rows (R_i^T v_i)^T = v_i^T R_i
    den = (R @ FLOW_BORESIGHT_BODY) @ plane.normal_world
    if not np.all(np.abs(den) > RANGE_DENOMINATOR_LIMIT):
        Z[:, 2] = np.nan
        return Z, False
    Z[:, 2] = (plane.offset_m - chi[:, 0:3] @ plane.normal_world) / den
    return Z, True


# --- the unscented correction -----------------------------------------------------------------


def correct_unscented(nominal, covariance, sigma_measurements, measurement, measurement_covariance,
                      innovation_gate: float = 0.0, points=None):
    """The unscented correction (estimation.md §6.4) -> :class:`estimators.eskf.LinearCorrection`.

    ``sigma_measurements`` are the rows ``Z_i = h(chi_i)`` (31, m) at the sigma states
    of the predicted ``(nominal, covariance)`` (``points``, regenerated when not given).
    Codes: 5 when the measurement, the residual or ``R`` is unusable; 4 when the sigma
    points or ``S`` cannot be factorised; 3 gate; 1 accepted (rejected: unchanged).
    """
    x = np.asarray(nominal, dtype=float)
    P = np.asarray(covariance, dtype=float)
    z = np.asarray(measurement, dtype=float)
    Rm = np.asarray(measurement_covariance, dtype=float)
    if points is None:
        points, _, ok = sigma_points(x, P)
        if not ok:
            return eskf.LinearCorrection(x, P, Outcome.REJECTED_FACTORIZATION, 0.0)
    Z = np.asarray(sigma_measurements, dtype=float)
    m = z.shape[0]
    if not (finite(z) and finite(Z) and covariance_usable(Rm)):
        return eskf.LinearCorrection(x, P, Outcome.REJECTED_COVARIANCE, 0.0)
    z_bar = SIGMA_WEIGHT * np.sum(Z[1:], axis=0)
    r = z - z_bar
    if not residual_finite(r):
        return eskf.LinearCorrection(x, P, Outcome.REJECTED_COVARIANCE, 0.0)
    dZ = Z - z_bar
    S = linalg.symmetrize(Rm + _weighted_covariance(dZ[0], dZ[1:]))
    e = M.local_error(x, points[1:])
    Pxz = SIGMA_WEIGHT * (e.T @ dZ[1:])
    sol, ok = linalg.solve_spd(S, np.column_stack([Pxz.T, r]))
    if not ok:
        return eskf.LinearCorrection(x, P, Outcome.REJECTED_FACTORIZATION, 0.0)
    nis = float(r @ sol[:, -1])
    worst = eskf.largest_normalized_residual(r, S)
    if not gate_passes(nis, m, innovation_gate):
        return eskf.LinearCorrection(x, P, Outcome.REJECTED_GATE, nis, *worst)
    K = sol[:, :-1].T
    delta = K @ r
    alpha = float(np.linalg.norm(delta[ERR_ATTITUDE]))
    if alpha > MAX_ATTITUDE_CORRECTION_RAD:
        K[ERR_ATTITUDE, :] *= MAX_ATTITUDE_CORRECTION_RAD / alpha
        delta = K @ r
    x1 = inject(x, delta)
    KPxz = K @ Pxz.T
    P_post = linalg.symmetrize(P - KPxz - KPxz.T + K @ S @ K.T)
    return eskf.LinearCorrection(x1, eskf.conjugate_reset(eskf.reset_jacobian(delta), P_post), Outcome.ACCEPTED, nis,
                                 *worst)


class UkfEstimator(StrapdownEstimator):
    """The manifold UKF behind the :class:`~estimators.strapdown.StrapdownEstimator` interface (estimation.md §6.6).

    Per tick (seed-era UKF step): ``reset`` or not yet initialised -> initialise
    from the parameters; else a usable IMU sample (valid, finite, fresh) ->
    predict (a failed sigma factorisation keeps the previous state); else hold
    (no covariance growth). Then, initialised, one correction by priority mocap ->
    GPS (joint only) -> optical flow, also on the initialisation tick. Per-source
    rejection counters are not cleared by ``reset``; ``anchor_source`` is the
    attempted source; no recovery ladder, no variance limits.
    """

    name = "ukf"
    kernel_modules = ("estimators.ukf_kernel", "estimators.tick_kernel", "estimators.common_tick")
    """The modules of the compiled kernels a tick runs (:mod:`systems.precompile` compiles them ahead)."""
    step_modes = {"gps": ("joint",)}
    """A tick fuses GPS only when position and velocity are both valid (the seed UKF step)."""

    def __init__(self, config: EstimatorConfig | None = None):
        super().__init__(config)
        self._gqg = checks.readonly(eskf.input_noise_covariance(self.config.process_noise))
        self._gravity = np.array(self._gravity, dtype=float)
        self._series = eskf_kernel.pack()
        self._weights = np.array([SIGMA_SCALE, SIGMA_WEIGHT, CENTRAL_COVARIANCE_WEIGHT, MEAN_ITERATIONS], dtype=float)

    # The float hot path runs the compiled predict, sigma points and correction of estimators.ukf_kernel
    # (the same arithmetic as predict, sigma_points and correct_unscented, tested against them).

    def _predict(self, nominal, covariance, angular_velocity, specific_force, dt):
        x, P = np.empty(16), np.empty((TANGENT_LENGTH, TANGENT_LENGTH))
        ok = ukf_kernel.predict(nominal, covariance, angular_velocity, specific_force, self._gravity, float(dt),
                                self._gqg, self._weights, *self._series, x, P)
        return (x, P, True) if ok else (nominal, covariance, False)

    def _sigma_points(self, nominal, covariance):
        chi = np.empty((SIGMA_COUNT, 16))
        return chi, ukf_kernel.sigma_points(nominal, covariance, self._series[1][2], self._weights, chi)

    def _unscented(self, nominal, covariance, Z, z, R, gate, chi):
        x, P = np.empty(16), np.empty((TANGENT_LENGTH, TANGENT_LENGTH))
        outcome, nis, worst, row = ukf_kernel.correct(
            nominal, covariance, np.ascontiguousarray(Z, dtype=float), np.ascontiguousarray(z, dtype=float),
            np.ascontiguousarray(R, dtype=float), float(gate), chi, self._weights, *self._series, x, P)
        if outcome != Outcome.ACCEPTED:
            x, P = nominal, covariance
        return eskf.LinearCorrection(x, P, outcome, nis, worst, row)

    def _hold(self, covariance, dt):
        return eskf.hold_covariance(covariance, self._gqg, dt)

    def _finish(self, nominal, covariance, res, source, dim, gate):
        return res.nominal, res.covariance, correction_report(source, res.outcome, dim, res.nis, gate,
                                                              res.largest_residual, res.largest_residual_row)

    def _correct_mocap(self, nominal, covariance, record, gate, mode="pose"):
        Sp, Sa = self._measurement_covariances_mocap(record)
        q = record.attitude
        if not (finite(record.position_world, q) and float(np.linalg.norm(q)) >= MINIMUM_SEED_QUATERNION_NORM):
            return nominal, covariance, correction_report(Source.MOCAP, Outcome.REJECTED_COVARIANCE, 6, 0.0, gate)
        chi, ok = self._sigma_points(nominal, covariance)
        if not ok:
            return nominal, covariance, correction_report(Source.MOCAP, Outcome.REJECTED_FACTORIZATION, 6, 0.0, gate)
        q_ref = nominal[ATTITUDE]
        Z = mocap_sigma_measurements(chi, q_ref)
        z = np.concatenate([record.position_world,
                            quaternion.log(quaternion.product(quaternion.conjugate(q_ref), quaternion.normalize(q)))])
        R = _block(Sp, Sa)
        res = self._unscented(nominal, covariance, Z, z, R, gate, chi)
        return self._finish(nominal, covariance, res, Source.MOCAP, 6, gate)

    def _gps_correction(self, nominal, covariance, record, Sp, Sv, gate, mode):
        chi, ok = self._sigma_points(nominal, covariance)
        rows = {"joint": slice(0, 6), "position": slice(0, 3), "velocity": slice(3, 6)}[mode]
        dim = rows.stop - rows.start
        if not ok:
            return nominal, covariance, correction_report(Source.GPS, Outcome.REJECTED_FACTORIZATION, dim, 0.0, gate)
        Z = gps_sigma_measurements(chi)[:, rows]
        z = np.concatenate([record.position_world, record.velocity_world])[rows]
        R = _block(Sp, Sv)[rows, rows]
        res = self._unscented(nominal, covariance, Z, z, R, gate, chi)
        return self._finish(nominal, covariance, res, Source.GPS, dim, gate)

    def _correct_flow(self, nominal, covariance, record, gate, mode="flow"):
        Sv, sr = self._measurement_covariances_flow(record)
        chi, ok = self._sigma_points(nominal, covariance)
        if not ok:
            return nominal, covariance, correction_report(Source.OPTICAL_FLOW, Outcome.REJECTED_FACTORIZATION, 3, 0.0, gate)
        Z = np.empty((SIGMA_COUNT, 3))  # the compiled optical_flow_sigma_measurements (estimators.tick_kernel)
        plane = self._plane
        usable = tick_kernel.flow_sigma_measurements(chi, plane.normal_world, float(plane.offset_m),
                                                     FLOW_BORESIGHT_BODY, Z)
        if not usable:
            return nominal, covariance, correction_report(Source.OPTICAL_FLOW, Outcome.REJECTED_COVARIANCE, 3, 0.0, gate)
        z = np.array([record.velocity_body[0], record.velocity_body[1], record.ground_distance_m])
        R = eskf.optical_flow_covariance(Sv, sr)
        res = self._unscented(nominal, covariance, Z, z, R, gate, chi)
        return self._finish(nominal, covariance, res, Source.OPTICAL_FLOW, 3, gate)

    _common_kind = common_tick.UKF

    def _common_prediction(self, state, dt, imu):
        """The prediction of a common tick as in :meth:`_step`: propagated, and held on the ground when it
        succeeded."""
        x, P, predicted = self._propagate(state.nominal, state.covariance, dt, imu.angular_velocity_body,
                                          imu.specific_force_body)
        if predicted:
            x = self._held_on_ground(state, x)
        return x, P, predicted

    def _step(self, reset, imu, aiding):
        s: EstimatorState = self._state
        T = self.sample_period_s
        adm = admit_imu(s, imu, T)
        modes = [self._step_mode(i, rec) if rec.valid and rec.fresh else None for i, rec in enumerate(aiding)]
        invalid, rejected = count_samples(s, imu, aiding, adm.finite)
        accepted = list(s.accepted_counts)
        ratios = list(s.test_ratios)
        src_c = list(s.source_consecutive)
        runs = RejectionRuns(s)
        reports = list(s.last_reports)
        x, P = s.nominal, s.covariance
        predicted = integrated = held = False
        initialized = True
        seeded = False
        reset_source = Source.NONE
        window, stationary, hold_count = s.imu_window, s.stationary, s.ground_hold_ticks
        reference = s.landed_reference
        last_aided = s.last_aided_s
        time_s = adm.time_s
        if reset or not s.initialized:
            init = self._initial_state(aiding, first_fix=False)
            initialized = init is not None
            if initialized:
                x, seeded = init
                P = self._initial_covariance
            runs.clear()
            time_s = imu.timestamp_s if adm.finite and adm.usable else math.nan
            window, stationary, reference = NO_WINDOW, False, ()
        elif adm.usable:
            x1, P1, ok = self._propagate(x, P, adm.interval_s, imu.angular_velocity_body, imu.specific_force_body)
            if ok:
                x, P = self._held_on_ground(s, x1), P1
                predicted = integrated = True
                accepted[0] += 1
            else:
                rejected[0] += 1
        elif adm.coast:
            x, P = self._coast(s, x, P, adm)
            x = self._held_on_ground(s, x)
            integrated = True
        report = NOT_ATTEMPTED
        flags = {}
        if initialized and not seeded:
            for i, (sensor, rec, mode) in enumerate(zip(AIDING_SENSORS, aiding, modes)):  # one correction, by priority
                if mode is not None:
                    x, P, report, flags, evidence = self._fuse(i, x, P, rec, mode)
                    if s.initialized and not reset:
                        x, P, was_reset = self._reset_policy(i, x, P, rec, mode, evidence, runs, time_s)
                        if was_reset:
                            reset_source = sensor.source
                            flags.update(dict.fromkeys(sensor.modes[mode], True))
                    reports[i] = report
                    break
        if report.source != Source.NONE:
            tally_correction(report, src_c, ratios, accepted, rejected)
        if initialized and s.initialized and not reset:
            last_aided, aided = self._aided(s, bool(flags), time_s)
            landed = self._landed_mode(s, x, P, imu, adm.usable, runs.rejecting, aided)
            x, P, window, stationary, reference = landed.nominal, landed.covariance, landed.window, \
                landed.stationary, landed.reference
            held = landed.held
            hold_count += int(held)
        x = checks.readonly(x) if x.flags.writeable else x
        P = checks.readonly(P) if P.flags.writeable else P
        worst = max(src_c)
        status = pack_status(
            initialized=initialized, prediction_accepted=predicted, **flags,
            consecutive_rejected_corrections=worst, rejection_elapsed_s=T * worst, **consecutive_rejections(src_c),
            correction_outcome=int(report.outcome), correction_source=int(report.source),
            correction_dimension=report.dimension, normalized_innovation_squared=report.nis,
            recovery_stage=int(Recovery.NOMINAL), imu_payload_held=not adm.finite,
            anchor_source=int(report.source),
            accepted_counts=tuple(accepted), rejected_counts=tuple(rejected), invalid_counts=tuple(invalid),
            innovation_test_ratios=tuple(ratios),
            **self._recovery_status(adm, integrated, reset_source, stationary, held, hold_count, reports,
                                    runs),
        )
        state = EstimatorState.make(
            nominal=x, covariance=P, initialized=initialized, consecutive=worst, elapsed_s=T * worst,
            source_consecutive=tuple(src_c), anchor_source=int(report.source),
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


def _block(A, B) -> np.ndarray:
    out = np.zeros((6, 6))
    out[:3, :3] = A
    out[3:, 3:] = B
    return out
