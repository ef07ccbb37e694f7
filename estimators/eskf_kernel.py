"""The ESKF's float hot path, compiled: one prediction and one linear correction per nopython call.

:func:`predict` is :func:`estimators.eskf.predict` (the exact held-input strapdown step through
:func:`geometry.se23.exp_mixed`, the third-order transition ``Phi``, Simpson's ``Q_d`` and
``P <- sym(Phi P Phi^T + Q_d)``); :func:`correct` is :func:`estimators.eskf.correct_linear`
(admission, Cholesky solve of ``S`` with the same pivot test as :func:`geometry.linalg.solve_spd`,
NIS, largest normalised residual, gate, attitude trust region, :func:`~estimators.error_state.inject`,
Joseph update, reset ``P <- sym(J_r P J_r^T)``). Same formulas, same series branches
(:mod:`geometry._series` coefficients packed once by :func:`pack`), so the two agree to rounding:
a test compares them on random states to 1e-12 relative. The generic functions stay the one
definition for reading, verification and non-float scalars; :class:`estimators.eskf.EskfEstimator`
calls these kernels on its float hot path. Compiled by numba (nopython, on-disk cache).

Layouts: nominal ``[p (3), v (3), q_wxyz (4), b_g (3), b_a (3)]`` (16), tangent ``[dp, dv, phi, db_g,
db_a]`` (15), all in the filter's frames (world ENU positions and velocities, body FLU errors).
"""

from __future__ import annotations

import math

import numpy as np

from geometry import _series as series
from geometry import quaternion
from systems.jit import F8, I8, IN1, IN2, OUT1, OUT2, assign2, kernel, mm, mm_t, mv

from .error_state import FINITE_LIMIT, MAX_ATTITUDE_CORRECTION_RAD

# Rows of the packed series table (:func:`pack`).
_SINC, _ONE_MINUS_COS, _T_MINUS_SIN, _COS_REMAINDER, _Q3 = range(5)
_EPS = float(np.finfo(float).eps)


def pack() -> tuple[np.ndarray, np.ndarray]:
    """``(series coefficients (5, SERIES_TERMS), scalars)``: the trigonometric series of :mod:`geometry._series`
    (rows sinc, (1-cos)/t^2, (t-sin)/t^3, cos remainder, Barfoot's Q3) and ``[SERIES_T2, quaternion EXP_SERIES_T2,
    FINITE_LIMIT, MAX_ATTITUDE_CORRECTION_RAD, eps]``."""
    table = np.array([c.series for c in (series.SINC, series.ONE_MINUS_COS, series.T_MINUS_SIN,
                                         series.COS_REMAINDER, series.Q3)], dtype=float)
    scalars = np.array([series.SERIES_T2, quaternion.EXP_SERIES_T2, FINITE_LIMIT, MAX_ATTITUDE_CORRECTION_RAD, _EPS])
    return table, scalars


# --- scalar pieces -------------------------------------------------------------------------------


@kernel((IN2, I8, F8), inner=True)
def _horner(table, row, t2):
    n = table.shape[1]
    acc = table[row, n - 1]
    for k in range(n - 2, -1, -1):
        acc = acc * t2 + table[row, k]
    return acc


@kernel(inner=True)
def _coefficients(table, t2, series_t2):
    """``(sinc, (1-cos)/t^2, (t-sin)/t^3, cos remainder, Q3)`` at ``t^2`` (series below ``series_t2``)."""
    if t2 < series_t2:
        return (_horner(table, _SINC, t2), _horner(table, _ONE_MINUS_COS, t2), _horner(table, _T_MINUS_SIN, t2),
                _horner(table, _COS_REMAINDER, t2), _horner(table, _Q3, t2))
    t = math.sqrt(t2)
    s, c = math.sin(t), math.cos(t)
    return (s / t, (1.0 - c) / t ** 2, (t - s) / t ** 3, (0.5 * t ** 2 + c - 1.0) / t ** 4,
            (t * c + 2.0 * t - 3.0 * s) / (2.0 * t ** 5))


