"""Sampled sensors with deterministic noise: IMU, GPS, motion capture, optical flow, and the truth navigation record.

::

                         ┌─────────────────────┐
    truth ──────────────▶│ ImuSensor           │──▶ imu_sample
    specific_force_body ▶│                     │
                         └─────────────────────┘
    truth ──────────────▶ GpsSensor ──▶ gps_sample         (also MocapSensor ──▶ mocap_sample,
                                                            OpticalFlowSensor ──▶ optical_flow_sample)
    truth, specific_force_body ──▶ TruthNavigation ──▶ navigation_estimate

Inputs: ``truth`` is the plant's 13-entry rigid-body state
(:data:`systems.rigid_body.STATE`: ``p_world`` m ENU, ``v_body`` m/s FLU, ``q`` body
to world, ``omega_body`` rad/s FLU), ``specific_force_body`` the plant's
non-gravity force over mass (m/s^2, FLU; ``+g`` on z at rest). Outputs are the
:mod:`systems.avionics` records. Each sensor holds its last sample as discrete
state and outputs it directly (a state output port: no Python callback, and no
algebraic loop can form); a periodic discrete update at the sensor's own period,
first at t = 0, takes sample ``k`` (``k = 0, 1, ...``) at capture time ``t_k``.
Drake computes simultaneous updates from the pre-event context, so a consumer
ticking at ``t_k`` sees sample ``k - 1`` (architecture.md §7). Sensors are float
systems (Python events); a diagram with them has discrete state, so linearise the
plant alone.

Every sample carries ``timestamp_s = t_k`` (capture time), ``valid`` and
``sequence``: the initial (pre-sample) record has ``valid = 0``, ``sequence = 0``;
each taken sample advances ``sequence`` by one, so after sample ``k`` it is ``k + 1``.

Measurement models (pure: :class:`ImuModel`, :class:`GpsModel`,
:class:`MocapModel`, :class:`OpticalFlowModel`, callable without Drake):

* IMU (README era, rdd2.md §7.2): ``omega_m = omega + b_g + n_g``, ``f_m = f + b_a +
  n_a`` in FLU. White noise per sample ``n ~ N(0, Q / dt)`` from the continuous
  spectral densities ``Q_g`` (rad^2/s), ``Q_a`` (m^2/s^3) with ``dt`` the IMU
  period; bias random walks ``b_{k+1} = b_k + w_k``, ``w_k ~ N(0, Q_b dt)`` from
  ``Q_bg`` (rad^2/s^3), ``Q_ba`` (m^2/s^5), starting at the configured initial
  bias. Sample ``k`` carries ``b_k`` (the bias before the step: the reference's
  ``pre(bias)``). ``dt`` should be the estimator's IMU period, so the noise matches
  the ``Q`` the estimator is given.
* GPS: ``p_m = p + n_p``, ``v_m = R(q) v_b + n_v`` (ENU) with the declared
  covariances; ``geodetic`` (lat deg, lon deg, alt m, WGS-84) is that of ``p_m``
  (:class:`LocalGeodetic`, which equals ``origin.to_geodetic(p_m)`` to 1e-13 deg
  at a quarter of the cost), so the record's geodetic and ENU positions agree
  through the :class:`~geometry.geodesy.GeodeticOrigin` (``origin.to_enu`` of the
  geodetic is ``p_m`` to 1e-8 m; the reference reported the truth's geodetic, as
  information only).
  ``position_valid = velocity_valid = valid``.
* Motion capture: ``p_m = p + n_p``; ``q_m = q ⊗ Exp(n_att)`` (right, body-frame
  small-angle noise of the declared body covariance, which is what the filters'
  residual ``Log(q_hat^-1 ⊗ q_m)`` sees), normalised, sign ``w >= 0``.
* Optical flow (:mod:`systems.optical_flow`, against the plane ``n . p = d``): raw
  line-of-sight rate (noiseless, informational, as in the reference), compensated
  planar body velocity ``+ n_v`` (declared 2x2 covariance), slant range along the
  boresight ``+ n_rho`` (declared variance), integration time = the period,
  quality 1. ``valid = quality = 0`` and zero measurements when the plane is not
  visible.

Noise (:mod:`systems.noise`): each deviate is a pure function of (seed, channel,
sample index ``k``), scaled by ``L`` with ``L L^T`` the exact declared covariance
(:func:`systems.noise.covariance_factor`; the diagonal's square roots for a
diagonal matrix). The covariances in the records are the declared ones, so the
estimator is told exactly what was applied. ``enable_sensor_noise=False`` makes
every noise term zero and holds the biases at their initial values (the noiseless
diagnostic run); the records still carry the declared covariances.

Channel map (:class:`ChannelMap`, :data:`CHANNELS`): the README-era reference map
(rdd2.md §7.4) with its collision removed. GPS position 1-3, GPS velocity 4-6,
flow velocity 7-8, gyro 9-11, accelerometer 12-14, gyro-bias walk 15-17,
accelerometer-bias walk 18-20, **flow ground distance 21** (the reference used 20,
the accelerometer-bias z channel, so in its flow mission both sequences were
identical), motion-capture position 35-37 and attitude 38-40 (the latest
reference reused the flow-gyro channels 22-24 for motion capture; the attitude
noise is new). 22-34 stay free for the latest era's flow gyro (22-24),
magnetometer (25-27), barometer (28) and 800 Hz bias driving (29-34). The map
refuses any shared channel.

Faults (:class:`Fault`, applied inside the sensor update; active while ``start_s <=
t_k < end_s``, edges within :data:`FAULT_TIME_TOLERANCE_S`):

* ``dropout``: the sample is taken (``sequence`` advances, timestamp updates) but
  ``valid = 0`` (GPS: ``position_valid = velocity_valid = 0`` too).
* ``freeze``: the record is held unchanged (``sequence`` and ``timestamp_s`` do not
  advance); the sample index, the noise and the bias walk go on.
* ``bias_step``: ``value`` is added to the measurement, one entry per component of
  :attr:`measurement_names <ImuModel.measurement_names>` (a scalar broadcasts): IMU
  (gyro xyz rad/s, accelerometer xyz m/s^2), GPS (position xyz m, velocity xyz
  m/s), motion capture (position xyz m, attitude rotation vector xyz rad, body),
  optical flow (velocity forward, left m/s, ground distance m).
* ``nan``: the measurement fields are NaN; ``valid`` is unchanged (the consumer's
  finiteness check must reject them).

Performance: the update callbacks are scalar Python on ``tolist()`` values, with
the noise factors and the record's constant tail (covariances) cached;
``bench/sensors.py`` reports microseconds per update (about 15 us for the IMU
model, 30 us for its whole Drake update, of which 11 us are its 12 deviates).
Each sensor event also ends an integrator step of the plant, which costs as much
again: the RDD2 hover with all four sensors runs at about half the bare plant's
real-time factor.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass, field, fields

import numpy as np
from pydrake.systems.framework import LeafSystem

from geometry import checks
from geometry.geodesy import WGS84_A, WGS84_E2, GeodeticOrigin

from . import noise, optical_flow
from .avionics import GPS_SAMPLE, IMU_SAMPLE, MOCAP_SAMPLE, NAVIGATION_ESTIMATE, OPTICAL_FLOW_SAMPLE
from .avionics import SEQUENCE_INDEX, navigation_estimate
from .layouts import VectorLayout
from .rigid_body import SPECIFIC_FORCE, STANDARD_GRAVITY_M_S2, STATE

SENSOR_NAMES = ("imu", "gps", "mocap", "optical_flow")
FAULT_KINDS = ("dropout", "freeze", "bias_step", "nan")
FAULT_TIME_TOLERANCE_S = 1e-9
"""A tick within this of a fault window's edge counts as on the edge (tick times carry rounding)."""
RDD2_SEED = 20260818
"""The reference missions' noise seed (rdd2.md §7.1)."""
MISSION_ORIGIN = GeodeticOrigin(40.4237, -86.9212, 180.0)
"""The RDD2 missions' geodetic origin (rdd2.md §7.1)."""



