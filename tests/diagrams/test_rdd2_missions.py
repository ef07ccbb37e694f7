"""RDD2 mission diagrams: every mission builds with its named subsystems; a fast tier flies shortened
missions against independent expectations; the slow tier qualifies the full truth and GPS-ESKF missions."""

import json
from pathlib import Path

import numpy as np
import pytest

from diagrams import flight
from qualification import qualify
from qualification import rdd2 as rdd2_qualification
from qualification.traces import Trace
from vehicles import missions, registry
from vehicles.rdd2.params import RDD2

ROOT = Path(__file__).resolve().parents[2]
NAMES = ["truth", "eskf_optical_flow", "eskf_gps", "ukf_optical_flow", "ukf_gps"]


README_ESTIMATOR_TICK_S = {"truth": 0.01, "optical_flow": 0.01, "gps": 0.02}
"""rdd2.md §5.5 / §7.2: the README-era estimator tick by aiding source (the IMU samples at it)."""


@pytest.mark.parametrize("name", NAMES)
def test_every_mission_builds(name):
    built = flight.build(missions.mission("rdd2", name))
    for subsystem in ("plant", "reference", "controller", "estimator", "imu"):
        assert built.diagram.HasSubsystemNamed(subsystem)
        assert built[subsystem].get_name() == subsystem
    assert not built.diagram.HasSubsystemNamed("truth")  # the plant's navigation_truth port serves the truth
    aid = missions.mission("rdd2", name).navigation_source
    if aid != "truth":
        assert built.diagram.HasSubsystemNamed(aid)
    assert built.estimator.sample_period_s == pytest.approx(README_ESTIMATOR_TICK_S[aid], rel=1e-15)
    assert built.sensor_suite.imu.period_s == built.estimator.sample_period_s
    assert built.sensor_suite.gps.period_s == pytest.approx(0.02) and built.sensor_suite.optical_flow.period_s == 0.01
    assert built.sensor_suite.enable_sensor_noise == (name != "truth")
    # the filter is told the IMU noise the sensor generates
    np.testing.assert_array_equal(built.estimator.process_noise.gyroscope_rad2_s, built.sensor_suite.imu.gyro_noise_density_rad2_s)


def fly(name, seconds):
    _, columns, data, _ = flight.fly(missions.mission("rdd2", name), duration_s=seconds)
    return Trace(columns, data)


def test_truth_mission_rests_then_climbs_on_the_reference():
    trace = fly("truth", 3.5)
    z = trace.column("plant.state.position_world.z")
    t = trace.time_s
    resting = 0.1 - RDD2.mass_kg * RDD2.gravity_m_s2 / (4 * 3000.0)  # static deflection of the gear
    assert z[np.searchsorted(t, 0.9)] == pytest.approx(resting, abs=1e-4)  # disarmed until 1 s: on the legs
    assert np.all(trace.column("controller.rotor_command.1")[t < 1.0] == 0.0)
    # climbing at 3.5 s towards the 2 m waypoint, close to the sampled reference
    assert 1.5 < z[-1] < 2.2
    ref = trace.column("reference.position_world.z")
    assert abs(z[-1] - ref[-1]) < 0.2
    np.testing.assert_array_equal(trace.column("mission.armed")[t >= 1.0], 1.0)


def test_gps_mission_estimate_follows_truth():
    trace = fly("eskf_gps", 3.0)
    p = np.column_stack([trace.column(f"plant.state.position_world.{a}") for a in "xyz"])
    e = np.column_stack([trace.column(f"estimator.position_world.{a}") for a in "xyz"])
    error = np.linalg.norm(p - e, axis=1)
    assert error[0] == pytest.approx(np.linalg.norm([0.08, -0.06, 0.04]), abs=1e-9)  # the prior offset witness
    assert np.max(error[trace.time_s > 1.5]) < 0.3  # GPS at 0.5 m sigma pulls the estimate in
    assert trace.column("estimator_status.accepted_counts.gps")[-1] > 50


