"""make_simulator: the accuracy and step it sets, and bad settings."""

import numpy as np
import pytest

from systems import rigid_body as rb
from systems.simulation import make_simulator


def test_sets_accuracy_and_step():
    system = rb.RigidBody6DOF(rb.RigidBodyParameters(1.0, np.eye(3)))
    context = system.CreateDefaultContext()
    system.wrench_port.FixValue(context, np.zeros(6))
    simulator = make_simulator(system, context, accuracy=1e-8, max_step_s=2e-3)
    assert simulator.get_context().get_accuracy() == 1e-8
    assert simulator.get_integrator().get_target_accuracy() == 1e-8
    assert simulator.get_integrator().get_maximum_step_size() == 2e-3
    simulator.AdvanceTo(0.1)
    assert simulator.get_integrator().get_largest_step_size_taken() <= 2e-3 + 1e-15


@pytest.mark.parametrize("kwargs,message", [({"accuracy": 0.0}, "accuracy must be > 0"),
                                            ({"max_step_s": -1e-3}, "max_step_s must be > 0 s")])
def test_bad_settings(kwargs, message):
    system = rb.RigidBody6DOF(rb.RigidBodyParameters(1.0, np.eye(3)))
    with pytest.raises(ValueError, match=message):
        make_simulator(system, **kwargs)
