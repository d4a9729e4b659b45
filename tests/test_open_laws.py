"""Every registered law in open mode (issue 11) with real SUMO: laws reading several vehicles ahead (ccc, ctc:
SUMO's leader chain), several connected vehicles behind (ctc, atc with a list beta_b: ``behind = [5, 10]``),
laws with a state (pi_saturation: one state per vehicle from its departure, updated every step) and
followerstopper, the acceleration feedback gamma (a_1 of a driven leader, of a SUMO-driven one); equivalence
with the closed mode to 1e-6 m, and runs with departures in between."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from sumo_vring.engines.single import simulate
from sumo_vring.open.command import sumo_command
from sumo_vring.open.loop import OpenLoop
from sumo_vring.scenario.open import LOOKAHEAD, load_open
from sumo_vring.scenario import load_scenario

from open_helpers import assert_same_as_closed, closed_as_open


def run_open(path, overrides=()):
    sc = load_open(path, list(overrides))
    return OpenLoop(sc).run(sumo_command(sc, None))


@pytest.mark.parametrize("preset", ["ccc", "ctc"])
def test_multi_ahead_and_multi_behind_laws_reproduce_the_closed_mode(preset, tmp_path: Path) -> None:
    """ccc reads 3 vehicles ahead (SUMO's leader chain), ctc 2 ahead and the 5th and 10th behind
    (``behind = [5, 10]``, getFollower walked 10 times): the closed mode's trajectories to rounding."""
    path, run = closed_as_open(preset, tmp_path, duration=20.0)
    res = run_open(path)
    closed = simulate(run.scenario, "sumo", prepared=run)
    assert_same_as_closed(res, run, closed)
    cav = res.rows["mode"][res.rows["id"] == "cav"]
    assert set(cav) == {preset}
    if preset == "ctc":
        assert res.scenario.types[[t.role for t in res.scenario.types].index("CAV")].connected.behind == (5, 10)
        assert res.feedback_missing_s == {"cav": 0.0}


CLOSED_AV = """description = "a {law} AV in a human chain behind a braking lead (test)"
duration = 20.0
step = 0.01
v_star = 20.0
[network]
kind = "straight"
length = "auto"
[lead]
accel = [[0.0, -1.0], [6.0, 0.5], [14.0, 0.0]]
[[vehicles]]
id = "lead"
role = "lead"
[[vehicles]]
id = "hv_a"
role = "HV"
count = 2
[[vehicles]]
id = "av"
role = "AV"
law = "{law}"
{params}
[[vehicles]]
id = "hv"
role = "HV"
count = 4
"""


@pytest.mark.parametrize("law, params", [("pi_saturation", "window = 3.0"), ("followerstopper", "")])
def test_stateful_and_velocity_laws_reproduce_the_closed_mode(law, params, tmp_path: Path) -> None:
    """pi_saturation (a state: the speed history over ``window``, here 3 s so its ring buffer wraps many
    times) and followerstopper: the state starts at the vehicle's first step from that snapshot and is
    updated after every command, as the closed loop does."""
    closed_toml = tmp_path / f"av-{law}.toml"
    closed_toml.write_text(CLOSED_AV.format(law=law, params=params))
    path, run = closed_as_open(closed_toml, tmp_path, duration=20.0)
    res = run_open(path)
    closed = simulate(run.scenario, "sumo", prepared=run)
    assert_same_as_closed(res, run, closed)
    assert set(res.rows["mode"][res.rows["id"] == "av"]) == {law}


# ----------------------------------------------------------------------------------------------------------
ONE_LANE_NOD = """<nodes><node id="a" x="0" y="0"/><node id="b" x="2000" y="0"/></nodes>"""
ONE_LANE_EDG = """<edges><edge id="road" from="a" to="b" numLanes="1" speed="30"/></edges>"""
ROUTES = """<routes>
  <vType id="slow" length="5" maxSpeed="14" sigma="0" speedDev="0"/>
  <vType id="car" length="5" maxSpeed="40" sigma="0" speedDev="0"/>
  <vType id="ccc" length="5" maxSpeed="40" sigma="0" speedDev="0"/>
  <vType id="ctc" length="5" maxSpeed="40" sigma="0" speedDev="0"/>
  <vType id="pi" length="5" maxSpeed="40" sigma="0" speedDev="0"/>
  <vType id="fs" length="5" maxSpeed="40" sigma="0" speedDev="0"/>
  <vType id="atcm" length="5" maxSpeed="40" sigma="0" speedDev="0"/>
  <vType id="cruise" length="5" maxSpeed="40" sigma="0" speedDev="0"/>
  <flow id="s" type="slow" begin="0" end="1" number="1" from="road" to="road" departSpeed="14"/>
  <flow id="h" type="car" begin="1" end="90" period="2.5" from="road" to="road" departSpeed="14"/>
  <flow id="c" type="ccc" begin="3" end="90" period="11" from="road" to="road" departSpeed="14"/>
  <flow id="t" type="ctc" begin="4.5" end="90" period="13" from="road" to="road" departSpeed="14"/>
  <flow id="p" type="pi" begin="6" end="90" period="7.3" from="road" to="road" departSpeed="14"/>
  <flow id="f" type="fs" begin="8" end="90" period="17" from="road" to="road" departSpeed="14"/>
  <flow id="m" type="atcm" begin="9" end="90" period="19" from="road" to="road" departSpeed="14"/>
  <flow id="k" type="cruise" begin="10" end="90" period="17" from="road" to="road" departSpeed="14"/>
</routes>
"""
OPEN = """name = "all-laws"
duration = 120.0
step = 0.1
[sumo]
config = "t.sumocfg"
[[types]]
vtype = "slow"
role = "HV"
law = "sumo"
[[types]]
vtype = "car"
role = "HV"
law = "ovm"
safety = "sumo"
[[types]]
vtype = "ccc"
role = "CAV"
law = "ccc"
betas = [0.3, 0.1, 0.2]
safety = "sumo"
[[types]]
vtype = "ctc"
role = "CAV"
law = "ctc"
betas = [0.3, 0.2]
betas_behind = [0.1, 0.1]
connected = { behind = [2, 4], range = 150.0 }
safety = "sumo"
[[types]]
vtype = "pi"
role = "AV"
law = "pi_saturation"
window = 4.0
safety = "sumo"
[[types]]
vtype = "fs"
role = "AV"
law = "followerstopper"
safety = "sumo"
[[types]]
vtype = "atcm"
role = "CAV"
law = "atc"
beta_b = [0.1, 0.2]
connected = { behind = [1, 3] }
safety = "sumo"
[[types]]
vtype = "cruise"
role = "AV"
law = "cc"
reference = "constant"
v_ref = 13.0
safety = "sumo"
"""


@pytest.fixture(scope="module")
def all_laws(tmp_path_factory):
    from sumo_vring.core.sumo_home import netconvert_binary
    d = tmp_path_factory.mktemp("all_laws")
    (d / "t.nod.xml").write_text(ONE_LANE_NOD)
    (d / "t.edg.xml").write_text(ONE_LANE_EDG)
    subprocess.run([netconvert_binary(), "-n", "t.nod.xml", "-e", "t.edg.xml", "-o", "t.net.xml"], cwd=d,
                   check=True, capture_output=True)
    (d / "t.rou.xml").write_text(ROUTES)
    (d / "t.sumocfg").write_text("""<configuration><input><net-file value="t.net.xml"/>
<route-files value="t.rou.xml"/></input><processing><time-to-teleport value="-1"/>
<collision.mingap-factor value="0"/></processing></configuration>
""")
    (d / "open.toml").write_text(OPEN)
    return d, run_open(d / "open.toml")


def test_every_law_drives_in_an_open_scenario_with_departures(all_laws) -> None:
    """Vehicles of every law depart one after another behind a slow SUMO-driven vehicle on one lane (a dense
    platoon: every type with ``safety = "sumo"``, as the shipped presets' humans): no collision, every law's vehicles appear, the connected ones start with nobody behind (their fallback /
    "partial") and end with their full law."""
    _, res = all_laws
    assert res.status == "ok", res.collisions
    r = res.rows
    modes = {vt: set(r["mode"][np.char.startswith(r["id"].astype(str), vt + ".")]) for vt in "chtpfmk"}
    assert modes["c"] == {"ccc"} and modes["p"] == {"pi_saturation"} and modes["f"] == {"followerstopper"}
    assert modes["h"] == {"ovm"} and modes["k"] == {"cc"}    # cc with a constant reference reads none ahead
    assert {"ctc", "ccc"} <= modes["t"] and "partial" in modes["t"] | modes["m"]
    assert {"atc", "acc"} <= modes["m"]
    assert all(res.types[vt].vehicles >= 4 for vt in ("ccc", "ctc", "pi", "fs", "atcm", "cruise"))


def test_ccc_reads_the_leader_chain_and_own_speed_beyond_it(all_laws) -> None:
    """Recompute each ccc command from the recorded rows: the speeds of the 1st, 2nd, 3rd vehicles ahead on
    the single lane (ordered by position), the own speed for one that is missing or beyond LOOKAHEAD."""
    d, res = all_laws
    r = res.rows
    law = next(t.law for t in res.scenario.types if t.vtype == "ccc")
    checked = 0
    for t in np.unique(r["time"])[::37]:
        at = r["time"] == t
        ids, pos, v, h, u = (r[k][at] for k in ("id", "position", "speed", "headway", "accel_cmd"))
        front = pos + 5.0
        order = np.argsort(-pos)     # the front-most first (every vehicle departed at 0 on one edge)
        for rank, i in enumerate(order):
            if not str(ids[i]).startswith("c."):
                continue
            ahead = order[:rank][::-1]       # nearest first
            va = []
            for m_ in range(3):
                if m_ < ahead.size and pos[ahead[m_]] - front[i] <= LOOKAHEAD:
                    va.append(v[ahead[m_]])
                else:
                    va.append(v[i])
            hh = h[i] if np.isfinite(h[i]) else LOOKAHEAD
            assert law.accel(hh, v[i], va) == pytest.approx(u[i], abs=1e-9)
            checked += 1
    assert checked > 20


def test_pi_saturation_state_is_per_vehicle_from_its_departure(all_laws) -> None:
    """Replay every pi_saturation vehicle's recorded rows through the law: its state starts from its first
    row (init_state) and is updated after each command; the commands recorded are those. Vehicles depart
    at different steps, so their speed-history ring buffers are out of phase (window = 4 s)."""
    _, res = all_laws
    r = res.rows
    law = next(t.law for t in res.scenario.types if t.vtype == "pi")
    by_time = {}
    for idx in range(r["time"].size):
        by_time.setdefault(round(float(r["time"][idx]), 6), []).append(idx)
    vids = sorted({str(x) for x in r["id"] if str(x).startswith("p.")})
    assert len(vids) >= 6
    for vid in vids:
        rows = np.flatnonzero(r["id"] == vid)
        state = None
        for idx in rows:
            t = round(float(r["time"][idx]), 6)
            others = by_time[t]
            p = r["position"][idx]
            ahead = [j for j in others if r["position"][j] > p]
            h = r["headway"][idx]
            if not np.isfinite(h):
                h, v1 = LOOKAHEAD, r["speed"][idx]
            else:
                v1 = r["speed"][min(ahead, key=lambda j: r["position"][j])]
            v = r["speed"][idx]
            hh, vv, va = np.array([h]), np.array([v]), [np.array([v1])]
            if state is None:
                state = law.init_state(hh, vv, va, res.scenario.step)
            u = law.accel(hh, vv, va, state=state)
            assert u[0] == pytest.approx(r["accel_cmd"][idx], abs=1e-9), (vid, t)
            state = law.update(state, hh, vv, va, u, res.scenario.step)


# ----------------------------------------------------------------------------------------------------------
CLOSED_GAMMA_HOLD = """description = "two ACC AVs in a row with history hold (gamma by --set; test)"
duration = 20.0
step = 0.01
v_star = 20.0
[network]
kind = "straight"
length = "auto"
[lead]
accel = [[0.0, -1.5], [5.0, 1.0], [12.0, 0.0]]
[[vehicles]]
id = "lead"
role = "lead"
[[vehicles]]
id = "hv_a"
role = "HV"
count = 2
[[vehicles]]
id = "av_a"
role = "AV"
law = "acc"
history = "hold"
initial = { speed = 17.0, headway = 30.0 }
[[vehicles]]
id = "av_b"
role = "AV"
law = "acc"
history = "hold"
initial = { speed = 21.0, headway = 26.0 }
[[vehicles]]
id = "hv"
role = "HV"
count = 3
"""


@pytest.mark.parametrize("preset, gammas", [
    ("fig5-atc", {"cav": 0.3}),              # ATC right behind the prescribed lead
    ("ccc", {"cav": 0.3}),                   # CCC: a_1 of the HV ahead (driven, ovm) only
    ("gamma-hold", {"av_a": 0.3, "av_b": 0.6}),   # ACC behind ACC off equilibrium, history = "hold"
])
def test_acceleration_feedback_reproduces_the_closed_mode(preset, gammas, tmp_path: Path) -> None:
    """gamma != 0 (u += gamma a_1): a_1 is the realised acceleration over the coming step of the leader we
    drive (its delayed saturated command, the prescribed lead's profile), known before the decision as in
    the closed loop; a departing vehicle with history = "hold" holds its command with a_1 = 0 as the closed
    mode does. The closed mode's trajectories to 1e-6 m and its commands to 1e-9; the feedback is really
    on: the commands differ from those with gamma = 0."""
    if preset == "gamma-hold":
        preset = tmp_path / "gamma-hold.toml"
        preset.write_text(CLOSED_GAMMA_HOLD)
    path, run = closed_as_open(preset, tmp_path, duration=20.0,
                               overrides=[f"{vid}.gamma={g}" for vid, g in gammas.items()])
    assert path.read_text().count("gamma = ") == len(gammas)
    res = run_open(path)
    closed = simulate(run.scenario, "sumo", prepared=run)
    assert_same_as_closed(res, run, closed)
    base = simulate(load_scenario(preset, ["duration=20.0"] + [f"{vid}.gamma=0.0" for vid in gammas]), "array")
    for vid in gammas:
        j = run.scenario.ids.index(vid)
        assert np.max(np.abs(closed.accel_cmd[1:, j] - base.accel_cmd[1:, j])) > 1e-3, vid


SUMO_LEADER_ROUTES = """<routes>
  <vType id="bg" length="5" maxSpeed="22" accel="1.5" decel="3" sigma="0.6" speedDev="0"/>
  <vType id="acc" length="5" maxSpeed="40" sigma="0" speedDev="0"/>
  <flow id="b" type="bg" begin="0" end="60" period="9" from="road" to="road" departSpeed="12"/>
  <flow id="a" type="acc" begin="3" end="60" period="9" from="road" to="road" departSpeed="12"/>
  <flow id="q" type="acc" begin="6" end="60" period="9" from="road" to="road" departSpeed="12"/>
</routes>
"""
SUMO_LEADER_OPEN = """name = "gamma-sumo-leader"
duration = 70.0
step = 0.1
[sumo]
config = "t.sumocfg"
[[types]]
vtype = "bg"
role = "HV"
law = "sumo"
[[types]]
vtype = "acc"
role = "AV"
law = "acc"
gamma = 0.4
safety = "sumo"
"""


def test_acceleration_feedback_on_a_sumo_driven_leader_reads_getAcceleration(tmp_path: Path) -> None:
    """ACC vehicles (gamma = 0.4) behind SUMO-driven background vehicles (``law = "sumo"``, Krauss with
    dawdling: they change speed at random) and behind each other, on one lane. Recompute every command from
    the recorded rows: the leader by position, a_1 of a SUMO-driven leader its acceleration over the last
    step (SUMO's getAcceleration: (v_k - v_k-1) / dt of its recorded speeds), of a driven one its recorded
    realised acceleration over the coming step, 0 beyond LOOKAHEAD."""
    from sumo_vring.core.sumo_home import netconvert_binary
    (tmp_path / "t.nod.xml").write_text(ONE_LANE_NOD)
    (tmp_path / "t.edg.xml").write_text(ONE_LANE_EDG)
    subprocess.run([netconvert_binary(), "-n", "t.nod.xml", "-e", "t.edg.xml", "-o", "t.net.xml"], cwd=tmp_path,
                   check=True, capture_output=True)
    (tmp_path / "t.rou.xml").write_text(SUMO_LEADER_ROUTES)
    (tmp_path / "t.sumocfg").write_text("""<configuration><input><net-file value="t.net.xml"/>
<route-files value="t.rou.xml"/></input><processing><time-to-teleport value="-1"/>
<collision.mingap-factor value="0"/></processing><random_number><seed value="7"/></random_number>
</configuration>
""")
    (tmp_path / "open.toml").write_text(SUMO_LEADER_OPEN)
    res = run_open(tmp_path / "open.toml")
    assert res.status == "ok", res.collisions
    r = res.rows
    dt = res.scenario.step
    law = next(t.law for t in res.scenario.types if t.vtype == "acc")
    prev: dict[str, float] = {}
    counts = {"sumo": 0, "driven": 0, "sumo_moving": 0}
    times = np.unique(r["time"])
    for t in times:
        at = np.flatnonzero(r["time"] == t)
        ids = r["id"][at].astype(str)
        pos, v, h, u, a = (r[k][at] for k in ("position", "speed", "headway", "accel_cmd", "accel"))
        order = np.argsort(-pos)
        for rank, i in enumerate(order):
            if ids[i].startswith("b.") or rank == 0 or not np.isfinite(h[i]):
                continue
            j = order[rank - 1]
            if ids[j].startswith("b."):
                if ids[j] not in prev:   # its first step: no speed of the step before in the rows
                    continue
                a1 = (v[j] - prev[ids[j]]) / dt
                counts["sumo"] += 1
                counts["sumo_moving"] += int(abs(a1) > 0.05)
            else:
                a1 = a[j]
                counts["driven"] += 1
            want = law.accel(h[i], v[i], [v[j]], a_ahead=[a1])
            assert float(want) == pytest.approx(u[i], abs=1e-6), (t, ids[i], ids[j])
        prev = {x: float(y) for x, y in zip(ids, v) if x.startswith("b.")}
    assert counts["sumo"] > 500 and counts["driven"] > 500 and counts["sumo_moving"] > 100, counts
