"""OnboardStabilizerSurrogate: a **simulation fixture** standing in for the unavailable CUBS2 stabilizer.

Reference: ``Vehicles/Cubs2/OnboardStabilizerSurrogate.mo`` of CogniPilot/modelica_models
(cubs2.md §5). The real aircraft flies the outer loop's pilot-style sticks through a proprietary
onboard stabilizer that this project does not have. This module is a deliberately approximate,
proportional-only stand-in: no integrators, no modes, not flight code. **Results obtained through
it verify the outer loop and the boundary it assumes (stick in, stabilised attitude out), nothing
more; they do not qualify the real stabilizer.**

The law (:func:`surrogate_law`), with the sticks ``s = (roll, pitch, yaw, throttle)``, the armed
level ``a = clip(armed, 0, 1)`` and the airspeed ``V``:

1. nose-down authority ``c = clip((V - V_lo)/(V_hi - V_lo), 0, 1)`` (reference ``c_auth``,
   "nose-up authority": it fades the *positive* pitch stick, which is nose-*down*, see below);
2. attitude setpoints ``phi_sp = a clip(phi_max s1, +-phi_max)`` and
   ``theta_sp = a clip(theta_max (min(s2, 0) + c max(s2, 0)), +-theta_max)``;
3. low-speed protection ``w = clip((V_lo - V)/V_blend, 0, 1)``,
   ``theta_prot = -k_prot max(V_lo - V, 0)`` (reference ``theta_dive``: negative B321 pitch is
   nose-*up*) and ``theta_eff = theta_sp + w (min(theta_sp, theta_prot) - theta_sp)``;
4. tilt-rate setpoint (``Control.tiltRateSetpoint``): the desired world-up in body axes
   ``d = (-sin theta_eff, cos theta_eff sin phi_sp, cos theta_eff cos phi_sp)`` (row 3 of
   ``Rz(0) Ry(theta_eff) Rx(phi_sp)``), ``e = up_body x d``, ``p_sp = clip(-K_phi e1, +-p_max)``,
   ``q_sp = clip(K_theta e2, +-q_max)``; this drives the B321 (roll, pitch) toward
   ``(phi_sp, theta_eff)``, with a standing error wherever a trim elevator is needed (P only);
5. yaw-rate setpoint ``r_sp = r_max s3`` (the rudder is a yaw-rate damper);
6. rate errors against ``(omega_x, -omega_y, omega_z)`` (roll, nose-up and yaw rates) and the
   surfaces ``a (clip(k_p err1, +-1), clip(k_q err2, +-1), clip(k_r err3, +-1), clip(s4, 0, 1))``,
   i.e. the plant's ``controls`` ``[aileron, elevator, rudder, throttle]``.

**Pitch sign** (cubs2.md §3, settled by ``tests/vehicles/test_cubs2_surrogate.py``): angles are
B321 in ENU/FLU, where a positive pitch is nose-**down**. A positive pitch stick therefore asks
for the nose to go down (negative elevator, the nose drops in simulation); a negative stick
pulls the nose up. The reference's names ("nose-up authority", "protective dive") read the
other way; the math is kept exactly, the parameters here are named by what they do.

Scaling the outer loop does not know about (kept): full roll stick is 0.9 rad here (the outer
loop assumes 45 deg), full pitch stick 0.45 rad (the outer loop assumes 30 deg).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from geometry import checks
from geometry._scalar import clip
from geometry.checks import FINITE, NONNEGATIVE, POSITIVE
from systems import rigid_body as rb
from systems.layouts import Field, VectorLayout
from vehicles.templates.fixed_wing import CONTROLS

from . import surrogate_kernel
from .outer_loop import PILOT_COMMAND

AIRSPEED_EPS_M_S = 1e-6
"""Added to |v_body| for the airspeed, as the plant's ``air_data`` does (no wind)."""


