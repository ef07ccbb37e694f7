"""The log-linear multirotor controller: SE_2(3) state error, outer loop, SO(3) attitude loop, bounded integral.

Reference: ``Control/Multirotor/LogLinear/package.mo`` and ``Vehicles/Rdd2/LogLinearController.mo`` of
CogniPilot/modelica_models, after cyecca's ``rdd2_loglinear.py`` (rdd2.md §4). Frames and
units: world ENU (m, m/s, m/s^2), body FLU, quaternions Hamilton ``[w, x, y, z]`` body to
world, rates rad/s, thrust N. Gravity points along world ``-z``.

The law, in the order it runs
-----------------------------
1. **State error** (left-invariant, :func:`state_error`). The actual extended pose
   ``X = (p, v, R)`` and the reference ``X_ref = (p_ref, v_ref, R_heading)``
   (``R_heading`` the yaw-only reference attitude) give ``zeta = Log(X^-1 X_ref)`` in R^9,
   ordered ``[rho_p, rho_v, theta]`` (:mod:`geometry.se23`), in actual-body
   coordinates. It is invariant under ``X, X_ref -> G X, G X_ref`` for any ``G``.
2. **Integral** (:func:`integrate_position_error`), sampled: ``I_a <- clip(I_a + dt
   zeta_p,a, -L_a, L_a)`` with ``L_a = T_trim frac_a / k_I,a`` (m s).
3. **Outer loop** (:func:`outer_loop`). ``c = -J_l(zeta) K zeta`` (``K`` 9 x 9, the
   convention ``u = K zeta``; ``J_l`` the SE_2(3) left Jacobian). The feedback force
   ``F = R (c_p + c_v) + m a_ref`` (world, N) is limited to ``|F| <= lambda m g``, then
   ``t = F + T_trim z_w + R (k_I ⊙ I)``; the collective thrust is ``T = |t|`` and the
   thrust axis ``b3 = t / T`` (``z_w`` when ``T <= 1e-3`` N). With the heading
   ``h = (cos psi, sin psi, 0)`` (``psi`` the B321 yaw of ``R_heading``),
   ``b2 = b3 x h / |b3 x h|`` (the least-aligned world axis replaces ``h`` when
   ``|b3 x h| <= 1e-3``), ``b1 = b2 x b3``, the attitude setpoint is ``R_sp = [b1 b2 b3]``.
   ``c_r = c[6:9]`` is the rate correction.
4. **Attitude loop** (:func:`attitude_control`): ``e = Log(q^-1 q_sp)`` (shortest path),
   ``omega_sp = J_l,SO3(e) (k_att ⊙ e)``.
5. The body-rate command is ``omega_sp + c_r``: this module's controller adds the
   correction, as the reference's GuidanceController does (rdd2.md §4.6, §5.1).

The gain (rdd2.md §4.1)
-----------------------
The default ``K`` is computed here (:func:`lqr_gain`) with Drake's
``LinearQuadraticRegulator`` on the first-order hover error dynamics of this error,
``zeta' = A zeta + u`` with ``A = [[0, I, 0], [0, 0, -[g z]x], [0, 0, 0]]`` (so
``rho_p' = +rho_v``: differentiate ``R^T (p_ref - p)``), ``Q = 8 I``, ``R = I`` and the
design gravity ``g``; ``K = -R^-1 B^T S``. For RDD2 (g = 9.8) its ten distinct
magnitudes are the reference table's. The reference's tabulated matrix
(:data:`REFERENCE_GAIN`) has the same magnitudes but the position block's couplings
flipped (it is the LQR gain of ``rho_p' = -rho_v``): with it the hover closed loop has a
slow unstable pair near ``+0.021 +- 0.061j`` 1/s, so it is kept only as a named
comparison set (``vehicles.rdd2.gains.REFERENCE_GAINS``), never as a default.

Scalar types: every law function runs on floats and on AutoDiffXd (branches compare
values), so :mod:`controllers.analysis` linearises the loop through them. The
hot path (:func:`log_linear_law`, used by the sampled systems) is scalar arithmetic on
Python lists with the gain cached as its non-zero entries.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from geometry import _series as series
from geometry import checks, quaternion
from geometry._scalar import FLOAT_MATH, OBJECT_MATH, value_of
from systems.avionics import FLAT_REFERENCE, NAVIGATION_ESTIMATE
from systems.layouts import Field, VectorLayout

from ..symbolic import SYMBOLIC_MATH, is_symbolic
from .rate_loop import RATE_COMMAND

__all__ = [
    "FLAT_REFERENCE",
    "LOG_LINEAR_STATUS",
    "REFERENCE_GAIN",
    "LawOutput",
    "LogLinearParameters",
    "LogLinearController",
    "attitude_control",
    "flat_reference",
    "heading_quaternion",
    "heading_yaw",
    "hover_error_dynamics",
    "integral_limit",
    "integrate_position_error",
    "log_linear_law",
    "lqr_gain",
    "outer_loop",
    "state_error",
    "status_list",
]

HEADING_FALLBACK_TOLERANCE = 1e-3
"""|b3 x h| at or below which the least-aligned world axis replaces the heading (rdd2.md §4.3)."""
MIN_THRUST_FOR_AXIS_N = 1e-3
"""Collective thrust (N) at or below which the thrust axis defaults to world +z."""

# --- layouts ------------------------------------------------------------------------------

LOG_LINEAR_STATUS = VectorLayout("log_linear_status", [
    *RATE_COMMAND.fields,
    Field("rate_setpoint", 3, "rad/s", "attitude-loop output omega_sp, FLU body frame"),
    Field("rate_correction", 3, "rad/s", "outer-loop rate correction c_r, FLU body frame"),
    Field("attitude_setpoint", 4, "1", "thrust-axis attitude setpoint, Hamilton [w, x, y, z], w >= 0"),
    Field("state_error", 9, "m, m/s, rad", "zeta = Log(X^-1 X_ref): rho_p, rho_v, theta (actual body frame)",
          labels=("px", "py", "pz", "vx", "vy", "vz", "rx", "ry", "rz")),
    Field("position_integral", 3, "m s", "bounded integral of the position error rho_p"),
])
"""Everything the law computes at a tick (26); its first four entries are the :data:`RATE_COMMAND`."""


def heading_quaternion(yaw_rad):
    """The yaw-only attitude ``[cos(psi/2), 0, 0, sin(psi/2)]`` (B321 with pitch = roll = 0)."""
    m = FLOAT_MATH if isinstance(yaw_rad, (int, float)) else OBJECT_MATH
    half = 0.5 * yaw_rad
    return np.array([m.cos(half), 0.0 * half, 0.0 * half, m.sin(half)])


def heading_yaw(q) -> float:
    """The B321 yaw (rad) of a quaternion ``[w, x, y, z]``: ``atan2(2(wz + xy), 1 - 2(y^2 + z^2))``."""
    w, x, y, z = (q.tolist() if isinstance(q, np.ndarray) else list(q))
    return _math(w).atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def flat_reference(position_world, velocity_world=(0.0, 0.0, 0.0), acceleration_world=(0.0, 0.0, 0.0),
                   yaw_rad: float = 0.0) -> np.ndarray:
    """A packed :data:`FLAT_REFERENCE` from position (m), velocity (m/s), acceleration (m/s^2) and yaw (rad)."""
    return FLAT_REFERENCE.pack(position_world=position_world, velocity_world=velocity_world,
                               acceleration_world=acceleration_world, heading=heading_quaternion(float(yaw_rad)))


# --- gains --------------------------------------------------------------------------------


def hover_error_dynamics(gravity_m_s2: float):
    """``(A, B)`` of the first-order hover error dynamics ``zeta' = A zeta + B u`` (9 x 9 each).

    ``A = [[0, I, 0], [0, 0, -[g z_w]x], [0, 0, 0]]`` (blocks position, velocity,
    rotation), ``B = I``: the error's own kinematics, ``rho_p' = rho_v`` and
    ``rho_v' = -[g z_w]x theta`` (a tilt ``theta`` of the actual body tips gravity
    into the body-frame velocity error) with the law's correction as the input.
    """
    g = checks.positive("gravity_m_s2", gravity_m_s2, "m/s^2")
    A = np.zeros((9, 9))
    A[0:3, 3:6] = np.eye(3)
    A[3, 7] = g    # -[g z]x = [[0, g, 0], [-g, 0, 0], [0, 0, 0]]
    A[4, 6] = -g
    return A, np.eye(9)


def lqr_gain(gravity_m_s2: float, state_weight: float = 8.0, input_weight: float = 1.0) -> np.ndarray:
    """The default feedback gain ``K`` (9 x 9, ``u = K zeta``) by Drake's LQR on :func:`hover_error_dynamics`.

    ``Q = state_weight I``, ``R = input_weight I``; ``K = -R^-1 B^T S``. Entries
    below 1e-12 of the largest (the Riccati solver's round-off on structural zeros)
    are set to zero. RDD2 (g = 9.8, 8, 1): diagonal -2.7750, -2.7750, -2.7865,
    -1.9507, -1.9507, -2.9555, -6.8016, -6.8016, -2.8284.
    """
    from pydrake.systems.controllers import LinearQuadraticRegulator

    A, B = hover_error_dynamics(gravity_m_s2)
    q = checks.positive("state_weight", state_weight)
    r = checks.positive("input_weight", input_weight)
    K_drake, _ = LinearQuadraticRegulator(A, B, q * np.eye(9), r * np.eye(9))
    K = -np.asarray(K_drake)
    K[np.abs(K) < 1e-12 * np.max(np.abs(K))] = 0.0
    K = 0.5 * (K + K.T)
    return K


def _reference_gain() -> np.ndarray:
    p_h, p_v = -2.775042319292923, -2.786485597992051
    pv_h, pv_v = 0.4285602828231471, 0.4852813742385701
    pa = 0.339817907297276
    v_h, v_v, va = -1.9507053321251042, -2.9555142930282465, 2.2064009963856357
    tilt, yaw = -6.801601132247243, -2.82842712474619
    K = np.zeros((9, 9))
    rows = {  # 1-based (row, column): value, as tabulated in rdd2.md §4.1
        1: {1: p_h, 4: pv_h, 8: +pa}, 2: {2: p_h, 5: pv_h, 7: -pa}, 3: {3: p_v, 6: pv_v},
        4: {1: pv_h, 4: v_h, 8: -va}, 5: {2: pv_h, 5: v_h, 7: +va}, 6: {3: pv_v, 6: v_v},
        7: {2: -pa, 5: +va, 7: tilt}, 8: {1: +pa, 4: -va, 8: tilt}, 9: {9: yaw},
    }
    for i, row in rows.items():
        for j, value in row.items():
            K[i - 1, j - 1] = value
    return checks.readonly(K)


REFERENCE_GAIN = _reference_gain()
"""The reference's tabulated ``Gains.feedback`` (rdd2.md §4.1), for comparison only: with it
the hover closed loop has a slow unstable pair (see the module docstring)."""


# --- parameters ---------------------------------------------------------------------------


def _triple(name: str, value, sign: str) -> np.ndarray:
    a = checks.finite_array(name, value)
    if a.shape != (3,):
        raise ValueError(f"{name} must have shape (3,) (x, y, z), got shape {np.shape(value)}")
    ok = a > 0.0 if sign == ">0" else a >= 0.0
    if not np.all(ok):
        i = int(np.argmin(ok))
        raise ValueError(f"{name} must be {sign[0]} {sign[1:]} on every axis; {name}[{i}] = {a[i]}")
    return checks.readonly(a)


_Hot = namedtuple("_Hot", "gain gain_rows mass gravity trim force_limit integral_gain attitude_gain")


@dataclass(frozen=True, eq=False)
class LogLinearParameters:
    """The log-linear controller's parameters (immutable, validated: ValueError naming the field).

    Defaults are the reference's generic block (rdd2.md §4.6) except ``feedback_gain``
    (None: the LQR gain of :func:`lqr_gain`, recomputed from ``gravity_m_s2`` and the
    weights, so ``dataclasses.replace(p, gravity_m_s2=...)`` keeps it consistent).
    The gain actually used is :attr:`gain`.
    """

    mass_kg: float
    """Vehicle mass m (kg), > 0, used for the feed-forward ``m a_ref`` and the force limit."""
    gravity_m_s2: float = 9.80665
    """Design gravity g (m/s^2), > 0 (the RDD2 controller was tuned with 9.8)."""
    thrust_trim_n: float | None = None
    """Trim thrust T_trim (N), >= 0; None: ``m g``."""
    feedback_gain: np.ndarray | None = None
    """K (9 x 9, ``u = K zeta``, tangent order [p | v | r]); None: the LQR gain."""
    lqr_state_weight: float = 8.0
    """Q = q I of the default LQR gain, > 0."""
    lqr_input_weight: float = 1.0
    """R = r I of the default LQR gain, > 0."""
    attitude_gain_1_s: np.ndarray = (2.0, 2.0, 1.0)
    """(3,) attitude-loop gains k_att (1/s), >= 0."""
    integral_gain_n_m_s: np.ndarray = (0.1, 0.1, 0.1)
    """(3,) integral gains k_I (N per m s), > 0: the thrust vector gains ``R (k_I ⊙ I)``."""
    integral_fraction: np.ndarray = (0.25, 0.25, 0.25)
    """(3,) integral bound as a fraction of the trim thrust (>= 0): ``|k_I,a I_a| <= frac_a T_trim``."""
    force_limit_fraction: float = 0.3
    """lambda (>= 0): the feedback force (with feed-forward) is limited to ``lambda m g`` N."""
    sample_period_s: float = 0.01
    """Controller tick (s), > 0: the integral's clock (and, in :class:`LogLinearController`, the law's)."""

    gain: np.ndarray = field(init=False, repr=False)
    """Derived: the K in use (9 x 9, read-only)."""
    trim_n: float = field(init=False, repr=False)
    """Derived: the trim thrust in use (N)."""
    integral_limit: np.ndarray = field(init=False, repr=False)
    """Derived: (3,) the integral bound L_a = T_trim frac_a / k_I,a (m s)."""
    force_limit_n: float = field(init=False, repr=False)
    """Derived: lambda m g (N)."""

    def __post_init__(self):
        set_ = object.__setattr__
        m = checks.positive("mass_kg", self.mass_kg, "kg")
        g = checks.positive("gravity_m_s2", self.gravity_m_s2, "m/s^2")
        trim = m * g if self.thrust_trim_n is None else checks.nonnegative("thrust_trim_n", self.thrust_trim_n, "N")
        q = checks.positive("lqr_state_weight", self.lqr_state_weight)
        r = checks.positive("lqr_input_weight", self.lqr_input_weight)
        if self.feedback_gain is None:
            K = lqr_gain(g, q, r)
        else:
            K = checks.finite_array("feedback_gain", self.feedback_gain)
            if K.shape != (9, 9):
                raise ValueError(f"feedback_gain must have shape (9, 9) (u = K zeta), got shape {K.shape}")
            set_(self, "feedback_gain", checks.readonly(K.copy()))
        k_att = _triple("attitude_gain_1_s", self.attitude_gain_1_s, ">=0")
        k_i = _triple("integral_gain_n_m_s", self.integral_gain_n_m_s, ">0")
        frac = _triple("integral_fraction", self.integral_fraction, ">=0")
        lam = checks.nonnegative("force_limit_fraction", self.force_limit_fraction)
        period = checks.positive("sample_period_s", self.sample_period_s, "s")
        for name, value in (("mass_kg", m), ("gravity_m_s2", g), ("lqr_state_weight", q),
                            ("lqr_input_weight", r), ("attitude_gain_1_s", k_att), ("integral_gain_n_m_s", k_i),
                            ("integral_fraction", frac), ("force_limit_fraction", lam), ("sample_period_s", period)):
            set_(self, name, value)
        K = checks.readonly(np.array(K, dtype=float))
        set_(self, "gain", K)
        set_(self, "trim_n", trim)
        set_(self, "integral_limit", checks.readonly(trim * frac / k_i))
        set_(self, "force_limit_n", lam * m * g)
        rows = tuple(tuple((j, float(v)) for j, v in enumerate(row) if v != 0.0) for row in K.tolist())
        set_(self, "_hot", _Hot(K, rows, m, g, trim, lam * m * g, tuple(k_i.tolist()), tuple(k_att.tolist())))

    @property
    def gain_is_lqr(self) -> bool:
        """True when :attr:`gain` is the computed LQR gain (``feedback_gain`` None)."""
        return self.feedback_gain is None


# --- scalar helpers (floats or AutoDiffXd) ------------------------------------------------


def _math(x):
    if type(x) is float or type(x) is int:
        return FLOAT_MATH
    return SYMBOLIC_MATH if is_symbolic(x) else OBJECT_MATH


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _matrix_rows(q):
    """R(q) rows by the raw Hamilton formula (as geometry.quaternion.to_matrix)."""
    a, b, c, d = q
    aa, bb, cc, dd = a * a, b * b, c * c, d * d
    bc, ad, bd, ac, cd, ab = b * c, a * d, b * d, a * c, c * d, a * b
    return (
        (aa + bb - cc - dd, 2.0 * (bc - ad), 2.0 * (bd + ac)),
        (2.0 * (bc + ad), aa - bb + cc - dd, 2.0 * (cd - ab)),
        (2.0 * (bd - ac), 2.0 * (cd + ab), aa - bb - cc + dd),
    )


def _conj_product(a, b):
    """``conj(a) ⊗ b``."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw + ax * bx + ay * by + az * bz,
        aw * bx - ax * bw - ay * bz + az * by,
        aw * by + ax * bz - ay * bw - az * bx,
        aw * bz - ax * by + ay * bx - az * bw,
    )


