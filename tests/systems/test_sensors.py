"""Sensors: truth readings without noise, declared-covariance noise statistics per channel, determinism in two
runs and two processes, sample timing and sequence in a Drake simulation of the hovering RDD2, faults, the
truth navigation record, and bad input."""

import dataclasses
import hashlib
import math
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from geometry.geodesy import GeodeticOrigin
from systems import avionics
from systems.sensor_config import GpsConfig, ImuConfig, MocapConfig, OpticalFlowConfig
from systems.sensor_models import GpsModel, ImuModel, MocapModel, OpticalFlowModel
from systems.sensor_registry import CHANNELS, MEASUREMENT_NAMES, MODELS, SENSOR_NAMES, SENSORS, ChannelMap
from systems.sensor_suite import Fault, SensorSuite
from systems.sensor_systems import add_sensors
from systems.simulation import make_simulator
from systems.truth_navigation import TruthNavigation, truth_navigation
from truths import Rx, Ry, Rz, axis_angle_quaternion, hamilton, quat_to_matrix
from vehicles.rdd2.params import RDD2
from vehicles.templates import quadrotor as qt

ROOT = Path(__file__).resolve().parents[2]
G = 9.80665
SEED = 20260818
"""The RDD2 missions' noise seed (rdd2.md §7.1; ``vehicles.rdd2.params.SEED``)."""
ORIGIN = GeodeticOrigin(40.4237, -86.9212, 180.0)
"""The RDD2 missions' geodetic origin (rdd2.md §7.1; ``vehicles.rdd2.params.MISSION_ORIGIN``)."""


def rdd2_suite(**kw) -> SensorSuite:
    """A suite with the RDD2 missions' seed and GPS origin (given explicitly: systems has no vehicle data)."""
    kw.setdefault("seed", SEED)
    kw.setdefault("gps", GpsConfig(origin=ORIGIN))
    return SensorSuite(**kw)


QUIET = rdd2_suite(enable_sensor_noise=False)
N = 5000


def quat_of(R):
    """Unit quaternion (w >= 0) of a rotation matrix, by the trace formula (valid away from 180 deg)."""
    w = 0.5 * math.sqrt(1.0 + np.trace(R))
    return np.array([w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w)])


def rotation_vector(q):
    """Rotation vector of a unit quaternion (w >= 0 branch)."""
    q = np.asarray(q) * (1 if q[0] >= 0 else -1)
    s = np.linalg.norm(q[1:])
    return np.zeros(3) if s == 0 else 2 * math.atan2(s, q[0]) * q[1:] / s


R_TILT = Rz(0.6) @ Ry(0.12) @ Rx(-0.08)
Q_TILT = quat_of(R_TILT)
V_BODY = np.array([1.0, 0.5, -0.1])
OMEGA = np.array([0.1, -0.2, 0.3])
TRUTH = np.concatenate([[0.3, -0.2, 2.0], V_BODY, Q_TILT, OMEGA])
FORCE = np.array([0.1, -0.2, 9.8])


# --- noiseless readings --------------------------------------------------------------------------


def test_noiseless_samples_read_the_truth():
    imu = ImuModel(QUIET).sample(3, TRUTH, FORCE)
    r = avionics.IMU_SAMPLE.unpack(imu)
    assert (r.timestamp_s, r.valid, r.sequence) == (pytest.approx(0.03), 1.0, 4.0)
    np.testing.assert_array_equal(r.angular_velocity_body, OMEGA)
    np.testing.assert_array_equal(r.specific_force_body, FORCE)

    g = avionics.GPS_SAMPLE.unpack(GpsModel(QUIET).sample(0, TRUTH))
    np.testing.assert_array_equal(g.position_world, TRUTH[:3])
    np.testing.assert_allclose(g.velocity_world, R_TILT @ V_BODY, atol=1e-15)
    assert (g.valid, g.position_valid, g.velocity_valid) == (1.0, 1.0, 1.0)
    np.testing.assert_array_equal(g.position_covariance_world, 0.25 * np.eye(3).ravel())
    np.testing.assert_array_equal(g.velocity_covariance_world, 0.01 * np.eye(3).ravel())

    m = avionics.MOCAP_SAMPLE.unpack(MocapModel(QUIET).sample(0, TRUTH))
    np.testing.assert_array_equal(m.position_world, TRUTH[:3])
    np.testing.assert_allclose(m.attitude, Q_TILT, atol=1e-15)

    f = avionics.OPTICAL_FLOW_SAMPLE.unpack(OpticalFlowModel(QUIET).sample(0, TRUTH))
    b = R_TILT @ [0, 0, -1.0]
    assert f.ground_distance_m == pytest.approx(-2.0 / b[2], rel=1e-14)
    np.testing.assert_allclose(f.velocity_body, V_BODY[:2], atol=1e-13)
    assert (f.valid, f.quality, f.integration_time_s, f.ground_distance_variance_m2) == (1.0, 1.0, 0.01, 0.0025)
    np.testing.assert_array_equal(f.velocity_covariance_body, [0.01, 0, 0, 0.01])