@pytest.mark.slow
def test_full_truth_and_gps_missions_qualify(tmp_path):
    selection = {name: missions.mission("rdd2", name) for name in ("truth", "eskf_gps")}
    checks = rdd2_qualification.qualify(registry.vehicle("rdd2"), selection, tmp_path, qualify.Options(), lambda label, fraction: None)
    failed = [f"{c.stage}:{c.name} {c.describe()}" for c in checks if not c.passed]
    assert not failed, failed
    for name in selection:
        folder = tmp_path / name
        for artifact in ("trace.csv", "trajectory.csv", "report.json", "report.html", "provenance.json", "plots/summary.png"):
            assert (folder / artifact).stat().st_size > 0, artifact
        provenance = json.loads((folder / "provenance.json").read_text())
        assert set(provenance["artifacts"]) >= {"trace.csv", "trajectory.csv", "report.json", "report.html", "summary.png"}
        assert json.loads((folder / "report.json").read_text())["passed"] is True
    assert (tmp_path / "summary.html").exists()


def test_a_mission_file_raises_the_gps_noise_for_the_sensor_and_the_filter(tmp_path):
    """``[sensors.gps]`` in a mission file: the generated noise has the new variance (ratio near 1),
    the samples tell the filter (the covariance the estimator fuses), and its NIS stays consistent."""
    text = (ROOT / "vehicles/rdd2/missions/eskf_gps.toml").read_text()
    text += "\n[sensors.gps]\nposition_covariance_m2 = 1.0\nvelocity_covariance_m2_s2 = [0.04, 0.04, 0.09]\n"
    path = tmp_path / "noisy_gps.toml"
    path.write_text(text)
    mission = missions.load(path)
    flown = flight.fly(mission, duration_s=12.0)
    built, trace = flown.built, Trace(flown.columns, flown.data)
    np.testing.assert_array_equal(built.sensor_suite.gps.position_covariance_m2, np.eye(3))
    covariance = trace.columns_with_prefix("gps.position_covariance_world")[-1].reshape(3, 3)
    np.testing.assert_array_equal(covariance, np.eye(3))  # what every sample tells the estimator
    checks = {c.name: c for c in rdd2_qualification.noise_checks("noisy", built, trace)}
    for axis in "xyz":
        assert checks[f"gps_position_{axis}_variance_ratio"].passed, checks[f"gps_position_{axis}_variance_ratio"]
        assert checks[f"gps_velocity_{axis}_variance_ratio"].passed
    active = trace.column("mission.mission_phase") > 0.5
    consistency = {c.name: c for c in rdd2_qualification.consistency_checks("noisy", built, trace, active)}
    assert 0.8 <= consistency["nis_mean_dof6"].value <= 1.2  # GPS position + velocity: 6 rows per correction
    assert 0.9 <= consistency["nis_coverage_dof6"].value <= 0.99
    # and the variance is the file's: four times RDD2's 0.25 m^2
    rows = trace.time_s > 1.0
    error = trace.columns_with_prefix("gps.position_world")[rows] - trace.columns_with_prefix("plant.state.position_world")[rows]
    assert np.var(error[:, 0]) == pytest.approx(1.0, rel=0.3)


@pytest.mark.parametrize("name", ["truth", "eskf_gps_wind"])
def test_the_truth_derived_after_the_run_is_the_truth_port(name):
    # Lean logging: the truth columns come from the logged plant state, rotor speeds and wind after the
    # run; evaluated live on the plant's navigation_truth port (the same kernels) they must be the same numbers.
    from diagrams.recording import Probe, output_times, record
    from systems.avionics import NAVIGATION_ESTIMATE
    from systems.simulation import make_simulator

    mission = flight.shortened(missions.mission("rdd2", name), 2.0)
    built = flight.build(mission)
    live = Probe.of("live", built["plant"].navigation_truth_port, NAVIGATION_ESTIMATE)
    columns, data = record(make_simulator(built.diagram, accuracy=flight.MISSION_ACCURACY),
                           list(built.probes) + [live], output_times(mission.duration_s, mission.output_step_s))
    derived = data[:, [columns.index(c) for c in NAVIGATION_ESTIMATE.columns("truth")]]
    np.testing.assert_allclose(derived, data[:, [columns.index(c) for c in live.columns]], rtol=1e-14, atol=1e-14)
    assert np.ptp(derived[:, NAVIGATION_ESTIMATE.slice("acceleration_world")], axis=0).max() > 0.1  # it moved
