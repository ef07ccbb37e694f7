"""The FMI 3.0 Co-Simulation slave that runs one export target's Drake system (pythonfmu3).

:class:`SystemSlave` is generic: a generated FMU script subclasses it and names its
``target`` (:mod:`qualification.export.targets`) and the build-time ``provenance``. It makes
the target's system as the mission builds it, and declares

* one ``input`` Float64 per element of every input port and one ``output`` Float64 per element
  of every output port (:func:`qualification.export.variables.port_variables`). An input starts at
  what the mission feeds it at t = 0; an input the mission leaves unconnected (the estimator's
  mocap and optical-flow samples in a GPS mission, ``reset``) stays unconnected, so the system
  treats it as absent, until the importer sets one of its variables;
* one ``parameter`` Float64 (``fixed``: set before initialisation) per tunable number of the
  system's parameter records (:func:`~qualification.export.variables.record_variables`), and for
  plants the initial state (``initial_state.<field>.<label>``), the integrator accuracy and
  maximum step;
* for plants, the Int32 outputs ``touchdown_count`` and ``liftoff_count`` (every contact point's
  crossings so far, from the contact witnesses);
* the provenance constants ``provenance.package_version``, ``provenance.git_revision`` and
  ``provenance.git_dirty`` (also in the model description's ``version`` and ``description``).

Time semantics (what the README promises a consumer):

* ``exit_initialization_mode`` makes the system with the parameters set and a Drake Simulator
  over it (error-controlled RK3 at the ``accuracy`` parameter; witness functions need it) at the
  experiment's start time.
* ``doStep(t, h)`` fixes every input port at the values set for ``t`` and advances the simulator
  to ``t + h``: the discrete updates due at ``t`` run first, reading those inputs, then every
  update inside ``(t, t + h)`` at its own instant (a 1 ms rate tick lands on its millisecond
  whatever ``h`` is; inputs are held over the step), and a plant integrates with
  error control, its witness functions locating each touchdown inside the step.
* Outputs read after ``doStep(t, h)`` are the values at ``t + h`` before the updates due at
  ``t + h``, which run at the start of the next step with the inputs set then. So a sampled
  system's outputs at ``t + h`` are what it puts out over ``(t, t + h]``; a master that steps the
  controller before the plant and hands the controller's new outputs to the plant for the same
  step reproduces the in-process diagram's data flow exactly.
* Any step size ``h > 0`` is accepted (``canHandleVariableCommunicationStepSize``).
"""

from __future__ import annotations

import numpy as np
from pythonfmu3 import Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64, Int32, String
from pythonfmu3.enums import Fmi3Initial

from systems.simulation import DEFAULT_MAX_STEP_S, make_simulator

from . import variables as fv
from .targets import PLANT, target as find_target

DEFAULT_ACCURACY = 1e-8
"""Integrator accuracy of an exported plant unless the ``accuracy`` parameter says otherwise."""


