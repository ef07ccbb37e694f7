"""controllers.analysis: the tangent reduction and the hover integral.

(The hover linearisations themselves are checked against rdd2.md's eigenvalues in
tests/vehicles/rdd2/test_rdd2_controller.py; the ContinuousCascade system's ``pydrake_system``
block and port attributes in tests/test_system_docs.py.)

Independent truths: the tangent reduction against the finite-difference derivative of
``q0 ⊗ Exp(eps theta)``, with the Hamilton product and the axis-angle quaternion written out
in tests/truths.py; the hover integral against rdd2.md's 0.1330 m s for the 0.0133 N the
9.8 m/s^2 design gravity leaves short of the weight.
"""

import numpy as np
import pytest
from truths import axis_angle_quaternion, hamilton

from controllers import analysis
from vehicles.rdd2 import gains
from vehicles.rdd2.params import RDD2


@pytest.mark.parametrize("q0", [(1.0, 0.0, 0.0, 0.0), tuple(axis_angle_quaternion([0.3, -0.2, 1.1]))])
def test_tangent_reduction_is_the_derivative_of_a_body_rotation(q0):
    n = 4
    T = analysis.tangent_reduction(q0, n)
    assert T.shape == (13 + n + 3, 12 + n + 3)
    theta, eps = np.array([0.4, -0.7, 0.2]), 1e-6
    dq = (hamilton(q0, axis_angle_quaternion(eps * theta)) - hamilton(q0, axis_angle_quaternion(-eps * theta)))
    np.testing.assert_allclose(T[6:10, 6:9] @ theta, dq / (2.0 * eps), atol=1e-9)
    # every other state maps to itself
    rest = [i for i in range(T.shape[1]) if i not in (6, 7, 8)]
    full = [i for i in range(T.shape[0]) if i not in (6, 7, 8, 9)]
    np.testing.assert_array_equal(T[np.ix_(full, rest)], np.eye(len(rest)))
    assert not T[np.ix_(full, [6, 7, 8])].any() and not T[np.ix_([6, 7, 8, 9], rest)].any()


def test_hover_integral_holds_the_weight_short_of_the_trim_thrust():
    integral = analysis.hover_integral(gains.log_linear(RDD2), RDD2.weight_n)
    assert integral[:2].tolist() == [0.0, 0.0]
    assert integral[2] == pytest.approx(0.1330, abs=5e-5)  # rdd2.md: 0.0133 N of weight short, k_I,z = 0.1 N/(m s)
