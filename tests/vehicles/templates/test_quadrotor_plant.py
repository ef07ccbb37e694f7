"""Tests of vehicles.templates.quadrotor with the RDD2 parameters of vehicles.rdd2.params.

Independent truths, written out here from rdd2.md rather than taken from the code:
the RDD2 constants and the effectiveness matrix of rdd2.md §2.2; the hover speed
sqrt(m g / (4 Ct)); the drag-free parabola z0 - g t^2 / 2; the drag-limited 1-D
fall m v' = -m g - (rho CdA_z |v| / 2 + c_z) v and its terminal speed (a quadratic's
root); the motor ODE omega' = (60 + 20 e / sqrt(e^2 + 1)) e integrated alone with
scipy; the static gear deflection m g / (4 k); the 1-DOF spring-damper impact
m z'' = -m g + 4 (k d - c z'), integrated with scipy; the leg heights from the unit
quaternion matrix of tests/truths.py; central differences (tests/truths.py) for
the linearisation; systems.rigid_body.power_balance_residual for the energy balance.
"""

from __future__ import annotations

import dataclasses
import math
import pickle

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from scipy.integrate import solve_ivp
from truths import axis_angle_quaternion, central_difference, quat_to_matrix

from systems import rigid_body as rb
from systems.simulation import make_simulator
from vehicles.rdd2 import params as rdd2
from vehicles.rdd2.params import RDD2
from vehicles.templates import quadrotor as qt
from vehicles.templates.quadrotor import QuadrotorParameters, QuadrotorPlant

# --- the RDD2 numbers of rdd2.md §1-3, written out ------------------------------------------

M, G = 2.0, 9.80665
J = np.diag([0.02166666666666667, 0.02166666666666667, 0.04000000000000001])
CT, W_MAX = 8.54858e-6, 1100.0
D, K_YAW = 0.25 / math.sqrt(2.0), 0.016
TAU_UP, TAU_DOWN = 0.0125, 0.025
K_GEAR, C_GEAR = 3000.0, 150.0
GEAR = np.array([(0.17, -0.17, -0.10), (-0.17, 0.17, -0.10), (0.17, 0.17, -0.10), (-0.17, -0.17, -0.10)])
W_HOVER = math.sqrt(M * G / (4.0 * CT))
U_HOVER = W_HOVER / W_MAX

# rdd2.md §2.2: columns [1, y_i, -x_i, k_i] for FR (+d, -d), RR (-d, -d), RL (-d, +d), FL (+d, +d).
E = np.array([
    [1.0, 1.0, 1.0, 1.0],
    [-D, -D, +D, +D],          # roll  Mx = y f: right-side rotors (1, 2) push the right wing up
    [-D, +D, +D, -D],          # pitch My = -x f: front rotors (1, 4) pitch the nose up (negative about +y)
    [-K_YAW, +K_YAW, -K_YAW, +K_YAW],  # yaw: rotors 1 and 3 react clockwise seen from above
])

NO_DRAG = rdd2.parameters(drag_area_m2=(0.0, 0.0, 0.0), linear_drag_n_s_m=(0.0, 0.0, 0.0))


# --- helpers ------------------------------------------------------------------------------


def state(p=(0.0, 0.0, 10.0), v=(0.0, 0.0, 0.0), q=(1.0, 0.0, 0.0, 0.0), w=(0.0, 0.0, 0.0), rotors=0.0):
    """A plant state; ``rotors`` in rad/s (the state holds them as fractions of omega_max)."""
    fractions = np.broadcast_to(np.asarray(rotors, float), (4,)) / W_MAX
    return np.concatenate([p, v, q, w, fractions]).astype(float)


def raw_derivative(plant, context, x, u):
    """The state derivative in state units (rotor part: fractions of omega_max per s)."""
    context.SetContinuousState(x)
    plant.rotor_command_port.FixValue(context, np.asarray(u, dtype=float))
    return plant.EvalTimeDerivatives(context).CopyToVector()