@kernel(inner=True)
def _polynomial(w0, w1, w2, c0, c1, c2, out):
    """``c0 I + c1 [w]x + c2 [w]x^2`` into ``out`` (3x3), as :func:`geometry.so3.polynomial`."""
    t2 = w0 * w0 + w1 * w1 + w2 * w2
    d = c0 - c2 * t2
    cx, cy, cz = c1 * w0, c1 * w1, c1 * w2
    xy, xz, yz = c2 * w0 * w1, c2 * w0 * w2, c2 * w1 * w2
    out[0, 0], out[0, 1], out[0, 2] = d + c2 * w0 * w0, xy - cz, xz + cy
    out[1, 0], out[1, 1], out[1, 2] = xy + cz, d + c2 * w1 * w1, yz - cx
    out[2, 0], out[2, 1], out[2, 2] = xz - cy, yz + cx, d + c2 * w2 * w2


@kernel((IN1, OUT2), inner=True)
def to_matrix(q, out):
    """The body-to-world matrix of ``q`` (raw Hamilton formula, :func:`geometry.quaternion.to_matrix`)."""
    a, b, c, d = q[0], q[1], q[2], q[3]
    aa, bb, cc, dd = a * a, b * b, c * c, d * d
    bc, ad, bd, ac, cd, ab = b * c, a * d, b * d, a * c, c * d, a * b
    out[0, 0], out[0, 1], out[0, 2] = aa + bb - cc - dd, 2 * (bc - ad), 2 * (bd + ac)
    out[1, 0], out[1, 1], out[1, 2] = 2 * (bc + ad), aa - bb + cc - dd, 2 * (cd - ab)
    out[2, 0], out[2, 1], out[2, 2] = 2 * (bd - ac), 2 * (cd + ab), aa - bb - cc + dd


@kernel((IN1, IN1, OUT1), inner=True)
def product(a, b, out):
    aw, ax, ay, az = a[0], a[1], a[2], a[3]
    bw, bx, by, bz = b[0], b[1], b[2], b[3]
    out[0] = aw * bw - ax * bx - ay * by - az * bz
    out[1] = aw * bx + ax * bw + ay * bz - az * by
    out[2] = aw * by - ax * bz + ay * bw + az * bx
    out[3] = aw * bz + ax * by - ay * bx + az * bw


@kernel(inner=True)
def _quaternion_exp(v0, v1, v2, exp_series_t2, out):
    """:func:`geometry.quaternion.exp`."""
    t2 = v0 * v0 + v1 * v1 + v2 * v2
    if t2 < exp_series_t2:
        w = 1.0 - t2 / 8.0
        s = 0.5 - t2 / 48.0
    else:
        t = math.sqrt(t2)
        w = math.cos(0.5 * t)
        s = math.sin(0.5 * t) / t
    out[0], out[1], out[2], out[3] = w, s * v0, s * v1, s * v2


@kernel(inner=True)
def normalize(q):
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for i in range(4):
        q[i] = q[i] / n


@kernel(inner=True)
def _canonical(q):
    if q[0] < 0.0:
        for i in range(4):
            q[i] = -q[i]


@kernel(inner=True)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@kernel(inner=True)
def _increment(rp, rv, w, b11, b12, b21, b22, table, series_t2, R, N):
    """``(R, N)`` of ``Gamma(xi, B)`` (:func:`geometry.se23._increment`): ``R`` (3x3), ``N = [v | p]`` (3x2)."""
    t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    sinc, c1, c2, c3, _ = _coefficients(table, t2, series_t2)
    k = ((1.0 + 0.5 * b11, 0.5 * b12, 0.5 * b21, 1.0 + 0.5 * b22),
         (c1 + c2 * b11, c2 * b12, c2 * b21, c1 + c2 * b22),
         (c2 + c3 * b11, c3 * b12, c3 * b21, c2 + c3 * b22))
    g = np.empty((3, 3))
    for j in range(2):
        for m in range(3):
            km = k[m]
            for i in range(3):
                g[m, i] = rv[i] * km[j] + rp[i] * km[2 + j]  # K[0][j] and K[1][j] of a 2x2 K
        wg1 = _cross(w[0], w[1], w[2], g[1, 0], g[1, 1], g[1, 2])
        wg2 = _cross(w[0], w[1], w[2], g[2, 0], g[2, 1], g[2, 2])
        wwg2 = _cross(w[0], w[1], w[2], wg2[0], wg2[1], wg2[2])
        for i in range(3):
            N[i, j] = g[0, i] + wg1[i] + wwg2[i]
    _polynomial(w[0], w[1], w[2], 1.0, sinc, c1, R)


