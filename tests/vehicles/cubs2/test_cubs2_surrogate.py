"""Tests of vehicles.cubs2.surrogate: the OnboardStabilizerSurrogate fixture and the pitch-sign question.

What these tests verify: the surrogate law of cubs2.md §5 as written (hand-computed values), the
held Drake fixture around it, and the stick-to-nose sign of the boundary the outer loop assumes.
They do not, and cannot, qualify the real onboard stabilizer.

Independent truths: hand-computed values of the §5 equations (written out in the comments), the
§3 review facts (a +0.2 rad body-y rotation is B321 pitch +0.2 with up_body (-0.199, 0, 0.980);
level and motionless with stick pitch +0.5 above 3.6 m/s gives elevator < 0), the world-frame
geometry of the nose (body x in world, from truths.quat_to_matrix) and Drake's periodic schedule.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource
from truths import axis_angle_quaternion, quat_to_matrix

from geometry import rotations
from systems.simulation import make_simulator
from vehicles.cubs2 import params as cubs2
from vehicles.cubs2 import surrogate as sg
from vehicles.templates.fixed_wing import FixedWingPlant
from vehicles.templates.trim import trim_level_flight

P = sg.SurrogateParameters()
LEVEL_UP = (0.0, 0.0, 1.0)


def law(stick, airspeed=5.0, gyro=(0.0, 0.0, 0.0), up=LEVEL_UP, armed=1.0):
    return sg.surrogate_law(P, stick, armed, gyro, up, airspeed)


# --- the pitch sign (cubs2.md §3) ------------------------------------------------------------


def test_pitch_sign_positive_b321_pitch_is_nose_down():
    # A +0.2 rad rotation about body y (left): B321 pitch +0.2, the nose below the horizon.
    q = axis_angle_quaternion([0.0, 0.2, 0.0])
    R = quat_to_matrix(q)
    yaw, pitch, roll = rotations.matrix_to_euler(R, "B321")
    assert pitch == pytest.approx(0.2) and yaw == pytest.approx(0.0) and roll == pytest.approx(0.0)
    nose_world = R[:, 0]
    np.testing.assert_allclose(nose_world, [math.cos(0.2), 0.0, -math.sin(0.2)], atol=1e-15)  # (0.980, 0, -0.199)
    state = cubs2.initial_state()
    state[6:10] = q
    _, up, _ = sg.vehicle_signals(state)
    np.testing.assert_allclose(up, [-math.sin(0.2), 0.0, math.cos(0.2)], atol=1e-15)  # (-0.199, 0, 0.980)


def test_pitch_sign_positive_stick_commands_nose_down_elevator():
    # Level, motionless airframe, stick pitch +0.5 at 3.6 m/s and above (full authority): elevator < 0.
    for airspeed in (3.6, 4.5, 6.0):
        out = law((0.0, 0.5, 0.0, 0.0), airspeed=airspeed)
        assert out.pitch_setpoint == pytest.approx(0.225)  # B321 +0.225: nose down
        assert out.controls[1] < 0.0
    assert law((0.0, -0.5, 0.0, 0.0)).controls[1] > 0.0  # negative stick: nose-up elevator


def test_pitch_sign_in_simulation_positive_stick_moves_the_nose_down():
    """The deciding test: a positive pitch stick moves the nose DOWN (B321 pitch up) in the plant.

    From level trim at 5 m/s, three runs of 0.5 s through the held surrogate with the pitch stick at
    -0.3, 0 and +0.3 (trim throttle, other sticks 0). The nose elevation (world z of body x) after
    +0.3 is below the neutral run's, after -0.3 above it; the B321 pitch moves the other way.
    """
    plant = FixedWingPlant(cubs2.CUBS2)
    trim = trim_level_flight(plant, 5.0, altitude_m=3.0)
    result = {}
    for stick in (-0.3, 0.0, 0.3):
        builder = DiagramBuilder()
        plant = builder.AddSystem(FixedWingPlant(cubs2.CUBS2, trim.state))
        surrogate = builder.AddSystem(sg.OnboardStabilizerSurrogate())
        sticks = builder.AddSystem(ConstantVectorSource([0.0, stick, 0.0, trim.throttle]))
        builder.Connect(sticks.get_output_port(), surrogate.pilot_command_port)
        builder.Connect(plant.state_port, surrogate.vehicle_state_port)
        builder.Connect(surrogate.controls_port, plant.controls_port)
        diagram = builder.Build()
        sim = make_simulator(diagram)
        sim.AdvanceTo(0.5)
        x = plant.state_port.Eval(plant.GetMyContextFromRoot(sim.get_context()))
        q = x[6:10] / np.linalg.norm(x[6:10])
        R = quat_to_matrix(q)
        result[stick] = (R[2, 0], rotations.matrix_to_euler(R, "B321")[1])
    nose_z = {k: v[0] for k, v in result.items()}
    pitch = {k: v[1] for k, v in result.items()}
    assert nose_z[0.3] < nose_z[0.0] < nose_z[-0.3]
    assert pitch[0.3] > pitch[0.0] > pitch[-0.3]
    assert pitch[0.3] - pitch[0.0] > 0.05 and pitch[0.0] - pitch[-0.3] > 0.05  # a clear response, rad


# --- the law, by hand ------------------------------------------------------------------------


def test_tilt_rate_setpoint_by_hand():
    # Level, theta_eff = +0.1: e2 = -sin 0.1, q_up = 5 e2 = -0.49917 -> elevator 0.55 q = -0.2745 (spec: -0.275).
    p_sp, q_sp = sg.tilt_rate_setpoint(LEVEL_UP, 0.0, 0.1, 5.0, 5.0, 4.0, 2.5)
    assert p_sp == pytest.approx(0.0, abs=1e-15)
    assert q_sp == pytest.approx(-5.0 * math.sin(0.1))
    assert 0.55 * q_sp == pytest.approx(-0.27454, abs=1e-5)
    # Roll setpoint +0.45 from level: e1 = -sin 0.45, p_sp = 5 sin 0.45 = 2.1742 (within 4).
    p_sp, _ = sg.tilt_rate_setpoint(LEVEL_UP, 0.45, 0.0, 5.0, 5.0, 4.0, 2.5)
    assert p_sp == pytest.approx(5.0 * math.sin(0.45))
    # Limits: 5 cos(0.45) sin(0.9) = 3.53 stays below 4, 5 sin(0.45) = 2.17 below 2.5; gains of 20 saturate.
    p_sp, q_sp = sg.tilt_rate_setpoint(LEVEL_UP, 0.9, -0.45, 5.0, 5.0, 4.0, 2.5)
    assert p_sp == pytest.approx(5.0 * math.cos(0.45) * math.sin(0.9)) and q_sp == pytest.approx(5.0 * math.sin(0.45))
    assert sg.tilt_rate_setpoint(LEVEL_UP, 0.9, -0.45, 20.0, 20.0, 4.0, 2.5) == (4.0, 2.5)


def test_full_authority_values_by_hand():
    # V = 5: c_auth = 1, w_low = 0. Stick (0.5, 0.5, 0.5, 0.7), gyro (0, 0, 0.1), level.
    out = law((0.5, 0.5, 0.5, 0.7), gyro=(0.0, 0.0, 0.1))
    assert out.roll_setpoint == pytest.approx(0.45)
    assert out.pitch_setpoint == pytest.approx(0.225) and out.effective_pitch_setpoint == pytest.approx(0.225)
    ail, elev, rud, thr = out.controls
    p_sp = 5.0 * math.cos(0.225) * math.sin(0.45)  # e1 = -(cos theta sin phi) for level up_body
    assert ail == pytest.approx(0.45 * p_sp)
    q_sp = 5.0 * (-math.sin(0.225))
    assert elev == pytest.approx(0.55 * q_sp)
    assert rud == pytest.approx(0.40 * (0.5 - 0.1))
    assert thr == 0.7


def test_low_speed_fades_nose_down_stick_and_protects_nose_up():
    # V = 3.1: c_auth = 0.5 fades only the positive (nose-down) stick.
    assert law((0.0, 0.4, 0.0, 0.0), airspeed=3.1).pitch_setpoint == pytest.approx(0.45 * 0.5 * 0.4)
    assert law((0.0, -0.4, 0.0, 0.0), airspeed=3.1).pitch_setpoint == pytest.approx(-0.45 * 0.4)
    # V = 2.0: w_low = 1, theta_prot = -0.06 * 0.6 = -0.036 (nose up) overrides a neutral stick.
    out = law((0.0, 0.0, 0.0, 0.0), airspeed=2.0)
    assert out.pitch_setpoint == 0.0
    assert out.effective_pitch_setpoint == pytest.approx(-0.036)
    assert out.controls[1] == pytest.approx(0.55 * 5.0 * math.sin(0.036))  # nose-up elevator
    # V = 2.5: w_low = 0.5, theta_eff = 0 + 0.5 (min(0, -0.006) - 0) = -0.003.
    assert law((0.0, 0.0, 0.0, 0.0), airspeed=2.5).effective_pitch_setpoint == pytest.approx(-0.003)
    # A stronger nose-up stick than the protection is kept.
    assert law((0.0, -0.4, 0.0, 0.0), airspeed=2.0).effective_pitch_setpoint == pytest.approx(-0.18)


def test_armed_level_scales_everything_and_clips():
    assert law((0.5, 0.5, 0.5, 0.7), armed=0.0).controls == (0.0, 0.0, 0.0, 0.0)
    full = law((0.2, 0.0, 0.0, 0.6), armed=1.0)
    half = law((0.2, 0.0, 0.0, 0.6), armed=0.5)
    assert half.roll_setpoint == pytest.approx(0.5 * full.roll_setpoint)
    assert half.controls[3] == pytest.approx(0.3)
    assert law((0.0, 0.0, 0.0, 1.7), armed=3.0).controls[3] == 1.0  # armed and throttle clipped
    assert law((2.0, 0.0, 0.0, 0.0)).roll_setpoint == pytest.approx(0.9)  # the setpoint limit
    assert law((0.0, 0.0, 0.0, 0.0), gyro=(-10.0, 0.0, 0.0)).controls[0] == 1.0  # surface clip


def test_vehicle_signals_from_the_plant_state():
    state = cubs2.initial_state()
    state[3:6] = (3.0, 4.0, 0.0)
    state[10:13] = (0.1, -0.2, 0.3)
    gyro, up, airspeed = sg.vehicle_signals(state)
    assert gyro == (0.1, -0.2, 0.3)
    assert up == pytest.approx((0.0, 0.0, 1.0))
    assert airspeed == pytest.approx(5.0 + 1e-6, abs=1e-15)


# --- the Drake fixture -----------------------------------------------------------------------


def test_fixture_holds_the_law_every_5_ms_from_t0():
    system = sg.OnboardStabilizerSurrogate()
    ctx = system.CreateDefaultContext()
    state = cubs2.initial_state(position_world=(0.0, 0.0, 3.0))
    state[3] = 5.0
    system.pilot_command_port.FixValue(ctx, [0.1, 0.5, 0.0, 0.4])
    system.vehicle_state_port.FixValue(ctx, state)  # armed left unconnected: armed
    sim = Simulator(system, ctx)
    sim.Initialize()
    np.testing.assert_array_equal(system.controls_port.Eval(ctx), np.zeros(4))  # before the t = 0 sample
    sim.AdvanceTo(0.0)
    sim.AdvancePendingEvents()
    out = law((0.1, 0.5, 0.0, 0.4), airspeed=5.0 + 1e-6)
    np.testing.assert_allclose(system.controls_port.Eval(ctx), out.controls, atol=1e-15)
    np.testing.assert_allclose(system.attitude_command_port.Eval(ctx), [out.roll_setpoint, out.pitch_setpoint])
    # A new stick is picked up at the next 5 ms sample, not before.
    system.pilot_command_port.FixValue(ctx, [0.0, 0.0, 0.0, 0.9])
    sim.AdvanceTo(0.004)
    assert system.controls_port.Eval(ctx)[3] == pytest.approx(0.4)
    sim.AdvanceTo(0.005)
    sim.AdvancePendingEvents()
    assert system.controls_port.Eval(ctx)[3] == pytest.approx(0.9)
    system.armed_port.FixValue(ctx, [0.0])
    sim.AdvanceTo(0.010)
    sim.AdvancePendingEvents()
    np.testing.assert_array_equal(system.controls_port.Eval(ctx), np.zeros(4))


@pytest.mark.parametrize("kwargs, field", [
    (dict(protection_speed_high_m_s=2.6), "protection_speed_high_m_s"),
    (dict(protection_speed_low_m_s=4.0), "protection_speed_high_m_s"),
    (dict(protection_blend_speed_m_s=0.0), "protection_blend_speed_m_s"),
    (dict(max_roll_rate_rad_s=-1.0), "max_roll_rate_rad_s"),
    (dict(max_pitch_rate_rad_s=-1.0), "max_pitch_rate_rad_s"),
    (dict(rate_gains=(0.45, 0.55)), "rate_gains"),
    (dict(sample_period_s=0.0), "sample_period_s"),
])
def test_bad_parameters_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=rf"SurrogateParameters\.{field}"):
        sg.SurrogateParameters(**kwargs)
