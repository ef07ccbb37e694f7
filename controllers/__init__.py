"""Reusable control laws (to come).

The multirotor log-linear SE_2(3)/SO(3) controller, the body-rate loop, rotor
allocation and a sampled PID with anti-windup.
"""