# --- prediction ------------------------------------------------------------------------------------


@kernel(inner=True, inline=True)
def _nominal(x, w_m, f_m, g, dt, table, scalars, out):
    """:func:`estimators.eskf.predict_nominal` into ``out`` (16); returns the bias-corrected ``(omega, f)``."""
    series_t2 = scalars[0]
    w = np.empty(3)
    f = np.empty(3)
    for i in range(3):
        w[i] = w_m[i] - x[10 + i]
        f[i] = f_m[i] - x[13 + i]
    zero = np.zeros(3)
    wd, fd, gd = np.empty(3), np.empty(3), np.empty(3)
    for i in range(3):
        wd[i], fd[i], gd[i] = w[i] * dt, f[i] * dt, g[i] * dt
    R0 = np.empty((3, 3))
    to_matrix(x[6:10], R0)
    R_l, N_l = np.empty((3, 3)), np.empty((3, 2))
    R_r, N_r = np.empty((3, 3)), np.empty((3, 2))
    _increment(zero, fd, wd, 0.0, dt, 0.0, 0.0, table, series_t2, R_l, N_l)
    _increment(zero, gd, zero, -0.0, -dt, -0.0, -0.0, table, series_t2, R_r, N_r)
    R_r0 = mm(R_r, R0)
    VP = np.empty((3, 2))
    for i in range(3):
        VP[i, 0], VP[i, 1] = x[3 + i], x[i]
    M = mm(R_r, VP)
    for i in range(3):
        for j in range(2):
            M[i, j] += N_r[i, j]
    P1 = mm(R_r0, N_l)
    for i in range(3):  # (R_r [v0 | p0] + N_r)(I + B), B = [[0, dt], [0, 0]]
        P1[i, 0] += M[i, 0]
        P1[i, 1] += M[i, 0] * dt + M[i, 1]
    for i in range(3):
        out[i] = P1[i, 1]
        out[3 + i] = P1[i, 0]
    dq = np.empty(4)
    _quaternion_exp(wd[0], wd[1], wd[2], scalars[1], dq)
    product(x[6:10], dq, out[6:10])
    normalize(out[6:10])
    for i in range(10, 16):
        out[i] = x[i]
    return w, f


@kernel(inner=True)
def symmetrize(A):
    n = A.shape[0]
    for i in range(n):
        for j in range(i + 1, n):
            s = 0.5 * (A[i, j] + A[j, i])
            A[i, j] = s
            A[j, i] = s