def _quat_log(q, m):
    """The rotation vector of ``q`` (shortest path; as geometry.quaternion.log)."""
    w, x, y, z = m.select(q[0] < 0, lambda: (-q[0], -q[1], -q[2], -q[3]), lambda: tuple(q))
    n2 = x * x + y * y + z * z
    q2 = w * w + n2

    def closed():
        n = m.sqrt(n2)
        return 2.0 * m.atan2(n, w) / n

    k = m.select(n2 < 1e-16 * q2, lambda: 2.0 / w * (1.0 - n2 / (3.0 * w * w)), closed)
    return (k * x, k * y, k * z)


def _coefficients(t2, m, *coefficients):
    """The trigonometric ``coefficients`` at ``t2``: their series below ``SERIES_T2``, closed forms above."""
    def closed():
        t = m.sqrt(t2)
        s, c = m.sin(t), m.cos(t)
        return tuple(k.closed_form(t2, t, s, c) for k in coefficients)

    return m.select(t2 < series.SERIES_T2, lambda: tuple(k.series_value(t2) for k in coefficients), closed)


def _poly_apply(w, x, c1, c2):
    """``x + c1 w x x + c2 w x (w x x)``."""
    wx = _cross(w, x)
    wwx = _cross(w, wx)
    return (x[0] + c1 * wx[0] + c2 * wwx[0], x[1] + c1 * wx[1] + c2 * wwx[1], x[2] + c1 * wx[2] + c2 * wwx[2])


