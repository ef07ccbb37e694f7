"""RDD2 controller parameters: the log-linear guidance law, the rate loop and the allocation (values only).

The values of ``Vehicles/Rdd2/LogLinearController.mo``, ``GuidanceController.mo`` and
``RateControlAllocator.mo`` with the README-era task periods (rdd2.md §4.6, §5.1, §5.3, §5.5).

* :data:`LOG_LINEAR`: mass 2.0 kg, design gravity **9.8** m/s^2, trim thrust **19.6** N,
  attitude gain {2, 2, 1} 1/s, k_I {0.1, 0.1, 0.1} N/(m s), integral fraction 0.25
  (bound 49 m s, at most 4.9 N per axis), force limit 0.3 m g = 5.88 N, guidance period
  0.005 s. The feedback gain is the LQR gain computed in code from Q = 8 I, R = I and
  g = 9.8 (rdd2.md §4.1, decision of the project lead).
* :data:`REFERENCE_GAINS`: the same set with the reference's tabulated matrix
  (:data:`controllers.multirotor.log_linear.REFERENCE_GAIN`). It has a slow unstable hover
  pair and is kept for comparisons only.
* :data:`RATE_LOOP`: the RDD2 inertia, rate gain {20, 20, 10} 1/s, moment limit
  {2.6, 2.6, 0.30} N m, gyroscopic feed-forward, rate period 0.001 s.
* :data:`ALLOCATION`: the plant's rotor geometry (``E`` of rdd2.md §2.2), Ct 8.54858e-6,
  omega_max 1100 rad/s, commands in [0, 1].
"""

from __future__ import annotations

import dataclasses

from controllers.multirotor.allocation import RotorAllocation
from controllers.multirotor.log_linear import REFERENCE_GAIN, LogLinearParameters
from controllers.multirotor.rate_loop import RateLoopParameters

from .params import MASS_KG, RDD2

DESIGN_GRAVITY_M_S2 = 9.8
"""The gravity the log-linear controller was designed and tuned with (m/s^2); the plant uses 9.80665."""
THRUST_TRIM_N = 19.6
"""Trim thrust (N): m * 9.8."""
GUIDANCE_PERIOD_S = 0.005
"""Guidance (log-linear integral clock) period, README era (s); the latest reference uses 0.01."""
RATE_PERIOD_S = 0.001
"""Rate loop and allocation period, README era (s); the latest reference uses 0.00125."""
MAX_COLLECTIVE_THRUST_N = 41.3749272
"""The guidance law's throttle-mapping constant (N) for the pilot modes (rdd2.md §1, §5.1)."""

LOG_LINEAR = LogLinearParameters(
    mass_kg=MASS_KG,
    gravity_m_s2=DESIGN_GRAVITY_M_S2,
    thrust_trim_n=THRUST_TRIM_N,
    lqr_state_weight=8.0,
    lqr_input_weight=1.0,
    attitude_gain_1_s=(2.0, 2.0, 1.0),
    integral_gain_n_m_s=(0.1, 0.1, 0.1),
    integral_fraction=(0.25, 0.25, 0.25),
    force_limit_fraction=0.3,
    sample_period_s=GUIDANCE_PERIOD_S,
)
"""The RDD2 log-linear parameters with the default (LQR) gain."""

REFERENCE_GAINS = dataclasses.replace(LOG_LINEAR, feedback_gain=REFERENCE_GAIN)
"""The named comparison set: :data:`LOG_LINEAR` with the reference's tabulated gain (slow unstable hover pair)."""

RATE_LOOP = RateLoopParameters.from_plant(
    RDD2,
    rate_gain_1_s=(20.0, 20.0, 10.0),
    moment_limit_n_m=(2.6, 2.6, 0.30),
    gyroscopic_feedforward=True,
    sample_period_s=RATE_PERIOD_S,
)
"""The RDD2 rate loop."""

ALLOCATION = RotorAllocation.from_plant(RDD2)
"""The RDD2 allocation."""
