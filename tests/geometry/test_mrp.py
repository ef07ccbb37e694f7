"""Tests of geometry.mrp (modified Rodrigues parameters, r = tan(theta/4) axis).

Independent truths: axis-angle quaternions, the Hamilton product, the
quaternion-to-matrix formula, Rodrigues' formula and finite differences come from
tests/truths.py; the MRP formulas and the reference's product formula are written
out here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from truths import (
    autodiff_value_and_jacobian,
    axis_angle_quaternion,
    central_difference,
    hamilton,
    quat_to_matrix,
    rodrigues,
)

from geometry import mrp

PI = math.pi
TANGENT = np.array([0.1, 0.2, 0.3])  # Tests/LieGroupTests/SO3.mo
LEGACY_V = np.array([0.12, -0.08, 0.05])  # Tests/LieGroupsTests.mo


# --- independent truths -------------------------------------------------------------------


def axis_angle_mrp(v):
    """tan(theta/4) axis for a rotation vector with |v| < 2 pi (may be non-principal)."""
    t = float(np.linalg.norm(v))
    return np.zeros(3) if t == 0.0 else math.tan(t / 4) * np.asarray(v) / t


def quaternion_to_principal_mrp(q):
    q = q if q[0] >= 0 else -q
    return q[1:] / (1 + q[0])


def reference_product(a, b):
    """The reference's Mrp.product: floored denominator, then the shadow switch."""
    a, b = np.asarray(a), np.asarray(b)
    na, nb = a @ a, b @ b
    d = 1 + na * nb - 2 * a @ b
    if abs(d) < 1e-10:
        d = 1e-10
    r = ((1 - na) * b + (1 - nb) * a + 2 * np.cross(a, b)) / d
    return -r / (r @ r) if r @ r > 1 else r


def vectors(bound):
    c = st.floats(-bound, bound, allow_nan=False)
    return st.tuples(c, c, c).map(np.array)


rotation_vectors = vectors(1.8).filter(lambda v: np.linalg.norm(v) < PI - 1e-3)
mrps = vectors(3.0)  # principal and shadow ones


def assert_principal(r):
    assert np.all(np.isfinite(r))
    assert r @ r <= 1.0 + 1e-12


# --- exp / log ------------------------------------------------------------------------


def test_reference_round_trips():
    np.testing.assert_allclose(mrp.log(mrp.exp(LEGACY_V)), LEGACY_V, atol=5e-8)
    m = mrp.exp(TANGENT)
    np.testing.assert_allclose(mrp.product(m, mrp.inverse(m)), 0.0, atol=2e-8)
    np.testing.assert_allclose(mrp.exp(mrp.log(m)), m, atol=2e-8)
    np.testing.assert_allclose(mrp.log(m), TANGENT, atol=2e-8)


@settings(max_examples=100, deadline=None)
@given(rotation_vectors)
def test_exp_is_tan_quarter_angle_and_log_inverts_it(v):
    r = mrp.exp(v)
    np.testing.assert_allclose(r, axis_angle_mrp(v), atol=1e-15)
    np.testing.assert_allclose(mrp.log(r), v, atol=1e-12)
    np.testing.assert_allclose(mrp.to_matrix(r), rodrigues(v), atol=1e-12)


def test_exp_and_log_near_zero():
    v = np.array([1e-12, -2e-12, 3e-12])
    np.testing.assert_allclose(mrp.exp(v), v / 4, rtol=1e-15)
    np.testing.assert_allclose(mrp.log(mrp.exp(v)), v, rtol=1e-15, atol=1e-27)
    np.testing.assert_array_equal(mrp.exp(np.zeros(3)), 0.0)
    np.testing.assert_array_equal(mrp.log(np.zeros(3)), 0.0)