# --- parameter records ----------------------------------------------------------------------


def _matrix(owner: str, name: str, value, n: int, unit: str) -> tuple:
    return tuple(map(tuple, noise.covariance(f"{owner}.{name}", value, n, unit).tolist()))


def _vector(owner: str, name: str, value, n: int) -> tuple:
    a = checks.finite_array(f"{owner}.{name}", value)
    if a.shape != (n,):
        raise ValueError(f"{owner}.{name} must have {n} entries, got shape {a.shape}: {a.tolist()}")
    return tuple(a.tolist())


def _set(obj, name, value):
    object.__setattr__(obj, name, value)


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
    """GPS period, covariances (ENU; scalar, 3 diagonal entries or 3x3 PSD) and geodetic origin (RDD2 defaults)."""

    period_s: float = 0.02
    """Sample period (s), > 0 (README era 0.02 s; latest 0.1 s)."""
    position_covariance_m2: tuple = 0.25
    """Position noise covariance (m^2, ENU): 0.25 I, sigma 0.5 m per axis."""
    velocity_covariance_m2_s2: tuple = 0.01
    """Velocity noise covariance (m^2/s^2, ENU): 0.01 I, sigma 0.1 m/s."""
    origin: GeodeticOrigin = MISSION_ORIGIN
    """The local ENU frame's origin (WGS-84): 40.4237 deg, -86.9212 deg, 180 m."""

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


