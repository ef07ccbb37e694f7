"""The outer loop's tick compiled for floats, around the planned path's projection (numba, on-disk cache).

:func:`vehicles.cubs2.outer_loop.outer_loop_tick` on the flat discrete state of
:func:`~vehicles.cubs2.outer_loop.pack_state` in two nopython kernels: :func:`estimate` (the measurement of the
navigation record, :func:`~controllers.fixed_wing.mocap_smoother.estimator_step`) and :func:`law` (guidance,
TECS, the takeoff phase, the attitude shaping and the stick mapping, packing the next state). Between them the
caller projects the new position on the planned path (:meth:`planning.route_plan.PlannedRoute.project` and
``curvature_ahead``, Python: their ``math.remainder`` and ``round`` have no numba twin that is exact to the bit).
The same arithmetic, operation for operation, as the generic functions (which stay the definition; a test
compares the two on states from every phase to 1e-12). :func:`pack` turns an
:class:`~vehicles.cubs2.outer_loop.OuterLoopParameters` into the kernels' array once.
"""

from __future__ import annotations

import math

import numpy as np

from systems.avionics import NAVIGATION_ESTIMATE
from systems.jit import F8, I8, IN1, OUT1, kernel

# --- the parameter array ---------------------------------------------------------------------------------

_NAMES = (
    # estimator
    "dt", "a_f", "a_v", "a_a", "length", "fresh", "pos_limit", "att_limit",
    # guidance and path following
    "speed_sp", "k_h", "d_look", "gamma_max", "k_v", "k_chi", "d_ct", "g_pf", "trim_ki", "trim_lim", "yaw_gain",
    # TECS: vehicle, bounds, gains
    "g", "weight", "max_thrust", "trim_thrust", "a_lo", "a_hi", "turn_thrust", "turn_pitch", "pitch_limit",
    "t_kp", "t_ki", "t_kd", "t_ts", "t_lim", "t_lo", "t_hi", "t_track", "t_dw",
    "p_kp", "p_ki", "p_kd", "p_ts", "p_lim", "p_lo", "p_hi", "p_track", "p_dw",
    # takeoff
    "enabled", "runway_given", "runway", "rotation_speed", "liftoff", "climbout", "ground_up", "rotation_up",
    "pitch_rate", "climb_gamma", "authority", "climb_bank", "rudder_gain", "yaw_limit", "yaw_rate", "handover",
    "g_kp", "g_ki", "g_kd", "g_ts", "g_lim", "g_lo", "g_hi", "g_track", "g_dw",
    # attitude and status
    "roll_limit", "roll_step", "to_aileron", "trim_elevator", "to_elevator", "pitch_kp", "pitch_stick_limit",
    "stabilizer_us", "n_segments",
)
_I = {name: i for i, name in enumerate(_NAMES)}
SIZE = len(_NAMES)

(DT, A_F, A_V, A_A, LENGTH, FRESH, POS_LIMIT, ATT_LIMIT,
 SPEED_SP, K_H, D_LOOK, GAMMA_MAX, K_V, K_CHI, D_CT, G_PF, TRIM_KI, TRIM_LIM, YAW_GAIN,
 G, WEIGHT, MAX_THRUST, TRIM_THRUST, A_LO, A_HI, TURN_THRUST, TURN_PITCH, PITCH_LIMIT,
 T_PID, _T1, _T2, _T3, _T4, _T5, _T6, _T7, _T8,
 P_PID, _P1, _P2, _P3, _P4, _P5, _P6, _P7, _P8,
 ENABLED, RUNWAY_GIVEN, RUNWAY, ROTATION_SPEED, LIFTOFF, CLIMBOUT, GROUND_UP, ROTATION_UP,
 PITCH_RATE, CLIMB_GAMMA, AUTHORITY, CLIMB_BANK, RUDDER_GAIN, YAW_LIMIT, YAW_RATE, HANDOVER,
 G_PID, _G1, _G2, _G3, _G4, _G5, _G6, _G7, _G8,
 ROLL_LIMIT, ROLL_STEP, TO_AILERON, TRIM_ELEVATOR, TO_ELEVATOR, PITCH_KP, PITCH_STICK_LIMIT,
 STABILIZER_US, N_SEGMENTS) = range(SIZE)


