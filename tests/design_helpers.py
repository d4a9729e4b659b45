"""Shared by the design tests: a table written by ``python -m sumo_vring.design`` checked in SUMO."""

from __future__ import annotations

import shlex
from pathlib import Path

from sumo_vring.open.command import sumo_command
from sumo_vring.open.loop import OpenLoop
from sumo_vring.scenario.open import load_open

ROOT = Path(__file__).resolve().parents[1]


def check_pasted_and_flagged(stdout: str, table: Path, tmp_path: Path, name: str, duration: float, pick: str,
                             gain: float) -> None:
    """The table pasted into the shipped highway at 10 % CAVs and given as the printed ``--set`` flags: the same
    law and connected vehicles, its last term's pick ``pick`` with the gain ``gain``; the pasted scenario runs
    ``duration`` s in libsumo with no collision, the connected terms live some of the time."""
    preset = (ROOT / "sumo_vring/open/presets/highway-onramp.toml").read_text()
    head, _, _ = preset.partition("[[types]]\nvtype = \"cav\"")
    head = head.replace("../../../networks", str(ROOT / "networks"))
    scenario = tmp_path / f"{name}.toml"
    scenario.write_text(head + table.read_text() + "\n[roles]\nseed = 1\ncav = 0.1\n")
    sc = load_open(str(scenario), [f"duration={duration:g}"])
    cav = sc.cav_type()
    assert cav.connected.picks[-1] == pick and cav.law.gains_behind[-1] == gain
    line = next(l for l in stdout.splitlines() if l.startswith("# or: "))
    words = shlex.split(line[len("# or: "):])
    sets = [w for k, w in enumerate(words) if k % 2 and words[k - 1] == "--set"]
    flagged = load_open("highway-onramp-10", sets).cav_type()
    assert flagged.law == cav.law and flagged.connected.picks == cav.connected.picks
    assert flagged.connected.positions == cav.connected.positions
    res = OpenLoop(sc, record=False).run(sumo_command(sc, tmp_path))
    assert res.status == "ok" and res.collisions == []
    share = res.connected_live_share()
    assert share is not None and 0.0 < share <= 1.0       # the terms were held some of the time
