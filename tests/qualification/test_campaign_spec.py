"""Campaign files: the shipped ones load, bad ones give one error naming file, key and value; per-run draws
come from the run's own seed and reach the run's mission file."""

import math
import tomllib

import numpy as np
import pytest
from scipy import stats

from qualification.campaign import distributions, draw, spec, toml_text
from vehicles import missions, registry

ROOT = registry.vehicle("rdd2").missions_dir.parent / "campaigns"

HEAD = """[campaign]
name = "c"
mission = "rdd2/eskf_gps"
runs = 4
seed = 7
duration_s = 10.0
"""


def _campaign(tmp_path, dispersions: str = "", head: str = HEAD):
    path = tmp_path / "c.toml"
    path.write_text(head + "\n[dispersions]\n" + dispersions)
    return spec.load(path)


def test_the_shipped_campaigns_load():
    dispersed = spec.load(ROOT / "eskf_gps_dispersed.toml")
    assert dispersed.runs >= 100 and dispersed.base.mission.name == "eskf_gps"
    assert {"mass_kg", "inertia_scale", "imu_gyro_bias_rad_s", "gps_noise_scale", "noise_seed"} <= set(dispersed.dispersions)
    outages = spec.load(ROOT / "eskf_gps_outages.toml")
    assert {"gps_outage_start_s", "gps_outage_length_s"} <= set(outages.dispersions)


@pytest.mark.parametrize("dispersions,head,message", [
    ("mass = 2.0\n", HEAD, r"dispersions.mass is not a known key .*did you mean 'mass_kg'\?"),
    ("mass_kg = { distribution = 'gamma', k = 2 }\n", HEAD,
     r"dispersions.mass_kg.distribution must be one of normal, uniform, choice, integer, got 'gamma'"),
    ("mass_kg = { distribution = 'normal', mean = 2.0, std = 0.1 }\n", HEAD,
     r"dispersions.mass_kg reaches low end -inf kg outside the physical range of mass_kg \(finite and > 0\): truncate"),
    ("mass_kg = { distribution = 'normal', mean = 2.0, std = -0.1, low = 1.0 }\n", HEAD,
     r"dispersions.mass_kg.std must be > 0, got -0.1"),
    ("mass_kg = { distribution = 'uniform', low = -1.0, high = 2.0 }\n", HEAD,
     r"dispersions.mass_kg has low end -1 kg outside the physical range"),
    ("mass_kg = { distribution = 'uniform', low = 2.0, high = 2.0 }\n", HEAD, r"dispersions.mass_kg.high must be > low = 2, got 2.0"),
    ("mass_kg = { distribution = 'uniform', low = 1.0, hi = 2.0 }\n", HEAD,
     r"dispersions.mass_kg.hi is not a parameter of a uniform distribution \(valid: low, high\), got 2.0"),
    ("mass_kg = { distribution = 'normal', mean = 2.0, std = 0.01, low = 3.0, high = 4.0 }\n", HEAD,
     r"dispersions.mass_kg.low and high keep a probability of 0 of the normal"),
    ("inertia_scale = { distribution = 'choice', values = [1.0, 1.1], weights = [1.0] }\n", HEAD,
     r"dispersions.inertia_scale.weights must be 2 finite numbers >= 0 with a positive sum, got \[1.0\]"),
    ("initial_yaw_rad = 4.0\n", HEAD, r"dispersions.initial_yaw_rad has low end 4 rad outside the physical range"),
    ("noise_seed = 1.5\n", HEAD, r"dispersions.noise_seed is a seed: an integer in \[0, 2\^64\)"),
    ("noise_seed = { distribution = 'integer', low = 0, high = 1.5 }\n", HEAD,
     r"dispersions.noise_seed.high must be an integer in \[0, 2\^64\), got 1.5"),
    ("gps_outage_start_s = 3.0\n", HEAD, r"dispersions.gps_outage_start_s needs dispersions.gps_outage_length_s too"),
    ("gps_bias_step_m = 1.0\n", HEAD, r"dispersions.gps_bias_step_m needs the window of gps_bias_step"),
    ("gps_outage_start_s = -1.0\ngps_outage_length_s = 2.0\n", HEAD, r"dispersions.gps_outage_start_s has low end -1 s"),
    ("mass_kg = 'heavy'\n", HEAD, r"dispersions.mass_kg must be a number or a distribution table, got 'heavy'"),
    ("", HEAD.replace("runs = 4", "runs = 0"), r"campaign.runs must be an integer in \[1, 100000\], got 0"),
    ("", HEAD.replace("seed = 7", "seed = -7"), r"campaign.seed must be an integer in \[0, 18446744073709551615\], got -7"),
    ("", HEAD.replace('mission = "rdd2/eskf_gps"', 'mission = "rdd2/nope"'), r"campaign.mission names no shipped mission of rdd2"),
    ("", HEAD.replace('mission = "rdd2/eskf_gps"', 'mission = "cubs2/takeoff"'),
     r"campaign.mission is a fixed_wing mission of cubs2; campaigns fly multirotor missions"),
    ("", HEAD.replace('mission = "rdd2/eskf_gps"', 'mission = "missing.toml"'), r"campaign.mission: .*no such mission file"),
    ("", HEAD.replace("duration_s = 10.0", "duration_s = 0.0"), r"campaign.duration_s must be a duration in \(0, 3600\] s, got 0.0"),
    ("", HEAD.replace("runs = 4", "runs = 4\nworkers = 2"), r"campaign.workers is not a known key"),
    ("", HEAD.replace('name = "c"', 'name = "../c"'), r"campaign.name must be an identifier"),
    ("", HEAD + "\n[faults]\n", r"faults is not a known key \(valid here: campaign, dispersions\)"),
])
def test_bad_campaign_files_name_file_key_and_value(tmp_path, dispersions, head, message):
    with pytest.raises(spec.CampaignError, match=f"c.toml: {message}"):
        _campaign(tmp_path, dispersions, head)


