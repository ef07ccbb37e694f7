"""Optical flow against a plane: slant range and flow on tilted planes against hand-derived formulas and
finite differences of the projection, rotation compensation, visibility, and bad input."""

import math

import numpy as np
import pytest

from systems import optical_flow as of
from truths import Ry, Rz, Rx, rodrigues

GRID = of.feature_grid(0.35)


def tilted_plane(alpha):
    """The plane z = x tan(alpha) through the origin: unit normal (-sin a, 0, cos a), offset 0."""
    return of.plane((-math.sin(alpha), 0.0, math.cos(alpha)), 0.0)


def image_point_rates(p, R, v_body, omega, ground_normal, ground_offset, grid, h=1e-6):
    """Independent truth: image-coordinate rates of the world points each feature sees, by central differences.

    The world point of feature (u, v) is found by intersecting the ray p + s R (u, v, -1) with the plane
    (solved here with numpy); the camera then moves rigidly (p + R v t, R Exp(omega t)) and the point is
    re-projected as x = -r1 / r3, y = -r2 / r3 with r = R(t)^T (P - p(t)).
    """
    n = np.asarray(ground_normal, float)
    rates = []
    for u, v in grid:
        ray = R @ np.array([u, v, -1.0])
        s = (ground_offset - n @ p) / (n @ ray)
        P = p + s * ray

        def project(t):
            Rt = R @ rodrigues(np.asarray(omega) * t)
            r = Rt.T @ (P - (p + R @ np.asarray(v_body) * t))
            return np.array([-r[0] / r[2], -r[1] / r[2]])

        rates.append((project(h) - project(-h)) / (2 * h))
    return np.array(rates)


def test_level_flight_over_flat_ground_closed_form():
    h, V = 2.5, 1.2
    m = of.optical_flow([3.0, -1.0, h], [V, 0.0, 0.0], np.eye(3), [0.0, 0.0, 0.0])
    assert m.visible and m.ground_distance_m == pytest.approx(h, abs=1e-15)
    # Every feature streams backwards at -V/h; the grid mean of the angular rates is scaled by
    # (1 + 2/(1 + a^2)) / 3 = 0.927246 for a = 0.35 (the reference's flatFieldScale).
    np.testing.assert_allclose(np.array(m.image_rates)[:, 0], -V / h, rtol=1e-14)
    assert m.flow_rate[0] == pytest.approx(-V / h * (1 + 2 / (1 + 0.35**2)) / 3, rel=1e-14)
    assert (1 + 2 / (1 + 0.35**2)) / 3 == pytest.approx(0.927246, abs=1e-6)
    assert m.flow_rate[1] == pytest.approx(0.0, abs=1e-15)
    np.testing.assert_allclose(m.velocity_body, [V, 0.0, 0.0], atol=1e-14)


@pytest.mark.parametrize("alpha, theta", [(0.3, 0.0), (0.3, 0.2), (-0.4, 0.25), (0.5, -0.3)])
def test_inclined_plane_slant_range_matches_the_hand_formula(alpha, theta):
    # Vehicle at (x0, 0, h), pitched by theta about body y; plane z = x tan(alpha). The boresight
    # R (0, 0, -1) = (-sin theta, 0, -cos theta) meets the plane at
    # rho = (h - x0 tan alpha) cos alpha / cos(alpha + theta).
    x0, h = 1.5, 3.0
    R = Ry(theta)
    expected = (h - x0 * math.tan(alpha)) * math.cos(alpha) / math.cos(alpha + theta)
    ground = tilted_plane(alpha)
    assert of.range_to_plane([x0, 0.0, h], R, ground) == pytest.approx(expected, rel=1e-14)
    m = of.optical_flow([x0, 0.0, h], [0.0, 0.0, 0.0], R, [0.0, 0.0, 0.0], ground)
    assert m.visible and m.ground_distance_m == pytest.approx(expected, rel=1e-14)
    # The horizontal default would be wrong here: it is not a hidden assumption.
    assert abs(of.range_to_plane([x0, 0.0, h], R) - expected) > 0.1


