"""Estimator micro-benchmarks: microseconds per prediction and per correction for the ESKF and the UKF, whole
ticks, the fixed-lag wrapper, and the whole estimator update of the missions; ratios against one ESKF
prediction measured in the same process.

The mission rows replay the estimator inputs of the first seconds of each RDD2 mission (captured once by
flying it) through a fresh :class:`estimators.system.StrapdownEstimatorSystem` and time its periodic update
(system shell and backend tick: what the simulator pays per estimator tick). To compare two trees, run
this file with the other tree first on the path (``PYTHONPATH=<tree> python bench/estimators.py``).

Run: ``make bench`` or ``.venv/bin/python bench/estimators.py [--mission-seconds S]`` (0 skips the mission
rows). Nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import time

import _harness

_harness.drop_script_dir()

import numpy as np  # noqa: E402

from estimators import eskf, ukf  # noqa: E402
from estimators.config import EstimatorConfig, InitialVariances  # noqa: E402
from estimators.fixed_lag import FixedLagEstimator  # noqa: E402
from estimators.records import GpsRecord, ImuRecord, MocapRecord, OpticalFlowRecord  # noqa: E402
from estimators.strapdown import EstimatorState  # noqa: E402

per_call_us = _harness.per_call_us


def _config() -> EstimatorConfig:
    return EstimatorConfig(sample_period_s=0.01, gravity_world_m_s2=(0.0, 0.0, -9.81),
                           initial_position_world_m=(0.0, 0.0, 2.0),
                           initial_velocity_world_m_s=(1.0, 0.0, 0.0),
                           initial_variances=InitialVariances(0.04, 0.01, 0.0076, 1e-5, 1e-3))


IMU = ImuRecord(0.0, True, True, angular_velocity_body=[0.02, -0.01, 0.05], specific_force_body=[0.1, -0.2, 9.8])
GPS = GpsRecord(0.0, True, True, True, True, position_world=[0.05, -0.02, 2.01], velocity_world=[1.0, 0.01, 0.0], position_covariance_world=0.25 * np.eye(3),
                velocity_covariance_world=0.01 * np.eye(3))
MOCAP = MocapRecord(0.0, True, True, position_world=[0.01, 0.0, 2.0], attitude=[1.0, 0.0, 0.0, 0.01], position_covariance_world=1e-4 * np.eye(3), attitude_covariance_body=1e-4 * np.eye(3))
FLOW = OpticalFlowRecord(0.0, True, True, velocity_body=[0.98, 0.01], velocity_covariance_body=0.01 * np.eye(2), ground_distance_m=2.0, ground_distance_variance_m2=0.0025, integration_time_s=0.01, quality=1.0)


def _warm(f) -> EstimatorState:
    f.step(False, IMU)
    for _ in range(20):
        f.step(False, IMU, gps=GPS)
    return f.snapshot()


def _rows(cls, base_us: float, number: int):
    f = cls(_config())
    s = _warm(f)
    name = cls.name

    def predict():
        f.restore(s)
        f.predict(IMU)

    def correct(rec, mode=None):
        def go():
            f.restore(s)
            f.correct(rec, mode=mode)
        return go

    def tick(**kw):
        def go():
            f.restore(s)
            f.step(False, IMU, **kw)
        return go

    def publish():
        f.restore(s)
        f.tick(False, IMU, gps=GPS)

    rows = [
        (f"{name} predict", predict),
        (f"{name} correct GPS joint (6 rows)", correct(GPS, "joint")),
        (f"{name} correct GPS position (3 rows)", correct(GPS, "position")),
        (f"{name} correct mocap (6 rows)", correct(MOCAP)),
        (f"{name} correct optical flow (3 rows)", correct(FLOW)),
        (f"{name} step, IMU only", tick()),
        (f"{name} step, IMU + GPS", tick(gps=GPS)),
        (f"{name} tick, IMU + GPS + publication", publish),
    ]
    return [(label, per_call_us(fn, number), base_us) for label, fn in rows]


def _fixed_lag_rows(cls, base_us: float, number: int):
    """A wrapper tick whose GPS record is 100 ms (10 ticks) late: one replay of 11 backend ticks."""
    w = FixedLagEstimator(cls(_config()))
    for n in range(30):
        w.tick(False, IMU)
    s = w.snapshot()
    late = GpsRecord(20 * 0.01, True, True, True, True, position_world=GPS.position_world, velocity_world=GPS.velocity_world,
                     position_covariance_world=GPS.position_covariance_world, velocity_covariance_world=GPS.velocity_covariance_world)

    def replay():
        w.restore(s)
        w.tick(False, IMU, gps=late)

    def plain():
        w.restore(s)
        w.tick(False, IMU)

    return [(f"fixed-lag({cls.name}) tick, no replay", per_call_us(plain, number), base_us),
            (f"fixed-lag({cls.name}) tick, 100 ms late GPS (11 ticks)", per_call_us(replay, max(number // 10, 3)),
             base_us)]


MISSIONS = ("eskf_gps", "eskf_optical_flow", "ukf_gps", "ukf_optical_flow", "truth")
"""The RDD2 missions whose estimator update is timed (``truth``: the estimator on the IMU alone, 100 Hz)."""


def _captured_inputs(name: str, seconds: float):
    """``(backend, rows)``: the estimator backend of the first ``seconds`` of RDD2 mission ``name`` and, per
    estimator tick, ``{input port: vector}`` of its connected inputs (the mission flown once)."""
    from diagrams import flight
    from estimators.system import StrapdownEstimatorSystem
    from vehicles import missions

    rows = []
    original = StrapdownEstimatorSystem._update

    def recording(self, context, state):
        rows.append({port.get_name(): np.array(port.Eval(context)) for port in self.sensor_ports.values()
                     if port.HasValue(context)})
        return original(self, context, state)

    StrapdownEstimatorSystem._update = recording  # the periodic event binds the method when the system is built
    try:
        flown = flight.fly(missions.mission("rdd2", name), duration_s=seconds)
    finally:
        StrapdownEstimatorSystem._update = original
    return flown.built.systems["estimator"].backend, rows


def _update_us(backend_factory, rows, repeat: int = 3) -> float:
    """Best-of-``repeat`` microseconds per periodic update of a fresh estimator system replaying ``rows``."""
    from estimators.system import StrapdownEstimatorSystem

    best = float("inf")
    for _ in range(repeat):
        system = StrapdownEstimatorSystem(backend_factory())
        context = system.CreateDefaultContext()
        state = context.get_mutable_state()
        ports = {name: system.GetInputPort(name) for name in rows[0]}
        total = 0.0
        for row in rows:
            for name, port in ports.items():
                port.FixValue(context, row[name])
            start = time.perf_counter()
            system._update(context, state)
            total += time.perf_counter() - start
        best = min(best, total / len(rows) * 1e6)
    return best


def _mission_rows(base_us: float, seconds: float):
    rows = []
    for name in MISSIONS:
        backend, inputs = _captured_inputs(name, seconds)
        config, kind = backend.config, type(backend)
        hz = round(1.0 / backend.sample_period_s)
        rows.append((f"estimator update, rdd2 {name} ({hz} Hz)", _update_us(lambda: kind(config), inputs), base_us))
        if name == "eskf_gps":
            rows.append((f"estimator update, rdd2 {name}, fixed-lag",
                         _update_us(lambda: FixedLagEstimator(kind(config)), inputs), base_us))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mission-seconds", type=float, default=10.0,
                        help="simulated seconds of each mission whose estimator inputs are replayed (0: none)")
    args = parser.parse_args()
    f = eskf.EskfEstimator(_config())
    s = _warm(f)
    x, P = s.nominal, s.covariance
    GQG = eskf.input_noise_covariance(f.config.process_noise)
    g = f.config.gravity_world_m_s2
    w, a = IMU.angular_velocity_body, IMU.specific_force_body
    base = per_call_us(lambda: eskf.predict(x, P, w, a, g, 0.01, GQG), 3000)
    pure = [
        ("eskf.predict (pure function, baseline)", base, base),
        ("eskf.predict_nominal (exp_mixed)", per_call_us(lambda: eskf.predict_nominal(x, w, a, g, 0.01), 3000), base),
        ("ukf.predict (pure function, 31 points)", per_call_us(lambda: ukf.predict(x, P, w, a, g, 0.01, GQG), 300),
         base),
    ]
    rows = pure + _rows(eskf.EskfEstimator, base, 1000) + _rows(ukf.UkfEstimator, base, 200)
    rows += _fixed_lag_rows(eskf.EskfEstimator, base, 200) + _fixed_lag_rows(ukf.UkfEstimator, base, 50)
    if args.mission_seconds > 0:
        rows += _mission_rows(base, args.mission_seconds)
    _harness.print_table(rows, "one ESKF predict")


if __name__ == "__main__":
    main()