def test_unreadable_campaign_files_name_the_file(tmp_path):
    with pytest.raises(spec.CampaignError, match="nope.toml: no such campaign file"):
        spec.load(tmp_path / "nope.toml")
    (tmp_path / "c.toml").write_text("[campaign\n")
    with pytest.raises(spec.CampaignError, match="c.toml: not valid TOML"):
        spec.load(tmp_path / "c.toml")


def test_a_truncated_normal_draws_the_truncated_distribution():
    d = distributions.parse({"distribution": "normal", "mean": 2.0, "std": 0.1, "low": 1.9, "high": 2.25})
    x = np.array(d.draw(np.random.default_rng(1), 40_000))
    assert x.min() >= 1.9 and x.max() <= 2.25
    truth = stats.truncnorm((1.9 - 2.0) / 0.1, (2.25 - 2.0) / 0.1, loc=2.0, scale=0.1)
    assert stats.kstest(x, truth.cdf).pvalue > 1e-3
    assert abs(x.mean() - truth.mean()) < 5 * truth.std() / math.sqrt(x.size)


def test_choice_weights_and_integer_bounds():
    c = distributions.parse({"distribution": "choice", "values": [0.0, 5.0, 10.0], "weights": [2, 1, 1]})
    x = np.array(c.draw(np.random.default_rng(2), 20_000))
    for value, p in ((0.0, 0.5), (5.0, 0.25), (10.0, 0.25)):
        assert abs(np.mean(x == value) - p) < 5 * math.sqrt(p * (1 - p) / x.size)
    i = distributions.parse({"distribution": "integer", "low": 2 ** 64 - 3, "high": 2 ** 64 - 1})
    assert set(i.draw(np.random.default_rng(3), 200)) == {2 ** 64 - 3, 2 ** 64 - 2, 2 ** 64 - 1}


