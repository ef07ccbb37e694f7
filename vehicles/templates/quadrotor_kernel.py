"""The multirotor plant's float hot path, compiled: loads and time derivative in one nopython kernel.

:func:`derivative` is the same arithmetic as :func:`vehicles.templates.quadrotor.loads`
followed by :func:`vehicles.templates.quadrotor.time_derivative`, operation for
operation (same order, no fast-math, so the results agree bit for bit on this
machine; a test compares them on random states to 1e-12 relative). The generic
Python functions stay the one definition for AutoDiffXd and for reading; this kernel
serves the float plant only, with its parameters packed once into arrays
(:func:`pack`). Compiled by numba in nopython mode with an on-disk cache, so a
process pays the compilation once per installation and each later run loads it.

The state is the plant's (13 + n): ``[p_world (m, ENU), v_body (m/s, FLU), q_wxyz,
omega_body (rad/s, FLU), rotor speeds as fractions of omega_max]``.
"""

from __future__ import annotations

import math

import numpy as np

from systems import rigid_body_kernel
from systems.jit import IN1, IN2, OUT1, OUT2, kernel

# Indices of the packed scalar parameters (:func:`pack`).
(_CT, _OMEGA_MAX, _OMEGA_MIN, _MOTOR_A, _MOTOR_B, _SMOOTHING2, _AX, _AY, _AZ, _LX, _LY, _LZ, _DP, _DQ, _DR,
 _GROUND, _K, _C, _CT_GEAR, _REGULARISATION) = range(20)
SCALARS = 20


