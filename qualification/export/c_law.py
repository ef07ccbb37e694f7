"""The RDD2 controller's sampled law as C99: generated from its pydrake ``Expression`` form.

:func:`symbolic_tick` instantiates the generic law functions that the cascade's compiled
kernel mirrors (:func:`controllers.multirotor.log_linear.log_linear_law`,
:meth:`~controllers.multirotor.rate_loop.RateLoopParameters.moment`,
:meth:`~controllers.multirotor.allocation.RotorAllocation.commands`) on pydrake symbolic
Variables: every value branch of the law goes through its math namespace's ``select``, which
for Expressions is Drake's ``if_then_else`` (:mod:`controllers.symbolic`), so each output is
one branch-free Expression. :func:`c_source` converts them with ``pydrake.symbolic.to_sympy``,
shares common subexpressions (``sympy.cse``) and prints them with sympy's C99 printer
(``Piecewise`` -> ternary ``?:``, ``Min``/``Max`` -> ``fmin``/``fmax``, functions from
``math.h``). The generated code allocates nothing, calls nothing beyond ``math.h``, and keeps no
state: the caller passes the held state in and gets the new state out.

The generated API (``rdd2_controller.h``)::

    #define RDD2_CONTROLLER_INPUTS 26   /* p(3) v(3) q(4) omega(3) flat_reference(13) */
    #define RDD2_CONTROLLER_STATE 33    /* log_linear_status(26) body_moment(3) rotor_command(4) */
    void rdd2_controller_law(const double in[26], const double state_in[33], double dt_s,
                             double reset, double state_out[33]);
    void rdd2_controller_tick(const double in[26], const double state_in[33], int guidance_tick,
                              int armed, double state_out[33]);

``rdd2_controller_tick`` is one base tick of the cascade (:class:`controllers.multirotor.cascade.CascadedController`):
on guidance ticks the integral steps by the guidance period, or resets when disarmed; the law,
the rate loop and the allocation run every tick; the caller gates the rotor command with
``armed`` as the Drake system's output does. Every branch of the law is expressed through
``if_then_else`` (quaternion sign, the series/closed-form switches of the trigonometric
coefficients, the force limit, the thrust-axis and heading fallbacks, Shepperd's four cases,
the integral, moment and command clips); ``reset`` enters arithmetically (``I (1 - reset)``,
``dt (1 - reset)``, exact for 0 and 1). No piece needed a branch outside the Expression.
"""

from __future__ import annotations

from pathlib import Path

from qualification.artifacts import write_text

PREFIX = "rdd2_controller"
POSITION, VELOCITY, ATTITUDE, RATE, REFERENCE = slice(0, 3), slice(3, 6), slice(6, 10), slice(10, 13), slice(13, 26)
INPUTS = 26
"""Input vector: position (m, ENU), velocity (m/s, ENU), attitude [w, x, y, z], body rate (rad/s, FLU),
the 13 flat-reference entries."""


def rdd2_cascade():
    """The RDD2 cascade as the missions fly it (gains from the registered vehicle's parameters)."""
    from vehicles import registry

    vehicle = registry.vehicle("rdd2")
    return vehicle.controller(vehicle.parameters)


def symbolic_tick(log_linear, rate_loop, allocation):
    """``(inputs, state_in, dt, reset, tape, outputs)`` of one tick on Variables.

    ``tape`` lists the law's selected values as temporaries ``(Variable, Expression)`` in evaluation
    order (:func:`controllers.symbolic.temporaries`); ``outputs`` are the 26 + 3 + n new-state
    Expressions in terms of the inputs, ``dt``, ``reset`` and the temporaries.
    """
    from pydrake.symbolic import Variable

    from controllers.multirotor.log_linear import LOG_LINEAR_STATUS, log_linear_law, status_list
    from controllers.symbolic import temporaries

    u = [Variable(f"in_{k}") for k in range(INPUTS)]
    n = allocation.rotor_count
    state = [Variable(f"state_{k}") for k in range(LOG_LINEAR_STATUS.size + 3 + n)]
    dt, reset = Variable("dt_s"), Variable("reset")
    keep = 1.0 - reset
    held = state[LOG_LINEAR_STATUS.slice("position_integral")]
    with temporaries() as tape:
        out = log_linear_law(u[POSITION], u[VELOCITY], u[ATTITUDE], u[REFERENCE], [i * keep for i in held],
                             log_linear, integrate_dt_s=dt * keep)
        moment = rate_loop.moment(out.body_rate, u[RATE])
        command = allocation.commands(out.thrust_n, moment)
    return u, state, dt, reset, tape, status_list(out) + list(moment) + list(command)


