"""Wind in qualification: the tracking bounds a windy mission is judged by, derived from physics, and the plots.

Multirotor (:func:`multirotor_displacement_m`): the hover closed loop (plant + the continuous-time
cascade, :mod:`controllers.analysis`) linearised by Drake with the plant's ``wind_world`` input
exported; its step response from a unit wind gives the largest horizontal displacement per unit drag
acceleration ``P`` (m per m/s^2; the loop's integral brings it back to zero, slowly). The linearisation
sees only the linear drag (the quadratic drag has no slope at rest), so the bound scales ``P`` by the
full drag acceleration of the design wind ``V_d = |w| + 3 sigma_u`` (``a = (rho CdA_x V_d / 2 + c_x)
V_d / m``): ``e_w = P a``. A windy mission's box corners are judged at ``1.1 m + e_w`` and its landing
position at ``1.0 m + e_w + v_s T_g``, the slide of the landed vehicle on its viscous gear (``v_s = m a(|w|)
/ (n_legs c_t)``) over its time on the ground.

Fixed wing (:func:`fixed_wing_bounds`): flying at airspeed ``V_a`` in the wind ``w`` (turbulence
``sigma_u``), the ground speed is at most ``V_a,max + |w| + 3 sigma_u`` (measured ``V_a,max``) and at least
``V_c - |w| - 3 sigma_u`` while cruising; the downwind turn at the bank limit ``phi`` has the radius
``R_d = (V_c + |w|)^2 / (g tan phi)`` (in still air ``V_c^2 / (g tan phi)``), so the track flown before a
landing latch stays within the route's box grown by the downwind turn diameter ``2 R_d`` plus the
switching distance (a path follower turns at most one diameter beyond a corner it starts turning at
the switching distance).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .checks import compare, guarded
from .traces import Trace

CORNER_TOLERANCE_M = 1.1
LANDING_TOLERANCE_M = 1.0
TURBULENCE_SIGMAS = 3.0


def design_wind(mission, height_m: float) -> tuple[float, float]:
    """``(|w|, sigma_u)`` (m/s) of the mission's steady wind and turbulence at ``height_m`` above ground."""
    from systems.wind_model import steady_wind

    config = mission.wind
    steady = float(np.linalg.norm(steady_wind(config.steady, height_m)[:2]))
    sigma = config.turbulence.intensities(height_m)[0] if config.turbulence is not None else 0.0
    return steady, float(sigma)


@lru_cache(maxsize=4)
def displacement_per_acceleration(params) -> float:
    """``P`` (m per m/s^2): the peak horizontal displacement of the linearised hover loop after a wind step,
    per unit linear-drag acceleration (module docstring)."""
    from pydrake.systems.framework import DiagramBuilder_
    from pydrake.systems.primitives import ConstantVectorSource_, Linearize
    from scipy.linalg import expm

    from controllers import analysis
    from vehicles.rdd2 import gains
    from vehicles.templates import quadrotor as qt

    plant = qt.QuadrotorPlant(params, contact_events=False)
    hover = qt.hover_state(params, (0.0, 0.0, 10.0))
    law = gains.log_linear(params, False)
    builder = DiagramBuilder_[float]()
    builder.AddSystem(plant)
    cascade = builder.AddSystem(analysis.ContinuousCascade(law, gains.rate_loop(params), gains.allocation(params),
                                                           analysis.hover_integral(law, params.weight_n)))
    reference = builder.AddSystem(ConstantVectorSource_[float](analysis._reference_vector(hover[0:3], 0.0)))
    builder.Connect(plant.GetOutputPort("state"), cascade.state_port)
    builder.Connect(reference.get_output_port(), cascade.flat_reference_port)
    builder.Connect(cascade.rotor_command_port, plant.GetInputPort("rotor_command"))
    builder.ExportInput(plant.wind_world_port, "wind")
    builder.ExportOutput(plant.state_port, "state")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant.GetMyMutableContextFromRoot(context).SetContinuousState(hover)
    diagram.get_input_port(0).FixValue(context, np.zeros(3))
    linear = Linearize(diagram, context, equilibrium_check_tolerance=1e-6)
    A, B, C = linear.A(), linear.B(), linear.C()
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = A, B[:, 0]  # a unit East wind step
    slowest = -max(e.real for e in np.linalg.eigvals(A))
    step = expm(M * min(0.25, 0.1 / max(slowest, 1e-3)))
    z = np.zeros(n + 1)
    z[n] = 1.0
    peak = 0.0
    for _ in range(int(10.0 / max(slowest, 1e-2) / min(0.25, 0.1 / max(slowest, 1e-3))) + 1):
        z = step @ z
        peak = max(peak, float(np.hypot(*(C @ z[:n])[0:2])))
    return peak / (params.linear_drag_n_s_m[0] / params.mass_kg)


