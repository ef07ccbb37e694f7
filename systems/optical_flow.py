"""Optical flow against a plane ``n . p = d``: slant range, raw line-of-sight flow, compensated velocity.

Geometry (rdd2.md §8, README-era form)
---------------------------------------
The camera sits at the body origin and looks along body ``-z`` (the boresight
``b = (0, 0, -1)``, FLU). Its normalised image coordinates ``(x, y)`` of a point at
body-frame offset ``r`` are ``x = -r1 / r3``, ``y = -r2 / r3``: ``x`` along body
forward, ``y`` along body left. The features are a 3 x 3 grid ``(u, v) in {-a, 0,
a}^2`` (``a`` the grid radius, 0.35 for RDD2), ``u`` varying fastest, with rays
``ray = (u, v, -1)`` (body).

The ground is the world plane ``n . P = d`` (unit ``n``; :func:`plane` normalises
any non-zero normal, dividing ``d`` by the same norm). With ``num = d - n . p``
and ``k = n^T R`` (``R`` body to world), the ray ``ray`` meets the plane at depth
``s = num / (k . ray)`` (``r = s ray``, so ``s`` is the depth along the boresight,
``-r3``). The **slant range** is the boresight's ``s``: ``rho = (d - n . p) / (n .
R b)``, which is exactly the estimators' observation model ``rangeToPlane``
(estimation.md §7). The surface is **visible** when the boresight and every feature
ray meet it with ``|k . ray| > 1e-6`` and ``s > 0.05 m`` (the reference's
thresholds); otherwise every output is zero.

Flow. A world-fixed point seen at body offset ``r`` moves, in the body frame, at
``r' = -v_b - omega x r``. Its image rates are ``x' = -(r1' r3 - r1 r3') / r3^2``,
``y' = -(r2' r3 - r2 r3') / r3^2``. The **raw line-of-sight flow** (rad/s) is the
grid mean of the angular rates ``(x' / (1 + u^2), y' / (1 + v^2))``; it holds both
the translation and the camera rotation. Its integral over the integration time
``T`` (held rates) is the reference's ``integratedLineOfSight``: ``flow T``. Sign:
level forward flight at ``V`` over flat ground at height ``h`` gives ``flow_x =
-(V / h) (1 + 2 / (1 + a^2)) / 3`` (features stream backwards).

Compensation. Written with the known feature depths, each feature's image rate is
``(x', y') = J (-v_b - omega x r)``, ``J = (1/s) [[1, 0, u], [0, 1, v]]``. Adding
back the rotation part ``J (omega x r)`` (the sensor's gyro) leaves ``-J v_b``;
the least-squares solution over the nine features (three unknowns, eighteen
equations, full rank for a visible plane) is the **compensated body velocity**.
For a rigid scene it equals ``v_b`` exactly, on any plane and at any attitude, so
its forward and left components are the estimators' planar-velocity observation
``(R^T v)[0:2]`` (estimation.md §5.11) and a pure rotation gives zero.

Everything here is scalar float math on Python floats (the sensors call it at
100 Hz); no Drake.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass

from geometry import checks

MIN_DEPTH_M = 0.05
"""A ray must meet the plane more than this far ahead (m) for the surface to be visible (reference value)."""
MIN_RAY_COSINE = 1e-6
"""``|n . R ray|`` must exceed this: a ray (almost) parallel to the plane never meets it (reference value)."""
NORMAL_MIN_NORM = 1e-12
"""A plane normal shorter than this is refused."""


@dataclass(frozen=True)
class Plane:
    """The plane ``normal . p = offset_m`` (world ENU); ``normal`` is a unit 3-tuple. Build it with :func:`plane`."""

    normal: tuple
    offset_m: float


def plane(normal=(0.0, 0.0, 1.0), offset_m: float = 0.0, name: str = "plane_normal",
          offset_name: str = "plane_offset_m") -> Plane:
    """The validated :class:`Plane` ``n . p = d``; a non-unit ``normal`` is normalised (``d`` with it).

    ValueError naming ``name`` (or ``offset_name``) and the value for a normal that
    is not a finite 3-vector or is (almost) zero, or a non-finite offset.
    """
    n = checks.finite_array(name, normal)
    if n.shape != (3,):
        raise ValueError(f"{name} must be a 3-vector (world ENU), got shape {n.shape}: {n.tolist()}")
    norm = math.sqrt(float(n @ n))
    if not norm > NORMAL_MIN_NORM:
        raise ValueError(f"{name} must be a non-zero 3-vector (world ENU), got {n.tolist()}")
    d = checks.real(offset_name, offset_m, "m")
    return Plane(tuple((n / norm).tolist()), d / norm)


HORIZONTAL_GROUND = plane()
"""The default ground: ``z = 0`` (normal up, offset 0)."""


def feature_grid(radius: float, name: str = "grid_radius") -> tuple:
    """The 3 x 3 feature grid ``((u, v), ...)``, ``u`` fastest: (-a, -a), (0, -a), (a, -a), (-a, 0), ..."""
    a = checks.positive(name, radius, "normalised image units")
    return tuple((u, v) for v in (-a, 0.0, a) for u in (-a, 0.0, a))


FlowGeometry = namedtuple("FlowGeometry", "visible ground_distance_m depths")
"""``visible`` (bool), the boresight slant range ``ground_distance_m`` (m; 0 when not visible) and the
feature ``depths`` ``s_i`` (m, grid order; ``-1`` for a ray that misses)."""

FlowMeasurement = namedtuple("FlowMeasurement", "visible ground_distance_m flow_rate velocity_body image_rates")
"""One noiseless flow observation: ``visible``; ``ground_distance_m`` (slant range, m); ``flow_rate``
(x, y) raw LOS rate (rad/s); ``velocity_body`` (3, m/s, FLU) compensated; ``image_rates`` the nine
``(x', y')`` (1/s). All zero when not visible."""


def range_to_plane(position_world, R, ground: Plane = HORIZONTAL_GROUND) -> float:
    """Slant range along the boresight ``(d - n . p) / (n . R (0, 0, -1))`` (m); NaN when the boresight is parallel.

    No other guard (as the reference's ``rangeToPlane``): a plane behind the camera
    gives a negative range. ``R`` is body to world (3x3, rows).
    """
    (nx, ny, nz), d = ground.normal, ground.offset_m
    px, py, pz = (float(c) for c in position_world)
    r = [list(map(float, row)) for row in R]
    den = -(nx * r[0][2] + ny * r[1][2] + nz * r[2][2])
    num = d - (nx * px + ny * py + nz * pz)
    return num / den if den != 0.0 else math.nan


def flow_geometry(position_world, R, ground: Plane, grid) -> FlowGeometry:
    """Visibility, slant range and feature depths of the camera at ``position_world`` with attitude ``R``."""
    (nx, ny, nz), d = ground.normal, ground.offset_m
    px, py, pz = position_world
    r0, r1, r2 = R
    k0 = nx * r0[0] + ny * r1[0] + nz * r2[0]  # k = n^T R
    k1 = nx * r0[1] + ny * r1[1] + nz * r2[1]
    k2 = nx * r0[2] + ny * r1[2] + nz * r2[2]
    num = d - (nx * px + ny * py + nz * pz)
    visible = abs(k2) > MIN_RAY_COSINE and num / -k2 > MIN_DEPTH_M
    depths = []
    for u, v in grid:
        den = k0 * u + k1 * v - k2
        s = num / den if abs(den) > MIN_RAY_COSINE else -1.0
        if not s > MIN_DEPTH_M:
            visible = False
        depths.append(s)
    return FlowGeometry(visible, num / -k2 if visible else 0.0, depths)


def _not_visible(n: int) -> FlowMeasurement:
    return FlowMeasurement(False, 0.0, (0.0, 0.0), (0.0, 0.0, 0.0), ((0.0, 0.0),) * n)


def optical_flow(position_world, velocity_body, R, omega_body, ground: Plane = HORIZONTAL_GROUND,
                 grid=None, compensation_rate_body=None) -> FlowMeasurement:
    """The noiseless optical-flow observation of a camera moving at ``velocity_body`` and ``omega_body``.

    ``position_world`` (m, ENU), ``velocity_body`` (m/s, FLU), ``R`` body to world
    (3x3), ``omega_body`` (rad/s, FLU), ``ground`` the plane, ``grid`` the feature
    grid (default :func:`feature_grid` (0.35)). ``compensation_rate_body`` is the gyro
    rate used to remove the rotation (default ``omega_body``, the ideal gyro).
    See the module docstring for the equations.
    """
    grid = feature_grid(0.35) if grid is None else grid
    p = [float(c) for c in position_world]
    vx, vy, vz = (float(c) for c in velocity_body)
    wx, wy, wz = (float(c) for c in omega_body)
    rows = [[float(c) for c in row] for row in R]
    geo = flow_geometry(p, rows, ground, grid)
    if not geo.visible:
        return _not_visible(len(grid))
    cx, cy, cz = (wx, wy, wz) if compensation_rate_body is None else (float(c) for c in compensation_rate_body)
    fx = fy = 0.0
    rates = []
    # Normal equations A (-v) = sum J^T c of the compensation (A symmetric 3x3).
    a00 = a02 = a11 = a12 = a22 = 0.0
    b0 = b1 = b2 = 0.0
    for (u, v), s in zip(grid, geo.depths):
        r1, r2, r3 = s * u, s * v, -s
        # r' = -v_b - omega x r
        d1 = -vx - (wy * r3 - wz * r2)
        d2 = -vy - (wz * r1 - wx * r3)
        d3 = -vz - (wx * r2 - wy * r1)
        inv = 1.0 / (r3 * r3)
        xd = -(d1 * r3 - r1 * d3) * inv
        yd = -(d2 * r3 - r2 * d3) * inv
        rates.append((xd, yd))
        fx += xd / (1.0 + u * u)
        fy += yd / (1.0 + v * v)
        # Compensated image rates c = m + J (w_gyro x r), J = (1/s) [[1, 0, u], [0, 1, v]].
        e1 = cy * r3 - cz * r2
        e2 = cz * r1 - cx * r3
        e3 = cx * r2 - cy * r1
        g = 1.0 / s
        c1 = xd + g * (e1 + u * e3)
        c2 = yd + g * (e2 + v * e3)
        g2 = g * g
        a00 += g2
        a02 += g2 * u
        a11 += g2
        a12 += g2 * v
        a22 += g2 * (u * u + v * v)
        b0 += g * c1
        b1 += g * c2
        b2 += g * (u * c1 + v * c2)
    n = len(grid)
    # Solve [[a00, 0, a02], [0, a11, a12], [a02, a12, a22]] w = b, v_b = -w (Schur complement on the last row).
    schur = a22 - a02 * a02 / a00 - a12 * a12 / a11
    w2 = (b2 - a02 * b0 / a00 - a12 * b1 / a11) / schur
    w0 = (b0 - a02 * w2) / a00
    w1 = (b1 - a12 * w2) / a11
    return FlowMeasurement(True, geo.ground_distance_m, (fx / n, fy / n), (-w0, -w1, -w2), tuple(rates))
