"""A flight log as the replay reads it, whatever wrote it: IMU samples, GPS fixes and reference tracks.

Every array is in the project's conventions (ENU world, FLU body, Hamilton body-to-world
quaternions ``[w, x, y, z]``, SI units, seconds since the start of the log): the readers
(:mod:`qualification.replay.ulog_reader`, :mod:`qualification.replay.csv_reader`) convert once,
at the edge, and nothing after them knows the autopilot's frames.

* :class:`ImuSeries` — body rate and specific force; sample ``k`` is the mean over
  ``(time_s[k-1], time_s[k]]`` (PX4's ``sensor_combined``), so the estimators hold it over
  that interval. Intervals may be irregular.
* :class:`GpsSeries` — fixes as the receiver reported them: arrival time, the capture time when
  the log has one (NaN otherwise), fix type, geodetic position (degrees, metres above the WGS-84
  ellipsoid), ENU velocity and the receiver's 1-sigma accuracies.
* :class:`ReferenceTrack` — another estimator's output or simulator truth, in its own local ENU
  frame (the replay aligns it): position and velocity with validity and a *segment* number that
  changes where the producer reset its state (EKF2's reset counters, a new origin), and attitude on
  its own clock.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FIX_3D = 3
"""The GPS fix type of a 3-D fix (PX4 and NMEA: 0-1 none, 2 2-D, 3 3-D, 4+ 3-D with corrections)."""


def _readonly(a, dtype=float) -> np.ndarray:
    a = np.array(a, dtype=dtype)
    a.setflags(write=False)
    return a


def _check_rows(source: str, what: str, time_s, **columns) -> None:
    n = len(time_s)
    for name, a in columns.items():
        if len(a) != n:
            raise ValueError(f"{source}: {what}.{name} has {len(a)} rows, {what}.time_s {n}")


@dataclass(frozen=True)
class ImuSeries:
    """IMU samples: ``time_s`` (n,), ``angular_velocity_body`` (n, 3) rad/s FLU, ``specific_force_body``
    (n, 3) m/s^2 FLU (+g on z when level at rest). Time increases strictly."""

    time_s: np.ndarray
    angular_velocity_body: np.ndarray
    specific_force_body: np.ndarray

    def __post_init__(self):
        for name in ("time_s", "angular_velocity_body", "specific_force_body"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))

    def __len__(self) -> int:
        return int(self.time_s.size)

    @property
    def period_s(self) -> float:
        """The median sample interval (the nominal period)."""
        return float(np.median(np.diff(self.time_s)))


@dataclass(frozen=True)
class GpsSeries:
    """GPS fixes (n rows). ``time_s`` is the arrival (publication) time; ``capture_time_s`` the exact sampling
    time when the log knows it (NaN otherwise); ``delay_stamp_s`` the stamp an assumed receiver delay is
    counted back from (PX4: ``timestamp_sample``, else ``timestamp``; None: the arrival time); ``altitude_m``
    above the WGS-84 ellipsoid; accuracies are 1-sigma: ``horizontal_accuracy_m`` per horizontal axis,
    ``vertical_accuracy_m``, ``speed_accuracy_m_s`` per velocity axis."""

    time_s: np.ndarray
    capture_time_s: np.ndarray
    fix_type: np.ndarray
    latitude_deg: np.ndarray
    longitude_deg: np.ndarray
    altitude_m: np.ndarray
    velocity_world: np.ndarray
    velocity_valid: np.ndarray
    horizontal_accuracy_m: np.ndarray
    vertical_accuracy_m: np.ndarray
    speed_accuracy_m_s: np.ndarray
    delay_stamp_s: np.ndarray | None = None

    def __post_init__(self):
        if self.delay_stamp_s is None:
            object.__setattr__(self, "delay_stamp_s", self.time_s)
        for name in ("time_s", "capture_time_s", "delay_stamp_s", "latitude_deg", "longitude_deg", "altitude_m", "velocity_world",
                     "horizontal_accuracy_m", "vertical_accuracy_m", "speed_accuracy_m_s"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))
        object.__setattr__(self, "fix_type", _readonly(self.fix_type, int))
        object.__setattr__(self, "velocity_valid", _readonly(self.velocity_valid, bool))

    def __len__(self) -> int:
        return int(self.time_s.size)

    def capture_times(self, delay_s: float) -> np.ndarray:
        """When each fix was sampled: ``capture_time_s`` where known, else ``delay_stamp_s - delay_s``."""
        return np.where(np.isfinite(self.capture_time_s), self.capture_time_s, self.delay_stamp_s - delay_s)

    @property
    def usable(self) -> np.ndarray:
        """3-D fixes with finite position and accuracies (the fixes the estimators are given)."""
        finite = (np.isfinite(self.latitude_deg) & np.isfinite(self.longitude_deg) & np.isfinite(self.altitude_m)
                  & (self.horizontal_accuracy_m > 0) & (self.vertical_accuracy_m > 0))
        return (self.fix_type >= FIX_3D) & finite


@dataclass(frozen=True)
class ReferenceTrack:
    """A reference estimate in its own local ENU frame.

    ``time_s`` (n,) with ``position_world`` (n, 3) m, ``velocity_world`` (n, 3) m/s (NaN where unknown),
    ``position_valid`` / ``velocity_valid`` (n,) and ``segment`` (n,) int: samples of one segment lie in
    one continuous state (a reset or a new origin starts a new segment; the replay never interpolates
    across one). ``frame`` (n,) int numbers the producer's local origins (a new origin needs a new
    alignment). ``attitude_time_s`` (m,) with ``attitude`` (m, 4) body FLU to ENU. ``resets`` lists
    ``{"time_s", "what", "delta"}`` of each reset the producer reported.
    """

    name: str
    time_s: np.ndarray
    position_world: np.ndarray
    velocity_world: np.ndarray
    position_valid: np.ndarray
    velocity_valid: np.ndarray
    segment: np.ndarray
    frame: np.ndarray
    attitude_time_s: np.ndarray
    attitude: np.ndarray
    resets: tuple = ()
    origins: dict = field(default_factory=dict)
    """``{frame: (lat_deg, lon_deg, alt_m)}``: the geodetic origin the producer published for a frame (a
    cross-check of the measured alignment; PX4's ``ref_lat``/``ref_lon``/``ref_alt``)."""

    def __post_init__(self):
        for name in ("time_s", "position_world", "velocity_world", "attitude_time_s", "attitude"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))
        for name in ("position_valid", "velocity_valid"):
            object.__setattr__(self, name, _readonly(getattr(self, name), bool))
        for name in ("segment", "frame"):
            object.__setattr__(self, name, _readonly(getattr(self, name), int))
        _check_rows(self.name, "reference", self.time_s, position_world=self.position_world,
                    velocity_world=self.velocity_world, position_valid=self.position_valid,
                    velocity_valid=self.velocity_valid, segment=self.segment, frame=self.frame)

    def first_valid_s(self) -> float:
        """The first time the position is valid (NaN: never)."""
        k = np.flatnonzero(self.position_valid)
        return float(self.time_s[k[0]]) if k.size else float("nan")


@dataclass(frozen=True)
class FlightLog:
    """Everything the replay needs from one log (module docstring).

    ``duration_s`` is the end of the log and ``start_s`` its start (0 s for a ULog); ``gps_delay_s`` the GPS delay the
    autopilot assumed (PX4: ``EKF2_GPS_DELAY``), None when the log does not say; ``parameters`` the
    autopilot parameters that shaped the replay (name: value); ``airborne_s`` the intervals the
    autopilot's land detector called airborne; ``autopilot`` names the producer (``EKF2`` for PX4);
    ``survey`` records what the reader found (topics, rates, fields) for the report.
    """

    source: str
    duration_s: float
    imu: ImuSeries
    gps: GpsSeries
    autopilot: str = "autopilot"
    estimate: ReferenceTrack | None = None
    truth: ReferenceTrack | None = None
    gps_delay_s: float | None = None
    parameters: dict = field(default_factory=dict)
    airborne_s: tuple = ()
    survey: dict = field(default_factory=dict)
    start_s: float = 0.0
