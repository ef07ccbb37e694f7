"""Tests of vehicles.rdd2.controller and vehicles.rdd2.gains, and the hover analysis of controllers.analysis.

Independent truths: the pure-function composition allocation(rate law(log-linear law)) evaluated
by hand at a tick; the integral's tick count (it steps only at t = 0, 5, 10 ms, ...); the hover
eigenvalues of rdd2.md §4.1's review check (+0.021 +- 0.061j 1/s for the reference set, slowest
-0.016 1/s for the LQR gain); the truth record of rdd2.md §3.3 (R v_b, R a_b + (0, 0, -g)); and
for the settle test the plain geometry of the logged states (distance to the reference, tilt
angle 2 acos |w|, speed).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink
from truths import axis_angle_quaternion, quat_to_matrix

from controllers import analysis
from controllers.multirotor import log_linear as ll
from controllers.multirotor.log_linear import LOG_LINEAR_STATUS, LogLinearController, flat_reference
from controllers.multirotor.rate_loop import RateControlAllocator
from systems.avionics import NAVIGATION_ESTIMATE, navigation_estimate
from systems.simulation import make_simulator
from vehicles.rdd2 import gains
from controllers.multirotor.cascade import CascadedController
from systems.sensors import TruthNavigation
from vehicles.rdd2.controller import linearize_hover, rdd2_controller
from vehicles.rdd2.params import RDD2
from vehicles.templates import quadrotor as qt

REFERENCE = flat_reference([0.0, 0.0, 2.0], yaw_rad=0.3)
P, V, Q, W = (np.array([0.3, -0.2, 1.8]), np.array([0.1, 0.05, -0.1]), axis_angle_quaternion([0.05, -0.08, 0.25]),
              np.array([0.2, -0.1, 0.05]))


def fixed_controller(**kwargs):
    system = rdd2_controller(**kwargs)
    context = system.CreateDefaultContext()
    system.navigation_port.FixValue(context, navigation_estimate(0.0, P, V, np.zeros(3), Q, W))
    system.reference_port.FixValue(context, REFERENCE)
    return system, context, Simulator(system, context)


def by_hand(integral):
    out = ll.log_linear_law(P, V, Q, REFERENCE, integral, gains.log_linear(RDD2))
    moment = gains.rate_loop(RDD2).moment(out.body_rate, W)
    return out, moment, gains.allocation(RDD2).commands(out.thrust_n, moment)


@pytest.mark.parametrize("mass_kg, inertia", [(2.0, None), (2.6, (0.03, 0.031, 0.05))])
def test_gains_follow_the_plant_parameters(mass_kg, inertia):
    """A changed mass reaches the law (hover thrust m * 9.8 at zero error, per-rotor command by hand)
    and a changed inertia reaches the rate loop (M = J k (w_cmd - w) on one axis, gyro term zero)."""
    changes = {"mass_kg": mass_kg} if inertia is None else {"mass_kg": mass_kg, "inertia_kg_m2": np.diag(inertia)}
    params = dataclasses.replace(RDD2, **changes)
    hover = flat_reference([1.0, -2.0, 3.0])
    out = ll.log_linear_law(hover[0:3], np.zeros(3), hover[9:13], hover, np.zeros(3), gains.log_linear(params))
    assert out.thrust_n == pytest.approx(mass_kg * 9.8, rel=1e-14)
    np.testing.assert_allclose(out.body_rate, 0.0, atol=1e-15)
    u = gains.allocation(params).commands(out.thrust_n, [0.0, 0.0, 0.0])
    by_hand = math.sqrt(mass_kg * 9.8 / (4 * params.thrust_coefficient_n_s2_rad2)) / params.max_rotor_speed_rad_s
    np.testing.assert_allclose(u, by_hand, rtol=1e-13)
    J = np.diag(params.inertia_kg_m2)
    moment = gains.rate_loop(params).moment([0.1, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert moment[0] == pytest.approx(J[0] * 20.0 * 0.1, rel=1e-14) and moment[1:] == [0.0, 0.0]
    controller = rdd2_controller(params)
    assert controller.log_linear.trim_n == pytest.approx(mass_kg * 9.8, rel=1e-15)
    assert controller.log_linear.force_limit_n == pytest.approx(0.3 * mass_kg * 9.8, rel=1e-15)


def test_controller_ticks():
    """Guidance every 5 ms on a 1 ms rate tick (the README-era periods): ratio 5, four rotor commands."""
    controller = rdd2_controller()
    assert controller.guidance_period_s == pytest.approx(0.005) and controller.rate_period_s == pytest.approx(0.001)
    assert controller.ratio == 5 and controller.rotor_command_layout.size == 4
    reference = rdd2_controller(reference_gains=True).log_linear.gain
    np.testing.assert_array_equal(reference, ll.REFERENCE_GAIN)
    np.testing.assert_allclose(controller.log_linear.gain, ll.lqr_gain(9.8, 8.0, 1.0), rtol=1e-12)


def test_tasks_run_in_data_flow_order_on_the_first_tick():
    system, context, simulator = fixed_controller()
    simulator.AdvanceTo(0.0005)  # the tick at t = 0: integral, law, rate loop, allocation
    zeta = ll.state_error(P, V, Q, REFERENCE[0:3], REFERENCE[3:6], REFERENCE[9:13])
    out, moment, u = by_hand(0.005 * zeta[0:3])
    np.testing.assert_allclose(system.rotor_command_port.Eval(context), u, rtol=1e-13)
    np.testing.assert_allclose(system.body_moment_port.Eval(context), moment, rtol=1e-13)
    status = LOG_LINEAR_STATUS.unpack(system.status_port.Eval(context))
    assert status.thrust_n == pytest.approx(out.thrust_n, rel=1e-14)
    np.testing.assert_allclose(status.body_rate, out.body_rate, rtol=1e-13)


def test_separate_systems_would_skew_by_one_tick():
    """The reason for the scheduler: two LeafSystems updating at one instant read each other's old state."""
    builder = DiagramBuilder()
    guidance = builder.AddSystem(LogLinearController(dataclasses.replace(gains.log_linear(RDD2), sample_period_s=0.001)))
    rate = builder.AddSystem(RateControlAllocator(gains.rate_loop(RDD2), gains.allocation(RDD2)))
    nav = builder.AddSystem(ConstantVectorSource(navigation_estimate(0.0, P, V, np.zeros(3), Q, W)))
    ref = builder.AddSystem(ConstantVectorSource(REFERENCE))
    builder.Connect(nav.get_output_port(), guidance.navigation_port)
    builder.Connect(ref.get_output_port(), guidance.reference_port)
    builder.Connect(guidance.rate_command_port, rate.rate_command_port)
    gyro = builder.AddSystem(ConstantVectorSource(W))
    builder.Connect(gyro.get_output_port(), rate.angular_velocity_port)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.0005)
    rate_context = rate.GetMyContextFromRoot(simulator.get_context())
    # the rate task saw guidance's initial state: zero thrust and zero rate command
    np.testing.assert_allclose(rate.body_moment_port.Eval(rate_context), gains.rate_loop(RDD2).moment([0, 0, 0], W),
                               rtol=1e-15)
    np.testing.assert_allclose(rate.rotor_command_port.Eval(rate_context),
                               gains.allocation(RDD2).commands(0.0, gains.rate_loop(RDD2).moment([0, 0, 0], W)), rtol=1e-15)
    system, context, cascade_sim = fixed_controller()
    cascade_sim.AdvanceTo(0.0005)
    assert np.all(system.rotor_command_port.Eval(context) > 0.5)  # the scheduler has no skew


