"""The engines that move the vehicles; every one starts from :func:`sumo_vring.engines.prepare.prepare_run`
and steps the same :class:`sumo_vring.engines.step.StepModel`, so they accept the same scenarios and give the
same numbers.

* ``sumo`` (:mod:`.sumo`): SUMO through libsumo (TraCI for ``--gui``): the co-simulation;
* ``array`` (:mod:`.array`): eq. (dyn) integrated in numpy, one run, every feature of the SUMO loop;
* ``batch`` (:mod:`.batch`): many runs of one structure at once, arrays [runs, vehicles] (sweeps).

One run goes through :func:`sumo_vring.engines.single.simulate` (``sumo`` or ``array``), many through the
batch engine. The layer's modules: ``step`` (the model of one step, the engine protocol), ``result`` (a
run's trajectories), ``single``, ``recorder``, ``prepare`` (the checks every engine starts from), ``roads``
(the geometry SUMO really drives), ``adapter`` (the one libsumo adapter of both modes), ``kernel`` (the
compiled loops).
"""

from __future__ import annotations

#: single-run engines of :func:`sumo_vring.engines.single.simulate` and ``run_scenario.py --engine``
ENGINES = ("sumo", "array")
#: engines of sweeps (sumo_vring.sweep): SUMO, or the multi-run batch engine
SWEEP_ENGINES = ("sumo", "batch")


def resolve(name: str) -> str:
    """``name`` if it is a single-run engine, else a ValueError."""
    if name not in ENGINES:
        raise ValueError(f"engine = {name!r}: must be one of {', '.join(ENGINES)}")
    return name
