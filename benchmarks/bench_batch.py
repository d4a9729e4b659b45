"""Benchmark of the batch engine and of SUMO-engine sweeps (prints figures; not a test).

    python benchmarks/bench_batch.py [--repeat 5] [--sumo-runs 64 | --sumo-full]

* the full Fig. 6 energy map on the batch engine: 651 runs x 6000 steps x 12 vehicles, end to end
  (grid parsing, 651 validated scenarios, simulation) -- in one process, and through the default sweep
  (local process pool over all cores). Target: < 10 s; the simulation alone (``simulate_batch`` of the built
  scenarios, the compiled loop where numba is installed): < 1 s.
* the N = 1..20 savings study (40 runs, chains of 3..22 vehicles, one padded batch). Target: < 5 s.
* the energy map on the SUMO engine over all cores: runs per second (the first ``--sumo-runs`` points of
  the map by default, the whole map with ``--sumo-full``).

Medians over ``--repeat`` repetitions (the SUMO figure: one repetition). Other load on the machine shows
up in these numbers: read the min as well.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from sumo_vring.engines import batch as be
from sumo_vring import energy_study as es
from sumo_vring.sweep import prepare, run_sweep


def _times(fn, repeat: int) -> list[float]:
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return out


def _report(label: str, times: list[float], target: float | None = None) -> None:
    med = statistics.median(times)
    tgt = f"  (target < {target:g} s: {'met' if med < target else 'MISSED'})" if target else ""
    print(f"{label:<52s} median {med:6.2f} s  min {min(times):6.2f} s  n={len(times)}{tgt}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--sumo-runs", type=int, default=64)
    p.add_argument("--sumo-full", action="store_true")
    args = p.parse_args()
    cores = os.cpu_count() or 1
    print(f"{cores} cores; repeat = {args.repeat}")

    def map_in_process():
        plan = prepare(es.ATC_PRESET, [es.BETA_GRID, es.BETA_B_GRID])
        res = be.simulate_batch(plan.scenarios)
        assert len(res) == 651 and res.status.count("ok") == 651

    _report("energy map, batch, one process (651 runs)", _times(map_in_process, args.repeat), 10.0)
    built = prepare(es.ATC_PRESET, [es.BETA_GRID, es.BETA_B_GRID])
    _report("  of which simulate_batch (scenarios built)", _times(lambda: be.simulate_batch(built.scenarios),
                                                                  args.repeat), 1.0)
    _report("energy map, batch, energy_map() serial", _times(lambda: es.energy_map(workers=1), args.repeat), 10.0)
    _report(f"energy map, batch, energy_map() pool of {cores}", _times(lambda: es.energy_map(), args.repeat), 10.0)
    _report("savings N = 1..20, batch, savings() serial", _times(lambda: es.savings(workers=1), args.repeat), 5.0)
    _report(f"savings N = 1..20, batch, savings() pool of {cores}", _times(lambda: es.savings(), args.repeat), 5.0)

    plan = prepare(es.ATC_PRESET, [es.BETA_GRID, es.BETA_B_GRID])
    if not args.sumo_full:
        from dataclasses import replace
        k = min(args.sumo_runs, len(plan.points))
        plan = replace(plan, points=plan.points[:k], scenarios=plan.scenarios[:k])
    n = len(plan.points)
    t = time.perf_counter()
    res = run_sweep(plan, engine="sumo", workers=cores, progress=False)
    wall = time.perf_counter() - t
    print(f"energy map, SUMO engine, {cores} workers ({n} runs):       {wall:6.1f} s  = {n / wall:5.2f} runs/s"
          f"  (whole map of 651: ~{651 / (n / wall):.0f} s); {sum(r['status'] == 'ok' for r in res.rows)} ok")


if __name__ == "__main__":
    main()
