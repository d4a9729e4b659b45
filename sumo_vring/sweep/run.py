"""Running a sweep: the points still to do, as tasks (one SUMO run, or chunks of one batch
structure), on an executor, with the store written as results arrive."""

from __future__ import annotations

import math
import os
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from sumo_vring.core.cli_common import signals_deferred
from sumo_vring.core.errors import SweepError
from sumo_vring.core.executors import InlineExecutor, completed, progress_bar, stop_pool, worker_init
from sumo_vring.core.outputs import OutputRoot
from sumo_vring.engines import SWEEP_ENGINES as ENGINES
from sumo_vring.sweep.grid import Axis, MAX_POINTS, parse_grid, point_key
from sumo_vring.sweep.plan import Plan, prepare
from sumo_vring.sweep.store import _Store, check_meta, check_sweep_out, sweep_meta
from sumo_vring.sweep.worker import run_points


@dataclass(frozen=True)
class SweepResult:
    """The tidy table of a sweep: ``rows[i]`` belongs to ``plan.points[i]`` (grid order)."""

    plan: Plan
    rows: tuple[dict[str, Any], ...]
    computed: int          #: runs simulated by this call (the rest were resumed from the CSV)
    csv_path: Path | None = None

    @property
    def columns(self) -> tuple[str, ...]:
        return self.plan.columns

    def column(self, name: str) -> np.ndarray:
        """One column over all rows (NaN where a run lacks that vehicle)."""
        vals = [row.get(name, math.nan) for row in self.rows]
        try:
            return np.array(vals, dtype=float)
        except (TypeError, ValueError):
            return np.array(vals, dtype=object)


def _tasks(plan: Plan, todo: Sequence[int], engine: str, workers: int, chunk_size: int | None):
    """Work units: one point (SUMO), or chunks of points of one structure (batch)."""
    if engine == "sumo":
        return [[i] for i in todo]
    from sumo_vring.engines.batch import plan_batches
    tasks = []
    for group in plan_batches([plan.scenarios[i] for i in todo]):
        idx = [todo[g] for g in group]
        size = chunk_size or max(1, math.ceil(len(idx) / max(1, workers)))
        tasks.extend(idx[a:a + size] for a in range(0, len(idx), size))
    return tasks


def run_sweep(scenario: str | Path | Plan, grid: Sequence[Axis | str] = (), *, overrides: Iterable[str] = (),
              engine: str = "batch", executor: Executor | None = None, workers: int | None = None,
              out: str | Path | None = None, chunk_size: int | None = None, progress: bool | None = True,
              max_points: int = MAX_POINTS) -> SweepResult:
    """Run a sweep (see the module docstring); ``scenario`` may be a :class:`Plan` from :func:`prepare`.

    ``progress``: True shows a bar on stderr, None only when stderr is a terminal, False never. With
    ``out``, the folder is checked before anything runs (see :class:`_Store`); an interruption keeps the
    finished rows (re-run to resume) and stops the default process pool at once."""
    if engine not in ENGINES:
        raise SweepError(f"engine = {engine!r}: must be one of {', '.join(ENGINES)}")
    if out is not None:
        check_sweep_out(out)
    if isinstance(scenario, Plan):
        plan = scenario
    else:
        axes = parse_grid(grid, max_points=max_points)
        if out is not None:
            check_meta(out, sweep_meta(scenario, overrides, axes, engine))
        plan = prepare(scenario, axes, overrides, max_points=max_points, progress=progress)
    keys = [point_key(p) for p in plan.points]
    store = _Store(Path(out), plan, engine) if out is not None else None
    done = dict(store.done) if store is not None else {}
    todo = [i for i, k in enumerate(keys) if k not in done]
    workers = workers or os.cpu_count() or 1
    tasks = _tasks(plan, todo, engine, workers, chunk_size)
    with OutputRoot(out if out is not None else ".") as root:
        if store is not None:
            store.open(root)
        own = executor is None and bool(tasks)
        if own:
            executor = (InlineExecutor() if workers == 1 else
                        ProcessPoolExecutor(max_workers=min(workers, len(tasks)), initializer=worker_init))
        futures: list[Future] = []
        try:
            with progress_bar(progress, total=len(keys), initial=len(keys) - len(todo), unit="run",
                      desc=Path(str(plan.scenario)).stem) as bar:
                inline = isinstance(executor, InlineExecutor)   # in this process: the plan's own scenarios
                for fut in completed(executor, tasks, futures,
                                      lambda task: executor.submit(run_points, plan.raw, plan.base_dir,
                                                                   [(i, plan.points[i]) for i in task], engine,
                                                                   [plan.scenarios[i] for i in task] if inline
                                                                   else None)):
                    rows = fut.result()
                    for index, row in rows:
                        done[keys[index]] = row
                    if store is not None:
                        store.append(plan, rows)
                    bar.update(len(rows))
        except BaseException:
            if own and isinstance(executor, ProcessPoolExecutor):
                with signals_deferred(deliver=False):   # a second Ctrl-C must not stop the stopping
                    stop_pool(executor)                # (its manager thread cancels the queued tasks)
            else:
                for fut in futures:
                    fut.cancel()
            raise
        finally:
            if store is not None:
                store.close()
            if own:
                executor.shutdown(wait=True, cancel_futures=True)
        if store is not None:
            store.finish(done)
    rows = tuple({**plan.points[i], **done[k]} for i, k in enumerate(keys))
    return SweepResult(plan, rows, computed=len(todo), csv_path=store.csv_path if store is not None else None)
