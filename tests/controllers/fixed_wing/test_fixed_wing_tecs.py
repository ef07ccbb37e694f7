"""Tests of the fixed-wing total-energy control (cubs2.md §4.5) on the reference's gains.

Independent truths: hand-computed values of the §4.5 equations with the reference's numbers
(W = 0.063 kg * 9.81 m/s^2, trim thrust 0.12 N, full thrust 0.30 N, drag 0.07 N; thrust kp 0.05,
ki 0.004854, clamp 0.03 N; pitch kp 0.075, no integral, limit 12 deg; turn thrust gain 0.5). The
CUBS2 set (:data:`vehicles.cubs2.gains.TECS`) differs in those gains (issue 18), not in the law.
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from controllers.fixed_wing import tecs as te
from vehicles.cubs2 import gains

DT = 0.02
W = 0.063 * 9.81
REFERENCE = replace(gains.TECS, thrust_kp=0.05, thrust_ki=0.004854133294500267, thrust_integral_limit_n=0.03,
                    pitch_kp=0.075, pitch_ki=0.0, pitch_integral_limit_rad=0.0,
                    pitch_limit_rad=0.20943951023931953, turn_thrust_gain=0.5)


def test_tecs_first_tick_by_hand():
    p = REFERENCE
    r = te.tecs_step(p, te.initial_state(), 0.1, 2.0, 0.0, 0.0, 0.0)
    # a_b = clip(2, -0.07/0.063, 0.23/0.063) = 2; TE_c = 0.1 + 2/9.81 = 0.303874; T_ff = 0.12 + W TE_c = 0.307803.
    te_c = 0.1 + 2.0 / 9.81
    assert r.bounded_acceleration == 2.0
    assert r.energy_rate_error == pytest.approx(te_c)
    assert r.thrust_feedforward == pytest.approx(0.12 + W * te_c)
    assert r.commands.thrust == 0.30  # 0.3078 + 0.0309 * 0.3039 clipped at full thrust
    # ED: (0.1 - 2/9.81) - 0 = -0.103874 -> pitch = 0.075 * ED = -0.0077906 rad (B321: nose-up).
    assert r.energy_distribution_error == pytest.approx(0.1 - 2.0 / 9.81)
    assert r.commands.pitch == pytest.approx(0.075 * (0.1 - 2.0 / 9.81))
    assert r.commands.pitch_preview == pytest.approx(r.commands.pitch)
    # The first tick's tracking term (pre(thrust) = 0 against T_ff = 0.308) pins the integral at -0.03 N.
    i = W * 0.004854133294500267 * te_c * DT + 0.1 * (0.0 - (0.12 + W * te_c) - W * 0.05 * te_c)
    assert i < -0.03
    assert r.state.thrust.integral == -0.03
    assert r.state.applied_thrust == 0.30 and r.state.applied_pitch == r.commands.pitch


def test_tecs_acceleration_bounds_and_turn_compensation():
    p = REFERENCE
    lo = te.tecs_step(p, te.initial_state(), 0.0, -5.0, 0.0, 0.0, 0.0)
    assert lo.bounded_acceleration == pytest.approx(-0.07 / 0.063)
    hi = te.tecs_step(p, te.initial_state(), 0.0, 9.0, 0.0, 0.0, 0.0)
    assert hi.bounded_acceleration == pytest.approx(0.23 / 0.063)
    # 60 deg bank: n_ex = 1/0.5 - 1 = 1 -> T_ff = 0.12 + W * (0 + 0.5 * 1); 80 deg is capped at cos = 0.5 too.
    turn = te.tecs_step(p, te.initial_state(), 0.0, 0.0, 0.0, 0.0, math.pi / 3)
    assert turn.thrust_feedforward == pytest.approx(0.12 + 0.5 * W)
    assert te.tecs_step(p, te.initial_state(), 0.0, 0.0, 0.0, 0.0, 1.4).thrust_feedforward == pytest.approx(
        0.12 + 0.5 * W)


def test_tecs_steady_state_and_previews():
    p = REFERENCE
    state = te.TecsState(te.pid.PidState(0.01, 0.0, 0.0), te.pid.PidState(0.0, 0.0, 0.0), 0.0, 0.13)
    r = te.tecs_step(p, state, 0.0, 0.0, 0.0, 0.0, 0.0)  # zero errors: feedforward + integral
    assert r.commands.thrust == pytest.approx(0.12 + 0.01)
    assert r.commands.thrust_preview == pytest.approx(0.12)
    assert r.commands.pitch == 0.0
    # Tracking: I_next = I + 0 + 0.1 (applied_prev - T_ff - u) = 0.01 + 0.1 (0.13 - 0.12 - 0.01) = 0.01.
    assert r.state.thrust.integral == pytest.approx(0.01)


@pytest.mark.parametrize("make, field", [
    (lambda: replace(gains.TECS, sample_period_s=0.0), r"TecsParameters\.sample_period_s"),
    (lambda: replace(gains.TECS, tracking_time_s=-1.0), r"TecsParameters\.tracking_time_s"),
    (lambda: replace(gains.TECS, tracking_time_s=0.01), r"tracking_time_s"),
    (lambda: replace(gains.TECS, thrust_integral_limit_n=-0.1), r"TecsParameters\.thrust_integral_limit_n"),
    (lambda: replace(gains.TECS, pitch_limit_rad=-0.1), r"TecsParameters\.pitch_limit_rad"),
    (lambda: replace(gains.TECS, vehicle="cub"), r"TecsParameters\.vehicle must be a VehicleParameters, got str"),
    (lambda: replace(gains.VEHICLE, mass_kg=0.0), r"VehicleParameters\.mass_kg"),
    (lambda: replace(gains.VEHICLE, max_thrust_n=-1.0), r"VehicleParameters\.max_thrust_n"),
])
def test_bad_tecs_parameters_name_the_field(make, field):
    with pytest.raises(ValueError, match=field):
        make()


def test_records_carry_no_vehicle_defaults():
    with pytest.raises(TypeError):
        te.VehicleParameters()
    with pytest.raises(TypeError):
        te.TecsParameters(vehicle=gains.VEHICLE)
