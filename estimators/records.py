"""The typed sensor records one estimator tick consumes, and the one table of aiding sensors.

Records and freshness
---------------------
A record carries ``timestamp_s`` (the capture time, s, on the IMU's clock),
``valid`` and ``fresh``; ``fresh`` is true on the one tick that first presents a
sample (the LeafSystem derives it from the sample's ``sequence``), so a sample is
fused once. The three header fields may be given by position; every vector and
covariance only by keyword (``ImuRecord(t, True, True, angular_velocity_body=w,
specific_force_body=f)``), so a vector can never land in a flag. Every field is
checked on construction, by name (ValueError): the flags must be booleans (or
0/1), the timestamp a real number, each array its shape. Non-finite *values*
are allowed on purpose (a sensor's NaN fault must reach the filter to be counted):
:meth:`non_finite_fields` names them, and the filters reject such a sample,
count it and report why, and never fuse it. ``from_sample`` reads the packed
:mod:`systems.avionics` layout of the sensor.

Aiding sensors
--------------
:data:`AIDING_SENSORS` is the single registration of an aiding source, in
correction priority order (its position is its :class:`Source` code minus one):
the name (the keyword of :meth:`~estimators.strapdown.StrapdownEstimator.tick`,
the status label), the record type, the sample layout (the estimator LeafSystem's
input port is named after it), the filter method that corrects with it, and the
status flags each correction mode sets. A record's :meth:`correction_mode` says
which correction its validity flags allow, :meth:`seed` what it can give an
initialisation. Adding a sensor: a record class here, one :class:`AidingSensor`
entry, and the correction method in each filter.
"""

from __future__ import annotations

import functools
import math
from dataclasses import KW_ONLY, dataclass, field, fields
from enum import IntEnum
from types import MappingProxyType

import numpy as np

from geometry import checks
from systems import avionics
from systems.layouts import VectorLayout

from . import tick_kernel
from .error_state import FINITE_LIMIT, MINIMUM_SEED_QUATERNION_NORM, finite


class Source(IntEnum):
    """Aiding source codes: 0 none, then the position in :data:`AIDING_SENSORS` plus one."""

    NONE = 0
    MOCAP = 1
    GPS = 2
    OPTICAL_FLOW = 3


# --- field conversion ------------------------------------------------------------------------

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
    checks.store(record, name, a)
    return a


def _field_scalar(record, name: str) -> float:
    v = getattr(record, name)
    if np.ndim(v) != 0 and np.size(v) != 1:
        raise ValueError(f"{type(record).__name__}.{name} must be a scalar, got shape {np.shape(v)}")
    try:
        x = float(np.asarray(v, dtype=float).reshape(-1)[0])
    except (TypeError, ValueError):
        raise ValueError(f"{type(record).__name__}.{name} must be a real number, got {v!r}") from None
    checks.store(record, name, x)
    return x


def _flags(record, *names):
    """Each flag as a bool: True/False (numpy's too) or the numbers 0 and 1; anything else names the field."""
    for n in names:
        v = getattr(record, n)
        if isinstance(v, (bool, np.bool_)):
            flag = bool(v)
        elif isinstance(v, (int, float, np.integer, np.floating)) and float(v) in (0.0, 1.0):
            flag = float(v) == 1.0
        else:
            raise ValueError(f"{type(record).__name__}.{n} must be a bool (True/False or 0/1), got {v!r}")
        checks.store(record, n, flag)


@functools.cache
def _numeric_fields(cls) -> tuple:
    return tuple(f.name for f in fields(cls) if f.name not in ("valid", "fresh", "position_valid", "velocity_valid"))


def _non_finite(record) -> tuple:
    """Names of the numeric fields of ``record`` holding an entry not below 1e30 in magnitude (NaN, Inf)."""
    out = ()
    for name in _numeric_fields(type(record)):
        v = getattr(record, name)
        if not (abs(v) < FINITE_LIMIT if isinstance(v, float) else tick_kernel.below(v, FINITE_LIMIT)):
            out += (name,)
    return out


def _zeros(n):
    return lambda: np.zeros(n)


