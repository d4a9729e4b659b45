"""``run_scenario.py`` for open scenarios (a scenario file with a ``[sumo]`` table).

    python run_scenario.py SCENARIO ... [--out DIR] [--set KEY=VALUE ...] [--fcd] [--emissions] [--gui]

Every scenario is loaded and validated before SUMO starts; each run goes to ``DIR/<name>/`` (replaced
atomically) with ``trajectories.csv``, ``summary.json``, and every file SUMO writes (``fcd.xml`` with
``--fcd``, ``emissions.xml`` with ``--emissions``, the configuration's own outputs). ``--gui`` runs the same
loop in sumo-gui through TraCI (slower per call than libsumo; refused at once without a display).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Sequence

from sumo_vring.cli_common import EXIT_OK, EXIT_RUN_FAILED, OneLineParser, run_command
from sumo_vring.errors import ScenarioError
from sumo_vring.outputs import OutputRoot, check_out, run_folder

PROG = "run_scenario.py"


def parser() -> argparse.ArgumentParser:
    """run_scenario.py's flags (sumo_vring.cli, which dispatches here) plus ``--emissions``."""
    p = OneLineParser(prog=PROG, description="Co-simulate in a user's SUMO scenario (open mode).")
    p.add_argument("scenarios", nargs="*", metavar="SCENARIO", help="open preset name or TOML file with [sumo]")
    p.add_argument("--out", type=Path, default=Path("out"), metavar="DIR", help="output folder (default: out)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--fcd", action="store_true", help="SUMO's FCD output (fcd.xml in the run folder)")
    p.add_argument("--gui", action="store_true", help="run sumo-gui (through TraCI) instead of headless sumo")
    p.add_argument("--engine", default="sumo", help="open scenarios: sumo only")
    p.add_argument("--no-plots", action="store_true", help="(open runs write no figures yet)")
    p.add_argument("--emissions", action="store_true",
                   help="SUMO's emission output (emissions.xml) with the classes the vTypes declare")
    return p


def open_given(argv: Sequence[str] | None) -> bool:
    """Whether the command line names an open scenario (then :func:`main` runs it)."""
    from sumo_vring.open.scenario import peek_is_open
    try:
        args, _ = parser().parse_known_args(argv)
    except SystemExit:
        return False
    return any(peek_is_open(name) for name in args.scenarios)


def run_one(sc, root: OutputRoot, *, fcd: bool, emissions: bool, gui: bool = False) -> str:
    from sumo_vring.open import export
    from sumo_vring.open.command import gui_api, sumo_command
    from sumo_vring.open.loop import OpenLoop

    with run_folder(root, sc.name) as folder:
        loop = OpenLoop(sc, api=gui_api() if gui else None)
        res = loop.run(sumo_command(sc, folder, fcd=fcd, emissions=emissions, gui=gui))
        export.write_trajectories(res, folder / "trajectories.csv")
        energy = None
        if emissions:
            energy = export.emission_energy(folder / "emissions.xml",
                                            {vt: st.mass for vt, st in res.types.items()}, sc.step)
        export.write_summary(res, folder / "summary.json", energy)
    note = "" if res.status == "ok" else f"  ** {res.status.upper()} at t = {res.steps_run * sc.step:.2f} s **"
    print(f"{sc.name}: {res.status}, {res.steps_run} steps in {res.wall_time:.2f} s -> {root.path / sc.name}{note}",
          flush=True)
    return res.status


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    done: list[str] = []

    def body() -> int:
        from sumo_vring.open.scenario import load_open, peek_is_open
        closed = [n for n in args.scenarios if not peek_is_open(n)]
        if closed:
            raise ScenarioError(f"scenario {closed[0]!r} is a closed scenario: run open scenarios ([sumo] table) "
                                f"and closed ones in separate commands")
        if args.engine != "sumo":
            raise ScenarioError(f"--engine {args.engine}: open scenarios run in SUMO only (--engine sumo)")
        if args.gui and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise ScenarioError("--gui: no display (DISPLAY is not set): run headless without --gui, or under "
                                "xvfb-run")
        scenarios = [load_open(name, args.overrides) for name in args.scenarios]
        names = [sc.name for sc in scenarios]
        if len(set(names)) != len(names):
            raise ScenarioError(f"scenario {next(n for n in names if names.count(n) > 1)!r} given twice")
        check_out(args.out, folders=names)
        failed = False
        with OutputRoot(args.out) as root:
            for sc in scenarios:
                failed |= run_one(sc, root, fcd=args.fcd, emissions=args.emissions, gui=args.gui) != "ok"
                done.append(sc.name)
        print(f"output in {Path(args.out).resolve()}")
        return EXIT_RUN_FAILED if failed else EXIT_OK

    def kept() -> str:
        return f"{len(done)} finished run(s) kept in {args.out}: {', '.join(done)}" if done else "nothing written"

    return run_command(PROG, body, kept=kept)
