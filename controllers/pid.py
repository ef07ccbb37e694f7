"""A sampled PID with back-calculation anti-windup: the pure step, its records and a LeafSystem.

Reference: ``Control/pidTransition.mo`` and ``Control/PidController.mo`` of
CogniPilot/modelica_models (cubs2.md §4.2 defaults, §4.5 step 6). One step at the sample
period ``Ts``, from the state ``(I, e_prev, d_prev)`` and the previously *applied* command::

    e       = setpoint - measurement
    d       = d_prev + w_d ((e - e_prev)/Ts - d_prev)      (w_d = 1: the raw difference)
    u       = Kp e + I + Kd d                                (unconstrained)
    command = clip(u, command_min, command_max)
    preview = clip(Kp e + Kd d, command_min, command_max)   (the integral-free part)
    I_next  = clip(I + Ki e Ts + c_tr (applied_prev - u), -I_lim, I_lim)

Anti-windup is twofold: the integral is clamped to ``+-integral_limit``, and the tracking term
``c_tr (applied_prev - u)`` with ``c_tr = Ts / tracking_time_s`` bleeds the integral toward
what the actuator actually delivered (``applied_prev``: the previous command after any
downstream saturation or override; :class:`SampledPid` uses its own previous command). Note
the reference's order, kept for parity: the tracking term compares the *previous* applied
command with the *current* unconstrained one.

The derivative weight is ``w_d = 1`` for ``derivative_cutoff_hz = 0`` (the reference's "raw
derivative") and ``w_d = 1 - exp(-2 pi f_c Ts)`` otherwise (a first-order low pass of the
difference quotient; the reference's formula for ``w_d`` was not read, this is the blend it
uses for its other filters, cubs2.md §4.3).

Shapes: all-scalar parameters give a single-channel PID on floats (the fast path). Otherwise
the gains are ``(m, n)`` matrices mapping ``n`` errors to ``m`` commands (a 1-D gain of length
``n`` is the diagonal matrix, a scalar gain next to square matrices is ``scalar * I``), and the
integral limit and command limits are scalars or ``(m,)`` vectors. The integral lives in
command space (``m``), the error and its derivative in error space (``n``).

Bad input raises ``ValueError`` naming the field: gains of the wrong shape, a non-positive
sample period or tracking time, a tracking time shorter than the period (``c_tr > 1``), a
negative integral limit or cutoff, ``command_max < command_min``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from geometry import checks
from geometry._scalar import clip


def _as_array(owner: str, name: str, value) -> np.ndarray:
    return checks.finite_array(f"{owner}.{name}", value)


@dataclass(frozen=True, eq=False)
class PidParameters:
    """Gains, limits and timing of a sampled PID (immutable; defaults of ``Control.PidParameters``)."""

    kp: object = 0.0
    """Proportional gain: scalar, (n,) diagonal or (m, n) matrix (command units per error unit)."""
    ki: object = 0.0
    """Integral gain (command units per error unit per second); same shape rules as ``kp``."""
    kd: object = 0.0
    """Derivative gain (command units per error unit per 1/s); same shape rules as ``kp``."""
    sample_period_s: float = 0.02
    """Sample period Ts (s), > 0."""
    integral_limit: object = 1.0
    """Clamp of the integral state, ``|I| <= integral_limit`` (command units), >= 0; scalar or (m,)."""
    command_min: object = -1.0
    """Lower command limit (command units); scalar or (m,)."""
    command_max: object = 1.0
    """Upper command limit (command units), >= command_min; scalar or (m,)."""
    tracking_time_s: float = 0.1
    """Back-calculation time constant (s), >= sample_period_s: ``c_tr = Ts / tracking_time_s`` in (0, 1]."""
    derivative_cutoff_hz: float = 0.0
    """Derivative low-pass cutoff (Hz), >= 0; 0 uses the raw difference quotient."""
    scalar: bool = field(init=False)
    """True when every gain and limit is a scalar: the step then runs on plain floats."""
    shape: tuple[int, int] = field(init=False)
    """(m, n): commands by errors ((1, 1) for a scalar PID)."""
    tracking_gain: float = field(init=False)
    """c_tr = Ts / tracking_time_s (1)."""
    derivative_weight: float = field(init=False)
    """w_d in (0, 1] (1)."""

    def __post_init__(self):
        owner = "PidParameters"
        ts = checks.positive(f"{owner}.sample_period_s", self.sample_period_s, "s")
        tt = checks.positive(f"{owner}.tracking_time_s", self.tracking_time_s, "s")
        if tt < ts:
            raise ValueError(
                f"{owner}.tracking_time_s must be >= sample_period_s = {ts:g} s (tracking gain Ts/T <= 1), got {tt:g}")
        fc = checks.nonnegative(f"{owner}.derivative_cutoff_hz", self.derivative_cutoff_hz, "Hz")
        object.__setattr__(self, "sample_period_s", ts)
        object.__setattr__(self, "tracking_time_s", tt)
        object.__setattr__(self, "derivative_cutoff_hz", fc)
        object.__setattr__(self, "tracking_gain", ts / tt)
        object.__setattr__(self, "derivative_weight", 1.0 if fc == 0.0 else 1.0 - math.exp(-2.0 * math.pi * fc * ts))

        names_gain = ("kp", "ki", "kd")
        names_limit = ("integral_limit", "command_min", "command_max")
        raw = {name: _as_array(owner, name, getattr(self, name)) for name in names_gain + names_limit}
        if all(a.ndim == 0 for a in raw.values()):
            values = {name: float(a) for name, a in raw.items()}
            shape = (1, 1)
            object.__setattr__(self, "scalar", True)
        else:
            shape = self._matrix_shape(owner, raw, names_gain)
            m, n = shape
            values = {}
            for name in names_gain:
                a = raw[name]
                if a.ndim == 0:
                    if m != n and float(a) != 0.0:
                        raise ValueError(f"{owner}.{name}: a scalar gain needs square gains (scalar * I); "
                                         f"the other gains are {m} x {n}, so give {name} as an {m} x {n} matrix")
                    a = float(a) * np.eye(m, n)
                elif a.ndim == 1:
                    a = np.diag(a)
                if a.shape != shape:
                    raise ValueError(f"{owner}.{name} must be {m} x {n} (like the other gains), got shape {a.shape}")
                values[name] = a
            for name in names_limit:
                a = raw[name]
                if a.ndim == 0:
                    a = np.full(m, float(a))
                if a.shape != (m,):
                    raise ValueError(f"{owner}.{name} must be a scalar or a vector of {m} (one per command), "
                                     f"got shape {a.shape}")
                values[name] = a
            object.__setattr__(self, "scalar", False)
        object.__setattr__(self, "shape", shape)
        lim, lo, hi = (values[name] for name in names_limit)
        if np.any(np.asarray(lim) < 0.0):
            raise ValueError(f"{owner}.integral_limit must be >= 0, got {self.integral_limit!r}")
        if np.any(np.asarray(hi) < np.asarray(lo)):
            raise ValueError(f"{owner}.command_max must be >= command_min, got command_min = {self.command_min!r}, "
                             f"command_max = {self.command_max!r} (limits in the wrong order)")
        for name, value in values.items():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, name, value)

    @staticmethod
    def _matrix_shape(owner, raw, names_gain) -> tuple[int, int]:
        shape = None
        for name in names_gain:
            a = raw[name]
            if a.ndim > 2:
                raise ValueError(f"{owner}.{name} must be a scalar, a vector or a matrix, got shape {a.shape}")
            s = (a.size, a.size) if a.ndim == 1 else (a.shape if a.ndim == 2 else None)
            if s is None:
                continue
            if s[0] == 0 or s[1] == 0:
                raise ValueError(f"{owner}.{name} must not be empty, got shape {a.shape}")
            if shape is not None and s != shape:
                raise ValueError(f"{owner}.{name} has shape {a.shape} but another gain is {shape[0]} x {shape[1]}")
            shape = s
        if shape is None:  # only the limits are vectors: m = n = their length
            sizes = {raw[name].size for name in raw if raw[name].ndim == 1}
            if len(sizes) != 1:
                raise ValueError(f"{owner}: vector limits of different lengths {sorted(sizes)}")
            shape = (sizes.pop(),) * 2
        return shape


class PidState(NamedTuple):
    """The PID memory between samples: floats for a scalar PID, arrays otherwise."""

    integral: object
    """I (command units; m)."""
    previous_error: object
    """e of the previous sample (error units; n)."""
    previous_derivative: object
    """d of the previous sample (error units per s; n)."""


class PidResult(NamedTuple):
    """One step's outputs."""

    command: object
    """clip(u, command_min, command_max)."""
    unconstrained: object
    """u = Kp e + I + Kd d (before the clip; what TECS-style callers add their feedforward to)."""
    preview: object
    """clip(Kp e + Kd d, command_min, command_max): the integral-free command."""
    error: object
    """e = setpoint - measurement."""
    derivative: object
    """d, the (filtered) error rate."""


