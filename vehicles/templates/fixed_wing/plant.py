"""The fixed-wing Drake plant: :class:`FixedWingPlant` (scalar-templated over float and AutoDiffXd)."""

from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import BasicVector_, ContinuousStateIndex, LeafSystem_

from geometry import quaternion
from geometry._scalar import unit_quaternion, vector
from systems import contact
from systems import contact_kernel
from systems import navigation_kernel
from systems import rigid_body as rb
from systems.avionics import NAVIGATION_ESTIMATE
from systems.template_system import TemplateSystem
from systems.truth_navigation import truth_navigation
from systems.wind import WIND_WORLD

from . import kernel
from .aerodynamics import _air_data, _deflections
from .dynamics import _wrench, wind_body
from .gear import _ground
from .layouts import AIR_DATA, CONTROLS, contact_force_layout
from .parameters import FixedWingParameters, check_parameters


_STILL_AIR = np.zeros(3)
_STILL_AIR.setflags(write=False)


@TemplateSystem.define("FixedWingPlant_", T_list=(float, AutoDiffXd))
def FixedWingPlant_(T):
    class Impl(LeafSystem_[T]):
        """A fixed-wing aircraft: rigid body, aerodynamics, thrust and an eventful wheeled gear.

        ::

                        ┌────────────────┐ ──▶ state                (13)
                        │                │ ──▶ air_data              (7)
            controls ─▶ │ FixedWingPlant │ ──▶ specific_force_body   (3)
              (4)       │                │ ──▶ world_velocity        (3)
          wind_world ─▶ │                │ ──▶ contact_force_world (3 n)
              (3)       └────────────────┘ ──▶ navigation_truth   (34)

        .. pydrake_system::

            name: FixedWingPlant
            input_ports:
            - controls
            - wind_world
            output_ports:
            - state
            - air_data
            - specific_force_body
            - world_velocity
            - contact_force_world
            - navigation_truth

        Port attributes: ``controls_port``, ``wind_world_port``, ``state_port``, ``air_data_port``,
        ``specific_force_body_port``, ``world_velocity_port``, ``contact_force_world_port``,
        ``navigation_truth_port``.

        Input ``controls`` (:data:`CONTROLS`): aileron, elevator, rudder in [-1, 1] and throttle
        in [0, 1], all clipped. Input ``wind_world`` (:data:`systems.wind.WIND_WORLD`, ENU m/s;
        optional: unconnected is still air): the aerodynamics (airspeed, alpha, beta, forces and
        moments) use the air-relative body velocity ``v_a = v_b - R^T wind``; the kinematics and the
        gear keep the ground velocity. Continuous state (13), and output ``state`` (a state output port, the
        continuous state itself): :data:`systems.rigid_body.STATE`
        ``[p_world (ENU, m), v_body (FLU, m/s), q_wxyz (body to world), omega_body (rad/s)]``.
        Outputs: ``air_data`` (:data:`AIR_DATA`, air-relative: airspeed m/s, alpha incl. incidence in rad —
        the reference's ``alpha_deg`` is this times 57.29577951308232 — beta rad, deflections rad,
        clipped throttle); ``specific_force_body`` (:data:`systems.rigid_body.SPECIFIC_FORCE`, ``F_b/m`` in m/s^2,
        FLU); ``world_velocity`` (``R v_b``, ENU m/s); ``contact_force_world``
        (:func:`contact_force_layout`, N per wheel, ENU); ``navigation_truth``
        (:data:`systems.avionics.NAVIGATION_ESTIMATE` at the context time, ``sequence`` 0: the continuous truth
        record of :func:`systems.truth_navigation.truth_navigation` from ``state``, ``specific_force_body`` and
        the plant's gravity, what :class:`~systems.truth_navigation.TruthNavigation` with ``period_s=None``
        gives on those two ports, in one evaluation). ``state``, ``world_velocity`` and
        ``contact_force_world`` depend on the state only; ``air_data``, ``specific_force_body`` and
        ``navigation_truth`` also on ``controls`` (deflections, thrust, control forces) and ``wind_world``, so
        only they feed through. :meth:`specific_force_rows` and :meth:`air_data_rows` give the two outputs of
        logged rows after a run (the same compiled arithmetic).

        Equations: with ``R = R(q)`` and the FRD air-relative velocity ``(U, V, W) = (u_a, -v_a, -w_a)``,
        ``Vt = |(U, V, W)| + eps``, ``alpha = atan2(W, U) + i_w``, ``beta = atan2(V, |(U, W)| + eps)``,
        the aerodynamic force ``q S (-CD wx + CY wy - CL wz)`` (wind axes, FRD) and moment
        ``q S (b Cl, c Cm, b Cn)`` with ``q = rho Vt^2/2`` and the stall-blended coefficients of
        :func:`aerodynamic_coefficients` are flipped back to FLU, the thrust ``thr_max * thr`` acts
        along body x, and each wheel adds the clipped spring-damper and capped viscous force of
        :func:`ground_wrench` while its height ``p_z + (R r_i)_z`` is negative (plus the tail-wheel
        steering moment); the sum drives :func:`systems.rigid_body.state_derivative` (gravity
        ``(0, 0, -g)``, quaternion-norm gain).

        Events: the contact gate ``h_i < 0`` is a value branch, localised by one touchdown and one
        lift-off witness per wheel (:class:`systems.contact.GroundContactEvents`; the float
        instantiation declares the witnesses, every instantiation declares the counter state, so
        scalar conversion keeps the state layout). ``disable_ground = 1`` removes the gear, the
        witnesses and the counters. A simulation with witnesses needs ``context.SetAccuracy``
        (e.g. RK3, accuracy 1e-6, max step 1 ms: the gear's fastest mode is 0.26 ms).

        Scalar types: float and AutoDiffXd. Expression is left out on purpose: the model has
        value branches — the wind-axis reference switch (``W^2 < U^2``), the contact gate
        ``h < 0``, the normal-force, Coulomb-cap and deflection clips — which a symbolic
        ``Formula`` cannot decide (``__bool__`` raises), and rewriting them with ``if_then_else``
        would cost the float hot path for no user (``Linearize`` and LQR use AutoDiffXd).

        Sign conventions: positive elevator pitches the nose up (B321 pitch decreases), positive
        aileron rolls right, positive rudder yaws the nose left, aerodynamically and on the tail
        wheel (see the module docstring).

        Hot path (float): one compiled call per derivative, :func:`~vehicles.templates.fixed_wing.kernel.derivative`
        (the generic wrench and rigid-body field's arithmetic, tested against them to 1e-12), reading the
        state through its BasicVector view (no copy), with the parameters packed into one array once;
        the gear skipped while ``p_z`` exceeds the farthest wheel's distance from the centre of mass;
        ``specific_force_body``, ``air_data`` and ``navigation_truth`` by one compiled call each
        (:func:`~vehicles.templates.fixed_wing.kernel.specific_force`, :func:`~vehicles.templates.fixed_wing.kernel.air_data`,
        then :func:`systems.navigation_kernel.truth_navigation`); the witnesses' wheel heights computed once per
        state. Measured per ``DoCalcTimeDerivatives`` inside a mission (this machine, pydrake 1.51.1):
        about 6-7 us, most of it pybind port and vector access (the kernel itself about 1 us).
        The generic (AutoDiffXd) path is plain-float arithmetic on parameters cached as tuples.

        At exactly zero airspeed the values are regular (eps) but the AutoDiffXd derivatives of
        ``sqrt(U^2 + V^2 + W^2)`` are not: do not linearise at rest.
        """

        def _construct(self, params: FixedWingParameters, x0=None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.params = check_parameters(params)
            if T is float:
                self._packed = kernel.pack_derivative(self.params)
                self._derivative = np.empty(rb.STATE_SIZE)
                self._force, self._air = np.empty(3), np.empty(AIR_DATA.size)
                self._navigation = np.empty(NAVIGATION_ESTIMATE.size)
            if x0 is None:
                x0 = rb.initial_state()
            x = vector(x0, rb.STATE_SIZE, "x0")
            if not np.all(np.isfinite(x)):
                raise ValueError(f"x0 must be finite, got {x.tolist()}")
            unit_quaternion(x[rb.ATTITUDE], "x0 attitude")
            self.x0 = np.array(x, dtype=float)
            self.x0.setflags(write=False)
            self.DeclareContinuousState(BasicVector_[T](self.x0.tolist()), 3, 3, 7)
            self.controls_port = CONTROLS.declare_input(self)
            self.wind_world_port = WIND_WORLD.declare_input(self)
            if T is float:
                self._hot = (self.controls_port.Eval, self.wind_world_port.HasValue, self.wind_world_port.Eval,
                             self._derivative)

            gear = self.params.gear
            self.contact_force_layout = contact_force_layout(gear.wheel_names)
            self._witnesses = []
            self.contact_events = None
            if self.params.has_gear:
                self._height_key = None
                self._height_value = None
                self._gear_points = np.array(gear.points_body, dtype=float)  # contiguous float for the kernel
                self.contact_events = contact.GroundContactEvents(
                    self, gear.wheel_names, self._witness_heights, 0.0, declare_events=T is float,
                    points_body=gear.points_body)
                self._witnesses = list(self.contact_events.witnesses)

            state_only = {self.xc_ticket()}
            with_input = {self.xc_ticket(), self.input_port_ticket(self.controls_port.get_index()),
                          self.input_port_ticket(self.wind_world_port.get_index())}
            self.state_port = rb.STATE.declare_state_output(self, ContinuousStateIndex(0), "state")
            self.air_data_port = AIR_DATA.declare_output(self, self._calc_air_data, "air_data", with_input)
            self.specific_force_body_port = rb.SPECIFIC_FORCE.declare_output(
                self, self._calc_specific_force, "specific_force_body", with_input)
            self.world_velocity_port = rb.WORLD_VELOCITY.declare_output(
                self, self._calc_world_velocity, "world_velocity", state_only)
            self.contact_force_world_port = self.contact_force_layout.declare_output(
                self, self._calc_contact_force, "contact_force_world", state_only)
            self.navigation_truth_port = NAVIGATION_ESTIMATE.declare_output(
                self, self._calc_navigation_truth, "navigation_truth", with_input | {self.time_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, other.x0, converter=converter)

        # -- events --
        def DoGetWitnessFunctions(self, context):
            # Only the witnesses that can trigger (systems.contact.GroundContactEvents.active).
            return self.contact_events.active(context) if self._witnesses else []

        def _witness_heights(self, context):
            # The 2 n witnesses of one step all read the same state: compute the heights once. (The state's bytes
            # as the key: cheaper here than a Drake cache entry, whose Eval of a Python value costs more.)
            if T is float:
                s = context.get_continuous_state_vector().get_value()
                key = s.tobytes()
                if key != self._height_key:
                    self._height_key = key
                    self._height_value = contact_kernel.point_heights(s, self._gear_points).tolist()
                return self._height_value
            s = context.get_continuous_state_vector().CopyToVector()
            return contact.point_kinematics(quaternion.to_matrix(s[6:10]), s[0:3].tolist(), (0.0, 0.0, 0.0),
                                            (0.0, 0.0, 0.0), self.params.gear.points_body)[0]

        # -- dynamics --
        def _wind(self, context):
            """The ENU wind (zeros when ``wind_world`` is unconnected on the float path, None on the generic one)."""
            if self.wind_world_port.HasValue(context):
                return self.wind_world_port.Eval(context)
            return _STILL_AIR if T is float else None

        def _wind_list(self, context):
            """The ENU wind as a list, None when ``wind_world`` is unconnected (still air, nothing computed)."""
            return self.wind_world_port.Eval(context).tolist() if self.wind_world_port.HasValue(context) else None

        def _evaluate(self, context):
            s = context.get_continuous_state_vector().CopyToVector().tolist()
            c = self.controls_port.Eval(context).tolist()
            return s, _wrench(s, c, self.params, self._wind_list(context))

        def DoCalcTimeDerivatives(self, context, derivatives):
            if T is float:  # the compiled wrench and rigid body (the same arithmetic as the generic path),
                # reading the state through its BasicVector view (no copy), with the port calls bound once
                controls, has_wind, wind, out = self._hot
                kernel.derivative(context.get_continuous_state_vector().get_value(), controls(context),
                                  wind(context) if has_wind(context) else _STILL_AIR, self._packed, out)
                derivatives.SetFromVector(out)  # one call: cheaper than writing through a view
                return
            x = context.get_continuous_state_vector().CopyToVector()
            force, moment, *_ = _wrench(x.tolist(), self.controls_port.Eval(context).tolist(), self.params,
                                        self._wind_list(context))
            derivatives.get_mutable_vector().SetFromVector(
                rb.state_derivative(x, force, moment, self.params.mass.rigid_body))

        # -- outputs --
        def _calc_air_data(self, context, output):
            if T is float:  # the compiled air data (the same arithmetic as the generic path)
                kernel.air_data(context.get_continuous_state_vector().get_value(), self.controls_port.Eval(context),
                                self._wind(context), self._packed, self._air)
                output.SetFromVector(self._air)
                return
            s = context.get_continuous_state_vector().CopyToVector().tolist()
            c = self.controls_port.Eval(context).tolist()
            wb = wind_body(s, self._wind_list(context))
            vt, alpha, beta, *_ = _air_data(s[3] - wb[0], s[4] - wb[1], s[5] - wb[2], self.params)
            da, de, dr, thr = _deflections(c[0], c[1], c[2], c[3], self.params)
            output.SetFromVector(np.array([vt, alpha, beta, da, de, dr, thr]))

        def _specific_force(self, context):
            """The ``specific_force_body`` (m/s^2, FLU): the compiled wrench into a buffer for floats (the same
            arithmetic as the generic path), the evaluated wrench otherwise."""
            if T is float:
                kernel.specific_force(context.get_continuous_state_vector().get_value(),
                                      self.controls_port.Eval(context), self._wind(context), self._packed, self._force)
                return self._force
            inv_m = self.params._gains[2]
            _, (force, *_) = self._evaluate(context)
            return np.array([force[0] * inv_m, force[1] * inv_m, force[2] * inv_m])

        def _calc_specific_force(self, context, output):
            output.SetFromVector(self._specific_force(context))

        def _calc_navigation_truth(self, context, output):
            force, t, g = self._specific_force(context), context.get_time(), self.params.mass.gravity_m_s2
            x = context.get_continuous_state_vector().CopyToVector()
            if T is float:  # the compiled truth record (the same arithmetic as the generic path)
                navigation_kernel.truth_navigation(t, x, force, g, 0.0, self._navigation)
                output.SetFromVector(self._navigation)
            else:
                output.SetFromVector(truth_navigation(t, x, force, g))

        def _rows(self, compiled, size, states, controls, winds_world):
            if T is not float:
                raise ValueError("the row helpers need the float plant")
            states, controls = (np.ascontiguousarray(a, dtype=float) for a in (states, controls))
            winds = None if winds_world is None else np.ascontiguousarray(winds_world, dtype=float)
            out = np.empty((len(states), size))
            for k in range(len(states)):
                compiled(states[k], controls[k], _STILL_AIR if winds is None else winds[k], self._packed, out[k])
            return out

        def specific_force_rows(self, states, controls, winds_world=None) -> np.ndarray:
            """The ``specific_force_body`` output (m/s^2, FLU) of each row, ``(N, 3)``, from rigid-body states
            ``(N, 13)``, controls ``(N, 4)`` and ENU winds ``(N, 3)`` (None: still air); float only."""
            return self._rows(kernel.specific_force, 3, states, controls, winds_world)

        def air_data_rows(self, states, controls, winds_world=None) -> np.ndarray:
            """The ``air_data`` output of each row, ``(N, 7)``, from rigid-body states ``(N, 13)``, controls ``(N, 4)``
            and ENU winds ``(N, 3)`` (None: still air); float only."""
            return self._rows(kernel.air_data, AIR_DATA.size, states, controls, winds_world)

        def _calc_world_velocity(self, context, output):
            x = context.get_continuous_state_vector().CopyToVector()
            output.SetFromVector(quaternion.to_matrix(x[rb.ATTITUDE]) @ x[rb.VELOCITY])

        def _calc_contact_force(self, context, output):
            n = self.contact_force_layout.size
            if not self.params.has_gear:
                output.SetFromVector(np.zeros(n))
                return
            s = context.get_continuous_state_vector().CopyToVector()
            # The steering moment does not change the forces: no input dependence.
            _, _, wheels, _ = _ground(quaternion.to_matrix(s[rb.ATTITUDE]), s.tolist(), 0.0, self.params)
            gain = self.params._gains[1]
            output.SetFromVector(np.array([gain * f for wheel in wheels for f in wheel], dtype=s.dtype))

    return Impl


FixedWingPlant = FixedWingPlant_[None]
"""The float instantiation; ``FixedWingPlant_[AutoDiffXd]`` or ``plant.ToAutoDiffXd()`` for derivatives."""

