"""Tests of the CUBS2 outer loop: its parameter set, the takeoff phase, the tick, the system and closed loops.

The generic laws it composes (mocap smoother, guidance, TECS, attitude and sticks) are tested in
``tests/controllers/fixed_wing/``. Independent truths here: the reference's default route, the
review-sim numbers quoted by the spec (the reference loop's AltitudeHold tail mean 2.62 m, now removed), the §10
takeoff-stage clauses and the takeoff decision
(full throttle on the wheels, rotation above 1.2 x the 3.44 m/s stall speed, climb-out, hand-over
without a jump). The closed loops run a real Drake diagram: FixedWingPlant (gear on) -> a truth
adapter (plant state -> NAVIGATION_ESTIMATE, below) -> OuterLoop -> OnboardStabilizerSurrogate ->
plant, simulated with make_simulator; rows are post-tick values at every 0.02 s tick
(AdvanceTo + AdvancePendingEvents, architecture.md §7).

The surrogate is a stand-in: these closed loops verify the outer loop and its assumed stick
boundary, not the real stabilizer.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from truths import quat_to_matrix

from geometry import quaternion, rotations
from systems.avionics import NAVIGATION_ESTIMATE, navigation_estimate
from systems.simulation import make_simulator
from controllers.fixed_wing import mocap_smoother as ms
from geometry._scalar import wrap_angle
from vehicles.cubs2 import gains
from vehicles.cubs2 import outer_loop as ol
from vehicles.cubs2 import params as cubs2
from vehicles.cubs2 import surrogate as sg
from vehicles.cubs2 import takeoff as tk
from vehicles.templates.fixed_wing import FixedWingPlant, wheel_heights
from vehicles.templates.trim import trim_level_flight

DT = 0.02
TAKEOFF_ROUTE = [(0, 0, 0), (30, 0, 3), (60, 0, 3), (90, 0, 3), (120, 0, 3), (150, 0, 3), (180, 0, 3)]
PHASE = ol.OUTER_LOOP_STATUS.slice("phase").start
TECS_THRUST = ol.OUTER_LOOP_STATUS.slice("tecs_thrust").start


# --- the CUBS2 parameter set ------------------------------------------------------------------


def test_default_route_is_the_reference_route():
    route = gains.ROUTE
    assert route.n_segments == 6 and route.cruise_speed_m_s == 4.5 and route.switching_distance_m == 4.0
    np.testing.assert_array_equal(route.waypoints_m[1], [-8.0, -8.0, 3.0])
    assert route.segment_heading(1) == pytest.approx(-3.0 * math.pi / 4)



def test_the_cubs2_set_is_the_reference_tuning_but_tecs():
    assert gains.VEHICLE.weight_n == pytest.approx(0.063 * 9.81) and gains.VEHICLE.max_thrust_n == 0.30
    assert gains.ESTIMATOR.weights == pytest.approx((0.715390, 0.171796, 0.049023), abs=1e-6)
    assert gains.TECS.vehicle is gains.VEHICLE
    # Issue 18: the energy-distribution pitch is B321 (positive nose-down), so more climb asks for a
    # negative pitch; the reference's +0.075 had the other sign and no integral.
    assert gains.TECS.pitch_kp < 0.0 and gains.TECS.pitch_ki < 0.0 and gains.TECS.pitch_integral_limit_rad > 0.0
    assert gains.ATTITUDE.roll_limit_rad == pytest.approx(math.pi / 6)
    assert {r.sample_period_s for r in (gains.TECS, gains.ESTIMATOR, gains.ATTITUDE)} == {DT}
    p = ol.OuterLoopParameters()
    assert (p.route, p.tecs, p.attitude, p.estimator) == (gains.ROUTE, gains.TECS, gains.ATTITUDE, gains.ESTIMATOR)
    assert p.sample_period_s == DT and p.stabilizer_command_us == 2000.0
    straight = gains.straight_route(3.0, cruise_speed_m_s=5.0)
    assert straight.n_segments == 6 and straight.cruise_speed_m_s == 5.0
    assert straight.cross_track_steering_m == gains.ROUTE.cross_track_steering_m


# --- parameters -------------------------------------------------------------------------------


@pytest.mark.parametrize("make, field", [
    (lambda: tk.TakeoffParameters(climbout_altitude_m=0.2), r"TakeoffParameters\.climbout_altitude_m"),
    (lambda: tk.TakeoffParameters(rotation_speed_m_s=0.0), r"TakeoffParameters\.rotation_speed_m_s"),
    (lambda: tk.TakeoffParameters(handover_time_s=0.0), r"TakeoffParameters\.handover_time_s"),
    (lambda: tk.TakeoffParameters(yaw_stick_limit=2.0), r"TakeoffParameters\.yaw_stick_limit"),
    (lambda: tk.TakeoffParameters(enabled=1), r"TakeoffParameters\.enabled"),
    (lambda: ol.OuterLoopParameters(estimator=replace(gains.ESTIMATOR, sample_period_s=0.01)),
     r"OuterLoopParameters: the records' sample_period_s"),
    (lambda: ol.OuterLoopParameters(route="east"), r"OuterLoopParameters\.route must be a RouteParameters"),
    (lambda: ol.OuterLoopParameters(stabilizer_command_us=math.nan), r"OuterLoopParameters\.stabilizer_command_us"),
    (lambda: ol.OuterLoop("loop"), r"params must be an OuterLoopParameters, got str"),
])
def test_bad_outer_loop_parameters_name_the_field(make, field):
    with pytest.raises(ValueError, match=field):
        make()



def test_a_route_the_aircraft_cannot_fly_is_refused_when_the_loop_is_built():
    tiny = [(0, 0, 3), (2, 0, 3), (2, 2, 3), (0, 2, 3), (0, 0, 3)]  # 2 m sides: 90 deg corners far below r_min
    params = ol.OuterLoopParameters(route=gains.route(waypoints_m=tiny))
    with pytest.raises(ValueError, match=r"route leg on segment.* cannot be flown at 4.5 m/s .*minimum turn radius"):
        ol.OuterLoop(params)
    # the planning speed is max(cruise, 4.5 m/s) and the bank limit the attitude record's 30 deg
    limits = ol.OuterLoopParameters(route=gains.route(cruise_speed_m_s=5.0)).route_limits
    assert limits.speed_m_s == 5.0 and limits.maximum_bank_rad == pytest.approx(math.pi / 6)
    assert ol.OuterLoopParameters(route=gains.route(cruise_speed_m_s=4.0)).speed_setpoint_m_s == 4.5


# --- takeoff phase (pure) ----------------------------------------------------------------------


def flight(z=0.08, speed=0.0, gamma=0.0, yaw=0.0):
    return ms.FlightState((0.0, 0.0, z), (0.0, 0.0, yaw), (speed, 0.0, 0.0), speed, gamma, 0.0, (0.0, 0.0, 0.0))


def takeoff(state, est, measured_z=0.08, params=tk.TakeoffParameters(), heading=0.0):
    return tk.takeoff_step(params, gains.ATTITUDE, gains.VEHICLE, state, est, measured_z, heading)


def test_takeoff_first_tick_picks_ground_roll_or_cruise():
    law = takeoff(tk.takeoff_initial_state(), flight(), measured_z=0.1, heading=-2.356)
    assert law.state.phase == tk.Phase.GROUND_ROLL and law.state.blend == 0.0
    assert law.thrust == 0.30 and law.pitch == 0.0 and law.roll_target == 0.0
    assert law.state.runway_heading == -2.356
    airborne = takeoff(tk.takeoff_initial_state(), flight(z=0.0), measured_z=3.0)  # the estimate still starts at 0
    assert airborne.state.phase == tk.Phase.CRUISE and airborne.state.blend == 1.0
    off = takeoff(tk.takeoff_initial_state(), flight(), measured_z=0.1, params=tk.TakeoffParameters(enabled=False))
    assert off.state.phase == tk.Phase.CRUISE
    fixed = takeoff(tk.takeoff_initial_state(), flight(), params=tk.TakeoffParameters(runway_heading_rad=0.3))
    assert fixed.state.runway_heading == 0.3


def test_takeoff_transitions_and_laws():
    p = tk.TakeoffParameters()
    s = takeoff(tk.takeoff_initial_state(), flight()).state
    # Ground roll: below the rotation speed it stays; the rudder holds the runway heading
    # (yaw -0.1 right of runway 0 -> positive, nose-left yaw stick 2 * 0.1).
    law = takeoff(s, flight(speed=p.rotation_speed_m_s - 1e-9, yaw=-0.1))
    assert law.state.phase == tk.Phase.GROUND_ROLL and law.yaw_target == pytest.approx(0.2)
    assert law.yaw_step is None
    assert takeoff(s, flight(yaw=1.0)).yaw_target == -0.5  # clipped at yaw_stick_limit
    # Rotation at 1.2 x 3.44 = 4.128 m/s: the pitch command moves nose-up at 0.5 rad/s (0.01 rad per tick).
    assert p.rotation_speed_m_s == pytest.approx(4.128)
    law = takeoff(s, flight(speed=p.rotation_speed_m_s))
    assert law.state.phase == tk.Phase.ROTATION and law.pitch == pytest.approx(-0.01) and law.thrust == 0.30
    for _ in range(30):
        law = takeoff(law.state, flight(speed=5.0))
    assert law.state.phase == tk.Phase.ROTATION and law.pitch == pytest.approx(-0.15)  # B321 -0.15 = 0.15 nose up
    # Lift-off at z >= 0.25: climb-out, bank limited, the yaw stick fades.
    law = takeoff(law.state, flight(z=0.25, speed=5.0, gamma=0.2))
    assert law.state.phase == tk.Phase.CLIMB_OUT and law.roll_target is None
    assert law.roll_limit == 0.26 and law.yaw_target == 0.0 and law.yaw_step == pytest.approx(0.02)
    assert law.pitch == pytest.approx(-0.15)  # gamma on target: no correction
    low = takeoff(law.state, flight(z=1.0, speed=5.0, gamma=0.1))  # too shallow: pull the nose up
    assert low.pitch < law.pitch
    # Hand-over at 2.5 m: the blend weight rises by 0.02 per tick and CRUISE follows after 1 s.
    law = takeoff(law.state, flight(z=2.5, speed=6.0, gamma=0.2))
    assert law.state.phase == tk.Phase.HANDOVER and law.state.blend == pytest.approx(0.02)
    assert law.roll_limit == gains.ATTITUDE.roll_limit_rad
    for k in range(48):
        law = takeoff(law.state, flight(z=3.0, speed=6.0, gamma=0.2))
        assert law.state.phase == tk.Phase.HANDOVER
    assert law.state.blend == pytest.approx(0.98)
    law = takeoff(law.state, flight(z=3.0, speed=6.0, gamma=0.2))
    assert law.state.phase == tk.Phase.CRUISE and law.state.blend == 1.0
    # No way back: CRUISE stays CRUISE on the ground.
    assert takeoff(law.state, flight(z=0.08)).state.phase == tk.Phase.CRUISE


# --- the whole tick ------------------------------------------------------------------------------


def ground_measurement(yaw=0.0):
    return ms.Measurement((0.0, 0.0, 0.1), (0.0, 0.0, yaw), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def test_first_tick_on_the_ground_is_full_throttle_through_tecs_commands():
    params = ol.OuterLoopParameters(route=gains.route(waypoints_m=TAKEOFF_ROUTE))
    s = ol.outer_loop_tick(params, ol.initial_state(), ground_measurement())
    assert s.takeoff.phase == tk.Phase.GROUND_ROLL
    assert s.outputs.command[3] == 1.0 and s.outputs.tecs.thrust == 0.30
    # Without the takeoff phase the reference's own first tick also shows full throttle (T_ff saturates).
    ref = ol.OuterLoopParameters(route=params.route, takeoff=tk.TakeoffParameters(enabled=False))
    r = ol.outer_loop_tick(ref, ol.initial_state(), ground_measurement())
    assert r.takeoff.phase == tk.Phase.CRUISE and r.outputs.command[3] == 1.0
    assert r.outputs.tecs_thrust == r.outputs.tecs.thrust == 0.30
    # The tracking term (pre(thrust) = 0 against a saturated T_ff) pulls the thrust integral down at once.
    assert -gains.TECS.thrust_integral_limit_n <= r.tecs.thrust.integral < -0.5 * gains.TECS.thrust_integral_limit_n


def test_pack_unpack_round_trip():
    params = ol.OuterLoopParameters()
    s = ol.initial_state()
    for k in range(5):
        s = ol.outer_loop_tick(params, s, ms.Measurement((0.1 * k, -0.2 * k, 0.1), (0.0, -0.19, -2.3),
                                                         (1.0, -1.0, 0.0), (0.0, 0.01, 0.0)))
    x = ol.pack_state(s, params)
    assert x.shape == (ol.STATE_SIZE,)
    back = ol.unpack_state(x)
    np.testing.assert_array_equal(ol.pack_state(back, params), x)
    assert back.takeoff.phase == s.takeoff.phase and back.waypoint == s.waypoint
    nxt = ol.outer_loop_tick(params, back, ground_measurement())
    np.testing.assert_array_equal(ol.pack_state(nxt, params),
                                  ol.pack_state(ol.outer_loop_tick(params, s, ground_measurement()), params))


def test_outer_loop_system_runs_the_pure_tick_at_50_hz_from_t0():
    params = ol.OuterLoopParameters()
    system = ol.OuterLoop(params)
    ctx = system.CreateDefaultContext()
    q = quaternion.normalize([0.9, 0.0, -0.1, -0.4])
    nav = navigation_estimate(0.0, [0.5, -0.5, 0.1], [1.0, -0.5, 0.0], np.zeros(3), q, [0.0, 0.02, -0.1])
    system.navigation_estimate_port.FixValue(ctx, nav)
    sim = Simulator(system, ctx)
    sim.Initialize()
    np.testing.assert_array_equal(system.command_port.Eval(ctx), np.zeros(4))  # before the t = 0 tick
    m = ol.measurement_from_navigation(nav, ms.ZERO_MEASUREMENT)
    s = ol.initial_state()
    for k in range(5):
        sim.AdvanceTo(k * DT)
        sim.AdvancePendingEvents()
        s = ol.outer_loop_tick(params, s, m)
        x = ol.pack_state(s, params)
        np.testing.assert_array_equal(system.command_port.Eval(ctx), x[:4])
        np.testing.assert_array_equal(system.status_port.Eval(ctx), x[ol._SLICES[4]])
    est = ol.FLIGHT_STATE.unpack(system.estimate_port.Eval(ctx))
    assert est.position[2] == pytest.approx(s.estimator.estimate.position_m[2])
    # Outputs hold between ticks.
    before = system.command_port.Eval(ctx).copy()
    sim.AdvanceTo(4 * DT + 0.015)
    np.testing.assert_array_equal(system.command_port.Eval(ctx), before)


def test_invalid_navigation_sample_is_a_repeated_packet():
    nav = navigation_estimate(0.0, [1.0, 2.0, 3.0], [4.0, 0.0, 0.0], np.zeros(3), [1, 0, 0, 0], np.zeros(3),
                              valid=False)
    prev = ground_measurement(0.3)
    assert ol.measurement_from_navigation(nav, prev) is prev


# --- closed loops --------------------------------------------------------------------------------


class TruthNavigation(LeafSystem):
    """Test adapter: the plant's true state as a NAVIGATION_ESTIMATE (valid, timestamped, zero acceleration)."""

    def __init__(self):
        super().__init__()
        self.state_port = self.DeclareVectorInputPort("state", 13)
        self.navigation_estimate_port = NAVIGATION_ESTIMATE.declare_output(self, self._calc)

    def _calc(self, context, output):
        s = self.state_port.Eval(context)
        q = s[6:10] / np.linalg.norm(s[6:10])
        output.SetFromVector(navigation_estimate(context.get_time(), s[0:3], quaternion.to_matrix(q) @ s[3:6],
                                                 np.zeros(3), q, s[10:13]))


