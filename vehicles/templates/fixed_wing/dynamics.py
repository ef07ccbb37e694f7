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


def _wrench(s, c, params):
    """Total body force and moment lists, plus what the outputs need; ``s``, ``c`` are lists."""
    aero_gain, ground_gain, _ = params._gains
    da, de, dr, thr = _deflections(c[0], c[1], c[2], c[3], params)
    fa, ma, air = _aero(s[3], s[4], s[5], s[10], s[11], s[12], da, de, dr, params)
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


def total_wrench(state, controls, params: FixedWingParameters):
    """``(F_b, M_b)``: the total non-gravity body force (N) and moment (N m), FLU, cubs2.md §2.3 item 13.

    ``F_b = (1 - disable_aero) F_aero + (1 - disable_ground) F_ground + (thr_max thr, 0, 0)``;
    ``M_b = (1 - disable_aero) M_aero + (1 - disable_ground) M_ground``. ``controls`` follows
    :data:`CONTROLS`.
    """
    p = check_parameters(params)
    s = vector(state, rb.STATE_SIZE, "state").tolist()
    c = vector(controls, CONTROLS.size, "controls").tolist()
    force, moment, *_ = _wrench(s, c, p)
    return np.array(force), np.array(moment)


def state_derivative(state, controls, params: FixedWingParameters) -> np.ndarray:
    """The (13,) time derivative of the rigid-body ``state`` under :func:`total_wrench` and gravity."""
    p = check_parameters(params)
    s = vector(state, rb.STATE_SIZE, "state").tolist()
    c = vector(controls, CONTROLS.size, "controls").tolist()
    force, moment, *_ = _wrench(s, c, p)
    return rb.state_derivative(s, force, moment, p.mass.rigid_body)

