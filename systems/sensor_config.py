"""Per-sensor parameters: period and noise of the IMU, GPS, motion capture and optical flow.

Each record checks its values on construction (ValueError naming ``Config.field``
with the expected range and unit) and stores covariances as 3x3 (or 2x2) tuples
of rows (:func:`systems.noise.covariance`: a scalar times the identity, the
diagonal entries, or a symmetric positive semi-definite matrix). Defaults are
generic values of the reference (rdd2.md §7.2); vehicle and mission data (the
noise seed, the geodetic origin of the GPS frame) are not defaults here: a
:class:`GpsConfig` must be given its ``origin``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from geometry import checks
from geometry.geodesy import GeodeticOrigin

from . import noise, optical_flow

_set = checks.store


def _matrix(owner: str, name: str, value, n: int, unit: str) -> tuple:
    return tuple(map(tuple, noise.covariance(f"{owner}.{name}", value, n, unit).tolist()))


def _vector(owner: str, name: str, value, n: int) -> tuple:
    return tuple(checks.vector(f"{owner}.{name}", value, n).tolist())


@dataclass(frozen=True)
class ImuConfig:
    """IMU period and noise (RDD2 defaults: ``Estimation.StrapdownINS.ProcessNoise`` generic values).

    Densities are continuous spectral densities; each accepts a scalar (times the
    identity), 3 diagonal entries or a 3x3 PSD matrix, stored as a 3x3 tuple.
    """

    period_s: float = 0.01
    """Sample period dt (s), > 0. README era: the estimator tick (0.01 s flow, 0.02 s GPS missions)."""
    gyro_noise_density_rad2_s: tuple = 1e-5
    """Q_g: gyro white-noise density (rad^2/s); per sample N(0, Q_g / dt)."""
    accel_noise_density_m2_s3: tuple = 1e-3
    """Q_a: accelerometer white-noise density (m^2/s^3); per sample N(0, Q_a / dt)."""
    gyro_bias_density_rad2_s3: tuple = 1e-8
    """Q_bg: gyro-bias random-walk density (rad^2/s^3); per step N(0, Q_bg dt)."""
    accel_bias_density_m2_s5: tuple = 1e-6
    """Q_ba: accelerometer-bias random-walk density (m^2/s^5); per step N(0, Q_ba dt)."""
    initial_gyro_bias_rad_s: tuple = (0.0, 0.0, 0.0)
    """b_g at sample 0 (rad/s, FLU)."""
    initial_accel_bias_m_s2: tuple = (0.0, 0.0, 0.0)
    """b_a at sample 0 (m/s^2, FLU)."""

    def __post_init__(self):
        o = "ImuConfig"
        _set(self, "period_s", checks.positive(f"{o}.period_s", self.period_s, "s"))
        for name, unit in (("gyro_noise_density_rad2_s", "rad^2/s"), ("accel_noise_density_m2_s3", "m^2/s^3"),
                           ("gyro_bias_density_rad2_s3", "rad^2/s^3"), ("accel_bias_density_m2_s5", "m^2/s^5")):
            _set(self, name, _matrix(o, name, getattr(self, name), 3, unit))
        for name in ("initial_gyro_bias_rad_s", "initial_accel_bias_m_s2"):
            _set(self, name, _vector(o, name, getattr(self, name), 3))




@dataclass(frozen=True)
class GpsConfig:
    """GPS period, covariances (ENU; scalar, 3 diagonal entries or 3x3 PSD) and the geodetic origin (required)."""

    period_s: float = 0.02
    """Sample period (s), > 0 (README era 0.02 s; latest 0.1 s)."""
    position_covariance_m2: tuple = 0.25
    """Position noise covariance (m^2, ENU): 0.25 I, sigma 0.5 m per axis."""
    velocity_covariance_m2_s2: tuple = 0.01
    """Velocity noise covariance (m^2/s^2, ENU): 0.01 I, sigma 0.1 m/s."""
    origin: GeodeticOrigin = field(kw_only=True)
    """The local ENU frame's origin (WGS-84), a keyword argument: the mission's (no default)."""

    def __post_init__(self):
        o = "GpsConfig"
        _set(self, "period_s", checks.positive(f"{o}.period_s", self.period_s, "s"))
        _set(self, "position_covariance_m2", _matrix(o, "position_covariance_m2", self.position_covariance_m2, 3,
                                                     "m^2"))
        _set(self, "velocity_covariance_m2_s2", _matrix(o, "velocity_covariance_m2_s2",
                                                        self.velocity_covariance_m2_s2, 3, "m^2/s^2"))
        if not isinstance(self.origin, GeodeticOrigin):
            raise ValueError(f"{o}.origin must be a GeodeticOrigin, got {self.origin!r}")




@dataclass(frozen=True)
class MocapConfig:
    """Motion-capture period and covariances (latest-era values: sigma 1 cm, attitude 1e-4 rad^2)."""

    period_s: float = 0.01
    """Sample period (s), > 0."""
    position_covariance_m2: tuple = 1e-4
    """Position noise covariance (m^2, ENU)."""
    attitude_covariance_rad2: tuple = 1e-4
    """Small-angle attitude noise covariance (rad^2, FLU body frame, right perturbation)."""

    def __post_init__(self):
        o = "MocapConfig"
        _set(self, "period_s", checks.positive(f"{o}.period_s", self.period_s, "s"))
        _set(self, "position_covariance_m2", _matrix(o, "position_covariance_m2", self.position_covariance_m2, 3,
                                                     "m^2"))
        _set(self, "attitude_covariance_rad2", _matrix(o, "attitude_covariance_rad2", self.attitude_covariance_rad2,
                                                       3, "rad^2"))


@dataclass(frozen=True)
class OpticalFlowConfig:
    """Optical-flow period, plane, feature grid and covariances (RDD2 defaults, rdd2.md §7.2)."""

    period_s: float = 0.01
    """Sample period (s), > 0; also the integration time."""
    plane_normal: tuple = (0.0, 0.0, 1.0)
    """Ground-plane normal n (world ENU), non-zero; normalised (plane_offset_m with it)."""
    plane_offset_m: float = 0.0
    """d in n . p = d (m), for the normal as given."""
    grid_radius: float = 0.35
    """Half-width a of the 3 x 3 feature grid (normalised image units), > 0."""
    velocity_covariance_m2_s2: tuple = 0.01
    """Compensated velocity noise covariance (m^2/s^2, body forward/left; scalar, 2 entries or 2x2)."""
    ground_distance_variance_m2: float = 0.0025
    """Slant-range noise variance (m^2), >= 0 (sigma 0.05 m)."""
    plane: optical_flow.Plane = field(init=False, repr=False, compare=False)
    """Derived: the unit-normal plane."""
    grid: tuple = field(init=False, repr=False, compare=False)
    """Derived: the feature grid."""

    def __post_init__(self):
        o = "OpticalFlowConfig"
        _set(self, "period_s", checks.positive(f"{o}.period_s", self.period_s, "s"))
        _set(self, "plane_normal", _vector(o, "plane_normal", self.plane_normal, 3))
        _set(self, "plane_offset_m", checks.real(f"{o}.plane_offset_m", self.plane_offset_m, "m"))
        _set(self, "plane", optical_flow.plane(self.plane_normal, self.plane_offset_m, f"{o}.plane_normal",
                                               f"{o}.plane_offset_m"))
        _set(self, "grid_radius", checks.positive(f"{o}.grid_radius", self.grid_radius, "normalised image units"))
        _set(self, "grid", optical_flow.feature_grid(self.grid_radius, f"{o}.grid_radius"))
        _set(self, "velocity_covariance_m2_s2", _matrix(o, "velocity_covariance_m2_s2",
                                                        self.velocity_covariance_m2_s2, 2, "m^2/s^2"))
        _set(self, "ground_distance_variance_m2", checks.nonnegative(
            f"{o}.ground_distance_variance_m2", self.ground_distance_variance_m2, "m^2"))