def _sample(layout: VectorLayout, vector) -> tuple:
    """``(v, fields)``: a read-only float copy of a packed sample and ``{field: slice}`` of its layout."""
    v = np.array(vector, dtype=float)
    if v.shape != (layout.size,):
        raise ValueError(f"layout {layout.name}: expected a vector of {layout.size}, got shape {v.shape}")
    v.setflags(write=False)
    return v, _layout_slices(layout)


@functools.cache
def _layout_slices(layout: VectorLayout) -> dict:
    return {f.name: layout.slice(f.name) for f in layout.fields}


def with_fresh(record, fresh: bool):
    """``record`` presented with ``fresh`` (itself when it already is; else a copy of its checked fields)."""
    if record.fresh == fresh:
        return record
    values = {f.name: getattr(record, f.name) for f in fields(record)}
    values["fresh"] = bool(fresh)
    return _trusted(type(record), **values)


def _trusted(cls, **values):
    """A record of already checked values (read-only float arrays of the right shapes, bools, floats) without
    the per-field checks of ``__post_init__``: the ``from_sample`` constructors, which read a packed sample."""
    record = object.__new__(cls)
    for name, value in values.items():
        _set(record, name, value)
    return record


_set = object.__setattr__


# --- records -----------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ImuRecord:
    """One IMU sample: body rate (rad/s, FLU) and specific force (m/s^2, FLU; +g on z when level at rest)."""

    timestamp_s: float = 0.0
    valid: bool = False
    fresh: bool = False
    _: KW_ONLY
    angular_velocity_body: np.ndarray = field(default_factory=_zeros(3))
    specific_force_body: np.ndarray = field(default_factory=_zeros(3))

    def __post_init__(self):
        _field_scalar(self, "timestamp_s")
        _flags(self, "valid", "fresh")
        _field_array(self, "angular_velocity_body", (3,))
        _field_array(self, "specific_force_body", (3,))

    @classmethod
    def from_sample(cls, vector, fresh: bool) -> ImuRecord:
        """From a packed :data:`systems.avionics.IMU_SAMPLE` (the record holds read-only views of one copy)."""
        v, f = _sample(avionics.IMU_SAMPLE, vector)
        record = object.__new__(cls)  # _trusted, written out: one per tick of every estimator
        _set(record, "timestamp_s", float(v[0]))
        _set(record, "valid", bool(v[1] > 0.5))
        _set(record, "fresh", bool(fresh))
        _set(record, "angular_velocity_body", v[f["angular_velocity_body"]])
        _set(record, "specific_force_body", v[f["specific_force_body"]])
        return record

    def is_finite(self) -> bool:
        return (abs(self.timestamp_s) < FINITE_LIMIT and tick_kernel.below(self.angular_velocity_body, FINITE_LIMIT)
                and tick_kernel.below(self.specific_force_body, FINITE_LIMIT))

    def non_finite_fields(self) -> tuple:
        """The names of the fields holding NaN or Inf (empty for a usable sample)."""
        return _non_finite(self)


@dataclass(frozen=True, slots=True)
class MocapRecord:
    """One motion-capture pose: ENU position (m), body-to-world quaternion, world position and body attitude covariances."""

    timestamp_s: float = 0.0
    valid: bool = False
    fresh: bool = False
    _: KW_ONLY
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
        v, f = _sample(avionics.MOCAP_SAMPLE, vector)
        return _trusted(cls, timestamp_s=float(v[0]), valid=bool(v[1] > 0.5), fresh=bool(fresh),
                        position_world=v[f["position_world"]], attitude=v[f["attitude"]],
                        position_covariance_world=v[f["position_covariance_world"]].reshape(3, 3),
                        attitude_covariance_body=v[f["attitude_covariance_body"]].reshape(3, 3))

    def non_finite_fields(self) -> tuple:
        """The names of the fields holding NaN or Inf (empty for a usable sample)."""
        return _non_finite(self)

    def seed_usable(self) -> bool:
        """Valid, finite, and with a quaternion long enough to seed an initialisation."""
        return (self.valid and finite(self.position_world, self.attitude)
                and float(np.linalg.norm(self.attitude)) >= MINIMUM_SEED_QUATERNION_NORM)

    def correction_mode(self) -> str:
        """``pose``: position and attitude together."""
        return "pose"

    def seed(self):
        """``(position, attitude)`` when :meth:`seed_usable`, else None."""
        return (self.position_world, self.attitude) if self.seed_usable() else None


