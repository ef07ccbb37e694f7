"""CUBS2 fixed-wing (to come): parameters, outer loop, stabilizer surrogate, missions."""
