"""The configuration of an aided strapdown navigator: identical for the ESKF and the UKF.

:class:`EstimatorConfig` holds the initialisation prior (:class:`InitialVariances`),
the process noise (:class:`ProcessNoise`), optional measurement-noise overrides
(:class:`MeasurementNoise`), the terrain-plane assumption of the optical-flow
range (:class:`TerrainPlane`), the innovation gate, the variance limits
(:class:`VarianceLimits`), the recovery ladder (:class:`RecoveryLadder`), the
persistent-rejection reset (:class:`ResetPolicy`) and the stationary (landed) mode
(:class:`StationaryDetection`) (estimation.md §1-§4). Every record checks its values on construction
(ValueError naming the field); process-noise spectral densities must be positive
definite, like every covariance of the configuration.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from geometry import checks, quaternion
from systems.rigid_body import STANDARD_GRAVITY_M_S2

from .error_state import MINIMUM_SEED_QUATERNION_NORM, PROCESS_NOISE_LENGTH, nominal_vector

_set = checks.store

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
    return checks.readonly(checks.vector(name, value, n))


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


class _TangentVariances:
    """Five diagonal variance blocks in tangent order (each a scalar or 3 values, all > 0), checked on construction."""

    _owner = ""

    def __post_init__(self):
        for f in fields(self):
            _set(self, f.name, _variances(f"{self._owner}.{f.name}", getattr(self, f.name), f.name.rsplit("_", 1)[-1]))

    def diagonal(self) -> np.ndarray:
        """The 15 variances in tangent order."""
        return np.concatenate([getattr(self, f.name) for f in fields(self)])


@dataclass(frozen=True, eq=False)
class InitialVariances(_TangentVariances):
    """Diagonal initial variances (scalar or 3 values each, all > 0). Defaults: the reference's generic prior."""

    _owner = "initial_variances"

    position_m2: object = 1.0
    velocity_m2_s2: object = 1.0
    attitude_rad2: object = 0.25
    gyroscope_bias_rad2_s2: object = 1e-4
    accelerometer_bias_m2_s4: object = 1e-2

    def matrix(self) -> np.ndarray:
        """``diag(...)`` (15x15): the covariance an initialisation sets."""
        return np.diag(self.diagonal())


@dataclass(frozen=True, eq=False)
class VarianceLimits(_TangentVariances):
    """Upper bounds of the covariance diagonal (ESKF ``limitCovariance``); defaults of ESKF.Estimator."""

    _owner = "variance_limits"

    position_m2: object = 1e4
    velocity_m2_s2: object = 4e2
    attitude_rad2: object = 10.0
    gyroscope_bias_rad2_s2: object = 1e-2
    accelerometer_bias_m2_s4: object = 1.0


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
class ResetPolicy:
    """When a filter stops believing its aiding sensor and starts over from it (both filters).

    A *gate rejection* is a correction of a finite, valid sample with a usable covariance that the
    innovation gate refused (NaN samples and unusable covariances are bad data, not evidence that the
    estimate diverged, and never count). After ``rejections`` consecutive gate rejections of one aiding
    source (0: no count limit), or when its gate rejections have run for ``rejection_time_s`` of IMU time
    without one acceptance, the filter *resets* to that sensor: the components the sensor measures
    (GPS: position and velocity; mocap: position; optical flow: the planar body velocity) are set to the
    sample, lose their correlations and take the sample's covariance times ``variance_scale`` (>= 1: the
    measurement's covariance is already far above the converged one). A reset is counted per source and
    reported on its tick.
    Position and velocity keep separate runs: a fix whose joint correction the gate refuses but whose
    velocity part alone passes extends the position run and ends the velocity run. A position that stays
    refused while its velocity is consistent is most likely the sensor's fault (a multipath jump), so the
    filter waits ``rejection_time_s`` before believing it; a refused *velocity* (GPS velocity, optical flow)
    means the filter's own velocity went wrong (an IMU glitch, a landing impact between two IMU samples), so
    after ``velocity_rejection_time_s`` it resets position and velocity to the sample.
    """

    rejections: int = 0
    rejection_time_s: float = 5.0
    velocity_rejection_time_s: float = 0.5
    variance_scale: float = 1.0

    def __post_init__(self):
        r = self.rejections
        if isinstance(r, bool) or not isinstance(r, (int, np.integer)) or r < 0:
            raise ValueError(f"reset.rejections must be an integer >= 0 (0: no count limit), got {r!r}")
        _set(self, "rejections", int(r))
        _set(self, "rejection_time_s", checks.positive("reset.rejection_time_s", self.rejection_time_s, "s"))
        _set(self, "velocity_rejection_time_s", checks.positive("reset.velocity_rejection_time_s",
                                                                self.velocity_rejection_time_s, "s"))
        scale = checks.real("reset.variance_scale", self.variance_scale)
        if scale < 1.0:
            raise ValueError(f"reset.variance_scale must be >= 1, got {scale}")
        _set(self, "variance_scale", scale)


