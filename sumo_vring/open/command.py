"""The SUMO command line of an open run, and the API a sumo-gui run steps through."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from sumo_vring.scenario.open import OpenScenario

#: the files of SUMO's own records that every run with a folder writes (unless the user names them)
LOG_FILE = "sumo.log"                #: every SUMO message, warning and error (--log)
STATISTICS_FILE = "statistics.xml"   #: --statistic-output: totals, collisions, emergency stops and brakings
COLLISIONS_FILE = "collisions.xml"   #: --collision-output: every collision with both vehicles' types


def sumo_command(sc: OpenScenario, folder: Path | None, *, fcd: bool = False, emissions: bool = False,
                 extra: tuple[str, ...] = (), gui: bool = False) -> list[str]:
    """The SUMO command line: the user's configuration as it is, the scenario's step and end when they differ
    from it (``sc.changes`` says so), every output file (the configuration's and ``[sumo] args``'s) redirected
    into ``folder``, SUMO's log, statistics and collision records there (docs/open-world.md). The integration
    method stays the configuration's. ``gui``: sumo-gui, started at once and closed at the end (run it through
    TraCI: :func:`gui_api`). Without a folder every output goes to the null device and warnings are off."""
    from sumo_vring.core.sumo_home import sumo_binary
    from sumo_vring.open.files import input_args, redirected_outputs
    from sumo_vring.scenario.sumo_options import given, redirected_args

    f = sc.sumo
    user = given(f.args) | set(extra_names(extra))
    cmd = [sumo_binary(gui)]
    if gui:
        cmd += ["--start", "--quit-on-end"]
    cmd += input_args(f, folder)
    own_step = f.step_length
    if own_step is None or sc.step != own_step:
        cmd += ["--step-length", repr(sc.step)]
    end = sc.begin + sc.duration
    if f.end is None or end != f.end:
        cmd += ["--end", repr(end)]
    ours: list[tuple[str, str]] = [("no-step-log", "true")]
    if folder is None:
        ours += [("no-warnings", "true")]
    else:
        ours += [("log", str(folder / LOG_FILE)), ("statistic-output", str(folder / STATISTICS_FILE)),
                 ("collision-output", str(folder / COLLISIONS_FILE))]
        if fcd:
            ours += [("fcd-output", str(folder / "fcd.xml")), ("device.fcd.period", repr(sc.step))]
        if emissions:
            ours += [("emission-output", str(folder / "emissions.xml")), ("device.emissions.probability", "1")]
    taken = set(user)
    if f.config:
        configured = redirected_outputs(f.config, folder)
        for name, value in zip(configured[::2], configured[1::2]):
            if name[2:] not in taken:
                cmd += [name, value]
                taken.add(name[2:])
    if {"log", "message-log", "error-log"} & taken:   # the user's logs replace ours
        ours = [(n, v) for n, v in ours if n != "log"]
    for name, value in ours:
        if name not in taken:
            cmd += [f"--{name}", value]
    return cmd + redirected_args(f.args, folder) + list(extra)


def user_outputs(sc: OpenScenario) -> set[str]:
    """The output options (long names) the scenario's configuration and ``[sumo] args`` set."""
    from sumo_vring.open.files import redirected_outputs
    from sumo_vring.scenario.sumo_options import parse_args, writes_file
    names = set(extra_names(redirected_outputs(sc.sumo.config, None))) if sc.sumo.config else set()
    return names | {opt.name for opt, _ in parse_args(sc.sumo.args) if writes_file(opt)}


def extra_names(extra: Sequence[str]) -> list[str]:
    """The long names of the options in command-line items (``--name value``, ``--name=value``): a
    benchmark's or study's own options, or a whole SUMO command line."""
    return [x.lstrip("-").split("=", 1)[0] for x in extra if x.startswith("--")]


def gui_api():
    """The API a ``gui`` run steps through: TraCI (libsumo runs SUMO in-process and cannot show sumo-gui), as
    the closed mode's ``--gui`` does."""
    import traci
    return traci
