"""The fixed-wing plant's float hot path, compiled: deflections, air data, stall-blended aerodynamics,
thrust and landing gear into the total body wrench, in one nopython kernel (numba, on-disk cache).

:func:`wrench` is :func:`vehicles.templates.fixed_wing.dynamics._wrench` for floats with the same
arithmetic (a test compares the two on random states and controls, airborne and on the gear, to
1e-12); the generic functions stay the definition and the AutoDiffXd path. :func:`pack` turns a
:class:`~vehicles.templates.fixed_wing.parameters.FixedWingParameters` into its arrays once.
:func:`derivative` is the plant's whole float vector field in one call (:func:`wrench`, then
:func:`systems.rigid_body_kernel.derivative`) on the single array of :func:`pack_derivative`: one
array argument instead of six, since each argument costs the compiled call's dispatch time.
"""

from __future__ import annotations

import math

import numpy as np

from systems import rigid_body_kernel
from systems.jit import IN1, IN2, OUT1, kernel


def pack(params) -> tuple:
    """``(aero (33,), limits (4,), gear (8,), points (m, 3), gains (3,))`` of a parameter set.

    ``gear``: stiffness, damping, lateral damping, friction, max normal force, steer gain, the
    tail-wheel index (-1: none), and 1.0 when the plant has gear (0.0 otherwise), then the clearance.
    """
    k, cv, cxy, mu, nmax, steer, tail = params._gear
    gear = np.array([k, cv, cxy, mu, nmax, steer, -1.0 if tail is None else float(tail),
                     1.0 if params.has_gear else 0.0, params._clearance_m])
    return (np.array(params._aero, dtype=float), np.array(params._limits, dtype=float), gear,
            np.array(params.gear.points_body, dtype=float), np.array(params._gains, dtype=float))


@kernel()
def _clip(x, lo, hi):
    return lo if x < lo else (hi if x > hi else x)


@kernel()
def _deflections(controls, limits):
    """``(delta_a, delta_e, delta_r, throttle)`` of :func:`~vehicles.templates.fixed_wing.aerodynamics.control_deflections`."""
    ma, me, mr = limits[0], limits[1], limits[2]
    return (_clip(ma * controls[0], -ma, ma), _clip(me * controls[1], -me, me), _clip(-mr * controls[2], -mr, mr),
            _clip(controls[3], 0.0, 1.0))


@kernel()
def _air_data(x, wind, aero, R):
    """``(Vt, alpha, beta, U, V, W)`` of the air-relative body velocity ``v_b - R^T wind`` (FRD ``U, V, W``)."""
    ua = x[3] - (R[0, 0] * wind[0] + R[1, 0] * wind[1] + R[2, 0] * wind[2])
    va = x[4] - (R[0, 1] * wind[0] + R[1, 1] * wind[1] + R[2, 1] * wind[2])
    wa = x[5] - (R[0, 2] * wind[0] + R[1, 2] * wind[1] + R[2, 2] * wind[2])
    iw, eps = aero[4], aero[32]
    U, V, W = ua, -va, -wa
    vt = math.sqrt(U * U + V * V + W * W) + eps
    alpha = math.atan2(W, U) + iw
    beta = math.atan2(V, math.sqrt(U * U + W * W) + eps)
    return vt, alpha, beta, U, V, W