@dataclass(frozen=True)
class SurrogateParameters:
    """Gains and limits of the surrogate (reference names in the field docs; immutable)."""

    max_roll_setpoint_rad: float = 0.90
    """Roll setpoint at full roll stick (rad), >= 0 (``phi_sp_max``)."""
    max_pitch_setpoint_rad: float = 0.45
    """Pitch setpoint at full pitch stick (rad, B321), >= 0 (``theta_sp_max``)."""
    max_yaw_rate_rad_s: float = 1.0
    """Yaw-rate setpoint at full yaw stick (rad/s) (``yaw_rate_max``)."""
    roll_tilt_gain: float = 5.0
    """Tilt error to roll-rate setpoint (1/s) (``Kp_phi``)."""
    pitch_tilt_gain: float = 5.0
    """Tilt error to nose-up-rate setpoint (1/s) (``Kp_theta``)."""
    max_roll_rate_rad_s: float = 4.0
    """Roll-rate setpoint limit (rad/s), >= 0 (``p_rate_max``)."""
    max_pitch_rate_rad_s: float = 2.5
    """Nose-up-rate setpoint limit (rad/s), >= 0 (``q_rate_max``)."""
    rate_gains: tuple = (0.45, 0.55, 0.40)
    """Rate error to aileron, elevator, rudder (s/rad) (``rateGain``)."""
    protection_speed_low_m_s: float = 2.6
    """Below it the protection blends in and the nose-down stick has no authority (m/s) (``v_prot_lo``)."""
    protection_speed_high_m_s: float = 3.6
    """Full nose-down stick authority from here (m/s), > protection_speed_low_m_s (``v_prot_hi``)."""
    protection_pitch_slope_rad_per_m_s: float = 0.06
    """Nose-up protection pitch per m/s below protection_speed_low_m_s (rad s/m) (``dive_slope``)."""
    protection_blend_speed_m_s: float = 0.2
    """Speed band over which the protection blends in (m/s), > 0 (``protectionBlendSpeed``)."""
    sample_period_s: float = 0.005
    """Hold period of :class:`OnboardStabilizerSurrogate` (s), > 0 (cubs2.md §6's assumed 200 Hz)."""

    def __post_init__(self):
        owner = "SurrogateParameters"
        checks.validate_fields(self, {
            "max_roll_setpoint_rad": (NONNEGATIVE, "rad"), "max_pitch_setpoint_rad": (NONNEGATIVE, "rad"),
            "max_yaw_rate_rad_s": (FINITE, "rad/s"), "roll_tilt_gain": (FINITE, "1/s"),
            "pitch_tilt_gain": (FINITE, "1/s"), "max_roll_rate_rad_s": (NONNEGATIVE, "rad/s"),
            "max_pitch_rate_rad_s": (NONNEGATIVE, "rad/s"), "protection_speed_low_m_s": (FINITE, "m/s"),
            "protection_speed_high_m_s": (FINITE, "m/s"), "protection_pitch_slope_rad_per_m_s": (FINITE, "rad s/m"),
            "protection_blend_speed_m_s": (POSITIVE, "m/s"), "sample_period_s": (POSITIVE, "s")})
        gains = checks.finite_array(f"{owner}.rate_gains", self.rate_gains)
        if gains.shape != (3,):
            raise ValueError(f"{owner}.rate_gains must be 3 gains (aileron, elevator, rudder; s/rad), "
                             f"got shape {gains.shape}")
        object.__setattr__(self, "rate_gains", tuple(gains.tolist()))
        if not self.protection_speed_high_m_s > self.protection_speed_low_m_s:
            raise ValueError(f"{owner}.protection_speed_high_m_s must be > protection_speed_low_m_s = "
                             f"{self.protection_speed_low_m_s:g} m/s, got {self.protection_speed_high_m_s:g}")


class SurrogateOutput(NamedTuple):
    """One evaluation of :func:`surrogate_law`."""

    controls: tuple
    """The plant's controls ``(aileron, elevator, rudder, throttle)`` (1)."""
    roll_setpoint: float
    """phi_sp (rad): the reference's ``attitudeCommand_rad[1]``."""
    pitch_setpoint: float
    """theta_sp (rad, B321, positive nose-down): ``attitudeCommand_rad[2]`` (not theta_eff)."""
    effective_pitch_setpoint: float
    """theta_eff (rad, B321) after the low-speed protection."""
    rate_setpoint: tuple
    """(p_sp, q_up_sp, r_sp): roll, nose-up and yaw rate setpoints (rad/s)."""