@dataclass(frozen=True)
class ChannelMap:
    """Noise channel of every measurement component (see the module docstring); no channel may repeat."""

    gps_position: tuple = (1, 2, 3)
    gps_velocity: tuple = (4, 5, 6)
    flow_velocity: tuple = (7, 8)
    imu_gyro: tuple = (9, 10, 11)
    imu_accel: tuple = (12, 13, 14)
    gyro_bias_walk: tuple = (15, 16, 17)
    accel_bias_walk: tuple = (18, 19, 20)
    flow_ground_distance: tuple = (21,)
    """The reference's 20 collided with accel_bias_walk z."""
    mocap_position: tuple = (35, 36, 37)
    mocap_attitude: tuple = (38, 39, 40)

    SIZES = {"gps_position": 3, "gps_velocity": 3, "flow_velocity": 2, "imu_gyro": 3, "imu_accel": 3,
             "gyro_bias_walk": 3, "accel_bias_walk": 3, "flow_ground_distance": 1, "mocap_position": 3,
             "mocap_attitude": 3}

    def __post_init__(self):
        owner = {}
        for f in fields(self):
            value = getattr(self, f.name)
            name = f"ChannelMap.{f.name}"
            try:
                channels = tuple(noise.check_integer(name, c, 0, noise.MAX_CHANNEL) for c in value)
            except TypeError:
                raise ValueError(f"{name} must be a tuple of {self.SIZES[f.name]} channels, got {value!r}") from None
            if len(channels) != self.SIZES[f.name]:
                raise ValueError(f"{name} must list {self.SIZES[f.name]} channels, got {value!r}")
            for c in channels:
                if c in owner:
                    raise ValueError(f"{name} reuses channel {c} of ChannelMap.{owner[c]}: channels must not collide")
                owner[c] = f.name
            _set(self, f.name, channels)

    def as_dict(self) -> dict:
        """``{field: channels}`` in declaration order."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


CHANNELS = ChannelMap()
"""The default (collision-free README-era) channel map."""

MEASUREMENT_NAMES = {
    "imu": ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"),
    "gps": ("position_x", "position_y", "position_z", "velocity_x", "velocity_y", "velocity_z"),
    "mocap": ("position_x", "position_y", "position_z", "attitude_x", "attitude_y", "attitude_z"),
    "optical_flow": ("velocity_forward", "velocity_left", "ground_distance"),
}
"""The measurement components of each sensor, in the order a ``bias_step`` fault's ``value`` lists them."""


@dataclass(frozen=True)
class Fault:
    """A fault on one sensor during ``start_s <= t < end_s`` (capture time, s); see the module docstring.

    ``kind`` in :data:`FAULT_KINDS`, ``sensor`` in :data:`SENSOR_NAMES`; ``value``
    only for ``bias_step``: one entry per :data:`MEASUREMENT_NAMES` component of the
    sensor, or a scalar for all.
    """

    kind: str
    sensor: str
    start_s: float
    end_s: float = math.inf
    value: tuple | float | None = None

    def __post_init__(self):
        if self.kind not in FAULT_KINDS:
            raise ValueError(f"Fault.kind must be one of {list(FAULT_KINDS)}, got {self.kind!r}")
        if self.sensor not in SENSOR_NAMES:
            raise ValueError(f"Fault.sensor must be one of {list(SENSOR_NAMES)}, got {self.sensor!r}")
        start = checks.real("Fault.start_s", self.start_s, "s")
        try:
            end = float(self.end_s)
        except (TypeError, ValueError):
            raise ValueError(f"Fault.end_s must be a real number s, got {self.end_s!r}") from None
        if math.isnan(end) or not end > start:
            raise ValueError(f"Fault.end_s must be > start_s = {start} s (inf for no end), got {self.end_s!r}")
        _set(self, "start_s", start)
        _set(self, "end_s", end)
        n = len(MEASUREMENT_NAMES[self.sensor])
        if self.kind == "bias_step":
            if self.value is None:
                raise ValueError(f"Fault.value must give the bias step of a bias_step fault ({n} entries: "
                                 f"{list(MEASUREMENT_NAMES[self.sensor])}), got None")
            a = checks.finite_array("Fault.value", self.value)
            if a.ndim == 0:
                a = np.full(n, float(a))
            if a.shape != (n,):
                raise ValueError(f"Fault.value of a {self.sensor} bias_step must have {n} entries "
                                 f"{list(MEASUREMENT_NAMES[self.sensor])} or be a scalar, got {self.value!r}")
            _set(self, "value", tuple(a.tolist()))
        elif self.value is not None:
            raise ValueError(f"Fault.value is only for bias_step faults, got {self.value!r} for a {self.kind} fault")