@dataclass(frozen=True, eq=False)
class StationaryDetection:
    """The stationary (landed) mode: the estimate held while the vehicle rests on the terrain (both filters).

    *Stationary*: over the last ``window_s`` of IMU samples, every gyroscope axis has a mean rate (bias
    removed) within ``gyroscope_limit_rad_s`` and every accelerometer axis a sample standard deviation of
    at most ``accelerometer_std_factor`` times its white-noise sigma ``sqrt(Q_a / dt)`` (the process noise
    the filter is told): no motion beyond the sensor's noise. *Landed*: stationary with the estimated body
    origin at most ``maximum_height_m`` above the terrain plane (or below it), the estimated velocity
    averaged over the window at most ``maximum_speed_m_s`` (a slow final descent is uniform motion too).
    Landed ends on a push off the ground (the world specific force rising above its landed value by 4 sigma
    in the newest sample or 3 sigma of the mean of the last five), a horizontal shove (the same) or a
    rotation; a *drop* of the specific force cannot be a motion into the ground and does not end it (an
    accelerometer fault).

    While landed *and* something is wrong (an aiding source in a run of gate rejections, no aiding sample
    fused for ``recovery.aiding_stale_timeout_s``, or the specific force fallen 4 sigma below its landed value:
    a resting vehicle cannot accelerate into the ground), a prediction keeps the position (the vehicle rests:
    the IMU moves only the attitude) and the velocity is set to zero, so the vertical estimate is held on the
    ground however the IMU behaves, while the aiding sensor still corrects it. While the aiding is accepted
    the mode only watches: a healthy run is unchanged. The hold is no measurement: the covariance is the
    prediction's (it grows; a zero-velocity *update* would teach the filter a tilt and an accelerometer bias
    from the first ticks of every lift-off). An IMU cannot tell rest from uniform motion, hence the height
    and speed conditions on entry.
    """

    enabled: bool = True
    window_s: float = 0.5
    maximum_height_m: float = 0.3
    accelerometer_std_factor: float = 2.0
    gyroscope_limit_rad_s: float = 0.05
    maximum_speed_m_s: float = 0.05

    def __post_init__(self):
        if not isinstance(self.enabled, (bool, np.bool_)):
            raise ValueError(f"stationary.enabled must be a bool, got {self.enabled!r}")
        _set(self, "enabled", bool(self.enabled))
        for name, unit in (("window_s", "s"), ("accelerometer_std_factor", ""), ("gyroscope_limit_rad_s", "rad/s"),
                           ("maximum_speed_m_s", "m/s")):
            _set(self, name, checks.positive(f"stationary.{name}", getattr(self, name), unit))
        _set(self, "maximum_height_m", checks.real("stationary.maximum_height_m", self.maximum_height_m, "m"))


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

    ``sample_period_s`` is the nominal IMU period: the prediction step of the first
    sample after an initialisation; afterwards each prediction spans the interval
    between the IMU samples' timestamps (an interval within 1 ppm of the period is
    the period; a longer one is integrated in steps of at most the period). The
    initial state seeds an initialisation; both filters take the position (and
    GPS velocity, mocap attitude) seed from a usable aiding sample presented on the
    initialisation tick instead (estimation.md §5.13 step 5); with
    ``initialize_on_first_fix`` a filter stays uninitialised until the first usable
    position fix arrives and starts from it. ``innovation_gate`` is per degree of
    freedom (a correction of ``m`` rows is gated at ``NIS <= gate m``; ``<= 0``
    disables the gate). Gravity defaults to the project's standard
    (:data:`systems.rigid_body.STANDARD_GRAVITY_M_S2`).
    """

    sample_period_s: float = 0.001
    gravity_world_m_s2: object = (0.0, 0.0, -STANDARD_GRAVITY_M_S2)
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
    reset: ResetPolicy = field(default_factory=ResetPolicy)
    stationary: StationaryDetection = field(default_factory=StationaryDetection)
    initialize_on_first_fix: bool = False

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
                           ("variance_limits", VarianceLimits), ("recovery", RecoveryLadder),
                           ("reset", ResetPolicy), ("stationary", StationaryDetection)):
            if not isinstance(getattr(self, name), kind):
                raise ValueError(f"{name} must be a {kind.__name__}, got {getattr(self, name)!r}")
        if not isinstance(self.initialize_on_first_fix, (bool, np.bool_)):
            raise ValueError(f"initialize_on_first_fix must be a bool, got {self.initialize_on_first_fix!r}")
        _set(self, "initialize_on_first_fix", bool(self.initialize_on_first_fix))

    def initial_nominal(self) -> np.ndarray:
        """The 16-entry nominal state of the parameters."""
        return nominal_vector(self.initial_position_world_m, self.initial_velocity_world_m_s, self.initial_attitude,
                              self.initial_gyroscope_bias_body_rad_s, self.initial_accelerometer_bias_body_m_s2)
