"""Particle status codes: every particle keeps one, none is ever deleted (issue: nothing vanishes).

``IN_BED``: touching another particle or a wall in the last step; ``IN_FLIGHT``: no contact;
``IN_REGION``: inside a named region box (``ParticleState.region_id`` gives which, in the order of
the ``regions`` block; -1 elsewhere); ``OUT_OF_DOMAIN``: left the domain box, terminal: the particle
is frozen and excluded from all forces but kept in every array.
"""

IN_BED = 0
IN_FLIGHT = 1
IN_REGION = 2
OUT_OF_DOMAIN = 3

NAMES = ("in_bed", "in_flight", "in_region", "out_of_domain")
