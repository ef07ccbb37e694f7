"""The UKF's float hot path, compiled: sigma points, the unscented prediction and correction.

:func:`sigma_points` is :func:`estimators.ukf.sigma_points`, :func:`predict` is
:func:`estimators.ukf.predict` (31 points through the held-input strapdown map, the manifold mean,
the weighted covariance and Simpson's ``Q_d`` at the mean), :func:`correct` is
:func:`estimators.ukf.correct_unscented`. The batch manifold maps follow
:mod:`estimators._manifold` formula for formula (its 5-term series below ``t^2 = 1e-2``, its
quaternion exponential and logarithm, the sign of the injected quaternion kept), the single-state
injection and the reset are :mod:`estimators.eskf_kernel`'s, so kernel and generic code agree to
rounding: a test compares them on random states to 1e-12 relative. The generic functions stay the
definition; :class:`estimators.ukf.UkfEstimator` calls these on its float hot path. numba nopython,
on-disk cache.

``weights`` is :mod:`estimators.ukf`'s ``[sigma scale sqrt(n + lambda), outer weight W_i, central
covariance weight W_0^c, mean iterations]`` (the UKF module owns the numbers; 31 points for n = 15).
"""

from __future__ import annotations

import math

import numpy as np

from systems.jit import F8, I8, IN1, IN2, OUT1, OUT2, assign1, assign2, kernel, mm, mm_t, mv, t_mm

from . import eskf_kernel as ek

_SWITCH_T2 = 1e-2
"""The batch maps' series switch (:mod:`estimators._manifold`)."""


@kernel(inner=True)
def _series(a0, a1, a2, a3, a4, t2):
    return a0 + t2 * (a1 + t2 * (a2 + t2 * (a3 + t2 * a4)))


@kernel(inner=True)
def _c123(t2):
    """``(1-cos t)/t^2, (t-sin t)/t^3, (t^2/2+cos t-1)/t^4`` as :func:`estimators._manifold.coefficients`."""
    if t2 < _SWITCH_T2:
        return (_series(1 / 2, -1 / 24, 1 / 720, -1 / 40320, 1 / 3628800, t2),
                _series(1 / 6, -1 / 120, 1 / 5040, -1 / 362880, 1 / 39916800, t2),
                _series(1 / 24, -1 / 720, 1 / 40320, -1 / 3628800, 1 / 479001600, t2))
    t = math.sqrt(t2)
    s, c = math.sin(t), math.cos(t)
    return (1.0 - c) / t2, (t - s) / (t2 * t), (0.5 * t2 + c - 1.0) / (t2 * t2)


@kernel(inner=True)
def _half_cot(t2):
    if t2 < _SWITCH_T2:
        return _series(1 / 12, 1 / 720, 1 / 30240, 1 / 1209600, 1 / 47900160, t2)
    t = math.sqrt(t2)
    return 1.0 / t2 - math.sin(t) / ((1.0 - math.cos(t)) * 2.0 * t)


@kernel(inner=True)
def _quat_exp(v0, v1, v2, out):
    """:func:`estimators._manifold.quat_exp` of one rotation vector."""
    t = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    out[0] = math.cos(0.5 * t)
    h = 1e-20 if t == 0.0 else 0.5 * t
    k = 0.5 * math.sin(h) / h
    out[1], out[2], out[3] = k * v0, k * v1, k * v2


@kernel(inner=True)
def _quat_log(q, out):
    """:func:`estimators._manifold.quat_log` of one quaternion into ``out`` (3)."""
    w = q[0]
    aw = abs(w)
    n2 = q[1] * q[1] + q[2] * q[2] + q[3] * q[3]
    if n2 >= 1e-16:
        n = math.sqrt(n2)
        k = math.copysign(2.0, w) * math.atan2(n, aw) / n
    else:
        k = math.copysign(1.0, w) * (2.0 / aw * (1.0 - n2 / (3.0 * aw * aw)))
    out[0], out[1], out[2] = k * q[1], k * q[2], k * q[3]


