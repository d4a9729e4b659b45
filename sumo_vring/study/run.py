"""Running a study: the points over a sweep executor (pool, in-process, dask), then the table and figures
published together."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from sumo_vring.core.atomic import atomic_write
from sumo_vring.core.cli_common import signals_deferred
from sumo_vring.core.errors import OutputError
from sumo_vring.core.outputs import check_out, OutputRoot
from sumo_vring.core.executors import InlineExecutor, completed, progress_bar, stop_pool, worker_init
from sumo_vring.sweep.grid import canonical
from sumo_vring.study.names import (AS_WRITTEN, CELL_M, CELL_S, CSV_NAME, ENERGY_PNG, META_NAME, RUNS, SCRATCH,
                                    SUMMARY_NAME, TRADEOFF_PNG, TRAVEL_PNG)
from sumo_vring.study.plan import Plan, Point
from sumo_vring.study.point import run_point
from sumo_vring.study.store import (check_meta, Finished, output_files, read_finished, store_point, summary_rows,
                                    timespace_name, write_summary, write_table)


def _clean_scratch(runs: Path, owner: int) -> None:
    """Remove the temporary SUMO folders this study's workers left in DIR/runs (a stopped worker cannot)."""
    with contextlib.suppress(OSError):
        for entry in runs.iterdir():
            if entry.name.startswith(f"{SCRATCH}{owner}-") and entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry, ignore_errors=True)


@dataclass(frozen=True)
class StudyResult:
    plan: Plan
    done: dict[Point, Finished]
    computed: int
    out: Path


def check_study_out(out: str | Path, plan: Plan) -> Path:
    """``out`` can hold this study (OutputError / StudyError, one line, nothing created)."""
    if isinstance(out, str) and not out.strip():
        raise OutputError(f"--out {out!r}: must name a folder")
    out = check_out(out, folders=(RUNS,), files=(META_NAME,) + output_files(plan))
    if (out / RUNS).is_dir():
        for point in plan.points:
            entry = out / RUNS / point.name
            if entry.is_symlink() or (entry.exists() and not entry.is_dir()):
                raise OutputError(f"--out {str(out)!r}: {str(entry)!r} exists and is not a folder: a run "
                                  f"folder must go there")
    check_meta(out, plan.meta())
    return out


def run_study(plan: Plan, out: str | Path, *, executor: Executor | None = None, workers: int | None = None,
              progress: bool | None = False, state: dict | None = None) -> StudyResult:
    """Run the points of ``plan`` not yet in ``out/runs`` and publish the table and figures (see the module
    docstring). ``state['kept']`` says what stays on disk if this is interrupted."""
    out = check_study_out(out, plan)
    state = state if state is not None else {}
    done = read_finished(out, plan)
    todo = [pt for pt in plan.points if pt not in done]
    owner = os.getpid()
    info = {"scratch": str((out / RUNS).absolute()), "owner": owner, "warmup": plan.warmup,
            "vtypes": plan.vtypes, "cav_vtype": plan.cav_vtype, "emissions": plan.emissions}
    workers = workers or os.cpu_count() or 1
    with OutputRoot(out), OutputRoot(out / RUNS) as runs:
        try:                        # make --out now, so an unusable location fails before the study runs
            runs.ensure()
            tempfile.TemporaryFile(dir=out / RUNS).close()
        except OSError as exc:
            raise OutputError(f"--out {str(out)!r}: cannot write there: {exc.strerror or exc}") from None
        own = executor is None and bool(todo)
        if own:
            executor = (InlineExecutor() if workers == 1 else
                        ProcessPoolExecutor(max_workers=min(workers, len(todo)), initializer=worker_init))
        futures: list[Future] = []

        def kept() -> str:
            n = sum(1 for pt in plan.points if pt in done)
            return (f"{n} finished run{'' if n == 1 else 's'} kept in {out}: re-run the same command to resume"
                    if n else "nothing written")

        state["kept"] = kept
        try:
            with progress_bar(progress, total=len(plan.points), initial=len(plan.points) - len(todo), unit="run",
                      desc=Path(plan.scenario).stem) as bar:
                tasks: dict[Future, Point] = {}

                def submit(pt: Point) -> Future:
                    fut = executor.submit(run_point, plan.scenario_of(pt), pt, plan.road, info)
                    tasks[fut] = pt
                    return fut

                for fut in completed(executor, todo, futures, submit):
                    pt = tasks[fut]
                    result = fut.result()
                    with signals_deferred():     # a point is stored whole, with the table and record
                        if not (out / META_NAME).exists():
                            atomic_write(out / META_NAME, lambda fh: fh.write(json.dumps(plan.meta(), indent=1)
                                                                              + "\n"))
                        done[pt] = store_point(runs, pt, result, plan)
                        write_table(out / CSV_NAME, plan, done)
                    bar.update()
        except BaseException:
            if own and isinstance(executor, ProcessPoolExecutor):
                with signals_deferred(deliver=False):
                    stop_pool(executor)
            else:
                for fut in futures:
                    fut.cancel()
            raise
        finally:
            if own:
                executor.shutdown(wait=True, cancel_futures=True)
            _clean_scratch(out / RUNS, owner)
        publish(out, plan, done, on_written=lambda: state.update(
            kept=lambda: f"the complete study was already written to {out}"))
    return StudyResult(plan, done, computed=len(todo), out=out)