@kernel((IN1, IN1, IN1, IN1, IN1, IN1, IN2, IN1, OUT1, OUT1))
def wrench(x, controls, wind, aero, limits, gear, points, gains, force, moment):
    """The total non-gravity body force and moment (FLU, N and N m) at state ``x`` under ``controls`` in the
    ENU ``wind`` (3, m/s): the aerodynamics see the air-relative body velocity ``v_b - R^T wind``."""
    mr, thrust_max = limits[2], limits[3]
    da, de, dr, thr = _deflections(controls, limits)

    u, v, w, p, q, r = x[3], x[4], x[5], x[10], x[11], x[12]
    rho, S, b, c, eps = aero[0], aero[1], aero[2], aero[3], aero[32]
    R = rigid_body_kernel.rotation(x)
    vt, alpha, beta, U, V, W = _air_data(x, wind, aero, R)
    P, Q, Rr = p, -q, -r

    CL0, CLa, CD0, k_ind, CD0_fp, CY_fp, Cm0, Cma, Cmq, Cmde = (aero[5], aero[6], aero[7], aero[8], aero[9],
                                                                aero[10], aero[11], aero[12], aero[13], aero[14])
    CYb, CYda, CYdr, CYp, CYr, Clb, Clp, Clr, Clda, Cldr = (aero[15], aero[16], aero[17], aero[18], aero[19],
                                                            aero[20], aero[21], aero[22], aero[23], aero[24])
    Cnb, Cnp, Cnr, Cndr, Cnda = aero[25], aero[26], aero[27], aero[28], aero[29]
    sa, ca, sb = math.sin(alpha), math.cos(alpha), math.sin(beta)
    sigma = 0.5 * (1.0 + math.tanh((alpha - aero[30]) * aero[31]))
    lin = 1.0 - sigma
    cl_lin = CL0 + CLa * alpha
    hb = b / (2.0 * vt)
    hc = c / (2.0 * vt)
    cy_lin = CYb * beta + CYda * da + CYdr * dr + hb * (CYp * P + CYr * Rr)
    CL = lin * cl_lin + sigma * (2.0 * sa * ca)
    CD = lin * (CD0 + k_ind * cl_lin * cl_lin) + sigma * (CD0_fp + 2.0 * sa * sa)
    CY = lin * cy_lin + sigma * (CY_fp * sb * ca)
    Cl = Clda * da + Cldr * dr + Clb * beta + hb * (Clp * P + Clr * Rr)
    Cm = Cm0 + Cma * alpha + Cmde * de + Cmq * hc * Q
    Cn = Cnb * beta + Cndr * dr + Cnda * da + hb * (Cnp * P + Cnr * Rr)

    x1, x2, x3 = U / vt, V / vt, W / vt
    if x3 * x3 < x1 * x1:
        d = x3
        t1, t2, t3 = -d * x1, -d * x2, 1.0 - d * x3
    else:
        d = x1
        t1, t2, t3 = 1.0 - d * x1, -d * x2, -d * x3
    n = math.sqrt(t1 * t1 + t2 * t2 + t3 * t3) + eps
    z1, z2, z3 = t1 / n, t2 / n, t3 / n
    y1, y2, y3 = z2 * x3 - z3 * x2, z3 * x1 - z1 * x3, z1 * x2 - z2 * x1
    qs = 0.5 * rho * vt * vt * S
    f1 = qs * (-CD * x1 + CY * y1 - CL * z1)
    f2 = qs * (-CD * x2 + CY * y2 - CL * z2)
    f3 = qs * (-CD * x3 + CY * y3 - CL * z3)
    aero_gain, ground_gain = gains[0], gains[1]
    force[0] = aero_gain * f1 + thrust_max * thr
    force[1] = aero_gain * -f2
    force[2] = aero_gain * -f3
    moment[0] = aero_gain * (qs * b * Cl)
    moment[1] = aero_gain * -(qs * c * Cm)
    moment[2] = aero_gain * -(qs * b * Cn)

    if gear[7] == 0.0 or not x[2] < gear[8]:
        return
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = (R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2],
                                                   R[2, 0], R[2, 1], R[2, 2])
    k, cv, cxy, mu, nmax, steer, tail = gear[0], gear[1], gear[2], gear[3], gear[4], gear[5], int(gear[6])
    touching = False
    gx = gy = gz = gmx = gmy = gmz = 0.0
    tail_vx = 0.0
    tail_down = False
    for i in range(points.shape[0]):
        ex, ey, ez = points[i, 0], points[i, 1], points[i, 2]
        h = x[2] + r20 * ex + r21 * ey + r22 * ez
        bx, by, bz = u + (q * ez - r * ey), v + (r * ex - p * ez), w + (p * ey - q * ex)
        vx = r00 * bx + r01 * by + r02 * bz
        vy = r10 * bx + r11 * by + r12 * bz
        vz = r20 * bx + r21 * by + r22 * bz
        if i == tail:
            tail_vx = vx
            tail_down = h < 0.0
        if h < 0.0:
            touching = True
            normal = _clip(k * (-h) - cv * vz, 0.0, nmax)
            fx, fy = -cxy * vx, -cxy * vy
            scale = mu * normal / (math.sqrt(fx * fx + fy * fy) + 1e-9)
            if scale > 1.0:
                scale = 1.0
            lx, ly, lz = scale * fx, scale * fy, normal
        else:
            lx, ly, lz = 0.0, 0.0, 0.0
        fbx = r00 * lx + r10 * ly + r20 * lz
        fby = r01 * lx + r11 * ly + r21 * lz
        fbz = r02 * lx + r12 * ly + r22 * lz
        gx, gy, gz = gx + fbx, gy + fby, gz + fbz
        gmx, gmy, gmz = gmx + (ey * fbz - ez * fby), gmy + (ez * fbx - ex * fbz), gmz + (ex * fby - ey * fbx)
    if not touching:
        return
    if tail_down:
        steer_angle = mr * _clip(controls[2], -1.0, 1.0)
        gmz = gmz + steer * steer_angle * (math.sqrt(tail_vx * tail_vx + 1.0) - 1.0)
    force[0] = force[0] + ground_gain * gx
    force[1] = force[1] + ground_gain * gy
    force[2] = force[2] + ground_gain * gz
    moment[0] = moment[0] + ground_gain * gmx
    moment[1] = moment[1] + ground_gain * gmy
    moment[2] = moment[2] + ground_gain * gmz



