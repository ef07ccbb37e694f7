"""The multirotor cascade's float tick, compiled: log-linear law, rate loop and allocation in one kernel.

:func:`tick` is :func:`controllers.multirotor.log_linear.log_linear_law` followed by
:meth:`RateLoopParameters.moment <controllers.multirotor.rate_loop.RateLoopParameters.moment>`
and :meth:`RotorAllocation.commands <controllers.multirotor.allocation.RotorAllocation.commands>`
for floats, in numba's nopython mode with an on-disk cache. The generic functions stay the
definition and the AutoDiffXd path; a test compares the two on random states to 1e-12
relative. The trigonometric coefficients are those of :mod:`geometry._series`: the same
series below ``SERIES_T2`` and the same closed forms above, evaluated from tables packed
once (:func:`pack`).
"""

from __future__ import annotations

import math

import numpy as np

from geometry import _series as series
from systems.jit import BOOL, F8, I8, IN1, IN2, IN3, INT_IN1, OUT1, kernel, mv

from .log_linear import HEADING_FALLBACK_TOLERANCE, MIN_THRUST_FOR_AXIS_N

_KINDS = {"1": 0, "sin": 1, "cos": 2}
_COEFFICIENTS = (series.ONE_MINUS_COS, series.T_MINUS_SIN, series.COS_REMAINDER, series.Q3)
"""Table rows 0-3; row 4 is :data:`geometry._series.HALF_COT` (its own closed form)."""
_ONE_MINUS_COS, _T_MINUS_SIN, _COS_REMAINDER, _Q3, _HALF_COT = range(5)
STATUS_SIZE = 26
"""The :data:`~controllers.multirotor.log_linear.LOG_LINEAR_STATUS` entries the tick writes first."""


def _tables():
    """``(series (5, S), terms (4, 3, 3) [c, p, kind], powers (4, 2) [t_power, denominator], counts (4,))``."""
    size = len(series.HALF_COT.series)
    table = np.zeros((5, size))
    terms = np.zeros((4, 3, 3))
    powers = np.zeros((4, 2))
    counts = np.zeros(4, dtype=np.int64)
    for i, coefficient in enumerate(_COEFFICIENTS):
        table[i, :len(coefficient.series)] = coefficient.series
        for j, (c, p, kind) in enumerate(coefficient.terms):
            terms[i, j] = (float(c), p, _KINDS[kind])
        powers[i] = (coefficient.t_power, coefficient.denominator)
        counts[i] = len(coefficient.terms)
    table[_HALF_COT] = series.HALF_COT.series
    return table, terms, powers, counts


TABLES = _tables()


def pack(log_linear, rate_loop, allocation) -> tuple:
    """The three parameter sets as the kernel's arrays (once per controller)."""
    hot = log_linear._hot
    law = np.array([hot.mass, hot.trim, hot.force_limit, *hot.integral_gain, *hot.attitude_gain,
                    *log_linear.integral_limit.tolist()])
    (jx, jy, jz), (gx, gy, gz), limits, gyro = rate_loop._hot
    rate = np.array([jx, jy, jz, gx, gy, gz, *limits, 1.0 if gyro else 0.0])
    lo, hi = allocation.command_range
    rows = np.array(allocation._rows, dtype=float)
    inv = np.array(allocation._inv_full, dtype=float)
    return (np.ascontiguousarray(log_linear.gain, dtype=float), law, rate, rows, inv, np.array([lo, hi]),
            *TABLES)


@kernel((I8, F8, F8, F8, F8, IN2, IN3, IN2, INT_IN1), inner=True)
def _coefficient(i, t2, t, sin_t, cos_t, table, terms, powers, counts):
    if t2 < series.SERIES_T2:
        acc = table[i, table.shape[1] - 1]
        for k in range(table.shape[1] - 2, -1, -1):
            acc = acc * t2 + table[i, k]
        return acc
    if i == _HALF_COT:
        return 1.0 / t2 - sin_t / ((1.0 - cos_t) * 2.0 * t)
    num = 0.0
    for j in range(counts[i]):
        c, p, kind = terms[i, j, 0], int(terms[i, j, 1]), int(terms[i, j, 2])
        f = 1.0 if kind == 0 else (sin_t if kind == 1 else cos_t)
        num = num + c * t ** p * f
    return num / (powers[i, 1] * t ** int(powers[i, 0]))


@kernel(inner=True)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@kernel(inner=True)
def _quat_log(w, x, y, z):
    if w < 0:
        w, x, y, z = -w, -x, -y, -z
    n2 = x * x + y * y + z * z
    q2 = w * w + n2
    if n2 < 1e-16 * q2:
        k = 2.0 / w * (1.0 - n2 / (3.0 * w * w))
    else:
        n = math.sqrt(n2)
        k = 2.0 * math.atan2(n, w) / n
    return k * x, k * y, k * z


