"""Open-world check of the ring of several CAVs (issue 16 §2): M ATC CAVs and n OVM humans between them on a
single-lane SUMO ring, each CAV connected to the next CAV behind by ``connected = { pick = "cav", behind = 1 }``
(chosen on SUMO's road and followed by id, sumo_vring/open/partners.py), started at the uniform equilibrium at
v* = 20 m/s with one human slower by --kick; the measured growth rate of the speed disturbance against the
rightmost root of the analysis's ring (sumo_vring.analysis.platoon_ring) with the effective delays of the
discrete step, tau + dt/2 and sigma + dt/2. ``--ahead``: each CAV reads the CAV *ahead* instead
(``pick = "cav-ahead"``; the analysis's ``platoon_point(ahead=True)``; on M = 2 the same CAV as the next behind).

    python tools/platoon_ring_open.py [--m 2] [--n 9] [--beta-b 0.2,0.8] [--duration 400] [--ahead]

Per beta_b it prints one JSON line: the predicted Re s of the ring's rightmost root [1/s], the measured rate
(least-squares slope of log of the standard deviation of the vehicles' speeds over [t0, t_end], per second;
after a collision only up to the first time that deviation reaches 1 m/s: the linear regime), the
CAVs' connected_live_share, the run's status. Numbers in docs/open-world.md come from here.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
from pathlib import Path

import numpy as np

from controllers.human import OVM
from controllers.traffic import ATC
from sumo_vring.analysis.platoon_ring import platoon_point
from sumo_vring.model.networks import build_ring, lane_at, ring_geometry
from sumo_vring.open.command import sumo_command
from sumo_vring.open.loop import OpenLoop
from sumo_vring.scenario.open import load_open

V_STAR, LENGTH = 20.0, 5.0


def scenario(folder: Path, m: int, n: int, beta_b: float, duration: float, kick: float,
             pick: str = "cav") -> Path:
    h_cav, h_hum = float(ATC().equilibrium_headway(V_STAR)), float(OVM().equilibrium_headway(V_STAR))
    roles = (["cav"] + ["human"] * n) * m
    heads = [h_cav if r == "cav" else h_hum for r in roles]
    lap = sum(h + LENGTH for h in heads)
    net = build_ring(lap, folder / "ring.net.xml", n_edges=4)
    geo = ring_geometry(net)
    laps = int(math.ceil(duration * 25.0 / lap)) + 2
    lines = ["<routes>",
             '  <vType id="human" length="5" minGap="2.5" maxSpeed="100" accel="3" decel="7" emergencyDecel="9" '
             'sigma="0" speedDev="0"/>',
             '  <vType id="cav" length="5" minGap="2.5" maxSpeed="100" accel="3" decel="7" emergencyDecel="9" '
             'sigma="0" speedDev="0"/>']
    front = lap - 1.0
    for j, (role, h) in enumerate(zip(roles, heads)):
        if j:
            front -= LENGTH + heads[j]
        lane, pos = lane_at(geo, front)
        if lane.startswith(":"):        # not on a junction's internal lane: the start of the next edge
            lane, pos = lane_at(geo, front + 1.0)
            lane, pos = (lane, 0.0) if not lane.startswith(":") else lane_at(geo, front + 2.0)
        edge = lane.rsplit("_", 1)[0]
        k = list(geo.edges).index(edge)
        route = (list(geo.edges[k:]) + list(geo.edges[:k])) * laps
        v0 = V_STAR - kick if j == 3 else V_STAR
        lines.append(f'  <vehicle id="{role}{j}" type="{role}" depart="0" departLane="0" departPos="{pos!r}" '
                     f'departSpeed="{v0!r}"><route edges="{" ".join(route)}"/></vehicle>')
    lines.append("</routes>")
    (folder / "ring.rou.xml").write_text("\n".join(lines) + "\n")
    (folder / "ring.sumocfg").write_text('<configuration><input><net-file value="ring.net.xml"/>'
                                         '<route-files value="ring.rou.xml"/></input></configuration>\n')
    (folder / "ring.toml").write_text(f"""name = "platoon-ring"
duration = {duration}
step = 0.1
[sumo]
config = "ring.sumocfg"
[[types]]
vtype = "human"
role = "HV"
law = "ovm"
[[types]]
vtype = "cav"
role = "CAV"
law = "atc"
beta_b = {beta_b}
connected = {{ behind = 1, pick = "{pick}", range = {lap / 2 + lap / m:.1f} }}
""")
    return folder / "ring.toml"


def measure(m: int, n: int, beta_b: float, duration: float, t0: float, kick: float, ahead: bool = False) -> dict:
    pick = "cav-ahead" if ahead else "cav"
    with tempfile.TemporaryDirectory() as tmp:
        sc = load_open(scenario(Path(tmp), m, n, beta_b, duration, kick, pick))
        res = OpenLoop(sc).run(sumo_command(sc, None))
    r = res.rows
    times = np.unique(r["time"])
    std = np.array([np.std(r["speed"][r["time"] == t]) for t in times])
    keep = (times >= t0) & (std > 0)
    if res.status != "ok":   # the linear regime only: up to the first time the disturbance reaches 1 m/s
        big = np.flatnonzero(std >= 1.0)
        keep &= times < (times[big[0]] if big.size else np.inf)
    rate = float(np.polyfit(times[keep], np.log(std[keep]), 1)[0])
    # SUMO holds each command over its step (ballistic update): the effective delays are tau + dt/2 and
    # sigma + dt/2 (as tests/test_sim_vs_analysis.py derives for the closed mode)
    eff = {"tau": OVM().tau + sc.step / 2, "sigma": ATC().sigma + sc.step / 2}
    pred = platoon_point("atc", n, m, {"beta_b": beta_b, **eff}, ahead=ahead).ring_root
    return {"m": m, "n": n, "pick": pick, "beta_b": beta_b, "predicted_re": pred.real, "predicted_im": abs(pred.imag),
            "measured_rate": rate, "std_t0": float(std[keep][0]), "std_end": float(std[keep][-1]),
            "connected_live_share": res.connected_live_share(), "status": res.status}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--m", type=int, default=2)
    p.add_argument("--n", type=int, default=9)
    p.add_argument("--beta-b", default="0.2,0.8")
    p.add_argument("--duration", type=float, default=400.0)
    p.add_argument("--t0", type=float, default=100.0, help="start of the fit [s] (after the transient)")
    p.add_argument("--kick", type=float, default=2.0, help="initial speed deficit of one human [m/s]")
    p.add_argument("--ahead", action="store_true", help='each CAV reads the CAV ahead (pick = "cav-ahead")')
    args = p.parse_args()
    for b in args.beta_b.split(","):
        print(json.dumps(measure(args.m, args.n, float(b), args.duration, args.t0, args.kick, args.ahead)),
              flush=True)


if __name__ == "__main__":
    main()