def _state_error(p, v, q, p_ref, v_ref, q_ref, m):
    """``(rho_p, rho_v, theta, R rows)`` of ``Log(X^-1 X_ref)``."""
    R = _matrix_rows(q)
    dp = (p_ref[0] - p[0], p_ref[1] - p[1], p_ref[2] - p[2])
    dv = (v_ref[0] - v[0], v_ref[1] - v[1], v_ref[2] - v[2])
    (r11, r12, r13), (r21, r22, r23), (r31, r32, r33) = R
    ep = (r11 * dp[0] + r21 * dp[1] + r31 * dp[2], r12 * dp[0] + r22 * dp[1] + r32 * dp[2],
          r13 * dp[0] + r23 * dp[1] + r33 * dp[2])
    ev = (r11 * dv[0] + r21 * dv[1] + r31 * dv[2], r12 * dv[0] + r22 * dv[1] + r32 * dv[2],
          r13 * dv[0] + r23 * dv[1] + r33 * dv[2])
    theta = _quat_log(_conj_product(q, q_ref), m)
    t2 = theta[0] * theta[0] + theta[1] * theta[1] + theta[2] * theta[2]
    (h,) = _coefficients(t2, m, series.HALF_COT)
    return m.share(_poly_apply(theta, ep, -0.5, h)), m.share(_poly_apply(theta, ev, -0.5, h)), theta, R


