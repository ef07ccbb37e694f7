"""Tests of controllers.pid: the sampled PID step, its anti-windup, its shapes and its LeafSystem.

Independent truths: hand-computed steps of the cubs2.md §4.5 step-6 recurrence (the numbers are
written out below), plain matrix algebra for the multi-channel form, the closed-form blend weight
1 - exp(-2 pi f Ts) and the Drake schedule (first sample at t = 0, one sample per period).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from controllers import pid

PARAMS = pid.PidParameters(kp=2.0, ki=1.0, kd=0.5, sample_period_s=0.1, integral_limit=0.5,
                           command_min=-1.0, command_max=1.0, tracking_time_s=0.5)


def test_defaults_are_the_reference_pid_parameters():
    p = pid.PidParameters()
    assert (p.kp, p.ki, p.kd) == (0.0, 0.0, 0.0)
    assert p.sample_period_s == 0.02 and p.integral_limit == 1.0
    assert (p.command_min, p.command_max) == (-1.0, 1.0)
    assert p.tracking_time_s == 0.1 and p.tracking_gain == pytest.approx(0.2)
    assert p.derivative_weight == 1.0  # cutoff 0: the raw difference quotient
    assert p.scalar and p.shape == (1, 1)


def test_one_step_by_hand():
    # e = 0.8; d = 0.8 / 0.1 = 8; u = 2*0.8 + 0 + 0.5*8 = 5.6 -> command 1, preview 1;
    # I = clip(0 + 1*0.8*0.1 + 0.2*(0 - 5.6), +-0.5) = clip(-1.04) = -0.5.
    r, s = pid.step(PARAMS, pid.initial_state(PARAMS), 1.0, 0.2, 0.0)
    assert r.error == pytest.approx(0.8)
    assert r.derivative == pytest.approx(8.0)
    assert r.unconstrained == pytest.approx(5.6)
    assert r.command == 1.0 and r.preview == 1.0
    assert s == pytest.approx((-0.5, 0.8, 8.0))
    # Second step, e = 0.5 and applied 1: d = (0.5 - 0.8)/0.1 = -3; u = 1 - 0.5 - 1.5 = -1;
    # preview = clip(1 - 1.5) = -0.5; I = clip(-0.5 + 0.05 + 0.2*(1 - (-1))) = -0.05.
    r, s = pid.step(PARAMS, s, 1.0, 0.5, 1.0)
    assert r.derivative == pytest.approx(-3.0)
    assert r.unconstrained == pytest.approx(-1.0)
    assert r.command == pytest.approx(-1.0)
    assert r.preview == pytest.approx(-0.5)
    assert s.integral == pytest.approx(-0.05)


def test_integral_clamp_and_tracking_are_the_anti_windup():
    # Clamp: without tracking (c_tr ~ 0) a constant error of 2 for 20 samples would integrate to
    # 20 * ki * e * Ts = 40; the clamp holds it at the limit 0.3.
    p_no_track = pid.PidParameters(kp=1.0, ki=10.0, sample_period_s=0.1, integral_limit=0.3, tracking_time_s=1e9)
    s = pid.initial_state(p_no_track)
    for _ in range(20):
        r, s = pid.step(p_no_track, s, 2.0, 0.0, 0.0)
    assert s.integral == pytest.approx(0.3)
    # Tracking (c_tr = 1): the integral is pulled to what was applied. e = 0.2, applied 0:
    # u = 0.2, I = 0 + 10 * 0.2 * 0.1 + 1 * (0 - 0.2) = 0; applied = the 0.2 asked for: I = 0 + 0.2 + 0 = 0.2.
    p = pid.PidParameters(kp=1.0, ki=10.0, sample_period_s=0.1, integral_limit=0.3, tracking_time_s=0.1)
    r, s = pid.step(p, pid.initial_state(p), 0.2, 0.0, 0.0)
    assert s.integral == pytest.approx(0.0)
    r, s = pid.step(p, s, 0.2, 0.0, 0.2)
    assert s.integral == pytest.approx(0.2)


def test_derivative_cutoff_blends_the_difference_quotient():
    p = pid.PidParameters(kd=1.0, sample_period_s=0.02, derivative_cutoff_hz=5.0)
    w = 1.0 - math.exp(-2.0 * math.pi * 5.0 * 0.02)
    assert p.derivative_weight == pytest.approx(w)
    r, s = pid.step(p, pid.initial_state(p), 0.1, 0.0, 0.0)
    assert r.derivative == pytest.approx(w * 0.1 / 0.02)
    r, _ = pid.step(p, s, 0.1, 0.0, 0.0)  # no new change: the filtered rate decays by (1 - w)
    assert r.derivative == pytest.approx((1.0 - w) * w * 0.1 / 0.02)


def test_matrix_gains_map_errors_to_commands():
    kp = np.array([[1.0, 2.0, 0.0], [0.0, 0.5, -1.0]])
    ki = np.array([[0.1, 0.0, 0.0], [0.0, 0.0, 0.2]])
    p = pid.PidParameters(kp=kp, ki=ki, kd=0.0, sample_period_s=0.1, integral_limit=[1.0, 0.01],
                          command_min=[-1.0, -0.5], command_max=[1.0, 0.5], tracking_time_s=1.0)
    assert not p.scalar and p.shape == (2, 3)
    assert p.kd.shape == (2, 3) and not p.kd.any()  # a scalar 0 next to non-square gains is the zero matrix
    e = np.array([0.3, 0.2, -0.4])
    r, s = pid.step(p, pid.initial_state(p), e, np.zeros(3), np.zeros(2))
    u = kp @ e
    np.testing.assert_allclose(r.unconstrained, u)
    np.testing.assert_allclose(r.command, np.clip(u, [-1.0, -0.5], [1.0, 0.5]))
    expected_i = np.clip(ki @ e * 0.1 + 0.1 * (0.0 - u), [-1.0, -0.01], [1.0, 0.01])
    np.testing.assert_allclose(s.integral, expected_i)
    np.testing.assert_allclose(s.previous_error, e)


def test_vector_gains_are_diagonal():
    p = pid.PidParameters(kp=[1.0, 2.0], ki=0.5)
    assert p.shape == (2, 2)
    np.testing.assert_array_equal(p.kp, np.diag([1.0, 2.0]))
    np.testing.assert_array_equal(p.ki, 0.5 * np.eye(2))
    r, _ = pid.step(p, pid.initial_state(p), [0.1, 0.1], [0.0, 0.0], [0.0, 0.0])
    np.testing.assert_allclose(r.command, [0.1, 0.2])


@pytest.mark.parametrize("kwargs, field", [
    (dict(kp=np.ones((2, 3)), ki=np.ones((3, 2))), "ki"),
    (dict(kp=np.ones((2, 2)), kd=[1.0, 2.0, 3.0]), "kd"),
    (dict(kp=np.ones((2, 3)), ki=0.5), "ki"),
    (dict(kp=np.ones((2, 2, 2))), "kp"),
    (dict(kp=np.ones((2, 2)), command_max=[1.0, 1.0, 1.0]), "command_max"),
    (dict(sample_period_s=0.0), "sample_period_s"),
    (dict(sample_period_s=-0.02), "sample_period_s"),
    (dict(tracking_time_s=0.0), "tracking_time_s"),
    (dict(sample_period_s=0.1, tracking_time_s=0.05), "tracking_time_s"),
    (dict(command_min=1.0, command_max=-1.0), "command_max"),
    (dict(kp=np.eye(2), command_min=[-1.0, 2.0], command_max=[1.0, 1.0]), "command_max"),
    (dict(integral_limit=-0.1), "integral_limit"),
    (dict(derivative_cutoff_hz=-1.0), "derivative_cutoff_hz"),
    (dict(kp=float("nan")), "kp"),
    (dict(ki="fast"), "ki"),
])
def test_bad_parameters_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=rf"PidParameters\.{field}"):
        pid.PidParameters(**kwargs)


def test_sampled_pid_system_matches_the_step_and_samples_at_zero():
    p = pid.PidParameters(kp=0.5, ki=2.0, kd=0.1, sample_period_s=0.05, integral_limit=0.2,
                          command_min=-0.3, command_max=0.3, tracking_time_s=0.1)
    system = pid.SampledPid(p)
    ctx = system.CreateDefaultContext()
    system.setpoint_port.FixValue(ctx, [1.0])
    system.measurement_port.FixValue(ctx, [0.4])
    sim = Simulator(system, ctx)
    sim.Initialize()
    assert system.command_port.Eval(ctx)[0] == 0.0  # before the first sample
    state, last, got, want = pid.initial_state(p), 0.0, [], []
    for k in range(6):
        sim.AdvanceTo(k * 0.05)
        sim.AdvancePendingEvents()
        got.append(system.command_port.Eval(ctx)[0])
        r, state = pid.step(p, state, 1.0, 0.4, last)
        last = r.command
        want.append(r.command)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
    assert got[0] != 0.0  # the t = 0 sample ran


def test_sampled_pid_uses_the_applied_input_when_connected():
    p = pid.PidParameters(kp=1.0, ki=0.0, sample_period_s=0.1, integral_limit=1.0, tracking_time_s=0.1)
    system = pid.SampledPid(p)
    ctx = system.CreateDefaultContext()
    system.setpoint_port.FixValue(ctx, [0.5])
    system.measurement_port.FixValue(ctx, [0.0])
    system.applied_port.FixValue(ctx, [0.0])  # e.g. a downstream switch holds the actuator at 0
    sim = Simulator(system, ctx)
    sim.Initialize()
    sim.AdvanceTo(0.1)
    sim.AdvancePendingEvents()
    # Tick 0: u = 0.5, I = 1 * (0 - 0.5) = -0.5; tick 1: u = 0.5 - 0.5 = 0.
    assert system.command_port.Eval(ctx)[0] == pytest.approx(0.0)


def test_sampled_pid_rejects_a_non_parameter_record():
    with pytest.raises(ValueError, match="PidParameters"):
        pid.SampledPid({"kp": 1.0})