@kernel(inner=True, inline=True)
def transitions(w, f, dt, gqg):
    """``(Phi(dt), Q_d)`` of the bias-corrected rates ``w``, ``f`` (:func:`estimators.eskf.continuous_transition`,
    the third-order ``Phi`` and Simpson's :func:`estimators.eskf.discrete_process_covariance`)."""
    A = np.zeros((15, 15))
    for i in range(3):
        A[i, 3 + i] = 1.0
        A[3 + i, 12 + i] = -1.0
        A[6 + i, 9 + i] = -1.0
    # W = -[w]x on the three diagonal blocks, -[f]x on (velocity, attitude)
    for b in range(3):
        o = 3 * b
        A[o + 0, o + 1], A[o + 0, o + 2] = w[2], -w[1]
        A[o + 1, o + 0], A[o + 1, o + 2] = -w[2], w[0]
        A[o + 2, o + 0], A[o + 2, o + 1] = w[1], -w[0]
    A[3, 7], A[3, 8] = f[2], -f[1]
    A[4, 6], A[4, 8] = -f[2], f[0]
    A[5, 6], A[5, 7] = f[1], -f[0]
    M = np.empty((15, 15))
    for i in range(15):
        for j in range(15):
            M[i, j] = A[i, j] * dt
    M2 = mm(M, M)
    M3 = mm(M2, M)
    Phi, Half = np.empty((15, 15)), np.empty((15, 15))
    for i in range(15):
        for j in range(15):
            Phi[i, j] = M[i, j] + M2[i, j] / 2.0 + M3[i, j] / 6.0
            Half[i, j] = M[i, j] / 2.0 + M2[i, j] / 8.0 + M3[i, j] / 48.0
    for i in range(15):
        Phi[i, i] += 1.0
        Half[i, i] += 1.0
    HQH = mm_t(mm(Half, gqg), Half)
    Qd = mm_t(mm(Phi, gqg), Phi)  # then (dt / 6) (gqg + 4 Half gqg Half^T + Phi gqg Phi^T), in place
    k = dt / 6.0
    for i in range(15):
        for j in range(15):
            Qd[i, j] = k * (gqg[i, j] + 4.0 * HQH[i, j] + Qd[i, j])
    symmetrize(Qd)
    return Phi, Qd


@kernel((IN1, IN2, IN1, IN1, IN1, F8, IN2, IN2, IN1, OUT1, OUT2))
def predict(x, P, w_m, f_m, g, dt, gqg, table, scalars, x_out, P_out):
    """One ESKF prediction (:func:`estimators.eskf.predict`) into ``x_out`` (16) and ``P_out`` (15x15)."""
    w, f = _nominal(x, w_m, f_m, g, dt, table, scalars, x_out)
    Phi, Qd = transitions(w, f, dt, gqg)
    PhiPPhi = mm_t(mm(Phi, P), Phi)
    for i in range(15):
        for j in range(15):
            P_out[i, j] = PhiPPhi[i, j] + Qd[i, j]
    symmetrize(P_out)


# --- correction ------------------------------------------------------------------------------------

ACCEPTED, REJECTED_NON_FINITE, REJECTED_GATE, REJECTED_FACTORIZATION, REJECTED_COVARIANCE = 1, 2, 3, 4, 5
"""Outcome codes of :func:`correct` (the values of :class:`estimators.status.Outcome`)."""


@kernel(inner=True)
def _q_matrix(rho, w, c1, c2, c3, out):
    """Barfoot's ``Q(rho, omega)`` (:func:`geometry._sek3.q_matrix`) into ``out`` (3x3)."""
    V = np.zeros((3, 3))
    V[0, 1], V[0, 2], V[1, 0], V[1, 2], V[2, 0], V[2, 1] = -rho[2], rho[1], rho[2], -rho[0], -rho[1], rho[0]
    O = np.zeros((3, 3))
    O[0, 1], O[0, 2], O[1, 0], O[1, 2], O[2, 0], O[2, 1] = -w[2], w[1], w[2], -w[0], -w[1], w[0]
    OV, VO = mm(O, V), mm(V, O)
    OVO = mm(OV, O)
    O_OV, VO_O, OVO_O, O_OVO = mm(O, OV), mm(VO, O), mm(OVO, O), mm(O, OVO)
    for i in range(3):
        for j in range(3):
            out[i, j] = (0.5 * V[i, j] + c1 * (OV[i, j] + VO[i, j] + OVO[i, j])
                         + c2 * (O_OV[i, j] + VO_O[i, j] - 3.0 * OVO[i, j]) + c3 * (OVO_O[i, j] + O_OVO[i, j]))


