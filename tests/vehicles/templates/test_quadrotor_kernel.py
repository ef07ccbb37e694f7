"""The compiled float kernels of the multirotor plant against the generic functions (one behaviour).

The generic :func:`vehicles.templates.quadrotor.loads` / :func:`time_derivative` are the
definition (and the AutoDiffXd path); the kernels must reproduce them on random states in
flight and in ground contact, for RDD2 and for a six-rotor variant, to 1e-12 relative.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from systems import contact_kernel
from vehicles.rdd2.params import RDD2
from vehicles.templates import quadrotor as qt
from vehicles.templates import quadrotor_kernel as kernel


def hexarotor():
    angles = np.arange(6) * np.pi / 3
    positions = np.column_stack([0.3 * np.cos(angles), 0.3 * np.sin(angles), np.zeros(6)])
    return dataclasses.replace(RDD2, rotor_positions_m=positions, rotor_yaw_ratios_m=0.016 * (-1.0) ** np.arange(6),
                               min_rotor_speed_rad_s=80.0)


def random_states(params, rng, count):
    n = params.rotor_count
    for k in range(count):
        q = rng.normal(size=4)
        q *= (1.0 + 0.01 * rng.normal()) / np.linalg.norm(q)  # slightly off the unit sphere
        z = rng.uniform(-0.05, 0.3) if k % 2 else rng.uniform(0.5, 20.0)  # half of them on the gear
        x = np.concatenate([[rng.normal(), rng.normal(), z], rng.normal(size=3) * 2.0, q, rng.normal(size=3) * 3.0,
                            rng.uniform(0.0, 1.0, size=n)])
        wind = np.zeros(3) if k % 3 == 0 else rng.normal(size=3) * 6.0  # still air and winds up to ~15 m/s
        yield x, rng.uniform(-0.2, 1.2, size=n), wind


@pytest.mark.parametrize("params", [RDD2, hexarotor()], ids=["rdd2", "hexarotor"])
def test_kernels_reproduce_the_generic_functions(params):
    rng = np.random.default_rng(7)
    packed = kernel.pack(params, qt.AIRSPEED_REGULARISATION_M2_S2)
    out = np.empty(13 + params.rotor_count)
    touching = 0
    for x, u, wind in random_states(params, rng, 400):
        want = qt.time_derivative(x, u, params, wind)
        kernel.derivative(x, u, wind, *packed, out)
        np.testing.assert_allclose(out, want, rtol=1e-12, atol=1e-12 * np.max(np.abs(want)))
        ld = qt.loads(x, params, wind)
        np.testing.assert_allclose(contact_kernel.point_heights(x, packed[2]), ld.heights, rtol=1e-13, atol=1e-15)
        compiled = qt._compiled_loads(x, packed, wind)
        np.testing.assert_allclose(compiled.force_body, ld.force_body, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(compiled.moment_body, ld.moment_body, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(np.array(compiled.leg_forces_world), np.array(ld.leg_forces_world), rtol=1e-12,
                                   atol=1e-9)
        f = np.empty(3)
        kernel.specific_force(x, wind, packed[0], packed[1], packed[2], 1.0 / params.mass_kg, f)
        np.testing.assert_allclose(f, np.array(ld.force_body) / params.mass_kg, rtol=1e-12, atol=1e-9)
        touching += any(h < params.ground_z_m for h in ld.heights)
    assert touching > 50  # the contact branch was exercised


def test_the_float_plant_uses_the_kernel_and_autodiff_the_generic_path():
    plant = qt.QuadrotorPlant(RDD2)
    x = qt.initial_state(RDD2, (0.0, 0.0, 0.09), velocity_body=(0.1, 0.0, -0.3), rotor_speed=500.0)
    u = np.full(4, 0.6)
    for wind in (None, np.array([3.0, -4.0, 0.5])):
        for system in (plant, plant.ToAutoDiffXd()):
            context = system.CreateDefaultContext()
            context.SetContinuousState(x)
            system.rotor_command_port.FixValue(context, u)
            if wind is not None:
                system.wind_world_port.FixValue(context, wind)
            got = system.EvalTimeDerivatives(context).CopyToVector()
            if got.dtype == object:
                got = np.array([g.value() for g in got])
            np.testing.assert_allclose(got, qt.time_derivative(x, u, RDD2, wind), rtol=1e-12, atol=1e-12)
    # the wind changes the drag: the derivatives in wind differ from those in still air
    assert not np.allclose(qt.time_derivative(x, u, RDD2, np.array([3.0, -4.0, 0.5])), qt.time_derivative(x, u, RDD2))
    context = plant.CreateDefaultContext()
    context.SetContinuousState(x)
    np.testing.assert_allclose(plant.rotor_speed_port.Eval(context), 500.0, rtol=1e-15)  # rad/s out of fractions
