"""Co-simulation cost per step beside plain SUMO, the Fig. 6 map on the batch engine, and a streamed long run.

    python benchmarks/bench_cosim.py [--steps 1000] [--repeats 5] [--stream-duration 3600] [--no-stream]

Three roads, each measured side by side in one process, the variants of one repeat run one after the other
and the repeats interleaved (medians printed; the ratio is taken within each repeat, then its median):

* ``straight-1000``: 1000 vehicles (a prescribed lead, one ACC vehicle, 998 OVM drivers) on a straight
  single-lane road (one edge, no junctions): the headline;
* ``ring-1000``: 1000 vehicles (one ACC, 999 OVM) on the benchmark's 31 km ring with 4 junctions, where
  SUMO's own step costs several times more (junction-internal lanes);
* ``fig5-atc``: the paper's 12-vehicle chain.

Variants per road:

* plain SUMO: the same vehicles inserted the same way, driven by SUMO's default car following (Krauss),
  only ``simulationStep()`` per step;
* sumo-vring over libsumo: :func:`sumo_vring.engines.single.run_steps` itself (read, decide, delay, saturate, setSpeed
  where a speed changed, step, record, energy, collision checks); and the same with every speed sent every
  step (``SumoEngine(resend=True)``: the worst case, a run where every command changes);
* sumo-vring over TraCI (the ``traci`` socket client, as Flow drives SUMO): the same loop;
* a naive libsumo loop: per vehicle ``getSpeed``/``getDistance`` and ``getLeader`` (the gap through SUMO),
  the law evaluated per vehicle in Python, one ``setSpeed`` each (the Flow pattern), for reference.

Then the Fig. 6 map (651 runs x 6000 steps x 12 vehicles, ``simulate_batch`` in one process; with numba
installed its first call compiles, reported apart), and a 1000-vehicle run of ``--stream-duration`` seconds
through ``run_scenario.py --engine array --record-every 100 --format parquet`` in a child process (999 ACC
vehicles behind the lead: string stable, so the hour ends without a collision): its wall time and peak
resident memory (the child's ``ru_maxrss``). The machine's load average is printed before
and after: other jobs show up in every number.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sumo_vring.engines.sumo import SumoEngine
from sumo_vring.engines.single import run_steps
from sumo_vring.engines.prepare import prepare_run
from sumo_vring.scenario import Scenario, load_scenario

ROOT = Path(__file__).resolve().parents[1]
STRAIGHT_1000 = {"name": "straight-1000", "network": {"kind": "straight"},
                 "vehicles": [{"id": "lead", "role": "lead"}, {"id": "av", "role": "AV", "law": "acc"},
                              {"id": "hv", "role": "HV", "count": 998}]}
RING_1000 = {"name": "ring-1000", "network": {"kind": "ring"}, "perturbation": {"vehicle": "hv1", "speed": -0.5},
             "vehicles": [{"id": "av", "role": "AV", "law": "acc"}, {"id": "hv", "role": "HV", "count": 999}]}
STREAM_TOML = """name = "stream-1000"
description = "1000 ACC vehicles (string stable: no collision in the hour) behind a braking lead, straight road"
duration = {duration}
[network]
kind = "straight"
[lead]
accel = [[0.0, -0.5], [10.0, 0.25], [30.0, 0.0]]
[[vehicles]]
id = "lead"
role = "lead"
[[vehicles]]
id = "av"
role = "AV"
law = "acc"
count = 999
"""


def _setup(sc: Scenario, api):
    run = prepare_run(sc)
    return SumoEngine(run, api=api), run


def plain_sumo(sc: Scenario, steps: int) -> float:
    import libsumo
    eng, run = _setup(sc, libsumo)
    eng.start(run.s0, run.v0, takeover=False)
    try:
        t = time.perf_counter()
        for _ in range(steps):
            libsumo.simulationStep()
        return (time.perf_counter() - t) / steps
    finally:
        eng.close()


SENT: dict[str, list[float]] = {}


def cosim(sc: Scenario, steps: int, api, resend: bool = False) -> float:
    """sumo_vring.engines.single.run_steps itself (decide, delay, apply, record, collision check, energy) per step;
    ``resend``: every speed sent every step (the worst case: a run where every command changes)."""
    sc = dataclasses.replace(sc, duration=steps * sc.step)
    run = prepare_run(sc)
    eng = SumoEngine(run, api=api, resend=resend)
    eng.start(run.s0, run.v0)
    try:
        t = time.perf_counter()
        result = run_steps(sc, run.chain, eng, run.v_star)
        assert result.status == "ok", result.status
        wall = (time.perf_counter() - t) / (steps + 1)
        if not resend and not eng.subscribe:
            SENT.setdefault(sc.name, []).append(eng.sent / (steps * len(sc.vehicles)))
        return wall
    finally:
        eng.close()


def naive(sc: Scenario, steps: int) -> float:
    """Per-vehicle get/set with the law called per vehicle and the gap taken from getLeader."""
    import libsumo
    eng, run = _setup(sc, libsumo)
    eng.start(run.s0, run.v0)
    veh = sc.vehicles
    try:
        buffers = {x.id: [0.0] * int(round(x.delay / sc.step)) for x in veh if x.law is not None}
        t = time.perf_counter()
        for _ in range(steps):
            speeds = {x.id: libsumo.vehicle.getSpeed(x.id) for x in veh}
            for x in veh:
                libsumo.vehicle.getDistance(x.id)
            for x in veh:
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


def fig6_map() -> float:
    """Seconds for the Fig. 6 map on the batch engine in this process (scenario building excluded)."""
    from sumo_vring import energy_study as es
    from sumo_vring.engines import batch as be
    from sumo_vring.sweep import prepare
    plan = prepare(es.ATC_PRESET, [es.BETA_GRID, es.BETA_B_GRID])
    t = time.perf_counter()
    res = be.simulate_batch(plan.scenarios)
    wall = time.perf_counter() - t
    assert len(res) == 651 and res.status.count("ok") == 651
    return wall


def stream_run(duration: float, every: int) -> tuple[float, float, int]:
    """(wall time [s], peak RSS [MiB], bytes written) of a streamed 1000-vehicle run in a child process."""
    with tempfile.TemporaryDirectory() as tmp:
        toml = Path(tmp) / "stream-1000.toml"
        toml.write_text(STREAM_TOML.format(duration=duration))
        cmd = [sys.executable, str(ROOT / "run_scenario.py"), str(toml), "--engine", "array", "--no-plots",
               "--record-every", str(every), "--format", "parquet", "--out", str(Path(tmp) / "out")]
        t = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=ROOT)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t
        proc.returncode = os.waitstatus_to_exitcode(status)
        err = proc.stderr.read().decode()
        proc.stderr.close()
        if proc.returncode != 0:
            raise RuntimeError(f"streaming run failed (exit {proc.returncode}): {err.strip()}")
        written = sum(p.stat().st_size for p in (Path(tmp) / "out").rglob("*") if p.is_file())
        return wall, usage.ru_maxrss / 1024, written


def _load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f} on {os.cpu_count()} cores"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=1000, help="steps per SUMO measurement (TraCI, naive: a fifth)")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--stream-duration", type=float, default=3600.0, help="seconds of the streamed run")
    p.add_argument("--stream-every", type=int, default=100, help="--record-every of the streamed run")
    p.add_argument("--no-stream", action="store_true", help="skip the streamed run")
    p.add_argument("--no-map", action="store_true", help="skip the Fig. 6 map")
    args = p.parse_args()
    import libsumo
    import traci

    print(_load(), flush=True)
    cases = {"1000 vehicles, straight single-lane road (no junctions)": Scenario.from_dict(STRAIGHT_1000),
             "1000 vehicles, 31 km ring (4 junctions)": Scenario.from_dict(RING_1000),
             "12 vehicles (fig5-atc)": load_scenario("fig5-atc")}
    few = max(args.steps // 5, 50)
    variants = {"plain": lambda sc: plain_sumo(sc, args.steps), "libsumo": lambda sc: cosim(sc, args.steps, libsumo),
                "resend": lambda sc: cosim(sc, args.steps, libsumo, resend=True),
                "traci": lambda sc: cosim(sc, few, traci), "naive": lambda sc: naive(sc, few)}
    times = {label: {k: [] for k in variants} for label in cases}
    map_times: list[float] = []
    if not args.no_map:
        first = fig6_map()    # with numba: compiles (or loads the cache) on this first call
        print(f"Fig. 6 map, first call in this process: {first:.2f} s", flush=True)
    for _ in range(args.repeats):
        for label, sc in cases.items():
            for key, fn in variants.items():
                times[label][key].append(fn(sc))
        if not args.no_map:
            map_times.append(fig6_map())
    print(f"\nmedian time per step over {args.repeats} interleaved repeats of {args.steps} steps "
          f"(TraCI, naive: {few}); ratio = x / plain SUMO in the same repeat, median")
    for label in cases:
        print(f"\n{label}")
        t = times[label]
        for key, name in (("plain", "plain SUMO (Krauss)"), ("libsumo", "sumo-vring, libsumo"),
                          ("resend", "  the same, every speed sent"),
                          ("traci", "sumo-vring, TraCI"), ("naive", "naive per-vehicle libsumo loop")):
            med = statistics.median(t[key]) * 1e3
            ratios = [x / p for x, p in zip(t[key], t["plain"])]
            print(f"  {name:34s} {med:8.3f} ms/step   ratio {statistics.median(ratios):6.2f}x   "
                  f"(min {min(t[key]) * 1e3:.3f})")
        sent = SENT.get(cases[label].name, [])
        if sent:
            print(f"  (the libsumo loop sent {100 * statistics.median(sent):.0f} % of the speeds: the others "
                  f"were unchanged, a = 0 at equilibrium, and stay in force)")
    if map_times:
        print(f"\nFig. 6 map, 651 runs x 6000 steps x 12 vehicles, batch engine, one process: median "
              f"{statistics.median(map_times):.2f} s (min {min(map_times):.2f} s, n = {len(map_times)})")
    if not args.no_stream:
        wall, rss, written = stream_run(args.stream_duration, args.stream_every)
        print(f"\nstreamed run: 1000 vehicles x {args.stream_duration:g} s ({round(args.stream_duration / 0.01)} "
              f"steps), array engine, --record-every {args.stream_every} --format parquet: {wall:.1f} s wall, "
              f"peak memory {rss:.0f} MiB, {written / 2**20:.0f} MiB written")
    print("\n" + _load())


if __name__ == "__main__":
    main()