@dataclass(frozen=True)
class SensorSuite:
    """Every sensor's parameters, the channel map, the seed, the noise switch and the faults (RDD2 defaults)."""

    imu: ImuConfig = ImuConfig()
    gps: GpsConfig = GpsConfig()
    mocap: MocapConfig = MocapConfig()
    optical_flow: OpticalFlowConfig = OpticalFlowConfig()
    channels: ChannelMap = CHANNELS
    seed: int = RDD2_SEED
    """Noise seed, an integer in [0, 2^64) (integral floats accepted)."""
    enable_sensor_noise: bool = True
    """False: every noise term is zero and the biases stay at their initial values."""
    faults: tuple = ()
    """:class:`Fault` records (any order)."""

    def __post_init__(self):
        for name, cls in (("imu", ImuConfig), ("gps", GpsConfig), ("mocap", MocapConfig),
                          ("optical_flow", OpticalFlowConfig), ("channels", ChannelMap)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"SensorSuite.{name} must be a {cls.__name__}, got {getattr(self, name)!r}")
        _set(self, "seed", noise.check_integer("SensorSuite.seed", self.seed, 0, noise.MASK64))
        if not isinstance(self.enable_sensor_noise, (bool, np.bool_)):
            raise ValueError(f"SensorSuite.enable_sensor_noise must be a bool, got {self.enable_sensor_noise!r}")
        _set(self, "enable_sensor_noise", bool(self.enable_sensor_noise))
        faults = tuple(self.faults)
        for f in faults:
            if not isinstance(f, Fault):
                raise ValueError(f"SensorSuite.faults must hold Fault records, got {f!r}")
        _set(self, "faults", faults)

    def faults_of(self, sensor: str) -> tuple:
        """The faults on ``sensor``."""
        return tuple(f for f in self.faults if f.sensor == sensor)


# --- pure measurement models -------------------------------------------------------------------

FaultState = namedtuple("FaultState", "freeze dropout nan offset")
"""The faults active at one tick: three bools and the summed bias step (tuple, or None)."""
NO_FAULT = FaultState(False, False, False, None)


class FaultWindows:
    """The faults of one sensor, looked up by capture time."""

    __slots__ = ("windows",)

    def __init__(self, faults):
        tol = FAULT_TIME_TOLERANCE_S
        self.windows = tuple((f.kind, f.start_s - tol, f.end_s - tol, f.value) for f in faults)

    def at(self, t: float) -> FaultState:
        """The :class:`FaultState` at capture time ``t``."""
        if not self.windows:
            return NO_FAULT
        freeze = dropout = nan = False
        offset = None
        for kind, start, end, value in self.windows:
            if start <= t < end:
                if kind == "freeze":
                    freeze = True
                elif kind == "dropout":
                    dropout = True
                elif kind == "nan":
                    nan = True
                else:
                    offset = value if offset is None else tuple(a + b for a, b in zip(offset, value))
        return FaultState(freeze, dropout, nan, offset)


def _rows(L) -> tuple:
    return tuple(tuple(r) for r in np.asarray(L, dtype=float).tolist())


def _mv(L, z, i: int = 0) -> list:
    """``L @ z[i:i + n]`` for an n x n (n = 2 or 3) tuple of rows ``L``, unrolled on plain floats."""
    if len(L) == 2:
        (a, b), (c, d) = L
        x, y = z[i], z[i + 1]
        return [a * x + b * y, c * x + d * y]
    (a, b, c), (d, e, f), (g, h, m) = L
    x, y, w = z[i], z[i + 1], z[i + 2]
    return [a * x + b * y + c * w, d * x + e * y + f * w, g * x + h * y + m * w]


def _unit_rotation(q) -> tuple:
    """``(q normalised, R(q) rows)`` for a quaternion [w, x, y, z] given as floats."""
    w, x, y, z = q
    s = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w * s, x * s, y * s, z * s
    return (w, x, y, z), (
        (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)),
        (2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)),
        (2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)),
    )


