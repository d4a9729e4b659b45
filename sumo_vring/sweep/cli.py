"""``python -m sumo_vring.sweep``: the command line of :func:`sumo_vring.sweep.run_sweep`."""

from __future__ import annotations

import argparse
from typing import Sequence

from sumo_vring.core.cli_common import OneLineParser, run_command
from sumo_vring.core.errors import SweepError
from sumo_vring.core.executors import SCHEDULER_TIMEOUT, WORKERS_PER_CORE, check_workers, scheduler_executor
from sumo_vring.engines import SWEEP_ENGINES as ENGINES
from sumo_vring.sweep.grid import MAX_POINTS, parse_grid
from sumo_vring.sweep.plan import prepare
from sumo_vring.sweep.run import run_sweep
from sumo_vring.sweep.store import check_meta, check_sweep_out, kept_rows, sweep_meta


PROG = "sumo_vring.sweep"


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="python -m sumo_vring.sweep",
                      description="Sweep scenario parameters over a grid; one CSV row per run.")
    p.add_argument("scenario", help="preset name or scenario TOML file")
    p.add_argument("--grid", action="append", default=[], metavar="KEY=START:STOP[:STEP]|KEY=V1,V2",
                   help="a swept parameter (repeatable; Cartesian product, first slowest)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                   help="a fixed override applied before the grid (repeatable)")
    p.add_argument("--engine", choices=ENGINES, default="batch")
    p.add_argument("--out", required=True, help="output folder (sweep.csv, sweep.json); re-run to resume")
    p.add_argument("--workers", type=int, default=None,
                   help=f"local worker processes (default: all cores; at most {WORKERS_PER_CORE} per core)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help=f"run on a dask.distributed scheduler, e.g. tcp://10.0.0.5:8786 (connects within "
                        f"{SCHEDULER_TIMEOUT:g} s or fails)")
    p.add_argument("--chunk-size", type=int, default=None, help="batch engine: runs per task")
    p.add_argument("--max-points", type=int, default=MAX_POINTS, metavar="N",
                   help=f"refuse grids of more than N points (default {MAX_POINTS})")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bars (by default they show when stderr is a terminal)")
    return p


def _body(args: argparse.Namespace) -> int:
    check_workers("--workers", args.workers, local=args.scheduler is None)
    check_workers("--chunk-size", args.chunk_size)
    if args.max_points < 1:
        raise SweepError(f"--max-points {args.max_points}: must be >= 1")
    progress = False if args.no_progress else None
    axes = parse_grid(args.grid, max_points=args.max_points)
    check_sweep_out(args.out)
    check_meta(args.out, sweep_meta(args.scenario, args.overrides, axes, args.engine))
    plan = prepare(args.scenario, axes, args.overrides, max_points=args.max_points, progress=progress)
    with scheduler_executor(args.scheduler) as executor:
        result = run_sweep(plan, engine=args.engine, executor=executor, workers=args.workers, out=args.out,
                           chunk_size=args.chunk_size, progress=progress)
    n = len(result.rows)
    bad = sum(1 for r in result.rows if r["status"] != "ok")
    print(f"{n} runs ({result.computed} computed, {n - result.computed} resumed, {bad} not ok) -> "
          f"{result.csv_path}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (see the module docstring): exit 0 done, 2 bad input (one line, nothing written),
    130 / 143 interrupted (the finished runs are kept; re-run the same command to resume)."""
    args = build_parser().parse_args(argv)

    def kept() -> str:
        n = kept_rows(args.out)
        if n is None:
            return "nothing written"
        return f"{n} finished run{'' if n == 1 else 's'} kept in {args.out}: re-run the same command to resume"

    return run_command(PROG, lambda: _body(args), kept=kept)
