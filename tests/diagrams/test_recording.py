"""diagrams.recording: the output grid is k * step (no accumulated rounding), and a row shows the
state after the discrete events of its instant, checked on a diagram whose answer is known
exactly (a continuous clock x = t and a counter that steps at every 0.25 s tick)."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.framework import BasicVector, LeafSystem

from diagrams.recording import Derived, Probe, output_times, record
from systems.layouts import Field, VectorLayout
from systems.simulation import make_simulator

CLOCK = VectorLayout("clock", [Field("x", 1, "s", "continuous clock"), Field("count", 1, "1", "ticks taken")])


class ClockAndCounter(LeafSystem):
    """x' = 1 (continuous) and count += 1 at t = 0, 0.25, 0.5, ... (discrete); output [x, count]."""

    def __init__(self):
        super().__init__()
        self.DeclareContinuousState(1)
        self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(0.25, 0.0, self._tick)
        self.port = self.DeclareVectorOutputPort("clock", BasicVector(2), self._out)

    def DoCalcTimeDerivatives(self, context, derivatives):
        derivatives.get_mutable_vector().SetAtIndex(0, 1.0)

    def _tick(self, context, discrete_state):
        discrete_state.get_mutable_vector().SetAtIndex(0, context.get_discrete_state_vector().GetAtIndex(0) + 1.0)

    def _out(self, context, output):
        output.SetFromVector([context.get_continuous_state_vector().GetAtIndex(0),
                              context.get_discrete_state_vector().GetAtIndex(0)])


def test_output_times_are_k_times_the_step():
    t = output_times(1.0, 0.1)
    assert len(t) == 11
    np.testing.assert_array_equal(t, np.arange(11) * 0.1)  # 0.30000000000000004 as 3 * 0.1, not 0.1 + 0.1 + 0.1
    assert t[3] == 3 * 0.1
    np.testing.assert_array_equal(output_times(1.0, 0.3), [0.0, 0.3, 0.6, 0.8999999999999999])
    assert output_times(0.999999999999, 0.5).tolist() == [0.0, 0.5, 1.0]  # within 1e-9 of a whole step


def test_rows_are_post_event():
    system = ClockAndCounter()
    simulator = make_simulator(system)
    fractions = []
    columns, data = record(simulator, [Probe.of("c", system.port, CLOCK)], output_times(1.0, 0.125), fractions.append)
    assert columns == ("time_s", "c.x", "c.count")
    np.testing.assert_allclose(data[:, 1], data[:, 0], atol=1e-12)  # x = t
    # ticks at 0, 0.25, 0.5, 0.75, 1.0: the row at a tick already counts it
    expected = np.floor(data[:, 0] / 0.25 + 1e-9) + 1
    np.testing.assert_array_equal(data[:, 2], expected)
    assert fractions[-1] == 1.0 and all(b > a for a, b in zip(fractions, fractions[1:]))


def test_a_probe_must_match_its_layout():
    system = ClockAndCounter()
    with pytest.raises(ValueError, match="port clock has 2 entries, layout wrong 1"):
        Probe.of("c", system.port, VectorLayout("wrong", [Field("x", 1, "s", "")]))


@pytest.mark.parametrize("event_grid_s", [None, 0.001])  # the general path, and the grid path's monitor
def test_a_sigint_during_the_run_is_raised_as_keyboard_interrupt_after_the_row(event_grid_s):
    import os
    import signal

    system = ClockAndCounter()
    simulator = make_simulator(system)
    rows = []

    def progress(fraction):
        rows.append(fraction)
        if len(rows) == 3:
            os.kill(os.getpid(), signal.SIGINT)  # as a Ctrl-C would, in the middle of the run

    previous = signal.getsignal(signal.SIGINT)
    with pytest.raises(KeyboardInterrupt):
        record(simulator, [Probe.of("c", system.port, CLOCK)], output_times(1.0, 0.001), progress,
               event_grid_s=event_grid_s)
    assert signal.getsignal(signal.SIGINT) is previous  # the handler is restored
    assert simulator.get_monitor() is None  # the recorder's monitor (on the grid) is cleared
    # raised at the next row (on the grid: the next hundredth), not at the end of the run
    assert 3 <= len(rows) <= 4 and simulator.get_context().get_time() < 0.1