def initial_state(params: PidParameters) -> PidState:
    """The all-zero memory (the reference's start values)."""
    if params.scalar:
        return PidState(0.0, 0.0, 0.0)
    m, n = params.shape
    return PidState(np.zeros(m), np.zeros(n), np.zeros(n))


def step(params: PidParameters, state: PidState, setpoint, measurement, previous_applied) -> tuple[PidResult, PidState]:
    """One sample of the PID (module docstring): ``(result, next_state)``; pure."""
    if params.scalar:
        return _step_scalar(params, state, float(setpoint), float(measurement), float(previous_applied))
    m, n = params.shape
    e = np.asarray(setpoint, dtype=float).reshape(n) - np.asarray(measurement, dtype=float).reshape(n)
    ts = params.sample_period_s
    d = state.previous_derivative + params.derivative_weight * ((e - state.previous_error) / ts
                                                                - state.previous_derivative)
    pd = params.kp @ e + params.kd @ d
    u = pd + state.integral
    lo, hi, lim = params.command_min, params.command_max, params.integral_limit
    applied = np.asarray(previous_applied, dtype=float).reshape(m)
    integral = np.clip(state.integral + params.ki @ e * ts + params.tracking_gain * (applied - u), -lim, lim)
    result = PidResult(np.clip(u, lo, hi), u, np.clip(pd, lo, hi), e, d)
    return result, PidState(integral, e, d)


