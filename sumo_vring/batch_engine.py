"""Old name of :mod:`sumo_vring.engines.batch`, kept for one release: import from there."""

from sumo_vring.engines.batch import *  # noqa: F401,F403