@kernel(inner=True)
def _batch_inject(x, sigma, out):
    """Rows ``x [+] sigma_i`` (:func:`estimators._manifold.inject`: the quaternion sign kept) into ``out`` (N, 16)."""
    R = np.empty((3, 3))
    ek.to_matrix(x[6:10], R)
    J = np.empty((3, 3))
    dq = np.empty(4)
    for n in range(sigma.shape[0]):
        d = sigma[n]
        p0, p1, p2 = d[6], d[7], d[8]
        c1, c2, _ = _c123(p0 * p0 + p1 * p1 + p2 * p2)
        ek._polynomial(p0, p1, p2, 1.0, c1, c2, J)
        for b in range(2):
            t0 = J[0, 0] * d[3 * b] + J[0, 1] * d[3 * b + 1] + J[0, 2] * d[3 * b + 2]
            t1 = J[1, 0] * d[3 * b] + J[1, 1] * d[3 * b + 1] + J[1, 2] * d[3 * b + 2]
            t2 = J[2, 0] * d[3 * b] + J[2, 1] * d[3 * b + 1] + J[2, 2] * d[3 * b + 2]
            for i in range(3):
                out[n, 3 * b + i] = x[3 * b + i] + (R[i, 0] * t0 + R[i, 1] * t1 + R[i, 2] * t2)
        _quat_exp(p0, p1, p2, dq)
        ek.product(x[6:10], dq, out[n, 6:10])
        ek.normalize(out[n, 6:10])
        for i in range(10, 16):
            out[n, i] = x[i] + d[i - 1]


@kernel((IN1, IN2, I8, OUT2), inner=True)
def _local_error(r, chi, first, out):
    """Rows ``[Log(X_r^-1 X_i); db_g; db_a]`` of ``chi[first:]`` (:func:`estimators._manifold.local_error`)."""
    R = np.empty((3, 3))
    ek.to_matrix(r[6:10], R)
    rc = np.empty(4)
    rc[0], rc[1], rc[2], rc[3] = r[6], -r[7], -r[8], -r[9]
    dq = np.empty(4)
    phi = np.empty(3)
    Ji = np.empty((3, 3))
    for n in range(first, chi.shape[0]):
        row = n - first
        ek.product(rc, chi[n, 6:10], dq)
        _quat_log(dq, phi)
        hc = _half_cot(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2])
        ek._polynomial(phi[0], phi[1], phi[2], 1.0, -0.5, hc, Ji)  # J_l(phi)^-1
        for b in range(2):
            d0, d1, d2 = chi[n, 3 * b] - r[3 * b], chi[n, 3 * b + 1] - r[3 * b + 1], chi[n, 3 * b + 2] - r[3 * b + 2]
            l0 = R[0, 0] * d0 + R[1, 0] * d1 + R[2, 0] * d2  # R^T d
            l1 = R[0, 1] * d0 + R[1, 1] * d1 + R[2, 1] * d2
            l2 = R[0, 2] * d0 + R[1, 2] * d1 + R[2, 2] * d2
            for i in range(3):
                out[row, 3 * b + i] = Ji[i, 0] * l0 + Ji[i, 1] * l1 + Ji[i, 2] * l2
        out[row, 6], out[row, 7], out[row, 8] = phi[0], phi[1], phi[2]
        for i in range(9, 15):
            out[row, i] = chi[n, i + 1] - r[i + 1]


@kernel((IN1, IN2, F8, IN1, OUT2))
def sigma_points(x, P, limit, weights, chi):
    """The 31 sigma states ``x [+] sigma_i`` into ``chi`` (31, 16); False (``chi`` rows = ``x``) when ``sym(P)``
    is not finite or not positive definite (:func:`estimators.ukf.sigma_points`)."""
    S = P.copy()
    ek.symmetrize(S)
    n = S.shape[0]
    ok = True
    for i in range(n):
        for j in range(n):
            ok = ok and abs(S[i, j]) < limit
    L = ek.cholesky(S, 0.0) if ok else np.empty((0, 0))
    if L.shape[0] == 0:
        for k in range(chi.shape[0]):
            assign1(chi[k, :], x)
        return False
    sigma = np.zeros((2 * n + 1, n))
    scale = weights[0]
    for i in range(n):
        for j in range(n):
            sigma[1 + i, j] = scale * L[j, i]
            sigma[1 + n + i, j] = -scale * L[j, i]
    _batch_inject(x, sigma, chi)
    return True


