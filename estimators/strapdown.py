"""The common interface of an aided strapdown inertial navigator (ESKF and UKF alike).

What both filters share (estimation.md §1-§4, §5.2, §5.15, §6.2): the
configuration (initialisation prior and initial variances, process noise,
optional measurement-noise overrides, the terrain-plane assumption of the
optical-flow range, the innovation gate, the variance limits and the recovery
ladder), the typed sensor records one tick consumes, the estimator status, the
navigation-estimate publication, and the manifold primitives of the right-local
error.

State and error
---------------
The nominal state is a flat 16-vector ``[p (3), v (3), q (4), b_g (3), b_a (3)]``:
position and velocity in the ENU world frame (m, m/s), the Hamilton quaternion
``[w, x, y, z]`` body (FLU) to world, gyroscope and accelerometer biases in the
body frame (rad/s, m/s^2). The error is the local right perturbation of the
extended pose ``X = (p, v, q)`` on SE_2(3), ``X = X_hat Exp(xi)`` with
``xi = [rho_p, rho_v, phi]`` (position, velocity and attitude errors in body
axes), and additive biases: tangent order (15) ``[rho_p, rho_v, phi, db_g, db_a]``.
:func:`inject` applies a tangent, :func:`local_error` reads one back; they are
inverse to each other inside the principal domain ``|phi| < pi``.

Interface
---------
:class:`StrapdownEstimator` is the abstract base of :class:`estimators.eskf.EskfEstimator`
and :class:`estimators.ukf.UkfEstimator`. One call of :meth:`StrapdownEstimator.tick`
is one estimator period: admission of the records, prediction, at most one
correction, the bookkeeping, and the publication of ``(estimate, status)``.
:meth:`~StrapdownEstimator.predict` and :meth:`~StrapdownEstimator.correct` are
the bare filter operations (no ladder, no counters) for tests and verification.
:meth:`~StrapdownEstimator.snapshot` and :meth:`~StrapdownEstimator.restore`
save and reload the whole persistent state as an opaque immutable value (the
contract :mod:`estimators.fixed_lag` builds on). Bias states, the covariance and
the tangent ordering stay private: the published :data:`systems.avionics.NAVIGATION_ESTIMATE`
holds algorithm-independent state only; :meth:`~StrapdownEstimator.navigation_covariance_local`
and the bias accessors are the reference's extra outputs (for consistency tests).

Records and freshness
---------------------
A record carries ``valid`` and ``fresh``; ``fresh`` is true on the one tick that
first presents a sample (the LeafSystem derives it from the sample's
``sequence``), so a sample is fused once. Record sizes are checked (ValueError
naming the field); record *values* are not: a NaN or an unusable covariance is
rejected by the filter, counted, and never fused.

Resolved points (where estimation.md leaves a choice open)
----------------------------------------------------------
* Admission never evaluates arithmetic on a non-finite input: residuals and
  covariances are checked first (|x| < 1e30), so NaN/Inf samples end in a
  rejection code without floating-point warnings. When admission fails the
  reported NIS is 0 (it was not computed).
* A mocap quaternion that is non-finite or shorter than 1e-3 gives a non-finite
  residual (ESKF code 2, UKF code 5, the seed UKF having no code 2).
* The UKF predicts only on a *finite* valid fresh IMU sample (the seed step
  reads valid and fresh; a NaN would otherwise poison every sigma point) and
  publishes, like the ESKF, the last finite IMU payload; ``valid`` is
  ``initialized`` and a finite state for both.
* :meth:`StrapdownEstimator.correct` gates with the configured gate (6 per
  dof); the pure correction functions default to 0 (disabled), as the reference's.
* Status additions: cumulative per-sensor accepted / rejected / invalid counts
  and the innovation test ratio ``NIS / (gate m)`` of each source's last attempt.
* Process-noise spectral densities must be positive definite, like every
  covariance of the configuration (the issue's rule for bad input).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field, fields
from enum import IntEnum

import numpy as np

from geometry import checks, quaternion, so3
from systems import avionics
from systems.layouts import Field, VectorLayout

# --- constants (estimation.md §3, §5.1) ------------------------------------------------------

FINITE_LIMIT = 1e30
"""A scalar ``x`` is "finite" iff ``|x| < 1e30`` (false for NaN and +-Inf)."""
MINIMUM_SEED_QUATERNION_NORM = 1e-3
"""A quaternion shorter than this is not usable as a seed or a measurement."""
MAX_ATTITUDE_CORRECTION_RAD = 0.15
"""Attitude trust region: the largest attitude change one correction may make (rad)."""
FLOW_BORESIGHT_BODY = np.array([0.0, 0.0, -1.0])
"""The optical-flow camera looks along body -z (nadir), from the body origin."""
RANGE_DENOMINATOR_LIMIT = 1e-6
"""``|n . ray|`` at or below this: the boresight is parallel to the plane, the range is undefined."""

TANGENT_LENGTH = 15
NOMINAL_LENGTH = 16
PROCESS_NOISE_LENGTH = 12

POSITION = slice(0, 3)
VELOCITY = slice(3, 6)
ATTITUDE = slice(6, 10)
GYRO_BIAS = slice(10, 13)
ACCEL_BIAS = slice(13, 16)
"""Slices of the 16-entry nominal vector."""

ERR_POSITION = slice(0, 3)
ERR_VELOCITY = slice(3, 6)
ERR_ATTITUDE = slice(6, 9)
ERR_POSE = slice(0, 9)
ERR_GYRO_BIAS = slice(9, 12)
ERR_ACCEL_BIAS = slice(12, 15)
"""Slices of the 15-entry tangent (error) vector."""


class Outcome(IntEnum):
    """Correction outcome codes (estimation.md §3)."""

    NOT_ATTEMPTED = 0
    ACCEPTED = 1
    REJECTED_NON_FINITE = 2
    REJECTED_GATE = 3
    REJECTED_FACTORIZATION = 4
    REJECTED_COVARIANCE = 5


class Source(IntEnum):
    """Aiding source codes."""

    NONE = 0
    MOCAP = 1
    GPS = 2
    OPTICAL_FLOW = 3


class Recovery(IntEnum):
    """Recovery-ladder stages."""

    NOMINAL = 0
    COVARIANCE_INFLATED = 1
    AIDING_DIVERGENT = 2
    MISCONFIGURED = 3


SENSORS = ("imu", "mocap", "gps", "optical_flow")
"""Order of the per-sensor count vectors of the status."""
AIDING = ("mocap", "gps", "optical_flow")
"""Order of the per-aiding-source vectors of the status (index = source code - 1)."""


# --- argument conversion -------------------------------------------------------------------


def _covariance3(name: str, value, size: int = 3) -> np.ndarray:
    """A scalar (times I), a vector (diagonal) or a square matrix, checked symmetric positive definite."""
    a = checks.finite_array(name, value)
    if a.ndim == 0:
        a = float(a) * np.eye(size)
    elif a.shape == (size,):
        a = np.diag(a)
    elif a.shape == (size * size,):
        a = a.reshape(size, size)
    if a.shape != (size, size):
        raise ValueError(f"{name} must be a scalar, {size} variances or a {size}x{size} matrix, got shape {a.shape}")
    scale = max(float(np.max(np.abs(a))), 1e-300)
    if float(np.max(np.abs(a - a.T))) > 1e-12 * scale:
        raise ValueError(f"{name} must be symmetric, got {a.tolist()}")
    try:
        L = np.linalg.cholesky(0.5 * (a + a.T))
    except np.linalg.LinAlgError:
        L = None
    if L is None or not np.all(np.diag(L) > 0.0):
        raise ValueError(f"{name} must be positive definite, got {a.tolist()}")
    return checks.readonly(0.5 * (a + a.T))


def _variances(name: str, value, unit: str) -> np.ndarray:
    a = checks.finite_array(name, value)
    if a.ndim == 0:
        a = np.full(3, float(a))
    if a.shape != (3,):
        raise ValueError(f"{name} must be a scalar or 3 variances ({unit}), got shape {a.shape}")
    if not np.all(a > 0.0):
        raise ValueError(f"{name} must be positive (a positive-definite diagonal covariance, {unit}), got {a.tolist()}")
    return checks.readonly(a)


def _vector(name: str, value, n: int) -> np.ndarray:
    a = checks.finite_array(name, value)
    if a.shape != (n,):
        raise ValueError(f"{name} must have {n} entries, got shape {np.shape(value)}")
    return checks.readonly(a)


def _set(obj, name, value):
    object.__setattr__(obj, name, value)


# --- configuration records -------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ProcessNoise:
    """Continuous white-noise spectral densities (each a scalar x I, 3 diagonal values or a 3x3 SPD matrix).

    Block order of :meth:`matrix` (``Q_c``, 12x12): gyroscope, accelerometer,
    gyroscope-bias walk, accelerometer-bias walk. Defaults: the reference's generic
    tuning.
    """

    gyroscope_rad2_s: object = 1e-5
    """Gyroscope white noise (rad^2/s)."""
    accelerometer_m2_s3: object = 1e-3
    """Accelerometer white noise (m^2/s^3)."""
    gyroscope_bias_rad2_s3: object = 1e-8
    """Gyroscope-bias random walk (rad^2/s^3)."""
    accelerometer_bias_m2_s5: object = 1e-6
    """Accelerometer-bias random walk (m^2/s^5)."""

    def __post_init__(self):
        for f in fields(self):
            _set(self, f.name, _covariance3(f"process_noise.{f.name}", getattr(self, f.name)))

    def matrix(self) -> np.ndarray:
        """``Q_c = blockdiag(Q_g, Q_a, Q_bg, Q_ba)`` (12x12)."""
        Q = np.zeros((PROCESS_NOISE_LENGTH, PROCESS_NOISE_LENGTH))
        for i, f in enumerate(fields(self)):
            Q[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = getattr(self, f.name)
        return Q


@dataclass(frozen=True, eq=False)
class InitialVariances:
    """Diagonal initial variances (scalar or 3 values each, all > 0). Defaults: the reference's generic prior."""

    position_m2: object = 1.0
    velocity_m2_s2: object = 1.0
    attitude_rad2: object = 0.25
    gyroscope_bias_rad2_s2: object = 1e-4
    accelerometer_bias_m2_s4: object = 1e-2

    def __post_init__(self):
        for f in fields(self):
            _set(self, f.name, _variances(f"initial_variances.{f.name}", getattr(self, f.name), f.name.rsplit("_", 1)[-1]))

    def diagonal(self) -> np.ndarray:
        """The 15 variances in tangent order."""
        return np.concatenate([getattr(self, f.name) for f in fields(self)])

    def matrix(self) -> np.ndarray:
        """``diag(...)`` (15x15): the covariance an initialisation sets."""
        return np.diag(self.diagonal())