def _pid(p) -> list:
    return [p.kp, p.ki, p.kd, p.sample_period_s, p.integral_limit, p.command_min, p.command_max, p.tracking_gain,
            p.derivative_weight]


def pack(params) -> tuple[np.ndarray, np.ndarray]:
    """``(packed, headings)``: the kernels' parameter array of an
    :class:`~vehicles.cubs2.outer_loop.OuterLoopParameters` and the route's segment headings (rad, segment 1
    first)."""
    est, route, follow, tecs, k, att = (params.estimator, params.route, params.path_following, params.tecs,
                                        params.takeoff, params.attitude)
    v = tecs.vehicle
    a_f, a_v, a_a = est._weights
    values = [
        est.sample_period_s, a_f, a_v, a_a, est.attitude_freshness_length_m, est.freshness_distance_m,
        est.position_correction_speed_limit_m_s, est.attitude_correction_rate_limit_rad_s,
        params.speed_setpoint_m_s, route.altitude_to_flight_path_gain, route.altitude_lookahead_m,
        route.flight_path_angle_limit_rad, route.speed_to_acceleration_gain, follow.course_gain_1_s,
        follow.cross_track_distance_m, follow.gravity_m_s2, follow.bank_trim_gain_1_s, follow.bank_trim_limit_rad,
        follow.turn_yaw_gain_s,
        v.gravity_m_s2, v.weight_n, v.max_thrust_n, v.trim_thrust_n, *tecs._bounds, tecs.turn_thrust_gain,
        tecs.turn_pitch_gain, tecs.pitch_limit_rad, *_pid(tecs.thrust_pid), *_pid(tecs.pitch_pid),
        float(k.enabled), float(k.runway_heading_rad is not None),
        0.0 if k.runway_heading_rad is None else k.runway_heading_rad, k.rotation_speed_m_s, k.liftoff_height_m,
        k.climbout_altitude_m, k.ground_pitch_up_rad, k.rotation_pitch_up_rad, k.pitch_rate_rad_s,
        k.climb_flight_path_angle_rad, k.climb_pitch_authority_rad, k.climb_bank_limit_rad, k.rudder_heading_gain,
        k.yaw_stick_limit, k.yaw_stick_rate_per_s, k.handover_time_s, *_pid(k.gamma_pid),
        att.roll_limit_rad, att.roll_rate_limit_rad_s * att.sample_period_s, att.roll_command_to_aileron_gain,
        att.trim_elevator, att.pitch_command_to_elevator_gain, att.pitch_kp, att.pitch_stick_limit,
        params.stabilizer_command_us, float(route.n_segments),
    ]
    packed = np.array([float(x) for x in values])
    assert packed.size == SIZE
    headings = np.array([route.segment_heading(i) for i in range(1, route.n_segments + 1)])
    return packed, headings


# --- the flat state (vehicles.cubs2.outer_loop.pack_state) -------------------------------------------------

COMMAND, SETPOINTS, TECS_COMMANDS, ESTIMATE, STATUS, MEMORY = 0, 4, 8, 12, 27, 38
"""Offsets of the state's groups (``outer_loop._SLICES``)."""
STATE_SIZE = 63
WORK_SIZE = 28
"""The estimate (15), the measurement it used (12) and the freshness weight (1), as :func:`estimate` writes."""

_VALID = NAVIGATION_ESTIMATE.slice("valid").start
_NAV = tuple(NAVIGATION_ESTIMATE.slice(name).start for name in
             ("position_world", "euler_rpy", "velocity_world", "angular_velocity_body"))
_NAV_P, _NAV_E, _NAV_V, _NAV_W = _NAV


@kernel(inner=True)
def _clip(x, lo, hi):
    return lo if x < lo else (hi if x > hi else x)


@kernel(inner=True)
def _wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


@kernel(inner=True)
def _norm3(a, b, c):
    return math.sqrt(a * a + b * b + c * c)


@kernel(inner=True)
def _rate_limit(target, current, step):
    return current + _clip(target - current, -step, step)