@kernel(inner=True)
def _strapdown(chi, w_m, f_m, g, dt, out):
    """Every row through the held-input step (:func:`estimators._manifold.predict_nominal`), own biases."""
    R = np.empty((3, 3))
    dq = np.empty(4)
    for n in range(chi.shape[0]):
        x = chi[n]
        w0, w1, w2 = (w_m[0] - x[10]) * dt, (w_m[1] - x[11]) * dt, (w_m[2] - x[12]) * dt
        f0, f1, f2 = f_m[0] - x[13], f_m[1] - x[14], f_m[2] - x[15]
        c1, c2, c3 = _c123(w0 * w0 + w1 * w1 + w2 * w2)
        k0, k1, k2 = ek._cross(w0, w1, w2, f0, f1, f2)  # K f
        kk0, kk1, kk2 = ek._cross(w0, w1, w2, k0, k1, k2)  # K^2 f
        gv0, gv1, gv2 = (f0 + c1 * k0 + c2 * kk0) * dt, (f1 + c1 * k1 + c2 * kk1) * dt, (f2 + c1 * k2 + c2 * kk2) * dt
        dt2 = dt * dt
        gp0, gp1, gp2 = ((0.5 * f0 + c2 * k0 + c3 * kk0) * dt2, (0.5 * f1 + c2 * k1 + c3 * kk1) * dt2,
                         (0.5 * f2 + c2 * k2 + c3 * kk2) * dt2)
        ek.to_matrix(x[6:10], R)
        for i in range(3):
            dv = R[i, 0] * gv0 + R[i, 1] * gv1 + R[i, 2] * gv2
            dp = R[i, 0] * gp0 + R[i, 1] * gp1 + R[i, 2] * gp2
            out[n, i] = x[i] + x[3 + i] * dt + (0.5 * dt * dt) * g[i] + dp
            out[n, 3 + i] = x[3 + i] + g[i] * dt + dv
        _quat_exp(w0, w1, w2, dq)
        ek.product(x[6:10], dq, out[n, 6:10])
        ek.normalize(out[n, 6:10])
        for i in range(10, 16):
            out[n, i] = x[i]


@kernel(inner=True)
def _weighted_covariance(e, weights, out):
    """``W_0^c e_0 e_0^T + W sum_{i>=1} e_i e_i^T`` of the rows of ``e`` into ``out``."""
    n, m = e.shape
    outer = np.empty((n - 1, m))
    for k in range(n - 1):
        for i in range(m):
            outer[k, i] = e[1 + k, i]
    sum_outer = t_mm(outer, outer)
    for i in range(m):
        for j in range(m):
            out[i, j] = weights[2] * e[0, i] * e[0, j] + weights[1] * sum_outer[i, j]


@kernel((IN1, IN2, IN1, IN1, IN1, F8, IN2, IN1, IN2, IN1, OUT1, OUT2))
def predict(x, P, w_m, f_m, g, dt, gqg, weights, table, scalars, x_out, P_out):
    """One unscented prediction (:func:`estimators.ukf.predict`) into ``x_out``, ``P_out``; False (outputs = inputs)
    when ``P`` cannot be factorised."""
    count = 2 * P.shape[0] + 1
    chi = np.empty((count, 16))
    if not sigma_points(x, P, scalars[2], weights, chi):
        assign1(x_out, x)
        assign2(P_out, P)
        return False
    moved = np.empty((count, 16))
    _strapdown(chi, w_m, f_m, g, dt, moved)
    mean = moved[0].copy()
    e = np.empty((count - 1, 15))
    step = np.empty(15)
    for _ in range(int(weights[3])):
        _local_error(mean, moved, 1, e)
        for j in range(15):
            acc = 0.0
            for i in range(count - 1):
                acc += e[i, j]
            step[j] = weights[1] * acc
        nxt = np.empty(16)
        ek.inject(mean, step, table, scalars, nxt)
        mean = nxt
    errors = np.empty((count, 15))
    _local_error(mean, moved, 0, errors)
    Pp = np.empty((15, 15))
    _weighted_covariance(errors, weights, Pp)
    w = np.empty(3)
    f = np.empty(3)
    for i in range(3):
        w[i] = w_m[i] - mean[10 + i]
        f[i] = f_m[i] - mean[13 + i]
    _, Qd = ek.transitions(w, f, dt, gqg)
    assign1(x_out, mean)
    for i in range(15):
        for j in range(15):
            P_out[i, j] = Pp[i, j] + Qd[i, j]
    ek.symmetrize(P_out)
    return True


