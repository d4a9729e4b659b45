"""Connected vehicles chosen by a rule and followed by id (issue 16 §1; sumo_vring/open/partners.py), on the
shipped highway (3 lanes, an on-ramp merging, SUMO's lane changing), checked against SUMO's own road distance
(``simulation.getDistanceRoad``), an independent computation of the rear-to-rear distance behind."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sumo_vring.core.errors import ScenarioError
from sumo_vring.open.command import sumo_command
from sumo_vring.open.loop import OpenLoop
from sumo_vring.scenario.open import load_open

ROOT = Path(__file__).resolve().parents[1]
RANGE = 300.0


def reference_distance(api, cav: str, x: str) -> float | None:
    """Rear-to-rear road distance of x behind cav by SUMO's router (front of x to front of cav, driving), None
    when x's road does not lead to cav's (SUMO's answer: a huge or negative sentinel)."""
    ex, px = api.vehicle.getRoadID(x), api.vehicle.getLanePosition(x)
    ec, pc = api.vehicle.getRoadID(cav), api.vehicle.getLanePosition(cav)
    lx, lc = api.vehicle.getLength(x), api.vehicle.getLength(cav)
    if ex == ec:
        return (pc - lc) - (px - lx)
    if ex.startswith(":") or ec.startswith(":"):
        return math.nan            # SUMO's router takes no internal edges: not checkable here
    d = api.simulation.getDistanceRoad(ex, px, ec, pc, isDriving=True)
    if not 0.0 <= d < 1e6:
        return None
    return d - lc + lx


class Recorded(OpenLoop):
    """The open loop, recording each CAV's connected vehicle per step and SUMO's reference distance of it and
    of every candidate (for the acquisitions). :meth:`gap` and :meth:`candidate` say which side a partner is
    on and who may be one (here: any vehicle behind)."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.log: list[tuple[int, str, str, float | None, str]] = []   # k, cav, partner, distance, lane
        self.acquired: list[tuple[int, str, str, list[tuple[float, str]]]] = []
        self.dropped: list[tuple[int, str, str, float | None]] = []
        inner = self.partners.of

        def of(k, vid, c, look):
            before = list(self.partners.held.get(vid) or [""])
            got = inner(k, vid, c, look)
            p = got[0]
            if before[0] and p != before[0]:   # the old partner left: SUMO's distance of it now
                old = before[0]
                there = old in self.api.vehicle.getIDList()
                self.dropped.append((k, vid, old, self.gap(vid, old) if there else None))
            if p and p != before[0]:       # a new partner: the candidates as SUMO measures them
                near = []
                for x in self.api.vehicle.getIDList():
                    if x != vid and self.candidate(x):
                        d = self.gap(vid, x)
                        if d is not None and (not np.isfinite(d) or 0.0 <= d <= RANGE):
                            near.append((d, x))
                self.acquired.append((k, vid, p, sorted(near)))
            d = self.gap(vid, p) if p else None
            self.log.append((k, vid, p, d, self.api.vehicle.getLaneID(p) if p else ""))
            return got
        self.partners.of = of

    def gap(self, cav: str, x: str) -> float | None:
        """SUMO's rear-to-rear distance of ``x`` behind ``cav``."""
        return reference_distance(self.api, cav, x)

    def candidate(self, x: str) -> bool:
        return True


def assert_held_within_range(distances: list) -> None:
    """The loop's own distances (lane positions, edge lengths) equal SUMO's router to rounding (1e-6 m): the
    held partners' router distances (>= 90 % of them checkable) all lie in [0, RANGE]."""
    checked = [d for d in distances if d is not None and np.isfinite(d)]
    assert len(checked) > 0.9 * len(distances)
    assert min(checked) >= -1e-6 and max(checked) <= RANGE + 1e-6


def assert_dropped_only_when_gone(loop: Recorded) -> None:
    """A partner is dropped only when it is gone, on the wrong side or beyond range (SUMO's distance)."""
    for k, c, old, d in loop.dropped:
        assert d is None or not np.isfinite(d) or d < 0.0 or d > RANGE, (k, c, old, d)


@pytest.fixture(scope="module")
def edge_run():
    sc = load_open("highway-onramp-10", ["duration=240", "cav.connected.pick=edge", "cav.connected.follow=true",
                                         "cav.connected.behind=3"])
    loop = Recorded(sc, record=False)
    res = loop.run(sumo_command(sc, None))
    return loop, res


def test_followed_vehicle_stays_behind_within_range_across_lane_changes(edge_run) -> None:
    loop, res = edge_run
    assert res.status == "ok"
    held = [(k, c, p, d, lane) for k, c, p, d, lane in loop.log if p]
    assert len(held) > 1000
    assert_held_within_range([d for *_, d, _ in held])
    # followed through lane changes: a CAV keeps a partner whose lane changes
    by_pair: dict[tuple[str, str], set[str]] = {}
    for k, c, p, d, lane in held:
        by_pair.setdefault((c, p), set()).add(lane)
    assert any(len(lanes) > 1 for lanes in by_pair.values())


def test_partner_changes_only_when_it_leaves_and_is_reacquired_by_the_rule(edge_run) -> None:
    """A partner is dropped only when it is gone, ahead or beyond range (SUMO's distance); a new one is the
    3rd nearest vehicle behind within range on any lane (pick = "edge", behind = 3) by SUMO's distance."""
    loop, res = edge_run
    assert len(loop.dropped) >= 3
    assert_dropped_only_when_gone(loop)
    ok = 0
    for k, c, p, near in loop.acquired:
        if any(not np.isfinite(d) for d, _ in near):
            continue
        if len(near) >= 3:
            # near-ties (two vehicles side by side within 1 mm) may order either way
            d3 = near[2][0]
            assert p in [x for d, x in near if abs(d - d3) < 1e-3], (k, c, p, near[:4])
            ok += 1
    assert ok > 10


def test_pick_cav_connects_to_cavs_only_and_live_share_is_recorded(tmp_path: Path) -> None:
    sc = load_open("highway-onramp-10", ["duration=120", "cav.connected.pick=cav", "cav.connected.behind=1"])
    loop = OpenLoop(sc, record=True)
    res = loop.run(sumo_command(sc, None))
    assert res.status == "ok"
    cavs = set(res.rows["id"][res.rows["role"] == "CAV"])
    assert set(res.connected_time_s) <= cavs and res.connected_time_s
    # time with connected terms: one step per CAV row (every CAV of this type has a connected law)
    rows = {vid: np.count_nonzero(res.rows["id"] == vid) * sc.step for vid in res.connected_time_s}
    for vid, t in res.connected_time_s.items():
        assert t == pytest.approx(rows[vid], abs=1e-6)
    share = res.connected_live_share()
    expected = 1.0 - sum(res.feedback_missing_s.values()) / sum(res.connected_time_s.values())
    assert share == pytest.approx(expected, abs=1e-12) and 0.0 <= share <= 1.0


@pytest.mark.parametrize("key, value, match", [
    ("pick", '"nearest"', r"connected\.pick = 'nearest': must be one of lane, edge, distance, cav"),
    ("follow", "1", r"connected\.follow = 1: must be true or false"),
    ("at_least", "50", r"connected\.at_least: only with pick = \"distance\""),
])
def test_connected_options_are_validated(key: str, value: str, match: str) -> None:
    with pytest.raises(ScenarioError, match=match):
        load_open("highway-onramp-10", [f"cav.connected.{key}={value}"])


def test_at_least_range_and_ids_refuse_pick() -> None:
    with pytest.raises(ScenarioError, match=r"at_least = -1: must be in \[0, 10000\] m"):
        load_open("highway-onramp-10", ["cav.connected.pick=distance", "cav.connected.at_least=-1"])
    with pytest.raises(ScenarioError, match=r"headway_transition = 61: must be in \[0, 60\] s"):
        load_open("highway-onramp-10", ["cav.headway_transition=61"])
    from sumo_vring.scenario.open import _connected   # fixed ids are not chosen: no pick
    with pytest.raises(ScenarioError, match=r"types\[cav\]\.connected\.pick: only with behind = N"):
        _connected("types[cav]", {"ids": ["x"], "pick": "cav"})


def test_summary_has_connected_live_share(tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, str(ROOT / "run_scenario.py"), "highway-onramp-10", "--out", str(out),
                           "--set", "duration=30"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "highway-onramp-10" / "summary.json").read_text())
    t, m = summary["connected_time_s"], summary["feedback_missing_s"]
    assert summary["connected_live_share"] == pytest.approx(1 - sum(m.values()) / sum(t.values()), abs=1e-12)
    assert summary["connected_live"] == pytest.approx({v: 1 - m[v] / t[v] for v in t}, abs=1e-12)
    assert summary["settings"]["types"][1]["connected"]["pick"] == "edge"
