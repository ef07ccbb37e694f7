"""FMU variable naming, units and parameter records (qualification.export.variables)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.multirotor.rate_loop import RateLoopParameters
from qualification.export import variables as fv
from systems.layouts import Field, VectorLayout
from vehicles.rdd2 import gains, params

LAYOUT = VectorLayout("sample", [Field("timestamp_s", 1, "s"), Field("attitude", 4, "1"),
                                 Field("command", 2, "1", labels=("1", "2")),
                                 Field("error", 6, "m, rad", labels=("px", "py", "pz", "rx", "ry", "rz"))])


def test_layout_variables_are_named_after_fields_and_labels_with_units():
    names = [(v.name, v.unit) for v in fv.layout_variables("in", LAYOUT)]
    assert names == [("in.timestamp_s", "s"), ("in.attitude.w", None), ("in.attitude.x", None),
                     ("in.attitude.y", None), ("in.attitude.z", None), ("in.command[1]", None),
                     ("in.command[2]", None), ("in.error.px", "m"), ("in.error.py", "m"), ("in.error.pz", "m"),
                     ("in.error.rx", "rad"), ("in.error.ry", "rad"), ("in.error.rz", "rad")]
    assert [v.index for v in fv.layout_variables("in", LAYOUT)] == list(range(LAYOUT.size))


@pytest.mark.parametrize("unit, factor, exponents", [
    ("N", 1.0, {"kg": 1, "m": 1, "s": -2}),
    ("N m", 1.0, {"kg": 1, "m": 2, "s": -2}),
    ("N/(m s)", 1.0, {"kg": 1, "s": -3}),
    ("m/s^2", 1.0, {"m": 1, "s": -2}),
    ("rad^2/s^3", 1.0, {"rad": 2, "s": -3}),
    ("kg m^2", 1.0, {"kg": 1, "m": 2}),
    ("1/s", 1.0, {"s": -1}),
    ("deg", math.pi / 180.0, {"rad": 1}),
    ("us", 1e-6, {"s": 1}),
])
def test_units_parse_into_si_base_exponents(unit, factor, exponents):
    f, e = fv.base_units(unit)
    assert math.isclose(f, factor, rel_tol=1e-15) and e == exponents
    assert fv.base_units("furlong/fortnight") is None


def test_record_parameters_round_trip_and_validate():
    rate = gains.rate_loop(params.RDD2)
    found = {v.name: v for v in fv.record_variables("rate_loop", rate)}
    assert found["rate_loop.rate_gain_1_s[1]"].start == 20.0 and found["rate_loop.rate_gain_1_s[1]"].unit == "1/s"
    assert found["rate_loop.moment_limit_n_m[3]"].unit == "N m" and "rate_loop.gyroscopic_feedforward" not in found
    assert fv.rebuild("rate_loop", rate, {}) is rate
    changed = fv.rebuild("rate_loop", rate, {"rate_loop.rate_gain_1_s[3]": 12.5})
    assert isinstance(changed, RateLoopParameters) and changed.rate_gain_1_s.tolist() == [20.0, 20.0, 12.5]
    with pytest.raises(ValueError, match="moment_limit_n_m"):
        fv.rebuild("rate_loop", rate, {"rate_loop.moment_limit_n_m[1]": -1.0})
    plant = {v.name: v for v in fv.record_variables("plant", params.RDD2)}
    assert plant["plant.mass_kg"].start == 2.0 and plant["plant.mass_kg"].unit == "kg"
    heavier = fv.rebuild("plant", params.RDD2, {"plant.mass_kg": 2.6})
    assert heavier.mass_kg == 2.6 and np.isclose(heavier.weight_n, 2.6 * params.RDD2.gravity_m_s2)
