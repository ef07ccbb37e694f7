"""The compiled fixed-wing wrench against the generic one (one behaviour): random states and controls,
airborne, on the gear with the tail wheel down and steering, past the stall, with the gear disabled, in still
air and in wind."""

from __future__ import annotations

import numpy as np
import pytest

from vehicles.cubs2 import params as cubs2
from vehicles.templates.fixed_wing import dynamics, kernel


@pytest.mark.parametrize("params", [cubs2.CUBS2, cubs2.parameters(disable_ground=1.0),
                                    cubs2.parameters(disable_aero=0.5)], ids=["gear", "no_gear", "half_aero"])
def test_kernel_reproduces_the_generic_wrench(params):
    rng = np.random.default_rng(13)
    packed = kernel.pack(params)
    force, moment = np.empty(3), np.empty(3)
    on_ground = 0
    for k in range(500):
        q = rng.normal(size=4) * 0.1 + np.array([1.0, 0.0, 0.0, 0.0])
        q /= np.linalg.norm(q)
        z = rng.uniform(-0.02, 0.15) if k % 2 else rng.uniform(1.0, 10.0)
        speed = rng.uniform(0.2, 8.0)
        x = np.concatenate([rng.normal(size=2), [z], speed * np.array([1.0, 0.2, 0.4]) * rng.normal(size=3), q,
                            rng.normal(size=3)])
        u = rng.uniform(-1.3, 1.3, size=4)
        wind = np.zeros(3) if k % 3 == 0 else rng.normal(size=3) * 2.0  # still air and winds to ~5 m/s
        want_f, want_m, *_ = dynamics._wrench(x.tolist(), u.tolist(), params, wind.tolist())
        kernel.wrench(x, u, wind, *packed, force, moment)
        scale = max(1e-12, float(np.max(np.abs(want_f))), float(np.max(np.abs(want_m))))
        np.testing.assert_allclose(force, want_f, rtol=1e-12, atol=1e-12 * scale)
        np.testing.assert_allclose(moment, want_m, rtol=1e-12, atol=1e-12 * scale)
        on_ground += z < 0.1
    assert on_ground > 100


def test_derivative_kernel_reproduces_the_generic_vector_field():
    """The plant's one-call kernel (wrench + rigid body, flat parameters) against the generic
    ``rigid_body.state_derivative`` of the generic wrench, airborne and on the gear, in still air and wind."""
    from systems import rigid_body as rb

    params = cubs2.CUBS2
    packed = kernel.pack_derivative(params)
    rng = np.random.default_rng(7)
    out = np.empty(13)
    for k in range(300):
        q = rng.normal(size=4) * 0.1 + np.array([1.0, 0.0, 0.0, 0.0])
        q *= rng.uniform(0.98, 1.02) / np.linalg.norm(q)  # off the unit sphere: the norm-gain term counts
        z = rng.uniform(-0.02, 0.15) if k % 2 else rng.uniform(1.0, 10.0)
        x = np.concatenate([rng.normal(size=2), [z], rng.uniform(0.2, 8.0) * rng.normal(size=3), q,
                            rng.normal(size=3)])
        u = rng.uniform(-1.3, 1.3, size=4)
        wind = np.zeros(3) if k % 3 == 0 else rng.normal(size=3) * 2.0
        force, moment, *_ = dynamics._wrench(x.tolist(), u.tolist(), params, wind.tolist())
        want = rb.state_derivative(x, force, moment, params.mass.rigid_body)
        kernel.derivative(x, u, wind, packed, out)
        np.testing.assert_allclose(out, want, rtol=1e-12, atol=1e-12 * max(1.0, float(np.max(np.abs(want)))))


def test_output_kernels_reproduce_the_generic_specific_force_and_air_data():
    """``specific_force`` (F_b/m of the generic wrench) and ``air_data`` (generic air data of the air-relative
    velocity and the generic deflections), airborne and on the gear, in still air and wind, past every clip."""
    from vehicles.templates.fixed_wing import aerodynamics

    params = cubs2.CUBS2
    packed = kernel.pack_derivative(params)
    rng = np.random.default_rng(5)
    force_out, air_out = np.empty(3), np.empty(7)
    for k in range(300):
        q = rng.normal(size=4) * 0.1 + np.array([1.0, 0.0, 0.0, 0.0])
        q /= np.linalg.norm(q)
        z = rng.uniform(-0.02, 0.15) if k % 2 else rng.uniform(1.0, 10.0)
        x = np.concatenate([rng.normal(size=2), [z], rng.uniform(0.2, 8.0) * rng.normal(size=3), q,
                            rng.normal(size=3)])
        u = rng.uniform(-1.3, 1.3, size=4)
        wind = np.zeros(3) if k % 3 == 0 else rng.normal(size=3) * 2.0
        force, *_ = dynamics._wrench(x.tolist(), u.tolist(), params, wind.tolist())
        kernel.specific_force(x, u, wind, packed, force_out)
        want = np.array(force) / params.mass.mass_kg
        np.testing.assert_allclose(force_out, want, rtol=1e-12, atol=1e-12 * max(1.0, float(np.max(np.abs(want)))))
        wb = dynamics.wind_body(x.tolist(), wind.tolist())
        vt, alpha, beta, *_ = aerodynamics._air_data(x[3] - wb[0], x[4] - wb[1], x[5] - wb[2], params)
        want = np.array([vt, alpha, beta, *aerodynamics._deflections(*u.tolist(), params)])
        kernel.air_data(x, u, wind, packed, air_out)
        np.testing.assert_allclose(air_out, want, rtol=1e-12, atol=1e-12)