def derivative(plant, context, x, u):
    """The state derivative with the rotor part in rad/s^2."""
    xd = raw_derivative(plant, context, x, u)
    xd[13:] *= W_MAX
    return xd


def leg_heights(x):
    """Heights of the four gear points from the state, by the unit-quaternion matrix."""
    q = x[6:10] / np.linalg.norm(x[6:10])
    return x[2] + (quat_to_matrix(q) @ GEAR.T)[2]


def simulate(params, x0, command, times, accuracy=1e-6, max_step_s=1e-3):
    """Outputs on the grid ``times`` (advancing to each), and the plant, simulator, context."""
    plant = QuadrotorPlant(params, x0)
    context = plant.CreateDefaultContext()
    if command is not None:
        plant.rotor_command_port.FixValue(context, np.asarray(command, dtype=float))
    sim = make_simulator(plant, context, accuracy=accuracy, max_step_s=max_step_s)
    ctx = sim.get_mutable_context()
    ports = {name: plant.GetOutputPort(name) for name in
             ("state", "rotor_speed", "world_velocity", "contact_force_world", "wrench", "specific_force_body")}
    rows = {name: [] for name in ports}
    for t in times:
        sim.AdvanceTo(t)
        for name, port in ports.items():
            rows[name].append(port.Eval(ctx).copy())
    return {k: np.array(v) for k, v in rows.items()}, plant, sim, ctx


# --- parameters ---------------------------------------------------------------------------


