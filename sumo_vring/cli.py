"""``run_scenario.py``: run scenarios in SUMO and write trajectories, a summary and figures.

    python run_scenario.py [SCENARIO ...] [--out DIR] [--set KEY=VALUE ...] [--fcd] [--gui]
                           [--engine sumo|array] [--record-every K] [--format csv|parquet] [--no-plots]

SCENARIO is a preset name or a TOML path; without one, ``fig5-acc`` and ``fig5-atc`` run. Every scenario
is validated before anything runs: bad input prints one line and exits 2 with nothing written. Each run
goes to ``DIR/<scenario>/`` (replaced atomically). Exit status: 0 all runs ok, 1 some run ended in a
collision or went unstable (the others still ran), 2 bad input. Trajectories are streamed to disk while a
run goes on (``--record-every K`` keeps every K-th step and the last; summaries count every step).
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path
from typing import Sequence

from sumo_vring import engines
from sumo_vring.core.cli_common import EXIT_OK, EXIT_RUN_FAILED, OneLineParser, run_command
from sumo_vring.core.errors import ScenarioError
from sumo_vring.core.outputs import OutputRoot, check_out, check_space, folder_arg, run_folder
from sumo_vring.engines.prepare import PreparedRun, prepare_run
from sumo_vring.engines.recorder import held_rows
from sumo_vring.engines.roads import cache_dir
from sumo_vring.scenario import preset_names
from sumo_vring.scenario.reader import closed_from_raw

DEFAULT_SCENARIOS = ("fig5-acc", "fig5-atc")
#: disk bytes of one trajectory row (one vehicle, one step), measured with margin: fig5-acc's csv has 105
BYTES_PER_ROW = {"csv": 120, "parquet": 60}
PROG = "run_scenario.py"
#: the largest --record-every
RECORD_EVERY_MAX = 1_000_000


def record_every(text: str) -> int:
    """``--record-every K``: an integer in [1, RECORD_EVERY_MAX]."""
    try:
        value = int(text, 10)
    except (TypeError, ValueError):
        value = None
    if value is None or not 1 <= value <= RECORD_EVERY_MAX:
        raise argparse.ArgumentTypeError(f"{text!r}: must be an integer in [1, {RECORD_EVERY_MAX}] (keep every "
                                         f"K-th step)")
    return value


def parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog=PROG, description="Co-simulate CAV traffic control in SUMO.",
                      epilog=f"presets: {', '.join(preset_names())}")
    p.add_argument("scenarios", nargs="*", metavar="SCENARIO",
                   help=f"preset name or TOML file (default: {' '.join(DEFAULT_SCENARIOS)})")
    p.add_argument("--out", type=folder_arg, default=Path("out"), metavar="DIR", help="output folder (default: out)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario parameter, e.g. cav.beta_b=0.1, duration=30, human.tau=0.9")
    p.add_argument("--fcd", action="store_true", help="also write SUMO's own FCD output (fcd.xml; SUMO engine)")
    p.add_argument("--gui", action="store_true", help="run sumo-gui (through TraCI) instead of headless sumo")
    p.add_argument("--engine", choices=engines.ENGINES, default="sumo",
                   help="sumo (default) or array, the numpy engine")
    p.add_argument("--record-every", type=record_every, default=1, metavar="K",
                   help="keep every K-th step (and the last) in the trajectories; summaries use every step "
                        f"(1 to {RECORD_EVERY_MAX}, default 1)")
    p.add_argument("--format", choices=export_formats(), default="csv",
                   help="trajectories.csv (default) or trajectories.parquet (needs pyarrow: the [parquet] extra)")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    return p


def export_formats() -> tuple[str, ...]:
    from sumo_vring.io.export import FORMATS
    return FORMATS


def check_flags(args: argparse.Namespace) -> None:
    """Flag combinations that would silently do nothing, or hang, are refused up front."""
    if args.fcd and args.engine != "sumo":
        raise ScenarioError(f"--fcd: SUMO's FCD output needs --engine sumo (got --engine {args.engine})")
    if args.gui and args.engine != "sumo":
        raise ScenarioError(f"--gui: sumo-gui needs --engine sumo (got --engine {args.engine})")
    if args.gui:
        from sumo_vring.core.display import check_display
        check_display()
    if args.format == "parquet":
        from sumo_vring.io.export import has_parquet
        if not has_parquet():
            raise ScenarioError("--format parquet: needs pyarrow, which is not installed: pip install "
                                "'sumo-vring[parquet]' (or use --format csv)")


def run_one(run: PreparedRun, root: OutputRoot, *, engine: str, fcd: bool, gui: bool, plots: bool,
            every: int = 1, fmt: str = "csv") -> str:
    """Run one prepared scenario into OUT/<name>/ and return its status; the trajectories are streamed to
    ``trajectories.<fmt>`` while it runs (every ``every``-th step and the last)."""
    from sumo_vring.io import export
    from sumo_vring.io.figure_worker import FigureWorker, spare_core
    from sumo_vring.engines.single import simulate

    scenario = run.scenario
    # the figures' process imports matplotlib on a spare core while the run goes on (io/figure_worker.py)
    figures = FigureWorker.start() if plots and spare_core() else None
    try:
        with run_folder(root, scenario.name) as folder:
            fcd_file = folder / "fcd.xml" if fcd and engine == "sumo" else None
            writer = export.trajectory_writer(folder, scenario, fmt)
            try:
                result = simulate(scenario, engine, gui=gui, fcd_file=fcd_file, prepared=run, record_every=every,
                                  sink=writer)
                writer.close()
            except BaseException:
                writer.abort()
                raise
            if Path(run.road.net_file).parent == cache_dir():   # a generated network: keep it with the run
                shutil.copyfile(run.road.net_file, folder / "network.net.xml")
                result.net_file = "network.net.xml"
            export.write_summary(result, folder / "summary.json")
            if plots and (figures is None or not figures.draw(result, folder)):   # no worker, or it failed
                from sumo_vring.io.plots import save_run_figures
                save_run_figures(result, folder)
    finally:
        if figures is not None:
            figures.close()
    note = "" if result.status == "ok" else f"  ** {result.status.upper()} at t = {result.time[-1]:.2f} s **"
    steps = result.time.size - 1 if result.summary is None else result.summary.steps_run   # streamed: all steps
    print(f"{scenario.name}: {result.status}, {steps} steps in {result.wall_time:.2f} s -> "
          f"{root.path / scenario.name}{note}", flush=True)
    return result.status


def scenario_names(argv: Sequence[str] | None) -> list[str]:
    """The SCENARIO arguments of a command line, without reading anything (flags are checked later)."""
    p = _QuietParser(add_help=False)
    p.add_argument("scenarios", nargs="*")
    for flag in ("--out", "--set", "--engine", "--record-every", "--format"):
        p.add_argument(flag, action="append")
    try:
        args, _ = p.parse_known_args(argv)
    except (SystemExit, ValueError):   # a bad command line: the real parser reports it, once
        return []
    return list(args.scenarios)


class _QuietParser(argparse.ArgumentParser):
    """A parser that raises instead of printing: :func:`scenario_names` only peeks."""

    def error(self, message: str):
        raise ValueError(message)


def main(argv: Sequence[str] | None = None) -> int:
    from sumo_vring.open import cli as open_cli   # a scenario with a [sumo] table: open mode (docs/open-world.md)
    given = scenario_names(argv)
    read = open_cli.read_all(given or list(DEFAULT_SCENARIOS))   # each file read once, here
    if not isinstance(read, ScenarioError) and any(kind == "open" for _, _, kind in read):
        return open_cli.main(argv, read)
    args = parser().parse_args(argv)
    done: list[str] = []

    def body() -> int:
        check_flags(args)
        if isinstance(read, ScenarioError):
            raise read
        scenarios = [closed_from_raw(raw, base, args.overrides) for raw, base, _ in read]
        seen: set[str] = set()
        for sc in scenarios:
            if sc.name in seen:
                raise ScenarioError(f"scenario {sc.name!r} given twice")
            seen.add(sc.name)
        check_out(args.out, folders=[sc.name for sc in scenarios])
        # every check before the first run starts; the runs stream their trajectories, so memory holds a chunk
        runs = [prepare_run(sc, held_rows=held_rows(sc.n_steps + 1, len(sc.vehicles), args.record_every,
                                                    streamed=True)) for sc in scenarios]
        rows = sum((sc.n_steps // args.record_every + 2) * len(sc.vehicles) for sc in scenarios)
        check_space(args.out, rows * BYTES_PER_ROW[args.format], "the trajectories",
                    "keep fewer steps with --record-every K, or shorten the run")
        failed = False
        with OutputRoot(args.out) as root:
            for run in runs:
                status = run_one(run, root, engine=args.engine, fcd=args.fcd, gui=args.gui,
                                 plots=not args.no_plots, every=args.record_every, fmt=args.format)
                done.append(run.scenario.name)
                failed |= status != "ok"
        print(f"output in {args.out.resolve()}")
        return EXIT_RUN_FAILED if failed else EXIT_OK

    def kept() -> str:
        return (f"{len(done)} finished run(s) kept in {args.out}: {', '.join(done)}" if done
                else "nothing written")

    return run_command(PROG, body, kept=kept)
