"""Tests of vehicles.templates.fixed_wing, vehicles.templates.trim and vehicles.cubs2.params.

Independent truths: the trim/stall review table of cubs2.md §2.6 and the ground-settle
review check of §2.4 (numbers computed by the spec's reviewers with numpy/scipy); the
§2.3 aerodynamics written out again below in numpy vector form with the §2.1 numbers as
literals (not read from the parameter module); the inertia as literals to recover the
body moment from the plant's angular acceleration; Newton's second law for the body
force; the world-frame geometry of a nose-up / right-wing-down / nose-left rotation;
and central differences (tests/truths.py) for the linearisation.
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from pydrake.systems.framework import EventStatus
from truths import autodiff_value_and_jacobian, central_difference

from geometry import rotations
from systems import rigid_body as rb
from systems.simulation import make_simulator
from vehicles.cubs2 import params as cubs2
from vehicles.templates import fixed_wing as fw
from vehicles.templates import trim as tr

DEG = math.pi / 180.0
MASS, G = 0.065, 9.81
J = np.array([[8.0e-4, 0.0, 1.0e-4], [0.0, 1.2e-3, 0.0], [1.0e-4, 0.0, 1.8e-3]])


@pytest.fixture(scope="module")
def free_plant():
    return fw.FixedWingPlant(cubs2.parameters(disable_ground=1.0))


@pytest.fixture(scope="module")
def gear_plant():
    return fw.FixedWingPlant(cubs2.CUBS2, cubs2.initial_state())


@pytest.fixture(scope="module")
def trim5(free_plant):
    return tr.trim_level_flight(free_plant, 5.0)


def derivative(plant, x, u):
    ctx = plant.CreateDefaultContext()
    ctx.SetContinuousState(x)
    plant.controls_port.FixValue(ctx, u)
    d = plant.AllocateTimeDerivatives()
    plant.CalcTimeDerivatives(ctx, d)
    return d.CopyToVector()


def simulate(plant, x0, u, t_end, monitor=None):
    """make_simulator: RK3 with error control (accuracy 1e-6, max step 1 ms), as the witness functions require."""
    ctx = plant.CreateDefaultContext()
    ctx.SetContinuousState(x0)
    plant.controls_port.FixValue(ctx, u)
    sim = make_simulator(plant, ctx)
    if monitor is not None:
        sim.set_monitor(monitor)
    sim.Initialize()
    sim.AdvanceTo(t_end)
    return sim, ctx


def attitude(x):
    """(R, (yaw, pitch, roll) B321) of a state's (normalised) quaternion."""
    q = np.asarray(x[6:10], float)
    R = rotations.quaternion_to_matrix(q / np.linalg.norm(q))
    return R, rotations.matrix_to_euler(R, "B321")


# --- the independent aerodynamics of cubs2.md §2.3 ----------------------------------------

C = dict(CL0=0.5, CLa=4.7, CD0=0.06, k_ind=0.09, CD0_fp=0.30, CY_fp=0.50, Cm0=0.0, Cma=-0.8, Cmq=-12.0,
         Cmde=0.3, CYb=-0.50, CYda=0.004, CYdr=-0.015, CYp=-0.15, CYr=0.20, Clb=-0.25, Clp=-0.50, Clr=0.15,
         Clda=0.05, Cldr=0.006, Cnb=0.06, Cnp=0.010, Cnr=-0.15, Cndr=0.015, Cnda=0.006)
RHO, S, B, CBAR, IW, EPS = 1.225, 0.055, 0.617, 0.09, 6 * DEG, 1e-6
A_STALL, WIDTH = 20 * DEG, 5 * DEG
MAX_AIL, MAX_ELEV, MAX_RUD, THR_MAX = 30 * DEG, 24 * DEG, 20 * DEG, 0.30


def blended_cl(alpha):
    sigma = (1 + np.tanh((alpha - A_STALL) / WIDTH)) / 2
    return (1 - sigma) * (C["CL0"] + C["CLa"] * alpha) + sigma * 2 * np.sin(alpha) * np.cos(alpha)


