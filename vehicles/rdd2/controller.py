"""The RDD2 flight controller: the generic cascade with the gains of a plant parameter set.

:func:`rdd2_controller` is :class:`controllers.multirotor.cascade.CascadedController` with
:mod:`vehicles.rdd2.gains` computed from the plant's parameters (guidance 5 ms on a 1 ms rate
tick); :func:`linearize_hover` its hover closed loop, linearised.
"""

from __future__ import annotations

from controllers.analysis import linearize_hover_closed_loop
from controllers.multirotor.cascade import CascadedController
from vehicles.templates.quadrotor import QuadrotorPlant, hover_state

from . import gains
from .params import RDD2

__all__ = ["linearize_hover", "rdd2_controller"]


def rdd2_controller(params=RDD2, reference_gains: bool = False, hold_guidance: bool = False) -> CascadedController:
    """The RDD2 cascade for a plant of ``params`` (gains from its mass, inertia and rotors).

    ``reference_gains=True``: the reference's tabulated feedback gain (comparisons only);
    ``hold_guidance=True``: the law evaluated on guidance ticks only (see the cascade).
    """
    return CascadedController(gains.log_linear(params, reference_gains), gains.rate_loop(params),
                              gains.allocation(params), hold_guidance)


def linearize_hover(params=RDD2, reference_gains: bool = False, position_world=(0.0, 0.0, 10.0),
                    yaw_rad: float = 0.0):
    """The hover closed loop of a plant of ``params`` with its cascade, linearised (continuous-time
    equivalent, truth feedback); :class:`controllers.analysis.HoverLinearization`."""
    return linearize_hover_closed_loop(QuadrotorPlant(params, contact_events=False),
                                       hover_state(params, position_world, yaw_rad), params.weight_n,
                                       gains.log_linear(params, reference_gains), gains.rate_loop(params),
                                       gains.allocation(params))