def test_derived_columns_are_computed_from_recorded_ones_in_their_place():
    system = ClockAndCounter()
    elapsed = VectorLayout("elapsed", [Field("since_tick", 1, "s", "time since the last tick")])
    # the time since the last 0.25 s tick, from the recorded clock: x - 0.25 (count - 1)
    since = Derived.of("d", elapsed, ("c.x", "c.count"), lambda block: (block[:, 0] - 0.25 * (block[:, 1] - 1))[:, None])
    columns, data = record(make_simulator(system), [since, Probe.of("c", system.port, CLOCK)], output_times(1.0, 0.1))
    assert columns == ("time_s", "d.since_tick", "c.x", "c.count")  # in the probes' order
    np.testing.assert_allclose(data[:, 1], np.mod(data[:, 0] + 1e-12, 0.25) - 1e-12, atol=1e-9)


class ClockAndCounterPorts(ClockAndCounter):
    """The same clock and counter, each on its own port: x (continuous) and count (held)."""

    def __init__(self):
        super().__init__()
        one = VectorLayout("one", [Field("v", 1, "1", "value")])
        self.x_port = one.declare_output(self, lambda c, o: o.SetAtIndex(0, c.get_continuous_state_vector()[0]), "x")
        self.count_port = one.declare_output(
            self, lambda c, o: o.SetAtIndex(0, c.get_discrete_state_vector()[0]), "count",
            {self.xd_ticket()})
        self.one = one


@pytest.mark.parametrize("grid, fast", [(0.25, True), (0.125, None), (0.3, False), (None, False)])
def test_rows_on_the_event_grid_are_the_post_event_rows_without_zero_length_steps(grid, fast):
    from diagrams.recording import event_grid

    tables, derivatives = [], []
    for g in (None, grid):
        system = ClockAndCounterPorts()
        simulator = make_simulator(system)
        probes = [Probe.of("x", system.x_port, system.one), Probe.of("n", system.count_port, system.one),
                  Probe.of("c", system.port, CLOCK)]
        tables.append(record(simulator, probes, output_times(2.0, 0.25), event_grid_s=g)[1])
        derivatives.append(simulator.get_integrator().get_num_derivative_evaluations())
        assert simulator.get_context().get_time() == 2.0  # it ends at the last output time, post-event
    # the same rows (on a grid finer than the events, the extra stop half-way moves the clock by an ulp)
    np.testing.assert_allclose(tables[1], tables[0], rtol=0, atol=1e-14)
    np.testing.assert_array_equal(tables[0][:, 2], np.arange(9) + 1)  # the tick at each row is counted
    np.testing.assert_allclose(tables[1][:, 3:], tables[1][:, 1:3], rtol=0, atol=1e-14)  # and by the mixed port
    if fast is not None:
        assert (derivatives[1] < derivatives[0]) == fast  # the zero-length steps are gone on the event grid only
    assert event_grid(0.25, [0.5, 1.0, 0.25]) == 0.25 and event_grid(0.25, [0.5, 0.3]) is None


@pytest.mark.parametrize("vehicle, name, seconds, grid", [("rdd2", "eskf_gps", 2.5, 0.001),
                                                          ("rdd2", "ukf_optical_flow", 2.5, 0.001),
                                                          ("cubs2", "takeoff", 3.0, 0.005)])
def test_mission_rows_on_their_event_grid_are_the_post_event_rows(vehicle, name, seconds, grid):
    # RDD2's events lie on the 1 ms rate tick, CUBS2's on the 5 ms stabilizer tick: the rows read by rewinding
    # to each output instant are the AdvancePendingEvents rows bit for bit, for fewer derivative evaluations.
    from diagrams import flight
    from vehicles import missions

    mission = flight.shortened(missions.mission(vehicle, name), seconds)
    tables, derivatives = [], []
    for use_grid in (False, True):
        built = flight.build(mission)
        assert built.event_grid_s == grid
        simulator = make_simulator(built.diagram, accuracy=flight.MISSION_ACCURACY)
        tables.append(record(simulator, built.probes, output_times(mission.duration_s, mission.output_step_s),
                             event_grid_s=built.event_grid_s if use_grid else None)[1])
        derivatives.append(simulator.get_integrator().get_num_derivative_evaluations())
    np.testing.assert_array_equal(tables[1], tables[0])
    assert derivatives[1] < derivatives[0]


