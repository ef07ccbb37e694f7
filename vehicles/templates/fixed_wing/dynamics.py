"""The fixed-wing total wrench and state derivative: aerodynamics, thrust and gear on the rigid body.

:func:`total_wrench` sums the (switchable) aerodynamic and gear wrenches and the thrust;
:func:`state_derivative` feeds it to :func:`systems.rigid_body.state_derivative` (gravity, quaternion-norm gain).
``_wrench`` is the unchecked body the plant calls.
"""

from __future__ import annotations

import numpy as np

from geometry import quaternion
from geometry._scalar import vector
from systems import rigid_body as rb

from .aerodynamics import _aero, _deflections
from .gear import _ground
from .layouts import CONTROLS
from .parameters import FixedWingParameters, check_parameters


def wind_body(s, wind_world):
    """``R(q)^T wind_world`` (FLU, m/s) of the state list ``s``: the wind in the body frame; zeros for None."""
    if wind_world is None:
        return (0.0, 0.0, 0.0)
    R = quaternion.to_matrix(np.array(s[6:10])).tolist()
    we, wn, wu = wind_world
    return tuple(R[0][i] * we + R[1][i] * wn + R[2][i] * wu for i in range(3))


def _wrench(s, c, params, wind_world=None):
    """Total body force and moment lists, plus what the outputs need; ``s``, ``c`` are lists; the aerodynamics
    see the air-relative body velocity ``v_b - R^T wind_world`` (ENU wind, m/s; None: still air)."""
    aero_gain, ground_gain, _ = params._gains
    da, de, dr, thr = _deflections(c[0], c[1], c[2], c[3], params)
    wb = wind_body(s, wind_world)
    fa, ma, air = _aero(s[3] - wb[0], s[4] - wb[1], s[5] - wb[2], s[10], s[11], s[12], da, de, dr, params)
    force = [aero_gain * fa[0] + params._limits[3] * thr, aero_gain * fa[1], aero_gain * fa[2]]
    moment = [aero_gain * ma[0], aero_gain * ma[1], aero_gain * ma[2]]
    wheels = None
    if params.has_gear and s[2] < params._clearance_m:
        R = quaternion.to_matrix(np.array(s[6:10]))  # once per call
        fg, mg, wheels, _ = _ground(R, s, c[2], params)
        for i in range(3):
            force[i] = force[i] + ground_gain * fg[i]
            moment[i] = moment[i] + ground_gain * mg[i]
    return force, moment, air, (da, de, dr, thr), wheels


def _wind(wind_world):
    return None if wind_world is None else vector(wind_world, 3, "wind_world").tolist()


def total_wrench(state, controls, params: FixedWingParameters, wind_world=None):
    """``(F_b, M_b)``: the total non-gravity body force (N) and moment (N m), FLU, cubs2.md §2.3 item 13,
    in the ENU ``wind_world`` (3, m/s; None: still air).

    ``F_b = (1 - disable_aero) F_aero + (1 - disable_ground) F_ground + (thr_max thr, 0, 0)``;
    ``M_b = (1 - disable_aero) M_aero + (1 - disable_ground) M_ground``. ``controls`` follows
    :data:`CONTROLS`.
    """
    p = check_parameters(params)
    s = vector(state, rb.STATE_SIZE, "state").tolist()
    c = vector(controls, CONTROLS.size, "controls").tolist()
    force, moment, *_ = _wrench(s, c, p, _wind(wind_world))
    return np.array(force), np.array(moment)


def state_derivative(state, controls, params: FixedWingParameters, wind_world=None) -> np.ndarray:
    """The (13,) time derivative of the rigid-body ``state`` under :func:`total_wrench` (in ``wind_world``,
    ENU m/s) and gravity."""
    p = check_parameters(params)
    s = vector(state, rb.STATE_SIZE, "state").tolist()
    c = vector(controls, CONTROLS.size, "controls").tolist()
    force, moment, *_ = _wrench(s, c, p, _wind(wind_world))
    return rb.state_derivative(s, force, moment, p.mass.rigid_body)

