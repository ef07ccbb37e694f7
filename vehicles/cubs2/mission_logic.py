"""CUBS2 scenario logic: the PatternMission lap counter and landing latch, and the Mission lap counter.

Reference: ``Vehicles/Cubs2/Test/Scenarios.mo`` of CogniPilot/modelica_models (cubs2.md §9). The
logic runs on the outer loop's 0.02 s clock and reads *that tick's* ``currentWaypoint`` (the
segment the outer loop flies from the next tick on, :data:`~vehicles.cubs2.outer_loop.OUTER_LOOP_STATUS`
``current_waypoint``) and the plant's z at that instant. One tick, :func:`lap_step`, pure::

    counted  = previous_waypoint == n_segments and current_waypoint == 1
               [pattern only: and not landing and z > lap_altitude_m (2.0 m)]
    lap_count        += counted
    previous_waypoint = current_waypoint
    landing           = landing or lap_count >= landing_laps (2)     [pattern only; latches]

and the continuous overrides of the pattern (:func:`overrides`, evaluated on the current z)::

    stick  = landing_stick (0, -0.25, 0, 0.12) if landing else the outer loop's command
    armed  = 0 if landing and z < disarm_altitude_m (0.4 m) else 1
    phase  = 3 if landing, 2 if z > phase_altitude_m (0.4 m), else 1

The Mission (kind ``"laps"``) counts laps only: no altitude gate, no landing, the sticks pass
through, always armed, phase 1 (the reference's Mission has no ``missionPhase``; the stage
table's default is 1). Geometry note (§9): after segment ``n`` the route's first segment ends
where the last one ended, so the outer loop moves on to segment 2 on the very next tick: the
``current_waypoint == 1`` that counts a lap lasts exactly one tick.

Drake (:class:`MissionLogic`): a separate LeafSystem would see ``current_waypoint`` one tick late
(simultaneous updates read the pre-event context, architecture.md §7), and start the landing
0.02 s later than the reference. cubs2.md §9 suggests evaluating the logic inside the avionics
system right after the outer-loop tick; the outer loop is its own system here, so this system
uses a **deferred commit** instead, which is exact at every tick:

* its discrete state holds the memory *before* the latest tick, ``(lap_count, previous_waypoint,
  landing)`` of tick ``k - 1``, plus the plant z sampled at tick ``k``;
* its outputs apply :func:`lap_step` on the fly to that memory, the stored z and the outer loop's
  *current* ``current_waypoint`` (a state output, so no algebraic loop): between ``t_k``
  (post-event) and ``t_{k+1}`` (pre-event) they are exactly the reference's tick-``k`` values;
* its periodic update at ``t_{k+1}`` (period and offset equal to the outer loop's) reads the
  pre-event context, where the outer loop still shows tick ``k``'s waypoint, commits tick ``k``
  (the same :func:`lap_step` on the same arguments) and samples the new z.

So a post-event row at ``t_k`` shows the lap count and landing latch of tick ``k``, computed from
tick ``k``'s waypoint, as in the reference. What remains is the surrogate's usual same-instant
skew (:class:`~vehicles.cubs2.surrogate.OnboardStabilizerSurrogate`): its 200 Hz hold sample at
``t_k`` reads the pre-event sticks, so the landing override, like every outer-loop stick,
reaches the surfaces one 5 ms hold period later than in the reference.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from geometry import checks
from geometry.checks import FINITE, POSITIVE
from systems import rigid_body as rb
from systems.avionics import ARMED
from systems.layouts import Field, VectorLayout

from .outer_loop import OUTER_LOOP_STATUS, PILOT_COMMAND

KINDS = ("pattern", "laps")
_WAYPOINT = OUTER_LOOP_STATUS.slice("current_waypoint").start
_Z = rb.STATE.slice("position_world").start + 2


@dataclass(frozen=True)
class MissionLogicParameters:
    """The scenario logic (module docstring; immutable). Build one with :meth:`pattern` or :meth:`laps`."""

    kind: str
    """``"pattern"`` (laps, landing latch, overrides) or ``"laps"`` (lap counter only)."""
    n_segments: int = 6
    """The route's segment count: a lap is the wrap from segment ``n_segments`` to 1 (>= 1)."""
    lap_altitude_m: float = 2.0
    """Pattern: a wrap counts only while the plant z is above this (m)."""
    landing_laps: int = 2
    """Pattern: the landing latches once this many laps are counted (>= 1)."""
    disarm_altitude_m: float = 0.4
    """Pattern: once landing, the stabilizer is disarmed below this z (m)."""
    phase_altitude_m: float = 0.4
    """Pattern: ``mission_phase`` is 2 above this z (m), 1 below, 3 once landing."""
    landing_stick: tuple = (0.0, -0.25, 0.0, 0.12)
    """Pattern: sticks ``(roll, pitch, yaw, throttle)`` while landing (negative pitch stick: nose up)."""
    sample_period_s: float = 0.02
    """Tick period (s), > 0: must equal the outer loop's (the deferred commit relies on it)."""

    def __post_init__(self):
        owner = "MissionLogicParameters"
        if self.kind not in KINDS:
            raise ValueError(f"{owner}.kind must be one of {', '.join(KINDS)}, got {self.kind!r}")
        for name in ("n_segments", "landing_laps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f"{owner}.{name} must be an integer >= 1, got {value!r}")
            object.__setattr__(self, name, int(value))
        checks.validate_fields(self, {"lap_altitude_m": (FINITE, "m"), "disarm_altitude_m": (FINITE, "m"),
                                      "phase_altitude_m": (FINITE, "m"), "sample_period_s": (POSITIVE, "s")})
        stick = checks.finite_array(f"{owner}.landing_stick", self.landing_stick)
        if stick.shape != (4,):
            raise ValueError(f"{owner}.landing_stick must be 4 sticks (roll, pitch, yaw, throttle), got {stick.shape}")
        object.__setattr__(self, "landing_stick", tuple(stick.tolist()))

    @classmethod
    def pattern(cls, n_segments: int = 6, **changes) -> "MissionLogicParameters":
        """The PatternMission logic (two laps above 2 m, then the latched landing)."""
        return cls(kind="pattern", n_segments=n_segments, **changes)

    @classmethod
    def laps(cls, n_segments: int = 6, **changes) -> "MissionLogicParameters":
        """The Mission lap counter (no altitude gate, no landing)."""
        return cls(kind="laps", n_segments=n_segments, **changes)


class LapMemory(NamedTuple):
    """The logic's memory after a tick (the reference's ``lapCount``, ``previousWaypoint``, ``landing``)."""

    lap_count: int
    previous_waypoint: int
    landing: bool


INITIAL_MEMORY = LapMemory(0, 1, False)
"""Before the first tick: no lap, segment 1, not landing."""


def lap_step(params: MissionLogicParameters, memory: LapMemory, current_waypoint, z_m: float) -> LapMemory:
    """One tick: count a lap on the ``n_segments -> 1`` wrap, remember the waypoint, latch the landing; pure."""
    wp = int(round(float(current_waypoint)))
    pattern = params.kind == "pattern"
    counted = memory.previous_waypoint == params.n_segments and wp == 1
    if pattern:
        counted = counted and not memory.landing and float(z_m) > params.lap_altitude_m
    laps = memory.lap_count + (1 if counted else 0)
    landing = pattern and (memory.landing or laps >= params.landing_laps)
    return LapMemory(laps, wp, landing)


class Overrides(NamedTuple):
    """What the logic asks of the avionics at an instant (module docstring)."""

    pilot_command: tuple
    """The sticks the stabilizer receives."""
    armed: float
    """1.0 armed, 0.0 disarmed."""
    mission_phase: int
    """1 on the ground, 2 in the air, 3 landing (pattern); always 1 for the lap counter."""


def pilot_stick(params: MissionLogicParameters, landing: bool, command) -> tuple:
    """The sticks the stabilizer receives: the landing stick once landing (pattern), else ``command``; pure."""
    if params.kind == "pattern" and landing:
        return params.landing_stick
    return tuple(command.tolist()) if isinstance(command, np.ndarray) else tuple(float(c) for c in command)


def armed_level(params: MissionLogicParameters, landing: bool, z_m: float) -> float:
    """1.0 armed, 0.0 once landing (pattern) below ``disarm_altitude_m``; pure."""
    return 0.0 if (params.kind == "pattern" and landing and float(z_m) < params.disarm_altitude_m) else 1.0


def mission_phase(params: MissionLogicParameters, landing: bool, z_m: float) -> int:
    """1 on the ground, 2 in the air, 3 landing (pattern); always 1 for the lap counter; pure."""
    if params.kind != "pattern":
        return 1
    return 3 if landing else (2 if float(z_m) > params.phase_altitude_m else 1)


def overrides(params: MissionLogicParameters, landing: bool, command, z_m: float) -> Overrides:
    """The stick selection, the armed level and the phase for ``landing`` at plant height ``z_m``; pure."""
    return Overrides(pilot_stick(params, landing, command), armed_level(params, landing, z_m),
                     mission_phase(params, landing, z_m))


LAP_MISSION_STATUS = VectorLayout("lap_mission_status", [
    Field("lap_count", 1, "1", "laps counted so far (the reference's lapCount)"),
    Field("landing", 1, "1", "1 once the landing has latched"),
    Field("armed", 1, "1", "armed level sent to the stabilizer (0 or 1)"),
    Field("mission_phase", 1, "1", "1 ground, 2 airborne, 3 landing (pattern); 1 for the lap counter"),
    Field("previous_waypoint", 1, "1", "the tick's current_waypoint, remembered for the next lap test"),
])
"""The logic's diagnostics, the ``mission_status`` output (trace columns ``mission_logic.mission_status.*``)."""


_STATE = VectorLayout("mission_logic_state", [
    Field("lap_count", 1, "1"), Field("previous_waypoint", 1, "1"), Field("landing", 1, "1"),
    Field("tick_z", 1, "m", "plant z sampled at the latest tick"),
    Field("started", 1, "1", "1 once the first tick has been sampled"),
])


class MissionLogic(LeafSystem):
    """The scenario logic on the outer loop's clock, with the deferred commit (module docstring; float only).

    ::

        command           (4) ──▶ ┌──────────────┐ ──▶ pilot_command  (4)
        outer_loop_status (11) ─▶ │ MissionLogic │ ──▶ armed          (1)
        vehicle_state     (13) ─▶ └──────────────┘ ──▶ mission_status (5)

    .. pydrake_system::

        name: MissionLogic
        input_ports:
        - command
        - outer_loop_status
        - vehicle_state
        output_ports:
        - pilot_command
        - armed
        - mission_status

    Port attributes: ``command_port``, ``outer_loop_status_port``, ``vehicle_state_port``,
    ``pilot_command_port``, ``armed_port``, ``mission_status_port``.

    Inputs: ``command`` (:data:`~vehicles.cubs2.outer_loop.PILOT_COMMAND`, the outer loop's
    sticks), ``outer_loop_status`` (:data:`~vehicles.cubs2.outer_loop.OUTER_LOOP_STATUS`; only
    ``current_waypoint`` is read) and ``vehicle_state`` (the plant's 13-entry state; only z is
    read). Outputs: ``pilot_command`` (the stick selection, for the stabilizer), ``armed``
    (:data:`ARMED`, for the stabilizer's ``armed`` input) and ``mission_status``
    (:data:`LAP_MISSION_STATUS`). Every output feeds through from ``outer_loop_status`` (the
    current tick's waypoint); ``pilot_command`` also from ``command``, ``armed`` and
    ``mission_status`` from ``vehicle_state`` (the continuous z of the overrides; the pattern only: the lap
    counter's depend on the ticks alone), each declaring only what it reads (so Drake recomputes the sticks
    at the ticks, not as the plant moves);
    connect them to state outputs (the outer loop's, the plant's), as the mission diagram does,
    and no algebraic loop forms.

    Timing: one periodic discrete update every ``params.sample_period_s`` at offset 0 (the outer
    loop's schedule) commits the previous tick and samples z. Before the first tick the outputs
    show :data:`INITIAL_MEMORY`.
    """

    def __init__(self, params: MissionLogicParameters):
        super().__init__()
        self.params = checks.instance_of("params", params, MissionLogicParameters)
        self.command_port = PILOT_COMMAND.declare_input(self, "command")
        self.outer_loop_status_port = OUTER_LOOP_STATUS.declare_input(self, "outer_loop_status")
        self.vehicle_state_port = self.DeclareVectorInputPort("vehicle_state", rb.STATE_SIZE)
        initial = _STATE.pack(lap_count=0, previous_waypoint=INITIAL_MEMORY.previous_waypoint, landing=0,
                              tick_z=0.0, started=0)
        self._state_index = self.DeclareDiscreteState(BasicVector(initial))
        self.DeclarePeriodicDiscreteUpdateEvent(params.sample_period_s, 0.0, self._update)
        # The tick memory changes only at the ticks (this system's and the outer loop's discrete state): one cache
        # entry. Each output declares what it reads, so the sticks are not recomputed as the plant moves.
        memory = {self.xd_ticket(), self.input_port_ticket(self.outer_loop_status_port.get_index())}
        command = {self.input_port_ticket(self.command_port.get_index())}
        # Only the pattern's overrides read z: the lap counter's armed and status change at the ticks alone.
        self._reads_z = params.kind == "pattern"
        z = {self.input_port_ticket(self.vehicle_state_port.get_index())} if self._reads_z else set()
        self._memory_cache = self.DeclareCacheEntry(
            "tick memory", ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc_memory), memory)
        self.pilot_command_port = PILOT_COMMAND.declare_output(self, self._calc_pilot_command, "pilot_command",
                                                               memory | command)
        self.armed_port = ARMED.declare_output(self, self._calc_armed, "armed", memory | z)
        self.mission_status_port = LAP_MISSION_STATUS.declare_output(self, self._calc_status, "mission_status",
                                                                     memory | z)

    def tick_memory(self, context) -> LapMemory:
        """The memory after the latest tick (the reference's values at this instant); ``context`` is this system's."""
        x = context.get_discrete_state(self._state_index).get_value().tolist()
        memory = LapMemory(int(round(x[0])), int(round(x[1])), x[2] > 0.5)
        if x[4] < 0.5:
            return memory
        return lap_step(self.params, memory, self.outer_loop_status_port.Eval(context)[_WAYPOINT], x[3])

    def _calc_memory(self, context, value):
        value.set_value(self.tick_memory(context))

    def _z(self, context) -> float:
        return self.vehicle_state_port.Eval(context)[_Z]

    def _update(self, context, discrete_state):
        memory = self._memory_cache.Eval(context)  # commits the previous tick (pre-event waypoint, its stored z)
        z = float(self.vehicle_state_port.Eval(context)[_Z])
        discrete_state.set_value(self._state_index, np.array([memory.lap_count, memory.previous_waypoint,
                                                              float(memory.landing), z, 1.0]))

    def _calc_pilot_command(self, context, output):
        output.SetFromVector(np.array(pilot_stick(self.params, self._memory_cache.Eval(context).landing,
                                                  self.command_port.Eval(context))))

    def _calc_armed(self, context, output):
        landing = self._memory_cache.Eval(context).landing  # z matters only once landing: not read before
        output.SetAtIndex(0, armed_level(self.params, landing, self._z(context)) if landing else 1.0)

    def _calc_status(self, context, output):
        memory = self._memory_cache.Eval(context)
        z = self._z(context) if self._reads_z else 0.0  # (armed_level and mission_phase ignore z but in a pattern)
        landing = memory.landing
        output.SetFromVector(np.array([memory.lap_count, float(landing), armed_level(self.params, landing, z),
                                       mission_phase(self.params, landing, z), memory.previous_waypoint], dtype=float))