_AERO, _LIMITS, _GEAR, _GAINS, _RIGID_BODY = 33, 4, 9, 3, rigid_body_kernel.SIZE
_POINTS = _AERO + _LIMITS + _GEAR + _GAINS + _RIGID_BODY


def pack_derivative(params) -> np.ndarray:
    """One flat array for :func:`derivative`: :func:`pack`'s arrays (the points row-major), then
    :func:`systems.rigid_body_kernel.pack` of the mass properties (one array: a fast compiled call)."""
    aero, limits, gear, points, gains = pack(params)
    rb = rigid_body_kernel.pack(params.mass.rigid_body)
    assert (aero.size, limits.size, gear.size, gains.size, rb.size) == (_AERO, _LIMITS, _GEAR, _GAINS, _RIGID_BODY)
    return np.concatenate([aero, limits, gear, gains, rb, points.ravel()])


@kernel()
def derivative(x, controls, wind, packed, out):
    """The 13 state derivatives into ``out``: :func:`wrench` then :func:`systems.rigid_body_kernel.derivative`
    with the parameters of :func:`pack_derivative` (the plant's ``DoCalcTimeDerivatives``, one call)."""
    a = _AERO
    b = a + _LIMITS
    g = b + _GEAR
    n = g + _GAINS
    points = packed[_POINTS:].reshape((-1, 3))
    force, moment = np.empty(3), np.empty(3)
    wrench(x, controls, wind, packed[:a], packed[a:b], packed[b:g], points, packed[g:n], force, moment)
    rigid_body_kernel.derivative(x, force, moment, packed[n:_POINTS], rigid_body_kernel.rotation(x), out)


@kernel((IN1, IN1, IN1, IN1, OUT1))
def specific_force(x, controls, wind, packed, out):
    """The specific force ``F_b / m`` (FLU, m/s^2) of :func:`wrench` into ``out`` (the plant's ``specific_force_body``),
    with the parameters of :func:`pack_derivative`."""
    a = _AERO
    b = a + _LIMITS
    g = b + _GEAR
    n = g + _GAINS
    force, moment = np.empty(3), np.empty(3)
    wrench(x, controls, wind, packed[:a], packed[a:b], packed[b:g], packed[_POINTS:].reshape((-1, 3)), packed[g:n],
           force, moment)
    inv_m = packed[g + 2]
    out[0], out[1], out[2] = force[0] * inv_m, force[1] * inv_m, force[2] * inv_m


@kernel((IN1, IN1, IN1, IN1, OUT1))
def air_data(x, controls, wind, packed, out):
    """The plant's ``air_data`` into ``out``: airspeed, alpha (incl. incidence), beta, the three deflections and the
    clipped throttle (:func:`_air_data`, :func:`_deflections`), with the parameters of :func:`pack_derivative`."""
    vt, alpha, beta, _, _, _ = _air_data(x, wind, packed[:_AERO], rigid_body_kernel.rotation(x))
    da, de, dr, thr = _deflections(controls, packed[_AERO:_AERO + _LIMITS])
    out[0], out[1], out[2], out[3], out[4], out[5], out[6] = vt, alpha, beta, da, de, dr, thr
