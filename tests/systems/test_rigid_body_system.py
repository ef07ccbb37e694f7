"""RigidBody6DOF as a Drake system: free fall, torque-free spin and precession under Drake's
Simulator, scalar conversion, and Linearize against central differences."""

import numpy as np
import pytest
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.primitives import Linearize

from geometry import quaternion
from systems import rigid_body as rb
from truths import central_difference


def simulate(params, x0, t_end, wrench=np.zeros(6), accuracy=1e-12):
    system = rb.RigidBody6DOF(params, x0)
    context = system.CreateDefaultContext()
    system.wrench_port.FixValue(context, wrench)
    simulator = Simulator(system, context)
    ResetIntegratorFromFlags(simulator, "runge_kutta5", 0.1)
    context.SetAccuracy(accuracy)
    simulator.AdvanceTo(t_end)
    return system, context


def test_free_fall_and_outputs():
    params = rb.RigidBodyParameters(2.0, np.eye(3), gravity_m_s2=9.81)
    system, context = simulate(params, rb.initial_state(position_world=(1, -2, 10)), 1.3)
    x = system.state_port.Eval(context)
    np.testing.assert_allclose(x[:3], [1, -2, 10 - 0.5 * 9.81 * 1.3**2], atol=1e-9)
    np.testing.assert_allclose(system.world_velocity_port.Eval(context), [0, 0, -9.81 * 1.3], atol=1e-9)


def test_torque_free_spin_conserves_energy_and_world_momentum():
    J = np.diag([0.2, 0.3, 0.5])
    params = rb.RigidBodyParameters(1.0, J, gravity_m_s2=0.0)
    w0 = np.array([0.4, -0.3, 0.2])
    x0 = rb.initial_state(angular_velocity_body=w0)
    system, context = simulate(params, x0, 20.0)
    x = system.state_port.Eval(context)
    q, w = x[rb.ATTITUDE], x[rb.ANGULAR_VELOCITY]
    assert 0.5 * w @ J @ w == pytest.approx(0.5 * w0 @ J @ w0, rel=1e-8)  # 0.0395 / 2 in the reference's units
    np.testing.assert_allclose(quaternion.to_matrix(q) @ J @ w, J @ w0, atol=1e-8)
    assert q @ q == pytest.approx(1.0, abs=1e-8)  # the reference allows 2e-6


def test_axisymmetric_body_precesses_at_the_analytic_rate():
    I1, I3, wz = 0.3, 0.5, 2.0
    params = rb.RigidBodyParameters(1.0, np.diag([I1, I1, I3]), gravity_m_s2=0.0)
    x0 = rb.initial_state(angular_velocity_body=(0.1, 0.0, wz))
    lam = (I3 - I1) / I1 * wz
    for t in (0.7, 3.1):
        system, context = simulate(params, x0, t)
        w = system.state_port.Eval(context)[rb.ANGULAR_VELOCITY]
        np.testing.assert_allclose(w, [0.1 * np.cos(lam * t), 0.1 * np.sin(lam * t), wz], atol=1e-9)


def test_scalar_conversion_and_linearize():
    params = rb.RigidBodyParameters(2.0, np.diag([0.02, 0.03, 0.04]))
    x0 = rb.initial_state(position_world=(0, 0, 5), velocity_body=(1.0, 0.2, -0.1),
                          attitude=quaternion.exp([0.1, -0.2, 0.3]), angular_velocity_body=(0.3, -0.1, 0.2))
    system = rb.RigidBody6DOF(params, x0)
    u0 = np.array([0.1, -0.2, 19.0, 0.01, 0.02, -0.03])
    context = system.CreateDefaultContext()
    system.wrench_port.FixValue(context, u0)
    lin = Linearize(system, context, equilibrium_check_tolerance=np.inf)
    f = lambda x, u: rb.state_derivative(x, u[:3], u[3:], params)  # noqa: E731
    np.testing.assert_allclose(lin.A(), central_difference(lambda x: f(x, u0), x0), atol=1e-7)
    np.testing.assert_allclose(lin.B(), central_difference(lambda u: f(x0, u), u0), atol=1e-7)
    for other in (system.ToAutoDiffXd(), system.ToSymbolic()):
        c = other.CreateDefaultContext()
        other.get_input_port(0).FixValue(c, u0)
        d = other.EvalTimeDerivatives(c).CopyToVector()
        values = np.array([getattr(v, "Evaluate", getattr(v, "value", lambda: v))() for v in d], dtype=float)
        np.testing.assert_allclose(values, f(x0, u0), atol=1e-14)


def test_bad_initial_state():
    with pytest.raises(ValueError, match="x0 must be a 13-entry rigid-body state"):
        rb.RigidBody6DOF(rb.RigidBodyParameters(1.0, np.eye(3)), np.zeros(12))
