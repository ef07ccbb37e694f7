"""Test helpers for the FMU export: record a subsystem's inputs and outputs in a flown mission, feed an FMU.

:func:`record_io` flies a mission diagram and, at every grid time, records what the subsystem's
input ports carry and what its output ports show *before* the updates due at that instant (the
FMU's semantics: inputs set at ``t`` are read by the updates at ``t``; outputs read after a step to
``t`` precede the updates at ``t``), and also the inputs after those updates (what a plant integrates
over the next step).
"""

from __future__ import annotations

import numpy as np

from qualification.export import variables as fv
from systems.simulation import make_simulator


def record_io(built, subsystem: str, times, accuracy: float):
    """``{"inputs_pre", "inputs_post", "outputs"}``: ``{port name: (len(times), size) array}`` each."""
    system = built[subsystem]
    simulator = make_simulator(built.diagram, accuracy=accuracy)
    root = simulator.get_mutable_context()
    inputs = [system.get_input_port(i) for i in range(system.num_input_ports())]
    outputs = [system.get_output_port(i) for i in range(system.num_output_ports())]
    connected = [p for p in inputs if _connected(built.diagram, system, p)]
    rec = {key: {p.get_name(): np.empty((len(times), p.size())) for p in ports}
           for key, ports in (("inputs_pre", connected), ("inputs_post", connected), ("outputs", outputs))}
    for k, t in enumerate(times):
        if t > root.get_time():
            simulator.AdvanceTo(t)
        context = system.GetMyContextFromRoot(root)
        for p in connected:
            rec["inputs_pre"][p.get_name()][k] = p.Eval(context)
        for p in outputs:
            rec["outputs"][p.get_name()][k] = p.Eval(context)
        simulator.AdvancePendingEvents()
        context = system.GetMyContextFromRoot(root)
        for p in connected:
            rec["inputs_post"][p.get_name()][k] = p.Eval(context)
    return rec


def _connected(diagram, system, port) -> bool:
    return any(sink.get_name() == system.get_name() and int(index) == port.get_index()
               for (sink, index) in diagram.connection_map())


def input_signal(port_values: dict, times, system) -> np.ndarray:
    """An fmpy input array (``time`` + one column per FMU input variable) from recorded port values."""
    columns = [("time", np.float64)]
    data = [np.asarray(times)]
    for name, values in port_values.items():
        for v in fv.port_variables(system.GetInputPort(name)):
            columns.append((v.name, np.float64))
            data.append(values[:, v.index])
    signal = np.zeros(len(times), dtype=np.dtype(columns))
    for (name, _), column in zip(columns, data):
        signal[name] = column
    return signal


def output_matrix(result, port, system) -> np.ndarray:
    """The FMU result's columns of output ``port`` as a (rows, size) array."""
    names = [v.name for v in fv.port_variables(system.GetOutputPort(port))]
    return np.column_stack([result[n] for n in names])
