"""Counter-based noise: SplitMix64 test vectors, determinism in and across processes, no channel collisions,
per-channel variance, whiteness and independence, exact covariance scaling, and bad input."""

import hashlib
import math
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from systems import noise
from systems.sensor_registry import CHANNELS

ROOT = Path(__file__).resolve().parents[2]
RDD2_SEED = 20260818
"""The RDD2 missions' noise seed (rdd2.md §7.1; ``vehicles.rdd2.params.SEED``)."""
ALL_CHANNELS = tuple(c for chans in CHANNELS.as_dict().values() for c in chans)
N = 20000


def whiteness_bound(n: int) -> float:
    """The qualification bound on |lag-1 autocorrelation| and |cross-correlation| (rdd2.md §11.3)."""
    return max(0.06, 3.0 / math.sqrt(n - 1))


def test_mix64_is_splitmix64_published_test_vectors():
    # SplitMix64 seeded with 0 (Vigna's splitmix64.c): the first three outputs.
    state, out = 0, []
    for _ in range(3):
        state = (state + noise.GOLDEN) & noise.MASK64
        out.append(noise.mix64(state))
    assert out == [0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, 0x06C45D188009454F]


def test_deviate_is_a_pure_function_of_seed_channel_index():
    a = [noise.standard_normal(RDD2_SEED, c, k) for c in (1, 9, 21) for k in (0, 1, 7, 10**9)]
    b = [noise.standard_normal(RDD2_SEED, c, k) for c in (1, 9, 21) for k in (0, 1, 7, 10**9)]
    assert a == b
    # Order of evaluation does not matter, and the batched paths give the same numbers.
    source = noise.NormalSource(RDD2_SEED, (21, 9, 1))
    assert source.draw(7) == [noise.standard_normal(RDD2_SEED, c, 7) for c in (21, 9, 1)]
    batch = noise.standard_normals(RDD2_SEED, np.array([[1], [9], [21]]), np.arange(50)[None, :])
    scalar = np.array([[noise.standard_normal(RDD2_SEED, c, k) for k in range(50)] for c in (1, 9, 21)])
    np.testing.assert_allclose(batch, scalar, rtol=0, atol=1e-13)
    # The integral float seed of the reference mission is the same seed.
    assert noise.standard_normal(20260818.0, 9, 3) == noise.standard_normal(20260818, 9, 3)
    assert noise.standard_normal(RDD2_SEED + 1, 9, 3) != noise.standard_normal(RDD2_SEED, 9, 3)
    assert noise.NormalSource(RDD2_SEED, (1, 2), enabled=False).draw(5) == [0.0, 0.0]


def _hashes_script() -> str:
    return (
        "import hashlib, struct\n"
        "from systems import noise\n"
        "from systems.sensor_registry import CHANNELS\n"
        f"RDD2_SEED = {RDD2_SEED}\n"
        "for name, chans in CHANNELS.as_dict().items():\n"
        "    src = noise.NormalSource(RDD2_SEED, chans)\n"
        "    z = [x for k in range(1000) for x in src.draw(k)]\n"
        "    print(name, hashlib.sha256(struct.pack('<%dd' % len(z), *z)).hexdigest())\n"
    )


def test_identical_deviates_in_two_processes():
    here = {}
    for name, chans in CHANNELS.as_dict().items():
        src = noise.NormalSource(RDD2_SEED, chans)
        z = [x for k in range(1000) for x in src.draw(k)]
        here[name] = hashlib.sha256(struct.pack(f"<{len(z)}d", *z)).hexdigest()
    out = subprocess.run([sys.executable, "-c", _hashes_script()], cwd=ROOT, capture_output=True, text=True,
                         check=True, timeout=60).stdout
    there = dict(line.split() for line in out.strip().splitlines())
    assert there == here
    assert len(set(here.values())) == len(here)