def test_inclined_plane_feature_flow_matches_the_hand_formula():
    # Level vehicle flying forward at V over the plane z = x tan(alpha). Feature (u, v) meets the plane at
    # depth s = rho / (1 + u tan(alpha)), rho = h - x0 tan(alpha) the slant range, and streams at
    # x' = -V / s = -V (1 + u tan(alpha)) / rho, y' = 0.
    alpha, x0, h, V = 0.35, 2.0, 3.0, 1.5
    m = of.optical_flow([x0, 0.0, h], [V, 0.0, 0.0], np.eye(3), [0.0, 0.0, 0.0], tilted_plane(alpha))
    rho = h - x0 * math.tan(alpha)
    expected = [(-V * (1 + u * math.tan(alpha)) / rho, 0.0) for u, _ in GRID]
    np.testing.assert_allclose(m.image_rates, expected, rtol=1e-14, atol=1e-15)
    assert m.image_rates[3][0] != pytest.approx(m.image_rates[5][0], rel=0.1)  # the tilt is seen
    # The depth varies linearly in u, which the symmetric grid mean cancels: the raw flow keeps the
    # flat-ground scale about the slant range.
    assert m.flow_rate[0] == pytest.approx(-V / rho * (1 + 2 / (1 + 0.35**2)) / 3, rel=1e-14)
    np.testing.assert_allclose(m.velocity_body, [V, 0.0, 0.0], atol=1e-14)


@pytest.mark.parametrize("alpha, theta", [(0.3, 0.15), (-0.25, -0.2)])
def test_tilted_vehicle_over_tilted_plane_centre_flow_matches_the_hand_formula(alpha, theta):
    # The centre ray sees the point r = (0, 0, -rho); with r' = -v - w x r the image rates reduce to
    # x' = -v_x / rho + w_y and y' = -v_y / rho - w_x, with rho the hand-derived slant range.
    x0, h = 1.5, 3.0
    v, w = np.array([1.2, -0.4, 0.3]), np.array([0.2, -0.5, 0.7])
    rho = (h - x0 * math.tan(alpha)) * math.cos(alpha) / math.cos(alpha + theta)
    m = of.optical_flow([x0, 0.0, h], v, Ry(theta), w, tilted_plane(alpha))
    assert m.ground_distance_m == pytest.approx(rho, rel=1e-14)
    assert m.image_rates[4] == pytest.approx((-v[0] / rho + w[1], -v[1] / rho - w[0]), rel=1e-13)
    np.testing.assert_allclose(m.velocity_body, v, atol=1e-13)


@pytest.mark.parametrize("case", range(4))
def test_tilted_plane_tilted_vehicle_flow_against_finite_differences(case):
    rng = np.random.default_rng(case)
    alpha = [0.3, -0.5, 0.2, 0.6][case]
    ground_normal = Rz(0.7 * case) @ np.array([-math.sin(alpha), 0.0, math.cos(alpha)])
    offset = -0.4 + 0.3 * case
    R = Rz(rng.uniform(-3, 3)) @ Ry(rng.uniform(-0.35, 0.35)) @ Rx(rng.uniform(-0.35, 0.35))
    p = np.array([rng.uniform(-2, 2), rng.uniform(-2, 2), 4.0])
    v_body = rng.uniform(-2, 2, 3)
    omega = rng.uniform(-1, 1, 3)
    ground = of.plane(ground_normal, offset)
    m = of.optical_flow(p, v_body, R, omega, ground, GRID)
    assert m.visible
    truth = image_point_rates(p, R, v_body, omega, ground_normal, offset, GRID)
    np.testing.assert_allclose(np.array(m.image_rates), truth, rtol=1e-7, atol=1e-8)
    u, v = np.array(GRID).T
    np.testing.assert_allclose(m.flow_rate, [np.mean(truth[:, 0] / (1 + u**2)), np.mean(truth[:, 1] / (1 + v**2))],
                               rtol=1e-7, atol=1e-8)
    # Slant range: (d - n.p) / (n . R b) written out.
    b = R @ np.array([0.0, 0.0, -1.0])
    assert m.ground_distance_m == pytest.approx((offset - ground_normal @ p) / (ground_normal @ b), rel=1e-13)
    # The compensated velocity is the body velocity: the estimators' (R^T v)[0:2] observation.
    np.testing.assert_allclose(m.velocity_body, v_body, rtol=0, atol=1e-12)


