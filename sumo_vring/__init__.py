"""sumo-vring: Lagrangian traffic control by connected automated vehicles, co-simulated in Eclipse SUMO."""

__version__ = "0.1.0"
