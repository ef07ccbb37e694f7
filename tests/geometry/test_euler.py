"""Tests of geometry.euler: the 24 Euler conventions and the B321 helpers.

Independent truths (tests/truths.py): elementary rotations, the Hamilton
quaternion-to-matrix formula, Rodrigues' formula, finite differences.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings, strategies as st
from truths import Rx, Ry, Rz, autodiff_value_and_jacobian, central_difference, quat_to_matrix, rodrigues

from geometry import euler, quaternion

PI = math.pi
REFERENCE_ANGLES = (0.31, 0.67, -0.42)  # Tests/LieGroupTests/allEulerSequencesPass.mo
PROPER = {"121", "131", "212", "232", "313", "323"}
TAIT_BRYAN = {"123", "132", "213", "231", "312", "321"}


# --- independent truths -------------------------------------------------------------------


ELEMENTARY = {"1": Rx, "2": Ry, "3": Rz}


unit = st.floats(-1.0, 1.0, allow_nan=False)
quaternions = st.tuples(unit, unit, unit, unit).filter(lambda q: sum(c * c for c in q) > 0.01)


def random_rotation(q):
    q = np.asarray(q) / np.linalg.norm(q)
    return quat_to_matrix(q)


def assert_in_principal_range(angles, sequence):
    a1, a2, a3 = angles
    assert -PI <= a1 <= PI and -PI <= a3 <= PI
    if sequence[1:] in PROPER:
        assert 0.0 <= a2 <= PI
    else:
        assert -PI / 2 <= a2 <= PI / 2


# --- names ------------------------------------------------------------------------------


def test_sequences_lists_all_24_conventions():
    assert len(euler.SEQUENCES) == 24 == len(set(euler.SEQUENCES))
    assert {s[1:] for s in euler.SEQUENCES} == PROPER | TAIT_BRYAN
    assert {s[0] for s in euler.SEQUENCES} == {"B", "S"}
    assert euler.parse_sequence("B321") == ((2, 1, 0), True)
    assert euler.parse_sequence("S123") == ((0, 1, 2), False)


def test_elementary_matches_written_out_matrices():
    for axis, truth in ((1, Rx), (2, Ry), (3, Rz)):
        np.testing.assert_allclose(euler.elementary(axis, 0.7), truth(0.7), atol=1e-15)
    np.testing.assert_allclose(euler.elementary("z", 0.7), Rz(0.7), atol=1e-15)
    # active: Rz(pi/2) takes x to y
    np.testing.assert_allclose(euler.elementary(3, PI / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15)


# --- to_matrix against independent products ----------------------------------------------


def test_to_matrix_named_examples():
    a1, a2, a3 = REFERENCE_ANGLES
    cases = {
        "B321": Rz(a1) @ Ry(a2) @ Rx(a3),
        "S123": Rz(a3) @ Ry(a2) @ Rx(a1),
        "B232": Ry(a1) @ Rz(a2) @ Ry(a3),
        "S131": Rx(a3) @ Rz(a2) @ Rx(a1),
        "B313": Rz(a1) @ Rx(a2) @ Rz(a3),
        "S312": Ry(a3) @ Rx(a2) @ Rz(a1),
    }
    for name, truth in cases.items():
        np.testing.assert_allclose(euler.to_matrix(REFERENCE_ANGLES, name), truth, atol=1e-14, err_msg=name)


@pytest.mark.parametrize("sequence", euler.SEQUENCES)
def test_to_matrix_is_product_of_elementary_rotations(sequence):
    a = REFERENCE_ANGLES
    E = [ELEMENTARY[d](x) for d, x in zip(sequence[1:], a)]
    truth = E[0] @ E[1] @ E[2] if sequence[0] == "B" else E[2] @ E[1] @ E[0]
    np.testing.assert_allclose(euler.to_matrix(a, sequence), truth, atol=1e-14)


@pytest.mark.parametrize("digits", sorted(PROPER | TAIT_BRYAN))
def test_intrinsic_abc_equals_extrinsic_cba(digits):
    al, be, ga = REFERENCE_ANGLES
    np.testing.assert_allclose(
        euler.to_matrix([al, be, ga], "B" + digits),
        euler.to_matrix([ga, be, al], "S" + digits[::-1]),
        atol=1e-14,
    )


# --- from_matrix ------------------------------------------------------------------------


@pytest.mark.parametrize("sequence", euler.SEQUENCES)
def test_reference_matrix_round_trip_and_ranges(sequence):
    R = euler.to_matrix(REFERENCE_ANGLES, sequence)
    angles = euler.from_matrix(R, sequence)
    assert np.max(np.abs(euler.to_matrix(angles, sequence) - R)) < 1e-9
    assert_in_principal_range(angles, sequence)
    # The reference angles lie inside every principal range, so they come back exactly;
    # the reference itself returned (-2.8316, -0.67, 2.7216) for the odd-parity proper ones.
    np.testing.assert_allclose(angles, REFERENCE_ANGLES, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(q=quaternions, sequence=st.sampled_from(euler.SEQUENCES))
@example(q=(0.0, 1.0, 1e-10, 1.0), sequence="B321")  # pitch 1e-10 from -pi/2: Shoemake's third angle erred 4e-6
def test_random_rotation_round_trip(q, sequence):
    R = random_rotation(q)
    angles = euler.from_matrix(R, sequence)
    assert np.all(np.isfinite(angles))
    assert_in_principal_range(angles, sequence)
    assert np.max(np.abs(euler.to_matrix(angles, sequence) - R)) < 1e-9


@settings(max_examples=60, deadline=None)
@given(
    sequence=st.sampled_from(euler.SEQUENCES),
    a1=st.floats(-PI + 1e-3, PI - 1e-3),
    u=st.floats(1e-3, 1 - 1e-3),
    a3=st.floats(-PI + 1e-3, PI - 1e-3),
)
def test_angles_inside_principal_ranges_round_trip(sequence, a1, u, a3):
    a2 = u * PI if sequence[1:] in PROPER else (u - 0.5) * PI
    angles = euler.from_matrix(euler.to_matrix([a1, a2, a3], sequence), sequence)
    np.testing.assert_allclose(angles, [a1, a2, a3], atol=1e-9)


def singular_middles(sequence):
    return (0.0, PI) if sequence[1:] in PROPER else (PI / 2, -PI / 2)


@pytest.mark.parametrize("sequence", euler.SEQUENCES)
@pytest.mark.parametrize("offset", [0.0, 1e-13])
def test_gimbal_lock(sequence, offset):
    for middle in singular_middles(sequence):
        given_angles = [0.4, middle + offset, -0.7]
        R = euler.to_matrix(given_angles, sequence)
        angles = euler.from_matrix(R, sequence)
        assert np.all(np.isfinite(angles))
        zeroed = 0 if sequence[0] == "B" else 2  # the leftmost factor of the product
        assert angles[zeroed] == 0.0
        assert_in_principal_range(angles, sequence)
        assert np.max(np.abs(euler.to_matrix(angles, sequence) - R)) < 1e-9
        assert not euler.in_nonsingular_chart(given_angles, sequence)
        assert not euler.in_nonsingular_chart(angles, sequence)


def test_in_nonsingular_chart():
    assert euler.in_nonsingular_chart(REFERENCE_ANGLES, "B321")
    assert euler.in_nonsingular_chart(REFERENCE_ANGLES, "B313")
    assert not euler.in_nonsingular_chart([0.1, PI / 2 - 1e-7, 0.2], "B321")
    assert euler.in_nonsingular_chart([0.1, PI / 2 - 1e-5, 0.2], "B321")
    assert not euler.in_nonsingular_chart([0.1, 1e-7, 0.2], "S232")
    assert euler.in_nonsingular_chart([0.1, PI / 2, 0.2], "S232")
    assert euler.in_nonsingular_chart([0.1, 0.5, 0.2], "B321", margin=0.8)
    assert not euler.in_nonsingular_chart([0.1, 0.7, 0.2], "B321", margin=0.8)


# --- B321 helpers -----------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(st.tuples(st.floats(-4, 4), st.floats(-4, 4), st.floats(-4, 4)))
def test_b321_to_quaternion_matches_matrix(angles):
    q = euler.b321_to_quaternion(angles)
    assert abs(np.dot(q, q) - 1.0) < 1e-12
    assert q[0] >= 0.0
    np.testing.assert_allclose(quat_to_matrix(q), euler.to_matrix(angles, "B321"), atol=1e-12)


def test_b321_quaternion_round_trip_reference():
    # Tests/LieGroupsTests.mo: from_Quat(to_Quat{0.4, -0.3, 0.2}) reproduces the angles.
    a = [0.4, -0.3, 0.2]
    back = euler.from_matrix(quat_to_matrix(euler.b321_to_quaternion(a)), "B321")
    np.testing.assert_allclose(back, a, atol=5e-8)


def test_b321_rates_matrix_at_zero():
    np.testing.assert_array_equal(euler.b321_rates_matrix([0.0, 0.0, 0.0]), [[0, 0, 1], [0, 1, 0], [1, 0, 0]])


@pytest.mark.parametrize("angles", [(0.3, -0.2, 0.4), (-2.0, 1.2, 2.5), (1.0, -1.4, -0.3)])
def test_b321_rates_matrix_against_central_differences(angles):
    omega = np.array([0.3, -0.5, 0.7])  # body frame [rad/s]
    R0 = euler.to_matrix(angles, "B321")
    h = 1e-5

    def angles_at(t):
        return euler.from_matrix(R0 @ rodrigues(omega * t), "B321")

    rates = (angles_at(h) - angles_at(-h)) / (2 * h)
    np.testing.assert_allclose(euler.b321_rates_matrix(angles) @ omega, rates, atol=1e-8)


def test_b321_rates_matrix_rejects_gimbal_lock():
    with pytest.raises(ValueError, match="pitch = 1.57"):
        euler.b321_rates_matrix([0.1, PI / 2, 0.2])
    with pytest.raises(ValueError, match="pitch"):
        euler.b321_rates_matrix([0.1, -PI / 2 + 1e-10, 0.2])
    assert np.all(np.isfinite(euler.b321_rates_matrix([0.1, PI / 2 - 1e-6, 0.2])))


# --- AutoDiffXd -------------------------------------------------------------------------


@pytest.mark.parametrize("sequence", ["B321", "S123", "B232", "S131", "B131"])
def test_to_matrix_autodiff(sequence):
    f = lambda a: euler.to_matrix(a, sequence)  # noqa: E731
    value, J = autodiff_value_and_jacobian(f, REFERENCE_ANGLES)
    np.testing.assert_allclose(value, f(np.array(REFERENCE_ANGLES)).reshape(-1), atol=1e-15)
    np.testing.assert_allclose(J, central_difference(f, REFERENCE_ANGLES), atol=1e-7)


@pytest.mark.parametrize("sequence", ["B321", "S123", "B232", "S131", "B131"])
def test_from_matrix_autodiff(sequence):
    R = euler.to_matrix(REFERENCE_ANGLES, sequence).reshape(-1)
    f = lambda r: euler.from_matrix(np.reshape(r, (3, 3)), sequence)  # noqa: E731
    value, J = autodiff_value_and_jacobian(f, R)
    np.testing.assert_allclose(value, REFERENCE_ANGLES, atol=1e-12)
    np.testing.assert_allclose(J, central_difference(f, R), atol=1e-7)


def test_from_matrix_autodiff_finite_at_gimbal_lock():
    R = euler.to_matrix([0.4, PI / 2, -0.7], "B321").reshape(-1)
    value, J = autodiff_value_and_jacobian(lambda r: euler.from_matrix(np.reshape(r, (3, 3)), "B321"), R)
    assert value[0] == 0.0
    assert np.all(np.isfinite(J))


def test_b321_helpers_autodiff():
    a = [0.3, -0.2, 0.4]
    for f in (euler.b321_to_quaternion, euler.b321_rates_matrix):
        value, J = autodiff_value_and_jacobian(f, a)
        np.testing.assert_allclose(value, f(np.array(a)).reshape(-1), atol=1e-15)
        np.testing.assert_allclose(J, central_difference(f, a), atol=1e-7)


# --- bad input --------------------------------------------------------------------------


def test_bad_input():
    with pytest.raises(ValueError, match=r"sequence must be one of B121, .*, got 'B322'"):
        euler.to_matrix(REFERENCE_ANGLES, "B322")
    with pytest.raises(ValueError, match="sequence.*'b321'"):
        euler.from_matrix(np.eye(3), "b321")
    with pytest.raises(ValueError, match="sequence.*321"):
        euler.from_matrix(np.eye(3), 321)
    with pytest.raises(ValueError, match="sequence"):
        euler.in_nonsingular_chart(REFERENCE_ANGLES, "X123")
    with pytest.raises(ValueError, match=r"angles must have shape \(3,\)"):
        euler.to_matrix([0.1, 0.2], "B321")
    with pytest.raises(ValueError, match="angles must be real"):
        euler.to_matrix(["a", "b", "c"], "B321")
    with pytest.raises(ValueError, match=r"R must have shape \(3, 3\)"):
        euler.from_matrix(np.eye(4), "B321")
    with pytest.raises(ValueError, match="angles"):
        euler.b321_to_quaternion([0.1, 0.2, 0.3, 0.4])
    with pytest.raises(ValueError, match="angles"):
        euler.b321_rates_matrix(np.zeros((3, 1)))
    with pytest.raises(ValueError, match="axis"):
        euler.elementary(4, 0.1)
    with pytest.raises(ValueError, match="angle must be a scalar"):
        euler.elementary(1, [0.1, 0.2])
    with pytest.raises(ValueError, match="margin"):
        euler.in_nonsingular_chart(REFERENCE_ANGLES, "B321", margin=1.0)


@pytest.mark.parametrize("sequence", euler.SEQUENCES)
@pytest.mark.parametrize("distance", [1e-3, 1e-6, 1e-9, 1e-10, 1e-11])
def test_rotations_near_gimbal_lock_round_trip_to_rounding(sequence, distance):
    """Just outside the gimbal-lock tolerance the first and third angles each rest on entries of size ``distance``.
    Built from a quaternion (as a navigation record's matrix is), those entries carry rounding of 1e-16 absolute;
    the matrix the angles rebuild must still be the given one to rounding (Shoemake's third angle erred by about
    1e-16 / distance: 5e-5 at 1e-11)."""
    rng = np.random.default_rng(int(distance ** -0.25))
    proper = sequence[1:] in PROPER
    for _ in range(20):
        a1, a3 = rng.uniform(-PI, PI, 2)
        side = rng.choice([-1.0, 1.0])
        a2 = (rng.choice([0.0, PI]) + side * distance) if proper else side * (PI / 2 - distance)
        R = quat_to_matrix(quaternion.from_matrix(euler.to_matrix([a1, a2, a3], sequence)))
        angles = euler.from_matrix(R, sequence)
        assert_in_principal_range(angles, sequence)
        assert np.max(np.abs(euler.to_matrix(angles, sequence) - R)) < 1e-14
