"""The wind model and WindSystem against independent truths: the Dryden variance and spectrum (Welch), the
1-cosine gust shape, the height profiles, MIL-F-8785C's published values, bit-for-bit seeds, bad tables."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from scipy.signal import welch

from geometry import quaternion
from systems import noise
from systems import rigid_body as rb
from systems import wind_model as wm
from systems.wind import WindSystem

PERIOD_S = 0.01


def run(config, seconds, state=None, airspeed=None, seed=0):
    """The held outputs at every sample of a WindSystem fed a fixed vehicle state (and airspeed)."""
    system = WindSystem(config, seed=seed)
    context = system.CreateDefaultContext()
    system.vehicle_state_port.FixValue(context, rb.initial_state((0.0, 0.0, 50.0)) if state is None else state)
    if airspeed is not None:
        system.airspeed_port.FixValue(context, [airspeed])
    simulator = Simulator(system, context)
    n = int(round(seconds / config.sample_period_s))
    turbulence, world = np.empty((n, 3)), np.empty((n, 3))
    for k in range(n):
        simulator.AdvanceTo(k * config.sample_period_s)
        simulator.AdvancePendingEvents()
        turbulence[k] = system.turbulence_port.Eval(context)
        world[k] = system.wind_world_port.Eval(context)
    return turbulence, world


# --- Dryden -----------------------------------------------------------------------------------

SIGMA = (1.5, 1.0, 0.7)
SCALE = (6.0, 4.0, 3.0)
AIRSPEED = 20.0


CONFIG = wm.WindConfig(turbulence=wm.Turbulence(intensity_m_s=SIGMA, scale_length_m=SCALE, seed=11),
                       sample_period_s=PERIOD_S)


def filter_series(n: int) -> np.ndarray:
    """n samples of the WindSystem's recursion (the same pure functions and deviates, without Drake)."""
    source = noise.NormalSource(11, wm.CHANNELS)
    x = wm.DrydenFilter.stationary(source.draw(0))
    out = np.empty((n, 3))
    for k in range(n):
        if k:
            x = wm.DrydenFilter.step(x, source.draw(k), PERIOD_S, AIRSPEED, SCALE)
        out[k] = np.multiply(SIGMA, wm.DrydenFilter.output(x))
    return out


@pytest.fixture(scope="module")
def dryden_series():
    return filter_series(100_000)  # 1000 s


def test_the_system_samples_are_the_filter_recursion():
    turbulence, world = run(CONFIG, 3.0, airspeed=AIRSPEED)
    np.testing.assert_array_equal(turbulence, filter_series(turbulence.shape[0]))
    # u is along the (absent) mean wind: East; v 90 degrees left: North; w up
    np.testing.assert_allclose(world, turbulence, atol=1e-15)


def test_turbulence_variance_matches_its_intensity(dryden_series):
    np.testing.assert_allclose(dryden_series.var(axis=0), np.square(SIGMA), rtol=0.10)


@pytest.mark.parametrize("i, component", [(0, "u"), (1, "v"), (2, "w")])
def test_turbulence_spectrum_matches_dryden(dryden_series, i, component):
    """Welch PSD within 25 % of the Dryden PSD in log bands between 0.1 and 10 times the break frequency V / L."""
    f, pxx = welch(dryden_series[:, i], fs=1.0 / PERIOD_S, nperseg=8192)
    omega = 2.0 * math.pi * f
    measured = pxx / (2.0 * math.pi)  # per rad/s, one-sided
    model = wm.dryden_psd(component, omega, SIGMA[i], SCALE[i], AIRSPEED)
    # the exact sampled process is the continuous one aliased at the sample rate: add the first aliases
    ws = 2.0 * math.pi / PERIOD_S
    for m in (1, 2):
        model = model + wm.dryden_psd(component, m * ws - omega, SIGMA[i], SCALE[i], AIRSPEED) \
            + wm.dryden_psd(component, m * ws + omega, SIGMA[i], SCALE[i], AIRSPEED)
    # a held sample's spectrum is the sequence's (Welch sees the sequence): no hold factor
    wb = AIRSPEED / SCALE[i]
    edges = wb * np.logspace(-1, 1, 9)
    for lo, hi in zip(edges[:-1], edges[1:]):
        band = (omega >= lo) & (omega < hi)
        assert band.sum() >= 2
        ratio = measured[band].mean() / model[band].mean()
        assert abs(ratio - 1.0) <= 0.25, (component, lo, hi, ratio)