class SensorModel:
    """The noise, faults and record assembly shared by the sensors; subclasses give :meth:`measure`.

    ``step(t, sequence, internal, truth, extra)`` takes sample ``k = internal[0]``
    at capture time ``t`` and returns ``(sample or None when frozen, internal)``:
    the new record (a list in the layout's order) and the new internal state
    ``[k + 1, ...]`` (the IMU appends its biases).
    """

    layout: VectorLayout
    sensor: str
    internal_names: tuple = ("sample_index",)

    def __init__(self, suite: SensorSuite, period_s: float, channels):
        if not isinstance(suite, SensorSuite):
            raise ValueError(f"suite must be a SensorSuite, got {suite!r}")
        self.suite = suite
        self.period_s = period_s
        self.measurement_names = MEASUREMENT_NAMES[self.sensor]
        self.faults = FaultWindows(suite.faults_of(self.sensor))
        self.noise = noise.NormalSource(suite.seed, channels, suite.enable_sensor_noise)

    def initial_sample(self) -> np.ndarray:
        """The record before the first sample: ``valid = 0``, ``sequence = 0``, zero measurements."""
        return np.zeros(self.layout.size)

    def initial_internal(self) -> np.ndarray:
        """``[sample_index = 0, ...]``."""
        return np.zeros(1)

    def step(self, t: float, sequence: float, internal, truth, extra=None):
        k = int(internal[0])
        fault = self.faults.at(t)
        body, valid, rest = self.measure(k, truth, extra, internal[1:], fault)
        new_internal = [k + 1.0, *rest]
        if fault.freeze:
            return None, new_internal
        return [t, 1.0 if valid and not fault.dropout else 0.0, sequence + 1.0, *body], new_internal

    def measure(self, k: int, truth, extra, rest, fault: FaultState):
        """``(record entries after the header, valid, new internal state after the index)``."""
        raise NotImplementedError

    def sample(self, k: int, truth, extra=None, internal=None) -> np.ndarray:
        """Sample ``k`` at capture time ``k period_s`` from ``truth`` alone (no Drake): the packed record.

        ``internal`` (the state after the index, e.g. the IMU biases) defaults to
        the initial one. The record's ``sequence`` is ``k + 1``.
        """
        rest = self.initial_internal()[1:].tolist() if internal is None else list(internal)
        t = k * self.period_s
        rec, _ = self.step(t, float(k), [float(k), *rest], [float(c) for c in truth],
                           None if extra is None else [float(c) for c in extra])
        return np.array(rec)


class ImuModel(SensorModel):
    """IMU: ``omega + b_g + n_g``, ``f + b_a + n_a`` (FLU); bias random walks (module docstring).

    ``extra`` is the specific force (3, m/s^2, FLU). Internal state: ``[k, b_g (3),
    b_a (3)]``.
    """

    layout = IMU_SAMPLE
    sensor = "imu"
    internal_names = ("sample_index", "gyro_bias_x", "gyro_bias_y", "gyro_bias_z",
                      "accel_bias_x", "accel_bias_y", "accel_bias_z")

    def __init__(self, suite: SensorSuite = SensorSuite()):
        c = suite.imu
        ch = suite.channels
        super().__init__(suite, c.period_s, ch.imu_gyro + ch.imu_accel)
        self.walk_noise = noise.NormalSource(suite.seed, ch.gyro_bias_walk + ch.accel_bias_walk,
                                             suite.enable_sensor_noise)
        dt = c.period_s
        f = noise.covariance_factor
        self.gyro_covariance = noise.white_noise_covariance(c.gyro_noise_density_rad2_s, dt)
        self.accel_covariance = noise.white_noise_covariance(c.accel_noise_density_m2_s3, dt)
        self.gyro_walk_covariance = noise.random_walk_covariance(c.gyro_bias_density_rad2_s3, dt)
        self.accel_walk_covariance = noise.random_walk_covariance(c.accel_bias_density_m2_s5, dt)
        self._lg, self._la = _rows(f(self.gyro_covariance)), _rows(f(self.accel_covariance))
        self._wg, self._wa = _rows(f(self.gyro_walk_covariance)), _rows(f(self.accel_walk_covariance))

    def initial_internal(self) -> np.ndarray:
        c = self.suite.imu
        return np.array([0.0, *c.initial_gyro_bias_rad_s, *c.initial_accel_bias_m_s2])

    def measure(self, k, truth, extra, bias, fault):
        n = self.noise.draw(k)
        wx, wy, wz = truth[10:13]
        fx, fy, fz = extra
        bgx, bgy, bgz, bax, bay, baz = bias
        (gx, gy, gz), (ax, ay, az) = _mv(self._lg, n, 0), _mv(self._la, n, 3)
        out = [wx + bgx + gx, wy + bgy + gy, wz + bgz + gz, fx + bax + ax, fy + bay + ay, fz + baz + az]
        if self.walk_noise.enabled:
            w = self.walk_noise.draw(k)
            (dgx, dgy, dgz), (dax, day, daz) = _mv(self._wg, w, 0), _mv(self._wa, w, 3)
            bias = [bgx + dgx, bgy + dgy, bgz + dgz, bax + dax, bay + day, baz + daz]
        if fault.offset is not None:
            out = [a + b for a, b in zip(out, fault.offset)]
        if fault.nan:
            out = [math.nan] * 6
        return out, True, bias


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


