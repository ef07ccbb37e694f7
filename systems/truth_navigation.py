"""The plant truth as a navigation record: for truth-feedback missions and as the estimators' reference.

::

    state ──────────────▶ ┌─────────────────┐
    specific_force_body ▶ │ TruthNavigation │ ──▶ navigation_estimate
                          └─────────────────┘
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from geometry import checks, quaternion

from . import navigation_kernel
from .avionics import NAVIGATION_ESTIMATE, SEQUENCE_INDEX, navigation_estimate
from .rigid_body import SPECIFIC_FORCE, STANDARD_GRAVITY_M_S2, STATE


def truth_navigation(t: float, truth, specific_force_body, gravity_m_s2: float = STANDARD_GRAVITY_M_S2,
                     sequence: int = 0) -> np.ndarray:
    """The packed :data:`~systems.avionics.NAVIGATION_ESTIMATE` of the plant truth at time ``t``.

    Position, world velocity ``R v_b``, kinematic acceleration ``R f_b + (0, 0,
    -g)``, the (normalised, ``w >= 0``) attitude with its matrix and B321 angles,
    body and world angular velocity; ``valid = 1``. Any scalar type (float, AutoDiffXd): the definition that
    the compiled :func:`systems.navigation_kernel.truth_navigation` reproduces for floats.
    """
    x = list(truth)
    R = quaternion.to_matrix(quaternion.normalize(x[6:10]))
    u, v, w = x[3:6]
    fx, fy, fz = specific_force_body
    vel = [r[0] * u + r[1] * v + r[2] * w for r in R]
    acc = [r[0] * fx + r[1] * fy + r[2] * fz for r in R]
    acc[2] = acc[2] - gravity_m_s2
    return navigation_estimate(t, x[0:3], vel, acc, x[6:10], x[10:13], valid=True, sequence=sequence)


def truth_navigation_rows(times, states, specific_forces, gravity_m_s2: float = STANDARD_GRAVITY_M_S2) -> np.ndarray:
    """The continuous truth record (``sequence`` 0) of each row: ``(N, 34)`` from times ``(N,)``, rigid-body states
    ``(N, 13)`` and specific forces ``(N, 3)`` (the compiled record of :class:`TruthNavigation` with ``period_s=None``,
    for recordings that derive the truth after the run: :class:`diagrams.recording.Derived`)."""
    times, states, forces = (np.ascontiguousarray(a, dtype=float) for a in (times, states, specific_forces))
    out = np.empty((len(times), NAVIGATION_ESTIMATE.size))
    for k in range(len(times)):
        navigation_kernel.truth_navigation(times[k], states[k], forces[k], gravity_m_s2, 0.0, out[k])
    return out


class TruthNavigation(LeafSystem):
    """The plant truth as a navigation record, for truth-feedback missions (rdd2.md §3.3)::

        state ──────────────▶ ┌─────────────────┐
        specific_force_body ▶ │ TruthNavigation │ ──▶ navigation_estimate
                              └─────────────────┘

    .. pydrake_system::

        name: TruthNavigation
        input_ports:
        - state
        - specific_force_body
        output_ports:
        - navigation_estimate

    Inputs: the plant's ``state`` (:data:`systems.rigid_body.STATE`) and
    ``specific_force_body`` (3, m/s^2, FLU); port attributes ``state_port``,
    ``specific_force_body_port`` and ``navigation_estimate_port``.
    ``period_s`` > 0: a sampled record (discrete state, periodic update from t =
    0, ``sequence`` advancing once per sample, ``timestamp_s`` the sample time),
    like an estimator's; the output is the discrete state. ``period_s=None``: the
    continuous truth, as the reference's plant output: the output is computed from
    the inputs at the context time (direct feedthrough, ``sequence`` 0). See
    :func:`truth_navigation` for the fields; ``gravity_m_s2`` must be the plant's. The record is
    computed by the compiled kernel :func:`systems.navigation_kernel.truth_navigation` (the same
    arithmetic; :func:`truth_navigation` stays the definition).
    """

    def __init__(self, period_s: float | None = 0.005, gravity_m_s2: float = STANDARD_GRAVITY_M_S2):
        super().__init__()
        self.gravity_m_s2 = checks.nonnegative("gravity_m_s2", gravity_m_s2, "m/s^2")
        self.period_s = None if period_s is None else checks.positive("period_s", period_s, "s")
        self._out = np.empty(NAVIGATION_ESTIMATE.size)
        self.state_port = STATE.declare_input(self, "state")
        self.specific_force_body_port = SPECIFIC_FORCE.declare_input(self)
        if self.period_s is None:
            self.navigation_estimate_port = NAVIGATION_ESTIMATE.declare_output(self, self._calc)
        else:
            initial = NAVIGATION_ESTIMATE.pack(**{f.name: np.zeros(f.size) for f in NAVIGATION_ESTIMATE.fields})
            initial[NAVIGATION_ESTIMATE.slice("attitude")] = (1.0, 0.0, 0.0, 0.0)
            initial[NAVIGATION_ESTIMATE.slice("rotation_world_body")] = np.eye(3).ravel()
            self._group = self.DeclareDiscreteState(initial)
            self.DeclarePeriodicDiscreteUpdateEvent(self.period_s, 0.0, self._update)
            self.navigation_estimate_port = self.DeclareStateOutputPort(NAVIGATION_ESTIMATE.name, self._group)

    def _record(self, context, sequence: float) -> np.ndarray:
        navigation_kernel.truth_navigation(context.get_time(), self.state_port.Eval(context),
                                           self.specific_force_body_port.Eval(context), self.gravity_m_s2, sequence,
                                           self._out)
        return self._out

    def _update(self, context, discrete_state):
        state = discrete_state.get_mutable_vector(0)
        state.SetFromVector(self._record(context, float(int(state.GetAtIndex(SEQUENCE_INDEX)) + 1)))

    def _calc(self, context, output):
        output.SetFromVector(self._record(context, 0.0))
