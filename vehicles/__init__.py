"""Vehicles: the plant templates, the mission files' schemas, the registry and the named vehicles.

* :mod:`vehicles.templates`: the parameterised quadrotor and fixed-wing plants, trim, the
  multirotor avionics record and the playback geometry;
* :mod:`vehicles.registry`: every vehicle registers itself once, in its own package;
* :mod:`vehicles.missions`: mission files as validated data, by the vehicle's mission kind;
* :mod:`vehicles.rdd2` and :mod:`vehicles.cubs2`: the named vehicles (parameters, avionics,
  gains, what is truly their own, missions, and their registration).
"""