def test_integral_steps_on_guidance_ticks_and_the_law_runs_every_tick():
    system, context, simulator = fixed_controller()
    zeta = ll.state_error(P, V, Q, REFERENCE[0:3], REFERENCE[3:6], REFERENCE[9:13])
    for t, guidance_ticks in ((0.0035, 1), (0.0045, 1), (0.0055, 2), (0.0095, 2), (0.0105, 3)):
        simulator.AdvanceTo(t)
        status = LOG_LINEAR_STATUS.unpack(system.status_port.Eval(context))
        np.testing.assert_allclose(status.position_integral, guidance_ticks * 0.005 * zeta[0:3], rtol=1e-12)
    # a new navigation sample between guidance ticks reaches the motors at the next rate tick
    p2 = P + [0.0, 0.0, 0.3]
    system.navigation_port.FixValue(context, navigation_estimate(0.0, p2, V, np.zeros(3), Q, W))
    simulator.AdvanceTo(0.0115)  # tick at 11 ms: not a guidance tick
    integral = 3 * 0.005 * zeta[0:3]
    out = ll.log_linear_law(p2, V, Q, REFERENCE, integral, gains.log_linear(RDD2))
    moment = gains.rate_loop(RDD2).moment(out.body_rate, W)
    np.testing.assert_allclose(system.rotor_command_port.Eval(context),
                               gains.allocation(RDD2).commands(out.thrust_n, moment), rtol=1e-13)
    assert system.is_guidance_tick(0.015) and not system.is_guidance_tick(0.011)