def _q_parts(w, x, a1, a2, a3):
    """The three vectors of ``Q(rho, w) x = rho x A + w x (rho x B) + w x (w x (rho x C))``.

    Barfoot's ``Q = V/2 + a1 (OV + VO + OVO) + a2 (O^2 V + V O^2 - 3 OVO) + a3 (OVO^2 + O^2 VO)``
    (``V = [rho]x``, ``O = [w]x``) is linear in ``rho``; collecting it around ``rho`` gives
    ``A = x/2 + a1 Ox + a2 O^2 x``, ``B = a1 x + (a1 - 3 a2) Ox + a3 O^2 x`` and
    ``C = a2 x + a3 Ox``, shared by every ``rho`` (position and velocity).
    """
    ox = _cross(w, x)
    oox = _cross(w, ox)
    b1 = a1 - 3.0 * a2
    A = tuple(0.5 * x[i] + a1 * ox[i] + a2 * oox[i] for i in range(3))
    B = tuple(a1 * x[i] + b1 * ox[i] + a3 * oox[i] for i in range(3))
    C = tuple(a2 * x[i] + a3 * ox[i] for i in range(3))
    return ox, oox, A, B, C


def _q_apply(rho, w, A, B, C):
    """``Q(rho, w) x`` from the parts of :func:`_q_parts`."""
    ra = _cross(rho, A)
    wrb = _cross(w, _cross(rho, B))
    wwrc = _cross(w, _cross(w, _cross(rho, C)))
    return (ra[0] + wrb[0] + wwrc[0], ra[1] + wrb[1] + wwrc[1], ra[2] + wrb[2] + wwrc[2])


