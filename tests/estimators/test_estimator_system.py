"""The estimator LeafSystem in a Drake diagram: ports, periodic tick, each sample fused once (by sequence), outputs
equal to the bare estimator fed the same records, unconnected sensors, reset, and the fixed-lag wrapper."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from estimators import eskf, ukf
from estimators.config import EstimatorConfig, InitialVariances
from estimators.fixed_lag import FIXED_LAG_STATUS, FixedLagEstimator
from estimators.records import NO_FLOW, NO_GPS, NO_MOCAP, GpsRecord, ImuRecord
from estimators.status import ESTIMATOR_STATUS, EstimatorStatus
from estimators.system import StrapdownEstimatorSystem
from systems import avionics

T_EST = 0.02
T_IMU = 0.01
T_GPS = 0.1


def imu_sample(k: int) -> np.ndarray:
    w = 0.01 * np.array([np.sin(k * 0.1), np.cos(k * 0.07), 0.5])
    return avionics.IMU_SAMPLE.pack(timestamp_s=k * T_IMU, valid=1.0, sequence=k, angular_velocity_body=w,
                                    specific_force_body=[0.0, 0.0, 9.81])


def gps_sample(j: int) -> np.ndarray:
    return avionics.GPS_SAMPLE.pack(
        timestamp_s=j * T_GPS, valid=1.0 if j > 0 else 0.0, sequence=j, position_valid=1.0, velocity_valid=1.0,
        geodetic=[40.4, -86.9, 180.0], position_world=[0.05 * j, 0.0, 0.0], velocity_world=[0.5, 0.0, 0.0],
        position_covariance_world=0.01 * np.eye(3).ravel(), velocity_covariance_world=0.01 * np.eye(3).ravel())


class SampleSource(LeafSystem):
    """Holds sample ``floor(t / period)`` (a zero-order hold of a precomputed stream, sequence = index)."""

    def __init__(self, layout, make, period):
        super().__init__()
        self.make, self.period = make, period
        self.DeclareVectorOutputPort(layout.name, BasicVector(layout.size), self._calc)

    def _calc(self, context, output):
        output.SetFromVector(self.make(int(np.floor(context.get_time() / self.period + 1e-9))))


def build(backend, gps=True):
    b = DiagramBuilder()
    est = b.AddNamedSystem("estimator", StrapdownEstimatorSystem(backend))
    imu = b.AddSystem(SampleSource(avionics.IMU_SAMPLE, imu_sample, T_IMU))
    b.Connect(imu.get_output_port(0), est.GetInputPort("imu_sample"))
    if gps:
        g = b.AddSystem(SampleSource(avionics.GPS_SAMPLE, gps_sample, T_GPS))
        b.Connect(g.get_output_port(0), est.GetInputPort("gps_sample"))
    return b.Build(), est


def config():
    return EstimatorConfig(sample_period_s=T_EST, gravity_world_m_s2=(0.0, 0.0, -9.81),
                           initial_variances=InitialVariances(0.04, 0.01, 0.0076, 1e-5, 1e-3))


def simulate(diagram, est, t_end):
    sim = Simulator(diagram)
    sim.AdvanceTo(t_end)
    ctx = est.GetMyContextFromRoot(sim.get_context())
    return sim, ctx


def replay_bare(backend, ticks: int, gps=True):
    """The records the system builds at tick n (t = n T_EST), fed to a bare estimator."""
    last_gps = None
    out = None
    for n in range(ticks):
        t = n * T_EST
        imu = ImuRecord.from_sample(imu_sample(int(np.floor(t / T_IMU + 1e-9))), True)
        g = NO_GPS
        if gps:
            j = int(np.floor(t / T_GPS + 1e-9))
            g = GpsRecord.from_sample(gps_sample(j), j != last_gps)
            last_gps = j
        out = backend.tick(False, imu, gps=g)
    return out


def test_ports_and_declared_period():
    est = StrapdownEstimatorSystem(eskf.EskfEstimator(config()))
    inputs = [est.get_input_port(i).get_name() for i in range(est.num_input_ports())]
    outputs = [est.get_output_port(i).get_name() for i in range(est.num_output_ports())]
    assert inputs == ["imu_sample", "mocap_sample", "gps_sample", "optical_flow_sample", "reset"]
    assert outputs == ["navigation_estimate", "estimator_status", "navigation_covariance_local", "imu_bias_estimate",
                       "fixed_lag_status"]
    assert est.GetOutputPort("navigation_estimate").size() == avionics.NAVIGATION_ESTIMATE.size
    assert est.GetOutputPort("estimator_status").size() == ESTIMATOR_STATUS.size
    assert est.period_s == T_EST  # the tick count of the simulations below checks the event itself
    ctx = est.CreateDefaultContext()
    v = avionics.NAVIGATION_ESTIMATE.unpack(est.GetOutputPort("navigation_estimate").Eval(ctx))
    assert v.valid == 0.0 and np.array_equal(v.attitude, [1, 0, 0, 0]) and np.all(v.position_world == 0)
    np.testing.assert_array_equal(est.GetOutputPort("fixed_lag_status").Eval(ctx), 0.0)  # not a fixed-lag backend
    with pytest.raises(ValueError, match="backend"):
        StrapdownEstimatorSystem(object())


@pytest.mark.parametrize("cls", [eskf.EskfEstimator, ukf.UkfEstimator])
def test_each_sample_fused_once_and_outputs_match_the_bare_estimator(cls):
    diagram, est = build(cls(config()))
    sim, ctx = simulate(diagram, est, 1.0)
    status = EstimatorStatus.from_vector(est.GetOutputPort("estimator_status").Eval(ctx))
    estimate = est.GetOutputPort("navigation_estimate").Eval(ctx)
    ticks = int(avionics.NAVIGATION_ESTIMATE.unpack(estimate).sequence)
    assert ticks in (50, 51)  # t = 0, 0.02, ..., 1.0 (the event at exactly t_end may be pending)
    # GPS sequences 1 .. seen at 0.1 s; one fusion each although every tick presents the held sample
    gps_seen = int(np.floor((ticks - 1) * T_EST / T_GPS + 1e-9))
    assert status.accepted_counts[2] == gps_seen  # sequence 0 is invalid (no fix yet)
    assert status.invalid_counts[2] == 1
    assert status.accepted_counts[0] == ticks - 1  # every tick after the initialisation predicted
    bare_est, bare_status = replay_bare(cls(config()), ticks)
    assert np.max(np.abs(estimate - bare_est)) < 1e-12
    assert status == bare_status
    cov = est.GetOutputPort("navigation_covariance_local").Eval(ctx).reshape(6, 6)
    assert np.allclose(cov, cov.T) and np.all(np.linalg.eigvalsh(cov) > 0)
    assert est.GetOutputPort("imu_bias_estimate").size() == 6


def test_unconnected_aiding_ports_read_as_silent_sources():
    diagram, est = build(eskf.EskfEstimator(config()), gps=False)
    sim, ctx = simulate(diagram, est, 0.5)
    status = EstimatorStatus.from_vector(est.GetOutputPort("estimator_status").Eval(ctx))
    assert status.accepted_counts[1:] == (0, 0, 0) and status.invalid_counts == (0, 0, 0, 0)
    assert status.anchor_source == 0 and status.initialized


def test_reset_port_reinitialises():
    b = DiagramBuilder()
    backend = eskf.EskfEstimator(config())
    est = b.AddSystem(StrapdownEstimatorSystem(backend))
    imu = b.AddSystem(SampleSource(avionics.IMU_SAMPLE, imu_sample, T_IMU))
    b.Connect(imu.get_output_port(0), est.GetInputPort("imu_sample"))
    reset = b.AddSystem(ConstantVectorSource([1.0]))
    b.Connect(reset.get_output_port(0), est.GetInputPort("reset"))
    sim, ctx = simulate(b.Build(), est, 0.2)
    status = EstimatorStatus.from_vector(est.GetOutputPort("estimator_status").Eval(ctx))
    assert status.initialized and not status.prediction_accepted and status.accepted_counts[0] == 0


def test_fixed_lag_backend_in_the_system():
    backend = FixedLagEstimator(eskf.EskfEstimator(config()))
    diagram, est = build(backend)
    assert est.GetOutputPort("fixed_lag_status").size() == FIXED_LAG_STATUS.size
    sim, ctx = simulate(diagram, est, 0.6)
    fl = FIXED_LAG_STATUS.unpack(est.GetOutputPort("fixed_lag_status").Eval(ctx))
    assert fl.buffered_tick_count == backend.window_ticks + 1
    estimate = est.GetOutputPort("navigation_estimate").Eval(ctx)
    ticks = int(avionics.NAVIGATION_ESTIMATE.unpack(estimate).sequence)
    # capture times are on the tick grid: no replay, same numbers as the bare filter
    assert np.max(np.abs(estimate - replay_bare(eskf.EskfEstimator(config()), ticks)[0])) < 1e-12


def test_two_contexts_share_one_backend_object():
    backend = eskf.EskfEstimator(config())
    diagram, est = build(backend)
    s1 = Simulator(diagram)
    s1.AdvanceTo(0.3)
    s2 = Simulator(diagram)
    s2.AdvanceTo(0.1)
    s1.AdvanceTo(0.6)
    c1 = est.GetMyContextFromRoot(s1.get_context())
    e1 = est.GetOutputPort("navigation_estimate").Eval(c1)
    ticks = int(avionics.NAVIGATION_ESTIMATE.unpack(e1).sequence)
    assert np.max(np.abs(e1 - replay_bare(eskf.EskfEstimator(config()), ticks)[0])) < 1e-12
