"""A multirotor's cascaded flight controller: log-linear guidance, rate loop and allocation in one LeafSystem.

The README-era "ideal RTOS" composition of ``Vehicles/Rdd2/AvionicsSystem.mo`` without the
planner (rdd2.md §5): guidance (``GuidanceController`` in mission mode, the log-linear law
of :mod:`controllers.multirotor.log_linear`) and the rate task (``RateControlAllocator``,
:mod:`controllers.multirotor.rate_loop` and :mod:`controllers.multirotor.allocation`).
Generic: a vehicle supplies the three parameter sets (RDD2: :func:`vehicles.rdd2.controller.rdd2_controller`).

Scheduling (the choice, rdd2.md §5.4 and architecture.md §7)
-----------------------------------------------------------
Drake computes all simultaneous discrete updates from the pre-event context, so separate
guidance and rate LeafSystems ticking at the same instant would give the rate task the
previous guidance output for one rate tick. In the reference the law is algebraic and
sampled by the rate task, and only its integral runs on the guidance clock. So the
tasks run in data-flow order inside one LeafSystem on the rate tick (the base tick,
1 ms), all released at phase 0:

1. on guidance ticks (every ``N = guidance period / rate period`` base ticks; 5 ms = 5
   ticks, from t = 0): step the position integral (``dt`` = the guidance period), or
   reset it when disarmed;
2. every tick: evaluate the law on the current navigation input and reference
   (``hold_guidance=True`` evaluates it on guidance ticks only and holds thrust and rate
   command in between, a cheaper variant that the reference does not have);
3. every tick: rate loop with the navigation body rate as ``omega_meas`` (truth: the
   plant gyro; otherwise the estimator's published rate), moment limits, allocation.

Within the controller there is therefore no skew. What remains is outside it: an
estimator or a planner in its own LeafSystem that ticks at the same instant is read one
base tick late (1 ms); with truth feedback (continuous) there is none.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from systems.avionics import ARMED, FLAT_REFERENCE, NAVIGATION_ESTIMATE, rotor_command_layout

from .allocation import RotorAllocation
from . import cascade_kernel
from .log_linear import LOG_LINEAR_STATUS, LogLinearParameters
from .rate_loop import BODY_MOMENT, RateLoopParameters, armed_value

__all__ = ["CascadedController", "guidance_ratio"]


def guidance_ratio(guidance_period_s: float, rate_period_s: float) -> int:
    """``N = guidance / rate period``, an integer >= 1; ValueError naming both periods otherwise."""
    ratio = guidance_period_s / rate_period_s
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > 1e-9 * ratio:
        raise ValueError(
            f"log_linear.sample_period_s (guidance, {guidance_period_s} s) must be an integer multiple >= 1 of "
            f"rate_loop.sample_period_s (rate, {rate_period_s} s), got ratio {ratio:.9g}"
        )
    return n


class CascadedController(LeafSystem):
    """Guidance, rate loop and allocation scheduled on one base tick (see the module docstring).

    ::

        flat_reference ──────▶ ┌────────────────────┐ ──▶ rotor_command
        navigation_estimate ─▶ │ CascadedController │ ──▶ log_linear_status
        armed (optional) ────▶ └────────────────────┘ ──▶ body_moment

    .. pydrake_system::

        name: CascadedController
        input_ports:
        - flat_reference
        - navigation_estimate
        - armed
        output_ports:
        - rotor_command
        - log_linear_status
        - body_moment

    Port attributes: ``flat_reference_port``, ``navigation_estimate_port``, ``armed_port``,
    ``rotor_command_port``, ``log_linear_status_port``, ``body_moment_port``.

    Inputs: ``flat_reference`` (:data:`~controllers.multirotor.log_linear.FLAT_REFERENCE`,
    world ENU, m, m/s, m/s^2, heading quaternion), ``navigation_estimate``
    (:data:`systems.avionics.NAVIGATION_ESTIMATE`: position, velocity, attitude and the
    body rate are read) and ``armed`` (:data:`~controllers.multirotor.rate_loop.ARMED`;
    unconnected = armed). Discrete state (zero at start), one group of three blocks: the
    :data:`~controllers.multirotor.log_linear.LOG_LINEAR_STATUS` record (26), the limited
    body moment (3, N m) and the rotor commands (n), updated in place by the compiled
    :func:`~controllers.multirotor.cascade_kernel.tick`. One periodic update at the rate
    period (first at t = 0) runs the tasks in order. Outputs: ``rotor_command`` (n,
    normalised [0, 1], command order) is the held command when armed and 0 otherwise
    (the gate follows ``armed`` continuously, as the reference's rate task; the only
    feedthrough); ``log_linear_status`` (thrust N, body-rate command rad/s, the law's
    parts, the integral) and ``body_moment`` (N m, FLU) are the state's blocks.

    Disarmed, the integral is reset on every guidance tick (``resetIntegral = not
    armed``); the law and the allocation keep running. Only the mission mode of the
    reference's GuidanceController is implemented (no pilot modes or stick mapping).
    Float only: the tick runs the compiled kernel of :mod:`controllers.multirotor.cascade_kernel`
    (the same law as :func:`~controllers.multirotor.log_linear.log_linear_law`, the rate loop and
    the allocation); the closed-loop analysis linearises
    :class:`controllers.analysis.ContinuousCascade`, which calls the generic functions.
    """

    def __init__(self, log_linear: LogLinearParameters, rate_loop: RateLoopParameters,
                 allocation: RotorAllocation, hold_guidance: bool = False):
        super().__init__()
        for name, value, cls in (("log_linear", log_linear, LogLinearParameters),
                                 ("rate_loop", rate_loop, RateLoopParameters),
                                 ("allocation", allocation, RotorAllocation)):
            if not isinstance(value, cls):
                raise ValueError(f"{name} must be {cls.__name__}, got {type(value).__name__}")
        if not isinstance(hold_guidance, bool):
            raise ValueError(f"hold_guidance must be True or False, got {hold_guidance!r}")
        self.log_linear, self.rate_loop, self.allocation = log_linear, rate_loop, allocation
        self.hold_guidance = hold_guidance
        self.rate_period_s = rate_loop.sample_period_s
        self.guidance_period_s = log_linear.sample_period_s
        self.ratio = guidance_ratio(self.guidance_period_s, self.rate_period_s)
        n = allocation.rotor_count
        self.rotor_command_layout = rotor_command_layout(n)

        self.flat_reference_port = FLAT_REFERENCE.declare_input(self)
        self.navigation_estimate_port = NAVIGATION_ESTIMATE.declare_input(self)
        self.armed_port = ARMED.declare_input(self)
        moment_at = cascade_kernel.STATUS_SIZE
        command_at = moment_at + BODY_MOMENT.size
        self._status = slice(0, moment_at)
        self._moment = slice(moment_at, command_at)
        self._command = slice(command_at, command_at + n)
        self._state_group = self.DeclareDiscreteState(BasicVector(np.zeros(command_at + n)))
        self.DeclarePeriodicDiscreteUpdateEvent(self.rate_period_s, 0.0, self._update)
        state = self.discrete_state_ticket(self._state_group)
        self.rotor_command_port = self.rotor_command_layout.declare_output(
            self, self._calc_rotor_command, "rotor_command", {state, self.armed_port.ticket()})
        self.log_linear_status_port = LOG_LINEAR_STATUS.declare_output(
            self, self._state_block(self._status), LOG_LINEAR_STATUS.name, {state})
        self.body_moment_port = BODY_MOMENT.declare_output(self, self._state_block(self._moment), BODY_MOMENT.name,
                                                           {state})

        nav = NAVIGATION_ESTIMATE
        self._kernel_arguments = (
            nav.slice("position_world").start, nav.slice("velocity_world").start, nav.slice("attitude").start,
            nav.slice("angular_velocity_body").start, LOG_LINEAR_STATUS.slice("position_integral").start,
            *cascade_kernel.pack(log_linear, rate_loop, allocation))
        self._disarmed = np.zeros(n)

    def is_guidance_tick(self, time_s: float) -> bool:
        """Whether the base tick at ``time_s`` is also a guidance tick (phase 0: t = 0, N h, 2 N h, ...)."""
        return round(time_s / self.rate_period_s) % self.ratio == 0

    def _update(self, context, discrete_state):
        # The update buffer holds the current discrete state on entry (Drake copies it in): the law reads its
        # integral there, and with hold_guidance the held status between guidance ticks.
        guidance = self.is_guidance_tick(context.get_time())
        cascade_kernel.tick(
            self.navigation_estimate_port.Eval(context), self.flat_reference_port.Eval(context),
            discrete_state.get_mutable_value(self._state_group), guidance or not self.hold_guidance,
            self.guidance_period_s if guidance else 0.0, guidance and not armed_value(self.armed_port, context),
            *self._kernel_arguments)

    def _state_block(self, block: slice):
        def calc(context, output):
            output.SetFromVector(context.get_discrete_state(self._state_group).get_value()[block])
        return calc

    def _calc_rotor_command(self, context, output):
        if armed_value(self.armed_port, context):
            output.SetFromVector(context.get_discrete_state_vector().get_value()[self._command])  # the one group
        else:
            output.SetFromVector(self._disarmed)