def _step_scalar(params, state, setpoint, measurement, applied):
    e = setpoint - measurement
    ts = params.sample_period_s
    d_prev = state.previous_derivative
    d = d_prev + params.derivative_weight * ((e - state.previous_error) / ts - d_prev)
    pd = params.kp * e + params.kd * d
    u = pd + state.integral
    lo, hi, lim = params.command_min, params.command_max, params.integral_limit
    integral = clip(state.integral + params.ki * e * ts + params.tracking_gain * (applied - u), -lim, lim)
    return PidResult(clip(u, lo, hi), u, clip(pd, lo, hi), e, d), PidState(integral, e, d)


class SampledPid(LeafSystem):
    """A sampled PID as a Drake system (float only).

    ::

        setpoint    (n) ──▶ ┌────────────┐
        measurement (n) ──▶ │ SampledPid │ ──▶ command (m)
        applied     (m) ──▶ └────────────┘     (optional input)

    .. pydrake_system::

        name: SampledPid
        input_ports:
        - setpoint
        - measurement
        - applied
        output_ports:
        - command

    One periodic discrete update every ``params.sample_period_s`` (offset 0, so the first
    sample is at t = 0) runs :func:`step`; the discrete state is two groups, the memory
    ``[I (m), e_prev (n), d_prev (n)]`` and the ``command`` (m) (zeros at start), and
    ``command`` is a state output port of the second, so the output is the command of the
    latest sample (zero-order hold) and the system has no direct feedthrough. The
    previously applied command is the ``applied`` input when connected (e.g. the value
    after a downstream saturation or a mode switch), otherwise the system's own previous
    command. Units are the caller's.
    """

    def __init__(self, params: PidParameters):
        super().__init__()
        if not isinstance(params, PidParameters):
            raise ValueError(f"params must be a PidParameters, got {type(params).__name__}: {params!r}")
        self.params = params
        m, n = params.shape
        self._m, self._n = m, n
        self.setpoint_port = self.DeclareVectorInputPort("setpoint", n)
        self.measurement_port = self.DeclareVectorInputPort("measurement", n)
        self.applied_port = self.DeclareVectorInputPort("applied", m)
        self._memory_index = self.DeclareDiscreteState(BasicVector(np.zeros(m + 2 * n)))
        self._command_index = self.DeclareDiscreteState(BasicVector(np.zeros(m)))
        self.DeclarePeriodicDiscreteUpdateEvent(params.sample_period_s, 0.0, self._update)
        self.command_port = self.DeclareStateOutputPort("command", self._command_index)

    def _update(self, context, discrete_state):
        m, n = self._m, self._n
        x = context.get_discrete_state(self._memory_index).get_value()
        last = context.get_discrete_state(self._command_index).get_value()
        applied = self.applied_port.Eval(context) if self.applied_port.HasValue(context) else last
        sp = self.setpoint_port.Eval(context)
        meas = self.measurement_port.Eval(context)
        if self.params.scalar:
            state = PidState(float(x[0]), float(x[1]), float(x[2]))
            r, s = step(self.params, state, sp[0], meas[0], applied[0])
            memory, command = [s.integral, s.previous_error, s.previous_derivative], [r.command]
        else:
            state = PidState(x[:m], x[m:m + n], x[m + n:m + 2 * n])
            r, s = step(self.params, state, sp, meas, applied)
            memory, command = np.concatenate([s.integral, s.previous_error, s.previous_derivative]), r.command
        discrete_state.get_mutable_vector(self._memory_index).SetFromVector(np.asarray(memory, dtype=float))
        discrete_state.get_mutable_vector(self._command_index).SetFromVector(np.asarray(command, dtype=float))
