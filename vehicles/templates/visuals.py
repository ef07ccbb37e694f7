"""Playback geometry of the vehicle templates: visual parts in body FLU for Drake's Meshcat.

Each function returns ``(parts, size_m)``: ``parts`` a list of ``(name, shape, pose, rgba)`` with
a :mod:`pydrake.geometry` shape, its :class:`~pydrake.math.RigidTransform` in the body frame
(FLU, m) and its colour, and ``size_m`` the vehicle's largest dimension (for the camera). A
vehicle registers one of them, with its own dimensions, as its ``playback_geometry``.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.geometry import Box, Cylinder, Rgba, Sphere
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix


def rgba(r, g, b, a=1.0) -> Rgba:
    """A Drake colour (components in [0, 1])."""
    return Rgba(r, g, b, a)


def _pose(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)):
    return RigidTransform(RollPitchYaw(*rpy), np.asarray(xyz, dtype=float))


def _rod(name, a, b, radius, color):
    """A cylinder of ``radius`` from point ``a`` to point ``b`` (body frame)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    length = float(np.linalg.norm(b - a))
    pose = RigidTransform(RotationMatrix.MakeFromOneVector((b - a) / length, 2), (a + b) / 2)
    return (name, Cylinder(radius, length), pose, color)


def quadrotor_parts(arm_m: float, gear_points_m) -> tuple[list, float]:
    """A Quad-X in body FLU: rotors at (+-d, +-d), d = arm / sqrt 2, rotor 1 front-right (command order),
    legs down to the landing-gear points (m); and its size (m)."""
    arm = arm_m
    d = arm / math.sqrt(2.0)
    dark, grey = rgba(0.15, 0.15, 0.17), rgba(0.45, 0.45, 0.48)
    front, rear = rgba(1.0, 0.45, 0.05, 0.75), rgba(0.2, 0.2, 0.22, 0.6)
    parts = [("body", Box(0.16, 0.11, 0.05), _pose(), dark),
             ("canopy", Sphere(0.045), _pose((0.03, 0.0, 0.025)), rgba(0.1, 0.35, 0.8)),
             ("nose", Box(0.04, 0.02, 0.02), _pose((0.09, 0.0, 0.0)), rgba(1.0, 0.45, 0.05))]
    for i, yaw in enumerate((math.pi / 4, -math.pi / 4)):
        parts.append((f"arm{i + 1}", Box(2 * arm, 0.022, 0.015), _pose((0, 0, 0.01), (0, 0, yaw)), grey))
    for i, (x, y) in enumerate(((d, -d), (-d, -d), (-d, d), (d, d))):  # rotor command order
        parts.append((f"motor{i + 1}", Cylinder(0.018, 0.035), _pose((x, y, 0.025)), dark))
        parts.append((f"rotor{i + 1}", Cylinder(0.11, 0.006), _pose((x, y, 0.045)), front if x > 0 else rear))
    for i, (x, y, z) in enumerate(gear_points_m):
        parts.append((f"leg{i + 1}", Cylinder(0.006, -z), _pose((x, y, z / 2)), grey))
        parts.append((f"foot{i + 1}", Sphere(0.012), _pose((x, y, z)), dark))
    return parts, 2 * (arm + 0.11)


def high_wing_parts(params) -> tuple[list, float]:
    """A high-wing monoplane (Sport Cub) in body FLU with the span and chord of ``params``
    (:class:`~vehicles.templates.fixed_wing.FixedWingParameters`), the main wheels and the tail wheel at
    its landing-gear points; and its size (the span, m)."""
    span, chord = params.aerodynamics.span_m, params.aerodynamics.chord_m
    (lx, ly, lz), _, (tx, ty, tz) = params.gear.points_body
    yellow, black, white = rgba(1.0, 0.78, 0.1), rgba(0.1, 0.1, 0.1), rgba(0.92, 0.92, 0.92)
    wheel_r = 0.03
    wing_z = 0.066
    parts = [("fuselage", Box(0.30, 0.065, 0.075), _pose((0.05, 0.0, 0.02)), yellow),
             ("cowl", Box(0.05, 0.06, 0.065), _pose((0.225, 0.0, 0.02)), black),
             ("tailboom", Box(0.30, 0.04, 0.045), _pose((tx + 0.15, 0.0, 0.03)), yellow),
             ("windshield", Box(0.06, 0.058, 0.03), _pose((0.16, 0.0, 0.055), (0, -0.6, 0)), rgba(0.3, 0.55, 0.9, 0.85)),
             ("wing", Box(chord, span, 0.012), _pose((0.07, 0.0, wing_z)), yellow),
             ("wingtip_left", Box(chord + 0.002, 0.03, 0.013), _pose((0.07, span / 2 - 0.015, wing_z)), black),
             ("wingtip_right", Box(chord + 0.002, 0.03, 0.013), _pose((0.07, -span / 2 + 0.015, wing_z)), black),
             ("stabilizer", Box(0.07, 0.22, 0.006), _pose((tx + 0.035, 0.0, 0.04)), yellow),
             ("fin", Box(0.08, 0.006, 0.09), _pose((tx + 0.04, 0.0, 0.085)), black),
             ("spinner", Sphere(0.018), _pose((0.255, 0.0, 0.02)), white),
             ("propeller", Box(0.008, 0.17, 0.02), _pose((0.258, 0.0, 0.02)), rgba(0.25, 0.25, 0.25, 0.85)),
             ("tailwheel", Sphere(0.012), _pose((tx, ty, tz + 0.012)), black)]
    for side, y in (("left", 1.0), ("right", -1.0)):
        parts.append(_rod(f"strut_{side}", (0.07, y * 0.03, -0.015), (0.07, y * 0.19, wing_z - 0.006), 0.004, black))
        wheel = (lx, y * abs(ly), lz + wheel_r)
        parts.append(_rod(f"gear_{side}", (0.13, y * 0.03, -0.015), wheel, 0.004, black))
        parts.append((f"wheel_{side}", Cylinder(wheel_r, 0.015), _pose(wheel, (math.pi / 2, 0, 0)), black))
    return parts, span
