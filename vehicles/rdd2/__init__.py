"""RDD2 quadrotor (to come): parameters, cascaded controller, missions, criteria."""
