"""The fixed-wing LeafSystems document their ports: each ``.. pydrake_system::`` block lists the declared
port names in declaration order, and each port has an attribute named after it (``<port>_port``)."""

from __future__ import annotations

import re

import pytest

from controllers.pid import PidParameters, SampledPid
from vehicles.cubs2 import params as cubs2
from vehicles.cubs2.mission_logic import LAP_MISSION_STATUS, MissionLogic, MissionLogicParameters
from vehicles.cubs2.outer_loop import OuterLoop
from vehicles.cubs2.surrogate import OnboardStabilizerSurrogate
from vehicles.templates.fixed_wing import FixedWingPlant


def documented_ports(doc: str) -> tuple[str, list[str], list[str]]:
    """``(name, input_ports, output_ports)`` of the docstring's ``.. pydrake_system::`` block."""
    block = doc.split(".. pydrake_system::", 1)[1]
    name = re.search(r"name:\s*(\w+)", block).group(1)

    def ports(key):
        m = re.search(rf"{key}:\n((?:\s*- \w+\n)+)", block)
        return re.findall(r"- (\w+)", m.group(1)) if m else []

    return name, ports("input_ports"), ports("output_ports")


SYSTEMS = {
    "FixedWingPlant": lambda: FixedWingPlant(cubs2.CUBS2),
    "FixedWingPlant (gear off)": lambda: FixedWingPlant(cubs2.parameters(disable_ground=1.0)),
    "OuterLoop": OuterLoop,
    "OnboardStabilizerSurrogate": OnboardStabilizerSurrogate,
    "MissionLogic": lambda: MissionLogic(MissionLogicParameters.pattern()),
    "SampledPid": lambda: SampledPid(PidParameters(kp=1.0)),
}


@pytest.mark.parametrize("label", SYSTEMS)
def test_docstring_block_lists_the_declared_ports_and_attributes_follow_the_names(label):
    system = SYSTEMS[label]()
    name, inputs, outputs = documented_ports(type(system).__doc__)
    assert name == label.split()[0]
    assert inputs == [system.get_input_port(i).get_name() for i in range(system.num_input_ports())]
    assert outputs == [system.get_output_port(i).get_name() for i in range(system.num_output_ports())]
    for i, port_name in enumerate(inputs):
        assert getattr(system, f"{port_name}_port").get_index() == system.get_input_port(i).get_index()
    for i, port_name in enumerate(outputs):
        assert getattr(system, f"{port_name}_port").get_index() == system.get_output_port(i).get_index()


def test_lap_mission_status_layout_keeps_the_mission_status_port_name():
    logic = MissionLogic(MissionLogicParameters.laps())
    assert LAP_MISSION_STATUS.name == "lap_mission_status"
    assert logic.mission_status_port.get_name() == "mission_status"
