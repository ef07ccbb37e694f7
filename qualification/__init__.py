"""The `flight-diagrams` command line, traces, criteria, reports and campaigns.

Nothing below this package imports it.
"""