@kernel((IN1, IN1, IN2, IN1, OUT1), inner=True)
def inject(x, delta, table, scalars, out):
    """:func:`estimators.error_state.inject` into ``out`` (16)."""
    phi = delta[6:9]
    t2 = phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]
    _, c1, c2, _, _ = _coefficients(table, t2, scalars[0])
    J = np.empty((3, 3))
    _polynomial(phi[0], phi[1], phi[2], 1.0, c1, c2, J)
    R = np.empty((3, 3))
    to_matrix(x[6:10], R)
    tp = mv(R, mv(J, delta[0:3]))
    tv = mv(R, mv(J, delta[3:6]))
    dq = np.empty(4)
    _quaternion_exp(phi[0], phi[1], phi[2], scalars[1], dq)
    _canonical(dq)
    for i in range(3):
        out[i] = x[i] + tp[i]
        out[3 + i] = x[3 + i] + tv[i]
    product(x[6:10], dq, out[6:10])
    _canonical(out[6:10])
    normalize(out[6:10])
    for i in range(10, 16):
        out[i] = x[i] + delta[i - 1]


@kernel(inner=True, inline=True)
def reset_jacobian(delta, table, scalars):
    """``J_r(delta[0:9]) = J_l(-delta[0:9])`` of SE_2(3) (9x9, :func:`geometry.se23.right_jacobian`)."""
    w, rho_p, rho_v = np.empty(3), np.empty(3), np.empty(3)
    for i in range(3):
        rho_p[i], rho_v[i], w[i] = -delta[i], -delta[3 + i], -delta[6 + i]
    t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    _, c1, c2, c3, q3 = _coefficients(table, t2, scalars[0])
    J = np.zeros((9, 9))
    Jl = np.empty((3, 3))
    _polynomial(w[0], w[1], w[2], 1.0, c1, c2, Jl)
    for b in range(3):
        assign2(J[3 * b:3 * b + 3, 3 * b:3 * b + 3], Jl)
    Q = np.empty((3, 3))
    _q_matrix(rho_p, w, c2, c3, q3, Q)
    assign2(J[0:3, 6:9], Q)
    _q_matrix(rho_v, w, c2, c3, q3, Q)
    assign2(J[3:6, 6:9], Q)
    return J