class GpsModel(SensorModel):
    """GPS: ENU position and velocity with the declared covariances, geodetic through the origin."""

    layout = GPS_SAMPLE
    sensor = "gps"

    def __init__(self, suite: SensorSuite = SensorSuite()):
        c = suite.gps
        super().__init__(suite, c.period_s, suite.channels.gps_position + suite.channels.gps_velocity)
        self.origin = c.origin
        self.geodetic = LocalGeodetic(c.origin)
        self.position_covariance = np.array(c.position_covariance_m2)
        self.velocity_covariance = np.array(c.velocity_covariance_m2_s2)
        self._lp = _rows(noise.covariance_factor(self.position_covariance))
        self._lv = _rows(noise.covariance_factor(self.velocity_covariance))
        self._tail = [*self.position_covariance.ravel().tolist(), *self.velocity_covariance.ravel().tolist()]

    def initial_sample(self) -> np.ndarray:
        s = np.zeros(self.layout.size)
        s[-18:] = self._tail
        o = self.origin
        s[self.layout.slice("geodetic")] = (o.lat_deg, o.lon_deg, o.alt_m)
        return s

    def measure(self, k, truth, extra, rest, fault):
        n = self.noise.draw(k)
        _, (r0, r1, r2) = _unit_rotation(truth[6:10])
        u, v, w = truth[3:6]
        dp, dv = _mv(self._lp, n, 0), _mv(self._lv, n, 3)
        pos = [a + b for a, b in zip(truth[0:3], dp)]
        vel = [r0[0] * u + r0[1] * v + r0[2] * w + dv[0], r1[0] * u + r1[1] * v + r1[2] * w + dv[1],
               r2[0] * u + r2[1] * v + r2[2] * w + dv[2]]
        if fault.offset is not None:
            off = fault.offset
            pos = [a + b for a, b in zip(pos, off[0:3])]
            vel = [a + b for a, b in zip(vel, off[3:6])]
        if fault.nan:
            pos, vel, geo = [math.nan] * 3, [math.nan] * 3, (math.nan, math.nan, math.nan)
        else:
            geo = self.geodetic(*pos)
        flag = 0.0 if fault.dropout else 1.0
        return [flag, flag, *geo, *pos, *vel, *self._tail], True, rest


class MocapModel(SensorModel):
    """Motion capture: ENU position and the body-to-world quaternion with right body-frame attitude noise."""

    layout = MOCAP_SAMPLE
    sensor = "mocap"

    def __init__(self, suite: SensorSuite = SensorSuite()):
        c = suite.mocap
        super().__init__(suite, c.period_s, suite.channels.mocap_position + suite.channels.mocap_attitude)
        self.position_covariance = np.array(c.position_covariance_m2)
        self.attitude_covariance = np.array(c.attitude_covariance_rad2)
        self._lp = _rows(noise.covariance_factor(self.position_covariance))
        self._la = _rows(noise.covariance_factor(self.attitude_covariance))
        self._tail = [*self.position_covariance.ravel().tolist(), *self.attitude_covariance.ravel().tolist()]

    def initial_sample(self) -> np.ndarray:
        s = np.zeros(self.layout.size)
        s[self.layout.slice("attitude")] = (1.0, 0.0, 0.0, 0.0)
        s[-18:] = self._tail
        return s

    def measure(self, k, truth, extra, rest, fault):
        n = self.noise.draw(k)
        dp, da = _mv(self._lp, n, 0), _mv(self._la, n, 3)
        pos = [a + b for a, b in zip(truth[0:3], dp)]
        if fault.offset is not None:
            pos = [a + b for a, b in zip(pos, fault.offset[0:3])]
            da = [a + b for a, b in zip(da, fault.offset[3:6])]
        (w, x, y, z), _ = _unit_rotation(truth[6:10])
        # q ⊗ Exp(da)
        ex, ey, ez = da
        t2 = ex * ex + ey * ey + ez * ez
        if t2 < 1e-8:
            c, s = 1.0 - t2 / 8.0, 0.5 - t2 / 48.0
        else:
            t = math.sqrt(t2)
            c, s = math.cos(0.5 * t), math.sin(0.5 * t) / t
        bx, by, bz = s * ex, s * ey, s * ez
        qw = w * c - x * bx - y * by - z * bz
        qx = w * bx + x * c + y * bz - z * by
        qy = w * by - x * bz + y * c + z * bx
        qz = w * bz + x * by - y * bx + z * c
        m = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        if qw < 0.0:
            m = -m
        att = [qw * m, qx * m, qy * m, qz * m]
        if fault.nan:
            pos, att = [math.nan] * 3, [math.nan] * 4
        return [*pos, *att, *self._tail], True, rest