def pack(params, regularisation_m2_s2: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(scalars, rotor_moment (n, 3), gear_points (m, 3), rigid body)``: a parameter set as the kernel's arrays."""
    hot = params._hot
    c = params.contact
    s = np.zeros(SCALARS)
    s[_CT], s[_OMEGA_MAX], s[_OMEGA_MIN] = hot.ct, hot.omega_max, hot.omega_min
    s[_MOTOR_A], s[_MOTOR_B], s[_SMOOTHING2] = hot.motor_a, hot.motor_b, hot.smoothing2
    s[_AX:_AZ + 1], s[_LX:_LZ + 1], s[_DP:_DR + 1] = hot.half_rho_cda, hot.linear_drag, hot.rate_damping
    s[_GROUND] = hot.ground_z
    s[_K], s[_C], s[_CT_GEAR] = c.stiffness_n_m, c.normal_damping_n_s_m, c.tangential_damping_n_s_m
    s[_REGULARISATION] = regularisation_m2_s2
    return (s, np.array(hot.rotor_moment, dtype=float), np.array(params.gear_points_m, dtype=float),
            rigid_body_kernel.pack(params.rigid_body))


@kernel((IN1, IN1, IN1, IN2, IN2, OUT1, OUT1, OUT2))
def loads(x, wind, s, rotor_moment, gear, force, moment, leg_forces):
    """The non-gravity body wrench at state ``x`` in the ENU ``wind`` (3, m/s) into ``force`` and ``moment``
    (3 each, FLU) and the world gear forces into ``leg_forces`` (m, 3); returns the body-to-world matrix (3, 3).
    The drag acts on the air-relative body velocity ``v_b - R^T wind``."""
    pz, u, v, w = x[2], x[3], x[4], x[5]
    p, q, r = x[10], x[11], x[12]
    ct, omega_max = s[_CT], s[_OMEGA_MAX]

    thrust = 0.0
    mx = 0.0
    my = 0.0
    mz = 0.0
    for i in range(rotor_moment.shape[0]):
        wi = x[13 + i] * omega_max
        f = ct * wi * wi
        thrust = thrust + f
        mx = mx + rotor_moment[i, 0] * f
        my = my + rotor_moment[i, 1] * f
        mz = mz + rotor_moment[i, 2] * f

    R = rigid_body_kernel.rotation(x)
    ua = u - (R[0, 0] * wind[0] + R[1, 0] * wind[1] + R[2, 0] * wind[2])
    va = v - (R[0, 1] * wind[0] + R[1, 1] * wind[1] + R[2, 1] * wind[2])
    wa = w - (R[0, 2] * wind[0] + R[1, 2] * wind[1] + R[2, 2] * wind[2])
    speed = math.sqrt(ua * ua + va * va + wa * wa + s[_REGULARISATION])
    fx = -(s[_AX] * speed + s[_LX]) * ua
    fy = -(s[_AY] * speed + s[_LY]) * va
    fz = thrust - (s[_AZ] * speed + s[_LZ]) * wa
    mx = mx + s[_DP] * p
    my = my + s[_DQ] * q
    mz = mz + s[_DR] * r

    ground, k, c, ctg = s[_GROUND], s[_K], s[_C], s[_CT_GEAR]
    touching = False
    gx = 0.0
    gy = 0.0
    gz = 0.0
    gmx = 0.0
    gmy = 0.0
    gmz = 0.0
    for i in range(gear.shape[0]):
        ex, ey, ez = gear[i, 0], gear[i, 1], gear[i, 2]
        h = pz + R[2, 0] * ex + R[2, 1] * ey + R[2, 2] * ez
        if h < ground:
            touching = True
            bx, by, bz = u + (q * ez - r * ey), v + (r * ex - p * ez), w + (p * ey - q * ex)
            vx = R[0, 0] * bx + R[0, 1] * by + R[0, 2] * bz
            vy = R[1, 0] * bx + R[1, 1] * by + R[1, 2] * bz
            vz = R[2, 0] * bx + R[2, 1] * by + R[2, 2] * bz
            normal = k * (ground - h) - c * vz
            lx, ly, lz = -ctg * vx, -ctg * vy, normal if normal > 0 else 0.0
        else:
            lx, ly, lz = 0.0, 0.0, 0.0
        leg_forces[i, 0], leg_forces[i, 1], leg_forces[i, 2] = lx, ly, lz
        fbx = R[0, 0] * lx + R[1, 0] * ly + R[2, 0] * lz
        fby = R[0, 1] * lx + R[1, 1] * ly + R[2, 1] * lz
        fbz = R[0, 2] * lx + R[1, 2] * ly + R[2, 2] * lz
        gx, gy, gz = gx + fbx, gy + fby, gz + fbz
        gmx, gmy, gmz = gmx + (ey * fbz - ez * fby), gmy + (ez * fbx - ex * fbz), gmz + (ex * fby - ey * fbx)
    if touching:
        fx, fy, fz = fx + gx, fy + gy, fz + gz
        mx, my, mz = mx + gmx, my + gmy, mz + gmz
    force[0], force[1], force[2] = fx, fy, fz
    moment[0], moment[1], moment[2] = mx, my, mz
    return R


@kernel()
def specific_force(x, wind, s, rotor_moment, gear, inv_mass, out):
    """The specific force ``F / m`` (3, m/s^2, FLU: the non-gravity body force of :func:`loads` over the mass)
    at state ``x`` in the ENU ``wind`` into ``out``."""
    force = np.empty(3)
    moment = np.empty(3)
    leg_forces = np.empty((gear.shape[0], 3))
    loads(x, wind, s, rotor_moment, gear, force, moment, leg_forces)
    out[0], out[1], out[2] = force[0] * inv_mass, force[1] * inv_mass, force[2] * inv_mass


@kernel((IN1, IN1, IN1, IN1, IN2, IN2, IN1, OUT1))
def derivative(x, command, wind, s, rotor_moment, gear, rb, out):
    """The (13 + n) time derivative of the plant state ``x`` under the normalised ``command`` (n) in the ENU
    ``wind`` (3, m/s) into ``out``."""
    force = np.empty(3)
    moment = np.empty(3)
    leg_forces = np.empty((gear.shape[0], 3))
    R = loads(x, wind, s, rotor_moment, gear, force, moment, leg_forces)
    rigid_body_kernel.derivative(x, force, moment, rb, R, out)

    omega_max, omega_min = s[_OMEGA_MAX], s[_OMEGA_MIN]
    a, b, s2 = s[_MOTOR_A], s[_MOTOR_B], s[_SMOOTHING2]
    for i in range(rotor_moment.shape[0]):
        uc = command[i]
        if uc < 0.0:
            uc = 0.0
        elif uc > 1.0:
            uc = 1.0
        wc = omega_max * uc
        if wc < omega_min:
            wc = omega_min
        e = wc - x[13 + i] * omega_max
        root = math.sqrt(e * e + s2)
        out[13 + i] = (a + b * e / root) * e / omega_max
