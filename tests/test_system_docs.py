"""Every Drake system of the project documents its ports as Drake's own Python systems do.

1. A static scan (``ast``) of the project packages finds every class that is a LeafSystem
   (through ``LeafSystem``, ``LeafSystem_[T]`` or another system class of the project) and every
   ``@TemplateSystem.define`` template; an import-time scan (``inspect``) must find no system the
   static scan missed. Each one's docstring carries exactly one ``.. pydrake_system::`` block
   (name, input_ports, output_ports). A class that other system classes derive from and that no
   factory builds (``SampledSensor``) is an abstract base: its subclasses are checked instead.
2. Each system is built through :data:`FACTORIES` (real parameter sets: RDD2 and CUBS2, their
   gains, avionics and missions); a system without a factory fails. The block's name, input port
   names and output port names, in declaration order, must equal the declared ones.
3. For every declared port ``p`` the instance has an attribute ``<p>_port`` that is that port
   (same system, kind, index and name). Templates are checked in every scalar type they offer.

Every problem of a system is listed in its failure message; nothing is skipped.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
import re
from functools import cache
from pathlib import Path

import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.symbolic import Expression
from pydrake.systems.framework import InputPort_, LeafSystem_, OutputPort_
from pydrake.systems.scalar_conversion import TemplateSystem

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("geometry", "systems", "planning", "estimators", "controllers", "vehicles", "diagrams", "qualification")
LEAF_BASES = {"LeafSystem", "LeafSystem_", "VectorSystem", "VectorSystem_"}
BLOCK = ".. pydrake_system::"
SCALARS = (float, AutoDiffXd, Expression)
CONVERSIONS = {AutoDiffXd: "ToAutoDiffXd", Expression: "ToSymbolic"}


# --- the static scan -----------------------------------------------------------------------------


class Found:
    """A system definition found by the scan: a class or a ``TemplateSystem`` template."""

    def __init__(self, module: str, name: str, kind: str, doc: str | None, line: int, bases=()):
        self.module, self.name, self.kind, self.doc, self.line = module, name, kind, doc, line
        self.bases = tuple(bases)  # the project base classes (by name), for the abstract-base rule

    @property
    def system_name(self) -> str:
        """The name in the block: the class name, or the template's without its trailing ``_``."""
        return self.name[:-1] if self.kind == "template" and self.name.endswith("_") else self.name

    @property
    def where(self) -> str:
        return f"{self.module}.{self.name} ({self.module.replace('.', '/')}.py:{self.line})"

    def definition(self):
        """The class or the template object."""
        return getattr(importlib.import_module(self.module), self.name)

    def float_class(self):
        """The class (a template's float instantiation)."""
        return self.definition()[float] if self.kind == "template" else self.definition()


def _base_name(node) -> str | None:
    """``LeafSystem``, ``framework.LeafSystem`` and ``LeafSystem_[T]`` all name ``LeafSystem...``."""
    if isinstance(node, ast.Subscript):
        node = node.value
    if isinstance(node, ast.Attribute):
        return node.attr
    return node.id if isinstance(node, ast.Name) else None


def _is_template_define(decorator) -> bool:
    return (isinstance(decorator, ast.Call) and isinstance(decorator.func, ast.Attribute)
            and decorator.func.attr == "define" and _base_name(decorator.func.value) == "TemplateSystem")


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


@cache
def definitions() -> tuple[Found, ...]:
    """Every system definition of :data:`PACKAGES` (static: the files are parsed, not run)."""
    templates, candidates = [], []  # candidates: (module, ClassDef) outside templates
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            module = _module_name(path)
            tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
            in_template = set()
            for node in ast.walk(tree):
                if isinstance(node, ast.FunctionDef) and any(map(_is_template_define, node.decorator_list)):
                    inner = [c for c in ast.walk(node) if isinstance(c, ast.ClassDef)]
                    in_template.update(id(c) for c in inner)
                    doc = ast.get_docstring(inner[0], clean=True) if inner else None
                    templates.append(Found(module, node.name, "template", doc, node.lineno))
            candidates += [(module, node) for node in ast.walk(tree)
                           if isinstance(node, ast.ClassDef) and id(node) not in in_template]
    # LeafSystem bases first, then (to a fixed point) the project's system classes as bases
    classes, known, grew = {}, set(LEAF_BASES), True
    while grew:
        grew = False
        for module, node in candidates:
            bases = [_base_name(b) for b in node.bases]
            if (module, node.lineno) not in classes and any(b in known for b in bases):
                classes[module, node.lineno] = Found(module, node.name, "class", ast.get_docstring(node, clean=True),
                                                     node.lineno, [b for b in bases if b not in LEAF_BASES])
                known.add(node.name)
                grew = True
    return (*templates, *classes.values())