def tilt_rate_setpoint(up_body, roll_sp: float, pitch_sp: float, roll_gain: float, pitch_gain: float,
                       max_roll_rate: float, max_pitch_rate: float) -> tuple[float, float]:
    """``(p_sp, q_up_sp)`` driving world-up in body axes toward B321 ``(roll_sp, pitch_sp)`` (item 4)."""
    ux, uy, uz = map(float, up_body)
    cp = math.cos(pitch_sp)
    dx, dy, dz = -math.sin(pitch_sp), cp * math.sin(roll_sp), cp * math.cos(roll_sp)
    e1 = uy * dz - uz * dy
    e2 = uz * dx - ux * dz
    return (clip(-roll_gain * e1, -max_roll_rate, max_roll_rate),
            clip(pitch_gain * e2, -max_pitch_rate, max_pitch_rate))


def surrogate_law(params: SurrogateParameters, pilot_command, armed: float, gyro, up_body,
                  airspeed_m_s: float) -> SurrogateOutput:
    """The surrogate's map (module docstring) from sticks, armed level, FLU gyro (rad/s), up_body, V (m/s)."""
    s1, s2, s3, s4 = map(float, pilot_command)
    wx, wy, wz = map(float, gyro)
    v = float(airspeed_m_s)
    p = params
    a = clip(float(armed), 0.0, 1.0)
    v_lo, v_hi = p.protection_speed_low_m_s, p.protection_speed_high_m_s
    authority = clip((v - v_lo) / (v_hi - v_lo), 0.0, 1.0)
    phi_max, theta_max = p.max_roll_setpoint_rad, p.max_pitch_setpoint_rad
    phi_sp = a * clip(phi_max * s1, -phi_max, phi_max)
    theta_sp = a * clip(theta_max * (min(s2, 0.0) + authority * max(s2, 0.0)), -theta_max, theta_max)
    w_low = clip((v_lo - v) / p.protection_blend_speed_m_s, 0.0, 1.0)
    theta_prot = -p.protection_pitch_slope_rad_per_m_s * max(v_lo - v, 0.0)
    theta_eff = theta_sp + w_low * (min(theta_sp, theta_prot) - theta_sp)
    p_sp, q_sp = tilt_rate_setpoint(up_body, phi_sp, theta_eff, p.roll_tilt_gain, p.pitch_tilt_gain,
                                    p.max_roll_rate_rad_s, p.max_pitch_rate_rad_s)
    r_sp = p.max_yaw_rate_rad_s * s3
    ka, ke, kr = p.rate_gains
    controls = (a * clip(ka * (p_sp - wx), -1.0, 1.0), a * clip(ke * (q_sp + wy), -1.0, 1.0),
                a * clip(kr * (r_sp - wz), -1.0, 1.0), a * clip(s4, 0.0, 1.0))
    return SurrogateOutput(controls, phi_sp, theta_sp, theta_eff, (p_sp, q_sp, r_sp))


def vehicle_signals(state) -> tuple[tuple, tuple, float]:
    """``(gyro, up_body, airspeed)`` of a 13-entry rigid-body state: what the surrogate reads from the plant.

    ``gyro`` is the FLU body rate; ``up_body`` is row 3 of ``R(q)`` (world up in body axes,
    ``(2(xz - wy), 2(yz + wx), w^2 - x^2 - y^2 + z^2)``); ``airspeed = |v_body| + 1e-6`` (no wind).
    """
    s = state.tolist() if isinstance(state, np.ndarray) else list(state)
    u, v, w = s[3:6]
    qw, qx, qy, qz = s[6:10]
    up = (2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx), qw * qw - qx * qx - qy * qy + qz * qz)
    return (s[10], s[11], s[12]), up, math.sqrt(u * u + v * v + w * w) + AIRSPEED_EPS_M_S


ATTITUDE_COMMAND = VectorLayout("attitude_command", [
    Field("roll", 1, "rad", "phi_sp, B321 roll setpoint"),
    Field("pitch", 1, "rad", "theta_sp, B321 pitch setpoint (positive nose-down), before the low-speed protection"),
])
"""The surrogate's ``attitudeCommand_rad``."""


