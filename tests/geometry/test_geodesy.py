"""Tests of geometry.geodesy (WGS-84 geodetic <-> ECEF <-> local ENU).

Independent truths written out here: the published WGS-84 values, the meridian
arc length integrated with scipy's quad, the radii of curvature M and N from
their textbook formulas, the ellipsoid's surface normal as the gradient of
x^2/a^2 + y^2/a^2 + z^2/b^2, a plain ECEF difference, and the reference's
spherical formulas (foundations.md section 2), re-implemented here only.

Distances of round trips are measured on the ground: a latitude error times
(M + h), a longitude error times (N + h) cos(lat). A float64 angle in degrees
has a resolution of its own (half a unit in the last place of 40 deg is 0.4 nm,
of 100 deg 0.8 nm, of 179 deg 1.6 nm on the equator), which is what a round
trip through degrees can reach.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from scipy.integrate import quad

from geometry import geodesy
from geometry.geodesy import GeodeticOrigin, ecef_to_geodetic, geodetic_to_ecef

A = 6378137.0  # published WGS-84 semi-major axis [m]
B = 6356752.314245  # published WGS-84 semi-minor axis [m], to the micrometre
B_EXACT = A * (1.0 - 1.0 / 298.257223563)  # from the defining constants
E2 = 6.69437999014e-3  # published WGS-84 first eccentricity squared
R_SPHERE = 6378137.0  # the reference's sphere
REF_ORIGIN = GeodeticOrigin(40.4237, -86.9212, 180.0)  # Tests/GeodesyTests.mo
ROUTE = np.array([[0.0, 0.0, 0.0], [100.0, 50.0, 10.0], [-30.0, 80.0, 5.0]])  # Tests/GeodesyTests.mo

# geodetic -> ECEF -> geodetic: 1e-9 m with an 80-bit long double (this machine); a few nm where
# numpy's long double is float64 (the module docstring says so).
ECEF_ROUND_TRIP_M = 1e-9 if geodesy.EXTENDED else 1e-8
ROUND_TRIP_M = 1e-9


def radii(lat_deg):
    """Meridian (M) and prime-vertical (N) radii of curvature [m] at ``lat_deg``."""
    s2 = np.sin(np.radians(lat_deg)) ** 2
    w2 = 1.0 - E2 * s2
    return A * (1.0 - E2) / w2**1.5, A / np.sqrt(w2)


def ground_error_m(lat, lon, alt, lat2, lon2, alt2):
    """Distance [m] between two nearby geodetic points (angle errors scaled by the radii)."""
    m, n = radii(lat)
    dlon = (np.asarray(lon2) - lon + 180.0) % 360.0 - 180.0
    north = np.radians(np.asarray(lat2) - lat) * (m + alt)
    east = np.radians(dlon) * (n + alt) * np.cos(np.radians(lat))
    return np.sqrt(north**2 + east**2 + (np.asarray(alt2) - alt) ** 2)


def degree_resolution_m(origin, lat, lon, alt):
    """Half the float64 spacing of (lat, lon) in degrees, as a ground distance [m]."""
    m, n = radii(lat)
    half_lat = 0.5 * np.radians(np.spacing(np.abs(lat))) * (m + alt)
    half_lon = 0.5 * np.radians(np.spacing(np.abs(lon))) * (n + alt) * np.cos(np.radians(lat))
    return np.hypot(half_lat, half_lon)


# --- published values ------------------------------------------------------------------------


def test_published_wgs84_values():
    assert geodesy.WGS84_E2 == pytest.approx(E2, rel=1e-12)
    assert geodesy.WGS84_B == pytest.approx(B, abs=1e-6)
    for geodetic, ecef in [
        ((0.0, 0.0, 0.0), (A, 0.0, 0.0)),
        ((90.0, 0.0, 0.0), (0.0, 0.0, B)),
        ((0.0, 90.0, 0.0), (0.0, A, 0.0)),
        ((-90.0, 0.0, 0.0), (0.0, 0.0, -B)),
        ((0.0, 180.0, 0.0), (-A, 0.0, 0.0)),
        ((0.0, -90.0, 1000.0), (0.0, -A - 1000.0, 0.0)),
    ]:
        assert geodetic_to_ecef(*geodetic) == pytest.approx(ecef, abs=1e-6)
        exact = tuple(c if abs(c) != B else math.copysign(B_EXACT, c) for c in ecef)
        assert ecef_to_geodetic(*exact) == pytest.approx(geodetic, abs=1e-9)


def test_ecef_of_a_mid_latitude_point_against_the_textbook_formula():
    lat, lon, alt = 40.4237, -86.9212, 180.0
    _, n = radii(lat)
    p, q = math.radians(lat), math.radians(lon)
    rho = (n + alt) * math.cos(p)
    truth = (rho * math.cos(q), rho * math.sin(q), (n * (1 - E2) + alt) * math.sin(p))
    assert geodetic_to_ecef(lat, lon, alt) == pytest.approx(truth, abs=1e-6)


# --- round trips -----------------------------------------------------------------------------


def _grid_and_random_points():
    lats = [-90.0, -89.999999, -60.0, -1e-7, 0.0, 1e-7, 30.0, 45.0, 64.0, 89.9, 90.0]
    lons = [-180.0, -179.99, -90.0, 0.0, 1e-9, 45.0, 127.9, 179.999999, 180.0]
    alts = [-1000.0, 0.0, 180.0, 1e4, 1e5]
    grid = np.array(np.meshgrid(lats, lons, alts, indexing="ij")).reshape(3, -1)
    rng = np.random.default_rng(20240611)
    n = 20000
    rand = np.array(
        [np.degrees(np.arcsin(rng.uniform(-1, 1, n))), rng.uniform(-180, 180, n), rng.uniform(-1000, 1e5, n)]
    )
    return np.concatenate([grid, rand], axis=1)


def test_geodetic_ecef_geodetic_round_trip():
    lat, lon, alt = _grid_and_random_points()
    back = ecef_to_geodetic(*geodetic_to_ecef(lat, lon, alt))
    err = ground_error_m(lat, lon, alt, *back)
    assert err.max() < ECEF_ROUND_TRIP_M, f"max {err.max():.3g} m at {np.argmax(err)}"
    assert np.all(np.abs(back[0]) <= 90.0) and np.all(np.abs(back[1]) <= 180.0)


@pytest.mark.parametrize(
    "enu", [(300.0, -150.0, 25.0), (-500.0, 1000.0, 0.0), (0.0, 0.0, 0.0), (1e5, -1e5, 1e5)], ids=str
)
def test_enu_geodetic_enu_round_trip_reference_origin(enu):
    back = REF_ORIGIN.to_enu(*REF_ORIGIN.to_geodetic(*enu))
    assert math.dist(back, enu) < ROUND_TRIP_M


def test_route_round_trip_reference():
    geodetic = REF_ORIGIN.route_to_geodetic(ROUTE)
    assert geodetic.shape == (3, 3)
    assert geodetic[0] == pytest.approx([40.4237, -86.9212, 180.0], abs=1e-12)
    back = REF_ORIGIN.route_to_enu(geodetic)
    assert np.abs(back - ROUTE).max() < ROUND_TRIP_M
    # Row by row, the same as the point functions.
    for row, g in zip(ROUTE, geodetic):
        assert REF_ORIGIN.to_geodetic(*row) == pytest.approx(tuple(g), abs=1e-12)


@pytest.mark.parametrize(
    "origin",
    [REF_ORIGIN, GeodeticOrigin(0.0, 0.0, 0.0), GeodeticOrigin(-33.9, 18.4, 50.0), GeodeticOrigin(89.5, 10.0, 0.0)],
    ids=repr,
)
def test_enu_round_trip_at_100_km(origin):
    """Longitudes below 128 deg, where half a float64 unit of the degrees is below 0.8 nm."""
    rng = np.random.default_rng(7)
    n = 5000
    e, nn, u = rng.uniform(-1e5, 1e5, n), rng.uniform(-1e5, 1e5, n), rng.uniform(-1e3, 1e5, n)
    lat, lon, alt = origin.to_geodetic(e, nn, u)
    back = np.array(origin.to_enu(lat, lon, alt))
    err = np.linalg.norm(back - np.array([e, nn, u]), axis=0)
    assert err.max() < ROUND_TRIP_M
    # And geodetic -> ENU -> geodetic recovers the very same floats almost everywhere.
    lat2, lon2, alt2 = origin.to_geodetic(*back)
    assert ground_error_m(lat, lon, alt, lat2, lon2, alt2).max() < ROUND_TRIP_M


@pytest.mark.parametrize(
    "origin",
    [GeodeticOrigin(0.5, 179.95, 0.0), GeodeticOrigin(-33.9, 151.2, 50.0), GeodeticOrigin(90.0, 0.0, 0.0),
     GeodeticOrigin(-90.0, 33.0, 10.0)],
    ids=repr,
)
def test_enu_round_trip_at_large_longitudes_and_the_poles(origin):
    """Within the float64 resolution of the intermediate degrees (up to 1.6 nm for |lon| >= 128)."""
    rng = np.random.default_rng(11)
    n = 5000
    enu = np.array([rng.uniform(-1e5, 1e5, n), rng.uniform(-1e5, 1e5, n), rng.uniform(-1e3, 1e4, n)])
    lat, lon, alt = origin.to_geodetic(*enu)
    assert np.all(np.abs(lon) <= 180.0) and np.all(np.abs(lat) <= 90.0)
    err = np.linalg.norm(np.array(origin.to_enu(lat, lon, alt)) - enu, axis=0)
    assert np.all(err < degree_resolution_m(origin, lat, lon, alt) * 1.5 + 1e-10)


# --- local geometry against independent truths ------------------------------------------------


def test_meridian_traced_by_enu_has_the_wgs84_arc_length():
    """+1 deg of latitude (the reference's test) at the origin's altitude: the polyline through
    to_enu of 2001 points along the meridian is as long as the integral of (M + h) dphi."""
    o = REF_ORIGIN
    lat = np.linspace(o.lat_deg, o.lat_deg + 1.0, 2001)
    e, n, u = o.to_enu(lat, np.full_like(lat, o.lon_deg), np.full_like(lat, o.alt_m))
    polyline = np.sum(np.sqrt(np.diff(e) ** 2 + np.diff(n) ** 2 + np.diff(u) ** 2))
    arc, _ = quad(
        lambda p: A * (1 - E2) / (1 - E2 * math.sin(p) ** 2) ** 1.5 + o.alt_m,
        math.radians(o.lat_deg),
        math.radians(o.lat_deg + 1.0),
        epsabs=1e-9,
    )
    assert polyline == pytest.approx(arc, abs=1e-5)  # polyline shortfall ~4e-7 m
    assert np.all(e == 0.0)  # on the origin's meridian
    assert n[-1] == pytest.approx(arc, abs=10.0)  # north is the chord's projection: 4 m shorter
    assert n[-1] < arc


def test_parallel_traced_by_enu_has_the_circle_length():
    o = REF_ORIGIN
    lon = np.linspace(o.lon_deg, o.lon_deg + 1.0, 2001)
    e, n, u = o.to_enu(np.full_like(lon, o.lat_deg), lon, np.full_like(lon, o.alt_m))
    polyline = np.sum(np.sqrt(np.diff(e) ** 2 + np.diff(n) ** 2 + np.diff(u) ** 2))
    _, big_n = radii(o.lat_deg)
    circle = (big_n + o.alt_m) * math.cos(math.radians(o.lat_deg)) * math.radians(1.0)
    assert polyline == pytest.approx(circle, abs=1e-5)


@pytest.mark.parametrize("d", [10.0, 1.0, 0.01])
def test_small_offsets_scale_with_the_radii_of_curvature(d):
    o = REF_ORIGIN
    m, n = radii(o.lat_deg)
    dlat = math.degrees(d / (m + o.alt_m))
    dlon = math.degrees(d / ((n + o.alt_m) * math.cos(math.radians(o.lat_deg))))
    e, north, u = o.to_enu(o.lat_deg + dlat, o.lon_deg, o.alt_m)
    assert north == pytest.approx(d, rel=1e-7) and e == 0.0
    assert u == pytest.approx(-(d**2) / (2 * (m + o.alt_m)), rel=1e-3)  # meridian curvature M
    east, n_, u = o.to_enu(o.lat_deg, o.lon_deg + dlon, o.alt_m)
    assert east == pytest.approx(d, rel=1e-7) and abs(n_) < 1e-6 * d
    assert u == pytest.approx(-(d**2) / (2 * (n + o.alt_m)), rel=1e-3)  # prime-vertical curvature N


def test_enu_frame_axes():
    o = REF_ORIGIN
    assert o.to_enu(o.lat_deg, o.lon_deg, o.alt_m) == (0.0, 0.0, 0.0)
    e, n, u = o.to_enu(o.lat_deg, o.lon_deg + 1e-4, o.alt_m)
    assert e > 8.0 and abs(n) < 1e-5 and -1e-5 < u < 0.0
    e, n, u = o.to_enu(o.lat_deg + 1e-4, o.lon_deg, o.alt_m)
    assert n > 11.0 and e == 0.0 and -1e-5 < u < 0.0
    e, n, u = o.to_enu(o.lat_deg, o.lon_deg, o.alt_m + 10.0)
    assert u == pytest.approx(10.0, abs=1e-12) and abs(e) < 1e-12 and abs(n) < 1e-12

    R = o.enu_from_ecef
    assert np.abs(R @ R.T - np.eye(3)).max() < 1e-15 and np.linalg.det(R) == pytest.approx(1.0, abs=1e-15)
    with pytest.raises(ValueError):
        R[0, 0] = 1.0  # cached and read-only
    # Up is the ellipsoid's surface normal: the gradient of x^2/a^2 + y^2/a^2 + z^2/b^2 at the
    # surface point below the origin; east is horizontal (no z component).
    x, y, z = geodetic_to_ecef(o.lat_deg, o.lon_deg, 0.0)
    normal = np.array([x / A**2, y / A**2, z / B_EXACT**2])
    assert R[2] == pytest.approx(normal / np.linalg.norm(normal), abs=1e-14)
    assert R[0, 2] == 0.0 and R[1] == pytest.approx(np.cross(R[2], R[0]), abs=1e-15)
    assert o.ecef_m == pytest.approx(geodetic_to_ecef(o.lat_deg, o.lon_deg, o.alt_m), abs=0.0)


def test_to_enu_matches_the_plain_ecef_difference():
    """The difference formulas agree with R (ecef(p) - ecef(origin)) to that formula's rounding."""
    o = REF_ORIGIN
    rng = np.random.default_rng(3)
    lat, lon, alt = 40.4237 + rng.uniform(-1, 1, 200), -86.9212 + rng.uniform(-1, 1, 200), rng.uniform(-1e3, 1e5, 200)
    plain = o.enu_from_ecef @ (np.array(geodetic_to_ecef(lat, lon, alt)) - o.ecef_m[:, None])
    assert np.abs(np.array(o.to_enu(lat, lon, alt)) - plain).max() < 2e-9  # 2 x half a float64 unit, x sqrt(3)


# --- vectorisation ---------------------------------------------------------------------------


def test_vectorised_equals_scalar():
    o = REF_ORIGIN
    rng = np.random.default_rng(5)
    lat, lon, alt = rng.uniform(-90, 90, 50), rng.uniform(-180, 180, 50), rng.uniform(-1e3, 1e5, 50)
    lat[:2] = [90.0, -90.0]
    vec = np.array(o.to_enu(lat, lon, alt))
    enu_tol = 1e-15 * np.linalg.norm(vec, axis=0) + 1e-12  # math vs numpy sines
    for k in range(lat.size):
        one = o.to_enu(float(lat[k]), float(lon[k]), float(alt[k]))
        assert all(type(v) is float for v in one)
        assert np.all(np.abs(np.array(one) - vec[:, k]) <= enu_tol[k])
    for f, args in [
        (geodetic_to_ecef, (lat, lon, alt)),
        (ecef_to_geodetic, geodetic_to_ecef(lat, lon, alt)),
        (o.to_geodetic, tuple(vec)),
    ]:
        out = np.array(f(*args))
        assert out.shape == (3, lat.size) and out.dtype == float
        for k in range(lat.size):
            one = f(*(float(a[k]) for a in args))
            assert all(type(v) is float for v in one)
            np.testing.assert_allclose(one, out[:, k], rtol=1e-15, atol=1e-12)


def test_broadcasting_and_shapes():
    o = REF_ORIGIN
    lat = np.array([[40.0, 40.1], [40.2, 40.3]])
    e, n, u = o.to_enu(lat, -86.9, 200.0)
    assert e.shape == n.shape == u.shape == (2, 2)
    assert e[1, 0] == pytest.approx(o.to_enu(40.2, -86.9, 200.0)[0], abs=1e-12)
    x, y, z = geodetic_to_ecef(np.array([0.0, 45.0]), 0.0, np.zeros((3, 1)))
    assert x.shape == y.shape == z.shape == (3, 2)
    assert type(o.to_enu(np.float64(40.0), 1 - 88, np.array(0.0))[0]) is float  # 0-d in, float out
    assert o.route_to_enu(np.empty((0, 3))).shape == (0, 3)


# --- bad input -------------------------------------------------------------------------------


def test_bad_input_names_the_argument_and_value():
    o = REF_ORIGIN
    with pytest.raises(ValueError, match=r"lat_deg must be within \[-90, 90\] degrees, got 91\.0"):
        GeodeticOrigin(91.0, 0.0, 0.0)
    with pytest.raises(ValueError, match=r"lat_deg must be within \[-90, 90\] degrees, got 91\.0"):
        o.to_enu(91, 0.0, 0.0)
    with pytest.raises(ValueError, match=r"lat_deg must be within \[-90, 90\] degrees, got 91\.0"):
        o.to_enu(91.0, 0.0, 0.0)  # the all-float fast path
    with pytest.raises(ValueError, match=r"lat_deg must be finite, got inf"):
        o.to_enu(float("inf"), 0.0, 0.0)
    with pytest.raises(ValueError, match=r"lat_deg must be within \[-90, 90\] degrees, got -90\.5 at index \(1,\)"):
        o.to_enu([0.0, -90.5], 0.0, 0.0)
    with pytest.raises(ValueError, match=r"lat_deg must be within \[-90, 90\] degrees, got 91\.0"):
        geodetic_to_ecef(91.0, 0.0, 0.0)
    with pytest.raises(ValueError, match=r"lon_deg must be finite, got nan"):
        o.to_enu(0.0, float("nan"), 0.0)
    with pytest.raises(ValueError, match=r"lat_deg must be finite, got nan"):
        GeodeticOrigin(float("nan"), 0.0)
    with pytest.raises(ValueError, match=r"alt_m must be finite, got inf at index \(2,\)"):
        o.to_enu(np.zeros(3), np.zeros(3), [0.0, 1.0, np.inf])
    with pytest.raises(ValueError, match=r"x must be finite, got nan"):
        ecef_to_geodetic(np.nan, 0.0, 0.0)
    with pytest.raises(ValueError, match=r"u must be finite, got -inf"):
        o.to_geodetic(0.0, 0.0, -np.inf)
    shapes = r"lat_deg, lon_deg, alt_m must have shapes that broadcast.*lat_deg \(3,\), lon_deg \(2,\)"
    with pytest.raises(ValueError, match=shapes):
        o.to_enu(np.zeros(3), np.zeros(2), 0.0)
    with pytest.raises(ValueError, match=r"x, y, z must have shapes that broadcast.*z \(4,\)"):
        ecef_to_geodetic(np.zeros(3), np.zeros(3), np.zeros(4))
    rows = r"rows must be an \(N, 3\) array of \[lat_deg, lon_deg, alt_m\] rows, got shape \(3,\)"
    with pytest.raises(ValueError, match=rows):
        o.route_to_enu([40.0, -86.0, 0.0])
    with pytest.raises(ValueError, match=r"rows\[:, 0\] \(lat_deg\) must be within \[-90, 90\] degrees, got 95\.0"):
        o.route_to_enu([[95.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match=r"rows\[:, 1\] \(n\) must be finite, got nan at index \(0,\)"):
        o.route_to_geodetic([[0.0, np.nan, 0.0]])
    with pytest.raises(ValueError, match=r"lat_deg must be a real number, got 'north'"):
        o.to_enu("north", 0.0, 0.0)
    with pytest.raises(ValueError, match=r"GeodeticOrigin takes scalars"):
        GeodeticOrigin(np.zeros(2), 0.0)


def test_origin_is_a_frozen_value():
    o = GeodeticOrigin(40, -86, 180)
    assert (o.lat_deg, o.lon_deg, o.alt_m) == (40.0, -86.0, 180.0) and type(o.lat_deg) is float
    assert o == GeodeticOrigin(40.0, -86.0, 180.0) and hash(o) == hash(GeodeticOrigin(40.0, -86.0, 180.0))
    with pytest.raises(AttributeError):
        o.lat_deg = 41.0


# --- sanity everywhere -----------------------------------------------------------------------


@pytest.mark.parametrize(
    "xyz",
    [(0.0, 0.0, 0.0), (1e-300, 0.0, 0.0), (0.0, 0.0, -1e4), (4e4, 0.0, 1.0), (4.3e4, 0.0, 0.0), (4e4, 1e3, -1e-10),
     (0.0, 0.0, B), (-A, 0.0, 0.0), (3e6, -3e6, 3e6), (1e9, 1e9, 1e9), (1e20, 0.0, -1e20)],
    ids=str,
)
def test_ecef_to_geodetic_is_sane_everywhere(xyz):
    """Finite, in range, and mapped back onto the same point, at the centre, on the axis, in the
    equatorial plane inside the evolute, and far away."""
    lat, lon, alt = ecef_to_geodetic(*xyz)
    assert all(map(math.isfinite, (lat, lon, alt))) and abs(lat) <= 90.0 and abs(lon) <= 180.0
    back = geodetic_to_ecef(lat, lon, alt)
    assert math.dist(back, xyz) <= 1e-9 + 1e-15 * math.hypot(*xyz)
    if xyz == (0.0, 0.0, 0.0):
        assert (lat, alt) == (90.0, pytest.approx(-B, abs=1e-6))


# --- the documented spherical discrepancy ----------------------------------------------------


def ref_local_to_latlon(lat0, lon0, north, east, radius=R_SPHERE):
    """The reference's localNorthEastToLatLon: great-circle destination on a sphere."""
    d = math.hypot(north, east)
    if d <= 1e-9:
        return lat0, lon0
    delta, beta, p0 = d / radius, math.atan2(east, north), math.radians(lat0)
    lat = math.asin(math.sin(p0) * math.cos(delta) + math.cos(p0) * math.sin(delta) * math.cos(beta))
    lon = math.radians(lon0) + math.atan2(
        math.sin(beta) * math.sin(delta) * math.cos(p0), math.cos(delta) - math.sin(p0) * math.sin(lat)
    )
    return math.degrees(lat), math.degrees(lon)


def ref_latlon_to_local(lat0, lon0, lat, lon, radius=R_SPHERE):
    """The reference's latLonToLocalNorthEast (haversine distance, initial bearing)."""
    p0, p, dl = math.radians(lat0), math.radians(lat), math.radians(lon - lon0)
    h = math.sin((p - p0) / 2) ** 2 + math.cos(p0) * math.cos(p) * math.sin(dl / 2) ** 2
    c = 2 * math.asin(math.sqrt(min(max(h, 0.0), 1.0)))
    if c <= 1e-12:
        return 0.0, 0.0
    beta = math.atan2(
        math.sin(dl) * math.cos(p), math.cos(p0) * math.sin(p) - math.sin(p0) * math.cos(p) * math.cos(dl)
    )
    return radius * c * math.cos(beta), radius * c * math.sin(beta)


def test_reference_spherical_formulas_as_reimplemented():
    """Tests/GeodesyTests.mo on the re-implementation: NE round trip and +1 deg = R pi / 180 north."""
    lat, lon = ref_local_to_latlon(40.4237, -86.9212, 1000.0, -500.0)
    assert ref_latlon_to_local(40.4237, -86.9212, lat, lon) == pytest.approx((1000.0, -500.0), abs=1e-6)
    north, east = ref_latlon_to_local(40.4237, -86.9212, 41.4237, -86.9212)
    assert north == pytest.approx(111319.49, abs=1.0) and abs(east) < 1e-3


def _documented_table():
    rows = re.findall(r"^(north|east) (1|100) km\s+(\S+)\s+(\S+)\s*$", geodesy.__doc__, flags=re.M)
    return {(d, float(km)): (float(hor), float(ver)) for d, km, hor, ver in rows}


def test_documented_sphere_vs_wgs84_discrepancy():
    table = _documented_table()
    assert set(table) == {("north", 1.0), ("north", 100.0), ("east", 1.0), ("east", 100.0)}
    o = REF_ORIGIN
    for (direction, km), (horizontal, vertical) in table.items():
        d = km * 1000.0
        north, east = (d, 0.0) if direction == "north" else (0.0, d)
        lat, lon = ref_local_to_latlon(o.lat_deg, o.lon_deg, north, east)
        alt = o.alt_m + 0.0  # the reference's up = alt - alt0
        e, n, u = o.to_enu(lat, lon, alt)
        measured_h, measured_v = math.hypot(e - east, n - north), u
        assert measured_h == pytest.approx(horizontal, rel=0.05), (direction, km, measured_h)
        assert measured_v == pytest.approx(vertical, rel=0.05), (direction, km, measured_v)
