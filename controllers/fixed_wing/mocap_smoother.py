"""The mocap smoother of a fixed-wing outer loop: pose samples in, a smoothed flight state out (cubs2.md §4.3).

Reference: the state estimator of ``Vehicles/Cubs2/OuterLoopComponents.mo`` of CogniPilot/modelica_models.
An alpha-beta style blend with prediction, run once per tick on a (possibly repeated) pose sample
(:class:`Measurement`: ENU position, B321 Euler angles, ENU velocity, FLU body rate):

* freshness ``w_m`` in [0, 1] from the motion since the previous sample (0 for a repeated packet:
  prediction only);
* prediction ``p + dt v`` and ``wrap(e + dt w)``, innovations capped at ``dt`` times the correction
  limits, corrected with ``alpha_f w_m``;
* velocity and rate low-passed with ``alpha_v w_m`` and ``alpha_f w_m``;
* speed, flight-path angle ``asin(v_z / |v|)`` and a low-passed acceleration (``alpha_a``) from
  the new velocity.

The blend weights are ``alpha = 1 - exp(-2 pi f_c dt)`` (:func:`blend_weight`). The record carries
no defaults: an aircraft supplies them (the CUBS2 set is :mod:`vehicles.cubs2.gains`). Everything
is pure and float only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from geometry import checks
from geometry._scalar import clip, wrap_angle
from geometry.checks import NONNEGATIVE, POSITIVE


def blend_weight(cutoff_hz: float, period_s: float) -> float:
    """``1 - exp(-2 pi f dt)``: the low-pass blend weight of a cutoff at ``period_s``."""
    return 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * period_s)


@dataclass(frozen=True)
class EstimatorParameters:
    """The mocap smoother's settings (cubs2.md §4.3; immutable)."""

    sample_period_s: float
    """dt (s), > 0."""
    filter_cutoff_hz: float
    """Position, attitude and rate blend cutoff (Hz), >= 0 (alpha_f = 0.715390 at 10 Hz and 0.02 s)."""
    velocity_cutoff_hz: float
    """Velocity blend cutoff (Hz), >= 0."""
    acceleration_cutoff_hz: float
    """Acceleration low-pass cutoff (Hz), >= 0."""
    freshness_distance_m: float
    """A sample counts as fresh (weight 1) once its motion measure reaches this (m), > 0."""
    attitude_freshness_length_m: float
    """Length L turning angle changes into the motion measure (m), >= 0."""
    position_correction_speed_limit_m_s: float
    """Position innovation accepted per second (m/s), >= 0 (times dt per tick)."""
    attitude_correction_rate_limit_rad_s: float
    """Attitude innovation accepted per second (rad/s), >= 0 (times dt per tick)."""

    def __post_init__(self):
        checks.validate_fields(self, {
            "sample_period_s": (POSITIVE, "s"), "filter_cutoff_hz": (NONNEGATIVE, "Hz"),
            "velocity_cutoff_hz": (NONNEGATIVE, "Hz"), "acceleration_cutoff_hz": (NONNEGATIVE, "Hz"),
            "freshness_distance_m": (POSITIVE, "m"), "attitude_freshness_length_m": (NONNEGATIVE, "m"),
            "position_correction_speed_limit_m_s": (NONNEGATIVE, "m/s"),
            "attitude_correction_rate_limit_rad_s": (NONNEGATIVE, "rad/s")})
        dt = self.sample_period_s
        object.__setattr__(self, "_weights", (blend_weight(self.filter_cutoff_hz, dt),
                                              blend_weight(self.velocity_cutoff_hz, dt),
                                              blend_weight(self.acceleration_cutoff_hz, dt)))

    @property
    def weights(self) -> tuple[float, float, float]:
        """``(alpha_f, alpha_v, alpha_a)``."""
        return self._weights


class Measurement(NamedTuple):
    """One pose sample: the reference's ``position_m``, ``euler_rad``, ``velocity_m_s``, ``eulerRate_rad_s``."""

    position_m: tuple
    """ENU position (m)."""
    euler_rad: tuple
    """(roll, pitch, yaw), B321 (rad; pitch positive nose-down)."""
    velocity_m_s: tuple
    """ENU world velocity (m/s)."""
    rate_rad_s: tuple
    """The FLU body gyro (rad/s); the reference calls it ``eulerRate`` and integrates it as Euler rates."""