def _correction(zeta, rho_p, rho_v, theta, hot, m):
    """``c = -J_l(zeta) K zeta`` as (c_p, c_v, c_r)."""
    if type(zeta[0]) is float:
        u = hot.gain.dot(zeta).tolist()
    else:
        u = m.share([sum(k * zeta[j] for j, k in row) if row else 0.0 * zeta[0] for row in hot.gain_rows])
    t2 = theta[0] * theta[0] + theta[1] * theta[1] + theta[2] * theta[2]
    c1, c2, a2, a3 = _coefficients(t2, m, series.ONE_MINUS_COS, series.T_MINUS_SIN, series.COS_REMAINDER,
                                   series.Q3)
    ur = (u[6], u[7], u[8])
    wx, wwx, A, B, C = _q_parts(theta, ur, c2, a2, a3)
    jp = _poly_apply(theta, (u[0], u[1], u[2]), c1, c2)
    jv = _poly_apply(theta, (u[3], u[4], u[5]), c1, c2)
    qp = _q_apply(rho_p, theta, A, B, C)
    qv = _q_apply(rho_v, theta, A, B, C)
    cr = (-(ur[0] + c1 * wx[0] + c2 * wwx[0]), -(ur[1] + c1 * wx[1] + c2 * wwx[1]),
          -(ur[2] + c1 * wx[2] + c2 * wwx[2]))
    cp = (-(jp[0] + qp[0]), -(jp[1] + qp[1]), -(jp[2] + qp[2]))
    cv = (-(jv[0] + qv[0]), -(jv[1] + qv[1]), -(jv[2] + qv[2]))
    return m.share(cp), m.share(cv), m.share(cr)


def _outer(zeta, rho_p, rho_v, theta, R, a_ref, q_ref, integral, hot, m):
    """``(T, q_sp, c_p, c_v, c_r)`` of the outer loop."""
    cp, cv, cr = _correction(zeta, rho_p, rho_v, theta, hot, m)
    T, q_sp = _thrust_and_setpoint(cp, cv, R, a_ref, q_ref, integral, hot, m)
    return T, q_sp, cp, cv, cr


