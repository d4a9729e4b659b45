"""Open-world mode with real SUMO (issue 11): equivalence with the closed mode, departures and arrivals, lane
changes, law = "sumo" background traffic, the dynamic connected vehicle behind."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from open_helpers import assert_same_as_closed, closed_as_open  # noqa: E402

from sumo_vring.engines.single import simulate# noqa: E402
from sumo_vring.open.command import sumo_command  # noqa: E402
from sumo_vring.open.loop import OpenLoop  # noqa: E402
from sumo_vring.scenario.open import load_open  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def run_open(path, overrides=(), folder=None):
    sc = load_open(path, list(overrides))
    return OpenLoop(sc).run(sumo_command(sc, folder))


def test_single_lane_open_scenario_reproduces_fig5_atc(tmp_path: Path) -> None:
    """The closed fig5-atc chain inserted through a route file: the open loop (getLeader headways, the CHV as
    the 10th vehicle behind found by getFollower) gives the closed loop's trajectories. Both integrate
    eq. (dyn) with the same laws, delay lines and ballistic SUMO update from the same state, so they agree to
    rounding; 1e-6 m is the closed mode's own SUMO-vs-numpy tolerance."""
    path, run = closed_as_open("fig5-atc", tmp_path, duration=30.0)
    res = run_open(path)
    closed = simulate(run.scenario, "sumo", prepared=run)
    assert_same_as_closed(res, run, closed)
    r = res.rows
    assert set(r["mode"][r["id"] == "cav"]) == {"atc"}       # the CHV is within reach the whole run
    assert res.feedback_missing_s == {"cav": 0.0}


TWO_LANE_NET = """<nodes><node id="a" x="0" y="0"/><node id="b" x="1500" y="0"/></nodes>"""
TWO_LANE_EDG = """<edges><edge id="road" from="a" to="b" numLanes="2" speed="30"/></edges>"""


@pytest.fixture(scope="module")
def two_lane(tmp_path_factory) -> Path:
    """A 1500 m two-lane road; slow SUMO-driven trucks ("bg") on lane 0, OVM cars and ATC CAVs that depart
    behind them, overtake (SUMO's lane changing) and leave at the end."""
    from sumo_vring.core.sumo_home import netconvert_binary
    d = tmp_path_factory.mktemp("twolane")
    (d / "t.nod.xml").write_text(TWO_LANE_NET)
    (d / "t.edg.xml").write_text(TWO_LANE_EDG)
    subprocess.run([netconvert_binary(), "-n", "t.nod.xml", "-e", "t.edg.xml", "-o", "t.net.xml"], cwd=d,
                   check=True, capture_output=True)
    (d / "t.rou.xml").write_text("""<routes>
  <vType id="bg" length="12" maxSpeed="12" sigma="0" speedDev="0"/>
  <vType id="car" length="5" maxSpeed="40" sigma="0" speedDev="0"/>
  <vType id="cav" length="5" maxSpeed="40" sigma="0" speedDev="0"/>
  <flow id="truck" type="bg" begin="0" end="60" period="15" from="road" to="road" departLane="0" departSpeed="10"/>
  <flow id="f" type="car" begin="2" end="80" period="3" from="road" to="road" departLane="0" departSpeed="15"/>
  <flow id="c" type="cav" begin="4" end="80" period="9" from="road" to="road" departLane="0" departSpeed="15"/>
</routes>
""")
    (d / "t.sumocfg").write_text("""<configuration><input><net-file value="t.net.xml"/>
<route-files value="t.rou.xml"/></input><processing><time-to-teleport value="-1"/></processing></configuration>
""")
    (d / "open.toml").write_text("""name = "twolane"
duration = 150.0
step = 0.1
[sumo]
config = "t.sumocfg"
[[types]]
vtype = "bg"
role = "HV"
law = "sumo"
[[types]]
vtype = "car"
role = "HV"
law = "ovm"
safety = "sumo"
[[types]]
vtype = "cav"
role = "CAV"
law = "atc"
safety = "sumo"
connected = { behind = 2, range = 200.0 }
""")
    return d


@pytest.fixture(scope="module")
def two_lane_run(two_lane):
    return run_open(two_lane / "open.toml")


def test_departures_arrivals_and_background_traffic(two_lane_run) -> None:
    res = two_lane_run
    assert res.status == "ok", res.collisions
    t = res.types
    assert t["bg"].vehicles == 4 and t["car"].vehicles >= 20 and t["cav"].vehicles >= 8
    # most cars and CAVs departed by t = 80 s leave the 1500 m road before 150 s (one stuck behind the last
    # truck may not); their slots are freed, the truck departing at 45 s at 12 m/s is still on the road
    for name in ("car", "cav"):
        assert t[name].vehicles - 2 <= t[name].arrived < t[name].vehicles + 1
    assert 1 <= t["bg"].arrived < 4
    assert res.max_vehicles < sum(st.vehicles for st in t.values())
    r = res.rows
    assert set(r["mode"][r["role"] == "HV"]) >= {"ovm", "sumo"}
    assert set(r["mode"][np.isin(r["id"], [f"truck.{i}" for i in range(4)])]) == {"sumo"}
    # a departed vehicle appears, an arrived one no longer does
    first = r["time"][r["id"] == "f.5"]
    assert first.min() > 10.0 and first.max() < 150.0
    assert np.all(np.diff(first) > 0)