@kernel(inner=True)
def _conj_product(aw, ax, ay, az, bw, bx, by, bz):
    return (aw * bw + ax * bx + ay * by + az * bz, aw * bx - ax * bw - ay * bz + az * by,
            aw * by + ax * bz - ay * bw - az * bx, aw * bz - ax * by + ay * bx - az * bw)


@kernel(inner=True)
def _vec3(a, b, c):
    """``[a, b, c]`` as a new array (cheaper to compile than ``np.array([a, b, c])``)."""
    v = np.empty(3)
    v[0], v[1], v[2] = a, b, c
    return v


@kernel(inner=True)
def _poly(w, x, c1, c2):
    """``x + c1 w x x + c2 w x (w x x)`` (3-vectors as arrays)."""
    a = _cross(w[0], w[1], w[2], x[0], x[1], x[2])
    b = _cross(w[0], w[1], w[2], a[0], a[1], a[2])
    return _vec3(x[0] + c1 * a[0] + c2 * b[0], x[1] + c1 * a[1] + c2 * b[1], x[2] + c1 * a[2] + c2 * b[2])


@kernel(inner=True)
def _cross3(a, b):
    c = _cross(a[0], a[1], a[2], b[0], b[1], b[2])
    return _vec3(c[0], c[1], c[2])


@kernel(inner=True)
def _trig(t2):
    if t2 < series.SERIES_T2:
        return 0.0, 0.0, 0.0
    t = math.sqrt(t2)
    return t, math.sin(t), math.cos(t)


@kernel(inner=True)
def _from_matrix(r11, r12, r13, r21, r22, r23, r31, r32, r33):
    tr = r11 + r22 + r33
    if tr > 0:
        w = 0.5 * math.sqrt(1.0 + tr)
        k = 0.25 / w
        x, y, z = (r32 - r23) * k, (r13 - r31) * k, (r21 - r12) * k
    elif r11 >= r22 and r11 >= r33:
        x = 0.5 * math.sqrt(1.0 + r11 - r22 - r33)
        k = 0.25 / x
        w, y, z = (r32 - r23) * k, (r12 + r21) * k, (r13 + r31) * k
    elif r22 >= r33:
        y = 0.5 * math.sqrt(1.0 - r11 + r22 - r33)
        k = 0.25 / y
        w, x, z = (r13 - r31) * k, (r12 + r21) * k, (r23 + r32) * k
    else:
        z = 0.5 * math.sqrt(1.0 - r11 - r22 + r33)
        k = 0.25 / z
        w, x, y = (r21 - r12) * k, (r13 + r31) * k, (r23 + r32) * k
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0:
        n = -n
    return w / n, x / n, y / n, z / n


