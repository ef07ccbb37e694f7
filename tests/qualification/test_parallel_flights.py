"""qualification.parallel_flights: missions flown in a process pool reach fly() as the same tables."""

from __future__ import annotations

import numpy as np

from diagrams import flight
from qualification import parallel_flights
from vehicles import missions


def test_served_flights_are_the_tables_fly_makes_here():
    ms = [flight.shortened(missions.mission("rdd2", name), 1.5) for name in ("truth", "eskf_gps")]
    here = [flight.fly(m) for m in ms]
    with parallel_flights.flying([(m, True, None) for m in ms], workers=2):
        served = [flight.fly(m) for m in ms]
        other = flight.fly(ms[0], seed=3)  # not among the jobs (another seed): flown here
    for a, b in zip(here, served):
        assert a.columns == b.columns
        np.testing.assert_array_equal(a.data, b.data)
        assert b.built.diagram.get_name() == a.built.diagram.get_name()  # the diagram is built here
    assert not np.array_equal(other.data, here[0].data) or other.built.mission is ms[0]
    assert flight._SERVED == []  # nothing is served after the block


def test_every_shipped_mission_travels_to_a_worker_and_back_read_only():
    import pickle
    from types import MappingProxyType

    for vehicle in ("rdd2", "cubs2"):
        for name, m in missions.missions(vehicle).items():
            back = pickle.loads(pickle.dumps(m))
            assert (back.vehicle, back.name, back.duration_s) == (m.vehicle, m.name, m.duration_s)
            for field in ("faults", "sensor_settings", "vehicle_settings"):
                if hasattr(m, field):
                    assert isinstance(getattr(back, field), MappingProxyType)
                    assert dict(getattr(back, field)).keys() == dict(getattr(m, field)).keys()