def test_imu_biases_stay_at_their_initial_values_without_noise():
    suite = dataclasses.replace(QUIET, imu=ImuConfig(initial_gyro_bias_rad_s=(0.01, 0, 0),
                                                        initial_accel_bias_m_s2=(0, 0, -0.2)))
    model = ImuModel(suite)
    internal = model.initial_internal().tolist()
    for k in range(5):
        rec, internal = model.step(k * 0.01, float(k), internal, TRUTH.tolist(), FORCE.tolist())
    assert internal == [5.0, 0.01, 0, 0, 0, 0, -0.2]
    np.testing.assert_allclose(rec[3:9], [*(OMEGA + [0.01, 0, 0]), *(FORCE + [0, 0, -0.2])], rtol=1e-15)


def test_gps_geodetic_round_trips_through_the_mission_origin():
    origin = ORIGIN
    model = GpsModel(rdd2_suite())
    worst = 0.0
    for k, p in enumerate(([0.0, 0.0, 0.0], [4.0, 4.0, 2.0], [-350.0, 1200.0, 35.0], [25e3, -4e4, 800.0])):
        truth = TRUTH.copy()
        truth[:3] = p
        g = avionics.GPS_SAMPLE.unpack(model.sample(k, truth))
        back = origin.to_enu(*g.geodetic)
        worst = max(worst, float(np.max(np.abs(np.subtract(back, g.position_world)))))
        # ... and agrees with the origin's own closed-form inverse.
        ref = origin.to_geodetic(*g.position_world)
        np.testing.assert_allclose(g.geodetic[:2], ref[:2], rtol=0, atol=1e-13)  # degrees: 11 nm
        assert g.geodetic[2] == pytest.approx(ref[2], abs=1e-8)
    assert worst < 1e-8  # the brief asks 1e-6 m
    # A second origin, far from the first: the field follows the configured origin.
    far = GeodeticOrigin(-33.9, 151.2, 40.0)
    g = avionics.GPS_SAMPLE.unpack(GpsModel(dataclasses.replace(QUIET, gps=GpsConfig(origin=far))).sample(0, TRUTH))
    np.testing.assert_allclose(far.to_enu(*g.geodetic), TRUTH[:3], atol=1e-8)


def test_mocap_quaternion_sign_is_canonical():
    truth = TRUTH.copy()
    truth[6:10] = -Q_TILT  # the same rotation, w < 0
    for suite in (QUIET, rdd2_suite()):
        model = MocapModel(suite)
        for k in range(50):
            q = avionics.MOCAP_SAMPLE.unpack(model.sample(k, truth)).attitude
            assert q[0] >= 0.0 and q @ q == pytest.approx(1.0, abs=1e-15)
    q = avionics.MOCAP_SAMPLE.unpack(MocapModel(QUIET).sample(0, truth)).attitude
    np.testing.assert_allclose(q, Q_TILT, atol=1e-15)


def test_tilted_plane_in_the_flow_sensor():
    # Plane z = x tan(a) + 0.5 (normal not unit on purpose), level vehicle at (x0, 0, h).
    a, x0, h = 0.3, 1.2, 3.0
    cfg = OpticalFlowConfig(plane_normal=(-2 * math.sin(a), 0.0, 2 * math.cos(a)),
                            plane_offset_m=2 * 0.5 * math.cos(a))
    truth = np.concatenate([[x0, 0.0, h], [0.8, -0.3, 0.0], [1, 0, 0, 0], [0, 0, 0]])
    model = OpticalFlowModel(dataclasses.replace(QUIET, optical_flow=cfg))
    f = avionics.OPTICAL_FLOW_SAMPLE.unpack(model.sample(0, truth))
    rho = (h - 0.5 - x0 * math.tan(a)) * math.cos(a) / math.cos(a)  # level: the vertical gap to the plane
    assert f.ground_distance_m == pytest.approx(rho, rel=1e-14)
    np.testing.assert_allclose(f.velocity_body, [0.8, -0.3], atol=1e-14)
    # The flat default gives another range: the tilt is not ignored.
    flat = avionics.OPTICAL_FLOW_SAMPLE.unpack(OpticalFlowModel(QUIET).sample(0, truth))
    assert flat.ground_distance_m == pytest.approx(h)


def test_pure_rotation_gives_zero_compensated_velocity_in_the_sensor():
    truth = np.concatenate([[0.0, 0.0, 2.0], [0, 0, 0], Q_TILT, [0.5, -0.4, 0.8]])
    f = avionics.OPTICAL_FLOW_SAMPLE.unpack(OpticalFlowModel(QUIET).sample(0, truth))
    assert f.valid == 1.0 and np.max(np.abs(f.flow_rate)) > 0.3
    np.testing.assert_allclose(f.velocity_body, 0.0, atol=1e-13)


def test_flow_invalid_when_the_plane_is_not_visible():
    truth = np.concatenate([[0.0, 0.0, 2.0], [1, 0, 0], quat_of(Rx(math.pi / 2)), [0, 0, 0]])
    f = avionics.OPTICAL_FLOW_SAMPLE.unpack(OpticalFlowModel(rdd2_suite()).sample(0, truth))
    assert (f.valid, f.quality, f.ground_distance_m, f.sequence) == (0.0, 0.0, 0.0, 1.0)
    assert f.velocity_body.tolist() == [0.0, 0.0]


# --- noise statistics ----------------------------------------------------------------------------


def whiteness_bound(n: int) -> float:
    return max(0.06, 3.0 / math.sqrt(n - 1))