class OnboardStabilizerSurrogate(LeafSystem):
    """Simulation-only stand-in for the CUBS2 onboard stabilizer (see the module docstring; float only).

    ::

        pilot_command  (4) ──▶ ┌────────────────────────────┐ ──▶ controls         (4)
        armed          (1) ──▶ │ OnboardStabilizerSurrogate │ ──▶ attitude_command (2)
        vehicle_state (13) ──▶ └────────────────────────────┘

    .. pydrake_system::

        name: OnboardStabilizerSurrogate
        input_ports:
        - pilot_command
        - armed
        - vehicle_state
        output_ports:
        - controls
        - attitude_command

    Port attributes: ``pilot_command_port``, ``armed_port``, ``vehicle_state_port``,
    ``controls_port``, ``attitude_command_port``.

    Inputs: ``pilot_command`` (:data:`vehicles.cubs2.outer_loop.PILOT_COMMAND`: normalised
    sticks), ``armed`` (a level in [0, 1]; **optional**: unconnected means armed, 1.0) and
    ``vehicle_state`` (the plant's 13-entry ``state``, from which :func:`vehicle_signals` takes
    the FLU gyro, up_body and the airspeed). Every ``params.sample_period_s`` (0.005 s, offset 0)
    a periodic discrete update evaluates :func:`surrogate_law` and latches the result in two
    discrete-state groups, one per output; both outputs are state output ports (zero-order hold,
    zeros before the first sample at t = 0),
    so ``controls`` (:data:`vehicles.templates.fixed_wing.CONTROLS`) can feed the plant without
    an algebraic loop. The reference surrogate is continuous and cubs2.md §6 holds its output at 200 Hz;
    this system is that held fixture.

    Same-instant skew (architecture.md §7): every 4th hold sample coincides with a 50 Hz outer
    loop tick and, as a separate system, reads the *previous* tick's sticks; the reference
    fixture reads the new ones. The sticks therefore reach the surfaces 5 ms later than in the
    reference (one hold period). A fixture that needs the reference's same-instant order calls
    the outer loop's tick and :func:`surrogate_law` in one system.

    Hot path: each sample is one compiled call, :func:`vehicles.cubs2.surrogate_kernel.hold_sample`
    (:func:`vehicle_signals` and :func:`surrogate_law` with the same arithmetic, tested against them; about
    14 us per sample inside a mission, most of it the port reads and the two state writes).

    Not scalar-templated: it is a sampled fixture with discrete state, and Drake's ``Linearize``
    does not apply to its closed loop with the continuous plant anyway.
    """

    def __init__(self, params: SurrogateParameters = SurrogateParameters()):
        super().__init__()
        self.params = checks.instance_of("params", params, SurrogateParameters)
        self.pilot_command_port = PILOT_COMMAND.declare_input(self)
        self.armed_port = self.DeclareVectorInputPort("armed", 1)
        self.vehicle_state_port = self.DeclareVectorInputPort("vehicle_state", rb.STATE_SIZE)
        self._controls_index = self.DeclareDiscreteState(BasicVector(np.zeros(CONTROLS.size)))
        self._attitude_command_index = self.DeclareDiscreteState(BasicVector(np.zeros(ATTITUDE_COMMAND.size)))
        self.DeclarePeriodicDiscreteUpdateEvent(params.sample_period_s, 0.0, self._update)
        self._packed = surrogate_kernel.pack(self.params, AIRSPEED_EPS_M_S)
        self._sample = np.empty(CONTROLS.size + ATTITUDE_COMMAND.size)
        self.controls_port = self.DeclareStateOutputPort("controls", self._controls_index)
        self.attitude_command_port = self.DeclareStateOutputPort("attitude_command", self._attitude_command_index)

    def _update(self, context, discrete_state):
        # vehicle_signals and surrogate_law compiled into one call (surrogate_kernel, tested against them)
        armed = self.armed_port.Eval(context)[0] if self.armed_port.HasValue(context) else 1.0
        out = self._sample
        surrogate_kernel.hold_sample(self.vehicle_state_port.Eval(context), self.pilot_command_port.Eval(context),
                                     armed, self._packed, out)
        discrete_state.set_value(self._controls_index, out[:CONTROLS.size])
        discrete_state.set_value(self._attitude_command_index, out[CONTROLS.size:])