ZERO_MEASUREMENT = Measurement((0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3)


class FlightState(NamedTuple):
    """The estimate (the reference's ``FlightState``)."""

    position_m: tuple
    euler_rad: tuple
    velocity_m_s: tuple
    speed: float
    """|v| (m/s)."""
    flight_path_angle: float
    """asin(v_z / |v|) (rad), positive climbing."""
    acceleration_m_s2: float
    """Low-passed rate of change of the speed (m/s^2)."""
    euler_rate_rad_s: tuple
    """The smoothed rate input (rad/s, body gyro)."""


ZERO_FLIGHT_STATE = FlightState((0.0,) * 3, (0.0,) * 3, (0.0,) * 3, 0.0, 0.0, 0.0, (0.0,) * 3)


class EstimatorState(NamedTuple):
    """The smoother's memory between ticks."""

    estimate: FlightState
    previous: Measurement
    """The previous *measurement* (for the freshness test and the deltas)."""
    measurement_weight: float
    """w_m of the latest tick: 0 for a repeated packet, 1 for a fresh one."""


def estimator_initial_state() -> EstimatorState:
    """All zero, as in the reference (a start away from the origin converges in about 0.4-0.8 s)."""
    return EstimatorState(ZERO_FLIGHT_STATE, ZERO_MEASUREMENT, 0.0)


def _norm3(a, b, c) -> float:
    return math.sqrt(a * a + b * b + c * c)


def estimator_step(params: EstimatorParameters, state: EstimatorState, m: Measurement) -> EstimatorState:
    """One tick of the mocap smoother (cubs2.md §4.3 steps 1-8); pure.

    Freshness ``w_m = clip((|dp| + L|de| + dt|dv| + dt L|dw|) / d_fresh, 0, 1)`` against the
    previous measurement; prediction ``p + dt v`` and ``wrap_angle(e + dt w)``; innovations capped at
    ``dt`` times the correction limits; corrections ``alpha_f w_m``; velocity and rate low-passed
    with ``alpha_v w_m`` and ``alpha_f w_m``; speed, flight-path angle and the low-passed
    acceleration from the new velocity.
    """
    p = params
    dt = p.sample_period_s
    a_f, a_v, a_a = p._weights
    est, prev = state.estimate, state.previous
    pm, em, vm, wm = m
    dp = [pm[i] - prev.position_m[i] for i in range(3)]
    de = [wrap_angle(em[i] - prev.euler_rad[i]) for i in range(3)]
    dv = [vm[i] - prev.velocity_m_s[i] for i in range(3)]
    dw = [wm[i] - prev.rate_rad_s[i] for i in range(3)]
    length = p.attitude_freshness_length_m
    motion = _norm3(*dp) + length * _norm3(*de) + dt * _norm3(*dv) + dt * length * _norm3(*dw)
    w_m = clip(motion / p.freshness_distance_m, 0.0, 1.0)

    p_pred = [est.position_m[i] + dt * est.velocity_m_s[i] for i in range(3)]
    e_pred = [wrap_angle(est.euler_rad[i] + dt * est.euler_rate_rad_s[i]) for i in range(3)]
    nu_p = [pm[i] - p_pred[i] for i in range(3)]
    nu_e = [wrap_angle(em[i] - e_pred[i]) for i in range(3)]
    w_p = clip(p.position_correction_speed_limit_m_s * dt / max(_norm3(*nu_p), 1e-12), 0.0, 1.0)
    w_e = clip(p.attitude_correction_rate_limit_rad_s * dt / max(_norm3(*nu_e), 1e-12), 0.0, 1.0)
    kp, ke = a_f * w_m * w_p, a_f * w_m * w_e
    position = tuple(p_pred[i] + kp * nu_p[i] for i in range(3))
    euler = tuple(wrap_angle(e_pred[i] + ke * nu_e[i]) for i in range(3))
    kv, kw = a_v * w_m, a_f * w_m
    velocity = tuple(kv * vm[i] + (1.0 - kv) * est.velocity_m_s[i] for i in range(3))
    rate = tuple(kw * wm[i] + (1.0 - kw) * est.euler_rate_rad_s[i] for i in range(3))
    speed = _norm3(*velocity)
    gamma = math.asin(clip(velocity[2] / max(speed, 1e-5), -1.0, 1.0))
    a_raw = (speed - est.speed) / dt
    accel = a_a * a_raw + (1.0 - a_a) * est.acceleration_m_s2
    estimate = FlightState(position, euler, velocity, speed, gamma, accel, rate)
    return EstimatorState(estimate, Measurement(tuple(pm), tuple(em), tuple(vm), tuple(wm)), w_m)
