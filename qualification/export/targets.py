"""The export targets: which system of which mission each FMU wraps, and how to make it with new parameters.

Every target takes its system from the mission diagram that the vehicle's registered builder
makes (:func:`diagrams.flight.build`), so the FMU wraps the system the missions fly, configured
the same way (the RDD2 cascade with the gains of its parameters, the estimator with the
configuration the filter was told, the plants with their parameter sets and initial states). A
target's recipe lists the system's parameter records (what the FMU offers as tunable parameters)
and makes a fresh system from changed records.

=================  =========  =============  ==========  ================================================
target             vehicle    mission        subsystem   wraps
=================  =========  =============  ==========  ================================================
rdd2-controller    rdd2       truth          controller  CascadedController (log-linear law, rate loop,
                                                         allocation)
rdd2-estimator     rdd2       eskf_gps       estimator   StrapdownEstimatorSystem over the ESKF, GPS aided
rdd2-plant         rdd2       truth          plant       QuadrotorPlant (RDD2 parameters, gear contact)
cubs2-controller   cubs2      mission        outer_loop  OuterLoop (50 Hz, the mission's route)
cubs2-plant        cubs2      mission        plant       FixedWingPlant (CUBS2 parameters, wheels)
=================  =========  =============  ==========  ================================================
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

SAMPLED, PLANT = "sampled", "plant"
"""Target kinds. The recipes import their systems when called, so listing the targets imports no Drake."""


@dataclass(frozen=True)
class Recipe:
    """A target's system as the mission built it, its parameter records and how to make it again."""

    system: object
    records: dict
    """``{prefix: record}``: the parameter records (frozen dataclasses) the FMU exposes."""
    make: Callable
    """``make(records, initial_state) -> LeafSystem`` (``initial_state`` None for sampled systems)."""
    state_layout: object = None
    """Plants: the layout of the continuous state (the ``initial_state`` parameters)."""
    initial_state: object = None
    counts: Callable | None = None
    """Plants: ``counts(system, context) -> (touchdowns, liftoffs)`` per contact point."""
    input_start: dict = None
    """``{input port name: values}``: what each input carries at the mission's start (None: unconnected
    in the mission, an optional input)."""


@dataclass(frozen=True)
class Target:
    """One export target (module docstring table)."""

    name: str
    vehicle: str
    mission: str
    subsystem: str
    kind: str
    model_name: str
    """The FMU's model name and identifier (its binary is called so)."""
    description: str
    recipe: Callable
    """``recipe(built: MissionDiagram) -> Recipe``."""

    def build(self) -> Recipe:
        """The recipe of this target's system, from a freshly built mission diagram (no noise)."""
        from diagrams import flight
        from vehicles import missions

        built = flight.build(missions.mission(self.vehicle, self.mission), noise=False)
        recipe = self.recipe(built)
        return replace(recipe, input_start=initial_inputs(built.diagram, recipe.system))


def initial_inputs(diagram, system) -> dict:
    """The value every input port of ``system`` (a subsystem of ``diagram``) is fed at the default start."""
    context = diagram.CreateDefaultContext()
    sources = {(sink.get_name(), int(index)): (source, int(out)) for (sink, index), (source, out)
               in diagram.connection_map().items()}
    out = {}
    for i in range(system.num_input_ports()):
        port = system.get_input_port(i)
        source = sources.get((system.get_name(), i))
        if source is None:
            out[port.get_name()] = None
            continue
        upstream, index = source
        out[port.get_name()] = np.array(upstream.get_output_port(index).Eval(
            upstream.GetMyContextFromRoot(context)), dtype=float)
    return out


def _cascade(built) -> Recipe:
    from controllers.multirotor.cascade import CascadedController

    c = built["controller"]
    return Recipe(c, {"log_linear": c.log_linear, "rate_loop": c.rate_loop},
                  lambda r, _x0: CascadedController(r["log_linear"], r["rate_loop"], c.allocation, c.hold_guidance))


def _estimator(built) -> Recipe:
    from estimators.backends import BACKENDS
    from estimators.system import StrapdownEstimatorSystem

    backend = BACKENDS[built.mission.estimator]
    return Recipe(built["estimator"], {"estimator": built.estimator},
                  lambda r, _x0: StrapdownEstimatorSystem(backend(r["estimator"])))


def _quadrotor(built) -> Recipe:
    from vehicles.templates.quadrotor import QuadrotorPlant

    p = built["plant"]
    return Recipe(p, {"plant": p.params}, lambda r, x0: QuadrotorPlant(r["plant"], x0), p.state_layout,
                  p.x0, lambda s, context: s.contact_counts(context))


def _outer_loop(built) -> Recipe:
    from vehicles.cubs2.outer_loop import OuterLoop

    loop = built["outer_loop"]
    return Recipe(loop, {"outer_loop": loop.params}, lambda r, _x0: OuterLoop(r["outer_loop"]))


def _fixed_wing(built) -> Recipe:
    from systems import rigid_body
    from vehicles.templates.fixed_wing import FixedWingPlant

    p = built["plant"]
    return Recipe(p, {"plant": p.params}, lambda r, x0: FixedWingPlant(r["plant"], x0), rigid_body.STATE,
                  p.x0, lambda s, context: s.contact_events.counts(context))


TARGETS = {t.name: t for t in (
    Target("rdd2-controller", "rdd2", "truth", "controller", SAMPLED, "Rdd2Controller",
           "RDD2 flight controller: log-linear SE_2(3)/SO(3) guidance (5 ms), rate loop and allocation (1 ms)",
           _cascade),
    Target("rdd2-estimator", "rdd2", "eskf_gps", "estimator", SAMPLED, "Rdd2Estimator",
           "RDD2 navigation estimator: GPS-aided strapdown ESKF", _estimator),
    Target("rdd2-plant", "rdd2", "truth", "plant", PLANT, "Rdd2Plant",
           "RDD2 quadrotor plant: rigid body, motors, drag, landing-gear contact (touchdowns located by witnesses)",
           _quadrotor),
    Target("cubs2-controller", "cubs2", "mission", "outer_loop", SAMPLED, "Cubs2Controller",
           "CUBS2 outer loop (50 Hz): guidance, TECS, attitude, takeoff phase; pilot-style sticks out",
           _outer_loop),
    Target("cubs2-plant", "cubs2", "mission", "plant", PLANT, "Cubs2Plant",
           "CUBS2 fixed-wing plant: aerodynamics, propulsion, control surfaces, wheels (touchdowns located by "
           "witnesses)", _fixed_wing),
)}
"""Every export target by name."""


def target(name: str) -> Target:
    """The target ``name``; ValueError listing the valid names otherwise."""
    if name not in TARGETS:
        raise ValueError(f"unknown export target {name!r}; targets: {', '.join(TARGETS)}, all")
    return TARGETS[name]
