"""RDD2 controller gains, computed from a plant parameter set: log-linear guidance, rate loop, allocation.

The values of ``Vehicles/Rdd2/LogLinearController.mo``, ``GuidanceController.mo`` and
``RateControlAllocator.mo`` with the README-era task periods (rdd2.md §4.6, §5.1, §5.3, §5.5).
Every function takes the plant's parameters, so a changed mass or inertia reaches the gains:

* :func:`log_linear`: the vehicle's mass, design gravity **9.8** m/s^2 (what the law was tuned
  with; the plant uses 9.80665), trim thrust ``m * 9.8`` (19.6 N for RDD2), attitude gain
  {2, 2, 1} 1/s, k_I {0.1, 0.1, 0.1} N/(m s), integral fraction 0.25 (RDD2: bound 49 m s, at
  most 4.9 N per axis), force limit 0.3 m g (5.88 N), guidance period 0.005 s. The feedback
  gain is the LQR gain computed in code from Q = 8 I, R = I and g = 9.8 (rdd2.md §4.1,
  decision of the project lead); ``reference_gains=True`` puts the reference's tabulated
  matrix (:data:`controllers.multirotor.log_linear.REFERENCE_GAIN`, a slow unstable hover
  pair) in its place, for comparisons only.
* :func:`rate_loop`: the plant's inertia, rate gain {20, 20, 10} 1/s, moment limit
  {2.6, 2.6, 0.30} N m, gyroscopic feed-forward, rate period 0.001 s.
* :func:`allocation`: the plant's rotor geometry (``E`` of rdd2.md §2.2), Ct, omega_max,
  commands in [0, 1].
"""

from __future__ import annotations

from controllers.multirotor.allocation import RotorAllocation
from controllers.multirotor.log_linear import REFERENCE_GAIN, LogLinearParameters
from controllers.multirotor.rate_loop import RateLoopParameters

DESIGN_GRAVITY_M_S2 = 9.8
"""The gravity the log-linear controller was designed and tuned with (m/s^2); the plant uses 9.80665."""
GUIDANCE_PERIOD_S = 0.005
"""Guidance (log-linear integral clock) period, README era (s); the latest reference uses 0.01."""
RATE_PERIOD_S = 0.001
"""Rate loop and allocation period, README era (s); the latest reference uses 0.00125."""


def log_linear(params, reference_gains: bool = False) -> LogLinearParameters:
    """The log-linear parameters of a plant of ``params.mass_kg``; trim thrust ``m * DESIGN_GRAVITY_M_S2``."""
    return LogLinearParameters(
        mass_kg=params.mass_kg,
        gravity_m_s2=DESIGN_GRAVITY_M_S2,
        feedback_gain=REFERENCE_GAIN if reference_gains else None,
        lqr_state_weight=8.0,
        lqr_input_weight=1.0,
        attitude_gain_1_s=(2.0, 2.0, 1.0),
        integral_gain_n_m_s=(0.1, 0.1, 0.1),
        integral_fraction=(0.25, 0.25, 0.25),
        force_limit_fraction=0.3,
        sample_period_s=GUIDANCE_PERIOD_S,
    )


def rate_loop(params) -> RateLoopParameters:
    """The rate loop on the plant's inertia diagonal."""
    return RateLoopParameters.from_plant(
        params,
        rate_gain_1_s=(20.0, 20.0, 10.0),
        moment_limit_n_m=(2.6, 2.6, 0.30),
        gyroscopic_feedforward=True,
        sample_period_s=RATE_PERIOD_S,
    )


def allocation(params) -> RotorAllocation:
    """The allocation on the plant's rotor geometry, Ct and omega_max."""
    return RotorAllocation.from_plant(params)