def test_hold_guidance_holds_the_law_between_guidance_ticks():
    system, context, simulator = fixed_controller(hold_guidance=True)
    simulator.AdvanceTo(0.0005)
    held = system.status_port.Eval(context).copy()
    system.navigation_port.FixValue(context, navigation_estimate(0.0, P + 0.3, V, np.zeros(3), Q, 2 * W))
    simulator.AdvanceTo(0.0045)
    np.testing.assert_array_equal(system.status_port.Eval(context), held)
    out = LOG_LINEAR_STATUS.unpack(held)
    moment = gains.rate_loop(RDD2).moment(list(out.body_rate), 2 * W)  # the rate loop still runs every tick
    np.testing.assert_allclose(system.body_moment_port.Eval(context), moment, rtol=1e-13)
    simulator.AdvanceTo(0.0055)
    assert not np.array_equal(system.status_port.Eval(context), held)


def test_disarmed_gives_zero_commands_and_resets_the_integral():
    system, context, simulator = fixed_controller()
    simulator.AdvanceTo(0.0105)
    assert np.any(LOG_LINEAR_STATUS.unpack(system.status_port.Eval(context)).position_integral != 0)
    system.armed_port.FixValue(context, [0.0])
    np.testing.assert_array_equal(system.rotor_command_port.Eval(context), np.zeros(4))  # the gate is immediate
    simulator.AdvanceTo(0.0155)
    np.testing.assert_array_equal(LOG_LINEAR_STATUS.unpack(system.status_port.Eval(context)).position_integral, 0.0)


def offset_loop(seconds: float):
    """Truth-feedback closed loop from a 1 m, 30-degree offset of the hover reference (0, 0, 2), yaw 0."""
    axis = np.array([1.0, 1.0, 0.5]) / 1.5  # unit
    q0 = axis_angle_quaternion(math.radians(30.0) * axis)
    offset = np.array([0.6, -0.48, 0.64])  # 1 m
    ref_p = np.array([0.0, 0.0, 2.0])
    x0 = qt.initial_state(RDD2, ref_p + offset, attitude=q0, rotor_speed=RDD2.hover_rotor_speed_rad_s)
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("plant", qt.QuadrotorPlant(RDD2, x0))
    truth = builder.AddNamedSystem("truth", TruthNavigation(period_s=None, gravity_m_s2=RDD2.gravity_m_s2))
    controller = builder.AddNamedSystem("controller", rdd2_controller())
    reference = builder.AddNamedSystem("reference", ConstantVectorSource(flat_reference(ref_p)))
    builder.Connect(plant.state_port, truth.truth_port)
    builder.Connect(plant.specific_force_port, truth.specific_force_port)
    builder.Connect(truth.estimate_port, controller.navigation_port)
    builder.Connect(reference.get_output_port(), controller.reference_port)
    builder.Connect(controller.rotor_command_port, plant.command_port)
    log = builder.AddSystem(VectorLogSink(NAVIGATION_ESTIMATE.size, 0.01))
    builder.Connect(truth.estimate_port, log.get_input_port())
    motors = builder.AddSystem(VectorLogSink(4, 0.01))
    builder.Connect(controller.rotor_command_port, motors.get_input_port())
    simulator = make_simulator(builder.Build())
    simulator.AdvanceTo(seconds)
    L = log.FindLog(simulator.get_context())
    nav = NAVIGATION_ESTIMATE
    X = L.data()
    t = L.sample_times()
    err = np.linalg.norm(X[nav.slice("position_world")].T - ref_p, axis=1)
    q = X[nav.slice("attitude")]
    tilt = np.degrees(2 * np.arccos(np.clip(np.abs(q[0]), 0, 1)))
    speed = np.linalg.norm(X[nav.slice("velocity_world")], axis=0)
    return t, err, tilt, speed, motors.FindLog(simulator.get_context()).data()