def test_state_probes_read_the_numbers_of_the_ports_that_copy_the_state():
    # RDD2 records its plant state and rotor speeds straight from the continuous state: the same numbers as
    # evaluating the plant's state and rotor_speed ports (Python calcs) at each row.
    from diagrams import flight
    from diagrams.recording import StateProbe
    from systems.rigid_body import STATE
    from vehicles import missions

    mission = flight.shortened(missions.mission("rdd2", "eskf_gps"), 1.5)
    built = flight.build(mission)
    plant = built["plant"]
    assert {type(p) for p in built.probes if p.columns[0].startswith("plant.")} == {StateProbe}
    ports = [Probe.of("port.state", plant.state_port, STATE),
             Probe.of("port.rotor_speed", plant.rotor_speed_port, plant.rotor_speed_layout)]
    columns, data = record(make_simulator(built.diagram, accuracy=flight.MISSION_ACCURACY), list(built.probes) + ports,
                           output_times(mission.duration_s, mission.output_step_s), event_grid_s=built.event_grid_s)
    for name in ("state", "rotor_speed"):
        mine = [c for c in columns if c.startswith(f"plant.{name}.")]
        theirs = [c.replace("plant.", "port.", 1) for c in mine]
        np.testing.assert_array_equal(data[:, [columns.index(c) for c in mine]],
                                      data[:, [columns.index(c) for c in theirs]])
    assert np.ptp(data[:, columns.index("plant.rotor_speed.rotor_speed.1")]) > 100.0  # the rotors spun up: a real comparison


def test_a_state_probe_outside_the_state_is_refused():
    from diagrams.recording import StateProbe

    system = ClockAndCounter()
    with pytest.raises(ValueError, match=r"state probe c: entries 1..2 of layout clock lie outside the 1 continuous"):
        StateProbe.of("c", system, CLOCK, first=1)


class ClockCounterAndWitness(LeafSystem):
    """x' = 1, count += 1 at every 0.25 s tick, and ``crossed`` set to 1 by a witness event when x crosses ``at``;
    outputs ``count`` and ``crossed`` (one discrete group ``[count, crossed]``)."""

    def __init__(self, at: float):
        super().__init__()
        from pydrake.systems.framework import UnrestrictedUpdateEvent, WitnessFunctionDirection

        self.DeclareContinuousState(1)
        self.DeclareDiscreteState(2)
        self.DeclarePeriodicDiscreteUpdateEvent(0.25, 0.0, self._tick)
        self._witness = self.MakeWitnessFunction(
            "clock_at", WitnessFunctionDirection.kNegativeThenNonNegative,
            lambda c: c.get_continuous_state_vector()[0] - at, UnrestrictedUpdateEvent(self._cross))
        self.one = VectorLayout("one", [Field("v", 1, "1", "value")])
        self.count_port = self.one.declare_output(
            self, lambda c, o: o.SetAtIndex(0, c.get_discrete_state_vector()[0]), "count", {self.xd_ticket()})
        self.crossed_port = self.one.declare_output(
            self, lambda c, o: o.SetAtIndex(0, c.get_discrete_state_vector()[1]), "crossed", {self.xd_ticket()})

    def DoCalcTimeDerivatives(self, context, derivatives):
        derivatives.get_mutable_vector().SetAtIndex(0, 1.0)

    def DoGetWitnessFunctions(self, context):
        return [self._witness]

    def _tick(self, context, discrete_state):
        discrete_state.get_mutable_vector().SetAtIndex(0, context.get_discrete_state_vector()[0] + 1.0)

    def _cross(self, context, event, state):
        state.get_mutable_discrete_state().get_mutable_vector().SetAtIndex(1, 1.0)


def test_a_witness_event_just_after_a_row_instant_is_not_in_that_row():
    # The row at 0.25 is the post-event context of 0.25: the witness event at 0.26 (inside the next grid step)
    # belongs to the row at 0.5, on the grid as in general.
    tables = []
    for g in (None, 0.25):
        system = ClockCounterAndWitness(0.26)
        probes = [Probe.of("n", system.count_port, system.one), Probe.of("w", system.crossed_port, system.one)]
        tables.append(record(make_simulator(system), probes, output_times(1.0, 0.25), event_grid_s=g)[1])
    np.testing.assert_array_equal(tables[0][:, 2], [0, 0, 1, 1, 1])
    np.testing.assert_array_equal(tables[1], tables[0])


def test_an_error_while_reading_a_row_on_the_grid_is_raised_as_itself():
    system = ClockAndCounterPorts()

    def fails_late(context, output):
        if context.get_time() > 0.6:
            raise ValueError("probe failed at the row")
        output.SetAtIndex(0, 0.0)

    port = system.one.declare_output(system, fails_late, "late")
    simulator = make_simulator(system)
    with pytest.raises(ValueError, match="probe failed at the row"):
        record(simulator, [Probe.of("late", port, system.one)], output_times(1.0, 0.25), event_grid_s=0.25)
    assert simulator.get_monitor() is None  # the recorder's monitor is gone
    assert simulator.get_context().get_time() < 1.0  # stopped at the failing row, not run to the end
