"""WGS-84 geodesy: geodetic <-> ECEF <-> local ENU about a :class:`GeodeticOrigin`.

Frames and units
----------------
* Geodetic: latitude and longitude in degrees (user-facing), height ``alt_m``
  in metres above the WGS-84 ellipsoid (a = 6378137 m, f = 1/298.257223563).
* ECEF: Earth-centred, Earth-fixed Cartesian metres; x through (0 deg, 0 deg),
  y through (0 deg, 90 deg E), z through the North pole.
* ENU: the local tangent frame of a :class:`GeodeticOrigin`, in metres: x East,
  y North, z Up along the ellipsoid normal at the origin, centred at the origin
  point (its altitude included). It is Cartesian, not curvilinear: a point at
  the origin's altitude 1 km away has up of about -0.078 m (-d^2 / 2r with r the
  radius of curvature in that direction), one 100 km away about -0.78 km.

Every function takes scalars (and returns floats) or numpy arrays, broadcast
against each other (and returns float64 arrays of the broadcast shape). Inside,
angles are radians. Latitudes outside [-90, 90], non-finite values and shapes
that do not broadcast raise ``ValueError`` naming the argument and the value.
Float only: object arrays (AutoDiffXd) are refused.

Methods and accuracy
--------------------
* :func:`geodetic_to_ecef` is the closed form ``((N+h) cos(lat) cos(lon),
  (N+h) cos(lat) sin(lon), (N(1-e^2)+h) sin(lat))``.
* :func:`ecef_to_geodetic` is Vermeille's exact closed-form solution (J. Geodesy
  76, 451-454, 2002) in Karney's arrangement (GeographicLib ``Geocentric``,
  2011), which avoids cancellation everywhere and treats the equatorial plane
  inside the evolute (within 43 km of the centre) by its limit: no iteration,
  no division by zero at the poles, the equator or the centre (which maps to
  lat 90, alt -b).
* Both evaluate in ``numpy.longdouble``: a float64 ECEF coordinate near the
  Earth's radius has a spacing of 0.93 nm, and plain float64 evaluation gives
  round trips of up to 7 nm. With the 80-bit x86 long double (``EXTENDED``
  below) geodetic -> ECEF -> geodetic round trips stay within 1e-9 m (measured
  max 8.6e-10 m over 2e5 random points from -1 km to 100 km, which is the
  rounding of the float64 ECEF output itself); where long double is float64
  they are a few nm.
* :meth:`GeodeticOrigin.to_enu` does not form the difference of two ECEF
  vectors of 6.4e6 m (rounding them to float64 alone costs up to 1.6 nm). It
  evaluates the offset from the origin with difference formulas (``sin(a + d) - sin(a) = cos(a) sin(d) -
  2 sin(a) sin^2(d/2)``, the same for cos and for ``N``), exact for any
  distance, so its rounding error is ~2e-16 times the distance (2e-11 m at
  100 km, 1e-9 m across the globe), in plain float64.
* :meth:`GeodeticOrigin.to_geodetic` takes the closed-form solution in float64
  as a first guess and applies one Newton step on the accurate ``to_enu`` with
  the exact Jacobian (orthogonal columns ``(M+h) north``, ``(N+h) cos(lat)
  east``, ``up``), so ENU -> geodetic -> ENU round trips are limited only by the
  float64 resolution of the degrees: half a unit in the last place of a
  latitude or longitude is at most 0.8 nm on the ground below 128 deg and
  1.6 nm above. Measured: below 8e-10 m within 100 km of the reference origin.

Against the reference's spherical approximation
-----------------------------------------------
The reference projected waypoints on a sphere of radius 6378137 m (great-circle
destination by distance and bearing) and took ``up = alt - alt0``. Take its
origin (40.4237 deg, -86.9212 deg, 180 m) and the local points it would place
due north and due east at 1 km and 100 km at the origin's altitude (local
``(0, d, 0)`` and ``(d, 0, 0)``); the WGS-84 ENU of those geodetic points
differs from the intended local point by (horizontal = ``|(de, dn)|``,
vertical = ``du``):

=============  ==============  ============
point          horizontal [m]  vertical [m]
=============  ==============  ============
north 1 km     2.46            -0.0782
north 100 km   242             -782
east 1 km      1.44            -0.0785
east 100 km    140             -785
=============  ==============  ============

The horizontal part is the sphere's radius against the ellipsoid's radii of
curvature at 40.4 deg: a 1000 m north offset lands 997.54 m north (meridian
radius M = 6362283 m), a 1000 m east offset 1001.44 m east (prime-vertical
radius N = 6387132 m). At 100 km the radii account for -245.7 m north and
+143.9 m east; the growth of M along the meridian gives back about 8 m north,
and the tangent plane's departure from the surface takes about 4 m from each
(d^3 / 6r^2). The vertical
part is the Earth's curvature that the reference left out of ``up``. So the
reference's "sub-metre to tens of km" did not hold (2.5 m at 1 km north).
``tests/geometry/test_geodesy.py`` recomputes this table from the reference's
formulas and checks every entry to 5 %.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from ._scalar import _as_array

WGS84_A = 6378137.0
"""WGS-84 semi-major axis [m] (defining constant)."""
WGS84_F = 1.0 / 298.257223563
"""WGS-84 flattening (defining constant)."""
WGS84_B = WGS84_A * (1.0 - WGS84_F)
"""WGS-84 semi-minor axis [m] (6356752.314245)."""
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)
"""WGS-84 first eccentricity squared (6.69437999014e-3)."""

EXTENDED = bool(np.finfo(np.longdouble).eps < 1e-18)
"""True where ``numpy.longdouble`` is wider than float64 (the ECEF conversions' accuracy)."""

_E2M = 1.0 - WGS84_E2
_DEG = math.pi / 180.0

_LD = np.longdouble
_A_L = _LD(WGS84_A)
_F_L = _LD(1) / _LD("298.257223563")
_E2_L = _F_L * (2 - _F_L)
_DEG_L = np.arctan2(_LD(0), _LD(-1)) / 180


# --------------------------------------------------------------------------- inputs


def _scalar_check(value: float, name: str, latitude: bool = False) -> None:
    if latitude and not -90.0 <= value <= 90.0 and math.isfinite(value):
        raise ValueError(f"{name} must be within [-90, 90] degrees, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")


def _first(bad: np.ndarray, a: np.ndarray) -> str:
    i = tuple(int(j) for j in np.unravel_index(np.argmax(bad), a.shape))
    return f"{float(a[i])!r}" + (f" at index {i}" if a.ndim else "")


def _array_check(a: np.ndarray, name: str, latitude: bool = False) -> None:
    bad = ~np.isfinite(a)
    if bad.any():
        raise ValueError(f"{name} must be finite, got {_first(bad, a)}")
    if latitude:
        bad = np.abs(a) > 90.0
        if bad.any():
            raise ValueError(f"{name} must be within [-90, 90] degrees, got {_first(bad, a)}")


def _inputs(values, names, latitude_index=None):
    """``values`` as floats (all scalars, first result True) or as broadcast float64 arrays."""
    if all(type(v) is float or type(v) is int for v in values) or all(np.ndim(v) == 0 for v in values):
        out = []
        for k, (v, name) in enumerate(zip(values, names)):
            try:
                f = float(v)
            except (TypeError, ValueError):
                raise ValueError(f"{name} must be a real number, got {v!r}") from None
            _scalar_check(f, name, k == latitude_index)
            out.append(f)
        return True, out
    arrays = []
    for k, (v, name) in enumerate(zip(values, names)):
        a = _as_array(v, name)
        if a.dtype == object:
            raise ValueError(f"{name} must be real numbers (geodesy is float-only), got dtype object")
        _array_check(a, name, k == latitude_index)
        arrays.append(a)
    try:
        arrays = np.broadcast_arrays(*arrays)
    except ValueError:
        shapes = ", ".join(f"{n} {a.shape}" for n, a in zip(names, arrays))
        raise ValueError(f"{', '.join(names)} must have shapes that broadcast together, got {shapes}") from None
    return False, arrays


def _rows(rows, name: str, columns: str) -> np.ndarray:
    a = _as_array(rows, name)
    if a.dtype == object or a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must be an (N, 3) array of [{columns}] rows, got shape {np.shape(rows)}")
    return a


def _wrap180(ns, lon_deg):
    """``lon_deg`` reduced to [-180, 180] exactly (the subtraction of a multiple of 360 is exact)."""
    return lon_deg - 360.0 * ns.rint(lon_deg / 360.0)


_MATH = SimpleNamespace(sin=math.sin, cos=math.cos, sqrt=math.sqrt, rint=round)
_NP = SimpleNamespace(sin=np.sin, cos=np.cos, sqrt=np.sqrt, rint=np.rint)


# ------------------------------------------------------------------ geodetic <-> ECEF


def geodetic_to_ecef(lat_deg, lon_deg, alt_m):
    """ECEF ``(x, y, z)`` [m] of geodetic ``lat_deg`` [deg], ``lon_deg`` [deg], ``alt_m`` [m above WGS-84].

    Closed form, evaluated in long double; scalars give floats, arrays broadcast.
    """
    scalar, (lat, lon, h) = _inputs((lat_deg, lon_deg, alt_m), ("lat_deg", "lon_deg", "alt_m"), 0)
    lat = np.asarray(lat, _LD)
    lon = np.asarray(_wrap180(_NP, np.asarray(lon, float)), _LD)
    h = np.asarray(h, _LD)
    # Sines of angles reduced in degrees: exact at multiples of 90 deg, full relative accuracy near them.
    s = np.sin(lat * _DEG_L)
    c = np.sin((90 - np.abs(lat)) * _DEG_L)
    s_lon = np.copysign(np.sin(np.minimum(np.abs(lon), 180 - np.abs(lon)) * _DEG_L), lon)
    c_lon = np.sin((90 - np.abs(lon)) * _DEG_L)
    n = _A_L / np.sqrt(1 - _E2_L * s * s)
    rho = (n + h) * c
    xyz = (rho * c_lon, rho * s_lon, ((1 - _E2_L) * n + h) * s)
    return tuple(float(v) for v in xyz) if scalar else tuple(v.astype(float) for v in xyz)


def _vermeille(x, y, z, dtype):
    """Geodetic (lat [rad], lon [rad], h [m]) of ECEF arrays, exact closed form evaluated in ``dtype``."""
    a = dtype(WGS84_A)
    e2 = _E2_L.astype(dtype)
    e2m = 1 - e2
    e4 = e2 * e2
    x, y, z = (np.asarray(v, dtype) for v in (x, y, z))
    with np.errstate(all="ignore"):  # both sides of each branch are evaluated, then selected
        R = np.hypot(x, y)
        p = (R / a) ** 2
        q = e2m * (z / a) ** 2
        r = (p + q - e4) / 6
        S = e4 * p * q / 4
        r2 = r * r
        r3 = r * r2
        disc = S * (2 * r3 + S)
        # disc >= 0: one real root; the sign of the square root avoids cancellation.
        T3 = S + r3
        T3 = T3 + np.where(T3 < 0, -1, 1) * np.sqrt(np.maximum(disc, 0))
        T = np.cbrt(T3)
        u = r + T + np.where(T != 0, r2 / T, 0)
        inside = disc < 0
        if inside.any():  # inside the evolute (r < 0): three real roots, take the one without cancellation
            ang = np.arctan2(np.sqrt(np.maximum(-disc, 0)), -(S + r3))
            u = np.where(inside, r + 2 * r * np.cos(ang / 3), u)
        v = np.sqrt(u * u + e4 * q)
        uv = np.where(u < 0, e4 * q / (v - u), u + v)  # u + v > 0 without cancellation
        w = np.maximum(0, e2 * (uv - q) / (2 * v))
        k = uv / (np.sqrt(uv + w * w) + w)
        lat = np.arctan2(z / k, R / (k + e2))
        h = (1 - e2m / k) * np.hypot(k * R / (k + e2), z)
        plane = (e4 * q == 0) & (r <= 0)
        if plane.any():  # equatorial plane inside the evolute (k = 0 above): the limit z -> 0
            zz = np.sqrt(np.maximum(e4 - p, 0) / e2m)
            xx = np.sqrt(p)
            lat = np.where(plane, np.arctan2(np.where(z < 0, -zz, zz), xx), lat)
            h = np.where(plane, -a * e2m * np.hypot(zz, xx) / e2, h)
        lon = np.arctan2(y, x)
    return lat, lon, h


def ecef_to_geodetic(x, y, z):
    """Geodetic ``(lat_deg, lon_deg, alt_m)`` of ECEF ``x, y, z`` [m]; longitude in [-180, 180].

    Vermeille's closed form (see the module docstring), in long double: round
    trips with :func:`geodetic_to_ecef` within 1e-9 m where ``EXTENDED``. On the
    polar axis the longitude is 0.
    """
    scalar, (x, y, z) = _inputs((x, y, z), ("x", "y", "z"))
    lat, lon, h = _vermeille(np.asarray(x), np.asarray(y), np.asarray(z), _LD)
    out = (lat / _DEG_L, lon / _DEG_L, h)
    return tuple(float(v) for v in out) if scalar else tuple(v.astype(float) for v in out)


def enu_from_ecef_matrix(lat_deg: float, lon_deg: float) -> np.ndarray:
    """The 3x3 rotation taking ECEF vectors to ENU at (``lat_deg``, ``lon_deg``) [deg]: rows east, north, up."""
    scalar, (lat, lon) = _inputs((lat_deg, lon_deg), ("lat_deg", "lon_deg"), 0)
    if not scalar:
        raise ValueError(f"lat_deg and lon_deg must be scalars, got shapes {np.shape(lat_deg)}, {np.shape(lon_deg)}")
    s, c = math.sin(lat * _DEG), math.sin((90.0 - abs(lat)) * _DEG)
    sl, cl = math.sin(lon * _DEG), math.cos(lon * _DEG)
    return np.array([[-sl, cl, 0.0], [-s * cl, -s * sl, c], [c * cl, c * sl, s]])


# ----------------------------------------------------------------------- local ENU


@dataclass(frozen=True)
class GeodeticOrigin:
    """The origin of a local ENU frame: ``lat_deg`` [deg], ``lon_deg`` [deg], ``alt_m`` [m above WGS-84].

    ENU is x East, y North, z Up along the ellipsoid normal at the origin, in
    metres, centred at the origin point. Cached at construction:
    ``enu_from_ecef`` (3x3, ECEF vectors to ENU) and ``ecef_m`` (the origin's
    ECEF position [m]), both read-only.
    """

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0
    enu_from_ecef: np.ndarray = field(init=False, repr=False, compare=False)
    ecef_m: np.ndarray = field(init=False, repr=False, compare=False)
    _k: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        scalar, (lat, lon, h) = _inputs((self.lat_deg, self.lon_deg, self.alt_m), ("lat_deg", "lon_deg", "alt_m"), 0)
        if not scalar:
            raise ValueError(
                f"GeodeticOrigin takes scalars, got shapes {np.shape(self.lat_deg)}, "
                f"{np.shape(self.lon_deg)}, {np.shape(self.alt_m)}"
            )
        s = math.sin(lat * _DEG)
        c = math.sin((90.0 - abs(lat)) * _DEG)
        w = math.sqrt(1.0 - WGS84_E2 * s * s)
        n = WGS84_A / w
        rot = enu_from_ecef_matrix(lat, lon)
        ecef = np.array(geodetic_to_ecef(lat, lon, h))
        rot.flags.writeable = False
        ecef.flags.writeable = False
        for name, value in (("lat_deg", lat), ("lon_deg", lon), ("alt_m", h), ("enu_from_ecef", rot), ("ecef_m", ecef)):
            object.__setattr__(self, name, value)
        # s0, c0, W0, N0 + h0, N0 (1 - e^2) + h0, N0
        object.__setattr__(self, "_k", (s, c, w, n + h, _E2M * n + h, n))

    def _enu(self, ns, lat, lon, h):
        """ENU offset of (lat, lon, h) by difference formulas (floats with ``_MATH``, arrays with ``_NP``)."""
        s0, c0, w0, nh0, mh0, n0 = self._k
        # lon - lon0 exactly: the rounded difference plus its error (Knuth's two-sum), then wrapped.
        d = lon - self.lon_deg
        t = d - lon
        d_err = (lon - (d - t)) + (-self.lon_deg - t)
        dlon = _wrap180(ns, d) + d_err
        dphi = (lat - self.lat_deg) * _DEG
        half = ns.sin(0.5 * dphi)
        sin_dphi = ns.sin(dphi)
        ds = c0 * sin_dphi - 2.0 * s0 * half * half  # sin(phi) - sin(phi0)
        dc = -s0 * sin_dphi - 2.0 * c0 * half * half  # cos(phi) - cos(phi0)
        s = s0 + ds  # rounding errors of s and c below 1e-16 x (|dphi| + cos(phi0))
        c = c0 + dc
        w = ns.sqrt(1.0 - WGS84_E2 * s * s)
        dn = WGS84_A * WGS84_E2 * ds * (s + s0) / (w * w0 * (w + w0))  # N - N0
        dh = h - self.alt_m
        drho = dn * c + nh0 * dc + dh * c  # (N+h) cos(phi) - (N0+h0) cos(phi0)
        dz = _E2M * dn * s + mh0 * ds + dh * s  # (N(1-e2)+h) sin(phi) - (N0(1-e2)+h0) sin(phi0)
        rho = (n0 + dn + h) * c
        sin_half_lon = ns.sin(dlon * (0.5 * _DEG))
        # In the frame of the origin's meridian: the point is (rho cos dlon, rho sin dlon, z).
        dx = drho - 2.0 * rho * sin_half_lon * sin_half_lon
        return rho * ns.sin(dlon * _DEG), -s0 * dx + c0 * dz, c0 * dx + s0 * dz

    def to_enu(self, lat_deg, lon_deg, alt_m):
        """Local ``(e, n, u)`` [m] of geodetic ``lat_deg`` [deg], ``lon_deg`` [deg], ``alt_m`` [m].

        ENU about this origin (x East, y North, z Up along the origin's
        ellipsoid normal; a point at the origin's altitude away from it has
        negative up). Exact difference formulas: rounding error ~2e-16 x
        distance. Scalars give floats (a pure-``math`` path), arrays broadcast.
        """
        if (  # the hot path: three valid Python floats
            type(lat_deg) is float and type(lon_deg) is float and type(alt_m) is float
            and -90.0 <= lat_deg <= 90.0 and math.isfinite(lon_deg) and math.isfinite(alt_m)
        ):
            return self._enu(_MATH, lat_deg, lon_deg, alt_m)
        scalar, (lat, lon, h) = _inputs((lat_deg, lon_deg, alt_m), ("lat_deg", "lon_deg", "alt_m"), 0)
        return self._enu(_MATH if scalar else _NP, lat, lon, h)

    def to_geodetic(self, e, n, u):
        """Geodetic ``(lat_deg, lon_deg, alt_m)`` of local ENU ``e, n, u`` [m] about this origin.

        Longitude in [-180, 180]. Closed-form first guess through ECEF, then one
        Newton step on :meth:`to_enu`: the round trip is exact to the float64
        resolution of the degrees (see the module docstring).
        """
        scalar, (e, n, u) = _inputs((e, n, u), ("e", "n", "u"))
        e, n, u = np.asarray(e, float), np.asarray(n, float), np.asarray(u, float)
        r0 = self.enu_from_ecef
        x, y, z = (self.ecef_m[i] + r0[0, i] * e + r0[1, i] * n + r0[2, i] * u for i in range(3))
        phi, lam, h = _vermeille(x, y, z, np.float64)
        lat, lon = np.degrees(phi), np.degrees(lam)
        # Newton step: residual in the origin's ENU -> ECEF -> the guess's own ENU, divided by the
        # (orthogonal) Jacobian columns (M + h) north, (N + h) cos(lat) east, up.
        ge, gn, gu = self._enu(_NP, lat, lon, h)
        de, dn, du = e - ge, n - gn, u - gu
        dx, dy, dz = (r0[0, i] * de + r0[1, i] * dn + r0[2, i] * du for i in range(3))
        s, c = np.sin(phi), np.cos(phi)
        sl, cl = np.sin(lam), np.cos(lam)
        w2 = 1.0 - WGS84_E2 * s * s
        big_n = WGS84_A / np.sqrt(w2)
        east = -sl * dx + cl * dy
        north = -s * (cl * dx + sl * dy) + c * dz
        up = c * (cl * dx + sl * dy) + s * dz
        m_h = big_n * _E2M / w2 + h
        rho = (big_n + h) * c
        with np.errstate(all="ignore"):
            lat = np.clip(lat + np.where(np.abs(m_h) > 1e-6, north / m_h, 0.0) / _DEG, -90.0, 90.0)
            lon = _wrap180(_NP, lon + np.where(np.abs(rho) > 1e-6, east / rho, 0.0) / _DEG)
        h = h + up
        return (float(lat), float(lon), float(h)) if scalar else (lat, lon, h)

    def route_to_enu(self, rows) -> np.ndarray:
        """(N, 3) local ``[e, n, u]`` [m] of (N, 3) geodetic rows ``[lat_deg, lon_deg, alt_m]``."""
        a = _rows(rows, "rows", "lat_deg, lon_deg, alt_m")
        _, (lat, lon, h) = _inputs(
            (a[:, 0], a[:, 1], a[:, 2]), ("rows[:, 0] (lat_deg)", "rows[:, 1] (lon_deg)", "rows[:, 2] (alt_m)"), 0
        )
        return np.column_stack(self._enu(_NP, lat, lon, h))

    def route_to_geodetic(self, rows) -> np.ndarray:
        """(N, 3) geodetic ``[lat_deg, lon_deg, alt_m]`` of (N, 3) local rows ``[e, n, u]`` [m]."""
        a = _rows(rows, "rows", "e, n, u")
        _inputs((a[:, 0], a[:, 1], a[:, 2]), ("rows[:, 0] (e)", "rows[:, 1] (n)", "rows[:, 2] (u)"))
        return np.column_stack(self.to_geodetic(a[:, 0], a[:, 1], a[:, 2]))
