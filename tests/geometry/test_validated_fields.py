"""The validated-dataclass helper and the scalar helpers: fields come back converted, bad ones are named."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest
from pydrake.autodiffutils import AutoDiffXd

from geometry import checks
from geometry._scalar import clip, wrap_angle
from geometry.checks import FINITE, NONNEGATIVE, POSITIVE, UNIT_INTERVAL


@dataclass(frozen=True)
class Record:
    mass_kg: object = 1
    gain: object = "2.5"
    flag: object = 0

    def __post_init__(self):
        checks.validate_fields(self, {"mass_kg": (POSITIVE, "kg"), "gain": FINITE, "flag": UNIT_INTERVAL})


def test_fields_are_converted_and_stored():
    r = Record()
    assert (r.mass_kg, r.gain, r.flag) == (1.0, 2.5, 0.0)
    assert all(type(v) is float for v in (r.mass_kg, r.gain, r.flag))


@pytest.mark.parametrize("kwargs, message", [
    (dict(mass_kg=0.0), r"^Record\.mass_kg must be finite and > 0 \(kg\), got 0\.0$"),
    (dict(mass_kg=-1), r"^Record\.mass_kg must be finite and > 0 \(kg\), got -1$"),
    (dict(mass_kg="heavy"), r"^Record\.mass_kg must be a real number kg, got 'heavy'$"),
    (dict(gain=True), r"^Record\.gain must be a real number, got True$"),
    (dict(gain=math.nan), r"^Record\.gain must be finite, got nan$"),
    (dict(flag=2.0), r"^Record\.flag must be finite and >= 0 and <= 1, got 2\.0$"),
])
def test_bad_fields_name_the_record_field_and_value(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Record(**kwargs)


def test_owner_can_be_renamed_or_dropped():
    @dataclass(frozen=True)
    class Arm:
        arm_m: object

        def __post_init__(self):
            checks.validate_fields(self, {"arm_m": POSITIVE}, owner="")

    with pytest.raises(ValueError, match=r"^arm_m must be finite and > 0, got 0$"):
        Arm(0)
    assert checks.bounded("x", 3, NONNEGATIVE) == 3.0


def test_instance_of():
    assert checks.instance_of("params", 1.5, float) == 1.5
    with pytest.raises(ValueError, match=r"^params must be a Record, got str: 'x'$"):
        checks.instance_of("params", "x", Record)
    with pytest.raises(ValueError, match=r"^p must be an int, got str: 'x'$"):
        checks.instance_of("p", "x", int)


def test_clip_on_floats_and_autodiff():
    assert (clip(-2.0, -1.0, 1.0), clip(0.5, -1.0, 1.0), clip(3.0, -1.0, 1.0)) == (-1.0, 0.5, 1.0)
    x = AutoDiffXd(0.5, [1.0])
    assert clip(x, -1.0, 1.0) is x  # inside: the value itself, derivative kept
    assert clip(AutoDiffXd(2.0, [1.0]), -1.0, 1.0) == 1.0  # outside: the constant bound


def test_wrap_angle():
    assert wrap_angle(3.0 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(0.25) == 0.25