def noise_residuals(suite):
    """Per-sample noise of every sensor (truth subtracted), whitened-by-construction checks follow."""
    models = {name: cls(suite) for name, cls in MODELS.items()}
    out = {}
    imu = models["imu"]
    internal = imu.initial_internal().tolist()
    white, steps = [], []
    for k in range(N):
        rec, new = imu.step(k * imu.period_s, float(k), internal, TRUTH.tolist(), FORCE.tolist())
        bias = np.array(internal[1:])
        white.append(np.array(rec[3:9]) - np.concatenate([OMEGA, FORCE]) - bias)
        steps.append(np.array(new[1:]) - bias)
        internal = new
    out["imu_white"] = (np.array(white), np.concatenate([np.diag(imu.gyro_covariance), np.diag(imu.accel_covariance)]))
    out["imu_bias_walk"] = (np.array(steps), np.concatenate([np.diag(imu.gyro_walk_covariance),
                                                             np.diag(imu.accel_walk_covariance)]))
    gps = [avionics.GPS_SAMPLE.unpack(models["gps"].sample(k, TRUTH)) for k in range(N)]
    gps_model = models["gps"]
    out["gps"] = (np.array([[*(g.position_world - TRUTH[:3]), *(g.velocity_world - R_TILT @ V_BODY)] for g in gps]),
                  np.concatenate([np.diag(gps_model.position_covariance), np.diag(gps_model.velocity_covariance)]))
    conj = Q_TILT * [1, -1, -1, -1]
    mocap = [avionics.MOCAP_SAMPLE.unpack(models["mocap"].sample(k, TRUTH)) for k in range(N)]
    out["mocap"] = (np.array([[*(m.position_world - TRUTH[:3]), *rotation_vector(hamilton(conj, m.attitude))]
                              for m in mocap]),
                    np.concatenate([np.diag(models["mocap"].position_covariance),
                                    np.diag(models["mocap"].attitude_covariance)]))
    flow = [avionics.OPTICAL_FLOW_SAMPLE.unpack(models["optical_flow"].sample(k, TRUTH)) for k in range(N)]
    rho = -TRUTH[2] / (R_TILT @ [0, 0, -1.0])[2]
    out["optical_flow"] = (np.array([[*(f.velocity_body - V_BODY[:2]), f.ground_distance_m - rho] for f in flow]),
                           np.array([0.01, 0.01, 0.0025]))
    return out


@pytest.fixture(scope="module")
def residuals():
    return noise_residuals(rdd2_suite())


def test_each_noise_channel_has_the_declared_variance(residuals):
    for name, (e, declared) in residuals.items():
        ratio = e.var(axis=0, ddof=1) / declared
        assert np.all((0.7 <= ratio) & (ratio <= 1.3)), (name, ratio)  # the qualification band
        assert np.all(np.abs(ratio - 1.0) < 0.1), (name, ratio)  # 5 standard errors at N = 5000
    # The IMU white noise is sqrt(Q / dt) per sample, the bias step sqrt(Q dt) (rdd2.md §7.4 values).
    assert math.sqrt(residuals["imu_white"][1][0]) == pytest.approx(0.0316227766, rel=1e-9)
    assert math.sqrt(residuals["imu_white"][1][3]) == pytest.approx(0.316227766, rel=1e-9)
    assert residuals["imu_bias_walk"][1].tolist() == pytest.approx([1e-10] * 3 + [1e-8] * 3, rel=1e-12)


def test_noise_is_white_and_channels_are_independent(residuals):
    bound = whiteness_bound(N)
    columns = []
    for name, (e, declared) in residuals.items():
        z = (e - e.mean(axis=0)) / np.sqrt(declared)
        lag1 = np.sum(z[1:] * z[:-1], axis=0) / np.sum(z * z, axis=0)
        assert np.max(np.abs(lag1)) < bound, (name, lag1)
        columns.append(z)
    # Every component of every sensor against every other (27 channels): no shared channel, no correlation.
    c = np.corrcoef(np.hstack(columns).T)
    assert c.shape == (27, 27)
    assert np.max(np.abs(c - np.eye(27))) < bound


def test_full_covariance_is_reproduced():
    sigma = np.array([[0.25, 0.12, 0.0], [0.12, 0.16, -0.05], [0.0, -0.05, 0.36]])
    suite = dataclasses.replace(rdd2_suite(), gps=GpsConfig(origin=ORIGIN, position_covariance_m2=sigma))
    model = GpsModel(suite)
    e = np.array([avionics.GPS_SAMPLE.unpack(model.sample(k, TRUTH)).position_world - TRUTH[:3] for k in range(N)])
    np.testing.assert_allclose(np.cov(e.T), sigma, atol=0.02)
    np.testing.assert_array_equal(avionics.GPS_SAMPLE.unpack(model.sample(0, TRUTH)).position_covariance_world,
                                  sigma.ravel())


def test_the_reference_channel_collision_is_gone():
    channels = [c for chans in CHANNELS.as_dict().values() for c in chans]
    assert len(channels) == len(set(channels)) == 27
    assert CHANNELS.flow_ground_distance == (21,) and CHANNELS.accel_bias_walk[2] == 20
    with pytest.raises(ValueError, match=r"ChannelMap\.flow_ground_distance reuses channel 20 of "
                                         r"ChannelMap\.accel_bias_walk"):
        ChannelMap(flow_ground_distance=(20,))
    with pytest.raises(ValueError, match=r"ChannelMap\.mocap_attitude reuses channel 22 of ChannelMap\.mocap_position"):
        ChannelMap(mocap_attitude=(22, 23, 24), mocap_position=(22, 23, 24))