@kernel((IN1, IN2, IN2, IN1, IN2, F8, IN2, IN1, IN2, IN1, OUT1, OUT2))
def correct(x, P, Z, z, Rm, gate, chi, weights, table, scalars, x_out, P_out):
    """The unscented correction (:func:`estimators.ukf.correct_unscented`) with the sigma states ``chi`` of
    ``(x, P)`` and their measurements ``Z`` (31, m) into ``x_out``, ``P_out``; returns ``(outcome, NIS,
    largest normalised residual, its row)`` (rejected: outputs = inputs)."""
    limit, eps = scalars[2], scalars[4]
    assign1(x_out, x)
    assign2(P_out, P)
    m = z.shape[0]
    count = Z.shape[0]
    usable = True
    for i in range(m):
        usable = usable and abs(z[i]) < limit and 0.0 < Rm[i, i] < limit
        for j in range(m):
            usable = usable and abs(Rm[i, j]) < limit
        for k in range(count):
            usable = usable and abs(Z[k, i]) < limit
    if not usable:
        return ek.REJECTED_COVARIANCE, 0.0, 0.0, 0
    z_bar = np.zeros(m)
    for k in range(1, count):
        for i in range(m):
            z_bar[i] += Z[k, i]
    r = np.empty(m)
    for i in range(m):
        z_bar[i] *= weights[1]
        r[i] = z[i] - z_bar[i]
        if not abs(r[i]) < limit:
            return ek.REJECTED_COVARIANCE, 0.0, 0.0, 0
    dZ = np.empty((count, m))
    for k in range(count):
        for i in range(m):
            dZ[k, i] = Z[k, i] - z_bar[i]
    S = np.empty((m, m))
    _weighted_covariance(dZ, weights, S)
    for i in range(m):
        for j in range(m):
            S[i, j] = Rm[i, j] + S[i, j]
    ek.symmetrize(S)
    e = np.empty((count - 1, 15))
    _local_error(x, chi, 1, e)
    dZ1 = np.empty((count - 1, m))
    for k in range(count - 1):
        for i in range(m):
            dZ1[k, i] = dZ[1 + k, i]
    Pxz = t_mm(e, dZ1)  # times W, in place
    for i in range(15):
        for j in range(m):
            Pxz[i, j] = weights[1] * Pxz[i, j]
    B = np.empty((m, 16))
    for i in range(m):
        for j in range(15):
            B[i, j] = Pxz[j, i]
        B[i, 15] = r[i]
    biggest = 1e-30
    for i in range(m):
        for j in range(16):
            if not math.isfinite(B[i, j]):
                return ek.REJECTED_FACTORIZATION, 0.0, 0.0, 0
        for j in range(m):
            if not math.isfinite(S[i, j]):
                return ek.REJECTED_FACTORIZATION, 0.0, 0.0, 0
        biggest = max(biggest, abs(S[i, i]))
    L = ek.cholesky(S, m * eps * biggest)
    if L.shape[0] == 0:
        return ek.REJECTED_FACTORIZATION, 0.0, 0.0, 0
    sol = ek.solve(L, B)
    nis, worst, row = ek.innovation(S, sol, r)
    if not ek.gate_passes(nis, m, gate, limit):
        return ek.REJECTED_GATE, nis, worst, row
    K = ek.gain(sol, r, x, table, scalars, x_out)
    KPxz = mm_t(K, Pxz)
    Pp = mm_t(mm(K, S), K)  # then P - K Pxz^T - (K Pxz^T)^T + K S K^T, in place
    for i in range(15):
        for j in range(15):
            Pp[i, j] = P[i, j] - KPxz[i, j] - KPxz[j, i] + Pp[i, j]
    ek.symmetrize(Pp)
    ek.reset(mv(K, r), Pp, table, scalars, P_out)
    return ek.ACCEPTED, nis, worst, row
