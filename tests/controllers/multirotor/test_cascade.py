"""Tests of controllers.multirotor.cascade (CascadedController), on the RDD2 parameter set.

Independent truths: the pure-function composition allocation(rate law(log-linear law)) evaluated
by hand at a tick; the integral's tick count (it steps only at t = 0, 5, 10 ms, ...); two separate
sampled systems at one instant, which read each other's previous state (Drake's semantics).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource
from truths import axis_angle_quaternion

from controllers import analysis
from controllers.multirotor import log_linear as ll
from controllers.multirotor.log_linear import LOG_LINEAR_STATUS, LogLinearController, flat_reference
from controllers.multirotor.rate_loop import RateControlAllocator
from systems.avionics import navigation_estimate
from vehicles.rdd2 import gains
from controllers.multirotor.cascade import CascadedController
from vehicles.rdd2.controller import rdd2_controller
from vehicles.rdd2.params import RDD2
from vehicles.templates import quadrotor as qt

REFERENCE = flat_reference([0.0, 0.0, 2.0], yaw_rad=0.3)
P, V, Q, W = (np.array([0.3, -0.2, 1.8]), np.array([0.1, 0.05, -0.1]), axis_angle_quaternion([0.05, -0.08, 0.25]),
              np.array([0.2, -0.1, 0.05]))


def fixed_controller(**kwargs):
    system = rdd2_controller(**kwargs)
    context = system.CreateDefaultContext()
    system.navigation_estimate_port.FixValue(context, navigation_estimate(0.0, P, V, np.zeros(3), Q, W))
    system.flat_reference_port.FixValue(context, REFERENCE)
    return system, context, Simulator(system, context)


def by_hand(integral):
    out = ll.log_linear_law(P, V, Q, REFERENCE, integral, gains.log_linear(RDD2))
    moment = gains.rate_loop(RDD2).moment(out.body_rate, W)
    return out, moment, gains.allocation(RDD2).commands(out.thrust_n, moment)


def test_tasks_run_in_data_flow_order_on_the_first_tick():
    system, context, simulator = fixed_controller()
    simulator.AdvanceTo(0.0005)  # the tick at t = 0: integral, law, rate loop, allocation
    zeta = ll.state_error(P, V, Q, REFERENCE[0:3], REFERENCE[3:6], REFERENCE[9:13])
    out, moment, u = by_hand(0.005 * zeta[0:3])
    np.testing.assert_allclose(system.rotor_command_port.Eval(context), u, rtol=1e-13)
    np.testing.assert_allclose(system.body_moment_port.Eval(context), moment, rtol=1e-13)
    status = LOG_LINEAR_STATUS.unpack(system.log_linear_status_port.Eval(context))
    assert status.thrust_n == pytest.approx(out.thrust_n, rel=1e-14)
    np.testing.assert_allclose(status.body_rate, out.body_rate, rtol=1e-13)


def test_separate_systems_would_skew_by_one_tick():
    """The reason for the scheduler: two LeafSystems updating at one instant read each other's old state."""
    builder = DiagramBuilder()
    guidance = builder.AddSystem(LogLinearController(dataclasses.replace(gains.log_linear(RDD2), sample_period_s=0.001)))
    rate = builder.AddSystem(RateControlAllocator(gains.rate_loop(RDD2), gains.allocation(RDD2)))
    nav = builder.AddSystem(ConstantVectorSource(navigation_estimate(0.0, P, V, np.zeros(3), Q, W)))
    ref = builder.AddSystem(ConstantVectorSource(REFERENCE))
    builder.Connect(nav.get_output_port(), guidance.navigation_estimate_port)
    builder.Connect(ref.get_output_port(), guidance.flat_reference_port)
    builder.Connect(guidance.rate_command_port, rate.rate_command_port)
    gyro = builder.AddSystem(ConstantVectorSource(W))
    builder.Connect(gyro.get_output_port(), rate.angular_velocity_body_port)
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
        status = LOG_LINEAR_STATUS.unpack(system.log_linear_status_port.Eval(context))
        np.testing.assert_allclose(status.position_integral, guidance_ticks * 0.005 * zeta[0:3], rtol=1e-12)
    # a new navigation sample between guidance ticks reaches the motors at the next rate tick
    p2 = P + [0.0, 0.0, 0.3]
    system.navigation_estimate_port.FixValue(context, navigation_estimate(0.0, p2, V, np.zeros(3), Q, W))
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
    held = system.log_linear_status_port.Eval(context).copy()
    system.navigation_estimate_port.FixValue(context, navigation_estimate(0.0, P + 0.3, V, np.zeros(3), Q, 2 * W))
    simulator.AdvanceTo(0.0045)
    np.testing.assert_array_equal(system.log_linear_status_port.Eval(context), held)
    out = LOG_LINEAR_STATUS.unpack(held)
    moment = gains.rate_loop(RDD2).moment(list(out.body_rate), 2 * W)  # the rate loop still runs every tick
    np.testing.assert_allclose(system.body_moment_port.Eval(context), moment, rtol=1e-13)
    simulator.AdvanceTo(0.0055)
    assert not np.array_equal(system.log_linear_status_port.Eval(context), held)


def test_disarmed_gives_zero_commands_and_resets_the_integral():
    system, context, simulator = fixed_controller()
    simulator.AdvanceTo(0.0105)
    assert np.any(LOG_LINEAR_STATUS.unpack(system.log_linear_status_port.Eval(context)).position_integral != 0)
    system.armed_port.FixValue(context, [0.0])
    np.testing.assert_array_equal(system.rotor_command_port.Eval(context), np.zeros(4))  # the gate is immediate
    simulator.AdvanceTo(0.0155)
    status = LOG_LINEAR_STATUS.unpack(system.log_linear_status_port.Eval(context))
    np.testing.assert_array_equal(status.position_integral, 0.0)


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