# --- determinism ---------------------------------------------------------------------------------


def records_digest(suite, count: int = 200) -> str:
    h = hashlib.sha256()
    for name, cls in MODELS.items():
        model = cls(suite)
        internal = model.initial_internal().tolist()
        for k in range(count):
            rec, internal = model.step(k * model.period_s, float(k), internal, TRUTH.tolist(), FORCE.tolist())
            h.update(np.array(rec).tobytes())
    return h.hexdigest()


def test_identical_records_in_two_processes():
    script = ("import sys; sys.path.insert(0, 'tests')\n"
              "from tests.systems.test_sensors import rdd2_suite, records_digest\n"
              "print(records_digest(rdd2_suite()))\n")
    out = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, check=True,
                         timeout=120).stdout.strip()
    here = records_digest(rdd2_suite())
    assert out == here
    assert records_digest(dataclasses.replace(rdd2_suite(), seed=1)) != here


# --- Drake simulation ----------------------------------------------------------------------------


def hover_diagram(suite, truth_period=0.005):
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("plant", qt.QuadrotorPlant(RDD2, qt.hover_state(RDD2)))
    hover_command = RDD2.hover_rotor_speed_rad_s / RDD2.max_rotor_speed_rad_s
    command = builder.AddSystem(ConstantVectorSource(np.full(4, hover_command)))
    builder.Connect(command.get_output_port(), plant.rotor_command_port)
    systems = add_sensors(builder, plant, suite)
    nav = builder.AddNamedSystem("truth_navigation", TruthNavigation(truth_period))
    builder.Connect(plant.GetOutputPort("state"), nav.state_port)
    builder.Connect(plant.GetOutputPort("specific_force_body"), nav.specific_force_body_port)
    systems["truth_navigation"] = nav
    return builder.Build(), plant, systems


def run_hover(suite, times):
    """Post-event records of every sensor at each time in ``times``."""
    diagram, plant, systems = hover_diagram(suite)
    simulator = make_simulator(diagram)
    context = simulator.get_mutable_context()
    rows = []
    for t in times:
        simulator.AdvanceTo(t)
        simulator.AdvancePendingEvents()
        rows.append({name: s.get_output_port().Eval(s.GetMyContextFromRoot(context)).copy()
                     for name, s in systems.items()})
    return rows, plant, simulator


@pytest.fixture(scope="module")
def hover_run():
    times = np.round(np.arange(0.0, 0.2 + 1e-12, 0.0025), 10)
    rows, plant, simulator = run_hover(rdd2_suite(), times)
    return times, rows, plant, simulator


def test_samples_at_their_periods_with_sequence_advancing_once_per_sample(hover_run):
    times, rows, _, _ = hover_run
    periods = {"imu": 0.01, "gps": 0.02, "mocap": 0.01, "optical_flow": 0.01, "truth_navigation": 0.005}
    for name, period in periods.items():
        seqs = np.array([row[name][avionics.SEQUENCE_INDEX] for row in rows])
        stamps = np.array([row[name][avionics.TIMESTAMP_INDEX] for row in rows])
        # Drake ticks at t_k = k * period (floating point): samples taken by t are the k with t_k <= t.
        taken = np.array([sum(1 for k in range(200) if k * period <= t) for t in times])
        np.testing.assert_array_equal(seqs, taken, err_msg=name)
        np.testing.assert_array_equal(stamps, (taken - 1) * period, err_msg=name)
        assert set(np.diff(seqs)) <= {0.0, 1.0}
        assert all(row[name][avionics.VALID_INDEX] == 1.0 for row in rows)


def test_hover_samples_read_the_hovering_plant(hover_run):
    _, rows, plant, simulator = hover_run
    last = rows[-1]
    imu = avionics.IMU_SAMPLE.unpack(last["imu"])
    assert np.max(np.abs(imu.angular_velocity_body)) < 0.2  # sigma 0.032 rad/s + bias
    assert imu.specific_force_body[2] == pytest.approx(G, abs=1.5)  # sigma 0.32 m/s^2
    gps = avionics.GPS_SAMPLE.unpack(last["gps"])
    assert np.linalg.norm(gps.position_world - [0, 0, 10]) < 3.0
    flow = avionics.OPTICAL_FLOW_SAMPLE.unpack(last["optical_flow"])
    assert flow.ground_distance_m == pytest.approx(10.0, abs=0.3)
    nav = avionics.NAVIGATION_ESTIMATE.unpack(last["truth_navigation"])
    np.testing.assert_allclose(nav.position_world, [0, 0, 10], atol=1e-6)
    np.testing.assert_allclose(nav.acceleration_world, 0.0, atol=1e-6)


def test_noiseless_hover_sensors_equal_the_plant_truth():
    rows, plant, simulator = run_hover(QUIET, [0.0, 0.05, 0.1])
    context = plant.GetMyContextFromRoot(simulator.get_context())
    imu = avionics.IMU_SAMPLE.unpack(rows[-1]["imu"])
    np.testing.assert_array_equal(imu.specific_force_body, plant.specific_force_body_port.Eval(context))
    np.testing.assert_array_equal(imu.angular_velocity_body, plant.state_port.Eval(context)[10:13])


