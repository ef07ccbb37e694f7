"""Tests of the fixed-wing attitude controller and stick mapping (cubs2.md §4.6) on the CUBS2 gains.

Independent truths: hand-computed values of the §4.6 equations, and the Mission's t = 0 heading
blip quoted by the spec (rollCommand 0.042 -> 0 rad, roll stick 0.053 -> 0).
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from controllers.fixed_wing import attitude as at
from vehicles.cubs2 import gains

DT = 0.02


def test_course_error_sign():
    # Flying East, the route wants North (+pi/2): a left turn; e_c < 0 gives a negative (left) bank.
    assert at.course_error(math.pi / 2, (5.0, 0.0, 0.0)) == pytest.approx(-math.pi / 2)
    a = gains.ATTITUDE
    cmd, _, _ = at.heading_step(a, at.attitude_initial_state(), -0.2)
    assert cmd < 0.0


def test_heading_derivative_kick_at_t0_by_hand():
    """The Mission's two-tick blip (cubs2.md §4.6): e_c(0) = 2.356 -> rollCommand 0.042 -> 0, roll stick 0.053 -> 0."""
    a = gains.ATTITUDE
    state = at.attitude_initial_state()
    e0 = 3.0 * math.pi / 4
    cmd, _, heading = at.heading_step(a, state, e0)
    assert cmd == pytest.approx(0.5235987755982988)  # 0.5 e + 0.5 e / 0.02 saturates
    roll = at.roll_step(a, 0.0, cmd, a.roll_limit_rad)
    assert roll == pytest.approx(2.0943951023931953 * DT)  # 0.041888
    stick = at.stick_command(a, gains.VEHICLE, roll, 0.0, 0.0, 0.0, 0.0)
    assert stick[0] == pytest.approx(0.053333, abs=1e-6)
    cmd, _, _ = at.heading_step(a, at.AttitudeState(heading, cmd, roll), 0.0)
    assert cmd == pytest.approx(-0.5235987755982988)  # the derivative kicks back
    assert at.roll_step(a, roll, cmd, a.roll_limit_rad) == pytest.approx(0.0, abs=1e-15)


def test_stick_mapping_by_hand_and_the_pitch_sign():
    a = gains.ATTITUDE
    v = gains.VEHICLE
    roll, pitch, yaw, throttle = at.stick_command(a, v, 0.2, 0.05, 0.01, 0.0, 0.12)
    assert roll == pytest.approx(0.2 / (math.pi / 4))
    assert pitch == pytest.approx(0.05 / (math.pi / 6) + 2.3 * 0.04)  # 0.09549 + 0.092
    assert yaw == 0.0 and throttle == pytest.approx(0.4)
    # Pitch sign (cubs2.md §3): a positive (B321, nose-down) pitch command gives a positive stick, which
    # the surrogate turns into nose-down elevator (tests/vehicles/test_cubs2_surrogate.py shows the nose drop).
    assert at.stick_command(a, v, 0.0, 0.1, 0.0, 0.0, 0.0)[1] > 0.0
    assert at.stick_command(a, v, 0.0, -0.1, 0.0, 0.0, 0.0)[1] < 0.0
    # Clips: the feedback term at +-1, the sticks at +-1, the throttle to [0, 1].
    assert at.pitch_feedback(a, 1.0, 0.0) == 1.0
    assert at.stick_command(a, v, 2.0, 1.0, 0.0, 3.0, 0.5) == (1.0, 1.0, 1.0, 1.0)



def test_rate_limit():
    assert at.rate_limit(1.0, 0.0, 0.1) == 0.1 and at.rate_limit(-1.0, 0.0, 0.1) == -0.1
    assert at.rate_limit(0.05, 0.0, 0.1) == 0.05


def test_records_carry_no_vehicle_defaults():
    with pytest.raises(TypeError):
        at.AttitudeParameters()


@pytest.mark.parametrize("change, field", [
    (dict(sample_period_s=0.0), "sample_period_s"),
    (dict(roll_limit_rad=-0.1), "roll_limit_rad"),
    (dict(heading_tracking_time_s=0.0), "heading_tracking_time_s"),
])
def test_bad_parameters_name_the_field(change, field):
    with pytest.raises(ValueError, match=rf"AttitudeParameters.*{field}"):
        replace(gains.ATTITUDE, **change)
