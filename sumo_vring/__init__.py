"""sumo-vring: Lagrangian traffic control by connected automated vehicles, co-simulated in Eclipse SUMO."""

import sys as _sys

__version__ = "0.1.0"

if _sys.argv[:1] == ["-m"]:   # `python -m sumo_vring.<module>` is starting (argv[0] is "-m" until it is found):
    import sumo_vring.core.interrupts  # noqa: F401  its import puts the start-up guard in place (Ctrl-C: one line)
    from sumo_vring.core.threads import one_blas_thread as _one_blas_thread
    _one_blas_thread()   # before numpy's first import
