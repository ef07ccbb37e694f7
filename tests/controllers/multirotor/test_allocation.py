"""Tests of controllers.multirotor.allocation.

Independent truths, written out here from rdd2.md §2 rather than taken from the code: the
RDD2 effectiveness matrix (columns [1, y_i, -x_i, k_i] for FR (+d, -d), RR (-d, -d), RL
(-d, +d), FL (+d, +d), d = 0.25/sqrt 2, k = 0.016), its closed-form inverse
E^T diag(1/4, 1/(4 d^2), 1/(4 d^2), 1/(4 k^2)) with the spec's numbers 1/(4d) = 1.4142 and
1/(4k) = 15.625, the hover command sqrt(m g / (4 Ct)) / omega_max, and the saturation rule
u_i = clip(sqrt(max(0, f_i) / Ct) / omega_max, 0, 1) evaluated rotor by rotor in plain numpy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from truths import autodiff_value_and_jacobian, central_difference

from controllers.multirotor import allocation as al
from controllers.multirotor.allocation import RotorAllocation
from vehicles.rdd2 import gains
from vehicles.rdd2.params import RDD2

D, K = 0.25 / math.sqrt(2.0), 0.016
CT, W_MAX, M, G = 8.54858e-6, 1100.0, 2.0, 9.80665
E_SPEC = np.array([
    [1.0, 1.0, 1.0, 1.0],
    [-D, -D, +D, +D],
    [-D, +D, +D, -D],
    [-K, +K, -K, +K],
])
POSITIONS = np.array([(D, -D, 0.0), (-D, -D, 0.0), (-D, D, 0.0), (D, D, 0.0)])
YAW = np.array([-K, K, -K, K])


def rule(T, Mxyz, lo=0.0, hi=1.0):
    """The spec's rotorCommands, written out rotor by rotor."""
    f = np.linalg.solve(E_SPEC, np.concatenate([[T], Mxyz]))
    return np.array([min(max(math.sqrt(max(0.0, fi) / CT) / W_MAX, lo), hi) for fi in f])


def test_rdd2_effectiveness_is_the_spec_matrix():
    np.testing.assert_array_equal(al.effectiveness_matrix(POSITIONS, YAW), E_SPEC)
    np.testing.assert_allclose(gains.allocation(RDD2).effectiveness, E_SPEC, rtol=0, atol=1e-16)


def test_inverse_is_exact_and_has_the_closed_form():
    W = gains.allocation(RDD2).inverse
    np.testing.assert_allclose(E_SPEC @ W, np.eye(4), rtol=0, atol=1e-15)
    np.testing.assert_allclose(W @ E_SPEC, np.eye(4), rtol=0, atol=1e-15)
    closed = E_SPEC.T @ np.diag([1 / 4, 1 / (4 * D * D), 1 / (4 * D * D), 1 / (4 * K * K)])
    np.testing.assert_allclose(W, closed, rtol=1e-15, atol=1e-13)
    # the numbers the spec quotes
    np.testing.assert_allclose(np.abs(W[:, 1:3]), 1.4142, atol=1e-4)
    np.testing.assert_allclose(np.abs(W[:, 3]), 15.625, rtol=1e-14)


def test_hover_command_and_wrench_round_trip():
    a = gains.allocation(RDD2)
    u = a.commands(M * G, [0.0, 0.0, 0.0])
    np.testing.assert_allclose(u, math.sqrt(M * G / (4 * CT)) / W_MAX, rtol=1e-15)
    np.testing.assert_allclose(u, RDD2.hover_command, rtol=1e-15)
    rng = np.random.default_rng(3)
    for _ in range(20):
        T = rng.uniform(10.0, 30.0)
        Mxyz = rng.uniform(-1, 1, 3) * [0.5, 0.5, 0.05]
        u = np.array(a.commands(T, Mxyz))
        assert np.all((u > 0) & (u < 1))
        f = CT * (u * W_MAX) ** 2
        np.testing.assert_allclose(E_SPEC @ f, np.concatenate([[T], Mxyz]), rtol=1e-12, atol=1e-12)