@dataclass(frozen=True, eq=False)
class VarianceLimits:
    """Upper bounds of the covariance diagonal (ESKF ``limitCovariance``); defaults of ESKF.Estimator."""

    position_m2: object = 1e4
    velocity_m2_s2: object = 4e2
    attitude_rad2: object = 10.0
    gyroscope_bias_rad2_s2: object = 1e-2
    accelerometer_bias_m2_s4: object = 1.0

    def __post_init__(self):
        for f in fields(self):
            _set(self, f.name, _variances(f"variance_limits.{f.name}", getattr(self, f.name), f.name.rsplit("_", 1)[-1]))

    def diagonal(self) -> np.ndarray:
        return np.concatenate([getattr(self, f.name) for f in fields(self)])


@dataclass(frozen=True, eq=False)
class TerrainPlane:
    """The ground plane ``n . p = d`` the optical-flow range is measured to (``n`` unit, ENU; ``d`` in m)."""

    normal_world: object = (0.0, 0.0, 1.0)
    offset_m: float = 0.0

    def __post_init__(self):
        n = _vector("terrain_plane.normal_world", self.normal_world, 3)
        if abs(float(n @ n) - 1.0) >= 1e-9:
            raise ValueError(f"terrain_plane.normal_world must be a unit vector (|n.n - 1| < 1e-9), got {n.tolist()}")
        _set(self, "normal_world", n)
        _set(self, "offset_m", checks.real("terrain_plane.offset_m", self.offset_m, "m"))