@kernel((IN1, IN1, IN1, IN1, IN1, F8, BOOL, IN2, IN1, IN2, IN3, IN2, INT_IN1, OUT1))
def law(p, v, q, ref, integral, integrate_dt, reset, K, prm, table, terms, powers, counts, status):
    """The log-linear law into ``status`` (the 26 :data:`LOG_LINEAR_STATUS` entries); ``integrate_dt`` > 0
    steps the integral first (``reset`` zeroes it instead)."""
    qw, qx, qy, qz = q[0], q[1], q[2], q[3]
    aa, bb, cc, dd = qw * qw, qx * qx, qy * qy, qz * qz
    bc, ad, bd, ac, cd, ab = qx * qy, qw * qz, qx * qz, qw * qy, qy * qz, qw * qx
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = aa + bb - cc - dd, 2.0 * (bc - ad), 2.0 * (bd + ac)
    R[1, 0], R[1, 1], R[1, 2] = 2.0 * (bc + ad), aa - bb + cc - dd, 2.0 * (cd - ab)
    R[2, 0], R[2, 1], R[2, 2] = 2.0 * (bd - ac), 2.0 * (cd + ab), aa - bb - cc + dd
    # loops, not unrolled entries: numba's compile time grows with the operations written out
    dp, dv, ep, ev = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    for i in range(3):
        dp[i] = ref[i] - p[i]
        dv[i] = ref[3 + i] - v[i]
    for i in range(3):
        ep[i] = R[0, i] * dp[0] + R[1, i] * dp[1] + R[2, i] * dp[2]
        ev[i] = R[0, i] * dv[0] + R[1, i] * dv[1] + R[2, i] * dv[2]
    rw, rx, ry, rz = ref[9], ref[10], ref[11], ref[12]
    c = _conj_product(qw, qx, qy, qz, rw, rx, ry, rz)
    th = _quat_log(c[0], c[1], c[2], c[3])
    theta = _vec3(th[0], th[1], th[2])
    t2 = theta[0] * theta[0] + theta[1] * theta[1] + theta[2] * theta[2]
    t, st, ct = _trig(t2)
    h = _coefficient(_HALF_COT, t2, t, st, ct, table, terms, powers, counts)
    rho_p = _poly(theta, ep, -0.5, h)
    rho_v = _poly(theta, ev, -0.5, h)

    I = _vec3(integral[0], integral[1], integral[2])
    if integrate_dt > 0.0:
        for i in range(3):
            if reset:
                I[i] = 0.0
            else:
                x = I[i] + integrate_dt * rho_p[i]
                lim = prm[9 + i]
                I[i] = lim if x > lim else (-lim if x < -lim else x)

    zeta = np.empty(9)
    for i in range(3):
        zeta[i], zeta[3 + i], zeta[6 + i] = rho_p[i], rho_v[i], theta[i]
    u = mv(K, zeta)
    c1 = _coefficient(_ONE_MINUS_COS, t2, t, st, ct, table, terms, powers, counts)
    c2 = _coefficient(_T_MINUS_SIN, t2, t, st, ct, table, terms, powers, counts)
    a2 = _coefficient(_COS_REMAINDER, t2, t, st, ct, table, terms, powers, counts)
    a3 = _coefficient(_Q3, t2, t, st, ct, table, terms, powers, counts)
    ur = _vec3(u[6], u[7], u[8])
    ox = _cross3(theta, ur)
    oox = _cross3(theta, ox)
    b1 = c2 - 3.0 * a2
    A, B, C, cr = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    for i in range(3):  # element by element: the same arithmetic as the array expressions, less to compile
        A[i] = 0.5 * ur[i] + c2 * ox[i] + a2 * oox[i]
        B[i] = c2 * ur[i] + b1 * ox[i] + a3 * oox[i]
        C[i] = a2 * ur[i] + a3 * ox[i]
        cr[i] = -(ur[i] + c1 * ox[i] + c2 * oox[i])
    jp = _poly(theta, _vec3(u[0], u[1], u[2]), c1, c2)
    jv = _poly(theta, _vec3(u[3], u[4], u[5]), c1, c2)
    qp1, qp2 = _cross3(rho_p, A), _cross3(theta, _cross3(rho_p, B))
    qp3 = _cross3(theta, _cross3(theta, _cross3(rho_p, C)))
    qv1, qv2 = _cross3(rho_v, A), _cross3(theta, _cross3(rho_v, B))
    qv3 = _cross3(theta, _cross3(theta, _cross3(rho_v, C)))
    s = np.empty(3)
    for i in range(3):  # cp + cv, cp = -(jp + qp), cv = -(jv + qv)
        s[i] = -(jp[i] + (qp1[i] + qp2[i] + qp3[i])) + -(jv[i] + (qv1[i] + qv2[i] + qv3[i]))

    mass, trim, limit = prm[0], prm[1], prm[2]
    F = np.empty(3)
    for i in range(3):
        F[i] = R[i, 0] * s[0] + R[i, 1] * s[1] + R[i, 2] * s[2] + mass * ref[6 + i]
    f2 = F[0] * F[0] + F[1] * F[1] + F[2] * F[2]
    if f2 > limit * limit:
        scale = limit / math.sqrt(f2)
        for i in range(3):
            F[i] = F[i] * scale
    ix, iy, iz = prm[3] * I[0], prm[4] * I[1], prm[5] * I[2]
    tx = F[0] + R[0, 0] * ix + R[0, 1] * iy + R[0, 2] * iz
    ty = F[1] + R[1, 0] * ix + R[1, 1] * iy + R[1, 2] * iz
    tz = F[2] + trim + R[2, 0] * ix + R[2, 1] * iy + R[2, 2] * iz
    T = math.sqrt(tx * tx + ty * ty + tz * tz)
    if T > MIN_THRUST_FOR_AXIS_N:
        b3 = _vec3(tx / T, ty / T, tz / T)
    else:
        b3 = _vec3(0.0, 0.0, 1.0)
    psi = math.atan2(2.0 * (rw * rz + rx * ry), 1.0 - 2.0 * (ry * ry + rz * rz))
    head = _vec3(math.cos(psi), math.sin(psi), 0.0)
    y = _cross3(b3, head)
    n2 = y[0] * y[0] + y[1] * y[1] + y[2] * y[2]
    if n2 <= HEADING_FALLBACK_TOLERANCE * HEADING_FALLBACK_TOLERANCE:
        ax, ay, az = abs(b3[0]), abs(b3[1]), abs(b3[2])
        if ax <= ay and ax <= az:
            head = _vec3(1.0, 0.0, 0.0)
        elif ay <= az:
            head = _vec3(0.0, 1.0, 0.0)
        else:
            head = _vec3(0.0, 0.0, 1.0)
        y = _cross3(b3, head)
        n2 = y[0] * y[0] + y[1] * y[1] + y[2] * y[2]
    ny = math.sqrt(n2)
    b2 = _vec3(y[0] / ny, y[1] / ny, y[2] / ny)
    b1v = _cross3(b2, b3)
    sw, sx, sy, sz = _from_matrix(b1v[0], b2[0], b3[0], b1v[1], b2[1], b3[1], b1v[2], b2[2], b3[2])

    c = _conj_product(qw, qx, qy, qz, sw, sx, sy, sz)
    e3 = _quat_log(c[0], c[1], c[2], c[3])
    e = _vec3(e3[0], e3[1], e3[2])
    et2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
    et, est, ect = _trig(et2)
    ke = _vec3(prm[6] * e[0], prm[7] * e[1], prm[8] * e[2])
    w_sp = _poly(e, ke, _coefficient(_ONE_MINUS_COS, et2, et, est, ect, table, terms, powers, counts),
                 _coefficient(_T_MINUS_SIN, et2, et, est, ect, table, terms, powers, counts))

    status[0] = T
    for i in range(3):
        status[1 + i] = w_sp[i] + cr[i]
    for i in range(3):
        status[4 + i], status[7 + i], status[23 + i] = w_sp[i], cr[i], I[i]
    status[10], status[11], status[12], status[13] = sw, sx, sy, sz
    for i in range(9):
        status[14 + i] = zeta[i]


