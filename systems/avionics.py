"""Avionics records: the port layouts every sensor, estimator and controller exchanges.

Every sample carries ``timestamp_s`` (capture time, s), ``valid`` (1.0 or 0.0)
and ``sequence`` (a sample counter that advances by one per new sample; a
consumer fuses a sample once, when its sequence advances). Vectors are in the
frame their name says: ``_world`` ENU, ``_body`` FLU; quaternions are Hamilton
``[w, x, y, z]`` body to world; 3x3 matrices (covariances, the rotation) are
stored row-major in 9 entries. SI units throughout.

:data:`NAVIGATION_ESTIMATE` is what an estimator (or the truth) publishes for
guidance and control: algorithm-independent state only; biases, covariance and
tangent ordering stay private to the estimator.

The sensors that fill these records (:mod:`systems.sensor_systems`) start from ``valid =
0``, ``sequence = 0`` and advance ``sequence`` by one per sample taken; a frozen
sensor repeats its record with the same ``sequence`` and ``timestamp_s``. The
records' covariance fields are the covariances the noise was drawn from.
:func:`is_new_sample` is the consumer's test.
"""

from __future__ import annotations

import numpy as np

from geometry import quaternion, rotations

from .layouts import Field, VectorLayout

MATRIX_LABELS = ("xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz")

TIMESTAMP_INDEX, VALID_INDEX, SEQUENCE_INDEX = 0, 1, 2
"""Where the header fields sit in every packed record of this module (the first three entries)."""


def _header():
    return [
        Field("timestamp_s", 1, "s", "capture time"),
        Field("valid", 1, "1", "1 when the sample is usable, 0 otherwise"),
        Field("sequence", 1, "1", "sample counter: advances by one per new sample"),
    ]


def _matrix(name: str, unit: str, doc: str) -> Field:
    return Field(name, 9, unit, doc + " (row-major 3x3)", labels=MATRIX_LABELS)


IMU_SAMPLE = VectorLayout("imu_sample", _header() + [
    Field("angular_velocity_body", 3, "rad/s", "gyroscope, FLU body frame"),
    Field("specific_force_body", 3, "m/s^2", "accelerometer (non-gravity acceleration), FLU body frame"),
])

GPS_SAMPLE = VectorLayout("gps_sample", _header() + [
    Field("position_valid", 1, "1", "1 when the position fix is usable"),
    Field("velocity_valid", 1, "1", "1 when the velocity is usable"),
    Field("geodetic", 3, "deg, deg, m", "latitude, longitude, altitude (WGS-84)", labels=("lat_deg", "lon_deg", "alt_m")),
    Field("position_world", 3, "m", "ENU about the mission origin"),
    Field("velocity_world", 3, "m/s", "ENU"),
    _matrix("position_covariance_world", "m^2", "position noise covariance, ENU"),
    _matrix("velocity_covariance_world", "m^2/s^2", "velocity noise covariance, ENU"),
])

MOCAP_SAMPLE = VectorLayout("mocap_sample", _header() + [
    Field("position_world", 3, "m", "ENU"),
    Field("attitude", 4, "1", "Hamilton quaternion [w, x, y, z], body to world"),
    _matrix("position_covariance_world", "m^2", "position noise covariance, ENU"),
    _matrix("attitude_covariance_body", "rad^2", "small-angle attitude noise covariance, FLU body frame"),
])

OPTICAL_FLOW_SAMPLE = VectorLayout("optical_flow_sample", _header() + [
    Field("flow_rate", 2, "rad/s", "raw line-of-sight rate along image x (body forward) and y (body left), "
          "translation and camera rotation included (systems.optical_flow)", labels=("x", "y")),
    Field("velocity_body", 2, "m/s", "compensated planar body velocity (forward, left)", labels=("forward", "left")),
    Field("velocity_covariance_body", 4, "m^2/s^2", "compensated velocity covariance (row-major 2x2)",
          labels=("ff", "fl", "lf", "ll")),
    Field("ground_distance_m", 1, "m", "slant range along the boresight to the plane"),
    Field("ground_distance_variance_m2", 1, "m^2", "slant range variance"),
    Field("integration_time_s", 1, "s", "flow integration interval"),
    Field("quality", 1, "1", "feature quality in [0, 1]"),
])