def fly(params: ol.OuterLoopParameters, x0, t_end: float) -> dict:
    """Simulate plant + truth + OuterLoop + surrogate; post-tick rows every 0.02 s as arrays."""
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("plant", FixedWingPlant(cubs2.CUBS2, x0))
    truth = builder.AddNamedSystem("truth", TruthNavigation())
    loop = builder.AddNamedSystem("outer_loop", ol.OuterLoop(params))
    surrogate = builder.AddNamedSystem("surrogate", sg.OnboardStabilizerSurrogate())
    builder.Connect(plant.state_port, truth.state_port)
    builder.Connect(truth.navigation_estimate_port, loop.navigation_estimate_port)
    builder.Connect(loop.command_port, surrogate.pilot_command_port)
    builder.Connect(plant.state_port, surrogate.vehicle_state_port)
    builder.Connect(surrogate.controls_port, plant.controls_port)
    diagram = builder.Build()
    sim = make_simulator(diagram)
    root = sim.get_mutable_context()
    sim.Initialize()
    pc, lc, sc = (s.GetMyContextFromRoot(root) for s in (plant, loop, surrogate))
    rows = {k: [] for k in ("t", "state", "command", "tecs", "status", "estimate", "controls")}
    for k in range(int(round(t_end / DT)) + 1):
        sim.AdvanceTo(k * DT)
        sim.AdvancePendingEvents()
        rows["t"].append(k * DT)
        rows["state"].append(plant.state_port.Eval(pc).copy())
        rows["command"].append(loop.command_port.Eval(lc).copy())
        rows["tecs"].append(loop.tecs_commands_port.Eval(lc).copy())
        rows["status"].append(loop.status_port.Eval(lc).copy())
        rows["estimate"].append(loop.estimate_port.Eval(lc).copy())
        rows["controls"].append(surrogate.controls_port.Eval(sc).copy())
    out = {k: np.array(v) for k, v in rows.items()}
    x = out["state"]
    q = x[:, 6:10] / np.linalg.norm(x[:, 6:10], axis=1, keepdims=True)
    out["ypr"] = np.array([rotations.matrix_to_euler(quat_to_matrix(qi), "B321") for qi in q])
    out["airspeed"] = np.linalg.norm(x[:, 3:6], axis=1)
    out["on_wheels"] = np.array([min(wheel_heights(s, cubs2.CUBS2)) <= 0.0 for s in x])  # touching or loaded
    out["phase"] = out["status"][:, PHASE]
    return out


