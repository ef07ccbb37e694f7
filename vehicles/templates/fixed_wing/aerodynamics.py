"""Fixed-wing aerodynamics: surface deflections, the stall-blended coefficients and the body wrench (cubs2.md §2.3).

Public functions check their arguments; the underscored ones (``_deflections``, ``_air_data``,
``_aero``) are the unchecked plain-scalar bodies the plant's hot path calls. Everything is
computed in FRD, as the reference does, and returned in FLU.
"""

from __future__ import annotations

from geometry._scalar import clip, vector

from ._math import math_of
from .parameters import FixedWingParameters, check_parameters


def control_deflections(aileron, elevator, rudder, throttle, params: FixedWingParameters):
    """``(delta_a, delta_e, delta_r, throttle)``: deflections (rad) and clipped throttle (cubs2.md §2.3 item 6).

    ``delta = clip(max * command, -max, max)``; the rudder is flipped into an FRD deflection,
    ``delta_r = clip(-max_rudder * rudder, -max_rudder, max_rudder)``; ``throttle`` is clipped to [0, 1].
    """
    return _deflections(aileron, elevator, rudder, throttle, check_parameters(params))


def _deflections(aileron, elevator, rudder, throttle, params):
    ma, me, mr, _ = params._limits
    return (clip(ma * aileron, -ma, ma), clip(me * elevator, -me, me), clip(-mr * rudder, -mr, mr),
            clip(throttle, 0.0, 1.0))


def stall_blend(alpha, params: FixedWingParameters):
    """``sigma = (1 + tanh((alpha - alpha_stall) / blend_width)) / 2`` (alpha incl. incidence, rad)."""
    return _blend(alpha, check_parameters(params))


def _blend(alpha, params):
    a = params._aero
    return 0.5 * (1.0 + math_of(alpha).tanh((alpha - a[30]) * a[31]))


def aerodynamic_coefficients(alpha, beta, airspeed, P, Q, R, delta_a, delta_e, delta_r, params: FixedWingParameters):
    """``(CL, CD, CY, Cl, Cm, Cn)`` of cubs2.md §2.3 items 7-9 (FRD convention).

    ``alpha`` includes the incidence (rad), ``beta`` (rad), ``airspeed`` Vt (m/s, > 0), FRD body
    rates ``P, Q, R`` (rad/s), deflections (rad, rudder in the FRD sign). Branch-free: runs
    elementwise on numpy float arrays (e.g. an alpha sweep) and on AutoDiffXd.
    """
    return _coefficients(alpha, beta, airspeed, P, Q, R, delta_a, delta_e, delta_r, check_parameters(params))


def _coefficients(alpha, beta, airspeed, P, Q, R, delta_a, delta_e, delta_r, params):
    (_rho, _S, b, c, _iw, CL0, CLa, CD0, k_ind, CD0_fp, CY_fp, Cm0, Cma, Cmq, Cmde,
     CYb, CYda, CYdr, CYp, CYr, Clb, Clp, Clr, Clda, Cldr,
     Cnb, Cnp, Cnr, Cndr, Cnda, _a_stall, _inv_width, _eps) = params._aero
    m = math_of(alpha)
    sa, ca, sb = m.sin(alpha), m.cos(alpha), m.sin(beta)
    sigma = _blend(alpha, params)
    lin = 1.0 - sigma
    cl_lin = CL0 + CLa * alpha
    hb = b / (2.0 * airspeed)
    hc = c / (2.0 * airspeed)
    cy_lin = CYb * beta + CYda * delta_a + CYdr * delta_r + hb * (CYp * P + CYr * R)
    CL = lin * cl_lin + sigma * (2.0 * sa * ca)
    CD = lin * (CD0 + k_ind * cl_lin * cl_lin) + sigma * (CD0_fp + 2.0 * sa * sa)
    CY = lin * cy_lin + sigma * (CY_fp * sb * ca)
    Cl = Clda * delta_a + Cldr * delta_r + Clb * beta + hb * (Clp * P + Clr * R)
    Cm = Cm0 + Cma * alpha + Cmde * delta_e + Cmq * hc * Q
    Cn = Cnb * beta + Cndr * delta_r + Cnda * delta_a + hb * (Cnp * P + Cnr * R)
    return CL, CD, CY, Cl, Cm, Cn


def _air_data(u, v, w, params):
    """``(Vt, alpha, beta, U, V, W)`` from FLU body velocity components."""
    eps, iw = params._aero[32], params._aero[4]
    U, V, W = u, -v, -w
    m = math_of(U)
    vt = m.sqrt(U * U + V * V + W * W) + eps
    alpha = m.atan2(W, U) + iw
    beta = m.atan2(V, m.sqrt(U * U + W * W) + eps)
    return vt, alpha, beta, U, V, W


def _aero(u, v, w, p, q, r, da, de, dr, params):
    """FLU aerodynamic force and moment lists and ``(Vt, alpha, beta)``; the body of :func:`aerodynamic_wrench`."""
    vt, alpha, beta, U, V, W = _air_data(u, v, w, params)
    rho, S, b, c = params._aero[:4]
    eps = params._aero[32]
    P, Q, Rr = p, -q, -r
    CL, CD, CY, Cl, Cm, Cn = _coefficients(alpha, beta, vt, P, Q, Rr, da, de, dr, params)
    # Wind axes (FRD): wx along the air velocity, wz by Gram-Schmidt on e_z (or e_x), wy = wz x wx.
    x1, x2, x3 = U / vt, V / vt, W / vt
    if x3 * x3 < x1 * x1:  # noEvent in the reference: a value branch, no witness
        d = x3
        t1, t2, t3 = -d * x1, -d * x2, 1.0 - d * x3
    else:
        d = x1
        t1, t2, t3 = 1.0 - d * x1, -d * x2, -d * x3
    n = math_of(t1).sqrt(t1 * t1 + t2 * t2 + t3 * t3) + eps
    z1, z2, z3 = t1 / n, t2 / n, t3 / n
    y1, y2, y3 = z2 * x3 - z3 * x2, z3 * x1 - z1 * x3, z1 * x2 - z2 * x1
    qs = 0.5 * rho * vt * vt * S
    f1 = qs * (-CD * x1 + CY * y1 - CL * z1)
    f2 = qs * (-CD * x2 + CY * y2 - CL * z2)
    f3 = qs * (-CD * x3 + CY * y3 - CL * z3)
    # FRD -> FLU: flip the y and z components.
    return [f1, -f2, -f3], [qs * b * Cl, -(qs * c * Cm), -(qs * b * Cn)], (vt, alpha, beta)


def aerodynamic_wrench(velocity_body, angular_velocity_body, deflections, params: FixedWingParameters):
    """``(F_aero, M_aero, (Vt, alpha, beta))``: the FLU body aerodynamic force (N) and moment (N m), cubs2.md §2.3.

    ``velocity_body`` (m/s) and ``angular_velocity_body`` (rad/s) are FLU; ``deflections`` are
    ``(delta_a, delta_e, delta_r)`` (rad, rudder in the FRD sign, see :func:`control_deflections`).
    """
    p = check_parameters(params)
    u, v, w = vector(velocity_body, 3, "velocity_body").tolist()
    wx, wy, wz = vector(angular_velocity_body, 3, "angular_velocity_body").tolist()
    da, de, dr = vector(deflections, 3, "deflections").tolist()
    return _aero(u, v, w, wx, wy, wz, da, de, dr, p)

