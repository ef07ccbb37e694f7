"""Reusable Drake LeafSystems that are neither estimators nor controllers.

Port layouts (named vector records), the 6-DOF rigid body (pure math in
:mod:`systems.rigid_body`; its LeafSystem comes with the plants), event-driven
contact, sensors with deterministic noise, and avionics records.
"""