@kernel((IN1, IN1, IN1, OUT1))
def estimate(x, nav, p, out):
    """``out`` (:data:`WORK_SIZE`): the smoother's estimate ``[position, euler, velocity, speed, gamma,
    acceleration, rate]``, the measurement ``[position, euler, velocity, rate]`` and ``w_m`` of the tick on the
    navigation record ``nav`` (an invalid one repeats the previous measurement) from the flat state ``x``."""
    prev = MEMORY
    m = np.empty(12)
    if nav[_VALID] < 0.5:
        for i in range(12):
            m[i] = x[prev + i]
    else:
        for i in range(3):
            m[i] = nav[_NAV_P + i]
            m[3 + i] = nav[_NAV_E + i]
            m[6 + i] = nav[_NAV_V + i]
            m[9 + i] = nav[_NAV_W + i]
    dt = p[DT]
    a_f, a_v, a_a = p[A_F], p[A_V], p[A_A]
    e = ESTIMATE
    dp0, dp1, dp2 = m[0] - x[prev], m[1] - x[prev + 1], m[2] - x[prev + 2]
    de0, de1, de2 = _wrap(m[3] - x[prev + 3]), _wrap(m[4] - x[prev + 4]), _wrap(m[5] - x[prev + 5])
    dv0, dv1, dv2 = m[6] - x[prev + 6], m[7] - x[prev + 7], m[8] - x[prev + 8]
    dw0, dw1, dw2 = m[9] - x[prev + 9], m[10] - x[prev + 10], m[11] - x[prev + 11]
    length = p[LENGTH]
    motion = (_norm3(dp0, dp1, dp2) + length * _norm3(de0, de1, de2) + dt * _norm3(dv0, dv1, dv2)
              + dt * length * _norm3(dw0, dw1, dw2))
    w_m = _clip(motion / p[FRESH], 0.0, 1.0)
    pp = np.empty(3)
    ep = np.empty(3)
    nup = np.empty(3)
    nue = np.empty(3)
    for i in range(3):
        pp[i] = x[e + i] + dt * x[e + 6 + i]
        ep[i] = _wrap(x[e + 3 + i] + dt * x[e + 12 + i])
    for i in range(3):
        nup[i] = m[i] - pp[i]
        nue[i] = _wrap(m[3 + i] - ep[i])
    w_p = _clip(p[POS_LIMIT] * dt / max(_norm3(nup[0], nup[1], nup[2]), 1e-12), 0.0, 1.0)
    w_e = _clip(p[ATT_LIMIT] * dt / max(_norm3(nue[0], nue[1], nue[2]), 1e-12), 0.0, 1.0)
    kp, ke = a_f * w_m * w_p, a_f * w_m * w_e
    kv, kw = a_v * w_m, a_f * w_m
    for i in range(3):
        out[i] = pp[i] + kp * nup[i]
        out[3 + i] = _wrap(ep[i] + ke * nue[i])
        out[6 + i] = kv * m[6 + i] + (1.0 - kv) * x[e + 6 + i]
        out[12 + i] = kw * m[9 + i] + (1.0 - kw) * x[e + 12 + i]
    speed = _norm3(out[6], out[7], out[8])
    out[9] = speed
    out[10] = math.asin(_clip(out[8] / max(speed, 1e-5), -1.0, 1.0))
    a_raw = (speed - x[e + 9]) / dt
    out[11] = a_a * a_raw + (1.0 - a_a) * x[e + 11]
    for i in range(12):
        out[15 + i] = m[i]
    out[27] = w_m


@kernel(inner=True)
def _pid_step(p, k, x, s, setpoint, measurement, applied, out):
    """:func:`controllers.pid._step_scalar` with the gains at ``p[k:k + 9]`` and the state at ``x[s:s + 3]``:
    ``out = (command, unconstrained, preview, integral, error, derivative)``."""
    e = setpoint - measurement
    ts = p[k + 3]
    d_prev = x[s + 2]
    d = d_prev + p[k + 8] * ((e - x[s + 1]) / ts - d_prev)
    pd = p[k] * e + p[k + 2] * d
    u = pd + x[s]
    lo, hi, lim = p[k + 5], p[k + 6], p[k + 4]
    out[0] = _clip(u, lo, hi)
    out[1] = u
    out[2] = _clip(pd, lo, hi)
    out[3] = _clip(x[s] + p[k + 1] * e * ts + p[k + 7] * (applied - u), -lim, lim)
    out[4] = e
    out[5] = d


_INIT, _GROUND_ROLL, _ROTATION, _CLIMB_OUT, _HANDOVER, _CRUISE = range(6)


