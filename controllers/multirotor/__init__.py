"""Multirotor control: the log-linear SE_2(3)/SO(3) guidance law, the body-rate loop and rotor allocation.

The cascade, outermost first (rdd2.md §4-5):

    flat_reference, navigation ─▶ log-linear law ─▶ (T, omega_cmd) ─▶ rate loop ─▶ M ─▶ allocation ─▶ u

* :mod:`~controllers.multirotor.log_linear`: the left-invariant error ``zeta = Log(X^-1 X_ref)``,
  the bounded position integral, the outer loop (default gain by Drake's LQR about hover), the
  attitude loop, :class:`~controllers.multirotor.log_linear.LogLinearParameters` and the sampled
  :class:`~controllers.multirotor.log_linear.LogLinearController`.
* :mod:`~controllers.multirotor.rate_loop`: ``M = I ⊙ k ⊙ (omega_cmd - omega) + omega x I omega``
  with per-axis limits, :class:`~controllers.multirotor.rate_loop.RateLoopParameters` and the
  sampled :class:`~controllers.multirotor.rate_loop.RateControlAllocator`.
* :mod:`~controllers.multirotor.allocation`: the effectiveness matrix ``E``, its inverse and the
  per-rotor saturation rule (:class:`~controllers.multirotor.allocation.RotorAllocation`).
* :mod:`~controllers.multirotor.cascade`: the three on one base tick in data-flow order
  (:class:`~controllers.multirotor.cascade.CascadedController`).

Every law is a pure function first (floats or AutoDiffXd); the LeafSystems are thin sampled
shells whose outputs come from their state. The named vehicles' parameter sets live with the
vehicles (``vehicles.rdd2.gains``); the closed-loop hover analysis in :mod:`controllers.analysis`.
"""

from .allocation import RotorAllocation, effectiveness_matrix, rotor_commands, wrench_to_thrust
from .log_linear import (
    FLAT_REFERENCE,
    LOG_LINEAR_STATUS,
    REFERENCE_GAIN,
    LogLinearController,
    LogLinearParameters,
    attitude_control,
    flat_reference,
    integrate_position_error,
    log_linear_law,
    lqr_gain,
    outer_loop,
    state_error,
)
from .rate_loop import ARMED, BODY_MOMENT, RATE_COMMAND, RateControlAllocator, RateLoopParameters

__all__ = [
    "ARMED",
    "BODY_MOMENT",
    "FLAT_REFERENCE",
    "LOG_LINEAR_STATUS",
    "RATE_COMMAND",
    "REFERENCE_GAIN",
    "LogLinearController",
    "LogLinearParameters",
    "RateControlAllocator",
    "RateLoopParameters",
    "RotorAllocation",
    "attitude_control",
    "effectiveness_matrix",
    "flat_reference",
    "integrate_position_error",
    "log_linear_law",
    "lqr_gain",
    "outer_loop",
    "rotor_commands",
    "state_error",
    "wrench_to_thrust",
]