@dataclass(frozen=True, eq=False)
class RecoveryLadder:
    """Parameters of the ESKF recovery ladder (estimation.md §5.13); all > 0, divergent window > inflate window."""

    covariance_inflate_window_s: float = 1.0
    covariance_inflate_time_constant_s: float = 0.5
    aiding_divergent_window_s: float = 5.0
    aiding_stale_timeout_s: float = 0.5

    def __post_init__(self):
        for f in fields(self):
            _set(self, f.name, checks.positive(f"recovery.{f.name}", getattr(self, f.name), "s"))
        if not self.aiding_divergent_window_s > self.covariance_inflate_window_s:
            raise ValueError(
                "recovery.aiding_divergent_window_s must be > recovery.covariance_inflate_window_s, got "
                f"{self.aiding_divergent_window_s} <= {self.covariance_inflate_window_s}"
            )


@dataclass(frozen=True, eq=False)
class MeasurementNoise:
    """Optional measurement-noise overrides; ``None`` (the default) uses the covariance each sample carries.

    A set value replaces the sample's covariance for every sample of that kind
    (scalar x I, diagonal or matrix; symmetric positive definite).
    """

    gps_position_m2: object = None
    gps_velocity_m2_s2: object = None
    mocap_position_m2: object = None
    mocap_attitude_rad2: object = None
    optical_flow_velocity_m2_s2: object = None
    """2x2 (or a scalar, or 2 variances)."""
    optical_flow_range_m2: object = None
    """A scalar variance."""

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if v is None:
                continue
            name = f"measurement_noise.{f.name}"
            if f.name == "optical_flow_range_m2":
                _set(self, f.name, checks.positive(name, v, "m^2"))
            else:
                _set(self, f.name, _covariance3(name, v, 2 if f.name.startswith("optical_flow") else 3))


@dataclass(frozen=True, eq=False)
class EstimatorConfig:
    """Everything an aided strapdown navigator is told: identical for the ESKF and the UKF.

    ``sample_period_s`` is the estimator tick (the prediction step ``dt``; sensor
    timestamps never set ``dt``). The initial state seeds an initialisation; the
    ESKF may take its position and attitude seed from a valid mocap or GPS sample
    instead (estimation.md §5.13 step 5), the UKF always uses these values.
    ``innovation_gate`` is per degree of freedom (a correction of ``m`` rows is
    gated at ``NIS <= gate m``; ``<= 0`` disables the gate).
    """

    sample_period_s: float = 0.001
    gravity_world_m_s2: object = (0.0, 0.0, -9.81)
    initial_position_world_m: object = (0.0, 0.0, 0.0)
    initial_velocity_world_m_s: object = (0.0, 0.0, 0.0)
    initial_attitude: object = (1.0, 0.0, 0.0, 0.0)
    initial_gyroscope_bias_body_rad_s: object = (0.0, 0.0, 0.0)
    initial_accelerometer_bias_body_m_s2: object = (0.0, 0.0, 0.0)
    initial_variances: InitialVariances = field(default_factory=InitialVariances)
    process_noise: ProcessNoise = field(default_factory=ProcessNoise)
    measurement_noise: MeasurementNoise = field(default_factory=MeasurementNoise)
    terrain_plane: TerrainPlane = field(default_factory=TerrainPlane)
    innovation_gate: float = 6.0
    variance_limits: VarianceLimits = field(default_factory=VarianceLimits)
    recovery: RecoveryLadder = field(default_factory=RecoveryLadder)

    def __post_init__(self):
        _set(self, "sample_period_s", checks.positive("sample_period_s", self.sample_period_s, "s"))
        for name in ("gravity_world_m_s2", "initial_position_world_m", "initial_velocity_world_m_s",
                     "initial_gyroscope_bias_body_rad_s", "initial_accelerometer_bias_body_m_s2"):
            _set(self, name, _vector(name, getattr(self, name), 3))
        q = _vector("initial_attitude", self.initial_attitude, 4)
        if not float(np.linalg.norm(q)) >= MINIMUM_SEED_QUATERNION_NORM:
            raise ValueError(f"initial_attitude must be a quaternion of norm >= {MINIMUM_SEED_QUATERNION_NORM}, got {q.tolist()}")
        _set(self, "initial_attitude", checks.readonly(quaternion.normalize(q)))
        _set(self, "innovation_gate", checks.real("innovation_gate", self.innovation_gate))
        for name, kind in (("initial_variances", InitialVariances), ("process_noise", ProcessNoise),
                           ("measurement_noise", MeasurementNoise), ("terrain_plane", TerrainPlane),
                           ("variance_limits", VarianceLimits), ("recovery", RecoveryLadder)):
            if not isinstance(getattr(self, name), kind):
                raise ValueError(f"{name} must be a {kind.__name__}, got {getattr(self, name)!r}")

    def initial_nominal(self) -> np.ndarray:
        """The 16-entry nominal state of the parameters."""
        return nominal_vector(self.initial_position_world_m, self.initial_velocity_world_m_s, self.initial_attitude,
                              self.initial_gyroscope_bias_body_rad_s, self.initial_accelerometer_bias_body_m_s2)


# --- sensor records --------------------------------------------------------------------------


