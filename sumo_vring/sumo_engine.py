"""Old name of :mod:`sumo_vring.engines.sumo`, kept for one release: import from there."""

from sumo_vring.engines.sumo import *  # noqa: F401,F403
