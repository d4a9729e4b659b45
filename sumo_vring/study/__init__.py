"""The open-scenario study (issue 11 section 3, issue 16 section 4, issue 17's study): CAV parameter settings
(``--grid``) x penetration x seeds on an open scenario, beside the user's configuration exactly as written, with
a table (95 % Student t intervals over the seeds) and figures. Modules: ``names`` (defaults, file names,
bounds), ``road`` (the main road's lanes; found in the network by default), ``plan`` (the points, the grid
settings and their validation), ``point`` (one run in a worker; the configuration as written), ``store`` (the
resumable folder and tables), ``run`` (executors and publication), ``plots`` (figures), ``cli`` (the command).

    python -m sumo_vring.study highway-onramp --penetration 0 0.05 0.1 0.2 --seeds 5 [--grid cav.h_go=30,55]
        [--emissions] [--scheduler ADDRESS]

Each point (setting, penetration p, seed s) is the open scenario with the setting's values, ``roles.cav = p``
and ``roles.seed = s`` (which human departures become CAVs) and SUMO's ``--seed s`` (its own randomness:
driver imperfection, departure lanes); the points ``as-written-s<s>`` run the SUMO configuration as written
(SUMO drives everything) with that seed. Each runs in one worker process (libsumo allows one SUMO per process) of the
executors sweeps and studies share (:mod:`sumo_vring.core.executors`): a local process pool, in this process
with ``--workers 1`` (``InlineExecutor``), or a dask cluster with ``--scheduler``. The worker records the trajectories in memory
(``OpenLoop(record=True)``) and returns only aggregates: the table row (with SUMO's tripinfo per route class,
fuel and CO2), the arrived vehicles' travel times and, for seed 1, a coarse space-time grid of speeds per lane
of the main road (:data:`CELL_M` x :data:`CELL_S`).

Outputs in ``--out DIR`` (see docs/study.md): ``study.csv`` (one row per point), ``study_summary.csv`` (mean,
std and 95 % interval over the seeds per setting and penetration), ``study.json`` (what the study is),
``runs/<point>/`` (one folder per finished point: ``result.json``, ``aggregates.npz``, SUMO's detector output)
and the figures ``timespace_[g<k>-]p<P>.png``, ``tradeoff.png``, ``travel_time.png`` and ``energy_per_km.png``. Everything is checked before anything
runs; an interrupted study keeps its finished points (re-run the same command to resume: they are not run
again), and the table and figures are published together at the end under the folder lock
(:func:`sumo_vring.energy_study.write_all`).
"""

from sumo_vring.study.cli import main
from sumo_vring.study.names import (CELL_M, CELL_S, CSV_NAME, META_NAME, RUNS, SEEDS_MAX, SUMMARY_NAME,
                                    StudyError)
from sumo_vring.study.plan import Plan, Point, prepare
from sumo_vring.study.point import run_point, throughput
from sumo_vring.study.road import Road, main_road, road_of
from sumo_vring.study.run import run_study
from sumo_vring.study.store import summary_rows

__all__ = ["StudyError", "Road", "Point", "Plan", "road_of", "main_road", "prepare", "run_point", "run_study", "throughput",
           "summary_rows", "main", "SEEDS_MAX", "CELL_M", "CELL_S", "CSV_NAME", "META_NAME", "RUNS", "SUMMARY_NAME"]