def test_dryden_psd_integrates_to_the_variance():
    omega = np.linspace(0.0, 2e4, 2_000_001)
    for c in "uvw":
        psd = wm.dryden_psd(c, omega, 1.3, 7.0, 9.0)
        area = np.trapezoid(psd, omega) if hasattr(np, "trapezoid") else np.trapz(psd, omega)
        assert area == pytest.approx(1.69, rel=2e-3)


def test_filter_noise_covariance_is_the_integral_by_quadrature():
    """The series/closed-form switch of the exact noise covariance against scipy quadrature."""
    from scipy.integrate import quad

    for H in (1e-6, 1e-3, 0.3, 0.49, 0.51, 2.0, 40.0):
        got = wm._integrals(H)
        for m, g in enumerate(got):
            want = quad(lambda u: u ** m * math.exp(-2.0 * u), 0.0, H, epsabs=0, epsrel=1e-13)[0]
            assert g == pytest.approx(want, rel=1e-11, abs=1e-300)


def test_a_seed_reproduces_the_turbulence_bit_for_bit():
    config = wm.WindConfig(turbulence=wm.Turbulence(level="moderate"))
    a, _ = run(config, 2.0, seed=5)
    b, _ = run(config, 2.0, seed=5)
    c, _ = run(config, 2.0, seed=6)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)
    table = wm.WindConfig(turbulence=wm.Turbulence(level="moderate", seed=6))
    d, _ = run(table, 2.0, seed=5)  # the table's seed wins over the mission's
    assert np.array_equal(c, d)


def test_frozen_turbulence_a_faster_vehicle_sees_the_same_field_sooner():
    """Frozen field: the u sequence at 2V over time t is the sequence at V over 2t in distance, for the
    first-order filter whose exact step depends on V h only (same noise indices, half the period)."""
    slow = wm.WindConfig(turbulence=wm.Turbulence(intensity_m_s=(1.0, 1.0, 1.0), scale_length_m=(5.0, 5.0, 5.0),
                                                  seed=3), sample_period_s=0.02)
    fast = wm.WindConfig(turbulence=slow.turbulence, sample_period_s=0.01)
    a, _ = run(slow, 4.0, airspeed=5.0)
    b, _ = run(fast, 2.0, airspeed=10.0)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-14)


# --- MIL-F-8785C values -------------------------------------------------------------------------


def test_low_altitude_formulas_and_published_levels():
    h_ft = 100.0
    c = 0.177 + 0.000823 * h_ft
    su, sv, sw = wm.dryden_intensities(h_ft * wm.FOOT_M, "moderate")
    assert sw == pytest.approx(0.1 * 30.0 * 1852.0 / 3600.0)  # 0.1 W20, W20 = 30 kt
    assert su == sv == pytest.approx(sw / c ** 0.4)
    lu, lv, lw = wm.dryden_scale_lengths(h_ft * wm.FOOT_M)
    assert lw == pytest.approx(100.0 * 0.3048) and lu == lv == pytest.approx(100.0 / c ** 1.2 * 0.3048)
    # at 1000 ft the low-altitude law meets isotropy: L_u = L_w = h, sigma_u = sigma_w
    lu, _, lw = wm.dryden_scale_lengths(1000.0 * wm.FOOT_M)
    assert lu == pytest.approx(lw, rel=1e-12)
    # above 2000 ft: 1750 ft and the exceedance table (moderate at 2000 ft: 9.6 + (10.6 - 9.6) * 250/2000 ft/s)
    assert wm.dryden_scale_lengths(5000.0) == pytest.approx((1750 * 0.3048,) * 3)
    assert wm.dryden_intensities(2000.0 * 0.3048, "moderate")[0] == pytest.approx(9.725 * 0.3048)
    assert wm.dryden_intensities(3750.0 * 0.3048, "severe")[2] == pytest.approx(23.0 * 0.3048)
    # continuous across the interpolation band
    for h in (1000.0, 2000.0):
        below = wm.dryden_intensities((h - 1e-6) * wm.FOOT_M, "light")
        above = wm.dryden_intensities((h + 1e-6) * wm.FOOT_M, "light")
        np.testing.assert_allclose(below, above, rtol=1e-6)
    # clamped at 10 ft near the ground
    assert wm.dryden_scale_lengths(0.0) == wm.dryden_scale_lengths(10.0 * wm.FOOT_M)