def test_imu_at_rest_on_level_ground_reads_plus_g_on_body_z():
    builder = DiagramBuilder()
    x0 = qt.initial_state(RDD2, (0.0, 0.0, RDD2.resting_cg_z_m))
    plant = builder.AddNamedSystem("plant", qt.QuadrotorPlant(RDD2, x0))
    command = builder.AddSystem(ConstantVectorSource(np.zeros(4)))
    builder.Connect(command.get_output_port(), plant.rotor_command_port)
    imu = add_sensors(builder, plant, QUIET, sensors=("imu",))["imu"]
    diagram = builder.Build()
    simulator = make_simulator(diagram)
    simulator.AdvanceTo(0.3)
    simulator.AdvancePendingEvents()
    r = avionics.IMU_SAMPLE.unpack(imu.get_output_port().Eval(imu.GetMyContextFromRoot(simulator.get_context())))
    assert r.sequence == 31 and r.timestamp_s == pytest.approx(0.3)
    np.testing.assert_allclose(r.specific_force_body, [0.0, 0.0, G], atol=1e-9)
    np.testing.assert_allclose(r.angular_velocity_body, 0.0, atol=1e-12)


def test_two_simulations_give_identical_records():
    times = [0.0, 0.033, 0.1]
    a, _, _ = run_hover(rdd2_suite(), times)
    b, _, _ = run_hover(rdd2_suite(), times)
    for ra, rb in zip(a, b):
        for name in ra:
            assert ra[name].tobytes() == rb[name].tobytes(), name


# --- faults ----------------------------------------------------------------------------------------


def run_model(model, count, truth=TRUTH):
    internal = model.initial_internal().tolist()
    record = model.initial_sample().tolist()
    out = []
    for k in range(count):
        new, internal = model.step(k * model.period_s, record[2], internal, truth.tolist(), FORCE.tolist())
        if new is not None:
            record = new
        out.append(np.array(record))
    return np.array(out)


def test_dropout_clears_valid_while_the_sequence_advances():
    faults = (Fault("dropout", "gps", 0.1, 0.2), Fault("dropout", "imu", 0.05, 0.08))
    suite = dataclasses.replace(rdd2_suite(), faults=faults)
    gps = run_model(GpsModel(suite), 15)  # ticks at 0.00, 0.02, ..., 0.28
    t = gps[:, 0]
    inside = (t >= 0.1 - 1e-12) & (t < 0.2 - 1e-12)
    assert inside.sum() == 5
    np.testing.assert_array_equal(gps[:, 1], np.where(inside, 0.0, 1.0))
    np.testing.assert_array_equal(gps[:, 3:5], np.where(inside, 0.0, 1.0)[:, None] * [1, 1])
    np.testing.assert_array_equal(gps[:, 2], np.arange(1, 16))
    # Everything else is what the unfaulted sensor reports.
    clean = run_model(GpsModel(rdd2_suite()), 15)
    np.testing.assert_array_equal(np.delete(gps, [1, 3, 4], axis=1), np.delete(clean, [1, 3, 4], axis=1))
    imu = run_model(ImuModel(suite), 10)
    assert imu[:, 1].tolist() == [1, 1, 1, 1, 1, 0, 0, 0, 1, 1]


def test_freeze_holds_the_record_and_the_sequence():
    suite = dataclasses.replace(rdd2_suite(), faults=(Fault("freeze", "imu", 0.03, 0.06),))
    frozen = run_model(ImuModel(suite), 9)
    clean = run_model(ImuModel(rdd2_suite()), 9)
    seq = frozen[:, 2].tolist()
    assert seq == [1, 2, 3, 3, 3, 3, 4, 5, 6]
    for k in (3, 4, 5):
        np.testing.assert_array_equal(frozen[k], frozen[2])  # timestamp, values: all held
    # The noise index and the bias walk go on underneath: after the freeze the values are the clean ones.
    np.testing.assert_array_equal(frozen[6:, 3:], clean[6:, 3:])
    np.testing.assert_array_equal(frozen[6:, 0], clean[6:, 0])


