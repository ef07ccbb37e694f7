"""Path following for a fixed-wing outer loop: curvature feed-forward plus course feedback, and the bank trim.

The law (not in the reference, whose guidance steers toward straight segments): given the
reference point of a planned path (from the path's projection: signed cross-track ``e`` positive
left of the path, path course ``chi_p``, curvature ``kappa`` positive left) and the ground
velocity ``(v_x, v_y)`` (ENU), with ``V = |v_xy|`` and the course ``chi = atan2(v_y, v_x)``:

* desired course ``chi_d = chi_p - atan(e / d_ct)``: a vector field toward the path whose
  correction is 45 deg at ``|e| = d_ct`` (the same shape as the reference's cross-track law);
* lateral acceleration ``a = V^2 kappa_ff + k_chi V wrap(chi_d - chi)`` (positive left), where
  ``kappa_ff`` is the path curvature previewed ``V t_preview`` ahead of the reference point
  (:class:`PathFollowingParameters`; the preview covers the bank loop's lag);
* bank command ``phi = -atan(a / g)``, a **B321 roll** (positive right wing down, so a left turn
  is a negative bank), clipped to the bank limit by the caller's roll shaping.

Near the path (small angles, curvature fed forward) the cross-track error obeys
``e'' + k_chi e' + (k_chi V / d_ct) e = 0``: natural frequency ``w = sqrt(k_chi V / d_ct)``,
damping ``k_chi / (2 w)``. The CUBS2 gains (:mod:`vehicles.cubs2.gains`) put ``w`` well below
the bank loop's bandwidth (see there).

:func:`bank_trim_step` is the outer loop's integral on the bank error: a stabilizer that is
proportional only (as the CUBS2 surrogate is) holds a bank short of its setpoint by the aileron it
needs divided by its loop gain; the trim adds ``I`` to the bank sent to the stabilizer, with
``I <- clip(I + k_i dt (phi_cmd - phi), +-I_max)``, frozen while the roll stick is saturated.

:func:`turn_yaw_stick` feeds the coordinated turn's yaw rate to a stabilizer whose rudder is a
yaw-rate damper (the CUBS2 surrogate's, which otherwise opposes every turn and leaves a sideslip
whose dihedral effect rolls the aircraft out).

Everything is pure and float only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from geometry import checks
from geometry._scalar import clip, wrap_angle
from geometry.checks import NONNEGATIVE, POSITIVE


@dataclass(frozen=True)
class PathFollowingParameters:
    """Gains of the path-following law and the bank trim (module docstring; immutable, no defaults)."""

    course_gain_1_s: float
    """k_chi (1/s), > 0: lateral acceleration per m/s of speed and rad of course error."""
    cross_track_distance_m: float
    """d_ct (m), > 0: the course correction is 45 deg at this cross-track error."""
    preview_time_s: float
    """t_preview (s), >= 0: how far ahead (in time at the current speed) the curvature is fed forward."""
    bank_trim_gain_1_s: float
    """k_i (1/s), >= 0: the bank trim's integral gain."""
    bank_trim_limit_rad: float
    """I_max (rad), >= 0: the bank trim's clamp."""
    turn_yaw_gain_s: float
    """Yaw stick per rad/s of the coordinated turn's yaw rate (s/rad), >= 0 (:func:`turn_yaw_stick`)."""
    gravity_m_s2: float
    """g (m/s^2), > 0."""

    def __post_init__(self):
        checks.validate_fields(self, {
            "course_gain_1_s": (POSITIVE, "1/s"), "cross_track_distance_m": (POSITIVE, "m"),
            "preview_time_s": (NONNEGATIVE, "s"), "bank_trim_gain_1_s": (NONNEGATIVE, "1/s"),
            "bank_trim_limit_rad": (NONNEGATIVE, "rad"), "turn_yaw_gain_s": (NONNEGATIVE, "s/rad"),
            "gravity_m_s2": (POSITIVE, "m/s^2")})


def desired_course(params: PathFollowingParameters, path_course: float, cross_track_m: float) -> float:
    """``chi_d = wrap(chi_p - atan(e / d_ct))`` (rad)."""
    return wrap_angle(path_course - math.atan(cross_track_m / params.cross_track_distance_m))


def bank_command(params: PathFollowingParameters, path_course: float, cross_track_m: float,
                 curvature_ff: float, velocity_m_s) -> tuple[float, float]:
    """``(phi, chi_d)``: the B321 bank command (rad, unclipped) and the desired course (rad)."""
    vx, vy = float(velocity_m_s[0]), float(velocity_m_s[1])
    speed = math.hypot(vx, vy)
    chi_d = desired_course(params, path_course, cross_track_m)
    course = math.atan2(vy, vx) if speed > 1e-9 else path_course
    lateral = speed * speed * curvature_ff + params.course_gain_1_s * speed * wrap_angle(chi_d - course)
    return -math.atan(lateral / params.gravity_m_s2), chi_d


def turn_yaw_stick(params: PathFollowingParameters, bank: float, speed_m_s: float) -> float:
    """The yaw stick of a coordinated turn at B321 bank ``bank`` (rad) and speed ``V`` (m/s):
    ``clip(k_yaw r, +-1)`` with the body yaw rate ``r = -g sin(bank) / V`` (positive left, ENU yaw sense)."""
    rate = -params.gravity_m_s2 * math.sin(bank) / max(float(speed_m_s), 1.0)
    return clip(params.turn_yaw_gain_s * rate, -1.0, 1.0)


def bank_trim_step(params: PathFollowingParameters, trim: float, bank_cmd: float, bank: float, dt: float,
                   saturated: bool) -> float:
    """The next bank trim (rad): integrate ``bank_cmd - bank`` unless the roll stick is saturated."""
    if saturated:
        return trim
    lim = params.bank_trim_limit_rad
    return clip(trim + params.bank_trim_gain_1_s * dt * (bank_cmd - bank), -lim, lim)
