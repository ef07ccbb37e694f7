"""Controller benchmarks: microseconds per update of the multirotor laws and their sampled systems.

Pure functions first (allocation, rate loop, the log-linear law), then one update of each
sampled LeafSystem through Drake (``EvalUniquePeriodicDiscreteUpdate``: input evaluation, the
callback and the state write), then the RDD2 truth-feedback closed loop (plant, truth
navigation, cascade at 1 ms) as simulated seconds per wall second. Ratios are to the
allocation call in the same process. Nothing here asserts a time.
Run: ``.venv/bin/python bench/controllers.py``.
"""

from __future__ import annotations

import math
import time

import _harness

_harness.drop_script_dir()

import numpy as np  # noqa: E402
from pydrake.systems.framework import DiagramBuilder  # noqa: E402
from pydrake.systems.primitives import ConstantVectorSource  # noqa: E402

from controllers.multirotor import allocation as al  # noqa: E402
from controllers.multirotor.log_linear import LogLinearController, flat_reference, log_linear_law  # noqa: E402
from controllers.multirotor.rate_loop import RateControlAllocator  # noqa: E402
from geometry import quaternion  # noqa: E402
from systems.avionics import navigation_estimate  # noqa: E402
from systems.sensors import TruthNavigation  # noqa: E402
from systems.simulation import make_simulator  # noqa: E402
from vehicles.rdd2 import gains  # noqa: E402
from vehicles.rdd2.controller import rdd2_controller  # noqa: E402
from vehicles.rdd2.params import RDD2  # noqa: E402
from vehicles.templates import quadrotor as qt  # noqa: E402

P = [0.3, -0.2, 1.8]
V = [0.1, 0.05, -0.1]
Q = quaternion.exp([0.05, -0.08, 0.25]).tolist()
W = [0.2, -0.1, 0.05]
REFERENCE = flat_reference([0.0, 0.0, 2.0], yaw_rad=0.3)
NAV = navigation_estimate(0.0, P, V, np.zeros(3), Q, W)


def drake_update(system, fix, time_s=0.0):
    """A zero-argument callable running one periodic discrete update of ``system`` through Drake.

    ``EvalUniquePeriodicDiscreteUpdate`` is cached, so each call first sets the context
    time (to the same value), which invalidates the cached update (cost included, ~0.3 us).
    """
    context = system.CreateDefaultContext()
    context.SetTime(time_s)
    fix(system, context)

    def run():
        context.SetTime(time_s)
        return system.EvalUniquePeriodicDiscreteUpdate(context)

    return run


def fix_guidance(system, context):
    system.navigation_estimate_port.FixValue(context, NAV)
    system.flat_reference_port.FixValue(context, REFERENCE)


def fix_rate(system, context):
    system.rate_command_port.FixValue(context, [19.6, 0.1, -0.1, 0.05])
    system.angular_velocity_body_port.FixValue(context, W)


def truth_output():
    """A callable evaluating the truth-navigation output once (the cache invalidated by the time)."""
    system = TruthNavigation(period_s=None, gravity_m_s2=RDD2.gravity_m_s2)
    context = system.CreateDefaultContext()
    system.truth_port.FixValue(context, qt.hover_state(RDD2)[:13])
    system.specific_force_port.FixValue(context, [0.0, 0.0, 9.8])
    port = system.estimate_port

    def run():
        context.SetTime(0.0)
        return port.Eval(context)

    return run


def closed_loop_rtf(seconds: float, hold_guidance: bool = False) -> float:
    """Simulated seconds per wall second of the RDD2 truth loop from a 1 m, 30-degree offset."""
    q0 = quaternion.exp(math.radians(30.0) * np.array([1.0, 1.0, 0.5]) / 1.5)
    x0 = qt.initial_state(RDD2, (0.6, -0.48, 2.64), attitude=q0, rotor_speed=RDD2.hover_rotor_speed_rad_s)
    builder = DiagramBuilder()
    plant = builder.AddSystem(qt.QuadrotorPlant(RDD2, x0))
    truth = builder.AddSystem(TruthNavigation(period_s=None, gravity_m_s2=RDD2.gravity_m_s2))
    controller = builder.AddSystem(rdd2_controller(RDD2, hold_guidance=hold_guidance))
    reference = builder.AddSystem(ConstantVectorSource(flat_reference([0.0, 0.0, 2.0])))
    builder.Connect(plant.state_port, truth.truth_port)
    builder.Connect(plant.specific_force_body_port, truth.specific_force_port)
    builder.Connect(truth.estimate_port, controller.navigation_estimate_port)
    builder.Connect(reference.get_output_port(), controller.flat_reference_port)
    builder.Connect(controller.rotor_command_port, plant.rotor_command_port)
    simulator = make_simulator(builder.Build())
    start = time.perf_counter()
    simulator.AdvanceTo(seconds)
    return seconds / (time.perf_counter() - start)


def main() -> None:
    a = gains.allocation(RDD2)
    moment = [0.05, -0.03, 0.004]
    integral = [0.01, -0.02, 0.13]
    ref = REFERENCE.tolist()
    n = 20000
    base = _harness.per_call_us(lambda: a.commands(19.6, moment), n)
    rows = [
        ("allocation RotorAllocation.commands", base),
        ("allocation rotor_commands (numpy, checked)", _harness.per_call_us(
            lambda: al.rotor_commands(19.6, moment, a.inverse, a.thrust_coefficient_n_s2_rad2,
                                      a.max_rotor_speed_rad_s), n)),
        ("rate loop RateLoopParameters.moment", _harness.per_call_us(lambda: gains.rate_loop(RDD2).moment(W, W), n)),
        ("log-linear law (integral step)", _harness.per_call_us(
            lambda: log_linear_law(P, V, Q, ref, integral, gains.log_linear(RDD2), integrate_dt_s=0.005), n)),
        ("RateControlAllocator update (Drake)", _harness.per_call_us(
            drake_update(RateControlAllocator(gains.rate_loop(RDD2), gains.allocation(RDD2)), fix_rate), n)),
        ("LogLinearController update (Drake)", _harness.per_call_us(
            drake_update(LogLinearController(gains.log_linear(RDD2)), fix_guidance), n)),
        ("CascadedController update, guidance tick (Drake)", _harness.per_call_us(
            drake_update(rdd2_controller(RDD2), fix_guidance, 0.0), n)),
        ("CascadedController update, rate tick (Drake)", _harness.per_call_us(
            drake_update(rdd2_controller(RDD2), fix_guidance, 0.001), n)),
        ("CascadedController hold_guidance, rate tick", _harness.per_call_us(
            drake_update(rdd2_controller(RDD2, hold_guidance=True), fix_guidance, 0.001), n)),
        ("TruthNavigation output (Drake, continuous)", _harness.per_call_us(truth_output(), n)),
    ]
    _harness.print_table([(name, t, base) for name, t in rows], "RotorAllocation.commands")
    print()
    seconds = 5.0
    for name, hold in (("law every 1 ms tick (default)", False), ("hold_guidance (law every 5 ms)", True)):
        print(f"RDD2 truth closed loop, {name:<32} RTF {closed_loop_rtf(seconds, hold):6.2f}")


if __name__ == "__main__":
    main()
