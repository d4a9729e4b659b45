"""Open-world mode: our longitudinal laws inside a user's own SUMO scenario (network, demand, lane changing).

A scenario file with a ``[sumo]`` table is an open scenario (:mod:`sumo_vring.scenario.open`); the loop over
libsumo is :mod:`sumo_vring.open.loop`, its outputs :mod:`sumo_vring.open.export`. See docs/open-world.md.
"""
