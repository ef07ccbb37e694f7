"""Export: FMI 3.0 Co-Simulation FMUs of the controllers, estimator and plants, and the RDD2 law as C.

* :mod:`~qualification.export.targets`: the five targets and the mission systems they wrap;
* :mod:`~qualification.export.variables`: FMU variables from ports and parameter records;
* :mod:`~qualification.export.slave`: the generic pythonfmu3 slave (time semantics in its docstring);
* :mod:`~qualification.export.builder`: one FMU per target, with the build's provenance;
* :mod:`~qualification.export.command`: the ``flight-diagrams export`` subcommand.
"""
