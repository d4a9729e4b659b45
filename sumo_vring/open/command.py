"""The SUMO command line of an open run, and the API a sumo-gui run steps through."""

from __future__ import annotations

from pathlib import Path

from sumo_vring.open.scenario import OpenScenario


def sumo_command(sc: OpenScenario, folder: Path | None, *, fcd: bool = False, emissions: bool = False,
                 extra: tuple[str, ...] = (), gui: bool = False) -> list[str]:
    """The SUMO command line: the user's configuration, our step and the ballistic update, every output file
    (the configuration's own too) redirected into ``folder``. ``gui``: sumo-gui, started at once and closed at
    the end (run it through TraCI: :func:`gui_api`)."""
    from sumo_vring.engines.sumo import sumo_binary
    from sumo_vring.open.files import additional_copies, redirected_outputs

    f = sc.sumo
    cmd = [sumo_binary(gui)]
    if gui:
        cmd += ["--start", "--quit-on-end"]
    cmd += ["-c", f.config] if f.config else ["-n", f.net, "-r", ",".join(f.routes)]
    adds = additional_copies(f.additional, folder)
    if adds:
        cmd += ["-a", ",".join(adds)]
    cmd += ["--step-length", repr(sc.step), "--step-method.ballistic", "true", "--no-step-log", "true",
            "--no-warnings", "true"]
    if f.config:
        cmd += redirected_outputs(f.config, folder)
    if folder is not None and fcd:
        cmd += ["--fcd-output", str(folder / "fcd.xml"), "--device.fcd.period", repr(sc.step)]
    if folder is not None and emissions:
        cmd += ["--emission-output", str(folder / "emissions.xml"), "--device.emissions.probability", "1"]
    return cmd + list(f.args) + list(extra)


def gui_api():
    """The API a ``gui`` run steps through: TraCI (libsumo runs SUMO in-process and cannot show sumo-gui), as
    the closed mode's ``--gui`` does."""
    import traci
    return traci
