"""Sensor benchmarks: microseconds per sample for each sensor, as a pure model call and as a Drake update,
the noise generator per deviate, and the RDD2 hover with and without the full sensor suite.

Ratios are to the IMU update in the same process (the IMU is the highest-rate sensor: up to 1 kHz in
missions). "Drake update" is the wall time of a simulation that holds only a constant truth source and the
sensor, divided by the number of updates: it includes Drake's event dispatch and the input evaluation.
Nothing here asserts a time. Run: ``.venv/bin/python bench/sensors.py``.
"""

from __future__ import annotations

import time

import _harness

_harness.drop_script_dir()

import numpy as np  # noqa: E402
from pydrake.systems.analysis import Simulator  # noqa: E402
from pydrake.systems.framework import DiagramBuilder  # noqa: E402
from pydrake.systems.primitives import ConstantVectorSource  # noqa: E402

from geometry.geodesy import GeodeticOrigin  # noqa: E402
from systems import noise  # noqa: E402
from systems.sensor_config import GpsConfig  # noqa: E402
from systems.sensor_models import GpsModel, ImuModel, MocapModel, OpticalFlowModel  # noqa: E402
from systems.sensor_suite import SensorSuite  # noqa: E402
from systems.sensor_systems import GpsSensor, ImuSensor, MocapSensor, OpticalFlowSensor, add_sensors  # noqa: E402
from systems.simulation import make_simulator  # noqa: E402
from systems.truth_navigation import TruthNavigation  # noqa: E402
from vehicles.rdd2.params import RDD2  # noqa: E402
from vehicles.templates import quadrotor as qt  # noqa: E402

SEED = 20260818
"""The RDD2 missions' noise seed (rdd2.md §7.1)."""
ORIGIN = GeodeticOrigin(40.4237, -86.9212, 180.0)
"""The RDD2 missions' geodetic origin (rdd2.md §7.1)."""
TRUTH = [0.3, -0.2, 2.0, 1.0, 0.5, -0.1, 0.99, 0.05, -0.08, 0.1, 0.1, -0.2, 0.3]
FORCE = [0.1, -0.2, 9.8]


def rdd2_suite(**kw) -> SensorSuite:
    """A suite with the RDD2 missions' seed and GPS origin."""
    return SensorSuite(**{"seed": SEED, "gps": GpsConfig(origin=ORIGIN), **kw})


def model_us(model, number: int = 2000) -> float:
    internal = model.initial_internal().tolist()
    return _harness.per_call_us(lambda: model.step(0.1, 3.0, internal, TRUTH, FORCE), number)


def drake_update_us(make_system, seconds: float, repeat: int = 3) -> float:
    """Best-of-``repeat`` wall microseconds per periodic update of ``make_system()`` fed by constant truth."""
    best = float("inf")
    for _ in range(repeat):
        system = make_system()
        builder = DiagramBuilder()
        builder.AddSystem(system)
        truth = builder.AddSystem(ConstantVectorSource(np.array(TRUTH)))
        builder.Connect(truth.get_output_port(), system.state_port)
        extra = getattr(system, "extra_input_port", None) or getattr(system, "specific_force_body_port", None)
        if extra is not None:
            force = builder.AddSystem(ConstantVectorSource(np.array(FORCE)))
            builder.Connect(force.get_output_port(), extra)
        simulator = Simulator(builder.Build())
        simulator.AdvanceTo(0.0)
        start = time.perf_counter()
        simulator.AdvanceTo(seconds)
        wall = time.perf_counter() - start
        best = min(best, wall / round(seconds / system.period_s) * 1e6)
    return best


def hover_rtf(with_sensors: bool, seconds: float = 2.0) -> float:
    builder = DiagramBuilder()
    plant = builder.AddSystem(qt.QuadrotorPlant(RDD2, qt.hover_state(RDD2)))
    command = builder.AddSystem(ConstantVectorSource(np.full(4, RDD2.hover_command)))
    builder.Connect(command.get_output_port(), plant.rotor_command_port)
    if with_sensors:
        add_sensors(builder, plant, rdd2_suite())
    simulator = make_simulator(builder.Build())
    start = time.perf_counter()
    simulator.AdvanceTo(seconds)
    return seconds / (time.perf_counter() - start)


def main() -> None:
    suite = rdd2_suite()
    imu_model = model_us(ImuModel(suite))
    imu_drake = drake_update_us(lambda: ImuSensor(suite), 5.0)
    rows = [("ImuModel.step (12 deviates)", imu_model, imu_drake),
            ("ImuSensor Drake update", imu_drake, imu_drake)]
    for name, model_cls, system_cls in (("Gps", GpsModel, GpsSensor), ("Mocap", MocapModel, MocapSensor),
                                        ("OpticalFlow", OpticalFlowModel, OpticalFlowSensor)):
        rows.append((f"{name}Model.step", model_us(model_cls(suite)), imu_drake))
        rows.append((f"{name}Sensor Drake update", drake_update_us(lambda: system_cls(suite), 5.0), imu_drake))
    rows.append(("TruthNavigation Drake update", drake_update_us(lambda: TruthNavigation(0.005), 5.0), imu_drake))
    quiet = rdd2_suite(enable_sensor_noise=False)
    rows.append(("ImuModel.step, noise disabled", model_us(ImuModel(quiet)), imu_drake))
    rows.append(("standard_normal (one deviate, checked)", _harness.per_call_us(
        lambda: noise.standard_normal(SEED, 9, 12345), 20000), imu_drake))
    source = noise.NormalSource(SEED, (9, 10, 11, 12, 13, 14))
    rows.append(("NormalSource.draw (6 channels)", _harness.per_call_us(lambda: source.draw(12345), 20000),
                 imu_drake))
    rows.append(("standard_normals, 1e5 deviates (per deviate)", _harness.per_call_us(
        lambda: noise.standard_normals(SEED, 9, np.arange(100000)), 5) / 1e5, imu_drake))
    _harness.print_table(rows, "ImuSensor Drake update")
    bare, full = hover_rtf(False), hover_rtf(True)
    print(f"\nRDD2 hover, 2 s: {bare:.1f}x real time bare, {full:.1f}x with IMU 100 Hz, GPS 50 Hz, mocap 100 Hz, "
          f"flow 100 Hz (ratio {full / bare:.2f})")


if __name__ == "__main__":
    main()