def test_rdd2_parameters_and_derived_quantities_match_the_spec():
    P = RDD2
    assert P.mass_kg == M and P.gravity_m_s2 == G and P.rotor_count == 4
    np.testing.assert_array_equal(P.inertia_kg_m2, J)
    np.testing.assert_allclose(P.rotor_positions_m[:, :2], E[[2, 1]].T * [-1, 1], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(P.rotor_yaw_ratios_m, E[3])
    np.testing.assert_allclose(P.effectiveness_matrix(), E, rtol=0, atol=1e-15)
    np.testing.assert_allclose(P.rate_damping_n_m_s_rad, [-0.02, -0.02, -0.01], rtol=1e-15)
    np.testing.assert_array_equal(P.gear_points_m, GEAR)
    # rdd2.md §1 and §3.2 review checks.
    d = rdd2.DERIVED
    assert d.hover_rotor_speed_rad_s == pytest.approx(W_HOVER, rel=1e-15)
    assert d.hover_rotor_speed_rad_s == pytest.approx(757.353, abs=5e-4)
    assert d.hover_command == pytest.approx(0.688503, abs=5e-7)
    assert d.max_collective_thrust_n == pytest.approx(41.3751272, abs=1e-9)
    assert d.thrust_to_weight == pytest.approx(2.11, abs=5e-3)
    assert d.static_gear_compression_m == pytest.approx(M * G / (4 * K_GEAR), rel=1e-15)
    assert d.static_gear_compression_m == pytest.approx(1.6344e-3, abs=5e-8)
    assert d.initial_cg_z_m == pytest.approx(0.12, abs=1e-15)
    assert d.resting_cg_z_m == pytest.approx(0.098366, abs=5e-7)
    # A variant is validated and independent; the set survives pickling (workers rebuild it).
    heavy = rdd2.parameters(mass_kg=2.5)
    assert heavy.hover_rotor_speed_rad_s == pytest.approx(math.sqrt(2.5 * G / (4 * CT)))
    copy = pickle.loads(pickle.dumps(RDD2))
    assert copy.hover_command == RDD2.hover_command and not copy.rotor_positions_m.flags.writeable


def test_template_takes_any_rotor_count_and_its_hover_is_an_equilibrium():
    # A hexarotor from the same record: six rotors on a 0.3 m circle, alternating yaw signs.
    angles = np.arange(6) * math.pi / 3 + math.pi / 6
    hexa = dataclasses.replace(
        RDD2, rotor_positions_m=np.c_[0.3 * np.cos(angles), 0.3 * np.sin(angles), np.zeros(6)],
        rotor_yaw_ratios_m=0.016 * np.array([1, -1, 1, -1, 1, -1]))
    assert hexa.rotor_count == 6
    assert hexa.hover_rotor_speed_rad_s == pytest.approx(math.sqrt(M * G / (6 * CT)), rel=1e-15)
    plant = QuadrotorPlant(hexa)
    ctx = plant.CreateDefaultContext()
    ctx.SetContinuousState(qt.hover_state(hexa, (0.0, 0.0, 5.0)))
    plant.rotor_command_port.FixValue(ctx, np.full(6, hexa.hover_command))
    assert np.max(np.abs(plant.EvalTimeDerivatives(ctx).CopyToVector())) <= 1e-9 * G
    assert plant.GetOutputPort("rotor_speed").size() == 6


# --- flight ------------------------------------------------------------------------------


def test_free_fall_without_drag_is_the_parabola():
    # Drag switched off through the parameters: the fall is then exactly z0 - g t^2 / 2,
    # which RK3 integrates without truncation error.
    z0 = 100.0
    times = np.linspace(0.0, 2.0, 21)
    out, plant, _, ctx = simulate(NO_DRAG, state((0.0, 0.0, z0)), np.zeros(4), times, max_step_s=0.1)
    s = out["state"]
    np.testing.assert_allclose(s[:, 2], z0 - 0.5 * G * times**2, rtol=0, atol=1e-9)
    np.testing.assert_allclose(out["world_velocity"][:, 2], -G * times, rtol=0, atol=1e-9)
    np.testing.assert_allclose(s[:, [0, 1, 3, 4, 7, 8, 9, 10, 11, 12]], 0.0, atol=1e-12)
    np.testing.assert_allclose(out["specific_force_body"], 0.0, atol=1e-12)  # free fall: zero specific force
    assert plant.contact_counts(ctx)[0].tolist() == [0, 0, 0, 0]


def test_free_fall_with_drag_follows_the_drag_law_to_terminal_speed():
    # With drag on, the level fall is the 1-D ODE m v' = -m g - (rho CdA_z |v| / 2 + c_z) v;
    # its terminal speed is the positive root of rho CdA_z V^2 / 2 + c_z V - m g = 0.
    rho, cda_z, c_z = 1.225, 0.12, 0.18
    a, b, c = 0.5 * rho * cda_z, c_z, -M * G
    v_terminal = (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)
    times = np.linspace(0.0, 15.0, 31)
    out, *_ = simulate(RDD2, state((0.0, 0.0, 2000.0)), np.zeros(4), times, accuracy=1e-8, max_step_s=0.01)
    truth = solve_ivp(lambda t, v: [-G - (a * abs(v[0]) + b) * v[0] / M], (0.0, 15.0), [0.0],
                      t_eval=times, rtol=1e-12, atol=1e-12, method="DOP853")
    vz = out["world_velocity"][:, 2]
    np.testing.assert_allclose(vz, truth.y[0], rtol=0, atol=2e-5 * v_terminal)
    assert vz[-1] == pytest.approx(-v_terminal, rel=1e-6)


@pytest.mark.parametrize("yaw", [0.0, 1.0])
def test_hover_is_an_equilibrium(yaw):
    plant = QuadrotorPlant(RDD2)
    ctx = plant.CreateDefaultContext()
    q = axis_angle_quaternion([0.0, 0.0, yaw])
    xd = derivative(plant, ctx, state((1.0, -2.0, 5.0), q=q, rotors=W_HOVER), np.full(4, U_HOVER))
    assert np.max(np.abs(xd[:13])) <= 1e-9 * G
    assert np.max(np.abs(xd[13:])) <= 1e-9 * W_HOVER / TAU_UP
    # At hover the specific force is +g on body z, the thrust is the weight.
    np.testing.assert_allclose(plant.GetOutputPort("specific_force_body").Eval(ctx), [0, 0, G], rtol=1e-14,
                               atol=1e-14)
    np.testing.assert_allclose(plant.GetOutputPort("wrench").Eval(ctx), [0, 0, M * G, 0, 0, 0], rtol=1e-14,
                               atol=1e-12)


def motor_truth(w0, w_cmd, times):
    """The motor ODE alone: omega' = (1/tau(e)) e, 1/tau = mean + half-difference * e / sqrt(e^2 + 1)."""
    mean, half = 0.5 * (1 / TAU_UP + 1 / TAU_DOWN), 0.5 * (1 / TAU_UP - 1 / TAU_DOWN)

    def f(t, w):
        e = w_cmd - w[0]
        return [(mean + half * e / math.sqrt(e * e + 1.0)) * e]

    sol = solve_ivp(f, (0.0, times[-1]), [w0], t_eval=times, rtol=1e-12, atol=1e-10, method="DOP853")
    return sol.y[0]


@pytest.mark.parametrize("u_step, initial_rate", [(1.0, 80.0), (0.2, 40.0)], ids=["spin-up", "spin-down"])
def test_motor_lag_is_asymmetric_and_matches_the_motor_ode(u_step, initial_rate):
    w_cmd = W_MAX * u_step
    e0 = w_cmd - W_HOVER
    plant = QuadrotorPlant(RDD2)
    ctx = plant.CreateDefaultContext()
    xd = derivative(plant, ctx, state((0.0, 0.0, 100.0), rotors=W_HOVER), np.full(4, u_step))
    # Large errors: 1/tau_up = 80 1/s spinning up, 1/tau_down = 40 1/s spinning down.
    np.testing.assert_allclose(xd[13:], initial_rate * e0, rtol=1e-5)

    times = np.linspace(0.0, 0.25, 51)
    out, *_ = simulate(RDD2, state((0.0, 0.0, 100.0), rotors=W_HOVER), np.full(4, u_step), times)
    truth = motor_truth(W_HOVER, w_cmd, times)
    np.testing.assert_allclose(out["rotor_speed"], np.repeat(truth[:, None], 4, axis=1), rtol=0,
                               atol=1e-4 * abs(e0))
    # Far from the command the error decays at the large-error rate: e(t) ~ e0 exp(-rate t).
    early = times <= 0.02
    np.testing.assert_allclose(w_cmd - truth[early], e0 * np.exp(-initial_rate * times[early]), rtol=2e-4)


def test_rotor_order_and_signs_match_the_effectiveness_matrix():
    plant = QuadrotorPlant(RDD2)
    ctx = plant.CreateDefaultContext()
    plant.rotor_command_port.FixValue(ctx, np.zeros(4))
    wrench = plant.GetOutputPort("wrench")
    for i in range(4):
        speeds = np.zeros(4)
        speeds[i] = 600.0
        ctx.SetContinuousState(state(rotors=speeds))
        f = CT * 600.0**2
        T, Mx, My, Mz = E[:, i] * f
        np.testing.assert_allclose(wrench.Eval(ctx), [0, 0, T, Mx, My, Mz], rtol=1e-14, atol=1e-14)
        # The body reacts as J omega' = M at rest.
        xd = plant.EvalTimeDerivatives(ctx).CopyToVector()
        np.testing.assert_allclose(J @ xd[10:13], [Mx, My, Mz], rtol=1e-13, atol=1e-14)
    speeds = np.array([500.0, 650.0, 720.0, 810.0])
    ctx.SetContinuousState(state(rotors=speeds))
    T, Mx, My, Mz = E @ (CT * speeds**2)
    np.testing.assert_allclose(wrench.Eval(ctx), [0, 0, T, Mx, My, Mz], rtol=1e-14, atol=1e-14)


# --- landing gear -------------------------------------------------------------------------


def test_landing_from_one_metre_settles_at_the_static_deflection():
    times = np.arange(0.0, 2.5 + 5e-4, 1e-3)
    out, plant, _, ctx = simulate(RDD2, state((0.0, 0.0, 1.1)), np.zeros(4), times)
    s = out["state"]
    z_rest = 0.1 - M * G / (4 * K_GEAR)
    assert s[-1, 2] == pytest.approx(z_rest, abs=1e-6)
    np.testing.assert_allclose(s[-1, 3:6], 0.0, atol=1e-5)
    normal = out["contact_force_world"][:, 2::3]
    np.testing.assert_allclose(normal[-1], M * G / 4, rtol=1e-4)
    assert normal.min() >= 0.0
    heights = np.array([leg_heights(x) for x in s])
    assert heights.min() > -0.05
    touchdowns, liftoffs = plant.contact_counts(ctx)
    # Overdamped gear (zeta = 1.94): one touchdown per leg and no bounce, which the
    # height trace confirms (after first contact no leg rises above the ground again).
    assert touchdowns.tolist() == [1, 1, 1, 1]
    assert liftoffs.tolist() == [0, 0, 0, 0]
    first = np.argmax(heights.max(axis=1) <= 0.0)
    assert first > 0 and np.all(heights[first:] <= 0.0)


def test_no_tunnelling_at_five_metres_per_second():
    # Drag off, so that the 1-DOF truth is exact: free fall over the 2 cm clearance,
    # then m z'' = -m g + 4 (k d - c z') with d = -z the compression, until z' = 0.
    v0, clearance = 5.0, 0.02
    v_touch = math.sqrt(v0 * v0 + 2 * G * clearance)

    def impact(t, y):
        z, zd = y
        return [zd, -G + 4.0 * max(0.0, K_GEAR * (-z) - C_GEAR * zd) / M]

    def deepest(t, y):
        return y[1]

    deepest.terminal, deepest.direction = True, 1.0
    sol = solve_ivp(impact, (0.0, 1.0), [0.0, -v_touch], events=deepest, rtol=1e-12, atol=1e-14,
                    method="DOP853")
    d_max = -sol.y_events[0][0][0]

    t_touch = (v_touch - v0) / G
    times = np.concatenate([np.arange(0.0, t_touch + sol.t_events[0][0] + 0.01, 1e-4), [0.3]])
    x0 = state((0.0, 0.0, 0.1 + clearance), v=(0.0, 0.0, -v0))
    out, plant, _, ctx = simulate(NO_DRAG, x0, np.zeros(4), times)
    heights = np.array([leg_heights(x) for x in out["state"]])
    assert heights.min() == pytest.approx(-d_max, rel=1e-4)  # measured: 5e-7
    assert out["contact_force_world"][:, 2::3].min() >= 0.0
    assert plant.contact_counts(ctx)[0].tolist() == [1, 1, 1, 1]


# --- energy, linearisation, scalar types ----------------------------------------------------


def test_power_balance_along_a_powered_trajectory():
    rng = np.random.default_rng(7)
    q = axis_angle_quaternion([0.2, -0.1, 0.7])
    plant = QuadrotorPlant(RDD2, state((0.0, 0.0, 50.0), v=(3.0, -2.0, 1.0), q=q, w=(0.3, -0.2, 0.5),
                                       rotors=W_HOVER))
    context = plant.CreateDefaultContext()
    plant.rotor_command_port.FixValue(context, np.full(4, U_HOVER))
    sim = make_simulator(plant, context)
    ctx = sim.get_mutable_context()
    wrench = plant.GetOutputPort("wrench")
    worst = 0.0
    for k in range(1, 41):
        plant.rotor_command_port.FixValue(ctx, rng.uniform(0.55, 0.85, 4))
        sim.AdvanceTo(0.02 * k)
        x = plant.GetOutputPort("state").Eval(ctx)
        xd = plant.EvalTimeDerivatives(ctx).CopyToVector()[:13]
        F, Mb = wrench.Eval(ctx)[:3], wrench.Eval(ctx)[3:]
        terms = [M * x[3:6] @ xd[3:6], x[10:13] @ J @ xd[10:13], M * G * xd[2], F @ x[3:6], Mb @ x[10:13]]
        scale = sum(abs(t) for t in terms)
        assert scale > 1.0  # the balance is not trivially zero
        worst = max(worst, abs(rb.power_balance_residual(x, xd, F, Mb, RDD2.rigid_body)) / scale)
    assert worst <= 1e-9
    assert np.all(plant.contact_counts(ctx)[0] == 0)  # airborne throughout


def test_linearisation_at_hover_matches_central_differences():
    x_star = state((0.0, 0.0, 10.0), rotors=W_HOVER)
    u_star = np.full(4, U_HOVER)
    lin = qt.linearize_hover(RDD2, (0.0, 0.0, 10.0))
    plant = QuadrotorPlant(RDD2)  # the eventful plant, float
    ctx = plant.CreateDefaultContext()
    A_fd = central_difference(lambda x: raw_derivative(plant, ctx, x, u_star), x_star)
    B_fd = central_difference(lambda u: raw_derivative(plant, ctx, x_star, u), u_star)
    A, B = lin.A(), lin.B()
    assert np.max(np.abs(A - A_fd) / (1.0 + np.abs(A))) <= 1e-6
    assert np.max(np.abs(B - B_fd) / (1.0 + np.abs(B))) <= 1e-6
    np.testing.assert_array_equal(lin.C(), np.eye(17)[:13])
    np.testing.assert_array_equal(lin.D(), np.zeros((13, 4)))
    # Spot values from the model (rotor states are s_i = omega_i / omega_max): d(s_i')/du_i = 1 / tau(0)
    # with 1/tau(0) = 60 1/s, d(v_z')/d(s_i) = 2 Ct omega_h omega_max / m, d(s_i')/d(s_i) = -60.
    np.testing.assert_allclose(np.diag(B[13:]), 60.0, rtol=1e-12)
    np.testing.assert_allclose(A[5, 13:], 2 * CT * W_HOVER * W_MAX / M, rtol=1e-12)
    np.testing.assert_allclose(np.diag(A[13:, 13:]), -60.0, rtol=1e-12)
    # The modes: four motors at -1/tau(0) = -60, the quaternion-norm mode -2 k_q = -2,
    # rate damping D/J (-0.02/Ixx twice, -0.01/Izz), linear drag -c/m (-0.12/2 twice,
    # -0.18/2; quadratic drag vanishes at rest), and six integrators (position, attitude).
    expected = [-60.0] * 4 + [-2.0, -0.02 / J[0, 0], -0.02 / J[1, 1], -0.01 / J[2, 2],
                              -0.18 / M, -0.12 / M, -0.12 / M] + [0.0] * 6
    eig = np.linalg.eigvals(A)
    assert np.max(np.abs(eig.imag)) <= 1e-6
    np.testing.assert_allclose(np.sort(eig.real), np.sort(expected), rtol=0, atol=1e-6)


def test_autodiff_instantiation_gives_the_float_derivative():
    plant = QuadrotorPlant(RDD2)
    ad = plant.ToAutoDiffXd()
    assert ad.num_discrete_state_groups() == plant.num_discrete_state_groups() == 1  # the counters
    q = axis_angle_quaternion([0.05, -0.08, 0.3])
    u = np.array([0.3, 0.9, 0.6, 0.75])
    # In contact (two legs below ground, sliding) and airborne.
    for x in (state((0.2, 0.1, 0.095), v=(0.4, -0.3, -0.6), q=q, w=(0.5, 0.2, -0.4), rotors=[300, 500, 700, 900]),
              state((0.0, 0.0, 3.0), v=(1.0, 2.0, -1.0), q=q, w=(0.1, 0.2, 0.3), rotors=W_HOVER)):
        ctx, actx = plant.CreateDefaultContext(), ad.CreateDefaultContext()
        expected = raw_derivative(plant, ctx, x, u)
        actx.SetContinuousState(x)
        ad.rotor_command_port.FixValue(actx, u)
        got = np.array([v.value() for v in ad.EvalTimeDerivatives(actx).CopyToVector()])
        np.testing.assert_allclose(got, expected, rtol=1e-14, atol=1e-12)
        np.testing.assert_allclose(qt.time_derivative(x, u, RDD2), expected, rtol=1e-13, atol=1e-12)  # the pure one
    assert np.any(leg_heights(state((0.2, 0.1, 0.095), q=q)) < 0)


def test_navigation_truth_is_the_truth_record_of_state_and_specific_force_for_float_and_autodiff():
    # The one-evaluation truth port against the definition (systems.truth_navigation) applied to the plant's
    # own state and specific_force_body outputs; the AutoDiffXd plant (generic path) gives the same values.
    from systems.avionics import NAVIGATION_ESTIMATE
    from systems.truth_navigation import truth_navigation

    params = dataclasses.replace(RDD2, gravity_m_s2=9.5)  # the plant's own gravity enters the acceleration
    plant = QuadrotorPlant(params)
    ad = plant.ToAutoDiffXd()
    q = axis_angle_quaternion([0.4, -0.2, 1.1])
    for x, wind in ((state((0.2, 0.1, 0.095), v=(0.4, -0.3, -0.6), q=q, w=(0.5, 0.2, -0.4), rotors=W_HOVER), None),
                    (state((1.0, -2.0, 3.0), v=(1.0, 2.0, -1.0), q=q, w=(0.1, 0.2, 0.3), rotors=W_HOVER),
                     [3.0, -1.0, 0.5])):
        ctx, actx = plant.CreateDefaultContext(), ad.CreateDefaultContext()
        for c in (ctx, actx):
            c.SetTime(2.5)
            c.SetContinuousState(x)
        if wind is not None:
            plant.wind_world_port.FixValue(ctx, wind)
            ad.wind_world_port.FixValue(actx, wind)
        record = plant.navigation_truth_port.Eval(ctx)
        expected = truth_navigation(2.5, plant.state_port.Eval(ctx), plant.specific_force_body_port.Eval(ctx), 9.5)
        np.testing.assert_allclose(record, expected, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose([v.value() for v in ad.navigation_truth_port.Eval(actx)], record,
                                   rtol=1e-12, atol=1e-12)
        fields = NAVIGATION_ESTIMATE.unpack(record)
        assert fields.timestamp_s == 2.5 and fields.sequence == 0.0 and fields.valid == 1.0
        R = quat_to_matrix(x[6:10] / np.linalg.norm(x[6:10]))
        np.testing.assert_allclose(fields.velocity_world, R @ x[3:6], rtol=1e-14, atol=1e-14)  # independent
        np.testing.assert_allclose(fields.acceleration_world,
                                   R @ plant.specific_force_body_port.Eval(ctx) - [0, 0, 9.5], rtol=1e-13, atol=1e-13)


def test_outputs_depend_on_state_only():
    plant = QuadrotorPlant(RDD2)
    for j in range(plant.num_output_ports()):
        assert not plant.HasDirectFeedthrough(0, j), plant.get_output_port(j).get_name()
    # So the plant closes a loop with a controller that reads its outputs.
    builder = DiagramBuilder()
    p = builder.AddSystem(plant)
    assert [p.get_output_port(j).get_name() for j in range(7)] == [
        "state", "rotor_speed", "specific_force_body", "world_velocity", "contact_force_world", "wrench",
        "navigation_truth"]
    assert p.GetOutputPort("contact_force_world").size() == 12


def test_hot_path_output_layouts_name_the_columns():
    plant = QuadrotorPlant(RDD2)
    assert plant.rotor_speed_layout.columns() == [f"rotor_speed.{i}" for i in "1234"]
    assert plant.contact_force_layout.columns()[:3] == ["leg1_force_world.x", "leg1_force_world.y",
                                                        "leg1_force_world.z"]
    assert plant.state_layout.size == 17


# --- bad input ----------------------------------------------------------------------------


@pytest.mark.parametrize("overrides, match", [
    ({"mass_kg": -1.0}, r"mass_kg.*-1\.0"),
    ({"mass_kg": 0.0}, r"mass_kg.*0\.0"),
    ({"inertia_kg_m2": np.diag([0.02, -0.02, 0.04])}, r"inertia_kg_m2.*positive definite"),
    ({"inertia_kg_m2": [[0.02, 0.01, 0], [0, 0.02, 0], [0, 0, 0.04]]}, r"inertia_kg_m2.*symmetric"),
    ({"rotor_yaw_ratios_m": [0.016, -0.016, 0.016]}, r"rotor_yaw_ratios_m has 3 entries.*4 rotors"),
    ({"rotor_positions_m": [(1, 0, 0), (0, 1, 0), (-1, 0, 0)], "rotor_yaw_ratios_m": [0.1, -0.1, 0.1]},
     r"rotor_positions_m must list at least 4 rotors, got 3"),
    ({"rotor_yaw_ratios_m": [0.016, 0.016, 0.016, 0.016]}, r"no independent .* yaw authority"),
    ({"spin_up_time_constant_s": 0.03}, r"spin_up_time_constant_s must be <= spin_down.*0\.03 > 0\.025"),
    ({"spin_up_time_constant_s": 0.0}, r"spin_up_time_constant_s must be > 0, got 0\.0"),
    ({"spin_down_time_constant_s": -0.025}, r"spin_down_time_constant_s must be > 0, got -0\.025"),
    ({"max_rotor_speed_rad_s": 0.0}, r"max_rotor_speed_rad_s must be > 0, got 0\.0"),
    ({"min_rotor_speed_rad_s": 1200.0}, r"min_rotor_speed_rad_s must be < max_rotor_speed_rad_s.*1200"),
    ({"thrust_coefficient_n_s2_rad2": -1e-6}, r"thrust_coefficient_n_s2_rad2 must be > 0"),
    ({"motor_smoothing_rad_s": 0.0}, r"motor_smoothing_rad_s must be > 0"),
    ({"drag_area_m2": (0.06, -0.08, 0.12)}, r"drag_area_m2 must be >= 0"),
    ({"rate_damping_n_m_s_rad": (0.02, -0.02, -0.01)}, r"rate_damping_n_m_s_rad must be <= 0"),
    ({"gear_stiffness_n_m": 0.0}, r"gear_stiffness_n_m must be > 0, got 0\.0"),
    ({"gear_normal_damping_n_s_m": -150.0}, r"gear_normal_damping_n_s_m must be >= 0, got -150\.0"),
    ({"gear_points_m": [(0.1, 0.1)]}, r"gear_points_m must be a non-empty \(n, 3\)"),
    ({"initial_clearance_m": -0.01}, r"initial_clearance_m must be >= 0, got -0\.01"),
])
def test_bad_parameters_raise_naming_field_and_value(overrides, match):
    with pytest.raises(ValueError, match=match):
        rdd2.parameters(**overrides)


def test_other_bad_input_raises():
    with pytest.raises(ValueError, match=r"unknown RDD2 parameter\(s\) \['mass'\]"):
        rdd2.parameters(mass=2.0)
    with pytest.raises(ValueError, match=r"arm_m must be finite and > 0, got -0\.25"):
        rdd2.RotorGeometry(arm_m=-0.25)
    with pytest.raises(ValueError, match=r"x0 must be a 17-entry plant state"):
        QuadrotorPlant(RDD2, np.zeros(13))
    with pytest.raises(ValueError, match=r"rotor_command must have shape \(4,\)"):
        qt.time_derivative(state(), np.zeros(3), RDD2)
    with pytest.raises(ValueError, match=r"hover rotor speed .* outside"):
        _ = dataclasses.replace(RDD2, mass_kg=10.0).hover_command
    with pytest.raises(ValueError, match="contact_events=False"):
        p = QuadrotorPlant(RDD2, contact_events=False)
        p.contact_counts(p.CreateDefaultContext())
    assert isinstance(RDD2, QuadrotorParameters)