def reference_wrench(v_body, w_body, cmd):
    """F_b (aero + thrust) and M_b in FLU, from §2.3 in numpy vector form."""
    vel = np.array([v_body[0], -v_body[1], -v_body[2]])  # FRD
    P, Q, R = w_body[0], -w_body[1], -w_body[2]
    vt = np.linalg.norm(vel) + EPS
    alpha = math.atan2(vel[2], vel[0]) + IW
    beta = math.atan2(vel[1], math.hypot(vel[0], vel[2]) + EPS)
    qbar = 0.5 * RHO * vt**2
    wx = vel / vt
    ref = np.array([0.0, 0.0, 1.0]) if wx[2] ** 2 < wx[0] ** 2 else np.array([1.0, 0.0, 0.0])
    wz = ref - ref.dot(wx) * wx
    wz = wz / (np.linalg.norm(wz) + EPS)
    wy = np.cross(wz, wx)
    da = np.clip(MAX_AIL * cmd[0], -MAX_AIL, MAX_AIL)
    de = np.clip(MAX_ELEV * cmd[1], -MAX_ELEV, MAX_ELEV)
    dr = np.clip(-MAX_RUD * cmd[2], -MAX_RUD, MAX_RUD)
    thr = np.clip(cmd[3], 0.0, 1.0)
    sigma = (1 + math.tanh((alpha - A_STALL) / WIDTH)) / 2
    cl_lin = C["CL0"] + C["CLa"] * alpha
    kb = B / (2 * vt)
    CL = (1 - sigma) * cl_lin + sigma * 2 * math.sin(alpha) * math.cos(alpha)
    CD = (1 - sigma) * (C["CD0"] + C["k_ind"] * cl_lin**2) + sigma * (C["CD0_fp"] + 2 * math.sin(alpha) ** 2)
    cy_lin = C["CYb"] * beta + C["CYda"] * da + C["CYdr"] * dr + kb * (C["CYp"] * P + C["CYr"] * R)
    CY = (1 - sigma) * cy_lin + sigma * C["CY_fp"] * math.sin(beta) * math.cos(alpha)
    Cl = C["Clda"] * da + C["Cldr"] * dr + C["Clb"] * beta + kb * (C["Clp"] * P + C["Clr"] * R)
    Cm = C["Cm0"] + C["Cma"] * alpha + C["Cmde"] * de + C["Cmq"] * CBAR / (2 * vt) * Q
    Cn = C["Cnb"] * beta + C["Cndr"] * dr + C["Cnda"] * da + kb * (C["Cnp"] * P + C["Cnr"] * R)
    F = qbar * S * (-CD * wx + CY * wy - CL * wz)
    M = qbar * S * np.array([B * Cl, CBAR * Cm, B * Cn])
    flip = np.array([1.0, -1.0, -1.0])
    return F * flip + np.array([THR_MAX * thr, 0.0, 0.0]), M * flip, (vt, alpha, beta, da, de, dr, thr)


HAND_POINTS = [
    # linear + blend region (alpha 17 deg incl. incidence), sideslip, rates, deflections inside travel
    ((4.6, 0.7, -0.9), (0.4, -0.3, 0.25), (0.3, -0.4, 0.5, 0.6)),
    # deep stall on the e_x wind-axis branch (|alpha_body| > 45 deg), clipped aileron, rudder and throttle
    ((1.0, 0.3, -1.6), (-0.8, 0.6, -0.5), (1.4, 0.7, -1.3, 1.3)),
]


