"""The fixed-wing plant's port layouts: the ``controls`` input, ``air_data`` and the per-wheel contact forces."""

from __future__ import annotations

from systems.layouts import Field, VectorLayout

CONTROLS = VectorLayout(
    "controls",
    [
        Field("aileron", 1, "1", "normalised aileron command, [-1, 1] (clipped); positive rolls right"),
        Field("elevator", 1, "1", "normalised elevator command, [-1, 1] (clipped); positive pitches nose up"),
        Field("rudder", 1, "1", "normalised rudder command, [-1, 1] (clipped); positive yaws nose left"),
        Field("throttle", 1, "1", "normalised throttle command, [0, 1] (clipped)"),
    ],
)
"""The ``controls`` input: the reference's ``ail, elev, rud, thr``."""

AIR_DATA = VectorLayout(
    "air_data",
    [
        Field("airspeed", 1, "m/s", "|v_air| + eps, v_air = v_body - R^T wind (air-relative)"),
        Field("alpha", 1, "rad", "angle of attack incl. wing incidence (the reference outputs it in degrees)"),
        Field("beta", 1, "rad", "sideslip atan2(V, sqrt(U^2 + W^2) + eps), FRD components"),
        Field("aileron", 1, "rad", "aileron deflection"),
        Field("elevator", 1, "rad", "elevator deflection"),
        Field("rudder", 1, "rad", "rudder deflection in the FRD sign (-max_rudder * command)"),
        Field("throttle", 1, "1", "clipped throttle, [0, 1]"),
    ],
)
"""The ``air_data`` output (airspeed, alpha, beta of the air-relative velocity; deflections from the input)."""


def contact_force_layout(wheel_names) -> VectorLayout:
    """The ``contact_force_world`` layout: one 3-vector (N, ENU world frame) per wheel."""
    return VectorLayout(
        "contact_force_world", [Field(name, 3, "N", "ground force on the wheel, ENU world frame") for name in wheel_names]
    )