def test_pure_rotation_over_a_tilted_plane_gives_zero_compensated_velocity():
    R = Rz(0.4) @ Ry(0.2) @ Rx(-0.15)
    ground = tilted_plane(0.3)
    m = of.optical_flow([0.5, -0.3, 3.0], [0.0, 0.0, 0.0], R, [0.4, -0.7, 0.9], ground)
    assert m.visible
    assert max(abs(c) for c in m.flow_rate) > 0.3  # the raw flow holds the rotation ...
    np.testing.assert_allclose(m.velocity_body, 0.0, atol=1e-13)  # ... the compensation removes it
    # Compensating with the wrong rate leaves a spurious velocity: the gyro is really used.
    wrong = of.optical_flow([0.5, -0.3, 3.0], [0.0, 0.0, 0.0], R, [0.4, -0.7, 0.9], ground,
                            compensation_rate_body=[0.4, -0.6, 0.9])
    assert abs(wrong.velocity_body[0]) > 0.1


def test_raw_flow_holds_translation_plus_rotation():
    R, p, ground = Ry(0.1), [0.0, 0.0, 2.0], tilted_plane(0.2)
    trans = of.optical_flow(p, [1.0, 0.5, -0.2], R, [0.0, 0.0, 0.0], ground)
    rot = of.optical_flow(p, [0.0, 0.0, 0.0], R, [0.3, -0.2, 0.5], ground)
    both = of.optical_flow(p, [1.0, 0.5, -0.2], R, [0.3, -0.2, 0.5], ground)
    np.testing.assert_allclose(both.flow_rate, np.add(trans.flow_rate, rot.flow_rate), rtol=1e-13)
    # Nose-down pitch rate (+y in FLU) over flat ground: features move forward in the image, x' = +q.
    pitch = of.optical_flow([0, 0, 2.0], [0, 0, 0], np.eye(3), [0.0, 0.2, 0.0])
    assert pitch.image_rates[4] == pytest.approx((0.2, 0.0), abs=1e-15)


def test_visibility_rules():
    ok = of.optical_flow([0, 0, 1.0], [0, 0, 0], np.eye(3), [0, 0, 0])
    assert ok.visible
    # Below the ground plane, upside down, boresight parallel to the plane, too close: all invisible.
    for p, R in (([0, 0, -1.0], np.eye(3)), ([0, 0, 1.0], Rx(math.pi)), ([0, 0, 1.0], Ry(math.pi / 2)),
                 ([0, 0, 0.04], np.eye(3))):
        m = of.optical_flow(p, [1.0, 0, 0], R, [0.1, 0, 0])
        assert not m.visible and m.ground_distance_m == 0.0 and m.flow_rate == (0.0, 0.0)
        assert m.velocity_body == (0.0, 0.0, 0.0)
    # Tilted so far that the boresight still hits but an edge ray misses: the whole surface is refused.
    tilt = math.pi / 2 - 0.2  # edge rays at atan(0.35) = 0.337 rad off the boresight
    geo = of.flow_geometry([0, 0, 1.0], Ry(tilt).tolist(), of.HORIZONTAL_GROUND, GRID)
    assert not geo.visible and min(geo.depths) < 0
    assert of.range_to_plane([0, 0, 1.0], Ry(tilt)) > 0
    assert math.isnan(of.range_to_plane([0, 0, 1.0], np.diag([1.0, 1.0, 0.0])))


def test_plane_normalises_and_refuses_bad_normals():
    a = of.plane((0.0, 0.0, 2.0), 4.0)
    assert a == of.Plane((0.0, 0.0, 1.0), 2.0)
    m = of.optical_flow([0, 0, 5.0], [0, 0, 0], np.eye(3), [0, 0, 0], a)
    assert m.ground_distance_m == pytest.approx(3.0)
    with pytest.raises(ValueError, match=r"plane_normal must be a non-zero 3-vector \(world ENU\), "
                                         r"got \[0\.0, 0\.0, 0\.0\]"):
        of.plane((0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match=r"plane_normal must be finite; plane_normal\[2\] = nan"):
        of.plane((0.0, 0.0, math.nan))
    with pytest.raises(ValueError, match=r"plane_normal must be a 3-vector .* shape \(2,\)"):
        of.plane((0.0, 1.0))
    with pytest.raises(ValueError, match=r"plane_offset_m must be finite, got inf"):
        of.plane((0.0, 0.0, 1.0), math.inf)
    with pytest.raises(ValueError, match=r"grid_radius must be > 0 normalised image units, got 0\.0"):
        of.feature_grid(0.0)


def test_feature_grid_order_u_fastest():
    assert of.feature_grid(0.5)[:4] == ((-0.5, -0.5), (0.0, -0.5), (0.5, -0.5), (-0.5, 0.0))
    assert len(GRID) == 9 and GRID[4] == (0.0, 0.0)
