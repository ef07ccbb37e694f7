"""The fixed-wing landing gear: spring-damper wheels on the ground plane z = 0 and tail-wheel steering (cubs2.md §2.4).

The contact geometry is :func:`systems.contact.point_kinematics` and :func:`systems.contact.body_wrench`;
the gate ``h < 0`` is a value branch that :class:`~vehicles.templates.fixed_wing.FixedWingPlant`
localises with witness functions.
"""

from __future__ import annotations

from geometry import quaternion
from geometry._scalar import clip, vector
from systems import contact
from systems import rigid_body as rb

from ._math import math_of
from .parameters import FixedWingParameters, check_parameters


def _ground(R, s, rudder, params):
    """Body force and moment lists, world wheel forces and heights: the body of :func:`ground_wrench`."""
    k, cv, cxy, mu, nmax, steer, tail = params._gear
    points = params.gear.points_body
    heights, velocities = contact.point_kinematics(R, s[0:3], s[3:6], s[10:13], points)
    forces = []
    for h, (vx, vy, vz) in zip(heights, velocities):
        if h < 0.0:  # the contact gate; localised by the touchdown / lift-off witnesses
            normal = clip(k * (-h) - cv * vz, 0.0, nmax)
            fx, fy = -cxy * vx, -cxy * vy
            scale = mu * normal / (math_of(fx).sqrt(fx * fx + fy * fy) + 1e-9)
            if scale > 1.0:
                scale = 1.0
            forces.append((scale * fx, scale * fy, normal))
        else:
            forces.append((0.0, 0.0, 0.0))
    if not any(h < 0.0 for h in heights):  # in the air: skip the (zero) wrench sum
        return [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], forces, heights
    force, moment = contact.body_wrench(R, points, forces)
    if tail is not None and heights[tail] < 0.0:
        vtx = velocities[tail][0]  # world-x velocity only: a reference quirk kept for parity
        steer_angle = params._limits[2] * clip(rudder, -1.0, 1.0)  # FLU sign, not flipped
        moment[2] = moment[2] + steer * steer_angle * (math_of(vtx).sqrt(vtx * vtx + 1.0) - 1.0)
    return force, moment, forces, heights


def ground_wrench(state, rudder_command, params: FixedWingParameters):
    """``(F_ground, M_ground, wheel_forces_world, heights)`` of the landing gear, cubs2.md §2.4.

    Per wheel at ``r_i`` (FLU body): height ``h = p_z + (R r_i)_z``; while ``h < 0`` the world
    force is ``(s f_x, s f_y, clip(-k h - c_v v_z, 0, N_max))`` with the viscous tangential force
    ``f = -c_xy (v_x, v_y)`` capped by ``s = min(1, mu N / (|f| + 1e-9))``; otherwise zero. The
    body wrench sums ``R^T F_i`` and ``r_i x R^T F_i``; while the tail wheel is down its steering
    adds the body yaw moment ``gain * max_rudder * clip(rud, -1, 1) * (sqrt(v_x^2 + 1) - 1)``, with
    ``v_x`` the tail wheel's world-x velocity. The multiplier ``disable_ground`` is not applied here.
    """
    p = check_parameters(params)
    s = vector(state, rb.STATE_SIZE, "state")
    rudder = vector([rudder_command], 1, "rudder_command").tolist()[0]
    return _ground(quaternion.to_matrix(s[rb.ATTITUDE]), s.tolist(), rudder, p)



def wheel_heights(state, params: FixedWingParameters) -> list:
    """Height of each wheel above the ground plane z = 0 (m): ``p_z + (R r_i)_z``."""
    p = check_parameters(params)
    s = vector(state, rb.STATE_SIZE, "state")
    heights, _ = contact.point_kinematics(
        quaternion.to_matrix(s[rb.ATTITUDE]), s[rb.POSITION].tolist(), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
        p.gear.points_body)
    return heights
