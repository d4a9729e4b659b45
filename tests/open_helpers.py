"""Shared by the open-mode tests: write a single-lane open scenario that inserts a closed preset's vehicles
through a route file (same positions, speeds and lengths as the closed mode inserts them)."""

from __future__ import annotations

from pathlib import Path

from sumo_vring.prepare import prepare_run
from sumo_vring.scenario import load_scenario
from sumo_vring.roads import locate

#: our roles -> the vType written for them
VTYPE = {"lead": "leadT", "CAV": "cavT", "HV": "hvT", "CHV": "chvT"}


def write_closed_as_open(preset: str, folder: Path, overrides=(), *, duration: float = 60.0) -> tuple[Path, object]:
    """An open scenario (TOML + sumocfg + routes) reproducing ``preset``; returns (toml path, prepared run)."""
    sc = load_scenario(preset, list(overrides))
    run = prepare_run(sc)
    edges = list(run.road.geometry.edges)
    lines = ["<routes>"]
    for role, vt in VTYPE.items():
        lines.append(f'  <vType id="{vt}" length="5" minGap="2.5" maxSpeed="100" accel="3" decel="7" '
                     f'emergencyDecel="9" sigma="0" speedDev="0"/>')
    lines.append(f'  <route id="r" edges="{" ".join(edges)}"/>')
    for veh, s, v in zip(sc.vehicles, run.s0, run.v0):
        front = s + veh.body.length + run.insert_shift
        e, pos = locate(run.road, front, veh.id)
        assert e == 0
        lines.append(f'  <vehicle id="{veh.id}" type="{VTYPE[veh.role]}" route="r" depart="0" departLane="0" '
                     f'departPos="{float(pos)!r}" departSpeed="{float(v)!r}"/>')
    lines.append("</routes>")
    (folder / "chain.rou.xml").write_text("\n".join(lines) + "\n")
    (folder / "chain.sumocfg").write_text(
        "<configuration>\n  <input>\n"
        f'    <net-file value="{run.road.net_file}"/>\n    <route-files value="chain.rou.xml"/>\n'
        "  </input>\n  <processing>\n"
        '    <insertion-checks value="none"/>\n    <time-to-teleport value="-1"/>\n'
        '    <collision.action value="warn"/>\n  </processing>\n</configuration>\n')
    cav = next(v for v in sc.vehicles if v.role == "CAV")
    hv = next(v for v in sc.vehicles if v.role == "HV")
    toml = f'''name = "{preset}-open"
duration = {duration}
step = {sc.step}
[sumo]
config = "chain.sumocfg"
[lead]
accel = {[list(p) for p in sc.lead.accel]}
[[types]]
vtype = "leadT"
role = "lead"
[[types]]
vtype = "cavT"
role = "CAV"
law = "atc"
beta_b = {cav.law.beta_b}
connected = {{ behind = {sc.ids.index(cav.connected[0]) - sc.ids.index(cav.id)} }}
[[types]]
vtype = "hvT"
role = "HV"
law = "ovm"
[[types]]
vtype = "chvT"
role = "CHV"
law = "ovm"
'''
    path = folder / f"{preset}-open.toml"
    path.write_text(toml)
    assert hv.law is not None
    return path, run