@pytest.mark.parametrize("v_body, w_body, cmd", HAND_POINTS)
def test_body_wrench_matches_hand_computed_aerodynamics(gear_plant, v_body, w_body, cmd):
    q = np.array([0.9, 0.1, -0.3, 0.2])
    x = rb.initial_state((1.0, 2.0, 10.0), v_body, q / np.linalg.norm(q), w_body)
    F_ref, M_ref, air_ref = reference_wrench(np.array(v_body), np.array(w_body), cmd)

    # The plant: F_b = m * specific force; M_b = J omega' + omega x J omega (the rigid-body equation).
    ctx = gear_plant.CreateDefaultContext()
    ctx.SetContinuousState(x)
    gear_plant.controls_port.FixValue(ctx, cmd)
    F_plant = MASS * gear_plant.specific_force_body_port.Eval(ctx)
    xdot = derivative(gear_plant, x, cmd)
    w = np.array(w_body)
    M_plant = J @ xdot[10:13] + np.cross(w, J @ w)
    np.testing.assert_allclose(F_plant, F_ref, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(M_plant, M_ref, rtol=1e-11, atol=1e-14)
    # Newton: v_b' = F/m + R^T (0, 0, -g) - omega x v_b.
    R, _ = attitude(x)
    np.testing.assert_allclose(xdot[3:6], F_ref / MASS + R.T @ [0, 0, -G] - np.cross(w, v_body), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(gear_plant.air_data_port.Eval(ctx), air_ref, rtol=1e-14, atol=1e-15)
    # The pure functions agree with the system.
    F_pure, M_pure = fw.total_wrench(x, cmd, cubs2.CUBS2)
    np.testing.assert_allclose(F_pure, F_ref, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(M_pure, M_ref, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(fw.state_derivative(x, cmd, cubs2.CUBS2), xdot, rtol=0, atol=0)


def test_at_rest_in_the_air_only_gravity_acts(free_plant):
    """Vt = eps at rest: atan2(0, 0) = 0, the e_x branch, and q ~ 6e-13 keeps the huge b/(2 Vt) harmless."""
    x = rb.initial_state((0.0, 0.0, 10.0))
    xdot = derivative(free_plant, x, [0.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(xdot[3:6], [0.0, 0.0, -G], atol=1e-11)
    assert np.max(np.abs(xdot[10:13])) < 1e-9


def test_switches_are_multipliers():
    x = rb.initial_state((0.0, 0.0, 0.05), (3.0, 0.2, -0.3), (1.0, 0.0, 0.0, 0.0), (0.1, 0.2, 0.3))
    u = [0.2, 0.3, 0.4, 0.5]
    F1, M1 = fw.total_wrench(x, u, cubs2.CUBS2)
    F_aero, M_aero = fw.total_wrench(x, u, cubs2.parameters(disable_ground=1.0))
    F_gear, M_gear = fw.total_wrench(x, u, cubs2.parameters(disable_aero=1.0))
    F_half, M_half = fw.total_wrench(x, u, cubs2.parameters(disable_ground=0.5))
    thrust = np.array([THR_MAX * 0.5, 0.0, 0.0])
    assert np.linalg.norm(F1 - F_aero) > 1e-3  # the mains are 5 cm into the ground
    np.testing.assert_allclose(F1, F_aero + F_gear - thrust, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(M1, M_aero + M_gear, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(F_half, F_aero + 0.5 * (F_gear - thrust), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(M_half, M_aero + 0.5 * M_gear, rtol=1e-13, atol=1e-15)


# --- stall ---------------------------------------------------------------------------------


def test_stall_peak_cl_max_1_60_at_16_1_deg():
    alpha = np.linspace(0.0, 40.0, 400001) * DEG  # 1e-4 deg grid
    zeros = np.zeros_like(alpha)
    CL, *_ = fw.aerodynamic_coefficients(alpha, zeros, 5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, cubs2.CUBS2)
    np.testing.assert_allclose(CL, blended_cl(alpha), rtol=1e-14, atol=1e-15)
    i = int(np.argmax(CL))
    assert round(CL[i], 2) == 1.60
    assert round(alpha[i] / DEG, 1) == 16.1
    assert round(float(np.interp(29 * DEG, alpha, CL)), 2) == 0.90  # "falls to 0.90 at 29 deg"
    # The blend is inactive in cruise: sigma = 0.003 at the 4.5 m/s trim (alpha 5.35 deg).
    assert round(float(fw.stall_blend(5.345 * DEG, cubs2.CUBS2)), 3) == 0.003


# --- trim ----------------------------------------------------------------------------------

# cubs2.md §2.6: V, alpha incl. incidence (deg), fuselage pitch nose-up (deg), elevator (normalised, rad),
# throttle; each compared at the table's printed precision (half a unit of the last printed digit).
TRIM_TABLE = [
    (4.0, "8.3", "2.3", "0.93", "0.388", "0.337", "-0.041", "0.101"),
    (4.5, "5.35", "-0.65", "0.59", "0.249", "0.318", "0.011", "0.095"),
    (5.0, "3.2", "-2.8", "0.36", "0.149", "0.317", None, None),
    (5.5, "1.6", "-4.4", "0.18", "0.076", "0.328", None, None),
]


def at_printed_precision(value, printed):
    decimals = len(printed.split(".")[1])
    return abs(value - float(printed)) <= 0.5 * 10.0**-decimals + 1e-12


@pytest.mark.parametrize("V, alpha, pitch_up, elev, elev_rad, thr, b321, thrust", TRIM_TABLE)
def test_trim_reproduces_review_table(free_plant, V, alpha, pitch_up, elev, elev_rad, thr, b321, thrust):
    t = tr.trim_level_flight(free_plant, V)
    assert t.converged and t.residual_norm < 1e-9
    assert at_printed_precision(t.alpha_rad / DEG, alpha)
    assert at_printed_precision(t.fuselage_pitch_up_rad / DEG, pitch_up)
    assert at_printed_precision(t.elevator, elev)
    assert at_printed_precision(t.elevator * MAX_ELEV, elev_rad)
    assert at_printed_precision(t.throttle, thr)
    if b321 is not None:
        assert at_printed_precision(t.pitch_rad, b321)
        assert at_printed_precision(t.throttle * THR_MAX, thrust)
    # The trim is what it claims: level, wings level, alpha = body angle of attack + incidence.
    x = np.array(t.state)
    R, (yaw, pitch, roll) = attitude(x)
    np.testing.assert_allclose(R @ x[3:6], [V, 0.0, 0.0], atol=1e-14)
    assert yaw == 0.0 and roll == 0.0 and pitch == pytest.approx(t.pitch_rad, abs=1e-15)
    ctx = free_plant.CreateDefaultContext()
    ctx.SetContinuousState(x)
    free_plant.controls_port.FixValue(ctx, t.controls)
    assert free_plant.air_data_port.Eval(ctx)[1] == pytest.approx(t.alpha_rad, abs=1e-12)


def test_trim_with_the_gear_plant_is_the_same_gear_off_trim(free_plant, gear_plant, trim5):
    t = tr.trim_level_flight(gear_plant, 5.0)
    np.testing.assert_allclose(t.controls, trim5.controls, atol=1e-12)
    np.testing.assert_allclose(t.state, trim5.state, atol=1e-12)


def test_trim_below_elevator_saturation_raises(free_plant):
    # The elevator saturates at 3.91 m/s (cubs2.md §2.6).
    assert tr.trim_level_flight(free_plant, 3.92).elevator < 1.0
    for V in (3.90, 3.5, 2.0):
        with pytest.raises(ValueError, match=rf"airspeed_m_s = {V:g} m/s cannot be trimmed .*elevator at \+1"):
            tr.trim_level_flight(free_plant, V)
    best = tr.trim_level_flight(free_plant, 3.5, check=False)
    assert not best.converged and best.elevator == pytest.approx(1.0) and best.residual_norm > 1e-3


def test_trim_above_full_throttle_raises(free_plant):
    with pytest.raises(ValueError, match=r"airspeed_m_s = 20 m/s cannot be trimmed .*throttle at \+1"):
        tr.trim_level_flight(free_plant, 20.0)


def test_trim_holds_level_flight_for_5_s(free_plant, trim5):
    sim, ctx = simulate(free_plant, trim5.state, trim5.controls, 5.0)
    x = ctx.get_continuous_state_vector().CopyToVector()
    np.testing.assert_allclose(x[:3], [5.0 * 5.0, 0.0, 10.0], atol=1e-6)
    np.testing.assert_allclose(x[3:], trim5.state[3:], atol=1e-8)


# --- sign conventions ----------------------------------------------------------------------


def response(plant, trim, delta, t_end=0.2):
    u = np.array(trim.controls) + np.asarray(delta, float)
    _, ctx = simulate(plant, trim.state, u, t_end)
    return ctx.get_continuous_state_vector().CopyToVector()


def test_positive_elevator_pitches_the_nose_up(free_plant, trim5):
    """Settles cubs2.md §3: +elevator -> FLU omega_y < 0 -> nose up -> B321 pitch decreases."""
    x = response(free_plant, trim5, [0.0, 0.2, 0.0, 0.0])
    R, (_, pitch, _) = attitude(x)
    R0, _ = attitude(trim5.state)
    assert x[11] < -0.1  # rad/s, nose-up pitch rate in FLU
    assert pitch - trim5.pitch_rad < -0.01  # B321 pitch is positive nose-down
    assert R[2, 0] - R0[2, 0] > 0.01  # the body x axis (the nose) points higher in the world
    x = response(free_plant, trim5, [0.0, -0.2, 0.0, 0.0])
    assert x[11] > 0.1 and attitude(x)[1][1] > trim5.pitch_rad


def test_positive_aileron_rolls_right(free_plant, trim5):
    x = response(free_plant, trim5, [0.2, 0.0, 0.0, 0.0])
    R, (_, _, roll) = attitude(x)
    assert x[10] > 0.1 and roll > 0.01
    assert (R @ [0.0, -1.0, 0.0])[2] < -0.01  # the right wing (body -y) goes down


def test_positive_rudder_yaws_the_nose_left(free_plant, trim5):
    x = response(free_plant, trim5, [0.0, 0.0, 0.2, 0.0])
    R, (yaw, _, _) = attitude(x)
    assert x[12] > 0.01 and yaw > 1e-3
    assert (R @ [1.0, 0.0, 0.0])[1] > 1e-3  # flying East, the nose turns North: left
    # Aerodynamically it is a positive FLU yaw moment (FRD deflection -max*rud meets Cn_dr > 0).
    x0 = np.array(trim5.state)
    _, M0 = fw.total_wrench(x0, trim5.controls, cubs2.CUBS2)
    _, M1 = fw.total_wrench(x0, np.array(trim5.controls) + [0, 0, 0.2, 0], cubs2.CUBS2)
    assert M1[2] - M0[2] == pytest.approx(
        -(0.5 * RHO * (5.0 + EPS) ** 2 * S * B * C["Cndr"] * (-MAX_RUD * 0.2)), rel=1e-12)


def test_tail_wheel_steering_is_not_flipped_and_also_yaws_left():
    """Rolling East on three wheels at 3 m/s: M_z gains 0.03 * 0.3491 * rud * (sqrt(vx^2 + 1) - 1)."""
    theta = -math.atan(0.1 / 0.5)
    q = (math.cos(theta / 2), 0.0, math.sin(theta / 2), 0.0)
    pz = 0.1 * (math.sin(theta) + math.cos(theta)) - 2e-5  # mains and tail 20 um down
    x = rb.initial_state((0.0, 0.0, pz), (3.0 * math.cos(theta), 0.0, 3.0 * math.sin(theta)), q)
    assert all(h < 0 for h in fw.wheel_heights(x, cubs2.CUBS2))
    _, M0, _, _ = fw.ground_wrench(x, 0.0, cubs2.CUBS2)
    for rud, steer in ((1.0, 1.0), (0.5, 0.5), (2.0, 1.0), (-1.0, -1.0)):
        F, M, forces, _ = fw.ground_wrench(x, rud, cubs2.CUBS2)
        vx = 3.0  # the tail wheel's world-x velocity (no rotation rate)
        assert M[2] - M0[2] == pytest.approx(0.03 * MAX_RUD * steer * (math.sqrt(vx**2 + 1) - 1), rel=1e-12)
    assert fw.ground_wrench(x, 1.0, cubs2.CUBS2)[1][2] > M0[2]  # positive rudder: nose left on the ground too


# --- ground contact ------------------------------------------------------------------------


def test_ground_settle_onto_the_tail_wheel(gear_plant):
    """cubs2.md §2.4 review check: CG z 0.0784 m, B321 pitch -atan(0.1/0.5), three wheels down."""
    normal_forces = []

    def monitor(root_context):
        f = gear_plant.contact_force_world_port.Eval(root_context)
        normal_forces.append(f[2::3].copy())
        return EventStatus.Succeeded()

    sim, ctx = simulate(gear_plant, cubs2.initial_state(), [0.0, 0.0, 0.0, 0.0], 3.0, monitor)
    x = ctx.get_continuous_state_vector().CopyToVector()
    _, (yaw, pitch, roll) = attitude(x)
    assert x[2] == pytest.approx(0.0784, abs=5e-5)
    assert pitch == pytest.approx(-math.atan(0.1 / 0.5), abs=5e-4)
    assert pitch == pytest.approx(-0.1974, abs=5e-4) and yaw == 0.0 and roll == 0.0
    assert x[0] == pytest.approx(-0.01, abs=2e-3)  # the CG slides about 1 cm aft
    heights = fw.wheel_heights(x, cubs2.CUBS2)
    assert all(-40e-6 < h < -10e-6 for h in heights)  # 20-30 um on the mains, 18 um on the tail
    f = gear_plant.contact_force_world_port.Eval(ctx)
    assert np.all(f[2::3] > 0.1) and sum(f[2::3]) == pytest.approx(MASS * G, rel=1e-4)  # at rest: N = m g
    forces = np.array(normal_forces)
    assert forces.min() >= 0.0 and forces.max() <= 20.0
    touchdowns, liftoffs = gear_plant.contact_events.counts(ctx)
    # The mains start exactly on the ground (h = 0 is not > 0, so no crossing is witnessed); the tail
    # wheel falls 0.1 m and touches down (and bounces): it is down now, so touchdowns = lift-offs + 1.
    assert touchdowns[2] >= 1 and touchdowns[2] == liftoffs[2] + 1
    assert list(touchdowns[:2]) == list(liftoffs[:2])
    assert sim.get_integrator().get_num_steps_taken() > 1000


def test_ground_wrench_law_on_one_wheel():
    """One main wheel 1 mm down, moving: N = clip(k d - c vz, 0, 20), viscous tangential force, Coulomb cap."""
    k, c = MASS * 350.0**2, 2 * 0.6 * MASS * 350.0
    for v_body, expect_capped in (((0.2, 0.1, -0.01), False), ((30.0, -20.0, -0.01), True)):
        x = rb.initial_state((0.0, 0.0, 0.1 - 1e-3), v_body)
        _, _, forces, heights = fw.ground_wrench(x, 0.0, cubs2.CUBS2)
        N = min(max(k * 1e-3 - c * v_body[2], 0.0), 20.0)
        f = -0.05 * np.array(v_body[:2])
        s = min(1.0, 0.15 * N / (np.linalg.norm(f) + 1e-9))
        for wheel in forces[:2]:
            np.testing.assert_allclose(wheel, [s * f[0], s * f[1], N], rtol=1e-13)
        assert (s < 1.0) == expect_capped
        assert forces[2] == (0.0, 0.0, 0.0) and heights[2] > 0
    x = rb.initial_state((0.0, 0.0, 0.0), (0.0, 0.0, -5.0))  # hard landing: the clip at 20 N
    assert fw.ground_wrench(x, 0.0, cubs2.CUBS2)[2][0][2] == 20.0


# --- linearisation -------------------------------------------------------------------------


def test_linearisation_at_5_m_s_trim(free_plant, gear_plant, trim5):
    lin = tr.linearize_at_trim(free_plant, trim5)
    x0, u0 = np.array(trim5.state), np.array(trim5.controls)
    A_fd = central_difference(lambda x: derivative(free_plant, x, u0), x0)
    B_fd = central_difference(lambda u: derivative(free_plant, x0, u), u0)
    err_A = np.max(np.abs(lin.A - A_fd)) / np.max(np.abs(lin.A))
    err_B = np.max(np.abs(lin.B - B_fd)) / np.max(np.abs(lin.B))
    assert err_A < 1e-6 and err_B < 1e-6, (err_A, err_B)
    # The float and AutoDiffXd instantiations compute the same derivative values.
    values = np.array([e.value() for e in derivative(free_plant.ToAutoDiffXd(), x0, u0)])
    np.testing.assert_allclose(values, derivative(free_plant, x0, u0), rtol=1e-15, atol=1e-15)
    # The plant with the gear linearises through its gear-free twin (Linearize needs continuous-only state).
    np.testing.assert_allclose(tr.linearize_at_trim(gear_plant, trim5).A, lin.A, rtol=0, atol=1e-12)

    # Longitudinal modes: the 4x4 block over (u, w, omega_y, theta_y) is decoupled and its
    # eigenvalues are eigenvalues of the full 13-state A.
    phugoid, short = lin.phugoid, lin.short_period
    print(f"\nlongitudinal at 5 m/s: phugoid {phugoid}, short period {short}")
    full = np.linalg.eigvals(lin.A)
    for lam in lin.longitudinal_eigenvalues:
        assert np.min(np.abs(full - lam)) < 1e-8
    assert np.all(np.abs(phugoid.imag) > 0) and np.all(short.real < 0)
    assert np.abs(short[0]) > 5 * np.abs(phugoid[0])
    assert np.all(phugoid.real < 0)  # lightly damped, stable at 5 m/s


def test_float_and_autodiff_agree_on_the_ground(gear_plant):
    x = rb.initial_state((0.0, 0.0, 0.0995), (2.0, 0.3, -0.1), (0.999, 0.01, -0.04, 0.02), (0.3, -0.2, 0.1))
    x[6:10] /= np.linalg.norm(x[6:10])
    u = [0.1, -0.2, 0.3, 0.8]
    ad = gear_plant.ToAutoDiffXd()
    # Only witnesses that can trigger: at rest the mains sit exactly on z = 0 (neither direction can
    # trigger) and the tail wheel, 0.1 m up, offers its touchdown; airborne, one first-touchdown witness,
    # and none at all out of reach of the ground (3 m up at rest: the reach bound is 1.6 m).
    events = gear_plant.contact_events
    assert gear_plant.GetWitnessFunctions(gear_plant.CreateDefaultContext()) == [events.witnesses[4]]  # tail
    airborne = _context(gear_plant, rb.initial_state((0.0, 0.0, 1.0)), u)
    assert gear_plant.GetWitnessFunctions(airborne) == [events.first_touchdown]
    assert gear_plant.GetWitnessFunctions(_context(gear_plant, rb.initial_state((0.0, 0.0, 3.0)), u)) == []
    ctx = _context(ad, x, u)
    assert ctx.num_discrete_state_groups() == 1  # the counters exist in every instantiation
    assert len(ad.GetWitnessFunctions(ctx)) == 0  # events with Python callbacks are float-only
    values = np.array([e.value() for e in derivative(ad, x, u)])
    np.testing.assert_allclose(values, derivative(gear_plant, x, u), rtol=1e-14, atol=1e-14)
    forces = np.array([e.value() for e in ad.contact_force_world_port.Eval(ctx)])
    floats = gear_plant.contact_force_world_port.Eval(_context(gear_plant, x, u))
    np.testing.assert_allclose(forces, floats, atol=1e-14)


def test_autodiff_jacobian_of_the_pure_derivative_on_the_ground():
    """AutoDiffXd through aero, gear (three wheels down, sliding, steering) and the rigid body vs central differences."""
    x = rb.initial_state((0.0, 0.0, 0.0775), (2.0, 0.3, -0.4), (0.995, 0.0, -0.098, 0.02), (0.3, -0.2, 0.1))
    x[6:10] /= np.linalg.norm(x[6:10])
    u = np.array([0.1, -0.2, 0.3, 0.8])
    assert all(h < 0 for h in fw.wheel_heights(x, cubs2.CUBS2))
    xu = np.concatenate([x, u])
    f = lambda z: fw.state_derivative(z[:13], z[13:], cubs2.CUBS2)  # noqa: E731
    value, jac = autodiff_value_and_jacobian(f, xu)
    np.testing.assert_allclose(value, f(xu), rtol=1e-15, atol=1e-15)
    fd = central_difference(f, xu, h=1e-7)
    assert np.max(np.abs(jac - fd)) / np.max(np.abs(jac)) < 1e-6
    # Only the controls as AutoDiffXd (float state): the float math path with AutoDiffXd deflections.
    _, jac_u = autodiff_value_and_jacobian(lambda uu: fw.state_derivative(x, uu, cubs2.CUBS2), u)
    np.testing.assert_allclose(jac_u, jac[:, 13:], rtol=1e-12, atol=1e-12)


def _context(plant, x, u):
    ctx = plant.CreateDefaultContext()
    ctx.SetContinuousState(x)
    plant.controls_port.FixValue(ctx, u)
    return ctx


def test_ports_and_feedthrough(gear_plant, free_plant):
    i = gear_plant.controls_port.get_index()
    feeds = {gear_plant.get_output_port(k).get_name(): gear_plant.HasDirectFeedthrough(i, k)
             for k in range(gear_plant.num_output_ports())}
    assert feeds == {"state": False, "air_data": True, "specific_force_body": True, "world_velocity": False,
                     "contact_force_world": False, "navigation_truth": True}
    assert fw.CONTROLS.columns() == ["aileron", "elevator", "rudder", "throttle"]
    assert gear_plant.contact_force_layout.columns()[:3] == ["left_main.x", "left_main.y", "left_main.z"]
    assert free_plant.CreateDefaultContext().num_discrete_state_groups() == 0
    assert np.all(free_plant.contact_force_world_port.Eval(_context(free_plant, cubs2.initial_state(), [0] * 4)) == 0)
    x = rb.initial_state((0, 0, 5), (4.0, 0.0, 0.0), (math.cos(0.3), 0.0, 0.0, math.sin(0.3)))
    np.testing.assert_allclose(free_plant.world_velocity_port.Eval(_context(free_plant, x, [0] * 4)),
                               [4.0 * math.cos(0.6), 4.0 * math.sin(0.6), 0.0], atol=1e-14)


def test_navigation_truth_is_the_truth_record_of_state_and_specific_force(gear_plant):
    # The one-evaluation truth port against the definition (systems.truth_navigation) applied to the plant's own
    # state and specific_force_body outputs, on the gear and in flight, in still air and wind; and the row helpers
    # (the outputs of logged rows) against the ports.
    from truths import quat_to_matrix

    from systems.avionics import NAVIGATION_ESTIMATE
    from systems.truth_navigation import truth_navigation

    q = np.array([0.97, 0.1, -0.15, 0.12])
    q /= np.linalg.norm(q)
    ad = gear_plant.ToAutoDiffXd()
    rows = []
    for x, u, wind in ((rb.initial_state((0.2, 0.1, 0.075), (1.5, 0.2, -0.3), q, (0.5, 0.2, -0.4)), [0.1, -0.3, 0.6, 0.7],
                        None),
                       (rb.initial_state((1.0, -2.0, 3.0), (5.0, 0.4, -0.2), q, (0.1, 0.2, 0.3)), [-0.4, 0.2, -1.2, 0.4],
                        [3.0, -1.0, 0.5])):
        ctx = _context(gear_plant, x, u)
        ctx.SetTime(2.5)
        if wind is not None:
            gear_plant.wind_world_port.FixValue(ctx, wind)
        record = gear_plant.navigation_truth_port.Eval(ctx)
        force = gear_plant.specific_force_body_port.Eval(ctx)
        expected = np.asarray(truth_navigation(2.5, gear_plant.state_port.Eval(ctx), force, 9.81))
        np.testing.assert_allclose(record, expected, rtol=1e-12, atol=1e-12 * max(1.0, np.max(np.abs(expected))))
        fields = NAVIGATION_ESTIMATE.unpack(record)
        assert fields.timestamp_s == 2.5 and fields.sequence == 0.0 and fields.valid == 1.0
        R = quat_to_matrix(q)
        np.testing.assert_allclose(fields.velocity_world, R @ x[3:6], rtol=1e-14, atol=1e-14)  # independent
        np.testing.assert_allclose(fields.acceleration_world, R @ force - [0, 0, 9.81], rtol=1e-13, atol=1e-13)
        rows.append((x, u, np.zeros(3) if wind is None else wind, force, gear_plant.air_data_port.Eval(ctx)))
        actx = _context(ad, x, u)  # the AutoDiffXd plant (generic path) gives the same record
        actx.SetTime(2.5)
        if wind is not None:
            ad.wind_world_port.FixValue(actx, wind)
        np.testing.assert_allclose([v.value() for v in ad.navigation_truth_port.Eval(actx)], record,
                                   rtol=1e-12, atol=1e-12 * max(1.0, np.max(np.abs(record))))
    states, controls, winds, forces, air = (np.array(c) for c in zip(*rows))
    assert np.array_equal(gear_plant.specific_force_rows(states, controls, winds), forces)
    assert np.array_equal(gear_plant.air_data_rows(states, controls, winds), air)
    assert np.array_equal(gear_plant.air_data_rows(states[:1], controls[:1]), air[:1])  # None: still air


def test_parameters_match_the_spec():
    p = cubs2.CUBS2
    np.testing.assert_array_equal(p.mass.rigid_body.inertia_kg_m2, J)
    assert p.ground_stiffness_n_m == pytest.approx(7962.5) and p.ground_damping_n_s_m == pytest.approx(27.3)
    assert p.gear.points_body.tolist() == [[0.1, 0.1, -0.1], [0.1, -0.1, -0.1], [-0.4, 0.0, 0.0]]
    assert fw.wheel_heights(cubs2.initial_state(), p) == [0.0, 0.0, 0.1]
    copy = pickle.loads(pickle.dumps(p))  # campaign workers rebuild from plain data
    assert copy == p and not copy.gear.points_body.flags.writeable


# --- bad input -----------------------------------------------------------------------------

MASS_OK = dict(mass_kg=0.065, jx_kg_m2=8e-4, jy_kg_m2=1.2e-3, jz_kg_m2=1.8e-3, jxz_kg_m2=1e-4, gravity_m_s2=9.81)
GEAR = cubs2.LANDING_GEAR


def gear(**changes):
    import dataclasses

    fields = {f.name: getattr(GEAR, f.name) for f in dataclasses.fields(GEAR) if f.init}
    fields.update(changes)
    return fw.LandingGear(**fields)


@pytest.mark.parametrize(
    "build, match",
    [
        (lambda: fw.MassProperties(**{**MASS_OK, "mass_kg": 0.0}), r"mass_kg must be finite and > 0, got 0\.0"),
        (lambda: fw.MassProperties(**{**MASS_OK, "mass_kg": -1}), r"mass_kg .* got -1"),
        (lambda: fw.MassProperties(**{**MASS_OK, "jy_kg_m2": 0.0}), r"jy_kg_m2 .* got 0\.0"),
        (lambda: fw.MassProperties(**{**MASS_OK, "jxz_kg_m2": 1.3e-3}), r"jxz_kg_m2 = 0\.0013 .*not positive definite"),
        (lambda: fw.MassProperties(**{**MASS_OK, "gravity_m_s2": -9.81}), r"gravity_m_s2 .* got -9\.81"),
        (lambda: fw.MassProperties(**{**MASS_OK, "jx_kg_m2": "heavy"}), r"jx_kg_m2 must be a real number"),
        (lambda: fw.ControlSurfaces(0.5, 0.0, 0.3), r"max_elevator_rad must be finite and > 0, got 0\.0"),
        (lambda: fw.ControlSurfaces(-0.5, 0.4, 0.3), r"max_aileron_rad .* got -0\.5"),
        (lambda: fw.ControlSurfaces(0.5, 0.4, math.inf), r"max_rudder_rad .* got inf"),
        (lambda: cubs2.AERODYNAMICS.__class__(**{**cubs2.AERODYNAMICS.__dict__, "blend_width_rad": 0.0}),
         r"blend_width_rad must be finite and > 0, got 0\.0"),
        (lambda: cubs2.AERODYNAMICS.__class__(**{**cubs2.AERODYNAMICS.__dict__, "CLa": math.nan}), r"CLa .* got nan"),
        (lambda: cubs2.AERODYNAMICS.__class__(**{**cubs2.AERODYNAMICS.__dict__, "span_m": -0.6}), r"span_m .* -0\.6"),
        (lambda: fw.Propulsion(-0.1), r"max_thrust_n .* got -0\.1"),
        (lambda: gear(wheel_x_m=(0.1, 0.1)), r"wheel arrays must have one common.*'wheel_x_m': 2"),
        (lambda: gear(wheel_x_m=(), wheel_y_m=(), wheel_z_m=(), wheel_names=(), tail_wheel_index=None),
         r"non-zero length"),
        (lambda: gear(wheel_z_m=0.0), r"wheel_z_m must be a sequence"),
        (lambda: gear(wheel_y_m=(0.1, "a", 0.0)), r"wheel_y_m\[1\] must be a real number"),
        (lambda: gear(wheel_names=("left", "left", "tail")), r"wheel_names must be distinct"),
        (lambda: gear(tail_wheel_index=3), r"tail_wheel_index must be None or an int in \[0, 3\), got 3"),
        (lambda: gear(max_normal_force_n=0.0), r"max_normal_force_n .* got 0\.0"),
        (lambda: gear(damping_ratio=-0.6), r"damping_ratio .* got -0\.6"),
        (lambda: cubs2.parameters(disable_ground=2.0), r"disable_ground must be finite and >= 0 and <= 1, got 2\.0"),
        (lambda: cubs2.parameters(disable_aero=-0.5), r"disable_aero .* got -0\.5"),
        (lambda: cubs2.parameters(bogus=1.0), r"no field\(s\) \['bogus'\]"),
        (lambda: cubs2.parameters(mass=cubs2.SURFACES), r"mass must be a MassProperties, got ControlSurfaces"),
        (lambda: cubs2.initial_state((0.0, 0.1)), r"position_world needs 3 values"),
        (lambda: fw.contact_force_layout(["left main"]), r"field name must be a Python identifier"),
    ],
)
def test_bad_parameters(build, match):
    with pytest.raises(ValueError, match=match):
        build()


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda p: fw.FixedWingPlant("cubs2"), r"params must be a FixedWingParameters, got str"),
        (lambda p: fw.FixedWingPlant(cubs2.CUBS2, np.zeros(12)), r"x0 must have shape \(13,\)"),
        (lambda p: fw.FixedWingPlant(cubs2.CUBS2, rb.initial_state(attitude=(1, 0, 0.2, 0))),
         r"x0 attitude must be a unit quaternion"),
        (lambda p: fw.FixedWingPlant(cubs2.CUBS2, np.full(13, np.nan)), r"x0 must be finite"),
        (lambda p: fw.state_derivative(np.zeros(12), np.zeros(4), cubs2.CUBS2), r"state must have shape \(13,\)"),
        (lambda p: fw.state_derivative(rb.initial_state(), [0, 0, 0], cubs2.CUBS2), r"controls must have shape \(4,\)"),
        (lambda p: fw.total_wrench(rb.initial_state(), np.zeros(4), None), r"params must be a FixedWingParameters"),
        (lambda p: fw.aerodynamic_wrench([1.0, 0.0], [0, 0, 0], [0, 0, 0], cubs2.CUBS2), r"velocity_body must have shape"),
        (lambda p: fw.aerodynamic_coefficients(0.1, 0, 5, 0, 0, 0, 0, 0, 0, {}), r"params must be a FixedWingParameters"),
        (lambda p: fw.control_deflections(0, 0, 0, 0, "cubs2"), r"params must be a FixedWingParameters"),
        (lambda p: fw.stall_blend(0.1, None), r"params must be a FixedWingParameters"),
        (lambda p: fw.ground_wrench(np.zeros(7), 0.0, cubs2.CUBS2), r"state must have shape \(13,\)"),
        (lambda p: fw.ground_wrench(rb.initial_state(), "left", cubs2.CUBS2), r"rudder_command must be real numbers"),
        (lambda p: fw.wheel_heights(rb.initial_state(), 3), r"params must be a FixedWingParameters"),
        (lambda p: tr.trim_level_flight(p, -4.0), r"airspeed_m_s must be finite and > 0 \(m/s\), got -4\.0"),
        (lambda p: tr.trim_level_flight(p, math.nan), r"airspeed_m_s must be finite and > 0 .* got nan"),
        (lambda p: tr.trim_level_flight(p, "fast"), r"airspeed_m_s must be a real number > 0 \(m/s\), got 'fast'"),
        (lambda p: tr.trim_level_flight(p, True), r"airspeed_m_s must be a real number > 0, got True"),
        (lambda p: tr.trim_level_flight(p, 5.0, tolerance=0.0), r"tolerance must be finite and > 0, got 0\.0"),
        (lambda p: tr.trim_level_flight(p, 5.0, altitude_m=math.inf), r"altitude_m must be finite, got inf"),
        (lambda p: tr.trim_level_flight(fw.FixedWingPlant(cubs2.CUBS2), 5.0, altitude_m=0.1),
         r"altitude_m = 0\.1 m puts a wheel on the ground"),
        (lambda p: tr.trim_level_flight(p.ToAutoDiffXd(), 5.0), r"plant must be a float FixedWingPlant"),
        (lambda p: tr.trim_level_flight(rb.RigidBody6DOF(cubs2.MASS.rigid_body), 5.0),
         r"plant must be a float FixedWingPlant, got RigidBody6DOF"),
        (lambda p: tr.linearize_at_trim(p, {"airspeed": 5.0}), r"trim must be a LevelTrim from trim_level_flight, got dict"),
        (lambda p: tr.linearize_at_trim(None, tr.trim_level_flight(p, 5.0)), r"plant must be a float FixedWingPlant"),
        (lambda p: tr.level_state(5.0, math.nan, 10.0), r"level_state needs finite"),
    ],
)
def test_bad_calls(free_plant, call, match):
    with pytest.raises(ValueError, match=match):
        call(free_plant)


def test_linearize_refuses_a_trim_state_on_the_ground(gear_plant, trim5):
    on_ground = tr.LevelTrim(5.0, cubs2.initial_state(), trim5.controls, trim5.alpha_rad, 0.0, 0.0, True)
    with pytest.raises(ValueError, match=r"trim state has a wheel on the ground"):
        tr.linearize_at_trim(gear_plant, on_ground)