@dataclass(frozen=True, slots=True)
class GpsRecord:
    """One GPS fix: ENU position (m) and velocity (m/s) with their world covariances and validity flags.

    The five header fields (``timestamp_s, valid, fresh, position_valid, velocity_valid``) may be given by
    position, the vectors and covariances only by keyword.
    """

    timestamp_s: float = 0.0
    valid: bool = False
    fresh: bool = False
    position_valid: bool = False
    velocity_valid: bool = False
    _: KW_ONLY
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
        v, f = _sample(avionics.GPS_SAMPLE, vector)
        record = object.__new__(cls)  # _trusted, written out: one per tick of a GPS mission
        _set(record, "timestamp_s", float(v[0]))
        _set(record, "valid", bool(v[1] > 0.5))
        _set(record, "fresh", bool(fresh))
        _set(record, "position_valid", bool(v[f["position_valid"].start] > 0.5))
        _set(record, "velocity_valid", bool(v[f["velocity_valid"].start] > 0.5))
        _set(record, "position_world", v[f["position_world"]])
        _set(record, "velocity_world", v[f["velocity_world"]])
        _set(record, "position_covariance_world", v[f["position_covariance_world"]].reshape(3, 3))
        _set(record, "velocity_covariance_world", v[f["velocity_covariance_world"]].reshape(3, 3))
        return record

    def non_finite_fields(self) -> tuple:
        """The names of the fields holding NaN or Inf (empty for a usable sample)."""
        return _non_finite(self)

    def correction_mode(self) -> str | None:
        """``joint`` when both parts are valid, else the valid part (``position``, ``velocity``), else None."""
        if self.position_valid:
            return "joint" if self.velocity_valid else "position"
        return "velocity" if self.velocity_valid else None

    def seed(self):
        """``(position, None)`` when valid with a finite valid position (GPS has no attitude), else None."""
        usable = self.valid and self.position_valid and finite(self.position_world)
        return (self.position_world, None) if usable else None


@dataclass(frozen=True, slots=True)
class OpticalFlowRecord:
    """One optical-flow sample (seed era): compensated planar body velocity (forward, left; m/s) and slant range (m)."""

    timestamp_s: float = 0.0
    valid: bool = False
    fresh: bool = False
    _: KW_ONLY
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
        v, f = _sample(avionics.OPTICAL_FLOW_SAMPLE, vector)
        record = object.__new__(cls)  # _trusted, written out: one per tick of a flow mission
        _set(record, "timestamp_s", float(v[0]))
        _set(record, "valid", bool(v[1] > 0.5))
        _set(record, "fresh", bool(fresh))
        _set(record, "velocity_body", v[f["velocity_body"]])
        _set(record, "velocity_covariance_body", v[f["velocity_covariance_body"]].reshape(2, 2))
        _set(record, "ground_distance_m", float(v[f["ground_distance_m"].start]))
        _set(record, "ground_distance_variance_m2", float(v[f["ground_distance_variance_m2"].start]))
        _set(record, "integration_time_s", float(v[f["integration_time_s"].start]))
        _set(record, "quality", float(v[f["quality"].start]))
        return record

    def non_finite_fields(self) -> tuple:
        """The names of the fields holding NaN or Inf (empty for a usable sample; the informational
        integration time and quality are not read)."""
        return tuple(n for n in _non_finite(self) if n not in ("integration_time_s", "quality"))

    def correction_mode(self) -> str:
        """``flow``: the seed-era 3-row correction (planar velocity and range)."""
        return "flow"

    def seed(self):
        """None: a flow sample cannot seed an initialisation."""
        return None


NO_IMU = ImuRecord()
NO_MOCAP = MocapRecord()
NO_GPS = GpsRecord()
NO_FLOW = OpticalFlowRecord()


# --- the aiding-sensor table -----------------------------------------------------------------------


