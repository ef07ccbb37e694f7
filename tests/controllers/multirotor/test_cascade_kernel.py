"""The compiled cascade tick against the generic law, rate loop and allocation (one behaviour).

Random states far from and near the reference (both series branches of every trigonometric
coefficient, the force limit, the integral bound, the rotor saturation), with and without an
integral step or reset: the kernel must reproduce the generic functions to 1e-12 relative.
"""

from __future__ import annotations

import numpy as np
import pytest

from controllers.multirotor import cascade_kernel as kernel
from controllers.multirotor.log_linear import LOG_LINEAR_STATUS, flat_reference, log_linear_law, status_list
from systems.avionics import NAVIGATION_ESTIMATE, navigation_estimate
from vehicles.rdd2 import gains
from vehicles.rdd2.params import RDD2


OFFSETS = tuple(NAVIGATION_ESTIMATE.slice(name).start
                for name in ("position_world", "velocity_world", "attitude", "angular_velocity_body")) + (
    LOG_LINEAR_STATUS.slice("position_integral").start,)


def unit(v):
    return v / np.linalg.norm(v)


@pytest.mark.parametrize("reference_gains", [False, True])
def test_the_kernel_reproduces_the_generic_tick(reference_gains):
    law_p, rate_p, alloc = gains.log_linear(RDD2, reference_gains), gains.rate_loop(RDD2), gains.allocation(RDD2)
    gain, law, rate, rows, inverse, command_range, *tables = kernel.pack(law_p, rate_p, alloc)
    rng = np.random.default_rng(11)
    status, moment, command = np.empty(26), np.empty(3), np.empty(4)
    branches = set()
    for k in range(600):
        scale = (1e-4, 0.1, 1.0, 3.0)[k % 4]  # tiny errors use the series, large ones the closed forms
        ref = flat_reference(rng.normal(size=3) * 3, rng.normal(size=3), rng.normal(size=3) * 2,
                             yaw_rad=rng.uniform(-3, 3))
        p = ref[0:3] + scale * rng.normal(size=3)
        v = ref[3:6] + scale * rng.normal(size=3)
        q = unit(ref[9:13] + scale * rng.normal(size=4))
        integral = rng.normal(size=3) * (60.0 if k % 7 == 0 else 5.0)
        dt, reset = ((None, False), (0.005, False), (0.005, True))[k % 3]
        want = log_linear_law(p, v, q, ref, integral, law_p, integrate_dt_s=dt, reset_integral=reset)
        kernel.law(p, v, q, ref, integral, 0.0 if dt is None else dt, reset, gain, law, *tables, status)
        np.testing.assert_allclose(status, status_list(want), rtol=1e-12, atol=1e-12)
        w = rng.normal(size=3) * scale
        want_moment = rate_p.moment(want.body_rate, w.tolist())
        kernel.rate_and_allocation(status[0], status[1:4], w, rate, rows, inverse, command_range, moment, command)
        np.testing.assert_allclose(moment, want_moment, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(command, alloc.commands(want.thrust_n, want_moment), rtol=1e-12, atol=1e-12)
        # the fused tick on a navigation record and an update buffer holding the previous integral
        nav = navigation_estimate(0.0, p, v, rng.normal(size=3), q, w)
        held = np.full(26 + 3 + 4, np.nan)
        held[23:26] = integral
        kernel.tick(nav, ref, held, True, 0.0 if dt is None else dt, reset, *OFFSETS,
                    gain, law, rate, rows, inverse, command_range, *tables)
        np.testing.assert_allclose(held[:26], status_list(want), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(held[26:29], want_moment, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(held[29:], command, rtol=1e-12, atol=1e-12)
        kernel.tick(nav, ref, held, False, 0.0, False, *OFFSETS, gain, law, rate, rows, inverse, command_range,
                    *tables)  # between guidance ticks of hold_guidance: the held status, a fresh rate loop
        np.testing.assert_allclose(held[:26], status_list(want), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(held[26:29], want_moment, rtol=1e-12, atol=1e-12)
        branches.add(("saturated", bool(np.any((command == 0.0) | (command == 1.0)))))
        branches.add(("limited", bool(np.any(np.abs(moment) >= np.array(rate_p.moment_limit_n_m) - 1e-15))))
    assert branches == {("saturated", True), ("saturated", False), ("limited", True), ("limited", False)}
