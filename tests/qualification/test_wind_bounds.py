"""The wind tracking bounds of qualification.wind against independent truths: the sampled RDD2 loop's
displacement after a wind step, the turn-radius formula, the drag law; the windy missions' diagrams."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from controllers.multirotor.log_linear import flat_reference
from diagrams import flight
from geometry import quaternion
from qualification import wind as qw
from systems.simulation import make_simulator
from systems.truth_navigation import TruthNavigation
from vehicles import missions
from vehicles.rdd2.controller import rdd2_controller
from vehicles.rdd2.params import RDD2
from vehicles.templates import quadrotor as qt


@pytest.mark.slow
def test_hover_displacement_bound_matches_the_sampled_loop_after_a_wind_step():
    """The linearised continuous-time twin's peak displacement per drag acceleration, times the drag of a
    1 m/s wind step, against the real (sampled, nonlinear) RDD2 loop flown from hover into that step."""
    wind = np.array([1.0, 0.0, 0.0])
    ref_p = np.array([0.0, 0.0, 10.0])
    builder = DiagramBuilder()
    plant = builder.AddSystem(qt.QuadrotorPlant(RDD2, qt.hover_state(RDD2, ref_p), contact_events=False))
    truth = builder.AddSystem(TruthNavigation(period_s=None, gravity_m_s2=RDD2.gravity_m_s2))
    controller = builder.AddSystem(rdd2_controller())
    builder.Connect(plant.state_port, truth.state_port)
    builder.Connect(plant.specific_force_body_port, truth.specific_force_body_port)
    builder.Connect(truth.navigation_estimate_port, controller.navigation_estimate_port)
    builder.Connect(builder.AddSystem(ConstantVectorSource(flat_reference(ref_p))).get_output_port(),
                    controller.flat_reference_port)
    builder.Connect(controller.rotor_command_port, plant.rotor_command_port)
    builder.Connect(builder.AddSystem(ConstantVectorSource(wind)).get_output_port(), plant.wind_world_port)
    simulator = make_simulator(builder.Build())
    context = plant.GetMyContextFromRoot(simulator.get_context())
    peak = 0.0
    for t in np.arange(0.0, 40.0, 0.25):
        simulator.AdvanceTo(t)
        x = context.get_continuous_state_vector().CopyToVector()
        peak = max(peak, float(np.hypot(*(x[0:2] - ref_p[0:2]))))
    predicted = qw.displacement_per_acceleration(RDD2) * qw.drag_acceleration(RDD2, 1.0)
    assert peak == pytest.approx(predicted, rel=0.10)


def test_drag_acceleration_is_the_documented_drag_law():
    k = 0.5 * RDD2.air_density_kg_m3 * RDD2.drag_area_m2[0]
    assert qw.drag_acceleration(RDD2, 5.0) == pytest.approx((k * 5.0 + RDD2.linear_drag_n_s_m[0]) * 5.0 / RDD2.mass_kg)
    # the plant's own drag at rest in that wind, body x (level): the same number
    x = qt.hover_state(RDD2)
    loads = qt.loads(x, RDD2, np.array([5.0, 0.0, 0.0]))
    assert loads.force_body[0] / RDD2.mass_kg == pytest.approx(qw.drag_acceleration(RDD2, 5.0), rel=1e-9)


def test_fixed_wing_bounds_are_the_turn_radius_and_ground_speed_formulas():
    mission = missions.mission("cubs2", "pattern_wind")
    b = qw.fixed_wing_bounds(mission, math.radians(30.0), 9.81)
    assert b["steady_wind_m_s"] == pytest.approx(1.5)
    assert b["turn_radius_downwind_m"] == pytest.approx(5.5 ** 2 / (9.81 * math.tan(math.radians(30.0))))
    assert b["turn_radius_still_air_m"] == pytest.approx(16.0 / (9.81 * math.tan(math.radians(30.0))))
    assert b["ground_speed_upwind_min_m_s"] == pytest.approx(4.0 - 1.5 - 3.0 * b["sigma_u_m_s"])


@pytest.mark.parametrize("vehicle, name", [("rdd2", "eskf_gps_wind"), ("cubs2", "pattern_wind")])
def test_windy_missions_fly_their_wind_and_record_it(vehicle, name):
    mission = missions.mission(vehicle, name)
    flown = flight.fly(mission, duration_s=2.0)
    assert "wind" in flown.built.systems
    columns = list(flown.columns)
    wind = flown.data[:, [columns.index(f"wind.wind_world.wind_world.{a}") for a in "xyz"]]
    turbulence = flown.data[:, [columns.index(f"wind.turbulence.turbulence.{a}") for a in "uvw"]]
    steady = np.array(mission.wind.steady.velocity_m_s)
    # the world wind is the steady wind plus the turbulence in its axes (u along the wind: South)
    (ue, un, _), (ve, vn, _) = mission.wind.turbulence_axes
    rebuilt = steady + np.column_stack([turbulence[:, 0] * ue + turbulence[:, 1] * ve,
                                        turbulence[:, 0] * un + turbulence[:, 1] * vn, turbulence[:, 2]])
    np.testing.assert_allclose(wind, rebuilt, atol=1e-12)
    assert np.all(np.isfinite(flown.data))
    body = flown.data[:, [columns.index(f"wind.wind_body.wind_body.{a}") for a in "xyz"]]
    q = flown.data[:, [columns.index(f"plant.state.attitude.{a}") for a in "wxyz"]]
    np.testing.assert_allclose(body[-1], quaternion.to_matrix(q[-1]).T @ wind[-1], atol=1e-12)