def _thrust_and_setpoint(cp, cv, R, a_ref, q_ref, integral, hot, m):
    """Steps 2-4 of the outer loop: ``(T, q_sp)`` from the correction's force part."""
    (r11, r12, r13), (r21, r22, r23), (r31, r32, r33) = R
    s = (cp[0] + cv[0], cp[1] + cv[1], cp[2] + cv[2])
    mass = hot.mass
    F = [r11 * s[0] + r12 * s[1] + r13 * s[2] + mass * a_ref[0],
         r21 * s[0] + r22 * s[1] + r23 * s[2] + mass * a_ref[1],
         r31 * s[0] + r32 * s[1] + r33 * s[2] + mass * a_ref[2]]
    f2 = F[0] * F[0] + F[1] * F[1] + F[2] * F[2]
    limit = hot.force_limit

    def limited():
        scale = limit / m.sqrt(f2)
        return [F[0] * scale, F[1] * scale, F[2] * scale]

    F = m.select(f2 > limit * limit, limited, lambda: F)
    kx, ky, kz = hot.integral_gain
    ix, iy, iz = kx * integral[0], ky * integral[1], kz * integral[2]
    t = (F[0] + r11 * ix + r12 * iy + r13 * iz,
         F[1] + r21 * ix + r22 * iy + r23 * iz,
         F[2] + hot.trim + r31 * ix + r32 * iy + r33 * iz)
    T = m.sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2])
    b3 = m.select(T > MIN_THRUST_FOR_AXIS_N, lambda: (t[0] / T, t[1] / T, t[2] / T),
                  lambda: (T - T, T - T, T - T + 1.0))
    qw, qx, qy, qz = q_ref
    psi = m.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    h = (m.cos(psi), m.sin(psi), 0.0 * psi)
    y = _cross(b3, h)
    n2 = y[0] * y[0] + y[1] * y[1] + y[2] * y[2]

    def fallback():  # the least-aligned world axis replaces the heading
        ax, ay, az = abs(b3[0]), abs(b3[1]), abs(b3[2])

        def y_or_z():
            return m.select(ay <= az, lambda: (0.0, 1.0, 0.0), lambda: (0.0, 0.0, 1.0))

        axis = m.select(ax <= ay, lambda: m.select(ax <= az, lambda: (1.0, 0.0, 0.0), y_or_z), y_or_z)
        y2 = _cross(b3, axis)
        return y2, y2[0] * y2[0] + y2[1] * y2[1] + y2[2] * y2[2]

    y, n2 = m.select(n2 <= HEADING_FALLBACK_TOLERANCE * HEADING_FALLBACK_TOLERANCE, fallback, lambda: (y, n2))
    n = m.sqrt(n2)
    b2 = (y[0] / n, y[1] / n, y[2] / n)
    b1 = _cross(b2, b3)
    R = np.array([[b1[0], b2[0], b3[0]], [b1[1], b2[1], b3[1]], [b1[2], b2[2], b3[2]]])  # columns b1 b2 b3
    return T, tuple(quaternion.from_matrix(R, m).tolist())


def _attitude(q, q_sp, k_att, m):
    e = _quat_log(_conj_product(q, q_sp), m)
    t2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
    ke = (k_att[0] * e[0], k_att[1] * e[1], k_att[2] * e[2])
    return _poly_apply(e, ke, *_coefficients(t2, m, series.ONE_MINUS_COS, series.T_MINUS_SIN))


def _integrate(integral, rho_p, dt, limits):
    out = []
    for i in range(3):
        x = integral[i] + dt * rho_p[i]
        lim = limits[i]
        m = _math(x)
        out.append(m.select(x > lim, lambda: x - x + lim, lambda: m.select(x < -lim, lambda: x - x - lim,
                                                                          lambda: x)))
    return out


LawOutput = namedtuple("LawOutput", "thrust_n body_rate rate_setpoint rate_correction attitude_setpoint "
                                    "state_error position_integral")
"""One evaluation of the law: thrust (N), body-rate command = rate_setpoint + rate_correction
(3, rad/s), the two parts, the attitude setpoint (4), zeta (9) and the integral used (3); lists."""


def log_linear_law(position, velocity, attitude, reference, integral, params: LogLinearParameters,
                   integrate_dt_s=None, reset_integral: bool = False) -> LawOutput:
    """The whole law at one instant (hot path; floats or AutoDiffXd, lists or arrays in, lists out).

    ``position`` (3, m, ENU), ``velocity`` (3, m/s, ENU), ``attitude`` (4, unit
    quaternion body to world), ``reference`` the 13 :data:`FLAT_REFERENCE` entries,
    ``integral`` (3, m s) the held integral. With ``integrate_dt_s`` (s) the integral
    is first stepped with that ``dt`` (a tick of the integral clock; ``reset_integral``
    zeroes it instead), and the law uses the new value, as the reference does.
    """
    p = position.tolist() if isinstance(position, np.ndarray) else position
    v = velocity.tolist() if isinstance(velocity, np.ndarray) else velocity
    q = attitude.tolist() if isinstance(attitude, np.ndarray) else attitude
    ref = reference.tolist() if isinstance(reference, np.ndarray) else reference
    I = integral.tolist() if isinstance(integral, np.ndarray) else list(integral)
    m = _math(q[0])
    hot = params._hot
    q_ref = ref[9:13]
    rho_p, rho_v, theta, R = _state_error(p, v, q, ref[0:3], ref[3:6], q_ref, m)
    if integrate_dt_s is not None:
        I = [0.0, 0.0, 0.0] if reset_integral else _integrate(I, rho_p, integrate_dt_s, params.integral_limit)
    zeta = rho_p + rho_v + theta
    T, q_sp, _, _, cr = _outer(zeta, rho_p, rho_v, theta, R, ref[6:9], q_ref, I, hot, m)
    w_sp = _attitude(q, q_sp, hot.attitude_gain, m)
    rate = [w_sp[0] + cr[0], w_sp[1] + cr[1], w_sp[2] + cr[2]]
    return LawOutput(T, rate, list(w_sp), list(cr), list(q_sp), list(zeta), list(I))


