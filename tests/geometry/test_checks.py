"""The shared argument checks: accepted values come back converted, refused ones are named."""

import numpy as np
import pytest

from geometry import checks


def test_accepts_and_converts():
    assert checks.real("x", 3) == 3.0 and isinstance(checks.real("x", np.float32(2.5)), float)
    assert checks.positive("radius", "2.0", "m") == 2.0
    assert checks.nonnegative("gain", 0) == 0.0
    a = checks.finite_array("rows", [[1, 2], [3, 4]])
    assert a.dtype == float and a.tolist() == [[1.0, 2.0], [3.0, 4.0]]
    assert not checks.readonly(np.zeros(2)).flags.writeable


@pytest.mark.parametrize(
    "call,message",
    [
        (lambda: checks.real("speed", True), "speed must be a real number, got True"),
        (lambda: checks.real("speed", "fast", "m/s"), "speed must be a real number m/s, got 'fast'"),
        (lambda: checks.real("speed", float("nan")), "speed must be finite, got nan"),
        (lambda: checks.positive("radius", 0, "m"), "radius must be > 0 m, got 0.0"),
        (lambda: checks.nonnegative("damping", -1, "N s/m"), "damping must be >= 0 N s/m, got -1.0"),
        (lambda: checks.finite_array("w", [1.0, np.inf]), r"w must be finite; w\[1\] = inf"),
        (lambda: checks.finite_array("w", ["a"]), "w must be real numbers"),
        (lambda: checks.finite_array("w", [[1.0], [1.0, 2.0]]), "w must be a rectangular array"),
    ],
)
def test_refusals_name_the_argument_and_value(call, message):
    with pytest.raises(ValueError, match=message):
        call()
