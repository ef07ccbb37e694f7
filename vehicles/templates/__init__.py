"""Parameterised plant templates (to come): quadrotor and fixed-wing."""