def test_each_run_draws_from_its_own_seed(tmp_path):
    one = _campaign(tmp_path, "mass_kg = { distribution = 'uniform', low = 1.8, high = 2.2 }\n")
    both = _campaign(tmp_path, "mass_kg = { distribution = 'uniform', low = 1.8, high = 2.2 }\n"
                               "inertia_scale = { distribution = 'uniform', low = 0.9, high = 1.1 }\n")
    draws = [draw.draw(one, k)["mass_kg"] for k in range(4)]
    assert draws == [draw.draw(one, k)["mass_kg"] for k in (0, 1, 2, 3)]  # any run can be drawn alone, in any order
    assert len(set(draws)) == 4
    # adding a dispersion leaves the others' draws alone
    assert [draw.draw(both, k)["mass_kg"] for k in range(4)] == draws
    # the stream is SeedSequence(seed, spawn_key=(run, crc32(name))) through PCG64, drawn by inversion
    import zlib
    ss = np.random.SeedSequence(7, spawn_key=(2, zlib.crc32(b"mass_kg")))
    assert draws[2] == 1.8 + 0.4 * np.random.Generator(np.random.PCG64(ss)).random()


def test_a_runs_mission_file_carries_its_draws(tmp_path):
    c = _campaign(tmp_path, "mass_kg = 2.2\ninertia_xx_kg_m2 = 0.03\ninertia_scale = 2.0\n"
                            "thrust_coefficient_scale = 1.1\nmotor_time_constant_scale = 1.5\n"
                            "imu_noise_scale = 2.0\ngps_position_sigma_m = 0.3\ngps_noise_scale = 2.0\n"
                            "imu_gyro_bias_rad_s = { distribution = 'normal', mean = 0.0, std = 0.01 }\n"
                            "initial_east_m = 0.25\ninitial_yaw_rad = -0.5\nnoise_seed = 99\n"
                            "gps_outage_start_s = 8.0\ngps_outage_length_s = 5.0\n"
                            "gps_bias_step_start_s = 9.5\ngps_bias_step_length_s = 1.0\ngps_bias_step_m = 3.0\n")
    values = draw.draw(c, 1)
    path = draw.write_mission(draw.mission_path(tmp_path / "out", 1), draw.mission_table(c, 1, values))
    m = missions.load(path)
    rdd2 = registry.vehicle("rdd2")
    nominal, plant = rdd2.parameters, missions.plant_parameters(m, rdd2)
    assert m.name == "c_00001" and m.duration_s == 10.0 and m.seed == 99
    assert plant.mass_kg == 2.2
    np.testing.assert_allclose(np.diag(plant.inertia_kg_m2), [0.06, 2 * nominal.inertia_kg_m2[1, 1],
                                                              2 * nominal.inertia_kg_m2[2, 2]], rtol=1e-15)
    assert plant.thrust_coefficient_n_s2_rad2 == pytest.approx(1.1 * nominal.thrust_coefficient_n_s2_rad2, rel=1e-15)
    assert plant.spin_down_time_constant_s == pytest.approx(1.5 * nominal.spin_down_time_constant_s, rel=1e-15)
    base = rdd2.avionics.sensor_suite(c.base.mission)
    suite = rdd2.avionics.sensor_suite(m)
    np.testing.assert_allclose(suite.imu.gyro_noise_density_rad2_s, 4 * np.asarray(base.imu.gyro_noise_density_rad2_s))
    np.testing.assert_allclose(suite.gps.position_covariance_m2, 4 * 0.09 * np.eye(3), rtol=1e-15)
    np.testing.assert_allclose(suite.gps.velocity_covariance_m2_s2, 4 * np.asarray(base.gps.velocity_covariance_m2_s2))
    assert list(suite.imu.initial_gyro_bias_rad_s) == values["imu_gyro_bias_rad_s"]
    assert m.initial_position_m == (0.25, 0.0, nominal.initial_cg_z_m) and m.initial_yaw_rad == -0.5
    outage, step = m.faults["gps_outage"], m.faults["gps_bias_step"]
    assert (outage.sensor, outage.kind, outage.start_s, outage.end_s) == ("gps", "dropout", 8.0, 10.0)  # cut at 10 s
    assert step.value == (3.0, 3.0, 3.0, 0.0, 0.0, 0.0) and step.end_s == 10.0