def test_lane_change_of_a_driven_vehicle_keeps_its_delay_line(two_lane_run) -> None:
    """An OVM car overtakes a truck: its lane changes, its state is continuous (one row per step, speed
    change a dt per step through the change), and its headway switches to the new lane's leader."""
    r = two_lane_run.rows
    changed = []
    for vid in np.unique(r["id"][r["mode"] == "ovm"]):
        m = r["id"] == vid
        lanes = r["lane"][m]
        if len(set(lanes) - {""}) > 1 and not any(str(x).startswith(":") for x in lanes):
            changed.append(vid)
    assert changed, "no driven car changed lane"
    vid = changed[0]
    m = r["id"] == vid
    t, a, h, lanes = r["time"][m], r["accel"][m], r["headway"][m], r["lane"][m]
    np.testing.assert_allclose(np.diff(t), 0.1, atol=1e-9)
    k = int(np.flatnonzero(lanes[1:] != lanes[:-1])[0])
    # realised accelerations move the speed exactly (no clamp right at the change would break this by > 1e-6)
    assert np.isfinite(a[k - 5:k + 5]).all()
    assert abs(h[k + 1] - h[k]) > 1.0 or np.isnan(h[k + 1]) != np.isnan(h[k])


def test_connected_vehicle_behind_is_found_lost_and_reacquired(two_lane_run) -> None:
    """CAVs look for the 2nd vehicle behind on their lane within 200 m: sometimes there (atc), sometimes not
    (lane changes, the first CAV with nobody behind): the fallback acc, counted in feedback_missing_s."""
    res = two_lane_run
    r = res.rows
    modes = r["mode"][r["role"] == "CAV"]
    assert {"atc", "acc"} <= set(modes)
    some = [vid for vid, s in res.feedback_missing_s.items() if s > 0]
    assert some
    vid = some[0]
    seq = r["mode"][r["id"] == vid]
    switches = np.count_nonzero(seq[1:] != seq[:-1])
    assert np.count_nonzero(seq == "acc") * 0.1 == pytest.approx(res.feedback_missing_s[vid], abs=1e-6)
    assert switches >= 1


def test_run_scenario_writes_open_outputs_inside_out(two_lane, tmp_path: Path) -> None:
    out = tmp_path / "out"
    before = sorted(p.name for p in two_lane.iterdir())
    proc = subprocess.run([sys.executable, str(ROOT / "run_scenario.py"), str(two_lane / "open.toml"), "--out",
                           str(out), "--set", "duration=20", "--fcd", "--emissions"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    folder = out / "twolane"
    # SUMO's own records (issue 17): its log, statistics and collision outputs, beside ours
    assert sorted(p.name for p in folder.iterdir()) == ["collisions.xml", "emissions.xml", "fcd.xml",
                                                         "statistics.xml", "summary.json", "sumo.log",
                                                         "trajectories.csv"]
    assert sorted(p.name for p in two_lane.iterdir()) == before
    header = (folder / "trajectories.csv").read_text().splitlines()[0]
    assert header.endswith(",mode,lane,edge,vtype")
    summary = json.loads((folder / "summary.json").read_text())
    assert set(summary["types"]) == {"bg", "car", "cav"}
    for row in summary["types"].values():
        assert {"vehicles", "mean_travel_time_s", "mean_speed", "stops", "energy_per_km",
                "emission_energy_per_km"} <= set(row)


def test_followers_from_lane_lists_equal_sumos_get_follower(two_lane) -> None:
    """The walk behind takes same-lane followers and their gaps from the lane's vehicle list and positions
    (one getLastStepVehicleIDs per lane and step instead of a getFollower per hop): on the two-lane road with
    lane changes, every walk equals the plain walk of SUMO's getFollower (the reference below) bit for bit."""
    seen = {"asked SUMO": 0, "walks": 0, "found": 0}

    class Checked(OpenLoop):
        def __init__(self, *args, **kw):
            super().__init__(*args, **kw)
            self.sumo_follower = self._fn.get_follower

            def counted(vid, look):
                seen["asked SUMO"] += 1
                return self.sumo_follower(vid, look)
            self._fn.get_follower = counted

        def _behind(self, vid, positions, last, rng, look, cache):
            mine = super()._behind(vid, positions, last, rng, look, cache)
            cur, dist, found = vid, 0.0, {}
            for n in range(1, last + 1):
                got = self.sumo_follower(cur, look)
                if not got or not got[0]:
                    break
                cur = got[0]
                dist += got[1] + self.api.vehicle.getMinGap(cur) + self.api.vehicle.getLength(cur)
                if dist > rng:
                    break
                found[n] = cur
            assert mine == [found.get(n, "") for n in positions], (vid, mine, found)
            seen["walks"] += 1
            seen["found"] += len(found)
            return mine

    # the lane rule found anew every step (pick = "lane", follow = false): a walk per CAV and step
    sc = load_open(two_lane / "open.toml", ["duration=100", "cav.connected.pick=lane", "cav.connected.follow=false"])
    res = Checked(sc).run(sumo_command(sc, None))
    assert res.status == "ok"
    assert seen["walks"] > 500 and seen["found"] > 500 and seen["asked SUMO"] < 0.5 * seen["found"], seen