@pytest.fixture(scope="module")
def trim5():
    return trim_level_flight(FixedWingPlant(cubs2.CUBS2), 5.0, altitude_m=3.0)


@pytest.fixture(scope="module")
def level_hold(trim5):
    route = gains.straight_route(3.0, cruise_speed_m_s=5.0, switching_distance_m=3.0)
    return fly(ol.OuterLoopParameters(route=route), np.array(trim5.state), 20.0)


def test_level_flight_hold_from_trim(level_hold):
    """From the 5 m/s trim on a straight East route at 3 m: altitude within 0.1 m, heading and track held."""
    r = level_hold
    assert np.all(r["phase"] == tk.Phase.CRUISE)
    z_err = np.abs(r["state"][:, 2] - 3.0)
    assert z_err.max() < 0.3  # measured 0.257 m at 0.8 s: TECS's integrals act on the estimate, which starts at zero
    tail = r["t"] >= 10.0
    assert z_err[tail].max() < 0.05  # measured 0.027 m
    assert np.abs(r["ypr"][:, 0]).max() < 1e-3  # heading error (rad)
    assert np.abs(r["state"][:, 1]).max() < 1e-3  # cross-track (m)
    assert np.abs(r["ypr"][:, 2]).max() < 1e-3  # wings level
    assert r["airspeed"][tail].min() > 4.9 and r["airspeed"][tail].max() < 5.05  # measured 4.95..4.98: held at 5


