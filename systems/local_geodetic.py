"""ENU -> geodetic near one origin, fast: the GPS model's conversion of a measured ENU position."""

from __future__ import annotations

import math

from geometry.geodesy import WGS84_A, WGS84_E2, GeodeticOrigin


class LocalGeodetic:
    """ENU -> geodetic about one :class:`~geometry.geodesy.GeodeticOrigin`, fast for points near it.

    A fixed-Jacobian Newton iteration on the origin's exact scalar
    :meth:`~geometry.geodesy.GeodeticOrigin.to_enu`: start at the origin, step
    latitude by ``dn / (M0 + h0)``, longitude by ``de / ((N0 + h0) cos lat0)``,
    height by ``du`` (the radii of curvature at the origin), until the ENU
    residual is below :attr:`TOLERANCE_M` per axis. The contraction rate is about
    distance / Earth radius, so 2-4 evaluations (a few us) suffice within tens of
    km; if 12 do not, :meth:`~geometry.geodesy.GeodeticOrigin.to_geodetic` answers.
    A last step after convergence takes the residual to the float64 resolution of
    the degrees (one ulp of 40 deg latitude is 0.8 nm on the ground): within
    1e-13 deg of :meth:`~geometry.geodesy.GeodeticOrigin.to_geodetic`.
    """

    TOLERANCE_M = 5e-9
    MAX_ITERATIONS = 12

    def __init__(self, origin: GeodeticOrigin):
        self.origin = origin
        lat = math.radians(origin.lat_deg)
        w2 = 1.0 - WGS84_E2 * math.sin(lat) ** 2
        big_n = WGS84_A / math.sqrt(w2)
        big_m = big_n * (1.0 - WGS84_E2) / w2
        self._k_lat = math.degrees(1.0) / (big_m + origin.alt_m)
        self._k_lon = math.degrees(1.0) / ((big_n + origin.alt_m) * math.cos(lat)) if math.cos(lat) > 1e-9 else 0.0

    def __call__(self, e: float, n: float, u: float) -> tuple:
        """``(lat_deg, lon_deg, alt_m)`` of local ENU ``(e, n, u)`` (m)."""
        o = self.origin
        lat, lon, alt = o.lat_deg, o.lon_deg, o.alt_m
        de, dn, du = e, n, u
        tol = self.TOLERANCE_M
        if self._k_lon:
            for _ in range(self.MAX_ITERATIONS):
                lat += dn * self._k_lat
                lon += de * self._k_lon
                alt += du
                if not (-90.0 < lat < 90.0):
                    break
                ge, gn, gu = o.to_enu(lat, lon, alt)
                de, dn, du = e - ge, n - gn, u - gu
                if abs(de) < tol and abs(dn) < tol and abs(du) < tol:
                    # One more (unchecked) step takes the residual to the rounding floor.
                    return lat + dn * self._k_lat, lon + de * self._k_lon, alt + du
        return o.to_geodetic(e, n, u)