def test_words_never_collide_across_channels_and_indices():
    # mix64 and the counter map are bijections: every (channel, index, draw) gives its own word.
    key = noise.seed_key(RDD2_SEED)
    words = {noise.mix64((noise.channel_base(key, c) + (2 * k + d) * noise.GOLDEN) & noise.MASK64)
             for c in range(64) for k in range(500) for d in (0, 1)}
    assert len(words) == 64 * 500 * 2
    assert noise.word(RDD2_SEED, 3, 41, 1) in words


@pytest.fixture(scope="module")
def deviates():
    return noise.standard_normals(RDD2_SEED, np.array(ALL_CHANNELS)[:, None], np.arange(N)[None, :])


def test_every_channel_is_standard_normal(deviates):
    z = deviates
    var = z.var(axis=1, ddof=1)
    assert np.all((0.7 <= var) & (var <= 1.3))  # the qualification band
    assert np.max(np.abs(var - 1.0)) < 0.05  # 5 standard errors at N = 20000 (sd of the variance 0.01)
    assert np.max(np.abs(z.mean(axis=1))) < 5 / math.sqrt(N)
    # Shape: fraction within one sigma and the fourth moment of a normal.
    assert np.all(np.abs((np.abs(z) < 1).mean(axis=1) - 0.682689) < 0.02)
    assert np.all(np.abs((z**4).mean(axis=1) - 3.0) < 0.3)


def test_channels_are_white_and_mutually_uncorrelated(deviates):
    z = deviates - deviates.mean(axis=1, keepdims=True)
    bound = whiteness_bound(N)
    lag1 = np.sum(z[:, 1:] * z[:, :-1], axis=1) / np.sum(z * z, axis=1)
    assert np.max(np.abs(lag1)) < bound
    c = np.corrcoef(z)
    off = np.abs(c - np.eye(len(ALL_CHANNELS)))
    assert np.max(off) < bound
    # Much tighter than the bound: the max over 741 pairs of N(0, 1/N) is about 3.4/sqrt(N).
    assert np.max(off) < 4.5 / math.sqrt(N)


def test_seeds_give_independent_streams():
    a = noise.standard_normals(1, 9, np.arange(N))
    b = noise.standard_normals(2, 9, np.arange(N))
    assert abs(np.corrcoef(a, b)[0, 1]) < 4 / math.sqrt(N)


def test_uniforms_stay_strictly_inside_the_unit_interval():
    assert noise.uniform(0, 0, 0) == ((noise.mix64(noise.seed_key(0)) >> 11) + 0.5) * 2.0**-53
    u = [noise.uniform(RDD2_SEED, 5, k, d) for k in range(2000) for d in (0, 1)]
    assert 0.0 < min(u) and max(u) < 1.0
    assert abs(np.mean(u) - 0.5) < 5 * math.sqrt(1 / 12 / len(u))


def test_covariance_forms_and_exact_factor():
    np.testing.assert_array_equal(noise.covariance("s", 0.25, 3), 0.25 * np.eye(3))
    np.testing.assert_array_equal(noise.covariance("s", [1.0, 2.0], 2), np.diag([1.0, 2.0]))
    full = np.array([[0.25, 0.1, 0.0], [0.1, 0.25, 0.05], [0.0, 0.05, 0.04]])
    singular = np.outer([1.0, 2.0, 0.0], [1.0, 2.0, 0.0])
    for sigma in (full, singular, np.diag([0.25, 0.0, 1e-4])):
        L = noise.covariance_factor(noise.covariance("sigma", sigma, 3))
        np.testing.assert_allclose(L @ L.T, sigma, rtol=0, atol=1e-15)
    # A diagonal is scaled by its own square roots, exactly.
    assert noise.covariance_factor(np.diag([0.25, 0.01, 4.0])).tolist() == np.diag([0.5, 0.1, 2.0]).tolist()
    np.testing.assert_allclose(noise.white_noise_covariance(1e-5 * np.eye(3), 0.01), 1e-3 * np.eye(3))
    np.testing.assert_allclose(noise.random_walk_covariance(1e-8 * np.eye(3), 0.01), 1e-10 * np.eye(3))