# --- steady wind and gusts ------------------------------------------------------------------------


def test_height_profiles():
    w = (3.0, -4.0, 0.5)
    power = wm.SteadyWind(w, profile="power_law", reference_height_m=10.0, exponent=0.2)
    np.testing.assert_allclose(wm.steady_wind(power, 10.0), w)
    np.testing.assert_allclose(wm.steady_wind(power, 40.0), (3.0 * 4 ** 0.2, -4.0 * 4 ** 0.2, 0.5))
    assert wm.steady_wind(power, 0.0) == (0.0, 0.0, 0.5)
    log = wm.SteadyWind(w, profile="logarithmic", reference_height_m=10.0, roughness_length_m=0.1)
    f = math.log(50.0 / 0.1) / math.log(10.0 / 0.1)
    np.testing.assert_allclose(wm.steady_wind(log, 50.0), (3.0 * f, -4.0 * f, 0.5))
    assert wm.steady_wind(log, 0.05) == (0.0, 0.0, 0.5)
    np.testing.assert_allclose(wm.steady_wind(wm.SteadyWind(w), 123.0), w)


def test_wind_body_is_the_world_wind_rotated_into_the_body():
    q = np.array([0.9, 0.1, -0.3, 0.2])
    q /= np.linalg.norm(q)
    state = rb.initial_state((1.0, 2.0, 30.0), (0.0, 0.0, 0.0), q)
    config = wm.WindConfig(steady=wm.SteadyWind((4.0, -2.0, 1.0), profile="power_law"))
    system = WindSystem(config)
    context = system.CreateDefaultContext()
    system.vehicle_state_port.FixValue(context, state)
    world = system.wind_world_port.Eval(context)
    np.testing.assert_allclose(world, wm.steady_wind(config.steady, 30.0), rtol=1e-15)
    np.testing.assert_allclose(system.wind_body_port.Eval(context), quaternion.to_matrix(q).T @ world, rtol=1e-14)
    assert context.num_discrete_state_groups() == 0  # a steady wind alone has no state and no events


def test_gust_matches_the_1_cosine_shape_at_its_samples():
    gust = wm.Gust(amplitude_m_s=3.0, direction=(0.0, 2.0, 0.0), start_s=0.5, duration_s=1.2)
    config = wm.WindConfig(gusts=(gust,), sample_period_s=0.01)
    _, world = run(config, 2.5)
    t = np.arange(world.shape[0]) * 0.01
    s = t - 0.5
    want = np.where((s >= 0) & (s <= 1.2), 1.5 * (1.0 - np.cos(2.0 * np.pi * s / 1.2)), 0.0)
    np.testing.assert_allclose(world[:, 1], want, atol=1e-12)
    np.testing.assert_array_equal(world[:, [0, 2]], 0.0)
    assert world[:, 1].max() == pytest.approx(3.0, abs=1e-12)  # the peak at s = d/2 is a sample


