"""Tests of controllers.multirotor.rate_loop: the rate law, its limits, and the sampled rate-control allocator.

Independent truths: the law I ⊙ k ⊙ (omega_cmd - omega) + omega x (I ⊙ omega) in numpy; the
per-axis clip; for the rate step, a single-axis RDD2 roll model written out here from rdd2.md
§2.2, §3.2 and §5.3 (four rotors with the spin-up/down blend omega_m' = (60 + 20 e / sqrt(e^2 + 1)) e,
roll moment sum(y_i Ct omega_i^2), rate damping -0.02 N m/(rad/s), J_xx p' = M, the rate law
sampled every 1 ms and held, the allocation E^-1 of the spec), integrated by fixed-step RK4; and
the proportional loop's steady state against the rate damping D, omega = omega_cmd J k / (J k + |D|)
(4.4 % short on roll and pitch, 2.4 % on yaw: the outer loops close that gap).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain, VectorLogSink

from controllers.multirotor import rate_loop as rl
from controllers.multirotor.rate_loop import RateControlAllocator, RateLoopParameters
from systems.simulation import make_simulator
from vehicles.rdd2 import gains
from vehicles.rdd2.params import RDD2
from vehicles.templates import quadrotor as qt

J = np.array([0.02166666666666667, 0.02166666666666667, 0.04000000000000001])
KR = np.array([20.0, 20.0, 10.0])
MMAX = np.array([2.6, 2.6, 0.30])
CT, W_MAX, D = 8.54858e-6, 1100.0, 0.25 / math.sqrt(2.0)
DAMPING = np.array([0.02, 0.02, 0.01])  # |4 S arm (Cl_p, Cm_q, Cn_r)|, N m/(rad/s)
RNG = np.random.default_rng(5)


def test_law_is_the_formula():
    for _ in range(20):
        c, w = RNG.normal(size=3) * 3, RNG.normal(size=3) * 3
        want = J * KR * (c - w) + np.cross(w, J * w)
        np.testing.assert_allclose(rl.body_moment(c, w, J, KR), want, rtol=1e-14, atol=1e-16)
        np.testing.assert_allclose(rl.body_moment(c, w, J, KR, False), J * KR * (c - w), rtol=1e-15)
        np.testing.assert_allclose(gains.rate_loop(RDD2).moment(c, w), np.clip(want, -MMAX, MMAX), rtol=1e-14, atol=1e-16)


def test_limits_clip_each_axis_on_its_own():
    np.testing.assert_array_equal(rl.limit_moment([3.0, -0.1, -0.5], MMAX), [2.6, -0.1, -0.3])
    m = gains.rate_loop(RDD2).moment([100.0, -100.0, 1.0], [0.0, 0.0, 0.0])
    assert m == [2.6, -2.6, 0.3]  # yaw asks 0.04 * 10 * 1 = 0.4 N m
    m = gains.rate_loop(RDD2).moment([0.1, -0.1, 0.5], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(m, J * KR * [0.1, -0.1, 0.5], rtol=1e-15)  # inside the limits: untouched
    assert gains.rate_loop(RDD2).moment([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]) == [0.0, 0.0, 0.0]


def test_rdd2_rate_loop_parameters():
    p = gains.rate_loop(RDD2)
    np.testing.assert_array_equal(p.inertia_kg_m2, J)
    np.testing.assert_array_equal(p.rate_gain_1_s, KR)
    np.testing.assert_array_equal(p.moment_limit_n_m, MMAX)
    assert p.sample_period_s == 0.001 and p.gyroscopic_feedforward
    assert RateLoopParameters().sample_period_s == 0.000625  # the reference block's default


def roll_model(command, seconds, h=1e-3, substeps=10):
    """Single-axis RDD2 roll response to a roll-rate step (module docstring); returns (t, p) at each tick."""
    W = np.linalg.inv(np.array([[1, 1, 1, 1], [-D, -D, D, D], [-D, D, D, -D],
                                [-0.016, 0.016, -0.016, 0.016]]))
    y = np.array([-D, -D, D, D])
    weight = RDD2.weight_n
    speeds = np.full(4, math.sqrt(weight / (4 * CT)))
    p = 0.0
    times, rates = [], []
    u = np.zeros(4)  # the allocator's state before its first tick

    def f(state, u):
        w, p = state[:4], state[4]
        e = W_MAX * np.clip(u, 0, 1) - w
        dw = (60.0 + 20.0 * e / np.sqrt(e * e + 1.0)) * e
        dp = (np.sum(y * CT * w * w) - 0.02 * p) / J[0]
        return np.concatenate([dw, [dp]])

    state = np.concatenate([speeds, [p]])
    for k in range(int(round(seconds / h))):
        times.append(k * h)
        rates.append(state[4])
        m = np.clip(J[0] * KR[0] * (command - state[4]), -MMAX[0], MMAX[0])
        f_rotor = W @ np.array([weight, m, 0.0, 0.0])
        u = np.sqrt(np.maximum(f_rotor, 0) / CT) / W_MAX
        dt = h / substeps
        for _ in range(substeps):
            k1 = f(state, u)
            k2 = f(state + 0.5 * dt * k1, u)
            k3 = f(state + 0.5 * dt * k2, u)
            k4 = f(state + dt * k3, u)
            state = state + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(times), np.array(rates)


def rate_step_diagram(rate_command):
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("plant", qt.QuadrotorPlant(RDD2, qt.hover_state(RDD2, (0.0, 0.0, 10.0))))
    rate = builder.AddNamedSystem("rate", RateControlAllocator(gains.rate_loop(RDD2), gains.allocation(RDD2)))
    gyro = builder.AddNamedSystem("gyro", MatrixGain(np.eye(13)[10:13]))
    command = builder.AddNamedSystem("command", ConstantVectorSource(np.concatenate([[RDD2.weight_n], rate_command])))
    builder.Connect(plant.state_port, gyro.get_input_port())
    builder.Connect(gyro.get_output_port(), rate.angular_velocity_body_port)
    builder.Connect(command.get_output_port(), rate.rate_command_port)
    builder.Connect(rate.rotor_command_port, plant.rotor_command_port)
    log = builder.AddSystem(VectorLogSink(3, 1e-3))
    builder.Connect(gyro.get_output_port(), log.get_input_port())
    return builder.Build(), log


def test_rate_loop_tracks_a_roll_rate_step_as_the_single_axis_model():
    diagram, log = rate_step_diagram([0.5, 0.0, 0.0])
    simulator = make_simulator(diagram)
    simulator.AdvanceTo(0.5)
    L = log.FindLog(simulator.get_context())
    t, w = L.sample_times(), L.data()
    t_model, p_model = roll_model(0.5, 0.5)
    n = min(len(t), len(t_model))
    np.testing.assert_allclose(t[:n], t_model[:n], atol=1e-12)
    np.testing.assert_allclose(w[0, :n], p_model[:n], atol=2e-4)  # the model ignores the attitude's drag coupling
    assert np.max(np.abs(w[1:, :n])) < 1e-6  # no cross-coupling
    # the step: about a 50 ms rise behind the motors, under 3 % overshoot (the motor lag), settled by 0.3 s
    final = 0.5 * J[0] * KR[0] / (J[0] * KR[0] + DAMPING[0])
    rise = t[np.argmax(w[0] >= final * (1 - math.exp(-1)))]
    assert 0.05 <= rise <= 0.08
    assert np.max(w[0]) <= final * 1.03
    assert np.all(np.abs(w[0, t >= 0.3] - final) <= 0.002 * final)


def test_rate_loop_tracks_a_three_axis_step():
    command = np.array([0.4, -0.3, 0.6])
    diagram, log = rate_step_diagram(command)
    simulator = make_simulator(diagram)
    simulator.AdvanceTo(0.8)
    L = log.FindLog(simulator.get_context())
    t, w = L.sample_times(), L.data()
    final = command * J * KR / (J * KR + DAMPING)
    late = t >= 0.6  # 12 roll/pitch and 6 yaw time constants
    np.testing.assert_allclose(w[:, late], final[:, None] * np.ones((1, late.sum())), rtol=0.01)
    for axis, k in enumerate(KR):  # 63 % of the step near 1 / k plus the motor lag
        rise = t[np.argmax(w[axis] / final[axis] >= 1 - math.exp(-1))]
        assert 1.0 / k <= rise <= 1.0 / k + 0.035, (axis, rise)


def test_allocator_ticks_from_zero_holds_and_gates_on_armed():
    system = RateControlAllocator(gains.rate_loop(RDD2), gains.allocation(RDD2))
    context = system.CreateDefaultContext()
    system.rate_command_port.FixValue(context, [19.6, 0.1, 0.0, 0.0])
    system.angular_velocity_body_port.FixValue(context, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(system.rotor_command_port.Eval(context), np.zeros(4))  # nothing before t = 0
    simulator = Simulator(system, context)
    simulator.AdvanceTo(0.0005)  # the tick at t = 0
    m = gains.rate_loop(RDD2).moment([0.1, 0.0, 0.0], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(system.body_moment_port.Eval(context), m, rtol=1e-15)
    np.testing.assert_allclose(system.rotor_command_port.Eval(context), gains.allocation(RDD2).commands(19.6, m), rtol=1e-15)
    system.rate_command_port.FixValue(context, [19.6, 0.0, 0.0, 0.0])
    simulator.AdvanceTo(0.0009)  # held until the next tick
    np.testing.assert_allclose(system.body_moment_port.Eval(context), m, rtol=1e-15)
    simulator.AdvanceTo(0.0011)
    np.testing.assert_array_equal(system.body_moment_port.Eval(context), np.zeros(3))
    system.armed_port.FixValue(context, [0.0])
    np.testing.assert_array_equal(system.rotor_command_port.Eval(context), np.zeros(4))
    system.armed_port.FixValue(context, [1.0])
    assert np.all(system.rotor_command_port.Eval(context) > 0.6)


@pytest.mark.parametrize("kwargs, field", [
    (dict(rate_gain_1_s=(20.0, 20.0)), "rate_gain_1_s"),
    (dict(rate_gain_1_s=np.eye(3)), "rate_gain_1_s"),
    (dict(rate_gain_1_s=(20.0, -1.0, 10.0)), "rate_gain_1_s"),
    (dict(moment_limit_n_m=(2.6, 0.0, 0.3)), "moment_limit_n_m"),
    (dict(inertia_kg_m2=(0.02, 0.02, -0.04)), "inertia_kg_m2"),
    (dict(sample_period_s=0.0), "sample_period_s"),
    (dict(sample_period_s=-0.001), "sample_period_s"),
    (dict(gyroscopic_feedforward=1), "gyroscopic_feedforward"),
])
def test_bad_parameters_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(gains.rate_loop(RDD2), **kwargs)


def test_bad_inputs_name_the_argument():
    with pytest.raises(ValueError, match="rate_measured"):
        rl.body_moment([0, 0, 0], [0, 0], J, KR)
    with pytest.raises(ValueError, match="moment_limit_n_m"):
        rl.limit_moment([0, 0, 0], [1.0, 1.0])
    with pytest.raises(ValueError, match="allocation"):
        RateControlAllocator(gains.rate_loop(RDD2), "E")
    with pytest.raises(ValueError, match="inertia_kg_m2"):
        RateLoopParameters.from_plant(dataclasses.replace(RDD2, inertia_kg_m2=[[0.02, 0.001, 0], [0.001, 0.02, 0],
                                                                               [0, 0, 0.04]]))
