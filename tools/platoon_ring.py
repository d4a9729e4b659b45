"""Rings of several CAVs (issue 16 §2): the ring that M CAVs with n humans between form, each CAV connected to
the next CAV behind (sumo_vring.analysis.platoon_ring), as a point or as a chart over two CAV parameters.

    python tools/platoon_ring.py --law atc --n 9 --m 2 [--set beta_b=0.2 ...]
    python tools/platoon_ring.py --law atc --n 9 --m 2 --x beta=0:1:0.1 --y beta_b=0:1:0.1 --out DIR

A point prints one JSON line (the ring's rightmost root, ring stable, the straight platoon's plant stability,
head-to-tail sup |G|, string stable); a chart writes DIR/platoon-<law>-M<m>-n<n>.csv and .png. Penetration
p = 1 / (n + 1): n = 9 is 10 %.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from sumo_vring.analysis.platoon_ring import platoon_chart, platoon_point, plot_platoon_chart


def _axis(text: str) -> tuple[str, np.ndarray]:
    name, _, rng = text.partition("=")
    lo, hi, step = (float(x) for x in rng.split(":"))
    return name, np.round(np.arange(lo, hi + step / 2, step), 12)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--law", default="atc")
    p.add_argument("--n", type=int, default=9, help="humans between two CAVs")
    p.add_argument("--m", type=int, default=2, help="CAVs")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="PARAM=VALUE")
    p.add_argument("--x", help="PARAM=LO:HI:STEP")
    p.add_argument("--y", help="PARAM=LO:HI:STEP")
    p.add_argument("--out", type=Path, default=Path("out"))
    args = p.parse_args()
    values = {k: float(v) for k, v in (s.split("=", 1) for s in args.sets)}
    if not args.x:
        pt = platoon_point(args.law, args.n, args.m, values)
        print(json.dumps({"law": args.law, "m": args.m, "n": args.n, **values,
                          "ring_root": [pt.ring_root.real, pt.ring_root.imag], "ring_stable": pt.ring_stable,
                          "plant_stable": pt.plant_stable, "max_gain": pt.max_gain,
                          "string_stable": pt.string_stable}))
        return
    (xn, xs), (yn, ys) = _axis(args.x), _axis(args.y)
    chart = platoon_chart(args.law, args.n, args.m, (xn, yn), xs, ys, values)
    args.out.mkdir(parents=True, exist_ok=True)
    stem = args.out / f"platoon-{args.law}-M{args.m}-n{args.n}"
    with open(stem.with_suffix(".csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow([xn, yn, "ring_real", "max_gain", "string_stable"])
        for iy, vy in enumerate(ys):
            for ix, vx in enumerate(xs):
                w.writerow([vx, vy, chart.ring_real[iy, ix], chart.max_gain[iy, ix], bool(chart.string_stable[iy, ix])])
    import matplotlib
    matplotlib.use("Agg")
    ax = plot_platoon_chart(chart)
    ax[0].figure.savefig(stem.with_suffix(".png"), dpi=120)
    print(f"{stem}.csv, {stem}.png: ring stable {int(chart.ring_stable.sum())}/{chart.ring_real.size}, "
          f"string stable {int(chart.string_stable.sum())}/{chart.ring_real.size}")


if __name__ == "__main__":
    main()
