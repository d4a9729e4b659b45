"""Benchmark: classify a 201 x 201 (beta, alpha) ACC chart for N = 1..4 (target: under 10 s in total).

Each chart is the paper's (the named preset laws.PAPER_CHART: kappa_h = 0.7, kappa = 0.6 1/s), built through
the analysis' one door: law_chain, then classify; the time includes the linearisation of the grid.

Run: .venv/bin/python benchmarks/bench_charts.py [--runs 5] [--controller acc]
Prints the median wall time of the whole 4-chart set over the runs.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from sumo_vring.analysis.charts import classify, grid_values
from sumo_vring.analysis.laws import law_chain, paper_chart
from sumo_vring.analysis.presets import PLANES


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--controller", default="acc")
    ap.add_argument("--size", type=int, default=201)
    args = ap.parse_args()
    plane = ("beta", "beta_b") if args.controller == "tc" else ("beta", "alpha")
    x = np.linspace(*PLANES[plane[0]], args.size)
    y = np.linspace(*PLANES[plane[1]], args.size)
    times = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        for n in (1, 2, 3, 4):
            values = {**paper_chart(args.controller), **grid_values(plane, x, y)}
            classify(law_chain(args.controller, n, values), plane, x, y)
        times.append(time.perf_counter() - t0)
    print(f"{args.controller} {plane[0]},{plane[1]} {args.size}x{args.size} N=1..4: median {statistics.median(times):.2f} s "
          f"over {args.runs} runs (min {min(times):.2f} s, max {max(times):.2f} s)")


if __name__ == "__main__":
    main()