@cache
def scan() -> dict[str, Found]:
    """:func:`definitions` by system name (the names are unique: ``test_system_names_are_unique``)."""
    return {item.system_name: item for item in definitions()}


# --- the block -----------------------------------------------------------------------------------


def documented_ports(doc: str | None) -> tuple[str | None, list[str], list[str], list[str]]:
    """``(name, input_ports, output_ports, problems)`` of the docstring's ``.. pydrake_system::`` block."""
    if not doc:
        return None, [], [], ["no docstring"]
    lines = inspect.cleandoc(doc).splitlines()
    starts = [i for i, line in enumerate(lines) if line.strip() == BLOCK]
    if len(starts) != 1:
        return None, [], [], [f"the docstring has {len(starts)} '{BLOCK}' blocks, not one"]
    indent = len(lines[starts[0]]) - len(lines[starts[0]].lstrip())
    body = []
    for line in lines[starts[0] + 1:]:
        if line.strip() and len(line) - len(line.lstrip()) <= indent:
            break  # the block ends at the first line indented no deeper than the directive
        if line.strip():
            body.append(line.strip())
    name, ports, key, problems = None, {"input_ports": [], "output_ports": []}, None, []
    for text in body:
        if text.startswith("- "):
            entry = text[2:].strip()
            if key not in ports:
                problems.append(f"block: port {entry!r} outside input_ports/output_ports")
            elif not re.fullmatch(r"\w+", entry):
                problems.append(f"block: {key} entry {entry!r} is not a port name")
            else:
                ports[key].append(entry)
        elif text.startswith("name:"):
            name, key = text[5:].strip(), "name"
        elif text in ("input_ports:", "output_ports:"):
            key = text[:-1]
        else:
            problems.append(f"block: unexpected line {text!r}")
    if name is None:
        problems.append("block: no 'name:' line")
    return name, ports["input_ports"], ports["output_ports"], problems


def port_problems(system, label: str) -> list[str]:
    """Everything wrong with ``system``'s block (port lists) and port attributes, as messages."""
    _, inputs, outputs, problems = documented_ports(type(system).__doc__)
    problems = [f"{label}: {p}" for p in problems]
    declared_in = [system.get_input_port(i).get_name() for i in range(system.num_input_ports())]
    declared_out = [system.get_output_port(i).get_name() for i in range(system.num_output_ports())]
    if inputs != declared_in:
        problems.append(f"{label}: block input_ports {inputs} != declared {declared_in}")
    if outputs != declared_out:
        problems.append(f"{label}: block output_ports {outputs} != declared {declared_out}")
    for kind, port_template, declared in (("input", InputPort_, declared_in), ("output", OutputPort_, declared_out)):
        port_classes = tuple(port_template[T] for T in SCALARS)
        for i, port_name in enumerate(declared):
            attr = getattr(system, f"{port_name}_port", None)
            if attr is None:
                problems.append(f"{label}: no attribute {port_name}_port for {kind} port {i} {port_name!r}")
            elif not (isinstance(attr, port_classes) and attr.get_system() is system and attr.get_index() == i
                      and attr.get_name() == port_name):
                problems.append(f"{label}: {port_name}_port is not {kind} port {i} {port_name!r}")
    return problems


# --- the factories -------------------------------------------------------------------------------
# The parameter sets are imported inside the helpers, so that a module moved on another branch
# fails only the cases that use it.


def _rdd2():
    from vehicles.rdd2.params import RDD2

    return RDD2


def _rdd2_gains():
    from vehicles.rdd2 import gains

    return gains.log_linear(_rdd2()), gains.rate_loop(_rdd2()), gains.allocation(_rdd2())


@cache
def _rdd2_eskf_gps():
    """The RDD2 vehicle, its ``eskf_gps`` mission, that mission's sensor suite and estimator configuration."""
    from vehicles import missions, registry
    from vehicles.templates import quadrotor

    vehicle = registry.vehicle("rdd2")
    mission = missions.mission("rdd2", "eskf_gps")
    suite = vehicle.avionics.sensor_suite(mission)
    start = quadrotor.initial_state(vehicle.parameters)[:3].tolist()
    return vehicle, mission, suite, vehicle.avionics.estimator_config(mission, suite, _rdd2().gravity_m_s2, start)