def publish(out: Path, plan: Plan, done: Mapping[Point, Finished], *, on_written=lambda: None) -> None:
    """study.csv, study_summary.csv and the figures, all together (:func:`energy_study.write_all`)."""
    import sumo_vring.study.plots as study_plots
    from sumo_vring.energy_study import write_all

    rows = summary_rows(plan, done)
    stem = Path(plan.scenario).stem
    groups = [g for g in plan.groups()]

    def label(g) -> str:
        tag, p = g
        if tag == AS_WRITTEN:
            return "configuration as written"
        values = {k: v for k, v in plan.setting_values(tag).items()
                  if p > 0 or not k.startswith(f"{plan.cav_vtype}.")}
        return ", ".join([f"CAV share {p:g}"] + [f"{k}={canonical(v)}" for k, v in values.items()])

    pooled = {label(g): np.concatenate([np.zeros(0)] + [done[pt].travel_times for pt in plan.points
                                                        if plan.group_of(pt) == g and pt in done]) for g in groups}
    dots = {m: [(pt.penetration, done[pt].row[m]) for pt in plan.points if pt in done and not pt.as_written
                and done[pt].row["status"] == "ok" and done[pt].row.get(m) is not None]
            for m in ("energy_per_km", "throughput_veh_h")}
    labels = [plan.road.track_label(k) for k in range(len(plan.road.tracks))]
    grids = {g: done[Point(g[1], 1, g[0])].grid for g in groups if g[1] is not None and Point(g[1], 1, g[0]) in done}
    vmax = study_plots.common_speed_scale(list(grids.values()))
    cav = {tag: plan.cav_label(tag) for tag, _ in plan.settings}

    def timespace(g):
        tag, p = g
        return lambda path: study_plots.timespace_figure(
            path, grids.get(g), cell_m=CELL_M, cell_s=CELL_S, starts=plan.road.starts, labels=labels,
            edges=plan.road.edges, merges=plan.road.merges, vmax=vmax,
            title=f"{stem}: {label(g)}, seed 1\n{cav[tag] if p > 0 else 'no CAV (0 %)'}")

    subtitle = plan.base_cav_label()
    writers = {CSV_NAME: lambda path: write_table(path, plan, done),
               SUMMARY_NAME: lambda path: write_summary(path, rows),
               ENERGY_PNG: lambda path: study_plots.energy_figure(
                   path, [r for r in rows if r["setting"] == plan.settings[0][0] or r["penetration"] == 0.0],
                   dots, title=f"{stem}: seeds 1..{plan.seeds}, mean ± 95 % CI\n{cav[plan.settings[0][0]]}"),
               TRAVEL_PNG: lambda path: study_plots.travel_time_figure(
                   path, pooled, title=f"{stem}: travel times (seeds 1..{plan.seeds} pooled)\n{subtitle}"),
               TRADEOFF_PNG: lambda path: study_plots.tradeoff_figure(
                   path, rows, label=lambda r: label((r["setting"], r["penetration"])),
                   emissions=plan.emissions,
                   title=f"{stem}: throughput vs energy, mean ± 95 % CI over seeds 1..{plan.seeds}\n{subtitle}")}
    for g in groups:
        if g[1] is not None:
            writers[timespace_name(g[1], g[0])] = timespace(g)
    check_out(out, folders=(RUNS,), files=output_files(plan))     # still usable after the long computation?
    try:
        write_all(out, writers, on_written=on_written)
    except OSError as exc:
        raise OutputError(f"--out {str(out)!r}: cannot write the study: {exc.strerror or exc}") from None