def test_fast_path_matches_the_rule_and_the_numpy_function_saturated_or_not():
    a = gains.allocation(RDD2)
    rng = np.random.default_rng(4)
    for _ in range(200):
        T = rng.uniform(-5.0, 60.0)
        Mxyz = rng.uniform(-1, 1, 3) * [3.0, 3.0, 0.4]
        want = rule(T, Mxyz)
        np.testing.assert_allclose(a.commands(T, Mxyz), want, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(al.rotor_commands(T, Mxyz, a.inverse, CT, W_MAX), want, rtol=1e-14, atol=1e-15)


def test_saturation_negative_thrust_is_zero_speed_and_excess_is_one():
    a = gains.allocation(RDD2)
    # A large positive roll moment asks the right-side rotors (1, 2) for negative thrust.
    T, Mxyz = 10.0, [2.5, 0.0, 0.0]
    f = a.thrusts(T, Mxyz)
    assert f[0] < 0 and f[1] < 0 and f[2] > 0 and f[3] > 0
    u = a.commands(T, Mxyz)
    assert u[0] == 0.0 and u[1] == 0.0
    np.testing.assert_allclose(u[2:], [math.sqrt(fi / CT) / W_MAX for fi in f[2:]], rtol=1e-15)
    # No rescaling or priority: the other rotors keep their own demand, so the delivered roll moment
    # (and thrust) differ from the demand.
    delivered = E_SPEC @ (CT * (np.array(u) * W_MAX) ** 2)
    assert delivered[0] > T and delivered[1] > 0
    # Excess collective: every rotor at 1, nothing above.
    np.testing.assert_array_equal(a.commands(100.0, [0.0, 0.0, 0.0]), [1.0, 1.0, 1.0, 1.0])
    np.testing.assert_array_equal(a.commands(-1.0, [0.0, 0.0, 0.0]), [0.0, 0.0, 0.0, 0.0])
    # Exactly at the maximum thrust: command 1 (unclipped).
    full = 4 * CT * W_MAX**2
    np.testing.assert_allclose(a.commands(full, [0.0, 0.0, 0.0]), 1.0, rtol=1e-15)


def test_custom_command_range_clips_both_ends():
    a = RotorAllocation(POSITIONS, YAW, CT, W_MAX, command_range=(0.1, 0.9))
    np.testing.assert_array_equal(a.commands(0.0, [0.0, 0.0, 0.0]), [0.1] * 4)
    np.testing.assert_array_equal(a.commands(100.0, [0.0, 0.0, 0.0]), [0.9] * 4)
    np.testing.assert_allclose(a.commands(M * G, [0.0, 0.0, 0.0]), rule(M * G, [0, 0, 0], 0.1, 0.9), rtol=1e-15)


def test_from_plant_per_rotor_constants_and_hexarotor_right_inverse():
    a = RotorAllocation.from_plant(RDD2)
    np.testing.assert_array_equal(a.effectiveness, gains.allocation(RDD2).effectiveness)
    assert a.rotor_count == 4
    ang = np.radians(np.arange(6) * 60.0 + 30.0)
    hexa = np.column_stack([0.3 * np.cos(ang), 0.3 * np.sin(ang), np.zeros(6)])
    h = RotorAllocation(hexa, 0.02 * np.array([1, -1, 1, -1, 1, -1]), np.full(6, CT), W_MAX)
    np.testing.assert_allclose(h.effectiveness @ h.inverse, np.eye(4), atol=1e-14)
    np.testing.assert_allclose(h.inverse, np.linalg.pinv(h.effectiveness), atol=1e-12)


def test_commands_differentiate_through_autodiff():
    a = gains.allocation(RDD2)
    x0 = np.array([19.6, 0.05, -0.03, 0.004])

    def f(x):
        return np.array(a.commands(x[0], list(x[1:])))

    value, J = autodiff_value_and_jacobian(f, x0)
    np.testing.assert_allclose(value, f(x0), rtol=1e-15)
    np.testing.assert_allclose(J, central_difference(f, x0, 1e-6), rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("kwargs, field", [
    (dict(rotor_yaw_ratios_m=YAW[:3]), "rotor_yaw_ratios_m"),
    (dict(rotor_positions_m=POSITIONS[:, :2]), "rotor_positions_m"),
    (dict(thrust_coefficient_n_s2_rad2=0.0), "thrust_coefficient_n_s2_rad2"),
    (dict(max_rotor_speed_rad_s=[1100, 1100, -1, 1100]), "max_rotor_speed_rad_s"),
    (dict(command_range=(1.0, 0.0)), "command_range"),
    (dict(command_range=(-0.1, 1.0)), "command_range"),
    (dict(command_range=0.5), "command_range"),
])
def test_bad_input_names_the_field(kwargs, field):
    args = dict(rotor_positions_m=POSITIONS, rotor_yaw_ratios_m=YAW, thrust_coefficient_n_s2_rad2=CT,
                max_rotor_speed_rad_s=W_MAX)
    args.update(kwargs)
    with pytest.raises(ValueError, match=field):
        RotorAllocation(**args)


def test_no_authority_is_refused():
    line = np.array([(x, 0.0, 0.0) for x in (-0.3, -0.1, 0.1, 0.3)])  # no roll authority
    with pytest.raises(ValueError, match="authority"):
        RotorAllocation(line, YAW, CT, W_MAX)
    with pytest.raises(ValueError, match="command_range"):
        al.rotor_commands(1.0, [0, 0, 0], gains.allocation(RDD2).inverse, CT, W_MAX, command_range=(0.5, 0.5))
    with pytest.raises(ValueError, match="moment_n_m"):
        al.rotor_thrusts(1.0, [0, 0], gains.allocation(RDD2).inverse)