def c_source(cascade=None, provenance: dict | None = None) -> tuple[str, str]:
    """``(header, source)`` of the C99 law of ``cascade`` (default: the RDD2 cascade)."""
    import sympy
    from pydrake.symbolic import to_sympy
    from sympy.printing.c import C99CodePrinter

    from controllers.symbolic import expression

    cascade = rdd2_cascade() if cascade is None else cascade
    u, state, dt, reset, tape, outputs = symbolic_tick(cascade.log_linear, cascade.rate_loop, cascade.allocation)
    names = {}
    copies = {}
    for base, variables in (("in", u), ("state_in", state)):
        for k, v in enumerate(variables):
            symbol = names[to_sympy(expression(v))] = sympy.Symbol(f"{base}_{k}")
            copies[symbol] = f"    const double {symbol} = {base}[{k}];"
    names[to_sympy(expression(dt))] = sympy.Symbol("dt_s")
    names[to_sympy(expression(reset))] = sympy.Symbol("reset")
    for k, (v, _) in enumerate(tape):
        names[to_sympy(expression(v))] = sympy.Symbol(f"t{k}")
    printer = C99CodePrinter()
    body, used = [], set()

    def emit(target: str, expr, prefix: str):
        converted = to_sympy(expression(expr)).xreplace(names)
        used.update(converted.free_symbols)
        shared, (reduced,) = sympy.cse([converted], symbols=sympy.numbered_symbols(prefix))
        for symbol, sub in shared:
            body.append(f"    const double {symbol} = {printer.doprint(sub)};")
        body.append(f"    {target} = {printer.doprint(reduced)};")

    for k, (_, expr) in enumerate(tape):
        emit(f"const double t{k}", expr, f"t{k}_")
    for k, expr in enumerate(outputs):
        emit(f"state_out[{k}]", expr, f"s{k}_")
    body = [line for symbol, line in copies.items() if symbol in used] + body
    size = len(state)
    stamp = _stamp(provenance)
    guard = f"{PREFIX.upper()}_H"
    header = f"""/* {PREFIX}.h: the RDD2 flight controller's sampled law (generated by flight-diagrams; do not edit).
 * {stamp}
 * Inputs in[{INPUTS}]: position_world (m, ENU) 0-2, velocity_world (m/s, ENU) 3-5, attitude [w, x, y, z]
 * (body to world) 6-9, angular_velocity_body (rad/s, FLU) 10-12, flat_reference 13-25 (position,
 * velocity, acceleration, heading quaternion). State [{size}]: log_linear_status 0-25 (thrust N,
 * body-rate command, ..., position_integral 23-25), body_moment (N m) 26-28, rotor_command 29-{size - 1}.
 */
#ifndef {guard}
#define {guard}

#define {PREFIX.upper()}_INPUTS {INPUTS}
#define {PREFIX.upper()}_STATE {size}
#define {PREFIX.upper()}_RATE_PERIOD_S {cascade.rate_period_s!r}
#define {PREFIX.upper()}_GUIDANCE_PERIOD_S {cascade.guidance_period_s!r}
#define {PREFIX.upper()}_GUIDANCE_RATIO {cascade.ratio}

/* The law, rate loop and allocation at one instant: the integral steps by dt_s (reset = 1 zeroes it). */
void {PREFIX}_law(const double in[{INPUTS}], const double state_in[{size}], double dt_s, double reset,
                  double state_out[{size}]);

/* One base tick of the cascade (guidance_tick: every GUIDANCE_RATIO-th tick from t = 0). */
void {PREFIX}_tick(const double in[{INPUTS}], const double state_in[{size}], int guidance_tick, int armed,
                   double state_out[{size}]);

#endif
"""
    lines = [f"/* {PREFIX}.c: generated by flight-diagrams from the law's pydrake Expression form (do not edit).",
             f" * {stamp} */", f'#include "{PREFIX}.h"', "#include <math.h>", "",
             f"void {PREFIX}_law(const double in[{INPUTS}], const double state_in[{size}], double dt_s, "
             f"double reset, double state_out[{size}])", "{", *body, "}", "",
             f"void {PREFIX}_tick(const double in[{INPUTS}], const double state_in[{size}], int guidance_tick, "
             f"int armed, double state_out[{size}])", "{",
             f"    {PREFIX}_law(in, state_in, guidance_tick ? {PREFIX.upper()}_GUIDANCE_PERIOD_S : 0.0,",
             "                 (guidance_tick && !armed) ? 1.0 : 0.0, state_out);", "}", ""]
    return header, "\n".join(lines)


def _stamp(provenance: dict | None) -> str:
    if not provenance:
        return "provenance: not recorded"
    dirty = " (dirty tree)" if provenance.get("git_dirty") else ""
    return (f"flight-diagrams {provenance.get('package_version')}, git {provenance.get('git_revision')}{dirty}")


def write(out_dir, provenance: dict | None = None) -> list[Path]:
    """Write ``rdd2_controller.h`` and ``rdd2_controller.c`` into ``out_dir`` (atomically); their paths."""
    header, source = c_source(provenance=provenance)
    out = Path(out_dir)
    return [write_text(out / f"{PREFIX}.h", header), write_text(out / f"{PREFIX}.c", source)]
