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
from typing import Any, Sequence

from sumo_vring.core.cli_common import EXIT_OK, EXIT_RUN_FAILED, OneLineParser, run_command
from sumo_vring.core.errors import ScenarioError
from sumo_vring.core.outputs import OutputRoot, check_out, folder_arg, run_folder

PROG = "run_scenario.py"
#: one scenario as the front door read it: (raw, base, kind)
Reading = tuple[dict[str, Any], Path | None, str]


def parser() -> argparse.ArgumentParser:
    """run_scenario.py's flags (sumo_vring.cli, which dispatches here) plus ``--emissions``."""
    p = OneLineParser(prog=PROG, description="Co-simulate in a user's SUMO scenario (open mode).")
    p.add_argument("scenarios", nargs="*", metavar="SCENARIO", help="open preset name or TOML file with [sumo]")
    p.add_argument("--out", type=folder_arg, default=Path("out"), metavar="DIR", help="output folder (default: out)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--fcd", action="store_true", help="SUMO's FCD output (fcd.xml in the run folder)")
    p.add_argument("--gui", action="store_true", help="run sumo-gui (through TraCI) instead of headless sumo")
    p.add_argument("--engine", default="sumo", help="open scenarios: sumo only")
    p.add_argument("--no-plots", action="store_true", help="(open runs write no figures yet)")
    p.add_argument("--emissions", action="store_true",
                   help="SUMO's emission output (emissions.xml) with the classes the vTypes declare")
    return p


def read_all(names: Sequence[str]) -> list[Reading] | ScenarioError:
    """Every scenario read once by the front door (:func:`sumo_vring.scenario.reader.read_scenario`), or the
    first error (raised later, inside the command's one-line error handling)."""
    from sumo_vring.scenario.reader import read_scenario
    try:
        return [read_scenario(name) for name in names]
    except ScenarioError as exc:
        return exc


def run_one(sc, root: OutputRoot, *, fcd: bool, emissions: bool, gui: bool = False) -> str:
    """Run one open scenario into ``root/<name>/``: a first line saying what the scenario changes in the user's
    configuration (when it changes anything), SUMO's messages in the run folder's log, one line when SUMO
    reported collisions, emergency stops or brakings, and the closing line."""
    from sumo_vring.open import export
    from sumo_vring.open.command import gui_api, sumo_command
    from sumo_vring.open.loop import OpenLoop
    from sumo_vring.open.records import safety_line, safety_records

    if sc.changes:
        print(f"{sc.name}: {'; '.join(sc.changes)}", flush=True)
    with run_folder(root, sc.name) as folder:
        folder = folder.absolute()   # SUMO runs in it (OpenLoop.run's cwd): every path given to SUMO absolute
        loop = OpenLoop(sc, api=gui_api() if gui else None)
        cmd = sumo_command(sc, folder, fcd=fcd, emissions=emissions, gui=gui)
        res = loop.run(cmd, cwd=folder)   # SUMO's messages: in the run folder's sumo.log
        res.safety = safety_records(folder, cmd, res.vehicle_types)
        res.sumo_args = relative_to(cmd[1:], folder)
        export.write_trajectories(res, folder / "trajectories.csv")
        energy = None
        if emissions:
            energy = export.emission_energy(folder / "emissions.xml",
                                            {vt: st.mass for vt, st in res.types.items()}, sc.step)
        export.write_summary(res, folder / "summary.json", energy)
    line = safety_line(sc.name, res.safety)
    if line:
        print(line, flush=True)
    note = "" if res.status == "ok" else f"  ** {res.status.upper()} at t = {sc.begin + res.steps_run * sc.step:.2f} s **"
    print(f"{sc.name}: {res.status}, {res.steps_run} steps in {res.wall_time:.2f} s -> {root.path / sc.name}{note}",
          flush=True)
    return res.status


def relative_to(args: Sequence[str], folder: Path) -> list[str]:
    """``args`` with the (temporary) run folder's paths made relative to it, so that the summary names the
    files of the final folder and two identical runs record identical arguments."""
    prefix = str(folder) + os.sep
    return [a.replace(prefix, "") for a in args]


def main(argv: Sequence[str] | None = None, read: Sequence[Reading] | ScenarioError | None = None) -> int:
    """Run open scenarios; ``read``: the scenarios already read by the front door (:func:`read_all`), else
    they are read here."""
    args = parser().parse_args(argv)
    done: list[str] = []

    def body() -> int:
        from sumo_vring.scenario.open import open_from_raw
        readings = read_all(args.scenarios) if read is None else read
        if isinstance(readings, ScenarioError):
            raise readings
        closed = [n for n, (_, _, kind) in zip(args.scenarios, readings) if kind != "open"]
        if closed:
            raise ScenarioError(f"scenario {closed[0]!r} is a closed scenario: run open scenarios ([sumo] table) "
                                f"and closed ones in separate commands")
        if args.engine != "sumo":
            raise ScenarioError(f"--engine {args.engine}: open scenarios run in SUMO only (--engine sumo)")
        if args.gui:
            from sumo_vring.core.display import check_display
            check_display()
        scenarios = [open_from_raw(raw, base, args.overrides) for raw, base, _ in readings]
        names = [sc.name for sc in scenarios]
        if len(set(names)) != len(names):
            raise ScenarioError(f"scenario {next(n for n in names if names.count(n) > 1)!r} given twice")
        if args.emissions:
            from sumo_vring.open.command import user_outputs
            own = next((sc for sc in scenarios if "emission-output" in user_outputs(sc)), None)
            if own is not None:
                raise ScenarioError(f"--emissions: the SUMO configuration of scenario {own.name!r} already writes "
                                    f"emission-output (into the run folder, under its own name): drop --emissions "
                                    f"or that option")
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