def test_bias_step_adds_exactly_the_value_in_its_window():
    step = (0.0, 0.0, 0.0, 0.5, 0.0, -1.0)
    suite = dataclasses.replace(rdd2_suite(), faults=(Fault("bias_step", "imu", 0.02, 0.05, step),
                                                         Fault("bias_step", "optical_flow", 0.0, value=0.25)))
    stepped, clean = run_model(ImuModel(suite), 8), run_model(ImuModel(rdd2_suite()), 8)
    diff = stepped[:, 3:9] - clean[:, 3:9]
    for k in range(8):
        np.testing.assert_allclose(diff[k], step if 2 <= k <= 4 else 0.0, atol=1e-14)
    flow, clean_flow = run_model(OpticalFlowModel(suite), 3), run_model(OpticalFlowModel(rdd2_suite()), 3)
    lay = avionics.OPTICAL_FLOW_SAMPLE
    np.testing.assert_allclose(flow[:, lay.slice("velocity_body")] - clean_flow[:, lay.slice("velocity_body")], 0.25)
    np.testing.assert_allclose(flow[:, lay.slice("ground_distance_m")] - clean_flow[:, lay.slice("ground_distance_m")],
                               0.25)
    # A mocap attitude step is a right (body) rotation by the step's rotation vector.
    mocap_step = Fault("bias_step", "mocap", 0.0, value=(0.1, 0, 0, 0, 0.05, 0))
    q = avionics.MOCAP_SAMPLE.unpack(MocapModel(dataclasses.replace(QUIET, faults=(mocap_step,))).sample(0, TRUTH))
    np.testing.assert_allclose(q.position_world, TRUTH[:3] + [0.1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(q.attitude, hamilton(Q_TILT, axis_angle_quaternion([0, 0.05, 0])), atol=1e-15)


def test_nan_burst_poisons_the_measurement_but_not_valid():
    suite = dataclasses.replace(rdd2_suite(), faults=tuple(Fault("nan", s, 0.0, 0.015) for s in SENSOR_NAMES))
    for name, cls in MODELS.items():
        rec = run_model(cls(suite), 3)
        lay = cls.layout
        fields = {"imu": ["angular_velocity_body", "specific_force_body"],
                  "gps": ["geodetic", "position_world", "velocity_world"],
                  "mocap": ["position_world", "attitude"],
                  "optical_flow": ["flow_rate", "velocity_body", "ground_distance_m"]}[name]
        for k, poisoned in ((0, True), (1, name != "gps"), (2, False)):  # GPS ticks at 0, 0.02: only the first
            for f in fields:
                assert np.all(np.isnan(rec[k, lay.slice(f)])) == poisoned, (name, k, f)
            assert rec[k, 1] == 1.0 and rec[k, 2] == k + 1
        assert np.all(np.isfinite(rec[:, lay.slice("timestamp_s")]))


def test_faults_inside_a_drake_simulation():
    faults = (Fault("dropout", "optical_flow", 0.05, 0.08), Fault("freeze", "gps", 0.04, 0.08))
    times = np.round(np.arange(0.0, 0.12 + 1e-12, 0.01), 10)
    rows, _, _ = run_hover(dataclasses.replace(rdd2_suite(), faults=faults), times)
    flow_valid = [row["optical_flow"][avionics.VALID_INDEX] for row in rows]
    assert flow_valid == [1, 1, 1, 1, 1, 0, 0, 0, 1, 1, 1, 1, 1]
    gps_seq = [row["gps"][avionics.SEQUENCE_INDEX] for row in rows]
    assert gps_seq == [1, 1, 2, 2, 2, 2, 2, 2, 3, 3, 4, 4, 5]  # ticks 0.04 and 0.06 frozen


# --- truth navigation ------------------------------------------------------------------------------


def test_truth_navigation_record():
    rec = avionics.NAVIGATION_ESTIMATE.unpack(truth_navigation(0.7, TRUTH, FORCE, G, sequence=3))
    assert (rec.timestamp_s, rec.valid, rec.sequence) == (0.7, 1.0, 3.0)
    np.testing.assert_array_equal(rec.position_world, TRUTH[:3])
    np.testing.assert_allclose(rec.velocity_world, R_TILT @ V_BODY, atol=1e-15)
    np.testing.assert_allclose(rec.acceleration_world, R_TILT @ FORCE + [0, 0, -G], atol=1e-14)
    np.testing.assert_allclose(rec.rotation_world_body.reshape(3, 3), quat_to_matrix(rec.attitude), atol=1e-15)
    np.testing.assert_allclose(rec.rotation_world_body.reshape(3, 3), R_TILT, atol=1e-15)
    roll, pitch, yaw = rec.euler_rpy
    np.testing.assert_allclose(Rz(yaw) @ Ry(pitch) @ Rx(roll), R_TILT, atol=1e-15)
    np.testing.assert_allclose(rec.angular_velocity_world, R_TILT @ OMEGA, atol=1e-15)


def test_continuous_truth_navigation_follows_the_plant():
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("plant", qt.QuadrotorPlant(RDD2, qt.hover_state(RDD2, yaw_rad=0.4)))
    command = builder.AddSystem(ConstantVectorSource(np.full(4, 0.7)))
    builder.Connect(command.get_output_port(), plant.rotor_command_port)
    nav = builder.AddNamedSystem("nav", TruthNavigation(None, RDD2.gravity_m_s2))
    builder.Connect(plant.GetOutputPort("state"), nav.state_port)
    builder.Connect(plant.GetOutputPort("specific_force_body"), nav.specific_force_body_port)
    simulator = make_simulator(builder.Build())
    simulator.AdvanceTo(0.37)
    ctx = simulator.get_context()
    rec = avionics.NAVIGATION_ESTIMATE.unpack(nav.navigation_estimate_port.Eval(nav.GetMyContextFromRoot(ctx)))
    pc = plant.GetMyContextFromRoot(ctx)
    assert rec.timestamp_s == pytest.approx(0.37) and rec.sequence == 0.0
    np.testing.assert_array_equal(rec.position_world, plant.state_port.Eval(pc)[:3])
    np.testing.assert_allclose(rec.velocity_world, plant.world_velocity_port.Eval(pc), atol=1e-15)
    # The kinematic acceleration R f_b + g equals the plant's own vector field: d(R v_b)/dt = R (v_b' + w x v_b).
    x = plant.state_port.Eval(pc)
    dx = plant.EvalTimeDerivatives(pc).CopyToVector()
    R = quat_to_matrix(x[6:10] / np.linalg.norm(x[6:10]))
    np.testing.assert_allclose(rec.acceleration_world, R @ (dx[3:6] + np.cross(x[10:13], x[3:6])), atol=1e-9)
    assert rec.acceleration_world[2] > 0.3  # 0.7 > the hover command 0.6885: climbing
    assert rec.euler_rpy[2] == pytest.approx(0.4, abs=1e-9)


def test_consumer_fuses_each_sample_once():
    # The consumer's rule: fuse when the sequence advances and the sample is valid.
    suite = dataclasses.replace(rdd2_suite(), faults=(Fault("freeze", "gps", 0.04, 0.08),
                                                         Fault("dropout", "gps", 0.12, 0.14)))
    records = run_model(GpsModel(suite), 10)  # ticks 0, 0.02, ..., 0.18
    fused, last = [], 0.0
    for rec in records:
        if avionics.is_new_sample(rec, last):
            fused.append(round(rec[avionics.TIMESTAMP_INDEX], 6))
        last = rec[avionics.SEQUENCE_INDEX]
    assert fused == [0.0, 0.02, 0.08, 0.1, 0.14, 0.16, 0.18]
    assert not avionics.is_new_sample(GpsModel(suite).initial_sample(), 0.0)


def test_parameter_records_are_plain_data():
    suite = rdd2_suite(faults=(Fault("bias_step", "imu", 1.0, 2.0, 0.1),))
    back = pickle.loads(pickle.dumps(suite))
    assert back == suite and hash(back) == hash(suite)
    assert back.optical_flow.plane == suite.optical_flow.plane
    assert rdd2_suite(seed=20260818.0).seed == 20260818
    assert ImuConfig().gyro_noise_density_rad2_s == ((1e-5, 0.0, 0.0), (0.0, 1e-5, 0.0), (0.0, 0.0, 1e-5))
    assert rdd2_suite().faults_of("imu") == ()


# --- bad input -------------------------------------------------------------------------------------


@pytest.mark.parametrize("build, message", [
    (lambda: ImuConfig(period_s=0.0), r"ImuConfig\.period_s must be > 0 s, got 0\.0"),
    (lambda: GpsConfig(origin=ORIGIN, period_s=-0.02), r"GpsConfig\.period_s must be > 0 s, got -0\.02"),
    (lambda: MocapConfig(period_s=math.nan), r"MocapConfig\.period_s must be finite, got nan"),
    (lambda: OpticalFlowConfig(period_s=0), r"OpticalFlowConfig\.period_s must be > 0 s, got 0\.0"),
    (lambda: TruthNavigation(period_s=0.0), r"period_s must be > 0 s, got 0\.0"),
    (lambda: GpsConfig(origin=ORIGIN, position_covariance_m2=[[0.25, 0.5, 0], [0.5, 0.25, 0], [0, 0, 0.25]]),
     r"GpsConfig\.position_covariance_m2 must be positive semi-definite \(m\^2\), got \[\[0\.25, 0\.5, 0\.0\]"),
    (lambda: ImuConfig(gyro_noise_density_rad2_s=-1e-5),
     r"ImuConfig\.gyro_noise_density_rad2_s must be positive semi-definite \(rad\^2/s\).*-1e-05"),
    (lambda: MocapConfig(attitude_covariance_rad2=[[1e-4, 1e-5, 0], [0, 1e-4, 0], [0, 0, 1e-4]]),
     r"MocapConfig\.attitude_covariance_rad2 must be symmetric"),
    (lambda: OpticalFlowConfig(velocity_covariance_m2_s2=[0.01, -0.01]),
     r"OpticalFlowConfig\.velocity_covariance_m2_s2 must be positive semi-definite.*-0\.01"),
    (lambda: OpticalFlowConfig(ground_distance_variance_m2=-0.0025),
     r"OpticalFlowConfig\.ground_distance_variance_m2 must be >= 0 m\^2, got -0\.0025"),
    (lambda: OpticalFlowConfig(plane_normal=(0, 0, 0)),
     r"OpticalFlowConfig\.plane_normal must be a non-zero 3-vector \(world ENU\), got \[0\.0, 0\.0, 0\.0\]"),
    (lambda: OpticalFlowConfig(grid_radius=-0.35), r"OpticalFlowConfig\.grid_radius must be > 0 .*got -0\.35"),
    (lambda: rdd2_suite(seed=-5), r"seed must be an integer in \[0, 18446744073709551615\], got -5"),
    (lambda: rdd2_suite(enable_sensor_noise="yes"), r"SensorSuite\.enable_sensor_noise must be a bool, got 'yes'"),
    (lambda: rdd2_suite(faults=("dropout",)), r"SensorSuite\.faults must hold Fault records, got 'dropout'"),
    (lambda: Fault("glitch", "imu", 0.0), r"Fault\.kind must be one of .* got 'glitch'"),
    (lambda: Fault("dropout", "lidar", 0.0), r"Fault\.sensor must be one of .* got 'lidar'"),
    (lambda: Fault("dropout", "imu", 1.0, 0.5), r"Fault\.end_s must be > start_s = 1\.0 s .* got 0\.5"),
    (lambda: Fault("bias_step", "gps", 0.0, value=(1.0, 2.0)),
     r"Fault\.value of a gps bias_step must have 6 entries .* got \(1\.0, 2\.0\)"),
    (lambda: Fault("bias_step", "imu", 0.0), r"Fault\.value must give the bias step"),
    (lambda: Fault("nan", "imu", 0.0, value=1.0), r"Fault\.value is only for bias_step faults, got 1\.0"),
    (lambda: ChannelMap(imu_gyro=(9, 10)), r"ChannelMap\.imu_gyro must list 3 channels, got \(9, 10\)"),
    (lambda: ChannelMap(imu_gyro=(9, 10, -1)), r"ChannelMap\.imu_gyro must be an integer in \[0, 65535\], got -1"),
])
def test_bad_input_names_the_field_and_value(build, message):
    with pytest.raises(ValueError, match=message):
        build()


# --- the registry and the vehicle data it does not hold --------------------------------------------


def test_registry_drives_the_sensor_tables():
    assert SENSOR_NAMES == ("imu", "gps", "mocap", "optical_flow")
    assert tuple(MODELS) == SENSOR_NAMES and tuple(MEASUREMENT_NAMES) == SENSOR_NAMES
    groups = [g for kind in SENSORS for g in kind.channels]
    assert sorted(groups) == sorted(ChannelMap.SIZES) and sorted(CHANNELS.as_dict()) == sorted(groups)
    assert [f for f in SensorSuite.__dataclass_fields__][:4] == list(SENSOR_NAMES)
    for kind in SENSORS:
        assert kind.model.sensor == kind.name and kind.layout.name == f"{kind.name}_sample"
        assert MEASUREMENT_NAMES[kind.name] == kind.model.measurement_names


def test_seed_and_gps_origin_are_required():
    with pytest.raises(TypeError, match="seed"):
        SensorSuite()
    with pytest.raises(TypeError, match="origin"):
        GpsConfig()
    no_gps = SensorSuite(seed=SEED)
    assert no_gps.gps is None and no_gps.imu == ImuConfig()
    with pytest.raises(ValueError, match=r"SensorSuite\.gps is not set: give it a GpsConfig to sample gps"):
        GpsModel(no_gps)
    with pytest.raises(ValueError, match="suite must be a SensorSuite"):
        ImuModel(ImuConfig())


def test_sensor_ports_are_named_after_their_layouts():
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("plant", qt.QuadrotorPlant(RDD2, qt.hover_state(RDD2)))
    systems = add_sensors(builder, plant, QUIET)
    for name, s in systems.items():
        assert s.get_name() == name and s.state_port.get_name() == "state"
        assert getattr(s, f"{name}_sample_port").get_name() == f"{name}_sample" == s.sample_port.get_name()
    assert systems["imu"].specific_force_body_port.get_name() == "specific_force_body"
    assert systems["gps"].extra_input_port is None
    with pytest.raises(ValueError, match=r"sensors must be names from \['imu', 'gps', 'mocap', 'optical_flow'\]"):
        add_sensors(DiagramBuilder(), plant, QUIET, sensors=("lidar",))


def test_compiled_truth_navigation_reproduces_the_generic_record():
    """systems.navigation_kernel against systems.truth_navigation.truth_navigation on random states,
    the gimbal-lock branch of the B321 angles included."""
    from systems import navigation_kernel
    from systems.truth_navigation import truth_navigation

    rng = np.random.default_rng(5)
    out = np.empty(34)
    states = [np.concatenate([rng.normal(size=6), rng.normal(size=4) * rng.uniform(0.5, 2.0), rng.normal(size=3)])
              for _ in range(300)]
    states.append(np.concatenate([np.zeros(6), [np.cos(np.pi / 4), 0.0, -np.sin(np.pi / 4), 0.0], np.ones(3)]))
    for x in states:
        f = rng.normal(size=3) * 5
        navigation_kernel.truth_navigation(1.5, x, f, 9.80665, 7.0, out)
        np.testing.assert_allclose(out, truth_navigation(1.5, x, f, 9.80665, 7), rtol=1e-12, atol=1e-12)


def test_compiled_navigation_record_reproduces_the_generic_record():
    """systems.navigation_kernel.record against systems.avionics.navigation_estimate (non-unit quaternions of
    both signs, the gimbal-lock branch of the B321 angles included)."""
    from systems import navigation_kernel

    rng = np.random.default_rng(6)
    out = np.empty(avionics.NAVIGATION_ESTIMATE.size)
    quaternions = [rng.normal(size=4) * rng.uniform(0.5, 2.0) for _ in range(300)]
    quaternions.append(np.array([-np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0]))
    quaternions.append(np.array([0.0, 1.0, 1e-10, 1.0]))  # pitch 1e-10 rad from -pi/2: yaw given roll in both
    for k, q in enumerate(quaternions):
        p, v, a, w = (rng.normal(size=3) * 3 for _ in range(4))
        valid = k % 2 == 0
        navigation_kernel.record(2.5, 1.0 if valid else 0.0, float(k), p, v, a, q, w, out)
        want = avionics.navigation_estimate(2.5, p, v, a, q, w, valid=valid, sequence=k)
        np.testing.assert_allclose(out, want, rtol=1e-12, atol=1e-12)
