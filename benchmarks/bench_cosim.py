"""Co-simulation cost per step beside plain SUMO, at 12 vehicles (fig5-atc) and 1000 vehicles (a long ring).

For each size, side by side in one process run and repeated ``--repeats`` times (medians printed):

* plain SUMO: the same vehicles inserted the same way, driven by SUMO's default car following (Krauss),
  only ``simulationStep()`` per step;
* sumo-vring over libsumo: the full loop (read all, decide, delay, saturate, setSpeed all, step, record);
* sumo-vring over TraCI (the ``traci`` socket client, as Flow drives SUMO): the same loop;
* a naive libsumo loop: per vehicle ``getSpeed``/``getDistance`` and ``getLeader`` (the gap through SUMO),
  law evaluated per vehicle in Python, one ``setSpeed`` each (the Flow pattern), for reference.

    python benchmarks/bench_cosim.py [--steps 1000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time


from sumo_vring.loop import run_steps
from sumo_vring.prepare import prepare_run
from sumo_vring.scenario import Scenario, load_scenario
from sumo_vring.engines.sumo import SumoEngine

RING_1000 = {"name": "ring-1000", "network": {"kind": "ring"}, "perturbation": {"vehicle": "hv1", "speed": -0.5},
             "vehicles": [{"id": "av", "role": "AV", "law": "acc"}, {"id": "hv", "role": "HV", "count": 999}]}


def _setup(sc: Scenario, api):
    run = prepare_run(sc)
    return SumoEngine(run, api=api), run.chain, run.s0, run.v0


def plain_sumo(sc: Scenario, steps: int) -> float:
    import libsumo
    eng, _, s0, v0 = _setup(sc, libsumo)
    eng.start(s0, v0, takeover=False)
    try:
        t = time.perf_counter()
        for _ in range(steps):
            libsumo.simulationStep()
        return (time.perf_counter() - t) / steps
    finally:
        eng.close()


def cosim(sc: Scenario, steps: int, api) -> float:
    """sumo_vring.loop.run_steps itself (decide, delay, apply, record, collision check, energy) per step."""
    sc = dataclasses.replace(sc, duration=steps * sc.step)
    eng, chain, s0, v0 = _setup(sc, api)
    v_star = chain.ring_speed() if chain.ring else sc.v_star
    eng.start(s0, v0)
    try:
        t = time.perf_counter()
        run_steps(sc, chain, eng, v_star)
        return (time.perf_counter() - t) / (steps + 1)
    finally:
        eng.close()


def naive(sc: Scenario, steps: int) -> float:
    """Per-vehicle get/set with the law called per vehicle and the gap taken from getLeader."""
    import libsumo
    eng, chain, s0, v0 = _setup(sc, libsumo)
    eng.start(s0, v0)
    veh = sc.vehicles
    try:
        buffers = {x.id: [0.0] * int(round(x.delay / sc.step)) for x in veh if x.law is not None}
        t = time.perf_counter()
        for k in range(steps):
            speeds = {x.id: libsumo.vehicle.getSpeed(x.id) for x in veh}
            for x in veh:
                libsumo.vehicle.getDistance(x.id)
            for i, x in enumerate(veh):
                if x.law is None:
                    libsumo.vehicle.setSpeed(x.id, max(0.0, speeds[x.id] + sc.step * sc.lead.accel[0][1]))
                    continue
                leader = libsumo.vehicle.getLeader(x.id, 200.0)
                gap = leader[1] + libsumo.vehicle.getMinGap(x.id)
                behind = [speeds[c] for c in x.connected]
                u = float(x.law.accel(gap, speeds[x.id], [speeds[leader[0]]], behind))
                buf = buffers[x.id]
                buf.append(u)
                a = min(max(-x.body.a_min, buf.pop(0)), x.body.a_max)
                libsumo.vehicle.setSpeed(x.id, max(0.0, speeds[x.id] + a * sc.step))
            libsumo.simulationStep()
        return (time.perf_counter() - t) / steps
    finally:
        eng.close()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--repeats", type=int, default=5)
    args = p.parse_args()
    import libsumo
    import traci

    cases = {"12 vehicles (fig5-atc)": load_scenario("fig5-atc"),
             "1000 vehicles (31 km ring)": Scenario.from_dict(RING_1000)}
    print(f"median time per step over {args.repeats} repeats of {args.steps} steps (ms); ratio = x / plain SUMO "
          f"measured in the same repeat")
    for label, sc in cases.items():
        times: dict[str, list[float]] = {k: [] for k in ("plain", "libsumo", "traci", "naive")}
        for _ in range(args.repeats):
            times["plain"].append(plain_sumo(sc, args.steps))
            times["libsumo"].append(cosim(sc, args.steps, libsumo))
            times["traci"].append(cosim(sc, max(args.steps // 5, 50), traci))
            times["naive"].append(naive(sc, max(args.steps // 5, 50)))
        print(f"\n{label}")
        for key, name in (("plain", "plain SUMO (Krauss)"), ("libsumo", "sumo-vring, libsumo"),
                          ("traci", "sumo-vring, TraCI"), ("naive", "naive per-vehicle libsumo loop")):
            med = statistics.median(times[key]) * 1e3
            ratios = [x / p for x, p in zip(times[key], times["plain"])]
            print(f"  {name:34s} {med:8.3f} ms/step   ratio {statistics.median(ratios):5.2f}x")


if __name__ == "__main__":
    main()
