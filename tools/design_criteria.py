"""Which criterion for the speeds where no design is string stable ranks the measured settings as SUMO does
(docs/design.md, "The objective").

    python tools/design_criteria.py STUDY_DIR [STUDY_DIR ...] [--penetration 0.1] [--speeds V1,V2,..]

The study folders as :mod:`design_study_table` reads them (the first holds the 0 % baseline). For the baseline
(the humans only: a human in the CAV's place, |T_H|^(M+1)) and every setting, at the design's speeds v_k (each
an equal share of the driving time), with |G(i omega; v_k)| of one period (eq. ATC_H2TTF, on a dense grid):

* ``worst``: max_k sup |G| over [OMEGA_MIN, OMEGA_MAX] (1 - the worst margin: the objective before);
* ``g``: mean_k ln sup |G| over the same band (:func:`sumo_vring.design.search.growth`, the objective's);
* ``g_band``: the same with the supremum over periods of 1 to 4 minutes only (omega in [2 pi / 240, 2 pi / 60]);
* ``r``: sup over omega of mean_k ln |G(i omega; v_k)| (one frequency followed through every speed);
* ``own``: max_k sup |V_0 / V_L| = |G| / |T_H|^M, the CAV's own speed response to the vehicle ahead (which the
  period's gain sees only through T_H^M: a resonance at a high frequency, where |T_H|^M is small, is hidden);
  for a CAV that also reads the CAV ahead, its response to the leader with the CAV ahead held
  (:func:`sumo_vring.design.search.own_curve`, the design's bound);

and sup |G| per speed (a second table), beside the measured stopped vehicles / baseline and Δ throughput
(paired by seed, as the table's) and the CAVs' energy per km over the humans' in the same runs (the paper's
eq. (energy_consumption), mean of the per-seed ratios), then
Kendall's tau between each criterion and each measure (+1: the criterion orders the settings as SUMO does; a
smaller criterion should mean fewer stops and more throughput), over all rows and over the rows that keep
capacity (capacity slack >= 0: the design's constraint).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import design_study_table as dst  # noqa: E402

from sumo_vring.design import model, search  # noqa: E402

OMEGA = np.unique(np.concatenate([np.geomspace(search.OMEGA_MIN, 0.1, 600),
                                  np.linspace(0.1, search.OMEGA_MAX, 6000)]))
BAND = (2 * np.pi / 240.0, 2 * np.pi / 60.0)
CRITERIA = ("worst", "g", "g_band", "r")
HUMANS = "0 % CAVs (humans only)"


def criteria(c, humans, speeds: Sequence[float], sigma: float, m: int) -> dict[str, float]:
    """The criteria of the module docstring for candidate ``c`` (None: the humans only)."""
    logs = np.array([np.max([np.log(search.gain_curve(c, h, v, sigma, m, OMEGA)) for h in humans], axis=0)
                     for v in speeds])                          # [speeds, omega], the worst vType
    hum = np.array([np.max([np.log(search.gain_curve(None, h, v, sigma, m, OMEGA)) for h in humans], axis=0)
                    for v in speeds])                           # ln |T_H|^(M+1)
    band = (OMEGA >= BAND[0]) & (OMEGA <= BAND[1])
    own = logs - hum * m / (m + 1.0)
    # |G| / |T_H|^M includes the CAV ahead or the next CAV behind: the CAV's response to its leader alone
    if c is not None and (c.reads_ahead or c.reads_ring):
        own = np.log([np.max([search.own_curve(c, h, v, sigma, m, OMEGA) for h in humans], axis=0) for v in speeds])
    return {"worst": float(np.exp(logs.max())), "g": float(logs.max(axis=1).mean()),
            "g_band": float(logs[:, band].max(axis=1).mean()), "r": float(logs.mean(axis=0).max()),
            "own": float(np.exp(own.max())), "sups": np.exp(logs.max(axis=1))}


def cav_energy(runs) -> tuple[float, float | None] | None:
    """Mean ± 95 % half-width over the seeds of the CAVs' energy per km over the humans'."""
    vals = [float(r["energy_per_km_cav"]) / float(r["energy_per_km_human"]) for r in runs.values()
            if r.get("energy_per_km_cav") and r.get("energy_per_km_human")]
    return dst._mean_ci(vals) if vals else None


def main(argv: Sequence[str] | None = None) -> int:
    from scipy.stats import kendalltau
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("studies", nargs="+", type=Path)
    ap.add_argument("--penetration", type=float, default=0.1)
    ap.add_argument("--speeds", default=None, help="the design's speeds [m/s] (default: its probe)")
    args = ap.parse_args(argv)
    p, m = args.penetration, model.followers(args.penetration)
    studies = [dst.read_study(f) for f in args.studies]
    meta0, rows0 = studies[0]
    base_sc = model.load(meta0["scenario"])
    humans = model.humans(base_sc)
    v_max = max(h.v_max for h in humans)
    if args.speeds:
        speeds, how = model.parse_speeds(args.speeds, v_max), f"--speeds {args.speeds}"
    else:
        speeds, how = model.probe_speeds(base_sc, base_sc.duration, v_max)
    base = dst._by_seed(rows0, next(r["setting"] for r in rows0 if r["penetration"] == "0.0"), 0.0)
    rows = [(HUMANS, criteria(None, humans, speeds, 0.0, m), (1.0, None), (0.0, None), True, None)]
    for folder, (meta, srows) in zip(args.studies, studies):
        for tag, flags in dst.settings_of(meta, srows, p):
            sc = model.load(meta["scenario"], [*meta["overrides"], *flags])
            runs = dst._by_seed(srows, tag, p)
            c, _ = dst.candidate(sc, m)
            keeps = search.capacity_slack(c.policy(), humans) >= -1e-9
            cr = criteria(c, humans, speeds, float(sc.cav_type().law.sigma), m)
            rows.append((f"{folder.name}{' ' + tag if tag else ''}", cr, dst.stopped_ratio(runs, base),
                         dst.paired(runs, base, "throughput_veh_h", "diff"), keeps, cav_energy(runs)))
    print(f"penetration {p:g} (M = {m}), {len(base)} seeds; speeds: {how}: {', '.join(f'{v:g}' for v in speeds)}")
    print()
    print("| setting | keeps capacity | worst sup abs(G) | g | g_band (1-4 min) | r | CAV's own sup abs(V_0 / V_L) | "
          "stopped / baseline | Δ throughput [veh/h] | CAV energy / human energy |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, cr, st, dq, keeps, ce in rows:
        print(f"| `{name}` | {'yes' if keeps else 'no'} | {cr['worst']:.3f} | {cr['g']:+.4f} | {cr['g_band']:+.4f} | "
              f"{cr['r']:+.4f} | {cr['own']:.2f} | {dst._pm(st, 2)} | {dst._pm(dq, 0, True)} | {dst._pm(ce, 2)} |")
    print()
    print("sup abs(G) of one period per speed [m/s]:")
    print()
    print("| setting | " + " | ".join(f"{v:g}" for v in speeds) + " |")
    print("|---|" + "---|" * len(speeds))
    for name, cr, *_ in rows:
        print(f"| `{name}` | " + " | ".join(f"{x:.3f}" for x in cr["sups"]) + " |")
    print()
    print("| criterion | tau with stopped, all rows | tau with -Δ throughput, all rows | tau with stopped, capacity "
          "kept | tau with -Δ throughput, capacity kept |")
    print("|---|---|---|---|---|")
    for key in CRITERIA:
        cells = []
        for subset in (rows, [r for r in rows if r[4]]):
            x = [r[1][key] for r in subset]
            cells += [kendalltau(x, [r[2][0] for r in subset])[0], kendalltau(x, [-r[3][0] for r in subset])[0]]
        print(f"| `{key}` | {cells[0]:+.2f} | {cells[1]:+.2f} | {cells[2]:+.2f} | {cells[3]:+.2f} |")
    cavs = [r for r in rows if r[5] is not None]
    if len(cavs) >= 2:
        tau = kendalltau([r[1]["own"] for r in cavs], [r[5][0] for r in cavs])[0]
        print(f"\nKendall's tau of the CAV's own sup |V_0 / V_L| with its energy / the humans' over the {len(cavs)} "
              f"CAV settings: {tau:+.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
