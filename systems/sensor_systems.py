"""Sampled sensors as Drake systems: a periodic shell over a pure model, and the suite added to a diagram.

::

                         ┌───────────────┐
    state ──────────────▶│ ImuSensor     │──▶ imu_sample
    specific_force_body ▶│               │
                         └───────────────┘
    state ──────────────▶ GpsSensor ──▶ gps_sample         (also MocapSensor ──▶ mocap_sample,
                                                            OpticalFlowSensor ──▶ optical_flow_sample)

Inputs: ``state`` is the plant's 13-entry rigid-body state
(:data:`systems.rigid_body.STATE`), ``specific_force_body`` the plant's
non-gravity force over mass (the IMU's extra input). Outputs are the
:mod:`systems.avionics` records of :mod:`systems.sensor_models`. Each sensor
holds its last sample as discrete state and outputs it directly (a state output
port: no Python callback, and no algebraic loop can form); a periodic discrete
update at the sensor's own period, first at t = 0, takes sample ``k`` (``k = 0,
1, ...``) at capture time ``t_k``. Drake computes simultaneous updates from the
pre-event context, so a consumer ticking at ``t_k`` sees sample ``k - 1``
(architecture.md §7). Sensors are float systems (Python events); a diagram with
them has discrete state, so linearise the plant alone.

Performance: about 30 us for the IMU's whole Drake update (15 us of it the
model). Each sensor event also ends an integrator step of the plant, which costs
as much again: the RDD2 hover with all four sensors runs at about half the bare
plant's real-time factor (``bench/sensors.py``).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from .avionics import SEQUENCE_INDEX
from .rigid_body import STATE
from .sensor_models import GpsModel, ImuModel, MocapModel, OpticalFlowModel, SensorModel
from .sensor_registry import SENSOR_NAMES, sensor_kind


class SampledSensor(LeafSystem):
    """A sensor model as a Drake system: input ``state`` (+ the model's extra input), state = last record.

    ::

        state ──────────────────▶ ┌───────────────┐
        <model.extra_input> ────▶ │ SampledSensor │ ──▶ <model.layout.name>
                                  └───────────────┘

    .. pydrake_system::

        name: SampledSensor
        input_ports:
        - state
        - <extra input, if the model has one>
        output_ports:
        - <sample>

    Discrete state group 0 is the record (output through a state output port),
    group 1 the model's internal state (sample index, IMU biases). Port attributes
    are named after their ports: ``state_port``, ``<extra input>_port`` (the IMU's
    ``specific_force_body_port``) and ``<sample>_port`` (``gps_sample_port``);
    :attr:`sample_port` is the output whatever the sensor.
    """

    def __init__(self, model: SensorModel):
        super().__init__()
        if not isinstance(model, SensorModel):
            raise ValueError(f"model must be a SensorModel, got {model!r}")
        self.model = model
        self.period_s = model.period_s
        self.state_port = STATE.declare_input(self, "state")
        self.extra_input_port = None
        if model.extra_input is not None:
            self.extra_input_port = model.extra_input.declare_input(self)
            setattr(self, f"{model.extra_input.name}_port", self.extra_input_port)
        self._sample_group = self.DeclareDiscreteState(model.initial_sample())
        self._internal_group = self.DeclareDiscreteState(model.initial_internal())
        self.DeclarePeriodicDiscreteUpdateEvent(model.period_s, 0.0, self._update)
        self.sample_port = self.DeclareStateOutputPort(model.layout.name, self._sample_group)
        setattr(self, f"{model.layout.name}_port", self.sample_port)

    def _update(self, context, discrete_state):
        sample = discrete_state.get_mutable_vector(0)
        internal = discrete_state.get_mutable_vector(1)
        truth = self.state_port.Eval(context).tolist()
        extra = None if self.extra_input_port is None else self.extra_input_port.Eval(context).tolist()
        record, state = self.model.step(context.get_time(), sample.GetAtIndex(SEQUENCE_INDEX),
                                        internal.get_value().tolist(), truth, extra)
        if record is not None:
            sample.SetFromVector(np.array(record))
        internal.SetFromVector(np.array(state))

    def record(self, context):
        """The current record unpacked by the layout (``context`` is this system's context)."""
        return self.model.layout.unpack(self.sample_port.Eval(context))


class ImuSensor(SampledSensor):
    """IMU samples of the plant's truth::

        state ──────────────▶ ┌───────────┐
        specific_force_body ▶ │ ImuSensor │ ──▶ imu_sample
                              └───────────┘

    .. pydrake_system::

        name: ImuSensor
        input_ports:
        - state
        - specific_force_body
        output_ports:
        - imu_sample

    Inputs ``state`` (13, STATE) and ``specific_force_body`` (3, m/s^2, FLU);
    output ``imu_sample`` (:data:`~systems.avionics.IMU_SAMPLE`) at
    ``suite.imu.period_s``. Model: :class:`~systems.sensor_models.ImuModel`.
    """

    def __init__(self, suite):
        super().__init__(ImuModel(suite))


class GpsSensor(SampledSensor):
    """GPS samples: ``state ──▶ GpsSensor ──▶ gps_sample`` (:data:`~systems.avionics.GPS_SAMPLE`);
    :class:`~systems.sensor_models.GpsModel`.

    .. pydrake_system::

        name: GpsSensor
        input_ports:
        - state
        output_ports:
        - gps_sample
    """

    def __init__(self, suite):
        super().__init__(GpsModel(suite))


class MocapSensor(SampledSensor):
    """Motion capture: ``state ──▶ MocapSensor ──▶ mocap_sample`` (:data:`~systems.avionics.MOCAP_SAMPLE`);
    :class:`~systems.sensor_models.MocapModel`.

    .. pydrake_system::

        name: MocapSensor
        input_ports:
        - state
        output_ports:
        - mocap_sample
    """

    def __init__(self, suite):
        super().__init__(MocapModel(suite))


class OpticalFlowSensor(SampledSensor):
    """Optical flow: ``state ──▶ OpticalFlowSensor ──▶ optical_flow_sample``
    (:data:`~systems.avionics.OPTICAL_FLOW_SAMPLE`); :class:`~systems.sensor_models.OpticalFlowModel`.

    .. pydrake_system::

        name: OpticalFlowSensor
        input_ports:
        - state
        output_ports:
        - optical_flow_sample
    """

    def __init__(self, suite):
        super().__init__(OpticalFlowModel(suite))


def add_sensors(builder, plant, suite, sensors=SENSOR_NAMES) -> dict:
    """Add the named ``sensors`` (registered in :data:`~systems.sensor_registry.SENSORS`) to ``builder``.

    Each is a :class:`SampledSensor` over the sensor's model built from ``suite``,
    named after its sensor and fed from ``plant``'s output ``state`` (13) and, for
    a model with an extra input, the output of that name (the IMU's
    ``specific_force_body``, as the QuadrotorPlant has). Returns ``{name: system}``.
    """
    kinds = [sensor_kind(name) for name in sensors]
    out = {}
    for kind in kinds:
        system = builder.AddNamedSystem(kind.name, SampledSensor(kind.model(suite)))
        builder.Connect(plant.GetOutputPort("state"), system.state_port)
        if system.extra_input_port is not None:
            builder.Connect(plant.GetOutputPort(kind.extra_input.name), system.extra_input_port)
        out[kind.name] = system
    return out