class OpticalFlowModel(SensorModel):
    """Optical flow against the configured plane (:mod:`systems.optical_flow`), noise on velocity and range."""

    layout = OPTICAL_FLOW_SAMPLE
    sensor = "optical_flow"

    def __init__(self, suite: SensorSuite = SensorSuite()):
        c = suite.optical_flow
        super().__init__(suite, c.period_s, suite.channels.flow_velocity + suite.channels.flow_ground_distance)
        self.plane, self.grid = c.plane, c.grid
        self.velocity_covariance = np.array(c.velocity_covariance_m2_s2)
        self.ground_distance_variance = c.ground_distance_variance_m2
        self._lv = _rows(noise.covariance_factor(self.velocity_covariance))
        self._sr = math.sqrt(c.ground_distance_variance_m2)
        self._cov = self.velocity_covariance.ravel().tolist()
        self._tail = [c.ground_distance_variance_m2, c.period_s]

    def initial_sample(self) -> np.ndarray:
        s = np.zeros(self.layout.size)
        s[self.layout.slice("velocity_covariance_body")] = self._cov
        s[-3:-1] = self._tail
        return s

    def measure(self, k, truth, extra, rest, fault):
        n = self.noise.draw(k)
        _, R = _unit_rotation(truth[6:10])
        fm = optical_flow.optical_flow(truth[0:3], truth[3:6], R, truth[10:13], self.plane, self.grid)
        if fm.visible:
            dv = _mv(self._lv, n, 0)
            vel = [fm.velocity_body[0] + dv[0], fm.velocity_body[1] + dv[1]]
            rng = fm.ground_distance_m + self._sr * n[2]
            if fault.offset is not None:
                off = fault.offset
                vel = [vel[0] + off[0], vel[1] + off[1]]
                rng += off[2]
            flow, quality = list(fm.flow_rate), 1.0
        else:
            flow, vel, rng, quality = [0.0, 0.0], [0.0, 0.0], 0.0, 0.0
        if fault.nan:
            flow, vel, rng = [math.nan] * 2, [math.nan] * 2, math.nan
        return [*flow, *vel, *self._cov, rng, *self._tail, quality], fm.visible, rest


MODELS = {"imu": ImuModel, "gps": GpsModel, "mocap": MocapModel, "optical_flow": OpticalFlowModel}


# --- Drake systems ------------------------------------------------------------------------------


class SampledSensor(LeafSystem):
    """A sensor model as a Drake system: input ``truth`` (+ one extra), state = last record, periodic update.

    Discrete state group 0 is the record (output through a state output port),
    group 1 the model's internal state (sample index, IMU biases).
    """

    def __init__(self, model: SensorModel, extra_input: VectorLayout | None = None):
        super().__init__()
        self.model = model
        self.period_s = model.period_s
        self.truth_port = STATE.declare_input(self, "truth")
        self.extra_port = None if extra_input is None else extra_input.declare_input(self)
        self._sample_group = self.DeclareDiscreteState(model.initial_sample())
        self._internal_group = self.DeclareDiscreteState(model.initial_internal())
        self.DeclarePeriodicDiscreteUpdateEvent(model.period_s, 0.0, self._update)
        self.sample_port = self.DeclareStateOutputPort(model.layout.name, self._sample_group)

    def _update(self, context, discrete_state):
        sample = discrete_state.get_mutable_vector(0)
        internal = discrete_state.get_mutable_vector(1)
        truth = self.truth_port.Eval(context).tolist()
        extra = None if self.extra_port is None else self.extra_port.Eval(context).tolist()
        record, state = self.model.step(context.get_time(), sample.GetAtIndex(SEQUENCE_INDEX),
                                        internal.get_value().tolist(), truth, extra)
        if record is not None:
            sample.SetFromVector(np.array(record))
        internal.SetFromVector(np.array(state))

    def record(self, context):
        """The current record unpacked by the layout (``context`` is this system's context)."""
        return self.model.layout.unpack(self.sample_port.Eval(context))


class ImuSensor(SampledSensor):
    """IMU samples of the plant's truth::

        truth ──────────────▶ ┌───────────┐
        specific_force_body ▶ │ ImuSensor │ ──▶ imu_sample
                              └───────────┘

    Inputs ``truth`` (13, STATE) and ``specific_force_body`` (3, m/s^2, FLU);
    output ``imu_sample`` (:data:`~systems.avionics.IMU_SAMPLE`) at
    ``suite.imu.period_s``. Model: :class:`ImuModel`.
    """

    def __init__(self, suite: SensorSuite = SensorSuite()):
        super().__init__(ImuModel(suite), SPECIFIC_FORCE)


class GpsSensor(SampledSensor):
    """GPS samples: ``truth ──▶ GpsSensor ──▶ gps_sample`` (:data:`~systems.avionics.GPS_SAMPLE`);
    :class:`GpsModel`."""

    def __init__(self, suite: SensorSuite = SensorSuite()):
        super().__init__(GpsModel(suite))


class MocapSensor(SampledSensor):
    """Motion capture: ``truth ──▶ MocapSensor ──▶ mocap_sample`` (:data:`~systems.avionics.MOCAP_SAMPLE`);
    :class:`MocapModel`."""

    def __init__(self, suite: SensorSuite = SensorSuite()):
        super().__init__(MocapModel(suite))


class OpticalFlowSensor(SampledSensor):
    """Optical flow: ``truth ──▶ OpticalFlowSensor ──▶ optical_flow_sample``
    (:data:`~systems.avionics.OPTICAL_FLOW_SAMPLE`); :class:`OpticalFlowModel`."""

    def __init__(self, suite: SensorSuite = SensorSuite()):
        super().__init__(OpticalFlowModel(suite))