@kernel((IN1, IN1, IN1, IN1, F8, F8, F8, F8, I8, I8, OUT1))
def law(x, work, p, headings, cross, path_course, altitude, curvature_ff, segment, index, new):
    """``new``: the flat next state of the tick from the state ``x``, :func:`estimate`'s ``work``, the route's
    segment ``headings``, the reference point (``cross`` m, ``path_course`` rad, ``altitude`` m, its route
    ``segment`` and sample ``index``) and the previewed curvature (1/m)."""
    e = ESTIMATE
    st, mem = STATUS, MEMORY
    vx, vy = work[6], work[7]
    speed_est = work[9]
    # path following: bank and course setpoint
    speed = math.hypot(vx, vy)
    chi_d = _wrap(path_course - math.atan(cross / p[D_CT]))
    course = math.atan2(vy, vx) if speed > 1e-9 else path_course
    lateral = speed * speed * curvature_ff + p[K_CHI] * speed * _wrap(chi_d - course)
    bank_path = -math.atan(lateral / p[G_PF])
    # setpoints
    gmax = p[GAMMA_MAX]
    sp_speed = p[SPEED_SP]
    sp_gamma = _clip(math.atan2(p[K_H] * (altitude - work[2]), p[D_LOOK]), -gmax, gmax)
    sp_heading = chi_d
    sp_accel = p[K_V] * (sp_speed - speed_est)
    n = int(p[N_SEGMENTS])
    waypoint_prev = int(round(x[st]))
    waypoint = 1 if (waypoint_prev == n and segment != n and segment != 1) else segment
    roll_est, pitch_est = work[3], work[4]
    # TECS
    g, w = p[G], p[WEIGHT]
    a_b = _clip(sp_accel, p[A_LO], p[A_HI])
    te_c = sp_gamma + a_b / g
    te_e = work[10] + work[11] / g
    ed_c = sp_gamma - a_b / g
    ed_e = work[10] - work[11] / g
    n_ex = 1.0 / max(math.cos(roll_est), 0.5) - 1.0
    t_ff = p[TRIM_THRUST] + w * (te_c + p[TURN_THRUST] * n_ex)
    theta_ff = p[TURN_PITCH] * n_ex
    r_t = np.empty(6)
    r_p = np.empty(6)
    _pid_step(p, T_PID, x, mem + 12, te_c, te_e, x[TECS_COMMANDS + 1] - t_ff, r_t)
    _pid_step(p, P_PID, x, mem + 15, ed_c, ed_e, x[TECS_COMMANDS] - theta_ff, r_p)
    t_max, p_max = p[MAX_THRUST], p[PITCH_LIMIT]
    tecs_pitch = _clip(theta_ff + r_p[1], -p_max, p_max)
    tecs_thrust = _clip(t_ff + r_t[1], 0.0, t_max)
    pitch_preview = _clip(theta_ff + r_p[2], -p_max, p_max)
    thrust_preview = _clip(t_ff + r_t[2], 0.0, t_max)
    # takeoff phase: the transition on this tick's estimate, then the phase's law
    dt = p[DT]
    phase = int(round(x[st + 1]))
    blend, pitch_cmd, runway = x[st + 2], x[mem + 20], x[mem + 24]
    gamma_state = np.empty(3)
    for i in range(3):
        gamma_state[i] = x[mem + 21 + i]
    z, speed_k = work[2], work[9]
    if phase == _INIT:
        if p[RUNWAY_GIVEN] > 0.5:
            runway = p[RUNWAY]
        else:
            runway = headings[min(max(waypoint_prev, 1), n) - 1]
        pitch_cmd = -p[GROUND_UP]
        if p[ENABLED] > 0.5 and work[17] < p[LIFTOFF]:  # the measured height
            phase, blend = _GROUND_ROLL, 0.0
        else:
            phase, blend = _CRUISE, 1.0
    elif phase == _GROUND_ROLL and speed_k >= p[ROTATION_SPEED]:
        phase = _ROTATION
    elif phase == _ROTATION and z >= p[LIFTOFF]:
        phase = _CLIMB_OUT
    elif phase == _CLIMB_OUT and z >= p[CLIMBOUT]:
        phase = _HANDOVER
    if phase == _HANDOVER:
        blend = min(1.0, blend + dt / p[HANDOVER])
        if blend >= 1.0:
            phase = _CRUISE
    law_thrust = p[MAX_THRUST]
    step = p[PITCH_RATE] * dt
    flying = True
    roll_target, yaw_target = 0.0, 0.0
    if phase == _CRUISE:
        blend = 1.0
        roll_limit = p[ROLL_LIMIT]
    elif phase == _GROUND_ROLL or phase == _ROTATION:
        target = -(p[GROUND_UP] if phase == _GROUND_ROLL else p[ROTATION_UP])
        pitch_cmd = _rate_limit(target, pitch_cmd, step)
        yaw_target = _clip(p[RUDDER_GAIN] * _wrap(runway - work[5]), -p[YAW_LIMIT], p[YAW_LIMIT])
        flying = False
        roll_limit = p[ROLL_LIMIT]
    else:  # CLIMB_OUT and HANDOVER: hold the climb flight-path angle with full thrust
        auth = p[AUTHORITY]
        r_g = np.empty(6)
        _pid_step(p, G_PID, x, mem + 21, p[CLIMB_GAMMA], work[10], _clip(-pitch_cmd - p[ROTATION_UP], -auth, auth),
                  r_g)
        gamma_state[0], gamma_state[1], gamma_state[2] = r_g[3], r_g[4], r_g[5]
        pitch_cmd = _rate_limit(-(p[ROTATION_UP] + r_g[0]), pitch_cmd, step)
        roll_limit = p[CLIMB_BANK] if phase == _CLIMB_OUT else p[ROLL_LIMIT]
    lam = blend
    pitch = (1.0 - lam) * pitch_cmd + lam * tecs_pitch
    thrust = (1.0 - lam) * law_thrust + lam * tecs_thrust
    # attitude and sticks
    e_c = -_wrap(sp_heading - math.atan2(vy, vx))
    target = bank_path if flying else roll_target
    roll_state = _clip(_rate_limit(target, x[st + 4], p[ROLL_STEP]), -roll_limit, roll_limit)
    yaw_prev = x[COMMAND + 2]
    if flying:
        rate = -p[G_PF] * math.sin(roll_state) / max(speed_est, 1.0)
        yaw = _rate_limit(_clip(p[YAW_GAIN] * rate, -1.0, 1.0), yaw_prev, 0.1)
    else:
        yaw = yaw_target
    trim = x[mem + 19] if flying else 0.0
    roll_command = roll_state + trim
    lim = p[PITCH_STICK_LIMIT]
    new[COMMAND] = _clip(p[TO_AILERON] * roll_command, -1.0, 1.0)
    new[COMMAND + 1] = _clip(p[TRIM_ELEVATOR] + p[TO_ELEVATOR] * pitch
                             + _clip(p[PITCH_KP] * (pitch - pitch_est), -lim, lim), -1.0, 1.0)
    new[COMMAND + 2] = _clip(yaw, -1.0, 1.0)
    new[COMMAND + 3] = _clip(thrust / p[MAX_THRUST], 0.0, 1.0)
    if flying:
        saturated = abs(p[TO_AILERON] * (roll_state + trim)) >= 1.0
        if not saturated:
            lim = p[TRIM_LIM]
            trim = _clip(trim + p[TRIM_KI] * dt * (roll_state - roll_est), -lim, lim)
    new[SETPOINTS], new[SETPOINTS + 1], new[SETPOINTS + 2], new[SETPOINTS + 3] = sp_speed, sp_gamma, sp_heading, \
        sp_accel
    new[TECS_COMMANDS], new[TECS_COMMANDS + 1] = pitch, thrust
    new[TECS_COMMANDS + 2], new[TECS_COMMANDS + 3] = pitch_preview, thrust_preview
    for i in range(15):
        new[e + i] = work[i]
    bank_limit = p[ROLL_LIMIT]
    values = (float(waypoint), float(phase), blend, e_c, roll_state, _clip(bank_path, -bank_limit, bank_limit),
              pitch_preview, tecs_pitch, tecs_thrust, work[27], p[STABILIZER_US])
    for i in range(11):
        new[st + i] = values[i]
    for i in range(12):
        new[mem + i] = work[15 + i]
    for i in range(3):
        new[mem + 12 + i] = r_t[3 + i]
        new[mem + 15 + i] = r_p[3 + i]
        new[mem + 21 + i] = gamma_state[i]
    new[mem + 18] = float(index)
    new[mem + 19] = trim
    new[mem + 20] = pitch_cmd
    new[mem + 24] = runway
