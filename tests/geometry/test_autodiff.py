"""The geometry functions run on numpy object arrays of pydrake AutoDiffXd (and Expression where
no branch depends on a value): values equal the float path, gradients equal central differences,
and the small-angle branches keep the derivatives finite."""

import numpy as np
import pytest
from pydrake.symbolic import Evaluate, Variable
from truths import autodiff_value_and_jacobian, central_difference

from geometry import analysis, quaternion, rotations, se3, se23, so3


CASES = [
    ("so3.exp", so3.exp, [0.3, -0.2, 0.5]),
    ("so3.exp small", so3.exp, [1e-9, 2e-9, -1e-9]),
    ("so3.log", lambda v: so3.log(so3.exp(v)), [0.3, -0.2, 0.5]),
    ("so3.log near pi", lambda v: so3.log(so3.exp(v)), [0.0, 0.0, 3.1]),
    ("so3.right_jacobian", so3.right_jacobian, [0.3, -0.2, 0.5]),
    ("so3.left_jacobian_inverse", so3.left_jacobian_inverse, [0.7, -0.2, 0.5]),
    ("quaternion.exp", quaternion.exp, [0.3, -0.2, 0.5]),
    ("quaternion.log", lambda v: quaternion.log(quaternion.exp(v)), [0.3, -0.2, 0.5]),
    ("quaternion.from_matrix", lambda v: quaternion.from_matrix(so3.exp(v)), [2.5, -0.2, 0.5]),
    ("se3.exp", se3.exp, [0.4, -0.2, 0.3, 0.08, -0.04, 0.06]),
    ("se3.log", lambda x: se3.log(se3.exp(x)), [0.4, -0.2, 0.3, 0.8, -0.4, 0.6]),
    ("se23.exp", se23.exp, [0.3, -0.1, 0.2, -0.05, 0.08, 0.12, 0.06, -0.03, 0.04]),
    ("se23.exp_mixed", lambda x: se23.exp_mixed(se23.exp(x), x, -x, [[0.0, 0.01], [0.0, 0.0]]),
     [0.3, -0.1, 0.2, -0.05, 0.08, 0.12, 0.06, -0.03, 0.04]),
    ("euler B321", lambda a: rotations.euler_to_matrix(a, "B321"), [0.3, -0.2, 0.5]),
    ("rotation_angle", lambda v: analysis.rotation_angle(so3.exp(v)), [0.3, -0.2, 0.5]),
]


@pytest.mark.parametrize("name,f,x", CASES, ids=[c[0] for c in CASES])
def test_autodiff_matches_float_path_and_central_differences(name, f, x):
    value, grad = autodiff_value_and_jacobian(f, x)
    np.testing.assert_allclose(value, np.ravel(f(np.asarray(x, float))), atol=1e-15)
    np.testing.assert_allclose(grad, central_difference(f, x), atol=1e-7)


def test_derivatives_at_exactly_zero_are_finite_and_exact():
    _, grad = autodiff_value_and_jacobian(so3.exp, [0.0, 0.0, 0.0])
    # d Exp(v)/dv_i at 0 is hat(e_i)
    np.testing.assert_allclose(grad, np.column_stack([so3.hat(e).ravel() for e in np.eye(3)]), atol=0)
    _, grad = autodiff_value_and_jacobian(lambda v: so3.log(so3.exp(v)), [0.0, 0.0, 0.0])
    np.testing.assert_allclose(grad, np.eye(3), atol=1e-15)
    _, grad = autodiff_value_and_jacobian(lambda x: se3.log(se3.exp(x)), np.zeros(6))
    np.testing.assert_allclose(grad, np.eye(6), atol=1e-15)
    _, grad = autodiff_value_and_jacobian(quaternion.log, [1.0, 0.0, 0.0, 0.0])
    assert np.all(np.isfinite(grad))


def test_symbolic_expression_where_no_branch_depends_on_a_value():
    a, b, c, d = (Variable(n) for n in "abcd")
    q = np.array([a, b, c, d], dtype=object)
    R = quaternion.to_matrix(q)
    env = {a: 0.5, b: 0.5, c: -0.5, d: 0.5}
    np.testing.assert_allclose(Evaluate(R, env), quaternion.to_matrix([0.5, 0.5, -0.5, 0.5]), atol=1e-15)
    x, y, z = Variable("x"), Variable("y"), Variable("z")
    kin = quaternion.kinematics(q, np.array([x, y, z], dtype=object))
    env.update({x: 0.3, y: -0.4, z: 1.2})
    np.testing.assert_allclose(
        Evaluate(kin, env).ravel(), quaternion.kinematics([0.5, 0.5, -0.5, 0.5], [0.3, -0.4, 1.2]), atol=1e-15
    )