# --- public pure functions (numbers in, numbers out) --------------------------------------


def _vec(name, value, n):
    a = np.asarray(value)
    if a.dtype != object:
        a = checks.finite_array(name, a)
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got shape {a.shape}")
    return a.tolist()


def _unit_quaternion(name, value):
    q = _vec(name, value, 4)
    n2 = sum(value_of(c) ** 2 for c in q)
    if not abs(n2 - 1.0) <= 1e-6:
        raise ValueError(f"{name} must be a unit quaternion [w, x, y, z]; got |q|^2 = {n2:.9g}")
    return q


def state_error(position, velocity, attitude, reference_position, reference_velocity, reference_attitude):
    """``zeta = Log(X^-1 X_ref)`` (9,: rho_p m, rho_v m/s, theta rad), actual-body frame.

    ``X = (position, velocity, attitude)``, ``X_ref = (reference_position,
    reference_velocity, reference_attitude)``: positions (m) and velocities (m/s) in
    the world frame, attitudes unit quaternions body to world. Equal to
    ``geometry.se23.log(se23.inverse(X) @ X_ref)``.
    """
    q = _unit_quaternion("attitude", attitude)
    q_ref = _unit_quaternion("reference_attitude", reference_attitude)
    p, v = _vec("position", position, 3), _vec("velocity", velocity, 3)
    pr, vr = _vec("reference_position", reference_position, 3), _vec("reference_velocity", reference_velocity, 3)
    rho_p, rho_v, theta, _ = _state_error(p, v, q, pr, vr, q_ref, _math(q[0]))
    return np.array(rho_p + rho_v + theta)


def integral_limit(thrust_trim_n, integral_gain_n_m_s, integral_fraction) -> np.ndarray:
    """The integral bound ``L_a = T_trim frac_a / k_I,a`` (3, m s); RDD2: 19.6 * 0.25 / 0.1 = 49."""
    trim = checks.nonnegative("thrust_trim_n", thrust_trim_n, "N")
    k_i = _triple("integral_gain_n_m_s", integral_gain_n_m_s, ">0")
    frac = _triple("integral_fraction", integral_fraction, ">=0")
    return trim * frac / k_i


def integrate_position_error(integral, position_error, dt_s, thrust_trim_n, integral_gain_n_m_s=(0.1, 0.1, 0.1),
                             integral_fraction=(0.25, 0.25, 0.25)) -> np.ndarray:
    """One forward-Euler step of the bounded integral: ``clip(I + dt zeta_p, -L, L)`` (3, m s).

    ``position_error`` is ``zeta_p`` (m), ``dt_s`` >= 0 (s); ``L`` from :func:`integral_limit`.
    """
    dt = checks.nonnegative("dt_s", dt_s, "s")
    limits = integral_limit(thrust_trim_n, integral_gain_n_m_s, integral_fraction)
    return np.array(_integrate(_vec("integral", integral, 3), _vec("position_error", position_error, 3), dt, limits))


OuterLoop = namedtuple("OuterLoop", "thrust_n attitude_setpoint rate_correction correction")


def outer_loop(zeta, reference_acceleration, attitude, heading, integral, params: LogLinearParameters) -> OuterLoop:
    """The outer loop (rdd2.md §4.3): thrust (N), attitude setpoint (4), rate correction c_r (3), c (9).

    ``zeta`` (9) the state error, ``reference_acceleration`` (3, m/s^2, world),
    ``attitude`` the actual unit quaternion, ``heading`` the yaw reference quaternion,
    ``integral`` (3, m s). ``zeta`` is taken as given (it need not match ``attitude``).
    """
    z = _vec("zeta", zeta, 9)
    q = _unit_quaternion("attitude", attitude)
    q_ref = _unit_quaternion("heading", heading)
    a = _vec("reference_acceleration", reference_acceleration, 3)
    I = _vec("integral", integral, 3)
    m = _math(q[0])
    rho_p, rho_v, theta = z[0:3], z[3:6], z[6:9]
    T, q_sp, cp, cv, cr = _outer(z, rho_p, rho_v, theta, _matrix_rows(q), a, q_ref, I, params._hot, m)
    return OuterLoop(T, np.array(q_sp), np.array(cr), np.array(cp + cv + cr))