SENSOR_SYSTEMS = {"imu": ImuSensor, "gps": GpsSensor, "mocap": MocapSensor, "optical_flow": OpticalFlowSensor}


def truth_navigation(t: float, truth, specific_force_body, gravity_m_s2: float = STANDARD_GRAVITY_M_S2,
                     sequence: int = 0) -> np.ndarray:
    """The packed :data:`~systems.avionics.NAVIGATION_ESTIMATE` of the plant truth at time ``t``.

    Position, world velocity ``R v_b``, kinematic acceleration ``R f_b + (0, 0,
    -g)``, the (normalised, ``w >= 0``) attitude with its matrix and B321 angles,
    body and world angular velocity; ``valid = 1``.
    """
    x = [float(c) for c in truth]
    q, R = _unit_rotation(x[6:10])
    u, v, w = x[3:6]
    fx, fy, fz = (float(c) for c in specific_force_body)
    vel = [r[0] * u + r[1] * v + r[2] * w for r in R]
    acc = [r[0] * fx + r[1] * fy + r[2] * fz for r in R]
    acc[2] -= gravity_m_s2
    return navigation_estimate(t, x[0:3], vel, acc, q, x[10:13], valid=True, sequence=sequence)


class TruthNavigation(LeafSystem):
    """The plant truth as a navigation record, for truth-feedback missions (rdd2.md §3.3)::

        truth ──────────────▶ ┌─────────────────┐
        specific_force_body ▶ │ TruthNavigation │ ──▶ navigation_estimate
                              └─────────────────┘

    ``period_s`` > 0: a sampled record (discrete state, periodic update from t =
    0, ``sequence`` advancing once per sample, ``timestamp_s`` the sample time),
    like an estimator's; the output comes from state. ``period_s=None``: the
    continuous truth, as the reference's plant output: the output is computed from
    the inputs at the context time (direct feedthrough, ``sequence`` 0). See
    :func:`truth_navigation` for the fields; ``gravity_m_s2`` must be the plant's.
    """

    def __init__(self, period_s: float | None = 0.005, gravity_m_s2: float = STANDARD_GRAVITY_M_S2):
        super().__init__()
        self.gravity_m_s2 = checks.nonnegative("gravity_m_s2", gravity_m_s2, "m/s^2")
        self.period_s = None if period_s is None else checks.positive("period_s", period_s, "s")
        self.truth_port = STATE.declare_input(self, "truth")
        self.specific_force_port = SPECIFIC_FORCE.declare_input(self)
        if self.period_s is None:
            self.estimate_port = NAVIGATION_ESTIMATE.declare_output(self, self._calc)
        else:
            initial = NAVIGATION_ESTIMATE.pack(**{f.name: np.zeros(f.size) for f in NAVIGATION_ESTIMATE.fields})
            initial[NAVIGATION_ESTIMATE.slice("attitude")] = (1.0, 0.0, 0.0, 0.0)
            initial[NAVIGATION_ESTIMATE.slice("rotation_world_body")] = np.eye(3).ravel()
            self._group = self.DeclareDiscreteState(initial)
            self.DeclarePeriodicDiscreteUpdateEvent(self.period_s, 0.0, self._update)
            self.estimate_port = self.DeclareStateOutputPort(NAVIGATION_ESTIMATE.name, self._group)

    def _update(self, context, discrete_state):
        state = discrete_state.get_mutable_vector(0)
        state.SetFromVector(truth_navigation(
            context.get_time(), self.truth_port.Eval(context).tolist(), self.specific_force_port.Eval(context).tolist(),
            self.gravity_m_s2, int(state.GetAtIndex(SEQUENCE_INDEX)) + 1))

    def _calc(self, context, output):
        output.SetFromVector(truth_navigation(
            context.get_time(), self.truth_port.Eval(context).tolist(), self.specific_force_port.Eval(context).tolist(),
            self.gravity_m_s2))


def add_sensors(builder, plant, suite: SensorSuite = SensorSuite(), sensors=SENSOR_NAMES) -> dict:
    """Add the named ``sensors`` (from :data:`SENSOR_NAMES`) to ``builder``, fed from ``plant``.

    Each system is named after its sensor; ``plant`` must have the outputs
    ``state`` (13) and, for the IMU, ``specific_force_body`` (the QuadrotorPlant's).
    Returns ``{name: system}``.
    """
    out = {}
    for name in sensors:
        if name not in SENSOR_SYSTEMS:
            raise ValueError(f"sensors must be names from {list(SENSOR_NAMES)}, got {name!r}")
        system = builder.AddNamedSystem(name, SENSOR_SYSTEMS[name](suite))
        builder.Connect(plant.GetOutputPort("state"), system.truth_port)
        if system.extra_port is not None:
            builder.Connect(plant.GetOutputPort("specific_force_body"), system.extra_port)
        out[name] = system
    return out
