"""The stabilizer surrogate's hold sample, compiled: :func:`vehicles.cubs2.surrogate.vehicle_signals` then
:func:`vehicles.cubs2.surrogate.surrogate_law` for floats, in one nopython kernel (numba, on-disk cache).

The same arithmetic, operation for operation, as the generic functions (which stay the definition; a test
compares the two on random states and sticks to 1e-12). :func:`pack` turns a
:class:`~vehicles.cubs2.surrogate.SurrogateParameters` into its array once.
"""

from __future__ import annotations

import math

import numpy as np

from systems.jit import F8, IN1, OUT1, kernel

SIZE = 15
"""``[v_lo, v_hi, phi_max, theta_max, v_blend, k_prot, K_phi, K_theta, p_max, q_max, r_max, k_p, k_q, k_r,
airspeed eps]``."""


def pack(params, airspeed_eps_m_s: float) -> np.ndarray:
    """The kernel's parameter array of a :class:`~vehicles.cubs2.surrogate.SurrogateParameters`."""
    p = params
    return np.array([p.protection_speed_low_m_s, p.protection_speed_high_m_s, p.max_roll_setpoint_rad,
                     p.max_pitch_setpoint_rad, p.protection_blend_speed_m_s, p.protection_pitch_slope_rad_per_m_s,
                     p.roll_tilt_gain, p.pitch_tilt_gain, p.max_roll_rate_rad_s, p.max_pitch_rate_rad_s,
                     p.max_yaw_rate_rad_s, *p.rate_gains, airspeed_eps_m_s], dtype=float)


@kernel()
def _clip(x, lo, hi):
    return lo if x < lo else (hi if x > hi else x)


@kernel((IN1, IN1, F8, IN1, OUT1))
def hold_sample(state, pilot_command, armed, packed, out):
    """``out = (aileron, elevator, rudder, throttle, phi_sp, theta_sp)``: the surrogate law of the sticks
    ``pilot_command`` (4), the armed level and the 13-entry rigid-body ``state`` (its gyro, up_body and
    airspeed) with the parameters of :func:`pack`."""
    u, v, w = state[3], state[4], state[5]
    qw, qx, qy, qz = state[6], state[7], state[8], state[9]
    ux, uy, uz = 2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx), qw * qw - qx * qx - qy * qy + qz * qz
    wx, wy, wz = state[10], state[11], state[12]
    speed = math.sqrt(u * u + v * v + w * w) + packed[14]
    s1, s2, s3, s4 = pilot_command[0], pilot_command[1], pilot_command[2], pilot_command[3]
    a = _clip(armed, 0.0, 1.0)
    v_lo, v_hi = packed[0], packed[1]
    authority = _clip((speed - v_lo) / (v_hi - v_lo), 0.0, 1.0)
    phi_max, theta_max = packed[2], packed[3]
    phi_sp = a * _clip(phi_max * s1, -phi_max, phi_max)
    theta_sp = a * _clip(theta_max * (min(s2, 0.0) + authority * max(s2, 0.0)), -theta_max, theta_max)
    w_low = _clip((v_lo - speed) / packed[4], 0.0, 1.0)
    theta_prot = -packed[5] * max(v_lo - speed, 0.0)
    theta_eff = theta_sp + w_low * (min(theta_sp, theta_prot) - theta_sp)
    cp = math.cos(theta_eff)
    dx, dy, dz = -math.sin(theta_eff), cp * math.sin(phi_sp), cp * math.cos(phi_sp)
    e1 = uy * dz - uz * dy
    e2 = uz * dx - ux * dz
    p_sp = _clip(-packed[6] * e1, -packed[8], packed[8])
    q_sp = _clip(packed[7] * e2, -packed[9], packed[9])
    r_sp = packed[10] * s3
    out[0] = a * _clip(packed[11] * (p_sp - wx), -1.0, 1.0)
    out[1] = a * _clip(packed[12] * (q_sp + wy), -1.0, 1.0)
    out[2] = a * _clip(packed[13] * (r_sp - wz), -1.0, 1.0)
    out[3] = a * _clip(s4, 0.0, 1.0)
    out[4] = phi_sp
    out[5] = theta_sp