def attitude_control(attitude, attitude_setpoint, attitude_gain_1_s=(2.0, 2.0, 1.0)) -> np.ndarray:
    """``omega_sp = J_l(e) (k_att ⊙ e)``, ``e = Log(q^-1 q_sp)`` (shortest path): the body-rate setpoint (3, rad/s)."""
    q = _unit_quaternion("attitude", attitude)
    q_sp = _unit_quaternion("attitude_setpoint", attitude_setpoint)
    k = _triple("attitude_gain_1_s", attitude_gain_1_s, ">=0").tolist()
    return np.array(_attitude(q, q_sp, k, _math(q[0])))


# --- the sampled LeafSystem ---------------------------------------------------------------


class LogLinearController(LeafSystem):
    """The log-linear guidance law as a sampled LeafSystem (rdd2.md §4, §5.1 mission mode).

    ::

        flat_reference ────────────▶ ┌─────────────────────┐ ──▶ rate_command
        navigation_estimate ───────▶ │ LogLinearController │ ──▶ log_linear_status
        reset_integral (optional) ─▶ └─────────────────────┘

    .. pydrake_system::

        name: LogLinearController
        input_ports:
        - flat_reference
        - navigation_estimate
        - reset_integral
        output_ports:
        - rate_command
        - log_linear_status

    Port attributes: ``flat_reference_port``, ``navigation_estimate_port``,
    ``reset_integral_port``, ``rate_command_port``, ``log_linear_status_port``.

    Inputs: ``flat_reference`` (:data:`FLAT_REFERENCE`: world position m, velocity
    m/s, acceleration m/s^2, heading quaternion), ``navigation_estimate``
    (:data:`systems.avionics.NAVIGATION_ESTIMATE`: position, velocity and attitude
    are read; ``valid`` is not consulted) and the optional ``reset_integral`` (1;
    > 0.5 holds the integral at zero; unconnected = never). Discrete state: the
    :data:`LOG_LINEAR_STATUS` record (26), zero at start. Every
    ``params.sample_period_s`` (first tick at t = 0) the update steps the integral
    (``dt`` = the period) and evaluates the law (:func:`log_linear_law`); the results
    are held until the next tick. Outputs come from the state only (no
    feedthrough): ``rate_command`` (:data:`~controllers.multirotor.rate_loop.RATE_COMMAND`:
    collective thrust N, body-rate command rad/s FLU, for
    :class:`~controllers.multirotor.rate_loop.RateControlAllocator`; the first entries
    of the state) and ``log_linear_status`` (everything the law computed: a state
    output port, the discrete state itself).

    Sampling note: in the reference the law is algebraic and only the integral is
    sampled; the rate task samples the law at its own tick. Connected to a separate
    rate allocator this system holds the law for a whole guidance period; the RDD2
    cascade (:mod:`vehicles.rdd2.controller`) evaluates it at every rate tick instead.
    Float only (see :class:`~controllers.multirotor.rate_loop.RateControlAllocator`).
    """

    def __init__(self, params: LogLinearParameters):
        super().__init__()
        if not isinstance(params, LogLinearParameters):
            raise ValueError(f"params must be LogLinearParameters, got {type(params).__name__}")
        self.params = params
        self.flat_reference_port = FLAT_REFERENCE.declare_input(self)
        self.navigation_estimate_port = NAVIGATION_ESTIMATE.declare_input(self)
        self.reset_integral_port = self.DeclareVectorInputPort("reset_integral", 1)
        self._status_group = self.DeclareDiscreteState(BasicVector(np.zeros(LOG_LINEAR_STATUS.size)))
        self.DeclarePeriodicDiscreteUpdateEvent(params.sample_period_s, 0.0, self._update)
        state = {self.discrete_state_ticket(self._status_group)}
        self.rate_command_port = RATE_COMMAND.declare_output(self, self._calc_command, "rate_command", state)
        self.log_linear_status_port = self.DeclareStateOutputPort(LOG_LINEAR_STATUS.name, self._status_group)
        nav = NAVIGATION_ESTIMATE
        self._p, self._v, self._q = nav.slice("position_world"), nav.slice("velocity_world"), nav.slice("attitude")
        self._i = LOG_LINEAR_STATUS.slice("position_integral")

    def _update(self, context, discrete_state):
        nav = self.navigation_estimate_port.Eval(context)
        ref = self.flat_reference_port.Eval(context)
        reset = self.reset_integral_port.HasValue(context) and self.reset_integral_port.Eval(context)[0] > 0.5
        held = context.get_discrete_state(self._status_group).get_value()
        out = log_linear_law(nav[self._p], nav[self._v], nav[self._q], ref, held[self._i], self.params,
                             integrate_dt_s=self.params.sample_period_s, reset_integral=reset)
        discrete_state.get_mutable_vector(self._status_group).SetFromVector(np.array(status_list(out)))

    def _calc_command(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._status_group).get_value()[:RATE_COMMAND.size])


def status_list(out: LawOutput) -> list:
    """The :data:`LOG_LINEAR_STATUS` entries of one law evaluation."""
    return ([out.thrust_n] + out.body_rate + out.rate_setpoint + out.rate_correction + out.attitude_setpoint
            + out.state_error + out.position_integral)
