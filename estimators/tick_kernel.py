"""The float bookkeeping of one estimator tick, compiled: publication, the GPS correction, the landed-mode test.

Each kernel is the float form of a generic function it is tested against (random states, 1e-12
relative), so there is one behaviour; the filters call the kernels on their float hot path:

* :func:`publish` is :func:`estimators.status.navigation_estimate` for a finite state (the caller
  publishes the invalid record when it returns False);
* :func:`gps_measurement` is :func:`estimators.eskf.gps_measurement` (the filter then corrects with the
  compiled :func:`estimators.eskf_kernel.correct`; a kernel calling it would compile the whole correction
  again on the first run);
* :func:`landed_test` is :func:`estimators.strapdown.landed_test`, the statistics of the landed mode
  over the IMU window, and :func:`window_append` its window's update;
* :func:`flow_measurement` is :func:`estimators.eskf.optical_flow_measurement`, :func:`flow_sigma_measurements` is
  :func:`estimators.ukf.optical_flow_sigma_measurements`;
* :func:`limit_covariance` is :func:`estimators.eskf.limit_covariance`;
* :func:`below` is :func:`estimators.error_state.finite` of one array (every entry below the limit in
  magnitude).

Compiled under the project's policy (:func:`systems.jit.kernel`). Layouts as in :mod:`estimators.eskf_kernel`.
:func:`publish` states its types: the compiled common tick (:func:`estimators.common_tick.book_tick`) calls the
same single version the filters call from Python.
"""

from __future__ import annotations

import math

import numpy as np

from systems import navigation_kernel
from systems.jit import BOOL, F8, I8, IN1, IN2, OUT1, OUT2, kernel, mm, t_mm

from . import eskf_kernel as ek
from .error_state import RANGE_DENOMINATOR_LIMIT

GPS_JOINT, GPS_POSITION, GPS_VELOCITY = 0, 1, 2
"""The GPS correction modes of :func:`gps_measurement` (``joint``, ``position``, ``velocity``)."""


@kernel((IN1, IN1, IN1, IN1, F8, BOOL, F8, F8, OUT1))
def publish(x, w_m, f_m, g, t, valid, sequence, limit, out):
    """The NAVIGATION_ESTIMATE of nominal ``x`` with the measured rates into ``out`` (34); False (``out`` untouched)
    when the state, the bias-corrected rates or the quaternion are not usable (entries not below ``limit``)."""
    for i in range(10):
        if not abs(x[i]) < limit:
            return False
    w = np.empty(3)
    f = np.empty(3)
    for i in range(3):
        w[i] = w_m[i] - x[10 + i]
        f[i] = f_m[i] - x[13 + i]
        if not (abs(w[i]) < limit and abs(f[i]) < limit):
            return False
    if not x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9] > 1e-12:
        return False
    R = np.empty((3, 3))
    ek.to_matrix(x[6:10], R)
    a = np.empty(3)
    for i in range(3):
        a[i] = R[i, 0] * f[0] + R[i, 1] * f[1] + R[i, 2] * f[2] + g[i]
    navigation_kernel.record(t, 1.0 if valid else 0.0, sequence, x[0:3], x[3:6], a, x[6:10], w, out)
    return True


@kernel((IN2, IN1, IN1, IN2, I8, I8, F8, OUT1, OUT2, OUT2), inner=True)
def _gps_block(R, x, measured, cov, column, row, limit, r, H, Rm):
    """Rows ``row .. row + 2``: residual ``R^T (m - x[column:])`` (NaN when ``m`` is not finite), the selector
    ``H`` and ``R^T cov R`` (NaN when ``cov`` is not finite)."""
    usable = True
    for i in range(3):
        usable = usable and abs(measured[i]) < limit
    for i in range(3):
        if usable:
            r[row + i] = (R[0, i] * (measured[0] - x[column]) + R[1, i] * (measured[1] - x[column + 1])
                          + R[2, i] * (measured[2] - x[column + 2]))
        else:
            r[row + i] = np.nan
        H[row + i, column + i] = 1.0
    usable = True
    for i in range(3):
        for j in range(3):
            usable = usable and abs(cov[i, j]) < limit
    C = mm(t_mm(R, cov), R) if usable else np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            Rm[row + i, row + j] = C[i, j] if usable else np.nan


