"""Shared by the open-mode tests: a single-lane open scenario that inserts a closed scenario's vehicles through a
route file (same positions, speeds and lengths as the closed mode inserts them), and the equivalence check."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from controllers import registry
from sumo_vring.engines.prepare import prepare_run
from sumo_vring.engines.roads import locate
from sumo_vring.scenario import load_scenario


def _toml_value(x) -> str:
    if isinstance(x, str):
        return f'"{x}"'
    if isinstance(x, (tuple, list)):
        return "[" + ", ".join(_toml_value(y) for y in x) + "]"
    return repr(float(x)) if isinstance(x, float) else repr(x)


def _law_entries(law) -> list[str]:
    """The TOML keys of a law object: its fields and range-policy keys that differ from the defaults."""
    info = registry.info(law)
    default = info.cls(policy=info.default_policy())
    lines = [f'law = "{info.name}"']
    for f in dataclasses.fields(law):
        if f.name == "policy":
            continue
        if getattr(law, f.name) != getattr(default, f.name):
            lines.append(f"{f.name} = {_toml_value(getattr(law, f.name))}")
    for f in dataclasses.fields(law.policy):
        if getattr(law.policy, f.name) != getattr(default.policy, f.name):
            lines.append(f"{f.name} = {_toml_value(getattr(law.policy, f.name))}")
    return lines


def closed_as_open(preset, folder: Path, duration: float, overrides=()) -> tuple[Path, object]:
    """A single-lane open scenario inserting the closed scenario's vehicles by a route file, for any law: one
    ``[[types]]`` entry (by ids) per distinct (role, law, connected positions), connected vehicles by their position behind. SUMO's collision check
    counts only overlaps (``collision.mingap-factor`` 0), as the closed mode's h <= 0 does. ``overrides``:
    the closed scenario's ``--set`` items."""
    sc = load_scenario(preset, [f"duration={duration}", *overrides])
    run = prepare_run(sc)
    edges = list(run.road.geometry.edges)
    lines = ["<routes>", '  <vType id="car" length="5" minGap="2.5" maxSpeed="100" accel="3" decel="7" '
             'emergencyDecel="9" sigma="0" speedDev="0"/>', f'  <route id="r" edges="{" ".join(edges)}"/>']
    groups: dict[tuple, list[str]] = {}
    for n, (veh, s, v) in enumerate(zip(sc.vehicles, run.s0, run.v0)):
        assert veh.body.length == 5.0
        e, pos = locate(run.road, s + veh.body.length + run.insert_shift, veh.id)
        assert e == 0
        lines.append(f'  <vehicle id="{veh.id}" type="car" route="r" depart="0" departLane="0" '
                     f'departPos="{float(pos)!r}" departSpeed="{float(v)!r}"/>')
        behind = tuple(sc.ids.index(c) - n for c in veh.connected)
        groups.setdefault((veh.role, veh.law, behind, veh.body.a_min, veh.body.a_max, veh.history), []).append(veh.id)
    lines.append("</routes>")
    (folder / "chain.rou.xml").write_text("\n".join(lines) + "\n")
    (folder / "chain.sumocfg").write_text(
        "<configuration>\n  <input>\n"
        f'    <net-file value="{run.road.net_file}"/>\n    <route-files value="chain.rou.xml"/>\n'
        "  </input>\n  <processing>\n"
        '    <step-method.ballistic value="true"/>\n'
        '    <insertion-checks value="none"/>\n    <time-to-teleport value="-1"/>\n'
        '    <collision.action value="warn"/>\n    <collision.mingap-factor value="0"/>\n'
        "  </processing>\n</configuration>\n")
    # the open run takes exactly duration / step SUMO steps and records the state before each: one step more
    # records the closed run's states at t = 0 .. duration
    toml = [f'name = "{sc.name}-open"', f"duration = {duration + sc.step!r}", f"step = {sc.step}", "[sumo]",
            'config = "chain.sumocfg"', "[lead]", f"accel = {[list(p) for p in sc.lead.accel]}"]
    for (role, law, behind, a_min, a_max, history), ids in groups.items():
        toml += ["[[types]]", f"ids = {_toml_value(ids)}", f'role = "{role}"']
        if role == "lead":
            continue
        toml += _law_entries(law) + [f"a_min = {a_min!r}", f"a_max = {a_max!r}", f'history = "{history}"']
        if behind:
            toml.append(f"connected = {{ behind = {behind[0] if len(behind) == 1 else list(behind)} }}")
    path = folder / f"{sc.name}-open.toml"
    path.write_text("\n".join(toml) + "\n")
    return path, run


def assert_same_as_closed(res, run, closed) -> None:
    assert res.status == closed.status == "ok", res.collisions
    r = res.rows
    K = closed.time.size
    for j, vid in enumerate(run.scenario.ids):
        m = r["id"] == vid
        assert m.sum() == K
        np.testing.assert_allclose(r["position"][m] - run.insert_shift, closed.position[:, j], rtol=0, atol=1e-6)
        np.testing.assert_allclose(r["speed"][m], closed.speed[:, j], rtol=0, atol=1e-9)
        np.testing.assert_allclose(r["accel_cmd"][m][1:], closed.accel_cmd[1:, j], rtol=0, atol=1e-9)