def test_a_zero_length_fault_or_one_after_the_flight_is_no_fault(tmp_path):
    c = _campaign(tmp_path, "gps_outage_start_s = { distribution = 'choice', values = [2.0, 20.0] }\n"
                            "gps_outage_length_s = { distribution = 'choice', values = [0.0, 3.0] }\n")
    for run in range(12):
        values = draw.draw(c, run)
        faults = draw.mission_table(c, run, values).get("faults", {})
        present = values["gps_outage_length_s"] > 0 and values["gps_outage_start_s"] < 10.0
        assert ("gps_outage" in faults) == present


def test_base_faults_after_a_shortened_flight_are_dropped(tmp_path):
    head = HEAD.replace("rdd2/eskf_gps", "rdd2/eskf_gps_outage").replace("duration_s = 10.0", "duration_s = 12.0")
    c = _campaign(tmp_path, "", head)
    data = draw.mission_table(c, 0, {})
    assert data.get("faults", {}) == {}  # the shipped outage (15 s to 25 s) is after the 12 s flight
    path = draw.write_mission(tmp_path / "m.toml", data)
    assert missions.load(path).faults == {}


def test_toml_text_reads_back_exactly():
    data = {"a": {"x": 0.1 + 0.2, "tiny": 5e-324, "big": 1.7976931348623157e308, "neg": -3, "s": 'quote " and ü',
                  "flag": False, "rows": [[1.0, -2.5], [3e-7, 4.0]], "inline": [{"k": 1}]},
            "b": {"c": {"d": 1}, "e": "f"}, "top": 2 ** 63}
    assert tomllib.loads(toml_text.dumps(data)) == data


def test_a_mission_file_beside_the_campaign_and_the_fingerprint(tmp_path):
    shipped = registry.vehicle("rdd2").missions_dir / "eskf_gps.toml"
    (tmp_path / "mine.toml").write_text(shipped.read_text().replace('name = "eskf_gps"', 'name = "mine"'))
    head = HEAD.replace('mission = "rdd2/eskf_gps"', 'mission = "mine.toml"')
    c = _campaign(tmp_path, "mass_kg = 2.1\n", head)
    assert c.base.mission.name == "mine" and c.base.path == tmp_path / "mine.toml"
    again = _campaign(tmp_path, "mass_kg = 2.1\n", head.replace("runs = 4", "runs = 40"))
    assert again.fingerprint == c.fingerprint  # more runs continue the same campaign
    assert _campaign(tmp_path, "mass_kg = 2.2\n", head).fingerprint != c.fingerprint
    (tmp_path / "mine.toml").write_text(shipped.read_text().replace('name = "eskf_gps"', 'name = "mine"')
                                        .replace("seed = 20260818", "seed = 1"))
    assert _campaign(tmp_path, "mass_kg = 2.1\n", head).fingerprint != c.fingerprint