@pytest.mark.parametrize("angle", [PI + 1e-3, 4.0, 2 * PI, 3 * PI - 0.1, 4 * PI, 7.3, 20.0])
def test_exp_beyond_pi_is_finite_and_principal(angle):
    v = angle * np.array([2.0, -1.0, 2.0]) / 3.0
    r = mrp.exp(v)
    assert_principal(r)
    np.testing.assert_allclose(mrp.to_matrix(r), rodrigues(v), atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(mrps.filter(lambda r: r @ r > 1e-6))
def test_log_angle_is_principal(r):
    v = mrp.log(r)
    assert np.linalg.norm(v) <= PI + 1e-12
    np.testing.assert_allclose(rodrigues(v), mrp.to_matrix(r), atol=1e-12)


# --- shadow, inverse ------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(mrps.filter(lambda r: r @ r > 1e-6))
def test_shadow_is_the_same_rotation(r):
    s = mrp.shadow(r)
    np.testing.assert_allclose(np.linalg.norm(s) * np.linalg.norm(r), 1.0, rtol=1e-12)
    np.testing.assert_allclose(mrp.to_matrix(s), mrp.to_matrix(r), atol=1e-12)
    np.testing.assert_allclose(mrp.shadow(s), r, rtol=1e-12, atol=1e-15)


def test_shadow_of_zero_is_finite():
    assert np.all(np.isfinite(mrp.shadow(np.zeros(3))))


@settings(max_examples=60, deadline=None)
@given(mrps)
def test_inverse_is_the_transpose(r):
    np.testing.assert_allclose(mrp.to_matrix(mrp.inverse(r)), mrp.to_matrix(r).T, atol=1e-12)


# --- product --------------------------------------------------------------------------


@settings(max_examples=100, deadline=None)
@given(rotation_vectors, rotation_vectors)
def test_product_is_the_hamilton_product(u, v):
    a, b = axis_angle_mrp(u), axis_angle_mrp(v)
    truth = quaternion_to_principal_mrp(hamilton(axis_angle_quaternion(u), axis_angle_quaternion(v)))
    r = mrp.product(a, b)
    assert_principal(r)
    if abs(r @ r - 1.0) > 1e-9:  # away from 180 degrees, where r and -r are both principal
        np.testing.assert_allclose(r, truth, atol=1e-11)
    np.testing.assert_allclose(mrp.to_matrix(r), rodrigues(u) @ rodrigues(v), atol=1e-11)


@settings(max_examples=100, deadline=None)
@given(mrps, mrps)
def test_product_of_any_mrps_is_principal_and_composes(a, b):
    r = mrp.product(a, b)
    assert_principal(r)
    np.testing.assert_allclose(mrp.to_matrix(r), mrp.to_matrix(a) @ mrp.to_matrix(b), atol=1e-11)
    d = 1 + (a @ a) * (b @ b) - 2 * a @ b
    ref = reference_product(a, b)
    if d > 1e-3 and abs(ref @ ref - 1) > 1e-9:  # where the reference is well conditioned
        np.testing.assert_allclose(r, ref, atol=1e-10)


@settings(max_examples=60, deadline=None)
@given(mrps)
def test_product_with_inverse_is_identity(m):
    np.testing.assert_allclose(mrp.product(m, mrp.inverse(m)), 0.0, atol=1e-12)
    np.testing.assert_allclose(mrp.product(mrp.inverse(m), m), 0.0, atol=1e-12)


def test_product_edge_cases_are_finite():  # NumericalEdgeCases.mo
    for a, b in [(np.zeros(3), np.zeros(3)), ([0.1, 0, 0], [0.1, 0, 0]), ([0.5, 0, 0], [-0.5, 0, 0])]:
        r = mrp.product(a, b)
        assert_principal(r)
        np.testing.assert_allclose(mrp.to_matrix(r), mrp.to_matrix(a) @ mrp.to_matrix(b), atol=1e-14)
    np.testing.assert_allclose(mrp.product([0.1, 0, 0], [0.1, 0, 0]), [0.2 / 0.99, 0, 0], rtol=1e-14)


@pytest.mark.parametrize(
    "a, b",
    [
        ([1.0, 0.0, 0.0], [1.0, 0.0, 0.0]),  # 180 + 180 degrees
        ([0.0, 0.0, math.tan(PI / 8)], [0.0, 0.0, math.tan(3 * PI / 8)]),  # 90 + 270 degrees
        (np.array([0.6, 0.0, 0.8]), np.array([0.6, 0.0, 0.8])),
    ],
)
def test_product_at_the_360_degree_composite_is_the_identity(a, b):
    # The reference's denominator 1 + |a|^2 |b|^2 - 2 a.b vanishes here (floored at 1e-10).
    r = mrp.product(a, b)
    np.testing.assert_allclose(r, 0.0, atol=1e-14)
    np.testing.assert_allclose(mrp.to_matrix(a) @ mrp.to_matrix(b), np.eye(3), atol=1e-14)


def test_product_near_the_360_degree_composite():
    a = np.array([0.0, 0.0, math.tan(PI / 8)])
    b = np.array([0.0, 0.0, math.tan((3 * PI / 2 + 1e-9) / 4)])  # composite 360 deg + 1e-9 rad
    r = mrp.product(a, b)
    np.testing.assert_allclose(r, [0.0, 0.0, 1e-9 / 4], rtol=1e-6, atol=1e-20)


# --- matrix, quaternion ---------------------------------------------------------------


@settings(max_examples=100, deadline=None)
@given(mrps)
def test_to_matrix_is_a_rotation_and_matches_the_quaternion(r):
    R = mrp.to_matrix(r)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert abs(np.linalg.det(R) - 1.0) < 1e-12
    q = mrp.to_quaternion(r)
    assert abs(q @ q - 1.0) < 1e-12
    assert (q[0] >= 0.0) == (r @ r <= 1.0)
    np.testing.assert_allclose(R, quat_to_matrix(q), atol=1e-12)


def test_to_matrix_is_active():
    theta = 0.9
    r = np.array([0.0, 0.0, math.tan(theta / 4)])
    c, s = math.cos(theta), math.sin(theta)
    np.testing.assert_allclose(mrp.to_matrix(r), [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(mrp.to_matrix(r) @ [1, 0, 0], [c, s, 0], atol=1e-15)


@settings(max_examples=100, deadline=None)
@given(rotation_vectors)
def test_quaternion_round_trips(v):
    q = axis_angle_quaternion(v)
    r = mrp.from_quaternion(q)
    np.testing.assert_allclose(r, axis_angle_mrp(v), atol=1e-14)
    np.testing.assert_allclose(mrp.from_quaternion(-q), r, atol=1e-14)
    np.testing.assert_allclose(mrp.to_quaternion(r), q, atol=1e-14)


@pytest.mark.parametrize("q", [[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [-1e-4, 0, 0, 1]])
def test_from_quaternion_edge_cases(q):  # NumericalEdgeCases.mo
    r = mrp.from_quaternion(q)
    assert_principal(r)
    np.testing.assert_allclose(mrp.to_matrix(r), quat_to_matrix(np.asarray(q, float)), atol=1e-7)


def test_in_principal_chart():
    assert mrp.in_principal_chart([0.5, 0.0, 0.0])
    assert mrp.in_principal_chart(np.zeros(3))
    assert not mrp.in_principal_chart([1.0, 0.0, 0.0])
    assert not mrp.in_principal_chart([0.0, 0.9999995, 0.0])
    assert mrp.in_principal_chart([0.0, 0.9999995, 0.0], margin=0.0)
    assert not mrp.in_principal_chart([0.0, 0.0, 0.6], margin=0.5)
    assert not mrp.in_principal_chart(mrp.shadow([0.3, 0.2, 0.1]))


# --- AutoDiffXd -----------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, f, x",
    [
        ("exp", mrp.exp, TANGENT),
        ("exp beyond pi", mrp.exp, 1.4 * TANGENT / np.linalg.norm(TANGENT) * 3.0),
        ("exp series", mrp.exp, [3e-5, -2e-5, 4e-5]),
        ("log", mrp.log, [0.2, -0.3, 0.1]),
        ("log shadow", mrp.log, [1.2, -0.3, 0.9]),
        ("log series", mrp.log, [3e-6, -2e-6, 4e-6]),
        ("to_matrix", mrp.to_matrix, [0.2, -0.3, 0.1]),
        ("to_quaternion", mrp.to_quaternion, [0.2, -0.3, 0.1]),
        ("product", lambda x: mrp.product(x[:3], x[3:]), [0.2, -0.3, 0.1, -0.4, 0.25, 0.3]),
        ("product shadow", lambda x: mrp.product(x[:3], x[3:]), [0.8, -0.3, 0.1, 0.7, -0.5, 0.2]),
    ],
)
def test_autodiff_matches_float_path_and_central_differences(name, f, x):
    value, J = autodiff_value_and_jacobian(f, x)
    np.testing.assert_allclose(value, np.asarray(f(np.asarray(x, float))).reshape(-1), atol=1e-15, err_msg=name)
    np.testing.assert_allclose(J, central_difference(f, x), atol=1e-7, err_msg=name)


def test_autodiff_is_finite_at_zero():
    _, J = autodiff_value_and_jacobian(mrp.exp, np.zeros(3))
    np.testing.assert_allclose(J, 0.25 * np.eye(3), atol=1e-15)
    _, J = autodiff_value_and_jacobian(mrp.log, np.zeros(3))
    np.testing.assert_allclose(J, 4.0 * np.eye(3), atol=1e-15)
    _, J = autodiff_value_and_jacobian(lambda x: mrp.product(x[:3], x[3:]), np.zeros(6))
    np.testing.assert_allclose(J, np.hstack([np.eye(3), np.eye(3)]), atol=1e-15)


def test_autodiff_from_quaternion():
    q = axis_angle_quaternion([0.3, -0.2, 0.5])
    value, J = autodiff_value_and_jacobian(mrp.from_quaternion, q)
    np.testing.assert_allclose(value, mrp.from_quaternion(q), atol=1e-15)
    np.testing.assert_allclose(J, central_difference(mrp.from_quaternion, q, h=1e-7), atol=1e-7)


# --- bad input ------------------------------------------------------------------------


def test_bad_input():
    with pytest.raises(ValueError, match=r"v must have shape \(3,\)"):
        mrp.exp([0.1, 0.2])
    with pytest.raises(ValueError, match=r"r must have shape \(3,\)"):
        mrp.log(np.zeros((3, 1)))
    with pytest.raises(ValueError, match=r"r must have shape"):
        mrp.to_matrix([1, 2, 3, 4])
    with pytest.raises(ValueError, match=r"a must have shape"):
        mrp.product([1, 2], [0, 0, 0])
    with pytest.raises(ValueError, match=r"b must have shape"):
        mrp.product([0, 0, 0], [1, 2])
    with pytest.raises(ValueError, match=r"q must have shape \(4,\)"):
        mrp.from_quaternion([1, 0, 0])
    with pytest.raises(ValueError, match="q must be a unit quaternion"):
        mrp.from_quaternion([2, 0, 0, 0])
    with pytest.raises(ValueError, match="margin"):
        mrp.in_principal_chart([0.1, 0, 0], margin=1.5)
    with pytest.raises(ValueError, match="r must be real"):
        mrp.shadow(["x", "y", "z"])
