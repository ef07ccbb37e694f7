"""Sensor faults at run time: the kinds, and the windows a model looks its faults up in by capture time.

A fault (:class:`systems.sensor_suite.Fault`, applied inside the sensor update) is
active while ``start_s <= t_k < end_s``, edges within :data:`FAULT_TIME_TOLERANCE_S`:

* ``dropout``: the sample is taken (``sequence`` advances, timestamp updates) but
  ``valid = 0`` (GPS: ``position_valid = velocity_valid = 0`` too).
* ``freeze``: the record is held unchanged (``sequence`` and ``timestamp_s`` do not
  advance); the sample index, the noise and the bias walk go on.
* ``bias_step``: ``value`` is added to the measurement, one entry per component of
  the model's ``measurement_names`` (a scalar broadcasts): IMU (gyro xyz rad/s,
  accelerometer xyz m/s^2), GPS (position xyz m, velocity xyz m/s), motion capture
  (position xyz m, attitude rotation vector xyz rad, body), optical flow
  (velocity forward, left m/s, ground distance m).
* ``nan``: the measurement fields are NaN; ``valid`` is unchanged (the consumer's
  finiteness check must reject them).
"""

from __future__ import annotations

from collections import namedtuple

FAULT_KINDS = ("dropout", "freeze", "bias_step", "nan")
FAULT_TIME_TOLERANCE_S = 1e-9
"""A tick within this of a fault window's edge counts as on the edge (tick times carry rounding)."""

FaultState = namedtuple("FaultState", "freeze dropout nan offset")
"""The faults active at one tick: three bools and the summed bias step (tuple, or None)."""
NO_FAULT = FaultState(False, False, False, None)


class FaultWindows:
    """The faults of one sensor, looked up by capture time."""

    __slots__ = ("windows",)

    def __init__(self, faults):
        tol = FAULT_TIME_TOLERANCE_S
        self.windows = tuple((f.kind, f.start_s - tol, f.end_s - tol, f.value) for f in faults)

    def at(self, t: float) -> FaultState:
        """The :class:`FaultState` at capture time ``t``."""
        if not self.windows:
            return NO_FAULT
        freeze = dropout = nan = False
        offset = None
        for kind, start, end, value in self.windows:
            if start <= t < end:
                if kind == "freeze":
                    freeze = True
                elif kind == "dropout":
                    dropout = True
                elif kind == "nan":
                    nan = True
                else:
                    offset = value if offset is None else tuple(a + b for a, b in zip(offset, value))
        return FaultState(freeze, dropout, nan, offset)