@kernel()
def gps_measurement(x, position, velocity, position_covariance, velocity_covariance, mode, limit, r, H, Rm):
    """The ``(r, H, R)`` of a GPS fix in ``mode`` (:data:`GPS_JOINT`, ...) into ``r`` (m), ``H`` (m x 15, zeros on
    entry) and ``Rm`` (m x m, zeros on entry), ``m`` 6 joint, else 3 (:func:`estimators.eskf.gps_measurement`)."""
    R = np.empty((3, 3))
    ek.to_matrix(x[6:10], R)
    if mode != GPS_VELOCITY:
        _gps_block(R, x, position, position_covariance, 0, 0, limit, r, H, Rm)
    if mode != GPS_POSITION:
        _gps_block(R, x, velocity, velocity_covariance, 3, r.shape[0] - 3, limit, r, H, Rm)


@kernel(inner=True)
def _column_mean(a, first, last, column):
    s = 0.0
    for k in range(first, last):
        s += a[k, column]
    return s / (last - first)


@kernel()
def landed_test(window, stationary, reference, f, w, x, up, height, sigma, gyro_sigma, gyroscope_limit,
                std_factor, maximum_height, maximum_speed, recent, reference_out):
    """:func:`estimators.strapdown.landed_test`: ``(landed, drop)``; the world specific force the vehicle rests
    with into ``reference_out`` (3; ``reference`` kept when already stationary)."""
    n = window.shape[0]
    R = np.empty((3, 3))
    ek.to_matrix(x[6:10], R)
    sigma_w = max(sigma[0], max(sigma[1], sigma[2]))
    drop = False
    landed = True
    if stationary:
        first = max(0, n - recent)
        count = n - first
        for case in range(2):
            fb = np.empty(3)
            if case == 0:
                k = 4.0
                for i in range(3):
                    fb[i] = f[i]
            else:
                k = 3.0 / math.sqrt(count)
                for i in range(3):
                    fb[i] = _column_mean(window, first, n, 3 + i)
            change = np.empty(3)
            for i in range(3):
                change[i] = R[i, 0] * fb[0] + R[i, 1] * fb[1] + R[i, 2] * fb[2] - reference[i]
            vertical = up[0] * change[0] + up[1] * change[1] + up[2] * change[2]
            h2 = 0.0
            for i in range(3):
                d = change[i] - vertical * up[i]
                h2 += d * d
            horizontal = math.sqrt(h2)
            landed = landed and vertical <= k * sigma_w and horizontal <= k * math.sqrt(2.0) * sigma_w
            drop = drop or vertical < -k * sigma_w
        for i in range(3):
            rate = abs(_column_mean(window, first, n, i) - x[10 + i])
            landed = landed and rate <= gyroscope_limit
        for i in range(3):
            landed = landed and abs(w[i] - x[10 + i]) <= gyroscope_limit + 4.0 * gyro_sigma[i]
        for i in range(3):
            reference_out[i] = reference[i]
        return landed, drop
    for i in range(3):
        landed = landed and abs(_column_mean(window, 0, n, i) - x[10 + i]) <= gyroscope_limit
    for i in range(3):
        mean = _column_mean(window, 0, n, 3 + i)
        s = 0.0
        for k in range(n):
            d = window[k, 3 + i] - mean
            s += d * d
        landed = landed and math.sqrt(s / (n - 1)) <= std_factor * sigma[i]
    for i in range(3):
        jump = abs(window[n - 1, 3 + i] - _column_mean(window, 0, n - 1, 3 + i))
        landed = landed and jump <= 4.0 * sigma[i] * math.sqrt(1.0 + 1.0 / (n - 1))
    landed = landed and height <= maximum_height
    v2 = 0.0
    for i in range(3):
        v = _column_mean(window, 0, n, 6 + i)
        v2 += v * v
    landed = landed and math.sqrt(v2) <= maximum_speed
    if landed:
        fm = np.empty(3)
        for i in range(3):
            fm[i] = _column_mean(window, 0, n, 3 + i)
        for i in range(3):
            reference_out[i] = R[i, 0] * fm[0] + R[i, 1] * fm[1] + R[i, 2] * fm[2]
    return landed, drop


@kernel()
def below(a, limit):
    """Every entry of ``a`` below ``limit`` in magnitude (False for NaN and +-Inf)."""
    for v in a.flat:
        if not abs(v) < limit:
            return False
    return True