def _rdd2_plan():
    from planning.waypoints import WaypointTrajectory

    mission = _rdd2_eskf_gps()[1]
    return WaypointTrajectory(mission.waypoints_enu_m, nominal_speed=mission.nominal_speed_m_s,
                              minimum_duration=mission.minimum_segment_duration_s)


def _estimator(kind: str):
    from estimators.eskf import EskfEstimator
    from estimators.fixed_lag import FixedLagEstimator
    from estimators.ukf import UkfEstimator

    config = _rdd2_eskf_gps()[3]
    return {"eskf": lambda: EskfEstimator(config), "ukf": lambda: UkfEstimator(config),
            "fixed_lag": lambda: FixedLagEstimator(EskfEstimator(config))}[kind]()


def _cubs2(**changes):
    from vehicles.cubs2 import params

    return params.parameters(**changes) if changes else params.CUBS2


def _mission_logic(kind: str):
    from vehicles.cubs2.mission_logic import MissionLogicParameters

    return getattr(MissionLogicParameters, kind)()


def _pid():
    from controllers.pid import PidParameters

    return PidParameters(kp=1.0)


def _wind(sampled: bool):
    from systems import wind_model as wm

    steady = wm.SteadyWind((0.0, -5.0, 0.0), profile="power_law")
    if not sampled:
        return wm.WindConfig(steady=steady)
    return wm.WindConfig(steady=steady, turbulence=wm.Turbulence(level="light"),
                         gusts=(wm.Gust(amplitude_m_s=2.0, direction=(1, 0, 0), start_s=1.0, length_m=5.0),))


FACTORIES = {
    # system name: [(label, factory(cls)), ...]; cls is the found class (a template's float instantiation)
    "RigidBody6DOF": [("RDD2 rigid body", lambda cls: cls(_rdd2().rigid_body))],
    "QuadrotorPlant": [("RDD2", lambda cls: cls(_rdd2())),
                       ("RDD2, no contact events", lambda cls: cls(_rdd2(), contact_events=False))],
    "FixedWingPlant": [("CUBS2", lambda cls: cls(_cubs2())),
                       ("CUBS2, gear off", lambda cls: cls(_cubs2(disable_ground=1.0)))],
    "ContinuousCascade": [("RDD2 gains", lambda cls: cls(*_rdd2_gains()))],
    "LogLinearController": [("RDD2 gains", lambda cls: cls(_rdd2_gains()[0]))],
    "RateControlAllocator": [("RDD2 gains", lambda cls: cls(*_rdd2_gains()[1:]))],
    "CascadedController": [("RDD2 gains", lambda cls: cls(*_rdd2_gains())),
                           ("RDD2 gains, hold_guidance", lambda cls: cls(*_rdd2_gains(), hold_guidance=True)),
                           ("the registry's RDD2 controller", lambda cls: _rdd2_eskf_gps()[0].controller(_rdd2()))],
    "SampledPid": [("scalar", lambda cls: cls(_pid()))],
    "WaypointReferenceSource": [("RDD2 eskf_gps plan", lambda cls: cls(_rdd2_plan()))],
    "OuterLoop": [("CUBS2 defaults", lambda cls: cls())],
    "WindSystem": [("steady", lambda cls: cls(_wind(False))), ("steady, gust and turbulence", lambda cls: cls(_wind(True)))],
    "OnboardStabilizerSurrogate": [("CUBS2 defaults", lambda cls: cls())],
    "MissionLogic": [("pattern", lambda cls: cls(_mission_logic("pattern"))),
                     ("laps", lambda cls: cls(_mission_logic("laps")))],
    # the sensors and the estimator: RDD2's eskf_gps avionics
    "ImuSensor": [("RDD2 eskf_gps suite", lambda cls: cls(_rdd2_eskf_gps()[2]))],
    "GpsSensor": [("RDD2 eskf_gps suite", lambda cls: cls(_rdd2_eskf_gps()[2]))],
    "MocapSensor": [("RDD2 eskf_gps suite", lambda cls: cls(_rdd2_eskf_gps()[2]))],
    "OpticalFlowSensor": [("RDD2 eskf_gps suite", lambda cls: cls(_rdd2_eskf_gps()[2]))],
    "TruthNavigation": [("continuous", lambda cls: cls(period_s=None, gravity_m_s2=_rdd2().gravity_m_s2)),
                        ("sampled 5 ms", lambda cls: cls(period_s=0.005, gravity_m_s2=_rdd2().gravity_m_s2))],
    "StrapdownEstimatorSystem": [("ESKF", lambda cls: cls(_estimator("eskf"))),
                                 ("UKF", lambda cls: cls(_estimator("ukf"))),
                                 ("fixed-lag ESKF", lambda cls: cls(_estimator("fixed_lag")))],
}
CASES = [(name, label) for name in sorted(FACTORIES) for label, _ in FACTORIES[name]]


