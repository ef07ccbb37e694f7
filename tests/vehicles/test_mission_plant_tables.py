"""A mission file sets the plant as built ([vehicle]) and its initial pose ([initial]); both are validated
and reach what flies, while the controller keeps the gains of the vehicle's design."""

import math

import numpy as np
import pytest

from vehicles import missions, registry
from vehicles.rdd2 import params

BASE = """[mission]
name = "m"
vehicle = "rdd2"
duration_s = 5.0

[navigation]
source = "gps"
estimator = "eskf"

[noise]
enabled = true
seed = 1

[route]
frame = "local"
waypoints = [[0, 0, 0], [0, 0, 2]]
"""


def _load(tmp_path, extra: str):
    path = tmp_path / "m.toml"
    path.write_text(BASE + extra)
    return missions.load(path)


def test_the_vehicle_and_initial_tables_reach_the_plant_and_the_filter(tmp_path):
    from diagrams import flight

    mission = _load(tmp_path, "\n[vehicle]\nmass_kg = 2.3\ninertia_kg_m2 = [0.025, 0.024, 0.045]\n"
                              "spin_up_time_constant_s = 0.015\n"
                              "\n[initial]\nposition_m = [0.4, -0.2, 0.12]\nyaw_rad = 0.5\n")
    built = flight.build(mission)
    plant = built["plant"].params
    assert plant.mass_kg == 2.3 and plant.spin_up_time_constant_s == 0.015
    np.testing.assert_array_equal(plant.inertia_kg_m2, np.diag([0.025, 0.024, 0.045]))
    # the rest of the plant is the vehicle's
    assert plant.thrust_coefficient_n_s2_rad2 == params.RDD2.thrust_coefficient_n_s2_rad2
    # the pose: position as written, yaw 0.5 rad about world z is the quaternion (cos 0.25, 0, 0, sin 0.25)
    quaternion = (math.cos(0.25), 0.0, 0.0, math.sin(0.25))
    np.testing.assert_allclose(built.initial_state[:3], [0.4, -0.2, 0.12])
    np.testing.assert_allclose(built.initial_state[6:10], quaternion, atol=1e-15)
    # the filter starts about that pose (plus the mission's prior error, zero here)
    np.testing.assert_allclose(built.estimator.initial_position_world_m, [0.4, -0.2, 0.12])
    np.testing.assert_allclose(built.estimator.initial_attitude, quaternion, atol=1e-15)
    # the controller is the design's: its law is tuned for the 2.0 kg vehicle, not the 2.3 kg plant
    assert built["controller"].log_linear.mass_kg == params.MASS_KG == 2.0
    assert missions.plant_parameters(mission, registry.vehicle("rdd2")).mass_kg == 2.3


def test_without_the_tables_the_plant_is_the_vehicles(tmp_path):
    mission = _load(tmp_path, "")
    rdd2 = registry.vehicle("rdd2")
    assert missions.plant_parameters(mission, rdd2) is rdd2.parameters
    assert mission.initial_position_m is None and mission.initial_yaw_rad == 0.0


@pytest.mark.parametrize("extra,message", [
    ("\n[vehicle]\nmas_kg = 2.0\n", r"vehicle.mas_kg is not a parameter of QuadrotorParameters .*did you mean 'mass_kg'"),
    ("\n[vehicle]\nmass_kg = -1.0\n", r"vehicle is not valid: .*mass_kg"),
    ("\n[vehicle]\nmass_kg = 1e9\n", r"vehicle.mass_kg must be within \[-1e\+06, 1e\+06\]"),
    ("\n[vehicle]\ninertia_kg_m2 = [0.02, 0.02, 0.05]\n",
     r"vehicle.inertia_kg_m2 has principal moments .* 0.05 exceeds the sum of the other two \(0.04\)"),
    ("\n[vehicle]\nspin_up_time_constant_s = 0.05\n", r"vehicle is not valid: spin_up_time_constant_s must be <="),
    ("\n[initial]\nposition_m = [0.0, 0.0, 0.05]\n", r"initial.position_m puts the lowest gear point 0.05 m below"),
    ("\n[initial]\nyaw_rad = 4.0\n", r"initial.yaw_rad must be within \[-3.14159, 3.14159\] rad, got 4.0"),
    ("\n[initial]\nposition_m = [20000.0, 0.0, 0.12]\n", r"initial.position_m must be within 10000 m of the route origin"),
    ("\n[initial]\nheading = 1.0\n", r"initial.heading is not a known key"),
])
def test_bad_vehicle_and_initial_tables_name_the_field(tmp_path, extra, message):
    with pytest.raises(missions.MissionError, match=f"m.toml: {message}"):
        _load(tmp_path, extra)


def test_the_triangle_inequality_holds_for_every_shipped_vehicle():
    # an independent statement of the physics: J = sum m (r.r I - r r^T) of point masses satisfies it
    rng = np.random.default_rng(3)
    for _ in range(200):
        r, m = rng.normal(size=(5, 3)), rng.uniform(0.1, 1.0, 5)
        J = sum(mi * (ri @ ri * np.eye(3) - np.outer(ri, ri)) for mi, ri in zip(m, r))
        moments = np.linalg.eigvalsh(J)
        assert np.all(moments <= (np.sum(moments) - moments) * (1 + 1e-12))
    moments = np.linalg.eigvalsh(params.RDD2.inertia_kg_m2)
    assert np.all(moments <= np.sum(moments) - moments)