def drag_acceleration(params, speed_m_s: float) -> float:
    """``(rho CdA_x V / 2 + c_x) V / m`` (m/s^2): the body-x drag of an air speed ``V`` over the mass."""
    k = 0.5 * params.air_density_kg_m3 * params.drag_area_m2[0]
    return (k * speed_m_s + params.linear_drag_n_s_m[0]) * speed_m_s / params.mass_kg


def multirotor_displacement_m(built) -> dict:
    """The derived wind displacement ``e_w`` and its parts for a windy multirotor mission (module docstring)."""
    params = built.vehicle.parameters
    height = float(np.max(built.mission.waypoints_enu_m[:, 2]))
    w, sigma = design_wind(built.mission, height)
    design = w + TURBULENCE_SIGMAS * sigma
    P = displacement_per_acceleration(params)
    a = drag_acceleration(params, design)
    slide = params.mass_kg * drag_acceleration(params, w) / (params.gear_point_count * params.gear_tangential_damping_n_s_m)
    return {"steady_wind_m_s": w, "sigma_u_m_s": sigma, "design_wind_m_s": design,
            "displacement_per_acceleration_m_per_m_s2": P, "drag_acceleration_m_s2": a, "displacement_m": P * a,
            "landed_slide_m_s": slide}


def multirotor_checks(name: str, built, trace: Trace) -> tuple[list, dict]:
    """The windy box corners and landing position at their derived tolerances (module docstring)."""
    from .rdd2 import CORNERS

    bound = multirotor_displacement_m(built)
    p = np.column_stack([trace.column(f"plant.state.position_world.{a}") for a in "xyz"])
    on_ground = trace.time_s[(p[:, 2] < 0.3) & (trace.time_s > trace.time_s[int(np.argmax(p[:, 2]))])]
    ground_s = float(trace.time_s[-1] - on_ground[0]) if on_ground.size else 0.0
    corner_tol = CORNER_TOLERANCE_M + bound["displacement_m"]
    landing_tol = LANDING_TOLERANCE_M + bound["displacement_m"] + bound["landed_slide_m_s"] * ground_s
    checks = []
    for corner, (x, y) in CORNERS.items():
        checks.append(guarded(name, f"wind_box_corner_{corner}", lambda x=x, y=y, corner=corner: compare(
            name, f"wind_box_corner_{corner}", float(np.min(np.hypot(p[:, 0] - x, p[:, 1] - y))), "<=", corner_tol,
            "m", detail=f"1.1 m + wind displacement {bound['displacement_m']:.3g} m")))
    checks.append(guarded(name, "wind_landing_position", lambda: compare(
        name, "wind_landing_position", float(np.hypot(*p[-1, :2])), "<=", landing_tol, "m",
        detail=f"1.0 m + {bound['displacement_m']:.3g} m + slide {bound['landed_slide_m_s']:.3g} m/s x {ground_s:.3g} s")))
    bound.update(corner_tolerance_m=corner_tol, landing_tolerance_m=landing_tol, time_on_ground_s=ground_s)
    return checks, bound


WIND_REPLACES = ("box_corner_east", "box_corner_northeast", "box_corner_north", "box_corner_home", "landing_position")
"""The still-air RDD2 checks a windy mission is judged by at their wind tolerances instead."""


def fixed_wing_bounds(mission, bank_limit_rad: float, gravity_m_s2: float) -> dict:
    """Ground-speed and downwind-turn bounds of a windy fixed-wing mission (module docstring)."""
    height = float(np.max(mission.waypoints_enu_m[:, 2]))
    w, sigma = design_wind(mission, height)
    vc = mission.cruise_speed_m_s
    tan_phi = math.tan(bank_limit_rad)
    return {"steady_wind_m_s": w, "sigma_u_m_s": sigma, "cruise_speed_m_s": vc,
            "turn_radius_still_air_m": vc ** 2 / (gravity_m_s2 * tan_phi),
            "turn_radius_downwind_m": (vc + w) ** 2 / (gravity_m_s2 * tan_phi),
            "ground_speed_upwind_min_m_s": vc - w - TURBULENCE_SIGMAS * sigma}


