"""``python -m sumo_vring.study``: the command line."""

from __future__ import annotations

import argparse
from typing import Any, Sequence


from sumo_vring.core.cli_common import OneLineParser, run_command
from sumo_vring.core.errors import OutputError
from sumo_vring.core.outputs import check_out
from sumo_vring.core.executors import check_workers, scheduler_executor
from sumo_vring.study.names import (CSV_NAME, DEFAULT_OUT, DEFAULT_PENETRATIONS, DEFAULT_SEEDS, GRID_MAX, PROG,
                                    SEEDS_MAX, StudyError, SUMMARY_NAME, TRADEOFF_PNG)
from sumo_vring.study.plan import parse_penetrations, prepare
from sumo_vring.study.run import check_study_out, run_study
from sumo_vring.study.store import markdown, summary_rows


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog=f"python -m {PROG}",
                      description="CAV parameters (--grid) x penetration x seeds on an open scenario, beside the "
                                  "configuration as written: a table with 95 % intervals and figures.")
    p.add_argument("scenario", help="open preset name (e.g. highway-onramp) or TOML file with a [sumo] table")
    p.add_argument("--penetration", nargs="+", default=list(DEFAULT_PENETRATIONS), metavar="P",
                   help=f"CAV shares in [0, 1] (roles.cav; default {' '.join(DEFAULT_PENETRATIONS)})")
    p.add_argument("--seeds", type=int, default=DEFAULT_SEEDS, metavar="N",
                   help=f"run the seeds 1..N (SUMO --seed and roles.seed), N in [1, {SEEDS_MAX}] "
                        f"(default {DEFAULT_SEEDS})")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                   help="an override of the open scenario, as run_scenario.py's (repeatable), e.g. duration=300")
    p.add_argument("--grid", action="append", default=[], metavar="KEY=VALUES",
                   help="an axis over a type's parameter, as --set keys: KEY=V1,V2,... or KEY=START:STOP[:STEP] "
                        f"(repeatable, crossed; at most {GRID_MAX} settings), e.g. cav.h_go=30,40,55")
    p.add_argument("--emissions", action="store_true",
                   help="SUMO's emissions device on every vehicle: fuel and CO2 per km in the table")
    p.add_argument("--road", default=None, metavar="EDGE,EDGE,...",
                   help="the main road's edges in driving order (default: found, the longest path of the "
                        "network's highest-capacity edges)")
    p.add_argument("--warmup", type=float, default=0.0, metavar="S",
                   help="seconds left out of the throughput and speed_std (default 0)")
    p.add_argument("--out", default=DEFAULT_OUT, metavar="DIR", help=f"output folder (default {DEFAULT_OUT})")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: all cores; 1: in this process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on a dask.distributed scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _body(args: argparse.Namespace, state: dict) -> int:
    check_workers("--workers", args.workers, local=args.scheduler is None)
    pens = parse_penetrations(args.penetration)
    if not 1 <= args.seeds <= SEEDS_MAX:
        raise StudyError(f"--seeds {args.seeds}: must be an integer in [1, {SEEDS_MAX}] (the seeds 1..N)")
    if not str(args.out).strip():
        raise OutputError(f"--out {args.out!r}: must name a folder")
    check_out(args.out)
    plan = prepare(args.scenario, pens, args.seeds, args.overrides,
                   road=None if args.road is None else args.road.split(","), warmup=args.warmup, grid=args.grid,
                   emissions=args.emissions)
    check_study_out(args.out, plan)
    with scheduler_executor(args.scheduler) as executor:
        result = run_study(plan, args.out, executor=executor, workers=args.workers,
                           progress=False if args.no_progress else None, state=state)
    rows = summary_rows(plan, result.done)
    bad = sum(1 for f in result.done.values() if f.row["status"] != "ok")
    print(f"road: {','.join(plan.road.edges)}; throughput: {plan.road.throughput_source}")
    print(markdown(rows, plan))
    print(f"{len(result.done)} runs ({result.computed} computed, {len(result.done) - result.computed} resumed, "
          f"{bad} not ok) -> {result.out}/{CSV_NAME}, {SUMMARY_NAME}, {TRADEOFF_PNG}, figures")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """The command line: exit 0 done, 2 bad input (one line, nothing written), 130 / 143 interrupted (the
    finished runs are kept in DIR/runs; re-run the same command to resume)."""
    args = build_parser().parse_args(argv)
    state: dict[str, Any] = {}
    return run_command(PROG, lambda: _body(args, state), kept=lambda: state.get("kept", lambda: "nothing written")())
