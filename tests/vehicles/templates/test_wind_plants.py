"""Both plants in wind: the fixed wing crabs by asin(w / V_air) to hold its course, the quadrotor tilts into
the wind by the angle of its drag model, Linearize sees the wind input, and a connected zero wind changes
no mission trace (1e-12)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Linearize
from scipy.optimize import fsolve

from diagrams import flight
from geometry import quaternion
from systems import rigid_body as rb
from systems import wind_model as wm
from systems.simulation import make_simulator
from systems.truth_navigation import TruthNavigation
from vehicles import missions
from vehicles.cubs2 import params as cubs2
from vehicles.rdd2.params import RDD2
from controllers.multirotor.log_linear import flat_reference
from vehicles.rdd2.controller import rdd2_controller
from vehicles.templates import quadrotor as qt
from vehicles.templates import trim as tr
from vehicles.templates.fixed_wing import FixedWingPlant


def yaw_quaternion(psi):
    return np.array([math.cos(psi / 2), 0.0, 0.0, math.sin(psi / 2)])


def test_trimmed_fixed_wing_holds_its_course_in_a_crosswind_with_crab_asin_w_over_v():
    plant = FixedWingPlant(cubs2.parameters(disable_ground=1.0))
    V, w = 5.0, 1.5
    trim = tr.trim_level_flight(plant, V)
    wind = np.array([0.0, -w, 0.0])  # blowing south; the course is East
    crab = math.asin(w / V)  # the prediction: head north of East
    q = quaternion.product(yaw_quaternion(crab), trim.state[rb.ATTITUDE])
    R = quaternion.to_matrix(q)
    air_world = R @ trim.state[rb.VELOCITY]  # the trimmed air-relative velocity, turned by the crab
    x0 = rb.initial_state((0.0, 0.0, 10.0), R.T @ (air_world + wind), q)
    context = plant.CreateDefaultContext()
    context.SetContinuousState(x0)
    plant.controls_port.FixValue(context, trim.controls)
    plant.wind_world_port.FixValue(context, wind)
    air = plant.air_data_port.Eval(context)
    assert air[0] == pytest.approx(V, abs=2e-6) and air[2] == pytest.approx(0.0, abs=1e-12)  # air-relative
    simulator = make_simulator(plant, context)
    headings, courses = [], []
    for t in np.arange(0.0, 20.01, 1.0):
        simulator.AdvanceTo(t)
        x = context.get_continuous_state_vector().CopyToVector()
        Rt = quaternion.to_matrix(x[rb.ATTITUDE])
        forward = Rt[:, 0]
        ground = plant.world_velocity_port.Eval(context)
        headings.append(math.atan2(forward[1], forward[0]))
        courses.append(math.atan2(ground[1], ground[0]))
        airspeed = plant.air_data_port.Eval(context)[0]
        assert math.degrees(abs(headings[-1] - courses[-1] - math.asin(w / airspeed))) <= 0.5
    assert max(abs(math.degrees(c)) for c in courses) <= 0.5  # the course holds East
    # in still air the same aircraft would fly its heading, 17 degrees off the course: the wind matters
    assert math.degrees(crab) > 17.0


def test_fixed_wing_in_still_air_is_unchanged_by_a_zero_wind_input():
    plant = FixedWingPlant(cubs2.CUBS2)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        x = rb.initial_state(rng.normal(size=3) * [1, 1, 0.1], rng.normal(size=3) * 3, q, rng.normal(size=3))
        u = rng.uniform(-1, 1, size=4)
        context = plant.CreateDefaultContext()
        context.SetContinuousState(x)
        plant.controls_port.FixValue(context, u)
        still = plant.EvalTimeDerivatives(context).CopyToVector().copy()
        air = plant.air_data_port.Eval(context).copy()
        plant.wind_world_port.FixValue(context, np.zeros(3))
        np.testing.assert_array_equal(plant.EvalTimeDerivatives(context).CopyToVector(), still)
        np.testing.assert_array_equal(plant.air_data_port.Eval(context), air)


def drag_tilt(params, wind_east, ground_east=0.0):
    """The hover tilt that the drag model predicts: thrust along body z, drag of the air velocity
    R^T (v_ground - w), gravity, in balance (an independent solve of the documented drag law)."""
    k = 0.5 * params.air_density_kg_m3 * np.asarray(params.drag_area_m2)
    c = np.asarray(params.linear_drag_n_s_m)

    def residual(z):
        theta, thrust = z  # pitch about body y: body z = (sin theta, 0, cos theta) in world
        R = np.array([[math.cos(theta), 0, math.sin(theta)], [0, 1, 0], [-math.sin(theta), 0, math.cos(theta)]])
        va = R.T @ np.array([ground_east - wind_east, 0.0, 0.0])
        speed = math.sqrt(va @ va + 1e-12)
        force_world = R @ (-(k * speed + c) * va + np.array([0.0, 0.0, thrust]))
        force_world[2] -= params.mass_kg * params.gravity_m_s2
        return [force_world[0], force_world[2]]

    theta, _ = fsolve(residual, [0.0, params.weight_n], xtol=1e-14)
    return theta


def test_hovering_quadrotor_tilts_into_the_wind_by_its_drag_angle():
    wind = np.array([5.0, 0.0, 0.0])
    ref_p = np.array([0.0, 0.0, 2.0])
    x0 = qt.initial_state(RDD2, ref_p, rotor_speed=RDD2.hover_rotor_speed_rad_s)
    builder = DiagramBuilder()
    plant = builder.AddSystem(qt.QuadrotorPlant(RDD2, x0))
    truth = builder.AddSystem(TruthNavigation(period_s=None, gravity_m_s2=RDD2.gravity_m_s2))
    controller = builder.AddSystem(rdd2_controller())
    reference = builder.AddSystem(ConstantVectorSource(flat_reference(ref_p)))
    source = builder.AddSystem(ConstantVectorSource(wind))
    builder.Connect(plant.state_port, truth.state_port)
    builder.Connect(plant.specific_force_body_port, truth.specific_force_body_port)
    builder.Connect(truth.navigation_estimate_port, controller.navigation_estimate_port)
    builder.Connect(reference.get_output_port(), controller.flat_reference_port)
    builder.Connect(controller.rotor_command_port, plant.rotor_command_port)
    builder.Connect(source.get_output_port(), plant.wind_world_port)
    diagram = builder.Build()
    simulator = make_simulator(diagram)
    simulator.AdvanceTo(30.0)
    x = plant.GetMyContextFromRoot(simulator.get_context()).get_continuous_state_vector().CopyToVector()
    R = quaternion.to_matrix(x[rb.ATTITUDE] / np.linalg.norm(x[rb.ATTITUDE]))
    ground = R @ x[rb.VELOCITY]
    assert np.linalg.norm(ground) < 0.02  # settled (a slow 1 cm/s drift remains; the prediction accounts for it)
    tilt_toward_upwind = math.atan2(-R[0, 2], R[2, 2])  # body z leans West, into the wind from the West
    predicted = -drag_tilt(RDD2, wind[0], ground[0])
    assert predicted > math.radians(0.5)  # a visible tilt (RDD2's drag at 5 m/s)
    assert math.degrees(abs(tilt_toward_upwind - predicted)) <= 0.05
    assert abs(R[1, 2]) < 1e-3  # no roll: the wind is along East


def test_linearize_takes_the_wind_input_and_sees_the_drag():
    """At hover the drag is linear in the air velocity: d(v_b')/d(wind) = diag(c_lin) / m (the quadratic term
    vanishes at rest); the still-air linearisation is unchanged by a wind input fixed to zero."""
    params = RDD2
    plant = qt.QuadrotorPlant(params, contact_events=False)
    context = plant.CreateDefaultContext()
    context.SetContinuousState(qt.hover_state(params))
    plant.rotor_command_port.FixValue(context, np.full(params.rotor_count, params.hover_command))
    plant.wind_world_port.FixValue(context, np.zeros(3))
    lin = Linearize(plant, context, input_port_index=plant.wind_world_port.get_index(),
                    output_port_index=plant.state_port.get_index(), equilibrium_check_tolerance=1e-6)
    np.testing.assert_allclose(lin.B()[3:6, :], np.diag(params.linear_drag_n_s_m) / params.mass_kg,
                               atol=1e-5)
    still = qt.linearize_hover(params)
    fixed = Linearize(plant, context, input_port_index=plant.rotor_command_port.get_index(),
                      output_port_index=plant.state_port.get_index(), equilibrium_check_tolerance=1e-6)
    np.testing.assert_allclose(fixed.A(), still.A(), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fixed.B(), still.B(), rtol=1e-12, atol=1e-12)


def test_fixed_wing_linearizes_with_the_wind_port_fixed_to_zero():
    plant = FixedWingPlant(cubs2.parameters(disable_ground=1.0))
    trim = tr.trim_level_flight(plant, 5.0)
    context = plant.CreateDefaultContext()
    context.SetContinuousState(trim.state)
    plant.controls_port.FixValue(context, trim.controls)
    plant.wind_world_port.FixValue(context, np.zeros(3))
    lin = Linearize(plant, context, input_port_index=plant.wind_world_port.get_index(),
                    output_port_index=plant.state_port.get_index(), equilibrium_check_tolerance=1e9)  # p' = V: not at rest
    # v_air = v_b - R^T w: at a trim (omega = 0) the wind enters the body accelerations as -A_v R^T, where
    # A_v = d(v_b', omega')/d(v_b) is the aerodynamics' velocity derivative; the position rows do not see it
    R = quaternion.to_matrix(trim.state[rb.ATTITUDE])
    A, B = lin.A(), lin.B()
    np.testing.assert_allclose(B[3:6], -A[3:6, 3:6] @ R.T, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(B[10:13], -A[10:13, 3:6] @ R.T, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(B[0:3], 0.0)
    assert np.abs(B[3:6]).max() > 0.1  # the wind matters


@pytest.mark.parametrize("vehicle, name, seconds", [("rdd2", "eskf_gps", 4.0), ("cubs2", "pattern", 6.0)])
def test_a_connected_zero_wind_leaves_the_trace_unchanged(vehicle, name, seconds):
    mission = missions.mission(vehicle, name)
    calm = dataclasses.replace(mission, wind=wm.WindConfig(
        steady=wm.SteadyWind((0.0, 0.0, 0.0), profile="power_law"),
        turbulence=wm.Turbulence(intensity_m_s=(0.0, 0.0, 0.0)),
        gusts=(wm.Gust(amplitude_m_s=0.0, direction=(1.0, 0.0, 0.0), start_s=1.0, duration_s=1.0),)))
    a = flight.fly(mission, duration_s=seconds)
    b = flight.fly(calm, duration_s=seconds)
    assert "wind" in b.built.systems and "wind" not in a.built.systems
    columns = [c for c in b.columns if not c.startswith("wind.")]
    assert tuple(columns) == a.columns
    got = b.data[:, [b.columns.index(c) for c in columns]]
    np.testing.assert_allclose(got, a.data, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(b.data[:, [b.columns.index(c) for c in b.columns if c.startswith("wind.")]], 0.0)


def test_the_plants_air_data_can_feed_the_wind_airspeed_without_an_algebraic_loop():
    """wind_world does not depend on the airspeed input (read only at the samples), so the fixed wing's
    air-relative airspeed can drive the frozen-turbulence map of the wind that it depends on."""
    from pydrake.systems.primitives import MatrixGain

    from systems.wind import WindSystem

    plant_params = cubs2.parameters(disable_ground=1.0)
    trim = tr.trim_level_flight(FixedWingPlant(plant_params), 5.0)
    builder = DiagramBuilder()
    plant = builder.AddSystem(FixedWingPlant(plant_params, trim.state))
    wind = builder.AddSystem(WindSystem(wm.WindConfig(steady=wm.SteadyWind((0.0, -1.0, 0.0)),
                                                      turbulence=wm.Turbulence(level="light", seed=2))))
    select = builder.AddSystem(MatrixGain(np.eye(1, 7)))  # airspeed is the first air_data entry
    builder.Connect(plant.state_port, wind.vehicle_state_port)
    builder.Connect(wind.wind_world_port, plant.wind_world_port)
    builder.Connect(plant.air_data_port, select.get_input_port())
    builder.Connect(select.get_output_port(), wind.airspeed_port)
    builder.Connect(builder.AddSystem(ConstantVectorSource(trim.controls)).get_output_port(), plant.controls_port)
    diagram = builder.Build()  # an algebraic loop would raise here
    simulator = make_simulator(diagram)
    simulator.AdvanceTo(0.5)
    context = simulator.get_context()
    air = plant.air_data_port.Eval(plant.GetMyContextFromRoot(context))
    assert 3.0 < air[0] < 8.0
    assert wind.turbulence_port.Eval(wind.GetMyContextFromRoot(context)).any()