def fixed_wing_checks(name: str, mission, trace: Trace, bank_limit_rad: float, gravity_m_s2: float):
    """Ground speed within ``V_a,max + |w| + 3 sigma_u`` and the track within the route's box grown by ``2 R_d``
    plus the switching distance (module docstring)."""
    b = fixed_wing_bounds(mission, bank_limit_rad, gravity_m_s2)
    from geometry import quaternion

    x = np.column_stack([trace.column(f"plant.state.position_world.{a}") for a in "xyz"])
    vb = np.column_stack([trace.column(f"plant.state.velocity_body.{a}") for a in "xyz"])
    q = np.column_stack([trace.column(f"plant.state.attitude.{a}") for a in "wxyz"])
    ground = np.array([np.linalg.norm(quaternion.to_matrix(qi) @ v) for qi, v in zip(q, vb)])
    airspeed = trace.column("plant.air_data.airspeed")
    limit = float(np.max(airspeed)) + b["steady_wind_m_s"] + TURBULENCE_SIGMAS * b["sigma_u_m_s"]
    wp = np.asarray(mission.waypoints_enu_m)
    grow = 2.0 * b["turn_radius_downwind_m"] + mission.switching_distance_m
    lo, hi = wp[:, :2].min(axis=0) - grow, wp[:, :2].max(axis=0) + grow
    # the turns: while the route is flown, before a landing latch (the landing is a straight glide and roll-out)
    landing = "mission_logic.mission_status.landing"
    turning = trace.column(landing) < 0.5 if landing in trace.columns else np.ones(len(x), dtype=bool)
    outside = float(np.max(np.maximum(lo - x[turning, :2], x[turning, :2] - hi).clip(min=0.0)))
    checks = [
        guarded(name, "wind_ground_speed", lambda: compare(
            name, "wind_ground_speed", float(np.max(ground)), "<=", limit, "m/s",
            detail=f"max airspeed + |w| + 3 sigma_u = {limit:.3g} m/s")),
        guarded(name, "wind_turn_radius_downwind", lambda: compare(
            name, "wind_turn_radius_downwind", outside, "<=", 0.0, "m",
            detail=f"track before the landing outside the route box grown by 2 R_d + switching = {grow:.3g} m "
                   f"(R_d = {b['turn_radius_downwind_m']:.3g} m, still air {b['turn_radius_still_air_m']:.3g} m)")),
    ]
    b.update(ground_speed_limit_m_s=limit, max_ground_speed_m_s=float(np.max(ground)), box_growth_m=grow)
    return checks, b


def plot_wind(ax, trace: Trace) -> bool:
    """Wind components (ENU) and the turbulence on ``ax``; False (nothing drawn) for a trace without wind."""
    if "wind.wind_world.wind_world.x" not in trace.columns:
        return False
    t = trace.time_s
    for axis, color in zip("xyz", ("#1b9e77", "#d95f02", "#7570b3")):
        ax.plot(t, trace.column(f"wind.wind_world.wind_world.{axis}"), color=color, linewidth=0.8,
                label=f"wind {'ENU'['xyz'.index(axis)]}")
    ax.set_xlabel("time [s]"), ax.set_ylabel("wind [m/s]"), ax.set_title("wind at the vehicle (ENU)")
    ax.legend(ncol=3), ax.grid(alpha=0.3)
    return True


def figure(trace: Trace, mission):
    """A figure of the wind components, or None for a trace without wind."""
    if "wind.wind_world.wind_world.x" not in trace.columns:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(11, 6), dpi=120, layout="constrained", sharex=True)
    plot_wind(axes[0], trace)
    t = trace.time_s
    for axis in "uvw":
        axes[1].plot(t, trace.column(f"wind.turbulence.turbulence.{axis}"), linewidth=0.8, label=f"turbulence {axis}")
    axes[1].set_xlabel("time [s]"), axes[1].set_ylabel("[m/s]"), axes[1].legend(ncol=3), axes[1].grid(alpha=0.3)
    axes[1].set_title("Dryden turbulence (u along the mean wind, v left, w up)")
    fig.suptitle(f"{mission.vehicle.upper()} mission {mission.name}: wind")
    return fig