@kernel()
def limit_covariance(P, bounds, out):
    """``D P D`` (:func:`estimators.eskf.limit_covariance`) into ``out`` when a variance exceeds its bound; False
    (``out`` untouched) when none does."""
    n = P.shape[0]
    above = False
    for i in range(n):
        above = above or P[i, i] > bounds[i]
    if not above:
        return False
    D = np.empty(n)
    for i in range(n):
        D[i] = math.sqrt(bounds[i] / max(P[i, i], bounds[i]))
    for i in range(n):
        for j in range(n):
            out[i, j] = P[i, j] * (D[i] * D[j])
    ek.symmetrize(out)
    return True


@kernel()
def window_append(window, length, w, f, v):
    """The landed mode's IMU window after a sample: the newest ``length - 1`` rows of ``window`` and ``(w, f, v)``."""
    keep = min(window.shape[0], length - 1)
    out = np.empty((keep + 1, 9))
    first = window.shape[0] - keep
    for k in range(keep):
        for i in range(9):
            out[k, i] = window[first + k, i]
    for i in range(3):
        out[keep, i], out[keep, 3 + i], out[keep, 6 + i] = w[i], f[i], v[i]
    return out


@kernel()
def flow_measurement(x, velocity, velocity_covariance, ground_distance, range_variance, normal, offset, boresight,
                     limit, r, H, Rm):
    """The ``(r, H, R)`` of a seed-era optical-flow sample to the terrain plane ``normal . p = offset`` into ``r``
    (3), ``H`` (3 x 15, zeros on entry) and ``Rm`` (3 x 3, zeros on entry)
    (:func:`estimators.eskf.optical_flow_measurement`)."""
    R = np.empty((3, 3))
    ek.to_matrix(x[6:10], R)
    vb = np.empty(3)
    nR = np.empty(3)
    for j in range(3):
        vb[j] = R[0, j] * x[3] + R[1, j] * x[4] + R[2, j] * x[5]
        nR[j] = normal[0] * R[0, j] + normal[1] * R[1, j] + normal[2] * R[2, j]
    den = nR[0] * boresight[0] + nR[1] * boresight[1] + nR[2] * boresight[2]
    r[:] = np.nan
    usable = abs(velocity[0]) < limit and abs(velocity[1]) < limit and abs(ground_distance) < limit
    if usable and abs(den) > RANGE_DENOMINATOR_LIMIT:
        rho = (offset - (normal[0] * x[0] + normal[1] * x[1] + normal[2] * x[2])) / den
        if math.isfinite(rho):
            r[0], r[1], r[2] = velocity[0] - vb[0], velocity[1] - vb[1], ground_distance - rho
            H[0, 3], H[1, 4] = 1.0, 1.0
            H[0, 7], H[0, 8] = -vb[2], vb[1]  # rows 0-1 of [v_b]x
            H[1, 6], H[1, 8] = vb[2], -vb[0]
            b0, b1, b2 = boresight[0], boresight[1], boresight[2]
            k = rho / den
            for j in range(3):
                H[2, j] = -nR[j] / den
            H[2, 6] = k * (nR[1] * b2 - nR[2] * b1)  # (n^T R [b]x)
            H[2, 7] = k * (nR[2] * b0 - nR[0] * b2)
            H[2, 8] = k * (nR[0] * b1 - nR[1] * b0)
    for i in range(2):
        for j in range(2):
            Rm[i, j] = velocity_covariance[i, j]
    Rm[2, 2] = range_variance


@kernel()
def flow_sigma_measurements(chi, normal, offset, boresight, Z):
    """:func:`estimators.ukf.optical_flow_sigma_measurements` into ``Z`` (N, 3): ``[(R_i^T v_i)[0:2]; range_i]``;
    False (ranges NaN) when a boresight is parallel to the plane."""
    R = np.empty((3, 3))
    usable = True
    for n in range(chi.shape[0]):
        ek.to_matrix(chi[n, 6:10], R)
        for j in range(2):
            Z[n, j] = chi[n, 3] * R[0, j] + chi[n, 4] * R[1, j] + chi[n, 5] * R[2, j]
        den = 0.0
        for i in range(3):
            den += (R[i, 0] * boresight[0] + R[i, 1] * boresight[1] + R[i, 2] * boresight[2]) * normal[i]
        usable = usable and abs(den) > RANGE_DENOMINATOR_LIMIT
        Z[n, 2] = (offset - (chi[n, 0] * normal[0] + chi[n, 1] * normal[1] + chi[n, 2] * normal[2])) / den \
            if usable else np.nan
    if not usable:
        Z[:, 2] = np.nan
    return usable
