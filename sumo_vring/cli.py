"""``run_scenario.py``: run scenarios in SUMO and write trajectories, a summary and figures.

    python run_scenario.py [SCENARIO ...] [--out DIR] [--set KEY=VALUE ...] [--fcd] [--gui]
                           [--engine sumo|batch] [--no-plots]

SCENARIO is a preset name or a TOML path; without one, ``fig5-acc`` and ``fig5-atc`` run. Every scenario
is validated before anything runs: bad input prints one line and exits 2 with nothing written. Each run
goes to ``DIR/<scenario>/`` (replaced atomically). Exit status: 0 all runs ok, 1 some run ended in a
collision or went unstable (the others still ran), 2 bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

from sumo_vring.scenario import Scenario, ScenarioError, load_scenario, preset_names

DEFAULT_SCENARIOS = ("fig5-acc", "fig5-atc")
EXIT_OK, EXIT_RUN_FAILED, EXIT_BAD_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog="run_scenario.py", description="Co-simulate CAV traffic control in SUMO.",
                epilog=f"presets: {', '.join(preset_names())}")
    p.add_argument("scenarios", nargs="*", metavar="SCENARIO",
                   help=f"preset name or TOML file (default: {' '.join(DEFAULT_SCENARIOS)})")
    p.add_argument("--out", type=Path, default=Path("out"), metavar="DIR", help="output folder (default: out)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario parameter, e.g. cav.beta_b=0.1, duration=30, human.tau=0.9")
    p.add_argument("--fcd", action="store_true", help="also write SUMO's own FCD output (fcd.xml)")
    p.add_argument("--gui", action="store_true", help="run sumo-gui (through TraCI) instead of headless sumo")
    p.add_argument("--engine", choices=("sumo", "batch"), default="sumo",
                   help="sumo (default) or the numpy array engine")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    return p


def run_one(scenario: Scenario, out: Path, *, engine: str, fcd: bool, gui: bool, plots: bool) -> str:
    """Run one scenario into out/<name>/ and return its status."""
    from sumo_vring import export
    from sumo_vring.loop import simulate

    final = out / scenario.name
    with export.output_folder(final) as folder:
        fcd_file = folder / "fcd.xml" if fcd and engine == "sumo" else None
        result = simulate(scenario, engine, gui=gui, fcd_file=fcd_file)
        export.write_trajectories(result, folder / "trajectories.csv")
        export.write_summary(result, folder / "summary.json")
        if plots:
            from sumo_vring.plots import save_run_figures
            save_run_figures(result, folder)
    note = "" if result.status == "ok" else f"  ** {result.status.upper()} at t = {result.time[-1]:.2f} s **"
    print(f"{scenario.name}: {result.status}, {result.time.size - 1} steps in {result.wall_time:.2f} s -> {final}{note}")
    return result.status


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    names = args.scenarios or list(DEFAULT_SCENARIOS)
    try:
        scenarios = [load_scenario(name, args.overrides) for name in names]
    except ScenarioError as exc:
        print(f"run_scenario.py: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    seen = set()
    for sc in scenarios:
        if sc.name in seen:
            print(f"run_scenario.py: error: scenario {sc.name!r} given twice", file=sys.stderr)
            return EXIT_BAD_INPUT
        seen.add(sc.name)
    failed = False
    for sc in scenarios:
        try:
            status = run_one(sc, args.out, engine=args.engine, fcd=args.fcd, gui=args.gui, plots=not args.no_plots)
        except ScenarioError as exc:  # found only once the road is known (e.g. too short)
            print(f"run_scenario.py: error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        failed |= status != "ok"
    print(f"output in {args.out.resolve()}")
    return EXIT_RUN_FAILED if failed else EXIT_OK