def test_truth_feedback_settles_to_hover_from_a_1_m_30_degree_offset():
    t, err, tilt, speed, u = offset_loop(15.0)
    assert err[0] == pytest.approx(1.0, abs=1e-12) and tilt[0] == pytest.approx(30.0, abs=1e-9)
    outside = (err > 0.05) | (tilt > 1.0) | (speed > 0.05)
    settle = t[np.nonzero(outside)[0][-1] + 1]
    assert settle <= 10.0, settle  # measured 8.8 s
    late = t >= 10.0
    assert np.max(err[late]) <= 0.05 and np.max(tilt[late]) <= 0.1 and np.max(speed[late]) <= 0.03
    assert np.max(err) <= 1.1  # no large excursion
    assert np.all((u >= 0.0) & (u <= 1.0))


def test_default_gains_give_a_stable_hover_and_the_reference_set_its_slow_unstable_pair():
    default = linearize_hover()
    assert default.is_stable
    assert default.invariance_residual < 1e-12
    assert len(default.eigenvalues) == 19  # 12 rigid body (tangent), 4 motors, 3 integral
    assert default.slowest == pytest.approx(-0.0163, abs=5e-4)  # rdd2.md §4.1: "the slowest at -0.016 1/s"
    name, share = default.participation(0)[0]
    assert name in ("I.x", "I.y") and share > 0.9  # the horizontal integral mode
    reference = linearize_hover(reference_gains=True)
    assert not reference.is_stable
    unstable = reference.eigenvalues[reference.eigenvalues.real > 0]
    assert len(unstable) == 4  # one pair per horizontal axis
    np.testing.assert_allclose(unstable.real, 0.021, atol=1e-3)
    np.testing.assert_allclose(np.abs(unstable.imag), 0.061, atol=1e-3)
    # the fast modes agree between the two gain sets (only K differs)
    np.testing.assert_allclose(default.eigenvalues[-1], reference.eigenvalues[-1], rtol=0.02)


def test_sampled_loop_agrees_with_the_continuous_equivalent():
    for g in (gains.log_linear(RDD2), gains.log_linear(RDD2, reference_gains=True)):
        cont = analysis.linearize_hover_closed_loop(qt.QuadrotorPlant(RDD2, contact_events=False),
                                                    qt.hover_state(RDD2, (0, 0, 10)), RDD2.weight_n, g,
                                                    gains.rate_loop(RDD2), gains.allocation(RDD2))
        sampled = analysis.sampled_hover_eigenvalues(qt.QuadrotorPlant(RDD2, contact_events=False),
                                                     qt.hover_state(RDD2, (0, 0, 10)), RDD2.weight_n, g,
                                                     gains.rate_loop(RDD2), gains.allocation(RDD2))
        assert len(sampled) == 19
        assert np.all(sampled.real < 0) == cont.is_stable
        np.testing.assert_allclose(sampled[:8], cont.eigenvalues[:8], rtol=0.01, atol=1e-4)


def test_bad_periods_and_parameters_name_the_field():
    with pytest.raises(ValueError, match="sample_period_s"):  # guidance faster than the rate tick: wrong order
        CascadedController(dataclasses.replace(gains.log_linear(RDD2), sample_period_s=0.0005), gains.rate_loop(RDD2),
                           gains.allocation(RDD2))
    with pytest.raises(ValueError, match="sample_period_s"):  # not an integer multiple
        CascadedController(dataclasses.replace(gains.log_linear(RDD2), sample_period_s=0.0025), gains.rate_loop(RDD2),
                           gains.allocation(RDD2))
    with pytest.raises(ValueError, match="log_linear"):
        CascadedController(gains.rate_loop(RDD2), gains.rate_loop(RDD2), gains.allocation(RDD2))
    with pytest.raises(ValueError, match="hold_guidance"):
        rdd2_controller(hold_guidance="yes")
    with pytest.raises(ValueError, match="contact_events=False"):
        analysis.linearize_hover_closed_loop(qt.QuadrotorPlant(RDD2), qt.hover_state(RDD2), RDD2.weight_n,
                                             gains.log_linear(RDD2), gains.rate_loop(RDD2), gains.allocation(RDD2))
    with pytest.raises(ValueError, match="weight_n"):
        analysis.hover_integral(gains.log_linear(RDD2), 200.0)  # beyond what the integral may add