def _field_array(record, name: str, shape: tuple) -> np.ndarray:
    v = getattr(record, name)
    try:
        a = np.array(v, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{type(record).__name__}.{name} must be real numbers, got {v!r}") from None
    size = math.prod(shape)
    if a.shape != shape and a.shape != (size,):
        raise ValueError(f"{type(record).__name__}.{name} must have shape {shape} ({size} entries), got shape {a.shape}")
    a = a.reshape(shape)
    a.setflags(write=False)
    _set(record, name, a)
    return a


def _field_scalar(record, name: str) -> float:
    v = getattr(record, name)
    if np.ndim(v) != 0 and np.size(v) != 1:
        raise ValueError(f"{type(record).__name__}.{name} must be a scalar, got shape {np.shape(v)}")
    try:
        x = float(np.asarray(v, dtype=float).reshape(-1)[0])
    except (TypeError, ValueError):
        raise ValueError(f"{type(record).__name__}.{name} must be a real number, got {v!r}") from None
    _set(record, name, x)
    return x


def _flags(record, *names):
    for n in names:
        _set(record, n, bool(getattr(record, n)))


def _finite(*arrays) -> bool:
    for a in arrays:
        if not bool(np.all(np.abs(a) < FINITE_LIMIT)):
            return False
    return True


def _zeros(n):
    return lambda: np.zeros(n)


@dataclass(frozen=True, slots=True)
class ImuRecord:
    """One IMU sample: body rate (rad/s, FLU) and specific force (m/s^2, FLU; +g on z when level at rest)."""

    timestamp_s: float = 0.0
    valid: bool = False
    fresh: bool = False
    angular_velocity_body: np.ndarray = field(default_factory=_zeros(3))
    specific_force_body: np.ndarray = field(default_factory=_zeros(3))

    def __post_init__(self):
        _field_scalar(self, "timestamp_s")
        _flags(self, "valid", "fresh")
        _field_array(self, "angular_velocity_body", (3,))
        _field_array(self, "specific_force_body", (3,))

    @classmethod
    def from_sample(cls, vector, fresh: bool) -> ImuRecord:
        """From a packed :data:`systems.avionics.IMU_SAMPLE`."""
        u = avionics.IMU_SAMPLE.unpack(np.asarray(vector, dtype=float))
        return cls(u.timestamp_s, u.valid > 0.5, fresh, u.angular_velocity_body, u.specific_force_body)

    def is_finite(self) -> bool:
        return abs(self.timestamp_s) < FINITE_LIMIT and _finite(self.angular_velocity_body, self.specific_force_body)


@dataclass(frozen=True, slots=True)
class MocapRecord:
    """One motion-capture pose: ENU position (m), body-to-world quaternion, world position and body attitude covariances."""

    timestamp_s: float = 0.0
    valid: bool = False
    fresh: bool = False
    position_world: np.ndarray = field(default_factory=_zeros(3))
    attitude: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    position_covariance_world: np.ndarray = field(default_factory=lambda: np.eye(3))
    attitude_covariance_body: np.ndarray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self):
        _field_scalar(self, "timestamp_s")
        _flags(self, "valid", "fresh")
        _field_array(self, "position_world", (3,))
        _field_array(self, "attitude", (4,))
        _field_array(self, "position_covariance_world", (3, 3))
        _field_array(self, "attitude_covariance_body", (3, 3))

    @classmethod
    def from_sample(cls, vector, fresh: bool) -> MocapRecord:
        """From a packed :data:`systems.avionics.MOCAP_SAMPLE`."""
        u = avionics.MOCAP_SAMPLE.unpack(np.asarray(vector, dtype=float))
        return cls(u.timestamp_s, u.valid > 0.5, fresh, u.position_world, u.attitude,
                   u.position_covariance_world, u.attitude_covariance_body)

    def seed_usable(self) -> bool:
        """Valid, finite, and with a quaternion long enough to seed an initialisation."""
        return (self.valid and _finite(self.position_world, self.attitude)
                and float(np.linalg.norm(self.attitude)) >= MINIMUM_SEED_QUATERNION_NORM)


@dataclass(frozen=True, slots=True)
class GpsRecord:
    """One GPS fix: ENU position (m) and velocity (m/s) with their world covariances and validity flags."""

    timestamp_s: float = 0.0
    valid: bool = False
    fresh: bool = False
    position_valid: bool = False
    velocity_valid: bool = False
    position_world: np.ndarray = field(default_factory=_zeros(3))
    velocity_world: np.ndarray = field(default_factory=_zeros(3))
    position_covariance_world: np.ndarray = field(default_factory=lambda: np.eye(3))
    velocity_covariance_world: np.ndarray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self):
        _field_scalar(self, "timestamp_s")
        _flags(self, "valid", "fresh", "position_valid", "velocity_valid")
        _field_array(self, "position_world", (3,))
        _field_array(self, "velocity_world", (3,))
        _field_array(self, "position_covariance_world", (3, 3))
        _field_array(self, "velocity_covariance_world", (3, 3))

    @classmethod
    def from_sample(cls, vector, fresh: bool) -> GpsRecord:
        """From a packed :data:`systems.avionics.GPS_SAMPLE` (the geodetic fix is informational and not read)."""
        u = avionics.GPS_SAMPLE.unpack(np.asarray(vector, dtype=float))
        return cls(u.timestamp_s, u.valid > 0.5, fresh, u.position_valid > 0.5, u.velocity_valid > 0.5,
                   u.position_world, u.velocity_world, u.position_covariance_world, u.velocity_covariance_world)


@dataclass(frozen=True, slots=True)
class OpticalFlowRecord:
    """One optical-flow sample (seed era): compensated planar body velocity (forward, left; m/s) and slant range (m)."""

    timestamp_s: float = 0.0
    valid: bool = False
    fresh: bool = False
    velocity_body: np.ndarray = field(default_factory=_zeros(2))
    velocity_covariance_body: np.ndarray = field(default_factory=lambda: np.eye(2))
    ground_distance_m: float = 0.0
    ground_distance_variance_m2: float = 1.0
    integration_time_s: float = 0.0
    quality: float = 0.0

    def __post_init__(self):
        _field_scalar(self, "timestamp_s")
        _flags(self, "valid", "fresh")
        _field_array(self, "velocity_body", (2,))
        _field_array(self, "velocity_covariance_body", (2, 2))
        for name in ("ground_distance_m", "ground_distance_variance_m2", "integration_time_s", "quality"):
            _field_scalar(self, name)

    @classmethod
    def from_sample(cls, vector, fresh: bool) -> OpticalFlowRecord:
        """From a packed :data:`systems.avionics.OPTICAL_FLOW_SAMPLE` (the raw flow rate is informational)."""
        u = avionics.OPTICAL_FLOW_SAMPLE.unpack(np.asarray(vector, dtype=float))
        return cls(u.timestamp_s, u.valid > 0.5, fresh, u.velocity_body, u.velocity_covariance_body,
                   u.ground_distance_m, u.ground_distance_variance_m2, u.integration_time_s, u.quality)


