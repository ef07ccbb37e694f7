"""Mission diagrams: every registered vehicle's missions assembled into named Drake Diagrams.

* :mod:`diagrams.flight`: build and fly any mission through its vehicle's registered builder;
* :mod:`diagrams.mission_diagram`: :class:`~diagrams.mission_diagram.MissionDiagram`, the one
  record every builder returns (diagram, named subsystems, exported ports, probes, and the
  sensor suite and estimator settings actually used);
* :mod:`diagrams.rdd2`: the multirotor waypoint missions (RDD2 and its variants);
* :mod:`diagrams.cubs2`: the CUBS2 closed loop through the stabilizer surrogate;
* :mod:`diagrams.reference_source`: the sampled, held waypoint reference and arming schedule;
* :mod:`diagrams.recording`: post-event recording on the output grid.
"""
