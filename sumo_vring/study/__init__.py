"""The open-highway study (issue 11 section 3): CAV penetration x seeds on an open scenario, with a table and
figures. Modules: ``names`` (defaults, file names, bounds), ``road`` (the main road's lanes), ``plan`` (the
points and their validation), ``point`` (one run in a worker), ``store`` (the resumable folder and tables),
``run`` (executors and publication), ``plots`` (figures), ``cli`` (the command).

    python -m sumo_vring.study highway-onramp --penetration 0 0.05 0.1 0.2 --seeds 5 [--scheduler ADDRESS]

Each point (penetration p, seed s) is the open scenario with ``roles.cav = p`` and ``roles.seed = s`` (which
human departures become CAVs) and SUMO's ``--seed s`` (its own randomness: driver imperfection, departure
lanes), run in one worker process (libsumo allows one SUMO per process) of the sweep machinery's executors: a
local process pool (:func:`sumo_vring.sweep.check_workers`, ``worker_init``), in this process with
``--workers 1`` (:class:`sumo_vring.sweep.InlineExecutor`), or a dask cluster with ``--scheduler``
(:func:`sumo_vring.sweep.scheduler_executor`). The worker records the trajectories in memory
(``OpenLoop(record=True)``) and returns only aggregates: the table row, the arrived vehicles' travel times and,
for seed 1, a coarse space-time grid of speeds per lane of the main road (:data:`CELL_M` x :data:`CELL_S`).

Outputs in ``--out DIR`` (see docs/study.md): ``study.csv`` (one row per point), ``study_summary.csv`` (mean
and std over the seeds per penetration), ``study.json`` (what the study is), ``runs/p<P>-s<S>/`` (one folder
per finished point: ``result.json``, ``aggregates.npz``, SUMO's detector output) and the figures
``timespace_p<P>.png``, ``travel_time.png`` and ``energy_per_km.png``. Everything is checked before anything
runs; an interrupted study keeps its finished points (re-run the same command to resume: they are not run
again), and the table and figures are published together at the end under the folder lock
(:func:`sumo_vring.energy_study.write_all`).
"""

from sumo_vring.study.cli import main
from sumo_vring.study.names import (CELL_M, CELL_S, CSV_NAME, META_NAME, RUNS, SEEDS_MAX, SUMMARY_NAME,
                                    StudyError)
from sumo_vring.study.plan import Plan, Point, prepare
from sumo_vring.study.point import run_point, throughput
from sumo_vring.study.road import Road, road_of
from sumo_vring.study.run import run_study
from sumo_vring.study.store import summary_rows

__all__ = ["StudyError", "Road", "Point", "Plan", "road_of", "prepare", "run_point", "run_study", "throughput",
           "summary_rows", "main", "SEEDS_MAX", "CELL_M", "CELL_S", "CSV_NAME", "META_NAME", "RUNS", "SUMMARY_NAME"]
