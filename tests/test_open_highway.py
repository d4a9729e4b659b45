"""The shipped highway with real SUMO (issue 11, section 4): a 15-minute mixed run of ``highway-onramp-10``
(10 % ATC CAVs, OVM humans, ``safety = "sumo"``) has no collision and no teleport, and with 0 % CAVs the demand
makes stop-and-go waves upstream of the merge that travel upstream (measured by ``tools/highway_waves.py``)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import highway_waves  # noqa: E402

from sumo_vring.open.command import sumo_command  # noqa: E402
from sumo_vring.open.loop import OpenLoop  # noqa: E402
from sumo_vring.scenario.open import load_open  # noqa: E402

PRESETS = ROOT / "sumo_vring" / "open" / "presets"


def test_fifteen_minute_mixed_run_with_ten_percent_cavs_has_no_collision() -> None:
    sc = load_open(PRESETS / "highway-onramp-10.toml", [])
    assert sc.duration == 900.0 and sc.roles.cav == pytest.approx(0.10)
    assert {t.safety for t in sc.types} == {"sumo"}
    res = OpenLoop(sc, record=False).run(sumo_command(sc, None))
    assert res.status == "ok", res.collisions[:3]
    assert res.collisions == [] and res.teleports == 0
    assert res.steps_run == sc.n_steps
    humans, cavs = res.types["human"].vehicles, res.types["cav"].vehicles
    assert cavs > 0 and humans > 0
    assert 0.05 < cavs / (humans + cavs) < 0.15          # the [roles] draw, about 10 %
    assert res.max_vehicles < 800                         # congested, not gridlocked


def test_stop_and_go_waves_upstream_of_the_merge_without_cavs() -> None:
    """The 0 % preset, its whole 900 s (measured: 511 vehicles stop and go, waves at -18.0 km/h, 29 times the
    coherence of any downstream speed, reaching the entrance 2466 m upstream, 4 waves past x = 1500 m on lanes
    0 and 1): vehicles on ``up`` stop and go (> 20 m/s, < 5 m/s, > 20 m/s again, before its last 200 m), the
    speed pattern travels upstream at a stop-and-go wave's speed, far more coherently than downstream, several
    waves (not one standing queue) pass 1 km upstream of the merge. The thresholds are about half the
    measured figures; the old demand (5400 + 900 veh/h, SUMO's default lane changing) gave 0 stop-and-go
    vehicles, no wave speed and a speed spread of 0.47 m/s."""
    sc = load_open(PRESETS / "highway-onramp.toml", [])
    assert sc.roles.cav == 0.0
    sampler = highway_waves.Sampler()
    res = OpenLoop(sc, api=sampler, record=False).run(sumo_command(sc, None))
    assert res.status == "ok" and res.teleports == 0, res.collisions[:3]
    assert "cav" not in res.types or res.types["cav"].vehicles == 0
    m = highway_waves.measure(sampler.samples())
    assert m["stop_and_go_vehicles"] >= 200, m
    assert -25.0 <= m["front_speed_kmh"] <= -12.0, m
    assert m["upstream_over_downstream"] >= 5.0, m
    assert m["upstream_reach_m"] >= 1500.0, m
    assert m["speed_std"] >= 4.0, m
    assert max(m["waves_at"][1500]) >= 2, m
