"""The compiled surrogate hold sample against the generic law (one behaviour): random states, sticks and armed
levels across the low-speed protection, the authority fade and every clip."""

from __future__ import annotations

import numpy as np

from vehicles.cubs2 import surrogate as sg
from vehicles.cubs2 import surrogate_kernel


def test_hold_sample_reproduces_vehicle_signals_and_the_surrogate_law():
    params = sg.SurrogateParameters()
    packed = surrogate_kernel.pack(params, sg.AIRSPEED_EPS_M_S)
    rng = np.random.default_rng(11)
    out = np.empty(6)
    clipped = slow = 0
    for k in range(500):
        q = rng.normal(size=4)
        q *= rng.uniform(0.98, 1.02) / np.linalg.norm(q)
        speed = rng.uniform(0.0, 6.0)  # through the 2.6-3.6 m/s protection band
        x = np.concatenate([rng.normal(size=3), speed * rng.normal(size=3) / np.sqrt(3.0), q, 3.0 * rng.normal(size=3)])
        stick = rng.uniform(-1.5, 1.5, size=4)
        armed = float(rng.choice([0.0, 1.0, rng.uniform(-0.5, 1.5)]))
        gyro, up, airspeed = sg.vehicle_signals(x)
        want = sg.surrogate_law(params, stick, armed, gyro, up, airspeed)
        surrogate_kernel.hold_sample(x, stick, armed, packed, out)
        expect = np.array([*want.controls, want.roll_setpoint, want.pitch_setpoint])
        np.testing.assert_allclose(out, expect, rtol=1e-12, atol=1e-12)
        clipped += int(np.any(np.abs(expect[:3]) == 1.0))
        slow += airspeed < params.protection_speed_low_m_s
    assert clipped > 50 and slow > 50  # the clips and the protection were exercised