def test_heading_capture_and_hold_in_level_flight(trim5):
    """HeadingHold-like: the trim rotated to yaw -0.5 rad; the loop turns onto the East track and holds 3 m."""
    x0 = np.array(trim5.state)
    x0[6:10] = quaternion.product([math.cos(-0.25), 0.0, 0.0, math.sin(-0.25)], x0[6:10])
    route = gains.straight_route(3.0, cruise_speed_m_s=5.0, switching_distance_m=3.0)
    r = fly(ol.OuterLoopParameters(route=route), x0, 20.0)
    tail = r["t"] >= 15.0
    assert np.abs(r["ypr"][tail, 0]).max() < 0.01  # measured 0.0036 rad
    assert np.abs(r["state"][tail, 1]).max() < 0.02  # measured 0.008 m
    assert np.abs(r["state"][:, 2] - 3.0).max() < 0.3  # measured 0.246 m (the start-up of the estimate)
    assert np.abs(r["ypr"][:, 2]).max() < 0.45  # measured 0.37 rad bank


def test_altitude_hold_scenario_holds_3_m_at_the_minimum_airspeed(trim5):
    """AltitudeHold (cruise 4.0 m/s, below the 4.5 m/s minimum airspeed): no standing offset, speed held.

    The reference's loop left the review sim's 2.62 m tail mean (0.38 m low) at 5.22 m/s (issue 18);
    with the energy-distribution loop closed on the speed, both errors go."""
    route = gains.straight_route(3.0, cruise_speed_m_s=4.0, switching_distance_m=3.0)
    r = fly(ol.OuterLoopParameters(route=route), np.array(trim5.state), 16.0)
    tail = slice(len(r["t"]) // 2, None)
    mean_z = r["state"][tail, 2].mean()
    assert abs(mean_z - 3.0) < 1.5 and r["airspeed"][tail].min() > 2.0  # the §10 altitude clauses
    assert abs(mean_z - 3.0) < 0.05  # measured 2.982 m
    assert np.abs(r["state"][tail, 2] - 3.0).max() < 0.08  # measured 0.038 m
    assert abs(r["airspeed"][tail].mean() - gains.MINIMUM_AIRSPEED_M_S) < 0.1  # measured 4.49..4.54 m/s


@pytest.fixture(scope="module")
def takeoff_run():
    route = gains.route(waypoints_m=TAKEOFF_ROUTE, cruise_speed_m_s=4.5)
    return fly(ol.OuterLoopParameters(route=route), cubs2.initial_state(), 9.0)


def first(mask) -> int:
    idx = np.flatnonzero(mask)
    assert idx.size, "event never happened"
    return int(idx[0])


def test_takeoff_full_throttle_while_on_the_wheels(takeoff_run):
    r = takeoff_run
    wheels = r["on_wheels"]
    assert wheels[0] and wheels.sum() > 50
    assert np.all(r["command"][wheels, 3] == 1.0)
    assert np.all(r["tecs"][wheels, 1] == 0.30)
    assert np.all(np.isin(r["phase"][wheels], [tk.Phase.GROUND_ROLL, tk.Phase.ROTATION]))
    held = wheels & (r["t"] > 0.0)  # the 200 Hz hold sampled the pre-tick zero stick at t = 0
    assert np.all(r["controls"][held, 3] == 1.0)
    assert np.abs(r["controls"][wheels, 0]).max() < 1e-6  # wings level
    assert np.abs(r["ypr"][wheels, 0]).max() < 1e-6  # the runway heading (East) held


def test_takeoff_rotation_starts_above_the_rotation_speed(takeoff_run):
    r = takeoff_run
    v_rot = tk.TakeoffParameters().rotation_speed_m_s
    speed_est = r["estimate"][:, ol.FLIGHT_STATE.slice("speed").start]
    k = first(r["phase"] == tk.Phase.ROTATION)
    assert speed_est[k] >= v_rot > speed_est[k - 1]
    assert r["airspeed"][k] > v_rot  # the estimate lags the truth on the accelerating roll
    assert np.all(r["tecs"][:k, 0] == 0.0)  # level-fuselage pitch command before the rotation
    # Then the command moves nose-up (B321 negative) at 0.01 rad per tick to the 0.15 rad climb pitch.
    np.testing.assert_allclose(r["tecs"][k:k + 15, 0], -0.01 * np.arange(1, 16), atol=1e-12)
    # The main wheels leave the runway after the rotation started, for good, and within 1 s of the
    # rotation start the nose is more than 0.1 rad higher (B321 pitch lower).
    liftoff = first(~r["on_wheels"] & (r["t"] > r["t"][k]))
    assert np.all(~r["on_wheels"][liftoff:])
    assert r["ypr"][k:k + 50, 1].min() < r["ypr"][k, 1] - 0.1


def test_takeoff_climb_out_holds_the_flight_path_angle(takeoff_run):
    r = takeoff_run
    climb = r["phase"] == tk.Phase.CLIMB_OUT
    k = first(climb)
    settled = np.flatnonzero(climb & (r["t"] >= r["t"][k] + 0.5))
    assert settled.size > 20
    v = np.array([quat_to_matrix(s[6:10] / np.linalg.norm(s[6:10])) @ s[3:6] for s in r["state"][settled]])
    gamma = np.arcsin(v[:, 2] / np.linalg.norm(v, axis=1))  # the true flight-path angle
    assert np.abs(gamma - 0.2).max() < 0.04  # measured within 0.03 rad of 0.2
    assert np.all(r["command"][climb, 3] == 1.0)
    assert r["state"][k, 2] >= 0.2 and r["estimate"][k, 2] >= 0.25


def test_takeoff_hands_over_to_tecs_without_a_jump(takeoff_run):
    r = takeoff_run
    h = first(r["phase"] == tk.Phase.HANDOVER)
    c = first(r["phase"] == tk.Phase.CRUISE)
    assert r["estimate"][h, 2] >= 2.5 > r["estimate"][h - 1, 2]
    assert (c - h) == 49  # 1 s blend: 0.02 .. 0.98 in HANDOVER, 1 in CRUISE
    # The jump that an instant switch would have made (TECS's own thrust against full thrust) ...
    instant_jump = abs(1.0 - r["status"][h, TECS_THRUST] / 0.30)
    assert instant_jump > 0.5
    # ... and the largest per-tick stick change from 0.2 s before the hand-over to 0.5 s after CRUISE.
    window = slice(h - 10, c + 25)
    steps = np.abs(np.diff(r["command"][window], axis=0)).max(axis=0)
    assert steps[3] <= 0.02 + 1e-12  # throttle: at most 1/50 per tick
    assert steps[1] <= 0.03  # pitch stick (measured 0.023 per tick)
    assert steps[0] <= 0.06 and steps[2] == 0.0
    # From CRUISE on, TECS alone: the thrust in force is TECS's own.
    np.testing.assert_allclose(r["tecs"][c:, 1], r["status"][c:, TECS_THRUST], atol=0)


def test_takeoff_stage_meets_the_qualification_clauses(takeoff_run):
    """cubs2.md §10 takeoff clauses, evaluated on the post-tick rows of the 9 s takeoff scenario."""
    r = takeoff_run
    x, z, v = r["state"][-1, 0], r["state"][-1, 2], r["airspeed"][-1]
    assert z > 2.0 and x > 8.0 and v > 3.0  # measured 3.15 m, 43.4 m, 4.95 m/s
    assert np.abs(r["ypr"][:, 2]).max() < 0.45
    airborne = (r["state"][:, 2] > 0.25) & (r["airspeed"] > 3.0)
    assert (~airborne).any() and airborne.any()
    assert r["command"][~airborne, 3].min() > 0.99
    assert np.abs(r["command"][airborne, 3] - r["tecs"][airborne, 1] / 0.30).max() < 1e-6
    assert r["command"][airborne, 3].min() < 0.9


def test_ground_roll_holds_the_runway_heading_off_the_axes():
    """Mission start (yaw -135 deg, default route): the rudder keeps the runway heading until lift-off."""
    x0 = cubs2.initial_state()
    x0[6:10] = (0.38268343236508984, 0.0, 0.0, -0.9238795325112867)
    r = fly(ol.OuterLoopParameters(), x0, 3.0)
    wheels = r["on_wheels"]
    heading_error = np.array([wrap_angle(y + 3.0 * math.pi / 4) for y in r["ypr"][:, 0]])
    # Measured 0.065 rad: the estimate starts at yaw 0, so the first ticks steer right until it converges.
    assert np.abs(heading_error[wheels]).max() < 0.1
    assert abs(heading_error[wheels][-1]) < 0.05  # measured 0.034 rad at lift-off
    assert np.all(r["command"][wheels, 3] == 1.0)
