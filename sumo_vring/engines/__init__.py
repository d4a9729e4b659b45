"""The engines that move the vehicles; every one starts from :func:`sumo_vring.prepare.prepare_run` and
steps the same :class:`sumo_vring.loop.StepModel`, so they accept the same scenarios and give the same numbers.

* ``sumo`` (:mod:`.sumo`): SUMO through libsumo (TraCI for ``--gui``): the co-simulation;
* ``array`` (:mod:`.array`): eq. (dyn) integrated in numpy, one run, every feature of the SUMO loop;
* ``batch`` (:mod:`.batch`): many runs of one structure at once, arrays [runs, vehicles] (sweeps).

On the ``run_scenario.py`` command line the single-run engines are ``sumo`` and ``array``; ``batch`` there
is an alias of ``array`` kept for one release (it warns).
"""

from __future__ import annotations

import warnings

#: single-run engines of :func:`sumo_vring.loop.simulate` and ``run_scenario.py --engine``
ENGINES = ("sumo", "array")
#: engines of sweeps (sumo_vring.sweep): SUMO, or the multi-run batch engine
SWEEP_ENGINES = ("sumo", "batch")
#: old names, kept for one release
ALIASES = {"batch": "array"}


def resolve(name: str) -> str:
    """The engine a name stands for; an alias warns (FutureWarning) and a bad name is a ValueError."""
    if name in ALIASES:
        warnings.warn(f"engine {name!r} is now called {ALIASES[name]!r}; {name!r} goes in the next release",
                      FutureWarning, stacklevel=3)
        return ALIASES[name]
    if name not in ENGINES:
        raise ValueError(f"engine = {name!r}: must be one of {', '.join(ENGINES)}")
    return name
