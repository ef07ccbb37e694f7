"""Dubins-polynomial paths: a Dubins path smoothed by a polynomial left-normal offset.

The smooth curve is ``r(s) = c_n(s) + P(s) n(theta_n(s))``: the nominal Dubins point
``c_n`` and heading ``theta_n`` at nominal distance ``s``, displaced by ``P(s)`` (m) along
the nominal **left** normal ``n(theta) = (-sin theta, cos theta)``. ``P`` is one power-basis
polynomial per Dubins segment in the *local* nominal distance ``s`` (m, ``0 <= s <= L_i``
from the segment's start, ``L_i = radius * segment_lengths[i]``); the planners use septics
(8 coefficients, a ``3 x 8`` matrix ``C``), any count ``>= 1`` evaluates.

Frames and units: positions ``(x, y) = (east, north)`` in m; headings in rad CCW from east,
**unwrapped**; signed curvature ``kappa`` in 1/m, positive for a left (CCW) turn; ``sigma``
is the smooth curve's own arc length (m), ``dsigma/ds = |r'|`` the *metric scale*. The
unit-speed derivatives are ``T = dr/dsigma`` (unit tangent), ``T2 = d2r/dsigma2`` (1/m) and
``T3 = d3r/dsigma3`` (1/m^2); ``kappa = T x T2`` and ``dkappa/dsigma = T x T3`` (1/m^2).
Segments are numbered **1, 2, 3** as in the reference (``State.segment_index``, the
``segment_index`` arguments); row ``i - 1`` of ``C`` belongs to segment ``i``.

What is here (the reference is CogniPilot/modelica_models ``Planning/DubinsPolynomial``),
one module a job, every public name re-exported by this package:

``records``
    :class:`SmoothPath` (path + coefficients), :class:`State`, :class:`OffsetFit`,
    :class:`OffsetDerivatives` and the thresholds below.
``evaluation``
    One evaluator for a point and for many: :func:`evaluate`, :func:`evaluate_segment` and
    the vectorised :func:`sample`/:func:`sample_segments` (a float argument gives a State of
    floats, an array a State of arrays) and :func:`sample_curvatures` (their curvature fields alone); :func:`nominal_curvature`, :func:`nominal_curvatures`,
    :func:`junction_fractions`.
``seed``
    :func:`smooth_offsets`, the septic seed: ``P = P' = 0`` at every junction and end, the
    curvature at a junction the mean of the adjacent nominal curvatures, ``kappa' = 0``.
``optimizer``
    :func:`joint_optimize_offsets`: one quadratic solve over the 8 free junction node values
    (weights on the integrated squared 0th..3rd offset derivatives, default
    ``(0.3, 1, 0, 50)``), then one closed-form repair of the junction derivatives through
    :func:`invert_normal_derivatives` and a Hermite refit; every failure returns the seed.
    :func:`smooth_offset_coefficients` and :func:`smooth`.
``certificates``
    :func:`junction_continuity_residual` (the acceptance certificate), :func:`derivative_cost`,
    :func:`check_metric_scale`.
``coordinated``
    :func:`coordinated_roll_angle`, :func:`coordinated_roll_rate` (positive = bank left).

Thresholds (the reference's): a segment is *active* when ``L_i > 1e-10`` m; the joint
optimiser needs all ``L_i > 1e-8`` m; the junction slack is 1e-12 m; the metric scale must
exceed 1e-10; the free-node solve rejects a pivot ``<= 1e-11``.
"""

from .certificates import check_metric_scale, derivative_cost, junction_continuity_residual
from .coordinated import STANDARD_GRAVITY, coordinated_roll_angle, coordinated_roll_rate
from .evaluation import (
    evaluate,
    evaluate_segment,
    junction_fractions,
    nominal_curvature,
    nominal_curvatures,
    sample,
    sample_curvatures,
    sample_segments,
)
from .optimizer import invert_normal_derivatives, joint_optimize_offsets, smooth, smooth_offset_coefficients
from .records import (
    ACTIVE_SEGMENT_LENGTH,
    DEFAULT_WEIGHTS,
    JUNCTION_SLACK,
    METRIC_SCALE_FLOOR,
    OPTIMIZER_SEGMENT_LENGTH,
    SOLVE_PIVOT_TOLERANCE,
    OffsetDerivatives,
    OffsetFit,
    SmoothPath,
    State,
)
from .seed import smooth_offsets

__all__ = [
    "ACTIVE_SEGMENT_LENGTH",
    "OPTIMIZER_SEGMENT_LENGTH",
    "JUNCTION_SLACK",
    "METRIC_SCALE_FLOOR",
    "SOLVE_PIVOT_TOLERANCE",
    "DEFAULT_WEIGHTS",
    "STANDARD_GRAVITY",
    "SmoothPath",
    "State",
    "OffsetFit",
    "OffsetDerivatives",
    "nominal_curvature",
    "nominal_curvatures",
    "evaluate_segment",
    "evaluate",
    "sample",
    "sample_curvatures",
    "sample_segments",
    "junction_fractions",
    "derivative_cost",
    "junction_continuity_residual",
    "check_metric_scale",
    "smooth_offsets",
    "invert_normal_derivatives",
    "joint_optimize_offsets",
    "smooth_offset_coefficients",
    "smooth",
    "coordinated_roll_angle",
    "coordinated_roll_rate",
]