@kernel((F8, IN1, IN1, IN1, IN2, IN1, IN1, OUT1, OUT1))
def rate_and_allocation(thrust, rate_command, rate_measured, rate, rows, inv, command_range, moment, command):
    """The limited body moment into ``moment`` (3, N m) and the rotor commands into ``command`` (n)."""
    jx, jy, jz, gx, gy, gz = rate[0], rate[1], rate[2], rate[3], rate[4], rate[5]
    p, q, r = rate_measured[0], rate_measured[1], rate_measured[2]
    m0 = gx * (rate_command[0] - p)
    m1 = gy * (rate_command[1] - q)
    m2 = gz * (rate_command[2] - r)
    if rate[9] > 0.0:
        hx, hy, hz = jx * p, jy * q, jz * r
        m0 = m0 + (q * hz - r * hy)
        m1 = m1 + (r * hx - p * hz)
        m2 = m2 + (p * hy - q * hx)
    moment[0], moment[1], moment[2] = m0, m1, m2
    for i in range(3):
        lim = rate[6 + i]
        if moment[i] > lim:
            moment[i] = lim
        elif moment[i] < -lim:
            moment[i] = -lim
    lo, hi = command_range[0], command_range[1]
    for i in range(rows.shape[0]):
        f = rows[i, 0] * thrust + rows[i, 1] * moment[0] + rows[i, 2] * moment[1] + rows[i, 3] * moment[2]
        u = math.sqrt(f * inv[i]) if f > 0.0 else 0.0
        command[i] = lo if u < lo else (hi if u > hi else u)


@kernel()
def tick(nav, ref, state, run_law, integrate_dt, reset, p_at, v_at, q_at, w_at, i_at, K, prm, rate, rows, inv,
         command_range, table, terms, powers, counts):
    """One base tick of the cascade in place on ``state`` = [status (:data:`STATUS_SIZE`), limited body moment (3),
    rotor commands (n)]: when ``run_law``, :func:`law` on the navigation record ``nav`` (position, velocity and
    attitude at the offsets ``p_at``, ``v_at``, ``q_at``) and the reference ``ref`` into the status, whose
    integral (at ``i_at``) holds the previous tick's on entry; then :func:`rate_and_allocation` with the body
    rate at ``w_at``. The parameters after ``i_at`` are :func:`pack`'s, in its order."""
    status = state[:STATUS_SIZE]
    if run_law:
        law(nav[p_at:p_at + 3], nav[v_at:v_at + 3], nav[q_at:q_at + 4], ref, status[i_at:i_at + 3].copy(),
            integrate_dt, reset, K, prm, table, terms, powers, counts, status)
    rate_and_allocation(status[0], status[1:4], nav[w_at:w_at + 3], rate, rows, inv, command_range,
                        state[STATUS_SIZE:STATUS_SIZE + 3], state[STATUS_SIZE + 3:])