def abstract_bases() -> set[str]:
    """Found classes that other found classes derive from and that no factory builds."""
    derived_from = {base for item in definitions() for base in item.bases}
    return {name for name in scan() if name in derived_from and name not in FACTORIES}


def checked_systems() -> list[str]:
    """Every found system but the abstract bases."""
    return sorted(set(scan()) - abstract_bases())


# --- 1. the scan and the blocks ------------------------------------------------------------------


def test_system_names_are_unique():
    names = [item.system_name for item in definitions()]
    twice = [item.where for item in definitions() if names.count(item.system_name) > 1]
    assert not twice, f"systems sharing a name: {twice}"


def test_the_scan_finds_the_systems_of_every_layer():
    found = scan()
    for name in ("RigidBody6DOF", "QuadrotorPlant", "FixedWingPlant", "CascadedController", "ContinuousCascade",
                 "WaypointReferenceSource", "OuterLoop", "ImuSensor", "StrapdownEstimatorSystem"):
        assert name in found, name
    assert found["QuadrotorPlant"].kind == "template" and found["CascadedController"].kind == "class"
    assert abstract_bases() == {"SampledSensor"}


def test_an_import_time_scan_finds_no_system_the_static_scan_missed():
    leaf_classes = tuple(LeafSystem_[T] for T in SCALARS)
    templates, classes = {}, {}
    for package in PACKAGES:
        for name in [package] + [m.name for m in pkgutil.walk_packages([str(ROOT / package)], f"{package}.")]:
            for attr, obj in vars(importlib.import_module(name)).items():
                if isinstance(obj, TemplateSystem) and obj[float].__module__ == name:
                    templates[f"{name}.{attr}"] = obj
                elif inspect.isclass(obj) and obj.__module__ == name and issubclass(obj, leaf_classes):
                    classes[f"{name}.{obj.__qualname__}"] = obj
    instantiations = {key for key, cls in classes.items() if any(t.is_instantiation(cls) for t in templates.values())}
    found = {f"{item.module}.{item.name}" for item in definitions()}
    missed = sorted((set(templates) | set(classes)) - instantiations - found)
    assert not missed, f"systems the static scan missed: {missed}"
    unimportable = sorted(found - set(templates) - set(classes))
    assert not unimportable, f"found by the static scan but not importable by name: {unimportable}"


@pytest.mark.parametrize("name", checked_systems())
def test_every_system_docstring_has_one_pydrake_system_block_with_its_name(name):
    item = scan()[name]
    block_name, _, _, problems = documented_ports(item.doc)
    assert not problems, f"{item.where}: {problems}"
    assert block_name == item.system_name, f"{item.where}: block name {block_name!r}"


# --- 2. and 3. the declared ports and the port attributes ----------------------------------------


def test_every_system_has_a_factory_and_every_factory_a_system():
    missing = [scan()[name].where for name in checked_systems() if not FACTORIES.get(name)]
    stale = sorted(set(FACTORIES) - set(scan()))
    assert not missing and not stale, f"systems without a factory: {missing}; factories of no system: {stale}"


@pytest.mark.parametrize("name, label", CASES)
def test_block_lists_the_declared_ports_and_attributes_follow_the_port_names(name, label):
    item = scan().get(name)
    assert item is not None, f"{name}: no such system found by the scan"
    cls = item.float_class()
    system = dict(FACTORIES[name])[label](cls)
    assert isinstance(system, cls), f"the factory {label!r} built a {type(system).__name__}, not a {name}"
    block_name = documented_ports(type(system).__doc__)[0]
    problems = [] if block_name == item.system_name else [f"{label}: block name {block_name!r} != {name!r}"]
    problems += port_problems(system, label)
    if item.kind == "template":
        for (T,) in item.definition().param_list:
            if T is not float:
                problems += port_problems(getattr(system, CONVERSIONS[T])(), f"{label} ({T.__name__})")
    assert not problems, f"{item.where}:\n  " + "\n  ".join(problems)
