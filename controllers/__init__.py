"""Reusable control laws: pure functions first, then thin sampled LeafSystems.

``multirotor.log_linear``
    The left-invariant SE_2(3) error, the bounded position integral, the LQR-designed outer
    loop, the SO(3) attitude loop and the sampled controller.
``multirotor.rate_loop``, ``multirotor.allocation``
    The body-rate loop with moment limits; the rotor effectiveness matrix, its inverse, clipping.
``multirotor.cascade``
    Guidance, rate loop and allocation on one base tick (the multirotor flight controller).
``fixed_wing``
    The laws of a fixed-wing outer loop: mocap smoother, cross-track guidance, TECS, attitude and
    stick mapping (records without vehicle data).
``pid``
    A small sampled PID with anti-windup.
``analysis``
    Continuous-time equivalents of sampled loops for Drake's ``Linearize`` (which refuses mixed
    continuous and discrete state), hover closed-loop eigenvalues.
``lti``
    Generic LTI tools: modes with damping and frequency, scaled controllability/observability
    ranks, LQR, Bryson weights, gain comparison, invariant-subspace restriction.
``lyapunov``, ``region_of_attraction``
    Quadratic Lyapunov candidates, SOS levels and sampled estimates; the hover attitude loop's
    region of attraction (the dynamics it analyses are an argument).
"""
