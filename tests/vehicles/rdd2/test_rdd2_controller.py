"""Tests of vehicles.rdd2.controller and vehicles.rdd2.gains, and the hover analysis of controllers.analysis.

Independent truths: the hover thrust m * 9.8 and the per-rotor command sqrt(T / (4 Ct)) / omega_max
worked by hand for two masses; the hover eigenvalues of rdd2.md §4.1's review check (+0.021 +-
0.061j 1/s for the reference set, slowest -0.016 1/s for the LQR gain); and for the settle test
the plain geometry of the logged states (distance to the reference, tilt angle 2 acos |w|, speed).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink
from truths import axis_angle_quaternion

from controllers import analysis
from controllers.multirotor import log_linear as ll
from controllers.multirotor.log_linear import flat_reference
from systems.avionics import NAVIGATION_ESTIMATE
from systems.simulation import make_simulator
from vehicles.rdd2 import gains
from systems.truth_navigation import TruthNavigation
from vehicles.rdd2.controller import linearize_hover, rdd2_controller
from vehicles.rdd2.params import RDD2
from vehicles.templates import quadrotor as qt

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
    builder.Connect(plant.state_port, truth.state_port)
    builder.Connect(plant.specific_force_body_port, truth.specific_force_body_port)
    builder.Connect(truth.navigation_estimate_port, controller.navigation_estimate_port)
    builder.Connect(reference.get_output_port(), controller.flat_reference_port)
    builder.Connect(controller.rotor_command_port, plant.rotor_command_port)
    log = builder.AddSystem(VectorLogSink(NAVIGATION_ESTIMATE.size, 0.01))
    builder.Connect(truth.navigation_estimate_port, log.get_input_port())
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