@kernel(inner=True)
def cholesky(S, threshold):
    """Lower Cholesky factor of ``S`` (m x m), or an empty array when a pivot is not above ``threshold``."""
    m = S.shape[0]
    L = np.zeros((m, m))
    for j in range(m):
        d = S[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > threshold:
            return np.empty((0, 0))
        L[j, j] = math.sqrt(d)
        for i in range(j + 1, m):
            s = S[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    return L


@kernel(inner=True)
def solve(L, B):
    """``L L^T X = B`` by forward and back substitution."""
    m, n = B.shape
    X = B.copy()
    for c in range(n):
        for i in range(m):
            s = X[i, c]
            for k in range(i):
                s -= L[i, k] * X[k, c]
            X[i, c] = s / L[i, i]
        for i in range(m - 1, -1, -1):
            s = X[i, c]
            for k in range(i + 1, m):
                s -= L[k, i] * X[k, c]
            X[i, c] = s / L[i, i]
    return X


@kernel(inner=True, inline=True)
def innovation(S, sol, r):
    """``(NIS, largest |r_i| / sqrt(S_ii), its row)`` from the solution ``sol = S^-1 [.. | r]`` (last column)."""
    m = r.shape[0]
    nis = 0.0
    for i in range(m):
        nis += r[i] * sol[i, sol.shape[1] - 1]
    worst, row = 0.0, 0
    positive = True
    for i in range(m):
        positive = positive and S[i, i] > 0.0
    if positive:
        for i in range(m):
            z = abs(r[i]) / math.sqrt(S[i, i])
            if z > worst:
                worst, row = z, i
    return nis, worst, row


@kernel(inner=True, inline=True)
def gate_passes(nis, m, gate, limit):
    """:func:`estimators.error_state.gate_passes`."""
    return 0.0 <= nis < limit and (gate <= 0.0 or nis <= gate * m)


@kernel(inner=True, inline=True)
def gain(sol, r, x, table, scalars, x_out):
    """The gain ``K = sol[:, :15]^T`` with the attitude trust region applied; injects ``K r`` into ``x_out``."""
    m = sol.shape[0]
    K = np.empty((15, m))
    for i in range(15):
        for j in range(m):
            K[i, j] = sol[j, i]
    delta = mv(K, r)
    alpha = math.sqrt(delta[6] ** 2 + delta[7] ** 2 + delta[8] ** 2)
    if alpha > scalars[3]:
        shrink = scalars[3] / alpha
        for i in range(6, 9):
            for j in range(K.shape[1]):
                K[i, j] *= shrink
        delta = mv(K, r)
    inject(x, delta, table, scalars, x_out)
    return K


@kernel(inner=True, inline=True)
def reset(delta, Pp, table, scalars, P_out):
    """``P_out = sym(J P J^T)``, ``J = blockdiag(J_r(delta[0:9]), I6)`` (:func:`estimators.eskf.conjugate_reset`)."""
    J = reset_jacobian(delta, table, scalars)
    P99, P96 = np.empty((9, 9)), np.empty((9, 6))
    for i in range(9):
        for j in range(9):
            P99[i, j] = Pp[i, j]
        for j in range(6):
            P96[i, j] = Pp[i, 9 + j]
    A = mm_t(mm(J, P99), J)
    Bj = mm(J, P96)
    assign2(P_out[:9, :9], A)
    assign2(P_out[:9, 9:], Bj)
    assign2(P_out[9:, :9], Bj.T)
    assign2(P_out[9:, 9:], Pp[9:, 9:])
    symmetrize(P_out)


@kernel((IN1, IN2, IN1, IN2, IN2, F8, IN2, IN1, OUT1, OUT2))
def correct(x, P, r, H, Rm, gate, table, scalars, x_out, P_out):
    """One linear ESKF correction (:func:`estimators.eskf.correct_linear`) into ``x_out`` and ``P_out``.

    Returns ``(outcome, nis, largest normalised residual, its row)``; on a rejection ``x_out`` and
    ``P_out`` are copies of ``x`` and ``P``.
    """
    limit, eps = scalars[2], scalars[4]
    for i in range(16):
        x_out[i] = x[i]
    assign2(P_out, P)
    m = r.shape[0]
    for i in range(m):
        if not abs(r[i]) < limit:
            return REJECTED_NON_FINITE, 0.0, 0.0, 0
    for i in range(m):
        if not (0.0 < Rm[i, i] < limit):
            return REJECTED_COVARIANCE, 0.0, 0.0, 0
        for j in range(m):
            if not abs(Rm[i, j]) < limit:
                return REJECTED_COVARIANCE, 0.0, 0.0, 0
    PHt = mm_t(P, H)
    S = mm(H, PHt)  # + Rm, in place
    for i in range(m):
        for j in range(m):
            S[i, j] = S[i, j] + Rm[i, j]
    symmetrize(S)
    B = np.empty((m, 16))
    for i in range(m):
        for j in range(15):
            B[i, j] = PHt[j, i]
        B[i, 15] = r[i]
    biggest = 1e-30
    for i in range(m):
        for j in range(m):
            if not math.isfinite(S[i, j]):
                return REJECTED_FACTORIZATION, 0.0, 0.0, 0
        for j in range(16):
            if not math.isfinite(B[i, j]):
                return REJECTED_FACTORIZATION, 0.0, 0.0, 0
        biggest = max(biggest, abs(S[i, i]))
    L = cholesky(S, m * eps * biggest)
    if L.shape[0] == 0:
        return REJECTED_FACTORIZATION, 0.0, 0.0, 0
    sol = solve(L, B)
    nis, worst, row = innovation(S, sol, r)
    if not gate_passes(nis, m, gate, limit):
        return REJECTED_GATE, nis, worst, row
    K = gain(sol, r, x, table, scalars, x_out)
    F = mm(K, H)  # then I - K H, in place
    for i in range(15):
        for j in range(15):
            F[i, j] = -F[i, j]
        F[i, i] += 1.0
    Pp = mm_t(mm(F, P), F)  # + K Rm K^T, in place
    KRK = mm_t(mm(K, Rm), K)
    for i in range(15):
        for j in range(15):
            Pp[i, j] = Pp[i, j] + KRK[i, j]
    symmetrize(Pp)
    reset(mv(K, r), Pp, table, scalars, P_out)
    return ACCEPTED, nis, worst, row
