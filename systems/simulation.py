"""Simulator set-up shared by every plant and mission: error control that contact events need.

Witness functions need an accuracy in the context (Drake refuses to advance
without one); stiff landing gear needs a bounded step. :func:`make_simulator`
sets both, once, for any system.
"""

from __future__ import annotations

from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator

from geometry.checks import positive

DEFAULT_ACCURACY = 1e-6
DEFAULT_MAX_STEP_S = 5e-3 * (1.0 + 1e-9)
"""The 5 ms mission log step (and a part in 1e9 more). Error control, not this bound, resolves the gear's
fast modes (RDD2 legs 1.3 ms, CUBS2 wheels 0.26 ms): the RDD2 1 m landing settles to the same static
deflection (to 4e-16 m) with a 1 ms or a 5 ms bound, and runs 3x faster with 5 ms (bench/plants.py). The
extra part in 1e9: a step to an event 5 ms away (the CUBS2 stabilizer period) whose time rounds an ulp past
``t0 + 5 ms`` would otherwise be split into 5 ms and a 1e-15 s remainder, a full step of derivative
evaluations for nothing (about 20 such steps per simulated second on CUBS2)."""


def make_simulator(system, context=None, accuracy: float = DEFAULT_ACCURACY, max_step_s: float = DEFAULT_MAX_STEP_S,
                   integrator: str = "runge_kutta3") -> Simulator:
    """A Simulator for ``system`` with an error-controlled ``integrator`` at ``accuracy`` and ``max_step_s``.

    Sets ``context.SetAccuracy`` and the integrator's target accuracy; ``context``
    defaults to the system's default context. With contact events, ``max_step_s`` must stay at most
    :data:`systems.contact.REACH_HORIZON_S` (0.25 s), the step their reach test covers. The simulator owns the context:
    read and change it through ``simulator.get_mutable_context()``.
    """
    accuracy = positive("accuracy", accuracy)
    max_step_s = positive("max_step_s", max_step_s, "s")
    simulator = Simulator(system, system.CreateDefaultContext() if context is None else context)
    ResetIntegratorFromFlags(simulator, integrator, max_step_s)
    simulator.get_mutable_integrator().set_target_accuracy(accuracy)
    simulator.get_mutable_context().SetAccuracy(accuracy)
    return simulator