def test_gust_in_space_is_laid_out_along_the_air_path():
    gust = wm.Gust(amplitude_m_s=2.0, direction=(1.0, 0.0, 0.0), start_s=0.3, length_m=8.0)
    config = wm.WindConfig(gusts=(gust,), sample_period_s=0.01)
    _, world = run(config, 2.0, airspeed=10.0)  # 0.8 s to cross 8 m
    t = np.arange(world.shape[0]) * 0.01
    s = 10.0 * (t - 0.3)
    want = np.where((s >= -1e-9) & (s <= 8.0 + 1e-9), 1.0 * (1.0 - np.cos(2.0 * np.pi * s / 8.0)), 0.0)
    np.testing.assert_allclose(world[:, 0], want, atol=1e-9)


# --- configuration ---------------------------------------------------------------------------------


def test_config_round_trips_through_a_plain_dict():
    table = {"ground_height_m": 1.0, "sample_period_s": 0.02,
             "steady": {"velocity_m_s": [0.0, -5.0, 0.0], "profile": "logarithmic"},
             "gusts": [{"amplitude_m_s": 2.0, "direction": [1, 0, 0], "start_s": 3.0, "length_m": 20.0}],
             "turbulence": {"level": "light", "seed": 4}}
    config = wm.WindConfig.from_dict(table)
    assert wm.WindConfig.from_dict(config.to_dict()) == config
    assert config.turbulence_axes == ((0.0, -1.0, 0.0), (1.0, 0.0, 0.0))  # u along the wind (south), v left (east)


@pytest.mark.parametrize("table, message", [
    ({"turbulence": {"model": "von_karman", "level": "light"}},
     r"wind\.turbulence\.model must be one of dryden, got 'von_karman'"),
    ({"turbulence": {"intensity_m_s": [1.0, -0.5, 1.0]}},
     r"wind\.turbulence\.intensity_m_s\[1\] must be finite and within \[0, 100\] m/s, got -0\.5"),
    ({"steady": {"velocity_m_s": [0.0, float("nan"), 0.0]}}, r"wind\.steady\.velocity_m_s\[1\] must be finite .* nan"),
    ({"turbulence": {"levle": "light"}}, r"wind\.turbulence\.levle is not a known key .*did you mean 'level'\?"),
    ({"turbulence": {"level": "extreme"}}, r"wind\.turbulence\.level must be one of light, moderate, severe"),
    ({"turbulence": {"level": "light", "intensity_m_s": [1, 1, 1]}}, r"needs exactly one of level"),
    ({"steady": {"velocity_m_s": [1, 0, 0], "profile": "cubic"}}, r"wind\.steady\.profile must be one of"),
    ({"gusts": [{"amplitude_m_s": 1.0, "direction": [0, 0, 0], "start_s": 1.0, "duration_s": 1.0}]},
     r"wind\.gusts\[0\]\.direction must not be zero"),
    ({"gusts": [{"amplitude_m_s": 1.0, "direction": [1, 0, 0], "start_s": 1.0}]},
     r"wind\.gusts\[0\] needs exactly one of duration_s and length_m"),
    ({"sample_period_s": 0.0}, r"wind\.sample_period_s must be finite and within \[0\.0001, 10\] s, got 0\.0"),
    ({"stedy": {}}, r"wind\.stedy is not a known key .*did you mean 'steady'\?"),
    ({"steady": {"profile": "uniform"}}, r"wind\.steady is missing velocity_m_s"),
    ({"gusts": [{"amplitude_m_s": 1.0, "duration_s": 1.0}]}, r"wind\.gusts\[0\] is missing direction, start_s"),
    ({"turbulence": {"level": "light", "seed": -1}}, r"wind\.turbulence\.seed must be an integer"),
    ({"steady": {"velocity_m_s": [1, 0, 0], "profile": "logarithmic", "reference_height_m": 1.0,
                 "roughness_length_m": 2.0}}, r"wind\.steady\.roughness_length_m must be"),
])
def test_bad_wind_tables_give_clear_errors(table, message):
    with pytest.raises(ValueError, match=message):
        wm.WindConfig.from_dict(table)
