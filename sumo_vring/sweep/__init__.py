"""Parameter sweeps: any scenario parameter over a grid, on the batch or the SUMO engine, resumable.

A grid axis is ``KEY=START:STOP[:STEP]`` (inclusive; STEP defaults to 1; integer bounds and step give
integers) or ``KEY=V1,V2,...``; KEY is any ``--set`` key of :func:`sumo_vring.scenario.set_path`
(``cav.beta``, ``n_behind``, ``lead.sine_omega``, ``energy.c_r``, ...). Several axes form their Cartesian
product, the first axis varying slowest. Values are taken as decimals (``0:1:0.05`` gives exactly the
floats 0.05, 0.1, 0.15, ... that ``--set cav.beta=0.15`` would).

Every grid point is validated before anything runs (:class:`SweepError`, one line). The number of points is
counted from the axis specs before any value is made (a range's count from its decimal bounds), and a sweep
of more than :data:`MAX_POINTS` points is refused unless ``max_points`` (``--max-points``) allows it: every
point's scenario is built and held in memory (about 1-2 ms and 9 kB per point on 2 cores, so the default
limit is 2-3 minutes of validation and about 1 GB). The result is a tidy
table, one row per run: the swept values, ``status`` ("ok", "collision", "unstable" or "error: ..."),
``collision``, ``collision_time`` [s], and per vehicle ``energy_<id>`` (w(t_f) [J/kg]), ``min_speed_<id>``
[m/s] and ``min_headway_<id>`` [m]. With ``out`` the rows are appended to ``out/sweep.csv`` as runs
finish; re-running the same sweep skips the points already there, and a finished sweep rewrites the file
in grid order, so identical inputs give a byte-identical file. ``sweep.json`` and ``sweep.csv`` are read and
checked (a different sweep, a corrupt file) before anything is written, and are created only when the first
run finishes: an interrupted or refused sweep leaves no new files.

Work is handed to any :class:`concurrent.futures.Executor` (default: a local process pool over all cores;
one SUMO per worker process, as libsumo allows one instance per process). The batch engine sends chunks of
runs of one structure (:func:`sumo_vring.engines.batch.plan_batches`); the SUMO engine one run per task.

Modules by job: ``grid`` (axes and points), ``plan`` (validation), ``points`` (a point's scenario from a
base validated once), ``worker`` (the runs), ``store`` (the resumable folder), ``run`` (tasks on an
executor, :mod:`sumo_vring.core.executors`), ``cli`` (``python -m sumo_vring.sweep``).
"""

from sumo_vring.core.errors import SweepError
from sumo_vring.core.executors import (InlineExecutor, completed, dask_client, dask_executor, progress_bar,
                                       stop_pool, worker_init)
from sumo_vring.sweep.grid import MAX_POINTS, Axis, grid_points, parse_axis, parse_grid
from sumo_vring.sweep.plan import Plan, build_point, prepare, read_base
from sumo_vring.sweep.run import SweepResult, run_sweep
from sumo_vring.sweep.store import CSV_NAME, META_NAME, PARQUET_NAME

__all__ = ["Axis", "Plan", "SweepResult", "SweepError", "InlineExecutor", "MAX_POINTS", "CSV_NAME", "META_NAME",
           "PARQUET_NAME", "parse_axis", "parse_grid", "grid_points", "prepare", "build_point", "read_base",
           "run_sweep", "dask_client", "dask_executor", "progress_bar", "completed", "stop_pool", "worker_init"]
