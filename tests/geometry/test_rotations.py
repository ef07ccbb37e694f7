"""Rotation representations: the functional conversions against SciPy (an independent
implementation), the stated conventions, sign canonicalisation, the protocol, bad input."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation as SciRotation

from geometry import euler, quaternion, rotations, se3, so3

angles3 = st.tuples(*[st.floats(-3.1, 3.1, allow_nan=False)] * 3).map(np.array)


def scipy_matrix_of_quaternion(q_wxyz):
    w, x, y, z = q_wxyz
    return SciRotation.from_quat([x, y, z, w]).as_matrix()


@settings(max_examples=50, deadline=None)
@given(v=angles3)
def test_quaternion_matrix_against_scipy(v):
    q = quaternion.exp(v)
    np.testing.assert_allclose(rotations.quaternion_to_matrix(q), scipy_matrix_of_quaternion(q), atol=1e-14)
    R = so3.exp(v)
    np.testing.assert_allclose(R, SciRotation.from_rotvec(v).as_matrix(), atol=1e-14)
    q_back = rotations.matrix_to_quaternion(R)
    assert q_back[0] >= 0.0
    x, y, z, w = SciRotation.from_matrix(R).as_quat()
    sign = 1.0 if w >= 0 else -1.0
    np.testing.assert_allclose(q_back, sign * np.array([w, x, y, z]), atol=1e-14)


SCIPY_SEQUENCE = {"1": "x", "2": "y", "3": "z"}


@pytest.mark.parametrize("name", euler.SEQUENCES)
def test_all_24_euler_conventions_against_scipy(name):
    """B = intrinsic (SciPy upper case), S = extrinsic (lower case), angles in the order named."""
    axes = "".join(SCIPY_SEQUENCE[c] for c in name[1:])
    seq = axes.upper() if name[0] == "B" else axes
    rng = np.random.default_rng(sum(map(ord, name)))
    for angles in [np.array([0.31, 0.67, -0.42])] + [rng.uniform(-3, 3, 3) for _ in range(5)]:
        R = rotations.euler_to_matrix(angles, name)
        np.testing.assert_allclose(R, SciRotation.from_euler(seq, angles).as_matrix(), atol=1e-14)
        np.testing.assert_allclose(rotations.euler_to_matrix(rotations.matrix_to_euler(R, name), name), R, atol=1e-9)


def test_conventions_enu_flu_hamilton_body_to_world():
    yaw90 = rotations.euler_to_matrix([np.pi / 2, 0.0, 0.0], "B321")
    np.testing.assert_allclose(yaw90 @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)  # forward -> North
    q = np.array([np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)])  # +90 deg about world z (Up)
    np.testing.assert_allclose(rotations.quaternion_to_matrix(q), yaw90, atol=1e-15)
    np.testing.assert_allclose(quaternion.product([0, 1, 0, 0], [0, 0, 1, 0]), [0, 0, 0, 1])  # i j = k
    pitch_up = rotations.euler_to_matrix([0.0, -0.1, 0.0], "B321")  # FLU: negative pitch about y (left) raises the nose
    assert (pitch_up @ [1.0, 0.0, 0.0])[2] > 0


def test_canonical_sign_and_double_cover():
    q = quaternion.exp([0.5, -2.0, 1.9])
    R = rotations.quaternion_to_matrix(q)
    np.testing.assert_allclose(rotations.quaternion_to_matrix(-q), R, atol=0)
    for R in (np.eye(3), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0]),
              np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])):
        q = rotations.matrix_to_quaternion(R)
        assert q[0] >= 0 and np.isfinite(q).all()
        np.testing.assert_allclose(rotations.quaternion_to_matrix(q), R, atol=1e-15)
    np.testing.assert_allclose(quaternion.log(-q), quaternion.log(q), atol=1e-15)


def test_quaternion_log_and_exp_reference_cases():
    v = np.array([0.12, -0.08, 0.05])
    q = quaternion.exp(v)
    np.testing.assert_allclose(quaternion.product(q, quaternion.conjugate(q)), [1, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(quaternion.log(q), v, atol=5e-8)
    tiny = np.array([1e-12, -2e-12, 3e-12])
    np.testing.assert_allclose(quaternion.log(quaternion.exp(tiny)), tiny, atol=1e-15)
    for q in ([1, 0, 0, 0], [1e-10, 0, 0, 0], [0, 0, 0, 1]):
        assert np.all(np.isfinite(quaternion.log(q)))
    for axis in np.eye(3):
        assert np.all(np.isfinite(quaternion.exp(np.pi * axis))) and np.all(np.isfinite(so3.log(so3.exp(np.pi * axis))))
    with pytest.raises(ValueError, match="zero quaternion"):
        quaternion.normalize([0.0, 0.0, 0.0, 0.0])


def test_kinematics_is_the_derivative_of_the_body_increment():
    q = quaternion.exp([0.3, 0.1, -0.7])
    w = np.array([0.4, -1.1, 0.6])
    h = 1e-6
    fd = (quaternion.product(q, quaternion.exp(w * h)) - quaternion.product(q, quaternion.exp(-w * h))) / (2 * h)
    np.testing.assert_allclose(quaternion.kinematics(q, w), fd, atol=1e-9)


@pytest.mark.parametrize("rep", [rotations.QUATERNION, rotations.DCM, rotations.MRP, rotations.EULER["B321"], rotations.EULER["S313"]],
                         ids=lambda r: r.name)
def test_protocol_is_one_group_in_every_representation(rep):
    a, b = np.array([0.3, -0.5, 0.9]), np.array([-1.2, 0.4, 0.2])
    Ra, Rb = so3.exp(a), so3.exp(b)
    x, y = rep.exp(a), rep.exp(b)
    np.testing.assert_allclose(rep.to_matrix(x), Ra, atol=1e-14)
    np.testing.assert_allclose(rep.to_matrix(rep.compose(x, y)), Ra @ Rb, atol=1e-14)
    np.testing.assert_allclose(rep.to_matrix(rep.inverse(x)), Ra.T, atol=1e-14)
    np.testing.assert_allclose(rep.log(x), a, atol=1e-13)
    np.testing.assert_allclose(rep.to_matrix(rep.from_matrix(Ra)), Ra, atol=1e-14)
    np.testing.assert_allclose(rep.to_matrix(rep.identity()), np.eye(3), atol=0)
    np.testing.assert_allclose(rep.left_invariant_error(x, y), so3.log(Ra.T @ Rb), atol=1e-13)
    np.testing.assert_allclose(rep.right_invariant_error(x, y), so3.log(Rb @ Ra.T), atol=1e-13)


def test_modular_representations_give_one_se3():
    """foundations.md §6.8: every representation gives the same 4x4 exp and recovers xi."""
    xi = np.array([0.4, -0.2, 0.3, 0.08, -0.04, 0.06])
    T = se3.exp(xi)
    for rep in (rotations.QUATERNION, rotations.MRP, rotations.DCM, rotations.EULER["B321"], rotations.EULER["B232"]):
        G = se3.over(rep)
        X = G.exp(xi)
        np.testing.assert_allclose(G.to_matrix(X), T, atol=1e-8)
        np.testing.assert_allclose(G.log(X), xi, atol=1e-8)
        np.testing.assert_allclose(G.to_matrix(G.compose(X, G.inverse(X))), np.eye(4), atol=1e-14)
        np.testing.assert_allclose(G.adjoint(X), se3.adjoint(T), atol=1e-14)
        np.testing.assert_allclose(G.act(X, [1.0, 2.0, 3.0]), se3.act(T, [1.0, 2.0, 3.0]), atol=1e-14)
        np.testing.assert_allclose(G.to_matrix(G.from_matrix(T)), T, atol=1e-14)


def test_representation_lookup():
    assert rotations.representation("mrp") is rotations.MRP
    assert rotations.representation("S123") is rotations.EULER["S123"]
    assert len(rotations.EULER) == 24


def test_bad_input_names_the_argument_and_value():
    with pytest.raises(ValueError, match=r"q_wxyz must be a unit quaternion.*\|q\|\^2 = 4"):
        rotations.quaternion_to_matrix([2.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"q_wxyz must have shape \(4,\)"):
        rotations.quaternion_to_matrix([1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="R must be a rotation matrix"):
        rotations.matrix_to_quaternion(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="R must be a rotation matrix"):
        rotations.matrix_to_euler(2 * np.eye(3), "B321")
    with pytest.raises(ValueError, match="B322"):
        rotations.euler_to_matrix([0.0, 0.0, 0.0], "B322")
    with pytest.raises(ValueError, match="representation must be one of.*'euler'"):
        rotations.representation("euler")


def test_so3_log_refuses_what_matrix_to_quaternion_refuses():
    """so3.log validates like the other entry points (max |R^T R - I| <= 1e-6, det > 0): a matrix of ones
    used to give zeros and 1.5 Rz(90 deg) an angle of 1.75 rad."""
    Rz = so3.exp([0.0, 0.0, np.pi / 2])
    for bad in (np.ones((3, 3)), 1.5 * Rz, np.diag([1.0, 1.0, -1.0]), Rz + 1e-4):
        with pytest.raises(ValueError, match="R must be a rotation matrix"):
            rotations.matrix_to_quaternion(bad)
        with pytest.raises(ValueError, match=r"R must be a rotation matrix \(orthonormal, det \+1\); max \|R\^T R - I\|"):
            so3.log(bad)
    with pytest.raises(ValueError, match="R must be a rotation matrix"):
        se3.log(np.block([[1.5 * Rz, np.zeros((3, 1))], [np.zeros((1, 3)), np.ones((1, 1))]]))
    np.testing.assert_allclose(so3.log(Rz + 1e-8), [0.0, 0.0, np.pi / 2], atol=1e-7)  # within the tolerance
    np.testing.assert_allclose(so3.log(Rz), [0.0, 0.0, np.pi / 2], atol=1e-15)


def test_so3_log_validates_autodiff_arrays_on_their_values():
    from truths import autodiff

    R = so3.exp(autodiff([0.3, -0.2, 0.5]))
    assert R.dtype == object and so3.log(R).dtype == object  # a rotation keeps its derivatives
    with pytest.raises(ValueError, match="R must be a rotation matrix"):
        so3.log(1.5 * R)