FLAT_REFERENCE = VectorLayout("flat_reference", [
    Field("position_world", 3, "m", "reference position, ENU"),
    Field("velocity_world", 3, "m/s", "reference velocity, ENU"),
    Field("acceleration_world", 3, "m/s^2", "reference (kinematic) acceleration, ENU"),
    Field("heading", 4, "1", "yaw-only reference attitude, Hamilton [w, x, y, z] body to world"),
])
"""The differentially flat reference a planner gives a multirotor controller (13)."""

ARMED = VectorLayout("armed", [Field("armed", 1, "1", "1 when armed (> 0.5), 0 otherwise")])
"""An arming flag (1): the mission's schedule to the controllers and stabilizers."""


def rotor_command_layout(n: int) -> VectorLayout:
    """The ``rotor_command`` record: n normalised rotor speed commands in [0, 1], command order 1..n."""
    return VectorLayout("rotor_command", [
        Field("rotor_command", n, "1", "normalised rotor speed command in [0, 1] (1 = omega_max)",
              tuple(str(i + 1) for i in range(n)))])


NAVIGATION_ESTIMATE = VectorLayout("navigation_estimate", _header() + [
    Field("position_world", 3, "m", "ENU"),
    Field("velocity_world", 3, "m/s", "ENU"),
    Field("acceleration_world", 3, "m/s^2", "ENU, gravity included (kinematic acceleration)"),
    Field("attitude", 4, "1", "Hamilton quaternion [w, x, y, z], body to world, w >= 0"),
    _matrix("rotation_world_body", "1", "body-to-world rotation matrix R(q)"),
    Field("euler_rpy", 3, "rad", "roll, pitch, yaw of the B321 decomposition", labels=("roll", "pitch", "yaw")),
    Field("angular_velocity_body", 3, "rad/s", "FLU body frame"),
    Field("angular_velocity_world", 3, "rad/s", "ENU: R omega_body"),
])


def navigation_estimate(timestamp_s, position_world, velocity_world, acceleration_world, attitude,
                        angular_velocity_body, valid: bool = True, sequence: int = 0) -> np.ndarray:
    """A packed :data:`NAVIGATION_ESTIMATE` whose quaternion, matrix and Euler angles agree.

    ``attitude`` is normalised and given the canonical sign ``w >= 0``; the matrix is
    ``R(q)``, the Euler angles its B321 (yaw, pitch, roll) decomposition ordered
    (roll, pitch, yaw), and the world angular velocity ``R omega_body``. Any scalar type (float, AutoDiffXd).
    """
    q = quaternion.canonical(quaternion.normalize(attitude))
    R = quaternion.to_matrix(q)
    yaw, pitch, roll = rotations.euler.from_matrix(R, "B321")
    w = np.asarray(angular_velocity_body)
    return NAVIGATION_ESTIMATE.pack(
        timestamp_s=timestamp_s, valid=1.0 if valid else 0.0, sequence=sequence,
        position_world=position_world, velocity_world=velocity_world, acceleration_world=acceleration_world,
        attitude=q, rotation_world_body=R.ravel(), euler_rpy=[roll, pitch, yaw],
        angular_velocity_body=w, angular_velocity_world=R @ w,
    )


def is_new_sample(record, last_sequence: float) -> bool:
    """True when the packed ``record`` (any layout of this module) is a valid sample not yet fused.

    A consumer keeps the ``sequence`` of the last record it looked at and fuses
    ``record`` once: when its sequence differs from ``last_sequence`` and it is
    ``valid`` (a frozen sensor repeats its sequence; a dropout advances it with
    ``valid = 0``).
    """
    return record[SEQUENCE_INDEX] != last_sequence and record[VALID_INDEX] > 0.5
