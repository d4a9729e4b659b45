"""Share of the CAVs' time with every connected vehicle live, per ``connected`` option, on an open scenario.

    python tools/connected_share.py [SCENARIO] [--duration S] [--seeds 1,2] [--option NAME=KEY=VALUE;KEY=VALUE ...]

For each option (default: the four pick rules with follow = true, and today's lane walk found anew each step)
it runs the scenario (default: the shipped highway-onramp-10) once per seed without trajectories and prints
connected_live_share = 1 - sum(feedback_missing_s) / sum(connected_time_s) over the CAVs (issue 16 §1's
measure), the CAVs' time in the network, and the run's status. Numbers in docs/open-world.md come from here.
"""

from __future__ import annotations

import argparse
import json
import time

from sumo_vring.open.command import sumo_command
from sumo_vring.open.loop import OpenLoop
from sumo_vring.scenario.open import load_open

#: name -> --set overrides of the CAV type's connected table
OPTIONS = {
    "lane, anew each step (before)": ["pick=lane", "follow=false"],
    "lane, followed": ["pick=lane", "follow=true"],
    "edge, followed": ["pick=edge", "follow=true"],
    "distance >= 50 m, followed": ["pick=distance", "follow=true", "at_least=50"],
    "next cav, followed": ["pick=cav", "follow=true", "behind=1"],
}


def measure(scenario: str, sets: list[str]) -> dict:
    sc = load_open(scenario, sets)
    started = time.perf_counter()
    res = OpenLoop(sc, record=False).run(sumo_command(sc, None))
    return {"status": res.status, "collisions": len(res.collisions), "share": res.connected_live_share(),
            "cav_time_s": sum(res.connected_time_s.values()), "wall_s": time.perf_counter() - started}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scenario", nargs="?", default="highway-onramp-10")
    p.add_argument("--duration", type=float, default=None, help="simulated time [s] (default: the scenario's)")
    p.add_argument("--seeds", default="1", help="roles.seed values, comma-separated")
    p.add_argument("--vtype", default="cav", help="the CAV type's vType (default cav)")
    p.add_argument("--only", default="", help="run only the options whose name contains this")
    p.add_argument("--extra", action="append", default=[], help="one more --set for every run")
    args = p.parse_args()
    for name, keys in OPTIONS.items():
        if args.only and args.only not in name:
            continue
        for seed in args.seeds.split(","):
            sets = [f"{args.vtype}.connected.{kv}" for kv in keys] + [f"roles.seed={seed}"] + args.extra
            if args.duration is not None:
                sets.append(f"duration={args.duration}")
            got = measure(args.scenario, sets)
            print(json.dumps({"option": name, "seed": int(seed), **got}), flush=True)


if __name__ == "__main__":
    main()
