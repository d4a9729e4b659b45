"""The measured table of docs/design.md ("Measured: the shipped highway at 10 %"): study rows beside the analysis.

    python tools/design_study_table.py STUDY_DIR [STUDY_DIR ...] [--penetration 0.1] [--speeds V1,V2,..]
                                       [--png FRONTIER.png]

Reads each study folder (``python -m sumo_vring.study``: ``study.json``, ``study.csv``, ``study_summary.csv``);
the first must hold the 0 % baseline (its ``penetration = 0`` rows). For every setting at ``--penetration``
(every study's, in order) it prints one markdown row:

* measured, over the seeds (mean ± the 95 % Student t half-width, as the study's summary): stopped vehicles
  (SUMO's tripinfo ``waitingCount >= 1``: vehicles that came to a stop at least once, the study's stop-and-go
  count) and, **paired by seed** with the baseline (seed s is the same SUMO seed, hence the same Poisson demand),
  their difference, mean(stopped) / mean(stopped_0) (:func:`stopped_ratio`; the baseline's count varies by a
  factor of 6 over seeds, so a mean of per-seed ratios would be ruled by its quietest seed), the ratios
  energy / energy_0 (the paper's eq. (energy) per km), fuel / fuel_0 (SUMO's,
  with ``--emissions``), the difference of throughput and of mean travel time, the live share of the connected
  vehicles, collisions;
* predicted by the design's model (:func:`sumo_vring.design.search.evaluate`, the period of one CAV and
  M = round((1 - p) / p) humans, eq. (ATC_H2TTF)), at the speeds the design linearises at: how many are string
  stable, the growth per period g (:func:`sumo_vring.design.search.growth`, the design's second criterion: the
  mean over the speeds of ln sup |G|), the worst head-to-tail gain sup |G| (1 - the worst margin) and its speed,
  plant stability, and the
  capacity slack min(h_H - h_CAV). A connected vehicle further behind than M is taken as the M-th (the period
  model has no vehicle beyond); the table says so.

``--png``: the frontier against issue 16 §5's targets, one point per setting (mean ± 95 % interval, paired by
seed): stopped vehicles / baseline (y) against the throughput difference (left panel) and against energy /
baseline (right panel), the targets dashed (stopped <= 0.5, throughput >= 0, energy <= 0.95), each point's
label its predicted string-stable speeds and growth per period.

Speeds: ``--speeds``, or the design's own probe (the first study's scenario as ``python -m sumo_vring.design``
runs it: without the study's ``--set``, its whole duration at 0 % CAVs).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from controllers import registry
from sumo_vring.design import model, search
from sumo_vring.study.store import t_quantile

#: the laws the design's period model covers (the rest are measured only)
DESIGN_LAWS = ("acc", "atc")
ROW_HEAD = ("| study folder, setting | CAV policy and gains | N | beta_B | stopped vehicles | Δ stopped (paired) | stopped / baseline | throughput [veh/h] | "
            "Δ throughput | travel time [s] | Δ travel time [s] | energy / baseline | fuel / baseline | live share | "
            "collisions | predicted: string stable speeds | predicted: growth per period g | "
            "predicted: worst sup abs(G) (v* [m/s]) | plant stable | "
            "capacity slack [m] |")


def _num(text: str) -> float | None:
    return None if text in ("", None) else float(text)


def _mean_ci(values: Sequence[float]) -> tuple[float, float | None]:
    v = np.asarray(values, dtype=float)
    if v.size < 2:
        return float(v.mean()), None
    return float(v.mean()), t_quantile(v.size) * float(v.std(ddof=1)) / math.sqrt(v.size)


def _pm(mc: tuple[float, float | None] | None, digits: int, signed: bool = False) -> str:
    if mc is None:
        return "-"
    mean, ci = mc
    fmt = f"{{:{'+' if signed else ''}.{digits}f}}"
    return fmt.format(mean) + ("" if ci is None else f" ± {ci:.{digits}f}")


def read_study(folder: Path) -> tuple[dict[str, Any], list[dict[str, str]]]:
    meta = json.loads((folder / "study.json").read_text())
    with open(folder / "study.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return meta, rows


def _by_seed(rows: Sequence[Mapping[str, str]], setting: str, p: float) -> dict[int, Mapping[str, str]]:
    return {int(r["seed"]): r for r in rows if r["setting"] == setting and r["penetration"] != ""
            and float(r["penetration"]) == p and r["status"] == "ok"}


def paired(runs: Mapping[int, Mapping[str, str]], base: Mapping[int, Mapping[str, str]], key: str,
           how: str) -> tuple[float, float | None] | None:
    """Mean ± 95 % half-width over the seeds both have of x_s / x0_s (``how = "ratio"``) or x_s - x0_s."""
    vals = []
    for s, r in runs.items():
        a, b = _num(r.get(key, "")), _num(base.get(s, {}).get(key, "")) if s in base else None
        if a is None or b is None or (how == "ratio" and b == 0.0):
            continue
        vals.append(a / b if how == "ratio" else a - b)
    return _mean_ci(vals) if vals else None


def _of_means(runs: Mapping[int, Mapping[str, str]], base: Mapping[int, Mapping[str, str]], key: str) -> float:
    """mean(x) / mean(x0) over the seeds both have."""
    seeds = [s for s in runs if s in base and _num(runs[s].get(key, "")) is not None]
    return (float(np.mean([_num(runs[s][key]) for s in seeds])) / float(np.mean([_num(base[s][key]) for s in seeds]))
            if seeds else float("nan"))


def stopped_ratio(runs, base) -> tuple[float, float | None] | None:
    """mean(stopped) / mean(stopped_0) over the paired seeds, = 1 + mean(Δ) / mean(stopped_0), with the 95 %
    half-width of the paired difference over mean(stopped_0) (the baseline's mean taken as fixed)."""
    d = paired(runs, base, "stopped_vehicles", "diff")
    if d is None:
        return None
    m0 = float(np.mean([_num(base[s]["stopped_vehicles"]) for s in runs if s in base]))
    return 1.0 + d[0] / m0, None if d[1] is None else d[1] / m0


def _plain(runs: Mapping[int, Mapping[str, str]], key: str) -> tuple[float, float | None] | None:
    vals = [v for v in (_num(r.get(key, "")) for r in runs.values()) if v is not None]
    return _mean_ci(vals) if vals else None


def settings_of(meta: Mapping[str, Any], rows: Sequence[Mapping[str, str]], p: float) -> list[tuple[str, list[str]]]:
    """(tag, the --set flags of the setting's grid values) in study order, at penetration p."""
    keys = list(meta["grid"])
    out: list[tuple[str, list[str]]] = []
    for r in rows:
        if r["penetration"] == "" or float(r["penetration"]) != p or any(t == r["setting"] for t, _ in out):
            continue
        out.append((r["setting"], [f"{k}={r[k]}" for k in keys]))
    return out


def humans_by_speed(gains: Mapping[tuple[float, str], float]) -> list[list[float]]:
    """:func:`sumo_vring.design.search.baseline`'s gains as [speeds, human vTypes] (for ``growth``)."""
    out: dict[float, list[float]] = {}
    for (v, _), g in gains.items():
        out.setdefault(v, []).append(g)
    return list(out.values())


def candidate(sc, m: int) -> tuple[search.Candidate, bool]:
    """The scenario's CAV as the design's Candidate, and whether its connected vehicle was moved to the M-th.
    A term with ``pick = "cav-ahead"`` (the 1st CAV ahead) is the design's beta_A; ``pick = "cav"`` with
    ``behind = 1`` (the next CAV behind) its beta_R; ``pick = "cav"`` with ``behind = K > 1`` reads the K-th CAV
    behind, K (M + 1) vehicles behind in the period model (hence moved to the M-th)."""
    cav = sc.cav_type()
    law, pol = cav.law, cav.law.policy
    gains = tuple(float(g) for g in getattr(law, "gains_behind", ()))
    beta_b, behind, beta_a, beta_r = 0.0, 0, 0.0, 0.0
    for g, pick, pos in zip(gains, cav.connected.picks, cav.connected.positions):
        if pick == "cav-ahead":
            if pos != 1 or beta_a:
                raise SystemExit(f"{sc.name}: the period model has one CAV ahead (behind = 1), not the {pos}-th")
            beta_a = g
        elif pick == "cav" and pos == 1 and g > 0.0:
            if beta_r:
                raise SystemExit(f"{sc.name}: the period model has one next CAV behind, not several terms on it")
            beta_r = g
        elif g > 0.0:
            if behind:
                raise SystemExit(f"{sc.name}: the period model has one connected vehicle behind, not several")
            beta_b, behind = g, int(pos) * (m + 1 if pick == "cav" else 1)
    clipped = behind > m
    return search.Candidate(pol.shape, float(pol.h_st), float(pol.h_go), float(pol.v_max), float(law.alpha),
                            float(law.beta), beta_b, float(getattr(law, "gamma", 0.0)), min(behind, m),
                            beta_a, beta_r), clipped


def predict(sc, speeds: Sequence[float], m: int) -> tuple[search.Design, bool]:
    c, clipped = candidate(sc, m)
    sigma = float(sc.cav_type().law.sigma)
    return search.evaluate(c, model.humans(sc), speeds, sigma, m), clipped


def frontier_figure(path: Path, points: Sequence[Mapping[str, Any]], title: str) -> None:
    """Stopped / baseline against Δ throughput and against energy / baseline, the §5 targets dashed."""
    from matplotlib.figure import Figure
    from sumo_vring.study.plots import OKABE_ITO
    fig = Figure(figsize=(11.0, 5.0))
    panels = ((fig.add_subplot(1, 2, 1), "d_throughput", "Δ throughput vs baseline [veh/h]  (right: more)", 0.0),
              (fig.add_subplot(1, 2, 2), "energy_ratio", "energy per km / baseline  (left: less)", 0.95))
    for ax, key, xlabel, target in panels:
        for i, pt in enumerate(points):
            (x, dx), (y, dy) = pt[key], pt["stopped_ratio"]
            n = len(OKABE_ITO) - 1          # past the palette's colours, the next round has another marker
            ax.errorbar([x], [y], xerr=[dx or 0.0], yerr=[dy or 0.0], fmt="osD^"[(i // n) % 4], ms=6, capsize=3,
                        color=OKABE_ITO[1 + i % n], label=pt["label"])
        ax.errorbar([0.0 if key == "d_throughput" else 1.0], [1.0], fmt="*", ms=12, color=OKABE_ITO[0],
                    label="0 % CAVs (baseline)")
        ax.axhline(0.5, color="grey", ls="--", lw=1)
        ax.axvline(target, color="grey", ls="--", lw=1)
        ax.set_xlabel(xlabel, fontsize=8)
        ax.set_ylabel("stopped vehicles / baseline  (down: fewer; target <= 0.5)", fontsize=8)
        ax.grid(alpha=0.3)
    handles, names = panels[0][0].get_legend_handles_labels()
    fig.legend(handles, names, fontsize=7, loc="lower center", ncol=2, frameon=False, columnspacing=1.0)
    fig.suptitle(title, fontsize=8)
    fig.subplots_adjust(bottom=0.16 + 0.035 * ((len(handles) + 1) // 2), top=0.9, wspace=0.25)
    fig.savefig(path, dpi=90)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("studies", nargs="+", type=Path)
    ap.add_argument("--penetration", type=float, default=0.1)
    ap.add_argument("--speeds", default=None, help="speeds of the prediction [m/s] (default: the design's probe)")
    ap.add_argument("--png", type=Path, default=None, help="also draw the frontier figure here")
    args = ap.parse_args(argv)
    p = args.penetration
    m = model.followers(p)
    studies = [read_study(f) for f in args.studies]
    meta0, rows0 = studies[0]
    base_sc = model.load(meta0["scenario"])
    v_max = max(h.v_max for h in model.humans(base_sc))
    if args.speeds:
        speeds, how = model.parse_speeds(args.speeds, v_max), f"--speeds {args.speeds}"
    else:
        speeds, how = model.probe_speeds(base_sc, base_sc.duration, v_max)
    base = _by_seed(rows0, next(r["setting"] for r in rows0 if r["penetration"] == "0.0"), 0.0)
    humans_gain = search.baseline(model.humans(base_sc), speeds, m)
    worst_h = max(humans_gain.items(), key=lambda kv: kv[1])
    print(f"penetration {p:g} (M = {m}); baseline: penetration 0 of {args.studies[0]}, seeds "
          f"{','.join(str(s) for s in sorted(base))}; prediction speeds: {how}: "
          f"{', '.join(f'{v:g}' for v in speeds)}")
    print()
    print(ROW_HEAD)
    print("|" + "---|" * (ROW_HEAD.count("|") - 1))
    print(f"| 0 % CAVs (baseline) | - | - | - | {_pm(_plain(base, 'stopped_vehicles'), 1)} | 0 | "
          f"1 | {_pm(_plain(base, 'throughput_veh_h'), 0)} | 0 | {_pm(_plain(base, 'mean_travel_time_s'), 1)} | 0 | 1 | 1 | "
          f"- | {sum(int(r['collisions']) for r in base.values())} | humans only: sup < 1 at "
          f"{sum(1 for g in humans_gain.values() if g < 1)} of {len(humans_gain)} | "
          f"{search.growth(humans_by_speed(humans_gain)):+.3f} | {worst_h[1]:.3f} "
          f"({worst_h[0][0]:g}) | - | - |")
    notes = []
    points: list[dict[str, Any]] = []
    for folder, (meta, rows) in zip(args.studies, studies):
        for tag, flags in settings_of(meta, rows, p):
            sc = model.load(meta["scenario"], [*meta["overrides"], *flags])
            runs = _by_seed(rows, tag, p)
            cav = sc.cav_type()
            name = f"{folder.name}{' ' + tag if tag else ''}"
            law, pol = cav.law, cav.law.policy
            in_space = registry.name_of(law) in DESIGN_LAWS
            beta_bs = "/".join(f"{g:g}" for g in getattr(cav.law, "gains_behind", (0.0,)))
            d, clipped = predict(sc, speeds, m) if in_space else (None, False)
            if in_space:
                gains = (f"{pol.shape} h_st={pol.h_st:g} h_go={pol.h_go:g}, alpha={law.alpha:g} beta={law.beta:g} "
                         f"gamma={getattr(law, 'gamma', 0.0):g}")
                c = d.candidate
                behind = (f"{c.behind if c.reads_behind else '-'} + CAV ahead" if c.reads_ahead else
                          f"{cav.connected.behind}") + (f" (as {m})" if clipped else "")
                w = d.worst
                predicted = (f"{d.stable_count} of {len(d.results)} | {d.growth:+.3f} | {w.gain:.3f} ({w.speed:g}) | "
                             f"{'yes' if d.plant_stable else 'no'} | {d.capacity_slack:.2f}")
                label = (f"N={behind}, beta_B={beta_bs}; predicted {d.stable_count}/{len(d.results)} stable, "
                         f"g {d.growth:+.3f}")
            else:   # a law the design's period model does not cover: measured only
                gains = f"{registry.name_of(law)} at " + " ".join(
                    f"{f.name}={getattr(law, f.name):g}" for f in dataclasses.fields(law)
                    if type(getattr(law, f.name)) in (int, float))
                behind, predicted = "-", "not a law of the design (acc, atc) | - | - | - | -"
                label = f"{registry.name_of(law)} at its defaults, outside the design's laws"
            if clipped:
                notes.append(f"{name}: connected vehicle {cav.connected.behind} behind, predicted as the {m}-th")
            print(f"| `{name}` | {gains} | {behind} | {beta_bs} | "
                  f"{_pm(_plain(runs, 'stopped_vehicles'), 1)} | "
                  f"{_pm(paired(runs, base, 'stopped_vehicles', 'diff'), 1, True)} | "
                  f"{_pm(stopped_ratio(runs, base), 2)} | "
                  f"{_pm(_plain(runs, 'throughput_veh_h'), 0)} | "
                  f"{_pm(paired(runs, base, 'throughput_veh_h', 'diff'), 0, True)} | "
                  f"{_pm(_plain(runs, 'mean_travel_time_s'), 1)} | "
                  f"{_pm(paired(runs, base, 'mean_travel_time_s', 'diff'), 1, True)} | "
                  f"{_pm(paired(runs, base, 'energy_per_km', 'ratio'), 3)} | "
                  f"{_pm(paired(runs, base, 'fuel_g_per_km', 'ratio'), 3)} | "
                  f"{_pm(_plain(runs, 'connected_live_share'), 3)} | "
                  f"{sum(int(r['collisions']) for r in runs.values())} | {predicted} |")
            ratio = stopped_ratio(runs, base)
            dq, er = paired(runs, base, "throughput_veh_h", "diff"), paired(runs, base, "energy_per_km", "ratio")
            if ratio and dq and er:
                points.append({"label": f"{name}: {label}",
                               "stopped_ratio": ratio, "d_throughput": dq, "energy_ratio": er})
    print(f"\nbaseline (0 % CAVs): energy {_pm(_plain(base, 'energy_per_km'), 1)} J/kg/km, fuel "
          f"{_pm(_plain(base, 'fuel_g_per_km'), 2)} g/km, stopped vehicles per seed "
          f"{', '.join(base[s]['stopped_vehicles'] for s in sorted(base))}")
    print("\nstudies: " + "; ".join(f"{f.name}: {m['scenario']} {' '.join('--set ' + o for o in m['overrides'])}"
                                     + "".join(f" --grid {k}={','.join(v)}" for k, v in m["grid"].items())
                                     for f, (m, _) in zip(args.studies, studies)))
    for n in notes:
        print(f"\n{n}")
    if args.png is not None:
        frontier_figure(args.png, points, f"CAV share {p:g}, {len(base)} seeds, paired with the 0 % baseline "
                                          f"(mean ± 95 % interval); targets of issue 16 §5 dashed")
        print(f"-> {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