NO_IMU = ImuRecord()
NO_MOCAP = MocapRecord()
NO_GPS = GpsRecord()
NO_FLOW = OpticalFlowRecord()
"""Invalid records: what a source that has never delivered presents."""


# --- nominal state and manifold primitives ------------------------------------------------------


def nominal_vector(position_world, velocity_world, attitude, gyroscope_bias_body=(0.0, 0.0, 0.0),
                   accelerometer_bias_body=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The 16-entry nominal state ``[p, v, q, b_g, b_a]`` (``q`` normalised)."""
    x = np.empty(NOMINAL_LENGTH)
    x[POSITION] = np.asarray(position_world, dtype=float).reshape(3)
    x[VELOCITY] = np.asarray(velocity_world, dtype=float).reshape(3)
    x[ATTITUDE] = quaternion.normalize(np.asarray(attitude, dtype=float).reshape(4))
    x[GYRO_BIAS] = np.asarray(gyroscope_bias_body, dtype=float).reshape(3)
    x[ACCEL_BIAS] = np.asarray(accelerometer_bias_body, dtype=float).reshape(3)
    return x


def nominal_finite(nominal) -> bool:
    """``nominalStateFinite``: every entry of p, v, q below 1e30 in magnitude."""
    return bool(np.all(np.abs(nominal[:10]) < FINITE_LIMIT))


def inject(nominal, delta) -> np.ndarray:
    """``X_hat Exp(delta[0:9])`` on SE_2(3) (q renormalised) and additive biases (``inject``/``injectVector``)."""
    x = np.asarray(nominal, dtype=float)
    d = np.asarray(delta, dtype=float)
    q = x[ATTITUDE]
    phi = d[ERR_ATTITUDE]
    R = quaternion.to_matrix(q)
    J = so3.left_jacobian(phi)
    out = x.copy()
    out[POSITION] += R @ (J @ d[ERR_POSITION])
    out[VELOCITY] += R @ (J @ d[ERR_VELOCITY])
    out[ATTITUDE] = quaternion.normalize(quaternion.product(q, quaternion.exp(phi)))
    out[GYRO_BIAS] += d[ERR_GYRO_BIAS]
    out[ACCEL_BIAS] += d[ERR_ACCEL_BIAS]
    return out


def local_error(reference, nominal) -> np.ndarray:
    """``[Log(X_ref^-1 X); b_g - b_g,ref; b_a - b_a,ref]`` (15): the tangent that :func:`inject` maps ``reference`` to ``nominal``."""
    r = np.asarray(reference, dtype=float)
    x = np.asarray(nominal, dtype=float)
    q_ref = r[ATTITUDE]
    Rt = quaternion.to_matrix(q_ref).T
    phi = quaternion.log(quaternion.product(quaternion.conjugate(q_ref), x[ATTITUDE]))
    J_inv = so3.left_jacobian_inverse(phi)
    e = np.empty(TANGENT_LENGTH)
    e[ERR_POSITION] = J_inv @ (Rt @ (x[POSITION] - r[POSITION]))
    e[ERR_VELOCITY] = J_inv @ (Rt @ (x[VELOCITY] - r[VELOCITY]))
    e[ERR_ATTITUDE] = phi
    e[ERR_GYRO_BIAS] = x[GYRO_BIAS] - r[GYRO_BIAS]
    e[ERR_ACCEL_BIAS] = x[ACCEL_BIAS] - r[ACCEL_BIAS]
    return e


def range_to_plane(position_world, attitude, normal_world=(0.0, 0.0, 1.0), offset_m: float = 0.0) -> float:
    """Slant range from the body origin along the nadir boresight ``R(q) (0, 0, -1)`` to the plane ``n . p = d``.

    ``(d - n . p) / (n . ray)``; no guard: a boresight parallel to the plane divides
    by zero (callers test ``|n . ray| > RANGE_DENOMINATOR_LIMIT``), and a plane behind
    the camera gives a negative range.
    """
    n = np.asarray(normal_world, dtype=float)
    ray = quaternion.to_matrix(np.asarray(attitude, dtype=float)) @ FLOW_BORESIGHT_BODY
    return float((offset_m - n @ np.asarray(position_world, dtype=float)) / (n @ ray))


def covariance_usable(R) -> bool:
    """Measurement covariance admission: every diagonal in (0, 1e30) and every entry below 1e30 in magnitude."""
    d = np.diagonal(R)
    return bool(np.all(d > 0.0) and np.all(d < FINITE_LIMIT) and np.all(np.abs(R) < FINITE_LIMIT))


def residual_finite(r) -> bool:
    return bool(np.all(np.abs(r) < FINITE_LIMIT))


def gate_passes(nis: float, dof: int, gate: float) -> bool:
    """``0 <= NIS < 1e30`` and (``gate <= 0`` or ``NIS <= gate dof``)."""
    return 0.0 <= nis < FINITE_LIMIT and (gate <= 0.0 or nis <= gate * dof)


def innovation_test_ratio(nis: float, dof: int, gate: float) -> float:
    """The innovation test ratio ``NIS / (gate m)`` (<= 1 passes); ``NIS / m`` when the gate is disabled."""
    if dof <= 0:
        return 0.0
    return nis / (gate * dof) if gate > 0.0 else nis / dof



def navigation_estimate(nominal, angular_velocity_measured, specific_force_measured, gravity_world,
                        timestamp_s: float, valid: bool, sequence: int = 0) -> np.ndarray:
    """The packed :data:`systems.avionics.NAVIGATION_ESTIMATE` of a nominal state (estimation.md §5.15).

    ``omega_b = omega_m - b_g``, ``a_w = R (f_m - b_a) + g_w``, position, velocity and
    attitude from the state, ``timestamp`` the IMU sample's. A non-finite state is
    published as the identity at the origin with ``valid = 0`` (never NaN).
    """
    x = np.asarray(nominal, dtype=float)
    w = np.asarray(angular_velocity_measured, dtype=float) - x[GYRO_BIAS]
    f = np.asarray(specific_force_measured, dtype=float) - x[ACCEL_BIAS]
    if not (nominal_finite(x) and _finite(w, f) and float(x[ATTITUDE] @ x[ATTITUDE]) > 1e-12):
        return avionics.navigation_estimate(timestamp_s if abs(timestamp_s) < FINITE_LIMIT else 0.0,
                                            np.zeros(3), np.zeros(3), np.zeros(3), [1.0, 0.0, 0.0, 0.0],
                                            np.zeros(3), valid=False, sequence=sequence)
    R = quaternion.to_matrix(x[ATTITUDE])
    a = R @ f + np.asarray(gravity_world, dtype=float)
    return avionics.navigation_estimate(timestamp_s, x[POSITION], x[VELOCITY], a, x[ATTITUDE], w,
                                        valid=valid, sequence=sequence)


# --- status ------------------------------------------------------------------------------------


def _labels(names):
    return tuple(names)


ESTIMATOR_STATUS = VectorLayout("estimator_status", [
    Field("initialized", 1, "1", "1 once the filter has been initialised"),
    Field("prediction_accepted", 1, "1", "1 when this tick propagated the state with the IMU"),
    Field("mocap_correction_accepted", 1, "1", "1 when this tick fused a mocap pose"),
    Field("gps_position_correction_accepted", 1, "1", "1 when this tick fused a GPS position"),
    Field("gps_velocity_correction_accepted", 1, "1", "1 when this tick fused a GPS velocity"),
    Field("optical_flow_correction_accepted", 1, "1", "1 when this tick fused an optical-flow sample"),
    Field("consecutive_rejected_corrections", 1, "1", "rejections of the anchor source since its last acceptance"),
    Field("rejection_elapsed_s", 1, "s", "time the anchor source has gone without an accepted correction"),
    Field("mocap_consecutive_rejections", 1, "1", "consecutive rejected mocap corrections"),
    Field("gps_consecutive_rejections", 1, "1", "consecutive rejected GPS corrections"),
    Field("optical_flow_consecutive_rejections", 1, "1", "consecutive rejected optical-flow corrections"),
    Field("correction_outcome", 1, "1", "0 none, 1 accepted, 2 non-finite, 3 gate, 4 factorisation, 5 covariance"),
    Field("correction_source", 1, "1", "0 none, 1 mocap, 2 GPS, 3 optical flow"),
    Field("correction_dimension", 1, "1", "rows m of the attempted correction (0 if none)"),
    Field("normalized_innovation_squared", 1, "1", "NIS of the attempted correction (0 if none or not computed)"),
    Field("recovery_stage", 1, "1", "0 nominal, 1 covariance inflated, 2 aiding divergent, 3 misconfigured"),
    Field("imu_payload_held", 1, "1", "1 when the published rates come from the last finite IMU sample"),
    Field("anchor_source", 1, "1", "latched aiding source that anchors the solution (0 none)"),
    Field("accepted_counts", 4, "1", "accepted predictions (imu) and corrections, cumulative", labels=_labels(SENSORS)),
    Field("rejected_counts", 4, "1", "valid samples refused (non-finite IMU, rejected corrections), cumulative",
          labels=_labels(SENSORS)),
    Field("invalid_counts", 4, "1", "fresh samples flagged invalid (never fused), cumulative", labels=_labels(SENSORS)),
    Field("innovation_test_ratios", 3, "1", "last NIS / (gate m) per aiding source (NIS / m without a gate)",
          labels=_labels(AIDING)),
])


NAVIGATION_COVARIANCE_LOCAL = VectorLayout("navigation_covariance_local", [
    Field("covariance", 36, "m^2, m^2/s, m^2/s^2",
          "P[0:6, 0:6]: position and velocity error covariance in the body-local tangent axes (row-major 6x6)"),
])

IMU_BIAS_ESTIMATE = VectorLayout("imu_bias_estimate", [
    Field("gyroscope_bias_body", 3, "rad/s", "estimated gyroscope bias, FLU body frame"),
    Field("accelerometer_bias_body", 3, "m/s^2", "estimated accelerometer bias, FLU body frame"),
])


@dataclass(frozen=True, slots=True)
class EstimatorStatus:
    """What one tick reports (the reference's ``EstimatorStatus`` plus cumulative per-sensor counts)."""

    initialized: bool = False
    prediction_accepted: bool = False
    mocap_correction_accepted: bool = False
    gps_position_correction_accepted: bool = False
    gps_velocity_correction_accepted: bool = False
    optical_flow_correction_accepted: bool = False
    consecutive_rejected_corrections: int = 0
    rejection_elapsed_s: float = 0.0
    mocap_consecutive_rejections: int = 0
    gps_consecutive_rejections: int = 0
    optical_flow_consecutive_rejections: int = 0
    correction_outcome: int = 0
    correction_source: int = 0
    correction_dimension: int = 0
    normalized_innovation_squared: float = 0.0
    recovery_stage: int = 0
    imu_payload_held: bool = False
    anchor_source: int = 0
    accepted_counts: tuple = (0, 0, 0, 0)
    rejected_counts: tuple = (0, 0, 0, 0)
    invalid_counts: tuple = (0, 0, 0, 0)
    innovation_test_ratios: tuple = (0.0, 0.0, 0.0)

    def to_vector(self) -> np.ndarray:
        """The packed :data:`ESTIMATOR_STATUS`."""
        return np.array([float(v) for f in fields(self) for v in np.ravel(getattr(self, f.name))])

    @classmethod
    def from_vector(cls, vector) -> EstimatorStatus:
        u = ESTIMATOR_STATUS.unpack(np.asarray(vector, dtype=float))
        kw = {}
        for f in fields(cls):
            v = getattr(u, f.name)
            if isinstance(v, np.ndarray):
                kw[f.name] = tuple(float(x) if f.name == "innovation_test_ratios" else int(x) for x in v)
            elif f.type in ("bool",):
                kw[f.name] = bool(v > 0.5)
            elif f.type in ("int",):
                kw[f.name] = int(v)
            else:
                kw[f.name] = float(v)
        return cls(**kw)


@dataclass(frozen=True, slots=True)
class CorrectionReport:
    """The result of one correction attempt: source, outcome code, rows, NIS and test ratio."""

    source: int
    outcome: int
    dimension: int = 0
    nis: float = 0.0
    test_ratio: float = 0.0

    @property
    def accepted(self) -> bool:
        return self.outcome == Outcome.ACCEPTED

    @property
    def attempted(self) -> bool:
        return self.outcome != Outcome.NOT_ATTEMPTED


NOT_ATTEMPTED = CorrectionReport(Source.NONE, Outcome.NOT_ATTEMPTED)


# --- persistent state ----------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class EstimatorState:
    """The whole persistent state of a strapdown estimator: an immutable value (treat as opaque).

    ``nominal`` (16) and ``covariance`` (15x15) are read-only arrays; a tick builds a
    new state instead of mutating this one, so a snapshot is the state itself and
    deep copies are free.
    """

    nominal: np.ndarray
    covariance: np.ndarray
    initialized: bool = False
    consecutive: int = 0
    elapsed_s: float = 0.0
    source_consecutive: tuple = (0, 0, 0)
    anchor_source: int = 0
    stale_s: tuple = (FINITE_LIMIT, FINITE_LIMIT, FINITE_LIMIT)
    held_angular_velocity: np.ndarray = None
    held_specific_force: np.ndarray = None
    held_timestamp_s: float = 0.0
    accepted_counts: tuple = (0, 0, 0, 0)
    rejected_counts: tuple = (0, 0, 0, 0)
    invalid_counts: tuple = (0, 0, 0, 0)
    test_ratios: tuple = (0.0, 0.0, 0.0)
    tick_count: int = 0
    status: EstimatorStatus = EstimatorStatus()

    def __deepcopy__(self, memo):
        return self

    def __copy__(self):
        return self


def tally_correction(report, consecutive: list, ratios: list, accepted: list, rejected: list) -> None:
    """Book one attempted correction into the per-source counters (lists, updated in place).

    ``consecutive`` and ``ratios`` are indexed by aiding source - 1 (mocap, GPS, flow);
    ``accepted`` and ``rejected`` by sensor (imu, mocap, GPS, flow).
    """
    i = report.source - 1
    consecutive[i] = 0 if report.accepted else consecutive[i] + 1
    ratios[i] = report.test_ratio
    if report.accepted:
        accepted[report.source] += 1
    else:
        rejected[report.source] += 1


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


# --- the estimator interface -------------------------------------------------------------------


class StrapdownEstimator(ABC):
    """An aided strapdown inertial navigator: the interface the ESKF and the UKF share.

    ``tick(reset, imu, mocap, gps, flow) -> (estimate, status)`` runs one period
    ``config.sample_period_s`` (``step`` is the same without the publication);
    ``predict(imu)`` and ``correct(record)`` are the bare filter operations on
    the current state. The persistent state is one immutable
    :class:`EstimatorState` (``snapshot`` / ``restore``).
    """

    name = "strapdown"

    def __init__(self, config: EstimatorConfig | None = None):
        if config is None:
            config = EstimatorConfig()
        if not isinstance(config, EstimatorConfig):
            raise ValueError(f"config must be an EstimatorConfig, got {config!r}")
        self.config = config
        self.sample_period_s = config.sample_period_s
        self._gravity = config.gravity_world_m_s2
        self._gate = config.innovation_gate
        self._plane = config.terrain_plane
        self._noise = config.measurement_noise
        self._initial_covariance = _readonly(config.initial_variances.matrix())
        self._state = EstimatorState(
            nominal=_readonly(config.initial_nominal()),
            covariance=_readonly(np.zeros((TANGENT_LENGTH, TANGENT_LENGTH))),
            held_angular_velocity=_readonly(np.zeros(3)),
            held_specific_force=_readonly(np.zeros(3)),
        )

    # -- backend contract (estimators.fixed_lag) --

    def snapshot(self) -> EstimatorState:
        """The whole persistent state (an immutable value)."""
        return self._state

    def restore(self, snapshot: EstimatorState) -> None:
        """Reload a state returned by :meth:`snapshot`."""
        if not isinstance(snapshot, EstimatorState):
            raise ValueError(f"snapshot must be an EstimatorState from snapshot(), got {type(snapshot).__name__}")
        self._state = snapshot

    @abstractmethod
    def step(self, reset: bool, imu: ImuRecord, mocap: MocapRecord = NO_MOCAP, gps: GpsRecord = NO_GPS,
             flow: OpticalFlowRecord = NO_FLOW) -> EstimatorStatus:
        """One estimator period without publication; returns the :class:`EstimatorStatus`."""

    def tick(self, reset: bool, imu: ImuRecord, mocap: MocapRecord = NO_MOCAP, gps: GpsRecord = NO_GPS,
             flow: OpticalFlowRecord = NO_FLOW):
        """One estimator period; returns ``(estimate, status)``: the packed NAVIGATION_ESTIMATE and the status."""
        status = self.step(reset, imu, mocap, gps, flow)
        return self.estimate(), status

    # -- the filter operations, implemented by each filter --

    @abstractmethod
    def _predict(self, nominal, covariance, angular_velocity, specific_force, dt):
        """``(nominal, covariance, ok)`` after one held-input prediction."""

    @abstractmethod
    def _correct_mocap(self, nominal, covariance, record: MocapRecord, gate: float):
        """``(nominal, covariance, CorrectionReport)``."""

    @abstractmethod
    def _correct_gps(self, nominal, covariance, record: GpsRecord, gate: float, mode: str):
        """``mode`` in ``joint``, ``position``, ``velocity``."""

    @abstractmethod
    def _correct_flow(self, nominal, covariance, record: OpticalFlowRecord, gate: float):
        """The seed-era 3-row optical-flow correction."""

    # -- bare operations on the current state --

    def initialize(self, position_world=None, attitude=None) -> None:
        """Initialise from the configuration (optionally seeding position and attitude): P = diag(initial variances)."""
        c = self.config
        x = nominal_vector(c.initial_position_world_m if position_world is None else position_world,
                           c.initial_velocity_world_m_s,
                           c.initial_attitude if attitude is None else attitude,
                           c.initial_gyroscope_bias_body_rad_s, c.initial_accelerometer_bias_body_m_s2)
        self._state = _replace(self._state, nominal=_readonly(x), covariance=self._initial_covariance,
                               initialized=True)

    def predict(self, imu: ImuRecord, dt: float | None = None) -> bool:
        """One held-input prediction over ``dt`` (default: the sample period) with this IMU sample; True on success.

        A non-finite sample is refused (False, state unchanged). No ladder, no counters.
        """
        dt = self.sample_period_s if dt is None else checks.positive("dt", dt, "s")
        if not imu.is_finite():
            return False
        s = self._state
        x, P, ok = self._predict(s.nominal, s.covariance, imu.angular_velocity_body, imu.specific_force_body, dt)
        if ok:
            self._state = _replace(s, nominal=_readonly(x), covariance=_readonly(P))
        return ok

    def correct(self, record, gate: float | None = None, mode: str | None = None) -> CorrectionReport:
        """One correction with a mocap, GPS or optical-flow record (its ``valid``/``fresh`` flags are not read).

        ``gate`` defaults to the configured innovation gate; a GPS ``mode`` defaults
        to joint when both parts are valid, else the valid part (UKF: joint only).
        """
        gate = self._gate if gate is None else checks.real("gate", gate)
        s = self._state
        if isinstance(record, MocapRecord):
            x, P, rep = self._correct_mocap(s.nominal, s.covariance, record, gate)
        elif isinstance(record, GpsRecord):
            if mode is None:
                mode = ("joint" if record.position_valid and record.velocity_valid
                        else "position" if record.position_valid else "velocity" if record.velocity_valid else None)
                if mode is None:
                    return NOT_ATTEMPTED
            if mode not in ("joint", "position", "velocity"):
                raise ValueError(f"mode must be 'joint', 'position' or 'velocity', got {mode!r}")
            x, P, rep = self._correct_gps(s.nominal, s.covariance, record, gate, mode)
        elif isinstance(record, OpticalFlowRecord):
            x, P, rep = self._correct_flow(s.nominal, s.covariance, record, gate)
        else:
            raise ValueError(f"record must be a MocapRecord, GpsRecord or OpticalFlowRecord, got {type(record).__name__}")
        if rep.accepted:
            self._state = _replace(s, nominal=_readonly(x), covariance=_readonly(P))
        return rep

    # -- outputs --

    @property
    def initialized(self) -> bool:
        return self._state.initialized

    @property
    def status(self) -> EstimatorStatus:
        """The status of the last tick."""
        return self._state.status

    def estimate(self) -> np.ndarray:
        """The packed NAVIGATION_ESTIMATE of the current state (with the held IMU payload)."""
        s = self._state
        return navigation_estimate(s.nominal, s.held_angular_velocity, s.held_specific_force, self._gravity,
                                   s.held_timestamp_s, s.initialized and nominal_finite(s.nominal), s.tick_count)

    def navigation_covariance_local(self) -> np.ndarray:
        """``P[0:6, 0:6]``: position and velocity error covariance in the body-local tangent axes."""
        return np.array(self._state.covariance[:6, :6])

    def gyroscope_bias(self) -> np.ndarray:
        return np.array(self._state.nominal[GYRO_BIAS])

    def accelerometer_bias(self) -> np.ndarray:
        return np.array(self._state.nominal[ACCEL_BIAS])

    @property
    def nominal_state(self) -> np.ndarray:
        """A copy of the 16-entry nominal state (for tests and verification)."""
        return np.array(self._state.nominal)

    @property
    def covariance(self) -> np.ndarray:
        """A copy of the 15x15 error covariance (for tests and verification)."""
        return np.array(self._state.covariance)

    # -- shared tick helpers --

    def _measurement_covariances_gps(self, record: GpsRecord):
        n = self._noise
        Sp = record.position_covariance_world if n.gps_position_m2 is None else n.gps_position_m2
        Sv = record.velocity_covariance_world if n.gps_velocity_m2_s2 is None else n.gps_velocity_m2_s2
        return Sp, Sv

    def _measurement_covariances_mocap(self, record: MocapRecord):
        n = self._noise
        Sp = record.position_covariance_world if n.mocap_position_m2 is None else n.mocap_position_m2
        Sa = record.attitude_covariance_body if n.mocap_attitude_rad2 is None else n.mocap_attitude_rad2
        return Sp, Sa

    def _measurement_covariances_flow(self, record: OpticalFlowRecord):
        n = self._noise
        Sv = record.velocity_covariance_body if n.optical_flow_velocity_m2_s2 is None else n.optical_flow_velocity_m2_s2
        sr = record.ground_distance_variance_m2 if n.optical_flow_range_m2 is None else n.optical_flow_range_m2
        return Sv, sr

    def _commit(self, state: EstimatorState) -> EstimatorStatus:
        self._state = state
        return state.status


def _replace(state: EstimatorState, **changes) -> EstimatorState:
    kw = {f.name: getattr(state, f.name) for f in fields(state)}
    kw.update(changes)
    return EstimatorState(**kw)


def admit_imu(state: EstimatorState, imu: ImuRecord):
    """Step 1 of a tick for the IMU: ``(imu_finite, imu_usable, held_w, held_f, held_t)``."""
    finite = imu.valid and imu.is_finite()
    if finite:
        return True, imu.fresh, imu.angular_velocity_body, imu.specific_force_body, imu.timestamp_s
    return False, False, state.held_angular_velocity, state.held_specific_force, state.held_timestamp_s


def count_samples(state: EstimatorState, imu, mocap, gps, flow, imu_finite: bool):
    """Cumulative counts of fresh invalid samples, and of valid non-finite IMU samples (returned as (invalid, rejected))."""
    invalid = list(state.invalid_counts)
    rejected = list(state.rejected_counts)
    for i, rec in enumerate((imu, mocap, gps, flow)):
        if rec.fresh and not rec.valid:
            invalid[i] += 1
    if imu.valid and imu.fresh and not imu_finite:
        rejected[0] += 1
    return invalid, rejected
