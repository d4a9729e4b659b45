"""Cut-ins (issue 16 §1): what a law does when the headway jumps in one step, and the optional transition of the
headway the law uses (``headway_transition``, sumo_vring/open/cut_in.py), with real SUMO.

The staged cut-in: a 2-lane road whose left lane ends (it has no connection onward); a SUMO-driven leader and an
ACC vehicle (h_go = 105 m: equilibrium headway 71.7 m at 20 m/s) on the right lane, and a SUMO-driven car on the
left lane between them, which must merge before its lane ends: it cuts in ~34 m ahead of the ACC vehicle."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from sumo_vring.open.command import sumo_command
from sumo_vring.open.cut_in import JUMP, transition
from sumo_vring.open.loop import OpenLoop
from sumo_vring.scenario.open import load_open

T_TRANSITION = 2.0   # [s]


def test_transition_absorbs_a_jump_and_decays_it_exponentially() -> None:
    """A -20 m jump at step 1 (prediction 50 m, measured 30 m) then exact kinematics: the law sees the prediction
    at the jump and h + 20 exp(-n dt / T) after n more steps (the module docstring's recursion, solved)."""
    dt, tau = 0.1, np.array([2.0])
    h_law, e = transition(np.array([30.0]), np.array([50.0]), np.array([0.0]), np.array([0.0]),
                          np.array([False]), dt, tau)
    np.testing.assert_allclose(h_law, [50.0], atol=1e-12)          # the prediction h_prev + dt dv = 50
    h = 30.0
    for n in range(1, 40):
        h_law, e = transition(np.array([h]), np.array([h]), np.array([0.0]), e, np.array([False]), dt, tau)
        np.testing.assert_allclose(h_law, [h + 20.0 * math.exp(-n * dt / 2.0)], rtol=1e-12)
    # no jump (within JUMP of the prediction): the measured headway exactly; a first step: no offset
    h_law, e = transition(np.array([30.0 + 0.9 * JUMP]), np.array([30.0]), np.array([0.0]), np.array([0.0]),
                          np.array([False]), dt, tau)
    assert h_law[0] == 30.0 + 0.9 * JUMP and e[0] == 0.0
    h_law, e = transition(np.array([10.0]), np.array([80.0]), np.array([0.0]), np.array([5.0]), np.array([True]),
                          dt, tau)
    assert h_law[0] == 10.0 and e[0] == 0.0


@pytest.fixture(scope="module")
def cut_in(tmp_path_factory) -> Path:
    from sumo_vring.core.sumo_home import netconvert_binary
    d = tmp_path_factory.mktemp("cutin")
    (d / "t.nod.xml").write_text('<nodes><node id="a" x="0" y="0"/><node id="m" x="1500" y="0"/>'
                                 '<node id="b" x="3000" y="0"/></nodes>')
    (d / "t.edg.xml").write_text('<edges><edge id="road" from="a" to="m" numLanes="2" speed="30"/>'
                                 '<edge id="narrow" from="m" to="b" numLanes="1" speed="30"/></edges>')
    (d / "t.con.xml").write_text('<connections><connection from="road" to="narrow" fromLane="0" toLane="0"/>'
                                 '</connections>')
    subprocess.run([netconvert_binary(), "-n", "t.nod.xml", "-e", "t.edg.xml", "-x", "t.con.xml", "-o", "t.net.xml"],
                   cwd=d, check=True, capture_output=True)
    (d / "t.rou.xml").write_text("""<routes>
  <vType id="lead" length="5" maxSpeed="20" sigma="0" speedDev="0" lcKeepRight="0" lcSpeedGain="0"/>
  <vType id="cutter" length="5" maxSpeed="20" sigma="0" speedDev="0" lcKeepRight="0" lcSpeedGain="0"/>
  <vType id="cav" length="5" maxSpeed="40" sigma="0" speedDev="0"/>
  <route id="r" edges="road narrow"/>
  <vehicle id="leader" type="lead" route="r" depart="0" departLane="0" departPos="300" departSpeed="20"/>
  <vehicle id="acc" type="cav" route="r" depart="0" departLane="0" departPos="223.3" departSpeed="20"/>
  <vehicle id="cutter" type="cutter" route="r" depart="0" departLane="1" departPos="262" departSpeed="20"/>
</routes>
""")
    (d / "t.sumocfg").write_text('<configuration><input><net-file value="t.net.xml"/><route-files value="t.rou.xml"/>'
                                 '</input><processing><time-to-teleport value="-1"/></processing></configuration>')
    (d / "open.toml").write_text("""name = "cutin"
duration = 70.0
step = 0.1
[sumo]
config = "t.sumocfg"
[[types]]
vtype = "lead"
role = "HV"
law = "sumo"
[[types]]
vtype = "cutter"
role = "HV"
law = "sumo"
[[types]]
vtype = "cav"
role = "AV"
law = "acc"
h_go = 105.0
lane_change = "off"
""")
    return d


def _run(cut_in: Path, tau: float):
    sc = load_open(cut_in / "open.toml", [f"cav.headway_transition={tau}"])
    res = OpenLoop(sc).run(sumo_command(sc, None))
    assert res.status == "ok", res.collisions
    r = res.rows

    def of(vid: str, col: str) -> np.ndarray:
        return r[col][r["id"] == vid]
    # every vehicle is in the network the whole run (one row per step each)
    assert of("acc", "time").size == of("cutter", "time").size == of("leader", "time").size
    return sc, of


def _jump_step(of, dt: float) -> tuple[int, np.ndarray, np.ndarray]:
    """The step where the ACC vehicle's leader becomes the cutter, and the leader speed per step (the speed
    of whichever vehicle is nearest ahead on its lane)."""
    h, pos = of("acc", "headway"), of("acc", "position")
    lane_c = of("cutter", "lane")
    ahead_is_cutter = (lane_c == of("acc", "lane")) & (of("cutter", "position") > pos)
    k = int(np.flatnonzero(ahead_is_cutter)[0])
    v_ahead = np.where(ahead_is_cutter, of("cutter", "speed"), of("leader", "speed"))
    return k, h, v_ahead


def test_a_cut_in_changes_the_command_at_once_and_the_acceleration_after_the_delay(cut_in: Path) -> None:
    """Without the transition (the default) the law reads the jump at once: its command at the cut-in step is
    u(h_after) = alpha (V(33.7 m) - v) + beta (v_cutter - v) (eq. ACC with the recorded values), ~ -4.6 m/s^2,
    and the realised acceleration follows sigma = 0.6 s (6 steps) later, saturated at -a_min."""
    sc, of = _run(cut_in, 0.0)
    law, dt = sc.types[2].law, sc.step
    k, h, v_ahead = _jump_step(of, dt)
    v, u, a = of("acc", "speed"), of("acc", "accel_cmd"), of("acc", "accel")
    assert h[k - 1] - h[k] > 30.0                                  # the jump: ~71.7 m -> ~33.7 m
    for j in (k - 1, k, k + 1):
        expected = law.accel(np.array([h[j]]), np.array([v[j]]), [np.array([v_ahead[j]])], [])[0]
        assert u[j] == pytest.approx(expected, abs=1e-9)
    assert u[k] < -4.0 and abs(u[k - 1]) < 1e-3
    d = round(law.delay / dt)
    assert abs(a[k + d - 1]) < 1e-3                               # not yet
    assert a[k + d] == pytest.approx(max(u[k], -sc.types[2].body.a_min), abs=1e-9)


def test_headway_transition_spreads_the_cut_in_over_its_time_constant(cut_in: Path) -> None:
    """With headway_transition = 2 s the law reads, from the cut-in on, h + e_n with e_n = (h_pred - h_k)
    exp(-n dt / T) (cut_in.py), h_pred = h_{k-1} + dt (v_ahead - v)_{k-1}: the command has no step, and its
    largest one-step change over the run is a twentieth of the jump without it."""
    sc, of = _run(cut_in, T_TRANSITION)
    law, dt = sc.types[2].law, sc.step
    k, h, v_ahead = _jump_step(of, dt)
    v, u = of("acc", "speed"), of("acc", "accel_cmd")
    e = h[k - 1] + dt * (v_ahead[k - 1] - v[k - 1]) - h[k]
    for n in range(0, 60):
        j = k + n
        pred = h[j - 1] + dt * (v_ahead[j - 1] - v[j - 1])
        assert abs(h[j] - pred) <= JUMP or n == 0                    # one jump only
        h_law = h[j] + e * math.exp(-n * dt / T_TRANSITION)
        expected = law.accel(np.array([h_law]), np.array([v[j]]), [np.array([v_ahead[j]])], [])[0]
        assert u[j] == pytest.approx(expected, abs=1e-6)
    # the largest step of the command: the offset's first decay step through the policy's slope,
    # alpha V' |e| (1 - exp(-dt / T)) (V' = v_max / (h_go - h_st) of the linear policy), 5 % for the rest
    slope = law.policy.v_max / (law.policy.h_go - law.policy.h_st)
    bound = law.alpha * slope * abs(e) * (1.0 - math.exp(-dt / T_TRANSITION))
    assert np.max(np.abs(np.diff(u[k - 5:]))) < 1.05 * bound < 0.06 * 4.56   # 4.56: the jump without it