class SystemSlave(Fmi3Slave):
    """The generic slave (module docstring); subclasses set ``target`` and ``provenance``."""

    target = ""
    provenance: dict = {}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        spec = find_target(self.target)
        self._target = spec
        self._recipe = spec.build()
        prov = dict(self.provenance)
        self.modelName = spec.model_name
        self.version = str(prov.get("package_version"))
        self.description = (f"{spec.description}. flight-diagrams {prov.get('package_version')}, "
                            f"git {prov.get('git_revision')}{' (dirty tree)' if prov.get('git_dirty') else ''}; "
                            f"wraps {spec.vehicle}/{spec.mission}:{spec.subsystem}")
        self.author = "flight-diagrams"
        self.time = 0.0
        self._start_time = 0.0
        self._simulator = None
        self._system = self._recipe.system
        self._units = set()
        self._cache = {}
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous, description="simulation time (s)",
                                       unit="s"))
        self._units.add("s")
        self._register_ports()
        self._register_parameters()
        self._register_provenance(prov)
        self.register_units(fv.unit_definitions(self._units))
        self._system = self._make_system()  # standalone (the mission's copy lives in its diagram)

    # --- declaration ---

    def _register_ports(self):
        system = self._system
        self._inputs = []
        for i in range(system.num_input_ports()):
            port = system.get_input_port(i)
            start = self._recipe.input_start[port.get_name()]
            values = np.zeros(port.size()) if start is None else np.array(start, dtype=float)
            fixed = [start is not None]
            self._inputs.append((port.get_name(), values, fixed))
            for v in fv.port_variables(port):
                self._float(v, Fmi3Causality.input, getter=_item(values, v.index),
                            setter=_store(values, v.index, fixed), start=float(values[v.index]))
        for i in range(system.num_output_ports()):
            for v in fv.port_variables(system.get_output_port(i)):
                self._float(v, Fmi3Causality.output, getter=self._output_getter(i, v.index))
        if self._target.kind == PLANT:
            for name, which in (("touchdown_count", 0), ("liftoff_count", 1)):
                self.register_variable(Int32(name, causality=Fmi3Causality.output,
                                             variability=Fmi3Variability.discrete,
                                             description=f"{name.split('_')[0]}s of every contact point so far "
                                                         "(witness-located)",
                                             getter=lambda which=which: self._count(which)))

    def _register_parameters(self):
        self._parameters = {}
        specs = []
        for prefix, record in self._recipe.records.items():
            specs += fv.record_variables(prefix, record)
        if self._target.kind == PLANT:
            layout = self._recipe.state_layout
            x0 = np.asarray(self._recipe.initial_state, dtype=float)
            names = fv.layout_variables("initial_state", layout)
            specs += [fv.Variable(n.name, n.unit, f"initial {n.description}", k, float(x0[k]))
                      for k, n in enumerate(names)]
            specs += [fv.Variable("accuracy", None, "integrator and witness accuracy (relative)", 0,
                                  DEFAULT_ACCURACY),
                      fv.Variable("max_step_s", "s", "largest integrator step (s)", 0, DEFAULT_MAX_STEP_S)]
        for v in specs:
            self._parameters[v.name] = v.start
            self._float(v, Fmi3Causality.parameter, getter=lambda n=v.name: self._parameters[n],
                        setter=lambda x, n=v.name: self._parameters.__setitem__(n, float(x)), start=v.start,
                        variability=Fmi3Variability.fixed)

    def _register_provenance(self, prov):
        for key in ("package_version", "git_revision", "git_dirty"):
            value = str(prov.get(key)).lower() if key == "git_dirty" else str(prov.get(key))
            self.register_variable(String(f"provenance.{key}", causality=Fmi3Causality.local,
                                          variability=Fmi3Variability.constant, initial=Fmi3Initial.exact,
                                          start=value, description=f"build provenance: {key}",
                                          getter=lambda value=value: value))

    def _float(self, v: fv.Variable, causality, getter, setter=None, start=None, variability=None):
        if v.unit:
            self._units.add(v.unit)
        if variability is None:
            variability = Fmi3Variability.continuous if self._target.kind == PLANT else Fmi3Variability.discrete
        self.register_variable(Float64(v.name, causality=causality, variability=variability, start=start,
                                       unit=v.unit, description=v.description, getter=getter, setter=setter),
                               nested=False)

    # --- run time ---

    def setup_experiment(self, start_time: float):
        self._start_time = float(start_time)

    def exit_initialization_mode(self):
        self._system = self._make_system()
        accuracy = self._parameters.get("accuracy", DEFAULT_ACCURACY)
        max_step = self._parameters.get("max_step_s", DEFAULT_MAX_STEP_S)
        self._simulator = make_simulator(self._system, accuracy=accuracy, max_step_s=max_step)
        context = self._simulator.get_mutable_context()
        context.SetTime(self._start_time)
        self._fix_inputs()
        self._simulator.Initialize()
        self.time = self._start_time
        self._cache = {}

    def _make_system(self):
        records = {prefix: fv.rebuild(prefix, record, self._parameters)
                   for prefix, record in self._recipe.records.items()}
        x0 = None
        if self._target.kind == PLANT:
            x0 = np.array([self._parameters[v.name] for v in
                           fv.layout_variables("initial_state", self._recipe.state_layout)])
        return self._recipe.make(records, x0)

    def _fix_inputs(self):
        context = self._system.GetMyMutableContextFromRoot(self._simulator.get_mutable_context())
        for name, values, fixed in self._inputs:
            if fixed[0]:
                self._system.GetInputPort(name).FixValue(context, values)

    def do_step(self, current_time: float, step_size: float):
        if self._simulator is None:
            raise RuntimeError(f"{self._target.name}: doStep before initialization")
        context = self._simulator.get_context()
        if abs(context.get_time() - current_time) > 1e-9 * max(1.0, abs(current_time)):
            raise RuntimeError(f"{self._target.name}: doStep at t = {current_time} s but the FMU is at "
                               f"t = {context.get_time()} s (no rollback)")
        self._fix_inputs()
        self._simulator.AdvanceTo(current_time + step_size)
        self.time = current_time + step_size
        self._cache = {}
        return True

    def _port_values(self, i: int):
        values = self._cache.get(i)
        if values is None:
            if self._simulator is None:
                context = self._system.CreateDefaultContext()
                for name, vals, fixed in self._inputs:
                    if fixed[0]:
                        self._system.GetInputPort(name).FixValue(context, vals)
            else:
                context = self._system.GetMyContextFromRoot(self._simulator.get_context())
            values = self._cache[i] = self._system.get_output_port(i).Eval(context).copy()
        return values

    def _output_getter(self, i: int, k: int):
        return lambda: float(self._port_values(i)[k])

    def _count(self, which: int) -> int:
        if self._simulator is None:
            return 0
        context = self._system.GetMyContextFromRoot(self._simulator.get_context())
        return int(np.sum(self._recipe.counts(self._system, context)[which]))


def _item(values, k):
    return lambda: float(values[k])


def _store(values, k, fixed):
    def set_(x):
        values[k] = x
        fixed[0] = True
    return set_
