"""The compiled outer-loop tick (vehicles.cubs2.outer_loop_kernel through OuterLoop.tick) against the generic
:func:`~vehicles.cubs2.outer_loop.outer_loop_tick` on the packed state, to 1e-12.

Truth: the generic tick (unpack, tick, pack). The states come from a flight written out here, not simulated:
the navigation record of an aircraft that rolls down the runway, rotates, climbs out and flies the route (with
noise and dropped samples), so every takeoff phase, the hand-over blend, the route wrap and invalid samples are
met; each tick is compared, then the generic state carries on.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from systems.avionics import NAVIGATION_ESTIMATE
from vehicles import missions
from vehicles.cubs2 import gains
from vehicles.cubs2 import outer_loop as ol
from vehicles.cubs2.takeoff import Phase, TakeoffParameters


def navigation(t, rng, path, valid):
    """A navigation record at time ``t`` (s): on the runway accelerating at 1.5 m/s^2, then climbing from
    t = 4 s, then along the planned path at 4.5 m/s, with noise."""
    nav = np.zeros(NAVIGATION_ESTIMATE.size)
    if t < 4.0:
        along, speed, z, climb = 0.75 * t * t, 1.5 * t, 0.05, 0.0
    else:
        along, speed = 12.0 + 6.0 * (t - 4.0), 6.0
        z, climb = min(0.05 + 0.8 * (t - 4.0), 3.2), (0.8 if t < 8.0 else 0.0)
    i = int(along / path.spacing_m) % path.size
    heading = path.course[i]
    nav[NAVIGATION_ESTIMATE.slice("position_world")] = (path.x[i], path.y[i], z)
    nav[NAVIGATION_ESTIMATE.slice("euler_rpy")] = (0.1 * math.sin(t), -0.05, heading)
    nav[NAVIGATION_ESTIMATE.slice("velocity_world")] = (speed * math.cos(heading), speed * math.sin(heading), climb)
    nav[NAVIGATION_ESTIMATE.slice("angular_velocity_body")] = (0.02, -0.01, 0.3 * path.curvature[i] * speed)
    nav += rng.normal(scale=0.01, size=nav.size)
    nav[NAVIGATION_ESTIMATE.slice("valid")] = 1.0 if valid else 0.0
    return nav


@pytest.mark.parametrize("mission, takeoff", [
    ("takeoff", TakeoffParameters()),
    ("pattern", TakeoffParameters(runway_heading_rad=0.3)),
    ("mission", TakeoffParameters(enabled=False)),
])
def test_the_compiled_tick_is_the_generic_tick(mission, takeoff):
    params = ol.OuterLoopParameters(route=gains.mission_route(missions.mission("cubs2", mission)), takeoff=takeoff)
    loop = ol.OuterLoop(params)
    rng = np.random.default_rng(7)
    state = ol.initial_state()
    phases, worst = set(), 0.0
    for k in range(1000):  # 20 s
        nav = navigation(0.02 * k, rng, params.planned_route, valid=rng.random() > 0.05)
        x = ol.pack_state(state, params)
        state = ol.outer_loop_tick(params, state, ol.measurement_from_navigation(nav, state.estimator.previous))
        want = ol.pack_state(state, params)
        got = loop.tick(x, nav)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12, err_msg=f"tick {k}")
        worst = max(worst, float(np.max(np.abs(got - want))))
        phases.add(state.takeoff.phase)
    if takeoff.enabled:
        assert phases == {Phase.GROUND_ROLL, Phase.ROTATION, Phase.CLIMB_OUT, Phase.HANDOVER, Phase.CRUISE}
    else:
        assert phases == {Phase.CRUISE}