def test_scaled_noise_has_the_declared_full_covariance():
    sigma = np.array([[0.25, 0.1, 0.0], [0.1, 0.25, 0.05], [0.0, 0.05, 0.04]])
    L = noise.covariance_factor(sigma)
    z = noise.standard_normals(RDD2_SEED, np.array([1, 2, 3])[:, None], np.arange(N)[None, :])
    empirical = np.cov(L @ z)
    assert np.all(np.abs(np.diag(empirical) / np.diag(sigma) - 1.0) < 0.05)
    np.testing.assert_allclose(empirical, sigma, atol=0.01)


@pytest.mark.parametrize("value, message", [
    ([[1.0, 2.0], [2.0, 1.0]], r"gps\.position must be positive semi-definite.*\[\[1\.0, 2\.0\], \[2\.0, 1\.0\]\]"),
    ([[1.0, 0.5], [0.0, 1.0]], r"gps\.position must be symmetric.*0\.5"),
    (-0.1, r"gps\.position must be positive semi-definite.*-0\.1"),
    ([1.0, math.nan], r"gps\.position must be finite; gps\.position\[1\] = nan"),
    (np.eye(3), r"gps\.position must be a scalar, 2 diagonal entries or a 2x2 matrix.*shape \(3, 3\)"),
])
def test_bad_covariances_name_the_field_and_value(value, message):
    with pytest.raises(ValueError, match=message):
        noise.covariance("gps.position", value, 2)


@pytest.mark.parametrize("call, message", [
    (lambda: noise.seed_key(-1), r"seed must be an integer in \[0, 18446744073709551615\], got -1"),
    (lambda: noise.seed_key(1.5), r"seed must be an integer .* got 1\.5"),
    (lambda: noise.seed_key(True), r"seed must be an integer .* got True"),
    (lambda: noise.standard_normal(1, 70000, 0), r"channel must be an integer in \[0, 65535\], got 70000"),
    (lambda: noise.standard_normal(1, 1, -3), r"index must be an integer in \[0, 140737488355327\], got -3"),
    (lambda: noise.standard_normals(1, 1, np.array([0.5])), r"indices must be integers, got dtype float64"),
    (lambda: noise.NormalSource(1, (3, 4, 3)), r"channels must be distinct, got \[3, 4, 3\]"),
    (lambda: noise.white_noise_covariance(1.0, 0.0), r"dt must be > 0 s, got 0\.0"),
])
def test_bad_generator_arguments_name_the_argument_and_value(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_the_compiled_draws_are_the_definition_bit_for_bit():
    # NormalSource.draw runs systems.noise_kernel.normals: the same integers and the same libm calls as
    # standard_normal, so every deviate is identical (indices up to the 2^47 limit, every channel range).
    rng = np.random.default_rng(2)
    channels = (0, 1, 9, 21, 1000, noise.MAX_CHANNEL)
    for seed in (0, RDD2_SEED, noise.MASK64):
        source = noise.NormalSource(seed, channels)
        for k in [0, 1, 2, noise.MAX_INDEX] + rng.integers(0, noise.MAX_INDEX, 300).tolist():
            assert source.draw(k) == [noise.standard_normal(seed, c, k) for c in channels]


def test_the_kernel_module_imports_on_its_own():
    # systems.noise_kernel reads systems.noise's constants; imported first (a fresh process), it must not trip
    # over a circular import, and its deviates are the definition's.
    script = ("from systems import noise_kernel, noise\nimport numpy as np\n"
              "s = noise.NormalSource(5, (3,))\nprint(s.draw(7) == [noise.standard_normal(5, 3, 7)])\n")
    out = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "True"
