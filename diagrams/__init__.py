"""Mission diagrams (to come): builders that assemble plants, sensors, estimators,
controllers, trajectory sources and loggers into named Drake Diagrams.
"""
