"""Plant benchmarks: simulated seconds per wall second (RTF) for the RDD2 plant hovering and landing,
and for CUBS2 in level flight at its 5 m/s trim, with the cost of one derivative evaluation.

Integrator: RK3 with error control, accuracy 1e-6, maximum step 1 ms (systems.simulation defaults).
Ratios are to the RDD2 hover in the same process. Nothing here asserts a time.
Run: ``.venv/bin/python bench/plants.py``; profile with ``pyinstrument bench/plants.py``.
"""

from __future__ import annotations

import time

import _harness

_harness.drop_script_dir()

import numpy as np  # noqa: E402

from systems.simulation import make_simulator  # noqa: E402
from vehicles.cubs2.params import CUBS2  # noqa: E402
from vehicles.rdd2.params import RDD2  # noqa: E402
from vehicles.templates import quadrotor as qt  # noqa: E402
from vehicles.templates.fixed_wing import FixedWingPlant  # noqa: E402
from vehicles.templates.trim import trim_level_flight  # noqa: E402


def run(plant, context, seconds: float):
    """``(real-time factor, steps, derivative evaluations, us per derivative)`` of one simulation."""
    simulator = make_simulator(plant, context)
    start = time.perf_counter()
    simulator.AdvanceTo(seconds)
    wall = time.perf_counter() - start
    integrator = simulator.get_integrator()
    derivatives = integrator.get_num_derivative_evaluations()
    return seconds / wall, integrator.get_num_steps_taken(), derivatives, wall / max(derivatives, 1) * 1e6


def rdd2(x0, command, seconds):
    plant = qt.QuadrotorPlant(RDD2, x0)
    context = plant.CreateDefaultContext()
    plant.rotor_command_port.FixValue(context, np.asarray(command, dtype=float))
    return run(plant, context, seconds)


def cubs2_level(seconds):
    plant = FixedWingPlant(CUBS2)
    trim = trim_level_flight(plant, 5.0, altitude_m=20.0)
    context = plant.CreateDefaultContext()
    context.SetContinuousState(trim.state)
    plant.controls_port.FixValue(context, trim.controls)
    return run(plant, context, seconds)


def main() -> None:
    hover_command = np.full(4, RDD2.hover_rotor_speed_rad_s / RDD2.max_rotor_speed_rad_s)
    cases = [
        ("RDD2 hover, 3 s", lambda: rdd2(qt.hover_state(RDD2), hover_command, 3.0)),
        ("RDD2 landing from 1 m, 3 s", lambda: rdd2(qt.initial_state(RDD2, (0.0, 0.0, 1.1)), np.zeros(4), 3.0)),
        ("CUBS2 level flight at 5 m/s, 5 s", lambda: cubs2_level(5.0)),
    ]
    results = [(name, *case()) for name, case in cases]
    base = results[0][1]
    print(f"{'case':<36} {'RTF':>7} {'ratio':>6} {'steps':>7} {'derivs':>7} {'us/deriv':>9}")
    for name, rtf, steps, derivs, us in results:
        print(f"{name:<36} {rtf:7.2f} {rtf / base:6.2f} {steps:7d} {derivs:7d} {us:9.1f}")


if __name__ == "__main__":
    main()