def test_flow_noise_and_imu_faults_reach_a_flow_mission(tmp_path):
    head = HEAD.replace("rdd2/eskf_gps", "rdd2/eskf_optical_flow")
    c = _campaign(tmp_path, "flow_noise_scale = 3.0\nflow_dropout_start_s = 2.0\nflow_dropout_length_s = 1.5\n"
                            "imu_nan_start_s = 4.0\nimu_nan_length_s = 0.1\n"
                            "imu_bias_step_start_s = 6.0\nimu_bias_step_length_s = 2.0\n"
                            "imu_gyro_bias_step_rad_s = 0.01\nimu_accel_bias_step_m_s2 = [0.1, 0.2, 0.3]\n", head)
    m = missions.load(draw.write_mission(tmp_path / "m.toml", draw.mission_table(c, 0, draw.draw(c, 0))))
    rdd2 = registry.vehicle("rdd2")
    base, suite = rdd2.avionics.sensor_suite(c.base.mission), rdd2.avionics.sensor_suite(m)
    np.testing.assert_allclose(suite.optical_flow.velocity_covariance_m2_s2,
                               9 * np.asarray(base.optical_flow.velocity_covariance_m2_s2), rtol=1e-15)
    assert suite.optical_flow.ground_distance_variance_m2 == pytest.approx(9 * base.optical_flow.ground_distance_variance_m2)
    faults = {name: (f.sensor, f.kind, f.start_s, f.end_s, f.value) for name, f in m.faults.items()}
    assert faults == {"flow_dropout": ("optical_flow", "dropout", 2.0, 3.5, None),
                      "imu_nan": ("imu", "nan", 4.0, 4.1, None),
                      "imu_bias_step": ("imu", "bias_step", 6.0, 8.0, (0.01, 0.01, 0.01, 0.1, 0.2, 0.3))}


def test_a_vector_parameter_takes_one_distribution_per_axis(tmp_path):
    c = _campaign(tmp_path, "imu_gyro_bias_rad_s = [0.001, { distribution = 'uniform', low = -0.1, high = 0.1 }, -0.002]\n")
    values = [draw.draw(c, run)["imu_gyro_bias_rad_s"] for run in range(5)]
    assert all(v[0] == 0.001 and v[2] == -0.002 and -0.1 <= v[1] <= 0.1 for v in values)
    assert len({v[1] for v in values}) == 5
    with pytest.raises(spec.CampaignError, match=r"dispersions.imu_gyro_bias_rad_s must be one distribution for all 3"):
        _campaign(tmp_path, "imu_gyro_bias_rad_s = [0.0, 0.0]\n")
    with pytest.raises(spec.CampaignError, match=r"dispersions.imu_gyro_bias_rad_s\[1\].std must be > 0, got 0.0"):
        _campaign(tmp_path, "imu_gyro_bias_rad_s = [0.0, { distribution = 'normal', mean = 0.0, std = 0.0 }, 0.0]\n")


def test_wind_draws_reach_the_wind_table(tmp_path):
    # no base wind: the drawn speed and direction (ENU yaw convention) make the steady wind
    c = _campaign(tmp_path, "wind_speed_m_s = 3.0\nwind_direction_rad = 1.5707963267948966\n"
                            "turbulence_intensity_m_s = [0.5, 0.4, 0.2]\nturbulence_seed = 5\n")
    m = missions.load(draw.write_mission(tmp_path / "a.toml", draw.mission_table(c, 0, draw.draw(c, 0))))
    np.testing.assert_allclose(m.wind.steady.velocity_m_s, [0.0, 3.0, 0.0], atol=1e-15)
    assert m.wind.turbulence.intensity_m_s == (0.5, 0.4, 0.2) and m.wind.turbulence.seed == 5
    # a windy base: a drawn speed keeps the base's direction (5 m/s toward the south), a drawn intensity
    # replaces the base's MIL level, and the base's other wind fields stay
    base = missions.mission("rdd2", "eskf_gps_wind")
    head = HEAD.replace("rdd2/eskf_gps", "rdd2/eskf_gps_wind")
    c = _campaign(tmp_path, "wind_speed_m_s = 2.0\nturbulence_intensity_m_s = [1.0, 1.0, 0.5]\n", head)
    m = missions.load(draw.write_mission(tmp_path / "b.toml", draw.mission_table(c, 0, draw.draw(c, 0))))
    np.testing.assert_allclose(m.wind.steady.velocity_m_s, [0.0, -2.0, 0.0], atol=1e-15)
    assert m.wind.turbulence.level is None and m.wind.turbulence.intensity_m_s == (1.0, 1.0, 0.5)
    assert m.wind.sample_period_s == base.wind.sample_period_s and m.wind.steady.profile == base.wind.steady.profile
