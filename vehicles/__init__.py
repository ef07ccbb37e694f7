"""Vehicle models (to come).

`templates/` holds the parameterised quadrotor and fixed-wing plants; `rdd2/`
and `cubs2/` are the named vehicles: parameters, their controllers, missions
and criteria.
"""
