"""Tests of the fixed-wing mocap smoother (cubs2.md §4.3) on the CUBS2 settings.

Independent truths: hand-computed values of the §4.3 equations (blend weights, the rate-limited
first step, prediction only on a repeated packet) and the reference's own estimator test
(``Cubs2EstimatorTests``: a frozen mocap for 0.3 <= t < 0.6 s).
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from controllers.fixed_wing import mocap_smoother as ms
from vehicles.cubs2 import gains

DT = 0.02


def test_estimator_blend_weights():
    assert gains.ESTIMATOR.weights == pytest.approx((0.715390, 0.171796, 0.049023), abs=1e-6)


def test_estimator_first_step_from_zero_is_rate_limited():
    p = gains.ESTIMATOR
    a_f, a_v, a_a = p.weights
    m = ms.Measurement((1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (4.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    s = ms.estimator_step(p, ms.estimator_initial_state(), m)
    assert s.measurement_weight == 1.0
    # Innovation 1 m capped to 10 * 0.02 = 0.2 m, times alpha_f: 0.143 m (the spec's 0.143 m per tick).
    assert s.estimate.position_m == pytest.approx((a_f * 0.2, 0.0, 0.0))
    assert s.estimate.position_m[0] == pytest.approx(0.143078, abs=1e-6)
    # Attitude innovation 1 rad capped to 4 * 0.02 = 0.08 rad: 0.0572 rad.
    assert s.estimate.euler_rad[2] == pytest.approx(a_f * 0.08)
    assert s.estimate.velocity_m_s == pytest.approx((a_v * 4.0, 0.0, 0.0))
    assert s.estimate.speed == pytest.approx(a_v * 4.0)
    assert s.estimate.flight_path_angle == 0.0
    assert s.estimate.acceleration_m_s2 == pytest.approx(a_a * a_v * 4.0 / DT)
    assert s.previous == m


def test_estimator_repeated_packet_only_predicts():
    p = gains.ESTIMATOR
    m = ms.Measurement((1.0, 2.0, 3.0), (0.1, -0.1, 0.5), (4.0, 0.0, 1.0), (0.0, 0.0, 0.2))
    s = ms.estimator_step(p, ms.estimator_initial_state(), m)
    s2 = ms.estimator_step(p, s, m)
    assert s2.measurement_weight == 0.0
    e, e2 = s.estimate, s2.estimate
    assert e2.position_m == pytest.approx(tuple(e.position_m[i] + DT * e.velocity_m_s[i] for i in range(3)))
    assert e2.euler_rad == pytest.approx(tuple(e.euler_rad[i] + DT * e.euler_rate_rad_s[i] for i in range(3)))
    assert e2.velocity_m_s == e.velocity_m_s
    # The climb angle of the estimate: asin(v_z / |v|).
    assert e.flight_path_angle == pytest.approx(math.asin(e.velocity_m_s[2] / e.speed))


def test_estimator_reference_test_with_a_mocap_dropout():
    """cubs2.md §4.3 ``Tests/Cubs2EstimatorTests.mo``: cutoffs 25/25/5 Hz, a frozen mocap for 0.3 <= t < 0.6."""
    p = replace(gains.ESTIMATOR, filter_cutoff_hz=25.0, velocity_cutoff_hz=25.0, acceleration_cutoff_hz=5.0)
    s = ms.estimator_initial_state()
    checked = {"dropout": 0, "late": 0}
    for k in range(61):
        t = k * DT
        if 0.3 <= t + 1e-12 < 0.6:
            pos, eul = (1.2, 0.0, 3.0), (0.0, 0.0, 0.06)
        else:
            pos, eul = (4.0 * t, 0.0, 3.0), (0.0, 0.0, 0.2 * t)
        s = ms.estimator_step(p, s, ms.Measurement(pos, eul, (4.0, 0.0, 0.0), (0.0, 0.0, 0.2)))
        if 0.5 <= t + 1e-12 < 0.6:
            assert s.measurement_weight < 1e-6
            assert s.estimate.position_m[0] > 1.8  # the position keeps propagating
            assert s.estimate.euler_rad[2] > 0.08
            checked["dropout"] += 1
        if t >= 0.8 - 1e-12:
            assert abs(s.estimate.position_m[0] - 4.0 * t) < 0.25
            assert abs(s.estimate.euler_rad[2] - 0.2 * t) < 0.03
            checked["late"] += 1
    assert checked == {"dropout": 5, "late": 21}


def test_records_carry_no_vehicle_defaults():
    with pytest.raises(TypeError):
        ms.EstimatorParameters()


@pytest.mark.parametrize("change, field", [
    (dict(sample_period_s=-0.02), "sample_period_s"),
    (dict(freshness_distance_m=0.0), "freshness_distance_m"),
    (dict(velocity_cutoff_hz=-1.0), "velocity_cutoff_hz"),
])
def test_bad_parameters_name_the_field(change, field):
    with pytest.raises(ValueError, match=rf"EstimatorParameters\.{field}"):
        replace(gains.ESTIMATOR, **change)