@dataclass(frozen=True)
class AidingSensor:
    """One aiding source: how the estimators receive it, correct with it and report it."""

    name: str
    """The tick keyword, status label and count-vector label (``mocap``)."""
    title: str
    """What it is called in prose (``GPS``)."""
    source: Source
    record: type
    """The record class (``MocapRecord``): ``from_sample``, ``correction_mode``, ``seed``."""
    layout: VectorLayout
    """The packed sample; the estimator LeafSystem's input port ``<layout.name>`` reads it."""
    correct: str
    """The filter method ``(nominal, covariance, record, gate, mode) -> (nominal, covariance, CorrectionReport)``."""
    flags: tuple
    """``((status field, what one acceptance fuses), ...)``: the per-sensor ``*_correction_accepted`` flags."""
    modes: MappingProxyType
    """``{correction mode: status flags it sets when accepted}`` (the record's :meth:`correction_mode` values)."""
    invalid: object = field(init=False, repr=False)
    """The invalid record: what a source that never delivered presents."""

    def __post_init__(self):
        checks.store(self, "modes", MappingProxyType(dict(self.modes)))
        checks.store(self, "invalid", self.record())
        names = {f for f, _ in self.flags}
        for mode, set_flags in self.modes.items():
            if not set(set_flags) <= names:
                raise ValueError(f"AidingSensor {self.name}: mode {mode!r} sets unknown flags {set_flags}")

    @property
    def port_name(self) -> str:
        return self.layout.name


AIDING_SENSORS = (
    AidingSensor("mocap", "mocap", Source.MOCAP, MocapRecord, avionics.MOCAP_SAMPLE, "_correct_mocap",
                 flags=(("mocap_correction_accepted", "a mocap pose"),),
                 modes={"pose": ("mocap_correction_accepted",)}),
    AidingSensor("gps", "GPS", Source.GPS, GpsRecord, avionics.GPS_SAMPLE, "_correct_gps",
                 flags=(("gps_position_correction_accepted", "a GPS position"),
                        ("gps_velocity_correction_accepted", "a GPS velocity")),
                 modes={"joint": ("gps_position_correction_accepted", "gps_velocity_correction_accepted"),
                        "position": ("gps_position_correction_accepted",),
                        "velocity": ("gps_velocity_correction_accepted",)}),
    AidingSensor("optical_flow", "optical-flow", Source.OPTICAL_FLOW, OpticalFlowRecord, avionics.OPTICAL_FLOW_SAMPLE,
                 "_correct_flow", flags=(("optical_flow_correction_accepted", "an optical-flow sample"),),
                 modes={"flow": ("optical_flow_correction_accepted",)}),
)
"""The aiding sensors in correction priority order (``AIDING_SENSORS[i].source == i + 1``)."""

for _i, _sensor in enumerate(AIDING_SENSORS):
    if _sensor.source != _i + 1:
        raise ValueError(f"AIDING_SENSORS[{_i}] ({_sensor.name}) must have source code {_i + 1}, got {_sensor.source}")

AIDING = tuple(s.name for s in AIDING_SENSORS)
"""Order of the per-aiding-source vectors of the status (index = source code - 1)."""
SENSORS = ("imu",) + AIDING
"""Order of the per-sensor count vectors of the status."""
AIDING_BY_NAME = MappingProxyType({s.name: s for s in AIDING_SENSORS})
AIDING_BY_RECORD = MappingProxyType({s.record: s for s in AIDING_SENSORS})
NO_AIDING = tuple(s.invalid for s in AIDING_SENSORS)
"""Every aiding source silent (invalid records, table order)."""


def aiding_records(aiding) -> tuple:
    """The aiding records of one tick in table order from ``{name: record}`` (a missing source is invalid).

    ValueError for an unknown name or a record of the wrong type.
    """
    for name in aiding:
        if name not in AIDING_BY_NAME:
            raise ValueError(f"aiding records are named {list(AIDING)}, got {name!r}")
    out = []
    for s in AIDING_SENSORS:
        rec = aiding.get(s.name, s.invalid)
        if not isinstance(rec, s.record):
            raise ValueError(f"{s.name} must be a {s.record.__name__}, got {type(rec).__name__}")
        out.append(rec)
    return tuple(out)
