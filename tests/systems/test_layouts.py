"""Port layouts: packing round trips, names and units, Drake port declaration, bad input."""

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import LeafSystem

from systems.layouts import Field, VectorLayout, port_layout

SAMPLE = VectorLayout(
    "sample",
    [Field("timestamp_s", 1, "s"), Field("position", 3, "m"), Field("attitude", 4, "1"), Field("grid", 2, "1")],
)


def test_pack_unpack_round_trip_and_columns():
    v = SAMPLE.pack(timestamp_s=1.5, position=[1, 2, 3], attitude=[1, 0, 0, 0], grid=[7, 8])
    assert v.tolist() == [1.5, 1, 2, 3, 1, 0, 0, 0, 7, 8]
    r = SAMPLE.unpack(v)
    assert r.timestamp_s == 1.5 and r.position.tolist() == [1, 2, 3] and r.grid.tolist() == [7, 8]
    assert SAMPLE.size == 10 and SAMPLE.slice("attitude") == slice(4, 8)
    assert SAMPLE.columns() == ["timestamp_s", "position.x", "position.y", "position.z",
                                "attitude.w", "attitude.x", "attitude.y", "attitude.z", "grid.0", "grid.1"]
    assert SAMPLE.columns("imu")[1] == "imu.position.x"
    assert SAMPLE.units() == ["s", "m", "m", "m", "1", "1", "1", "1", "1", "1"]
    assert SAMPLE.field("grid").size == 2


def test_pack_object_arrays():
    a = AutoDiffXd(2.0, np.array([1.0]))
    v = SAMPLE.pack(timestamp_s=a, position=[a, a, a], attitude=[1, 0, 0, 0], grid=[0, 0])
    assert v.dtype == object and v[0].value() == 2.0


def test_declares_ports_of_the_layout_size():
    class Probe(LeafSystem):
        def __init__(self):
            super().__init__()
            self.inp = SAMPLE.declare_input(self)
            self.out = SAMPLE.declare_output(self, lambda c, o: o.SetFromVector(self.inp.Eval(c)), "copy")

    p = Probe()
    ctx = p.CreateDefaultContext()
    p.inp.FixValue(ctx, np.arange(10.0))
    assert p.inp.get_name() == "sample" and p.out.get_name() == "copy"
    np.testing.assert_array_equal(p.out.Eval(ctx), np.arange(10.0))


def test_ports_remember_their_layout():
    class Probe(LeafSystem):
        def __init__(self):
            super().__init__()
            self.inp = SAMPLE.declare_input(self)
            self.plain = self.DeclareVectorInputPort("plain", 2)
            group = self.DeclareDiscreteState(SAMPLE.size)
            self.held = SAMPLE.declare_state_output(self, group, "held")
            self.out = SAMPLE.declare_output(self, lambda c, o: o.SetFromVector(self.inp.Eval(c)), "sample")

    p = Probe()
    assert port_layout(p.inp) is SAMPLE and port_layout(p.held) is SAMPLE and port_layout(p.out) is SAMPLE
    assert port_layout(p.plain) is None
    assert port_layout(p.GetInputPort("sample")) is SAMPLE  # looked up again through the system
    ctx = p.CreateDefaultContext()
    ctx.SetDiscreteState(np.arange(10.0))
    np.testing.assert_array_equal(p.held.Eval(ctx), np.arange(10.0))
    other = Probe()
    assert port_layout(other.plain) is None and port_layout(other.held) is SAMPLE


def test_bad_input():
    with pytest.raises(ValueError, match="missing fields \\['grid'\\]"):
        SAMPLE.pack(timestamp_s=1, position=[1, 2, 3], attitude=[1, 0, 0, 0])
    with pytest.raises(ValueError, match="field position needs 3 values, got 2"):
        SAMPLE.pack(timestamp_s=1, position=[1, 2], attitude=[1, 0, 0, 0], grid=[0, 0])
    with pytest.raises(ValueError, match="expected a vector of 10"):
        SAMPLE.unpack(np.zeros(9))
    with pytest.raises(ValueError, match="has no field 'velocity'"):
        SAMPLE.slice("velocity")
    with pytest.raises(ValueError, match="duplicate field names"):
        VectorLayout("x", [Field("a", 1, "m"), Field("a", 2, "m")])
    with pytest.raises(ValueError, match="size must be a positive int"):
        Field("a", 0, "m")
    with pytest.raises(ValueError, match="must be a Python identifier"):
        Field("a b", 1, "m")
