"""Tests of controllers.fixed_wing.path_following: bank command, bank trim, turn coordination.

Truths: the coordinated-turn bank ``atan(V^2 kappa / g)`` (left turn = negative B321 bank), the
sign of the correction read off the geometry, the linear error dynamics
``e'' + k e' + (k V / d) e = 0`` (its damping ratio gives the overshoot ``exp(-pi z / sqrt(1 - z^2))``)
checked by integrating the planar kinematics of a coordinated turn, and hand-computed trim steps.
"""

from __future__ import annotations

import math

import pytest

from controllers.fixed_wing import path_following as pf

G = 9.81
P = pf.PathFollowingParameters(course_gain_1_s=1.6, cross_track_distance_m=6.0, preview_time_s=0.3,
                               bank_trim_gain_1_s=2.0, bank_trim_limit_rad=0.35, turn_yaw_gain_s=2.0,
                               gravity_m_s2=G)


def test_on_the_path_the_bank_is_the_coordinated_turn():
    for kappa in (0.0, 0.1, -0.2):
        bank, chi_d = pf.bank_command(P, 0.7, 0.0, kappa, (4.5 * math.cos(0.7), 4.5 * math.sin(0.7)))
        assert bank == pytest.approx(-math.atan(4.5 ** 2 * kappa / G), abs=1e-12)  # left turn: negative bank
        assert chi_d == pytest.approx(0.7)


def test_left_of_a_straight_path_it_banks_right_toward_it():
    bank, chi_d = pf.bank_command(P, 0.0, 2.0, 0.0, (4.5, 0.0))
    assert chi_d == pytest.approx(-math.atan(2.0 / 6.0))
    assert bank == pytest.approx(math.atan(1.6 * 4.5 * math.atan(2.0 / 6.0) / G))  # positive: right wing down
    assert pf.desired_course(P, 0.0, 6.0) == pytest.approx(-math.pi / 4)  # 45 deg at |e| = d_ct


def test_closed_loop_error_dynamics_match_the_linear_design():
    """Planar kinematics (course rate = g tan(phi) / V, bank achieved at once) from 1 m off a straight path."""
    v, dt = 4.5, 0.001
    x, y, chi = 0.0, 1.0, 0.0
    e_hist = []
    for _ in range(int(12.0 / dt)):
        bank, _ = pf.bank_command(P, 0.0, y, 0.0, (v * math.cos(chi), v * math.sin(chi)))
        chi += dt * (-G * math.tan(bank) / v)
        x += dt * v * math.cos(chi)
        y += dt * v * math.sin(chi)
        e_hist.append(y)
    wn = math.sqrt(P.course_gain_1_s * v / P.cross_track_distance_m)
    zeta = P.course_gain_1_s / (2.0 * wn)
    overshoot = math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta))
    # the undershoot below the path after the initial 1 m: the linear prediction (measured 0.0343 m
    # against 0.0348 m: the small-angle approximation)
    assert -min(e_hist) == pytest.approx(overshoot, rel=0.05)
    assert abs(e_hist[-1]) < 0.01


def test_bank_trim_integrates_clamps_and_freezes():
    t = pf.bank_trim_step(P, 0.0, -0.5, -0.3, 0.02, False)
    assert t == pytest.approx(2.0 * 0.02 * (-0.2))
    assert pf.bank_trim_step(P, 0.34, 0.5, 0.0, 0.02, False) == pytest.approx(0.35)  # clamped
    assert pf.bank_trim_step(P, 0.1, 0.5, 0.0, 0.02, True) == 0.1  # frozen while saturated


def test_turn_yaw_stick_follows_the_coordinated_yaw_rate():
    # Left bank (negative B321 roll) turns left: positive (ENU) yaw rate g sin|phi| / V.
    assert pf.turn_yaw_stick(P, -0.2, 5.0) == pytest.approx(2.0 * G * math.sin(0.2) / 5.0)
    assert pf.turn_yaw_stick(P, 0.2, 5.0) == pytest.approx(-2.0 * G * math.sin(0.2) / 5.0)
    assert pf.turn_yaw_stick(P, -0.5, 4.5) == 1.0  # clipped to the stick's travel


@pytest.mark.parametrize("field", ["course_gain_1_s", "cross_track_distance_m", "gravity_m_s2"])
def test_bad_parameters_name_the_field(field):
    values = dict(course_gain_1_s=1.0, cross_track_distance_m=5.0, preview_time_s=0.2, bank_trim_gain_1_s=1.0,
                  bank_trim_limit_rad=0.3, turn_yaw_gain_s=1.0, gravity_m_s2=9.81)
    values[field] = 0.0
    with pytest.raises(ValueError, match=rf"PathFollowingParameters\.{field}"):
        pf.PathFollowingParameters(**values)
