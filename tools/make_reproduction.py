"""Regenerate docs/reproduction.md: every paper claim the docs report, recomputed from fresh runs.

    python tools/make_reproduction.py [--out docs/reproduction.md] [--workers 2]
    python tools/make_reproduction.py --all-placements      # the full Fig. 1(b) check (165 runs, minutes)

Each claim is recomputed by calling the project's code: the batch engine (``sumo_vring.engines.batch``, equal to
SUMO to 1e-6 m, checked on this page) for simulations, SUMO (``sumo_vring.engines.single.simulate``) where the claim is
about SUMO, and ``sumo_vring.analysis`` for the linear analysis. Numbers are printed with a fixed number of
significant digits, so the page is a deterministic function of the code; ``tests/test_docs.py`` regenerates
it and fails when the committed page differs. The independent tasks run on a process pool (``--workers``).
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import math
import multiprocessing
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, Callable

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUT = ROOT / "docs" / "reproduction.md"

CHART_SIZE = 101          #: points per chart axis here (the chart CLI's default is 201)
RING_DURATION = 320.0     #: s; ring-human runs past its collision
GROWTH_PERTURBATION = -0.01   #: m/s, small enough to stay linear over the fit window
GROWTH_WINDOW = (100.0, 250.0)   #: s, past the transient, still linear
AMPLITUDE = 0.1           #: m/s of the sinusoidal lead speed (no saturation, smooth range policies)
#: Fig. 1(b) placements run here (followers counted 1..11 behind the lead): the three AVs next to each other
#: at every place, the paper's every-fourth vehicle and the widest spread
PLACEMENTS = ((1, 2, 3), (1, 6, 11), (9, 10, 11))
FOLLOWERS = 11
#: how "around 2-3 %" (ego) and "around 6-8 %" (CHV) are read: half a percentage point more either way
AROUND_EGO, AROUND_CHV = (1.5, 3.5), (5.5, 8.5)
N_MAX = 20                #: the longest chain of the savings study (n_behind = 1..20)
SUMO_CHECKED = ("fig5-acc", "fig5-atc")   #: presets also run on SUMO, compared step by step


# ----------------------------------------------------------------------------------------------------------
# formatting: fixed significant digits, so that the page is deterministic
def g(x: float, digits: int = 4) -> str:
    """x with ``digits`` significant digits (trailing zeros kept), '–' for NaN."""
    x = float(x)
    if math.isnan(x):
        return "–"
    if x == 0.0:
        return "0"
    text = f"{x:#.{digits}g}"
    if "e" in text:
        mant, exp = text.split("e")
        text = f"{mant.rstrip('.')} × 10^{int(exp)}"
    return text.rstrip(".")


def pct(x: float) -> str:
    return g(x, 3)


def verdict(ok: bool) -> str:
    return "holds" if ok else "does not hold"


# ----------------------------------------------------------------------------------------------------------
# tasks (top-level functions: they run in worker processes and return plain data)
def _min_speeds(result) -> list[float]:
    return [float(x) for x in np.nanmin(result.speed, axis=0)]


def _summary(r) -> dict[str, Any]:
    h = r.headway
    with np.errstate(invalid="ignore"):
        lo = np.min(np.where(np.isnan(h), np.inf, h), axis=0)
        hi = np.max(np.where(np.isnan(h), -np.inf, h), axis=0)
    return {"ids": list(r.ids), "roles": list(r.roles), "status": r.status, "collisions": r.collisions,
            "min_speed": _min_speeds(r), "energy": [float(x) for x in r.energy[-1]],
            "min_headway": [float(x) if np.isfinite(x) else math.nan for x in lo],
            "headway_range": [float(b - a) if np.isfinite(a) else math.nan for a, b in zip(lo, hi)]}


def task_presets() -> dict[str, Any]:
    """Figs. 1 and 5 on the batch engine (plus the N = 20 chain of Fig. 6, which shares Fig. 5's batch)."""
    from sumo_vring.engines import batch as be
    from sumo_vring.scenario import load_scenario

    runs = {"fig1a": load_scenario("fig1a"), "fig1b": load_scenario("fig1b"), "fig1c": load_scenario("fig1c"),
            "fig5-acc": load_scenario("fig5-acc"), "fig5-atc": load_scenario("fig5-atc"),
            "n20-acc": load_scenario("fig5-atc", [f"n_behind={N_MAX}", "cav.beta_b=0"]),
            "n20-atc": load_scenario("fig5-atc", [f"n_behind={N_MAX}"])}
    names, scs = list(runs), list(runs.values())
    out: dict[str, Any] = {}
    for batch in be.plan_batches(scs):
        res = be.simulate_batch([scs[i] for i in batch], record=True)
        for j, i in enumerate(batch):
            r = res.run(j)
            out[names[i]] = _summary(r)
            if names[i] in SUMO_CHECKED:
                out[names[i]]["trajectory"] = {"s": r.position, "v": r.speed}
    return out


def task_sumo() -> dict[str, Any]:
    """The presets of :data:`SUMO_CHECKED` on SUMO itself, to compare step by step with the batch engine."""
    from sumo_vring.engines.single import simulate
    from sumo_vring.scenario import load_scenario

    out = {}
    for name in SUMO_CHECKED:
        r = simulate(load_scenario(name), "sumo")
        out[name] = {"status": r.status, "energy": [float(x) for x in r.energy[-1]],
                     "trajectory": {"s": r.position, "v": r.speed}}
    return out


def _placement_scenario(places: tuple[int, ...]):
    from sumo_vring.scenario import load_scenario

    base = load_scenario("fig1b")
    raw = {"name": "fig1b-" + "-".join(map(str, places)), "duration": base.duration, "step": base.step,
           "v_star": base.v_star, "network": {"kind": "straight", "length": "auto"},
           "lead": {"accel": [list(p) for p in base.lead.accel]},
           "vehicles": [{"id": "lead", "role": "lead"}]}
    for k in range(1, FOLLOWERS + 1):
        av = k in places
        raw["vehicles"].append({"id": f"f{k}", "role": "AV" if av else "HV", "law": "acc" if av else "ovm"})
    from sumo_vring.scenario import Scenario
    return Scenario.from_dict(raw)


def task_placements(placements: tuple[tuple[int, ...], ...]) -> dict[str, Any]:
    """Fig. 1(b) with the three ACC vehicles at other places: the tail's minimum speed."""
    from sumo_vring.engines import batch as be

    rows = []
    for places in placements:
        res = be.simulate_batch([_placement_scenario(places)])
        rows.append({"places": list(places), "status": res.status[0], "tail_min": float(res.min_speed[0, -1]),
                     "lead_min": float(res.min_speed[0, 0])})
    return {"rows": rows}


def task_ring() -> dict[str, Any]:
    """ring-human: a 0.5 m/s and a 0.01 m/s perturbation side by side; the ring's rightmost root."""
    from sumo_vring.engines import batch as be
    from sumo_vring.analysis.roots import ring_rightmost_root
    from sumo_vring.scenario import load_scenario

    big = load_scenario("ring-human", [f"duration={RING_DURATION}"])
    small = load_scenario("ring-human", [f"duration={RING_DURATION}", f"perturbation.speed={GROWTH_PERTURBATION}"])
    res = be.simulate_batch([big, small], record=True)
    rb, rs = res.run(0), res.run(1)
    k300 = int(round(300.0 / big.step))
    v300 = rb.speed[k300]
    dev = rs.speed - rs.speed.mean(axis=1, keepdims=True)
    rms = np.sqrt((dev ** 2).mean(axis=1))
    m = (rs.time >= GROWTH_WINDOW[0]) & (rs.time <= GROWTH_WINDOW[1])
    rate = float(np.polyfit(rs.time[m], np.log(rms[m]), 1)[0])
    root = ring_rightmost_root([v.law for v in big.vehicles], rb.v_star)
    return {"n": len(big.vehicles), "v_star": float(rb.v_star), "lap": float(rb.road_length),
            "perturbation": float(big.perturbation.speed),
            "v300_min": float(v300.min()), "v300_max": float(v300.max()),
            "status": rb.status, "collisions": rb.collisions, "small_status": rs.status,
            "small_rms_max": float(rms[m].max()), "rate": rate, "root": [float(root.real), float(root.imag)]}


def task_energy_map() -> dict[str, Any]:
    """Fig. 6 left: the energy map (651 runs) on the batch engine."""
    from sumo_vring.energy_study import energy_map

    m = energy_map("batch", workers=1)
    return {"beta": m.beta.tolist(), "beta_b": m.beta_b.tolist(), "energy": m.ego_energy.tolist(),
            "min_headway": m.ego_min_headway.tolist(), "status": m.status.tolist(),
            "point_a": list(m.point_a), "point_b": list(m.point_b)}


def task_savings() -> dict[str, Any]:
    """Fig. 6 right: ATC-vs-ACC savings over N = 1..20 (40 runs, one padded batch)."""
    from sumo_vring.energy_study import savings

    s = savings("batch", workers=1)
    return {"n": s.n.tolist(), "ego_pct": s.ego_saving_pct.tolist(), "chv_pct": s.chv_saving_pct.tolist()}


def _steady_amplitude(t, v, omega, window):
    """Least-squares amplitude of v = c + a cos(wt) + b sin(wt) over the last ``window`` seconds."""
    m = t >= t[-1] - window
    basis = np.column_stack([np.ones(m.sum()), np.cos(omega * t[m]), np.sin(omega * t[m])])
    coef, *_ = np.linalg.lstsq(basis, v[m], rcond=None)
    return float(np.hypot(coef[1], coef[2]))


ACC_ALONE = {"name": "acc-alone",
             "vehicles": [{"id": "lead", "role": "lead"}, {"id": "av", "role": "AV", "law": "acc"}]}
#: (label, scenario, omega [rad/s], duration [s]) of the SUMO-vs-analysis amplitude runs
AMPLITUDE_CASES = (
    ("ACC alone (N = 0)", ACC_ALONE, 0.3, 150.0),
    ("fig1a: 11 humans", "fig1a", 0.58, 250.0),
)


def _gain(sc, omega: float, extra_delay: float) -> tuple[float, bool]:
    from sumo_vring.analysis.chain import chain_from_laws
    from sumo_vring.analysis.stability import analyse_chain

    followers = sc.vehicles[1:]
    ids = [v.id for v in followers]
    behind = [[ids.index(c) for c in v.connected] for v in followers]
    laws = [dataclasses.replace(v.law, **{"tau" if hasattr(v.law, "tau") else "sigma": v.law.delay + extra_delay})
            for v in followers]
    res = analyse_chain(chain_from_laws(laws, sc.v_star, behind=behind), omegas=[omega])
    return float(res.gain[0]), bool(res.string_stable)


def task_amplitude(case: int) -> dict[str, Any]:
    """SUMO with a sinusoidal lead: the tail/lead amplitude ratio against |G(i omega)| of the analysis."""
    from sumo_vring.engines.single import simulate
    from sumo_vring.scenario import Scenario, load_scenario, set_path

    label, scenario, omega, duration = AMPLITUDE_CASES[case]
    overrides = {"lead.accel": [[0.0, 0.0]], "lead.sine_amplitude": AMPLITUDE, "lead.sine_omega": omega,
                 "duration": duration}
    if isinstance(scenario, str):
        sc = load_scenario(scenario, [f"{k}={v}" for k, v in overrides.items()])
    else:
        raw = dict(scenario)
        for key, value in overrides.items():
            set_path(raw, key, value)
        sc = Scenario.from_dict(raw)
    r = simulate(sc, "sumo")
    window = 4 * 2 * np.pi / omega
    lead = _steady_amplitude(r.time, r.speed[:, 0], omega, window)
    tail = _steady_amplitude(r.time, r.speed[:, -1], omega, window)
    nominal, stable = _gain(sc, omega, 0.0)
    effective, _ = _gain(sc, omega, sc.step / 2)
    return {"label": label, "omega": omega, "duration": duration, "status": r.status, "lead": lead,
            "ratio": tail / lead, "nominal": nominal, "effective": effective, "string_stable": stable,
            "step": sc.step}


def task_v2x() -> dict[str, Any]:
    from sumo_vring.engines.single import simulate
    from sumo_vring.scenario import load_scenario

    r = simulate(load_scenario("v2x-lossy"), "array")
    return {"status": r.status, "missing": {k: float(v) for k, v in r.feedback_missing_s.items()},
            "duration": float(r.time[-1])}


def task_points() -> dict[str, Any]:
    """Fig. 7's points A-E, point A of Fig. 1(c), and the human root's multiplicity behind ACC (the paper's
    chart row, laws.PAPER_CHART)."""
    from sumo_vring.analysis.laws import law_chain, paper_chart, symbols
    from sumo_vring.analysis.presets import FIG7_POINTS
    from sumo_vring.analysis.roots import rightmost_roots
    from sumo_vring.analysis.chain import chain_dde
    from sumo_vring.analysis.stability import analyse

    pts = []
    for pt in FIG7_POINTS:
        r = analyse(law_chain("acc", 0, {**paper_chart("acc"), "beta": pt.x, "alpha": pt.y}))
        pts.append({"letter": pt.letter, "beta": pt.x, "alpha": pt.y, "expected": pt.regime, "regime": r.regime,
                    "root": list(r.rightmost_root), "max_gain": r.max_gain, "omega_peak": r.omega_peak,
                    "lf": r.low_frequency_index, "plant": r.plant_stable})
    p1c = symbols("atc", paper_chart("atc"))
    r = analyse(law_chain("atc", 10, paper_chart("atc")))
    fig1c = {"alpha": float(p1c["alpha"]), "beta": float(p1c["beta"]), "beta_b": float(p1c["beta_b"]),
             "kappa": float(p1c["kappa"]), "kappa_h": float(p1c["kappa_h"]), "root": list(r.rightmost_root),
             "max_gain": r.max_gain, "omega_peak": r.omega_peak, "plant": r.plant_stable, "string": r.string_stable}
    mult = []
    for n in (2, 4, 10):
        chain = law_chain("acc", n, paper_chart("acc")).linear_chain()
        roots, m = rightmost_roots(chain_dde(chain), 3, with_multiplicity=True)
        k = int(np.argmin(np.abs(roots - (-0.11814))))
        mult.append({"n": n, "root": float(roots[k].real), "mult": int(m[k])})
    return {"fig7": pts, "fig1c": fig1c, "mult": mult}


#: chart sets: (key, controller, plane, N values, fixed parameters, N values also counted with the paper's
#: plant-stability decomposition, which costs a second winding count per pixel)
CHART_SETS = (
    ("acc", "acc", ("beta", "alpha"), (0, 1, 2, 3, 4), (), ()),
    ("atc", "atc", ("beta", "alpha"), (1, 2, 3, 4), (), (2, 4)),
    ("atc_bb_0.1", "atc", ("beta", "beta_b"), (1, 2, 3, 4, 5), (("alpha", 0.1),), (2,)),
    ("tc", "tc", ("beta", "beta_b"), (1, 4, 7, 10), (), ()),
)
#: rough cpu seconds of one grid, for scheduling
CHART_COST = {"acc": 0.6, "atc": 0.8, "atc_bb": 0.45, "tc": 0.35, "decomposition": 1.0}


def task_charts(key: str, ns: tuple[int, ...]) -> dict[str, Any]:
    """String-stable area and centroid of some charts of a set; the decomposition's pixel counts where asked."""
    from sumo_vring.analysis.charts import STRING_STABLE, PLANT_UNSTABLE, classify, grid_values
    from sumo_vring.analysis.laws import law_chain, paper_chart
    from sumo_vring.analysis.presets import PLANES

    _, controller, plane, _, fixed, decomposed = next(c for c in CHART_SETS if c[0] == key)
    x = np.linspace(*PLANES[plane[0]], CHART_SIZE)
    y = np.linspace(*PLANES[plane[1]], CHART_SIZE)
    cell = (x[1] - x[0]) * (y[1] - y[0])
    xx, yy = np.meshgrid(x, y)
    rows = []
    for n in ns:
        chain = law_chain(controller, n, {**paper_chart(controller), **dict(fixed), **grid_values(plane, x, y)})
        grid = classify(chain, plane, x, y, paper_decomposition=n in decomposed)
        st = grid.classes == STRING_STABLE
        row = {"n": n, "area": float(st.sum() * cell),
               "cx": float(xx[st].mean()) if st.any() else math.nan,
               "cy": float(yy[st].mean()) if st.any() else math.nan,
               "x_min": float(xx[st].min()) if st.any() else math.nan}
        if grid.paper_classes is not None:
            extra = (grid.paper_classes == PLANT_UNSTABLE) & (grid.classes != PLANT_UNSTABLE)
            row["decomp_pixels"] = int(extra.sum())
            row["decomp_area"] = float(extra.sum() * cell)
        rows.append(row)
    return {"key": key, "controller": controller, "plane": list(plane), "fixed": [list(f) for f in fixed],
            "x": [float(x[0]), float(x[-1])], "y": [float(y[0]), float(y[-1])], "rows": rows}


def _chart_tasks() -> list[tuple[str, Callable, tuple, float]]:
    """One task per chart set; the expensive ones split in two."""
    tasks = []
    for key, _, _, ns, _, decomposed in CHART_SETS:
        unit = CHART_COST[key if key in CHART_COST else "atc_bb"]
        cost = lambda part: sum(unit + (CHART_COST["decomposition"] if n in decomposed else 0.0) for n in part)
        parts = [ns] if cost(ns) < 4.0 else [ns[: len(ns) // 2], ns[len(ns) // 2:]]
        tasks += [(f"charts_{key}_{i}", task_charts, (key, part), cost(part)) for i, part in enumerate(parts)]
    return tasks


def all_tasks(placements=PLACEMENTS) -> list[tuple[str, Callable, tuple, float]]:
    """(name, function, args, expected cpu seconds) of every task, for longest-first scheduling."""
    tasks = [("presets", task_presets, (), 3.0), ("ring", task_ring, (), 4.0), ("energy_map", task_energy_map, (), 4.0),
             ("savings", task_savings, (), 1.5),
             ("sumo", task_sumo, (), 2.5), ("v2x", task_v2x, (), 1.0), ("points", task_points, (), 1.0),
             ("placements", task_placements, (placements,), 1.0 * len(placements))]
    tasks += [(f"amplitude_{i}", task_amplitude, (i,), c[3] / 50.0) for i, c in enumerate(AMPLITUDE_CASES)]
    tasks += _chart_tasks()
    return sorted(tasks, key=lambda t: -t[3])


def _timed(fn: Callable, args: tuple) -> tuple[Any, tuple[float, float]]:
    started, cpu = time.perf_counter(), time.process_time()
    return fn(*args), (time.perf_counter() - started, time.process_time() - cpu)


def run_tasks(workers: int, placements=PLACEMENTS, timings: bool = False) -> dict[str, Any]:
    tasks = all_tasks(placements)
    if workers <= 1:
        done = {name: _timed(fn, args) for name, fn, args, _ in tasks}
    else:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            futures = {name: pool.submit(_timed, fn, args) for name, fn, args, _ in tasks}
            done = {}
            for name, future in futures.items():
                try:
                    done[name] = future.result()
                except Exception as exc:   # say which claim broke; the worker's traceback is chained
                    raise RuntimeError(f"make_reproduction: task {name!r} failed: {exc}") from exc
    if timings:
        for name, (_, (wall, cpu)) in sorted(done.items(), key=lambda kv: -kv[1][1][1]):
            print(f"{wall:7.2f} s wall {cpu:7.2f} s cpu  {name}", file=sys.stderr)
    return {name: result for name, (result, _) in done.items()}


# ----------------------------------------------------------------------------------------------------------
# the page
def _cell(text: str) -> str:
    """A table cell: a literal '|' (as in |G|) must not end the cell."""
    return text.replace("\\|", "|").replace("|", "\\|")


def _table(head: list[str], rows: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(map(_cell, head)) + " |", "|" + "|".join("---" for _ in head) + "|"]
    out += ["| " + " | ".join(map(_cell, r)) + " |" for r in rows]
    return out


def _claims(rows: list[tuple[str, str, str, bool]]) -> list[str]:
    return _table(["claim", "statement (the paper's; ours where marked)", "we measure", "verdict"],
                  [[a, b, c, verdict(ok)] for a, b, c, ok in rows])


def section_simulations(r: dict[str, Any]) -> list[str]:
    pr = r["presets"]
    out = ["## 1. Simulations: Figs. 1 and 5", "",
           "Minimum speed [m/s] of every vehicle over the 60 s run, lead first, batch engine "
           "(`python run_scenario.py fig1a fig1b fig1c fig5-acc fig5-atc` gives the same in each "
           "`summary.json`). The last columns are the energy w(t_f) [J/kg] and the minimum headway [m] of "
           "the ego CAV (vehicle `cav`).", ""]
    shown = ("fig1a", "fig1b", "fig1c", "fig5-acc", "fig5-atc")
    n = max(len(pr[k]["ids"]) for k in shown)
    head = ["preset", "lead"] + [str(k) for k in range(1, n)] + ["CAV energy", "CAV min headway"]
    rows = []
    for name in shown:
        e = pr[name]
        cells = [f"`{name}`"] + [g(x) for x in e["min_speed"]] + [""] * (n - len(e["min_speed"]))
        if "cav" in e["ids"]:
            i = e["ids"].index("cav")
            cells += [g(e["energy"][i]), g(e["min_headway"][i])]
        else:
            cells += ["–", "–"]
        rows.append(cells)
    out += _table(head, rows)
    ids1b = pr["fig1b"]["ids"]
    out += ["", "In `fig1b` the ACC vehicles are followers " + ", ".join(
        str(i) for i, v in enumerate(ids1b) if v.startswith("av")) + " (ids `av1`..`av3`).", ""]

    a, b, c = pr["fig1a"], pr["fig1b"], pr["fig1c"]
    b_ids = b["ids"]
    acc, atc = pr["fig5-acc"], pr["fig5-atc"]
    lead_a = a["min_speed"][0]
    mono = all(x > y for x, y in zip(a["min_speed"][1:], a["min_speed"][2:]))
    below = [v for v, m in zip(c["ids"][1:], c["min_speed"][1:]) if m < c["min_speed"][0]]
    diff = [y - x for x, y in zip(acc["min_speed"][1:], atc["min_speed"][1:])]
    i = acc["ids"].index("cav")
    w_acc, w_atc = acc["energy"][i], atc["energy"][i]
    saving = 100 * (w_acc - w_atc) / w_acc
    h_st = 5.0
    pl = sorted(r["placements"]["rows"] + [{"places": [i for i, v in enumerate(b_ids) if v.startswith("av")],
                                             "status": b["status"], "tail_min": b["min_speed"][-1],
                                             "lead_min": b["min_speed"][0]}], key=lambda x: -x["tail_min"])
    best = pl[0]
    all_ok = all(x["status"] == "ok" for x in pl)
    rows = [
        ("Fig. 1(a): human drivers are string unstable", "the tail vehicle brakes noticeably more than the lead",
         f"tail minimum {g(a['min_speed'][-1])} m/s, lead {g(lead_a)} m/s", a["min_speed"][-1] < lead_a - 1.0),
        ("Fig. 1(a): amplification along the chain", "HVs reduce their speed more the farther they are from the lead",
         "minimum speeds fall at every vehicle" if mono else "minimum speeds do not fall at every vehicle", mono),
        ("Fig. 1(b): 25 % ACC vehicles", "the tail vehicle brakes as much as the lead vehicle and not more",
         f"tail minimum {g(b['min_speed'][-1])} m/s, {g(b['min_speed'][0] - b['min_speed'][-1], 3)} m/s below "
         f"the lead", b["min_speed"][-1] >= b["min_speed"][0] - 0.05),
        ("Fig. 1(b), other placements of the three AVs (ours)", "no placement of the three ACC vehicles lets the "
         "tail brake only as much as the lead",
         f"best of the {len(pl)} placements below: followers {', '.join(map(str, best['places']))}, tail minimum "
         f"{g(best['tail_min'])} m/s against the lead's {g(best['lead_min'])}",
         best["tail_min"] < best["lead_min"] - 0.05 and all_ok),
        ("Fig. 1(c): ATC, N = 10", "each vehicle including the CHV brakes less than the lead vehicle",
         f"{len(below)} of {len(c['ids']) - 1} followers brake below the lead's {g(c['min_speed'][0])} m/s; "
         f"the CHV to {g(c['min_speed'][-1])} m/s", not below),
        ("Fig. 5: ATC against ACC", "ATC results in less speed reduction for the whole vehicle chain",
         f"every follower's minimum speed is higher with ATC, by {g(min(diff), 3)} to {g(max(diff), 3)} m/s"
         if min(diff) > 0 else
         f"the minimum speed of some follower is lower with ATC (by up to {g(-min(diff), 3)} m/s)",
         min(diff) > 0),
        ("Fig. 5: the CAV's headway", "the headway of the CAV executing ATC fluctuates more than that for ACC",
         f"headway range (max - min) {g(atc['headway_range'][i], 3)} m with ATC, {g(acc['headway_range'][i], 3)} m "
         "with ACC", atc["headway_range"][i] > acc["headway_range"][i]),
        ("Fig. 5: safety", "it does not compromise safety, the vehicle is still far from collision",
         f"CAV minimum headway {g(acc['min_headway'][i], 3)} m (ACC), {g(atc['min_headway'][i], 3)} m (ATC); "
         f"criterion: above the standstill headway h_st = {g(h_st, 1)} m", min(atc["min_headway"][i],
                                                                              acc["min_headway"][i]) > h_st),
        ("Fig. 5: energy of the ego CAV, N = 10", "ATC saves around 2-3 % energy for the ego CAV (N ≥ 5)",
         f"w_0(t_f) = {g(w_acc)} J/kg (ACC), {g(w_atc)} J/kg (ATC): {pct(saving)} % less; criterion for "
         f"\"around 2-3 %\": {AROUND_EGO[0]}-{AROUND_EGO[1]} %", AROUND_EGO[0] <= saving <= AROUND_EGO[1]),
    ]
    out += _claims(rows)
    out += ["", f"Fig. 1(b) with the three ACC vehicles at other places (followers counted from 1 behind the lead). "
            f"To keep this page fast it runs {len(pl)} of the 165 placements: the paper's every fourth vehicle, "
            "all three first, all three last, the widest spread. `python tools/make_reproduction.py "
            "--all-placements` runs all 165 and prints the best (a few minutes; it writes nothing).", ""]
    out += _table(["AV followers", "tail minimum speed [m/s]", "status"],
                  [[", ".join(map(str, x["places"])), g(x["tail_min"]), x["status"]] for x in pl])
    return out


def section_ring(r: dict[str, Any]) -> list[str]:
    x = r["ring"]
    re_, im_ = x["root"]
    rel = abs(x["rate"] - re_) / abs(re_)
    col = x["collisions"][0] if x["collisions"] else None
    out = ["## 2. `ring-human`: 22 human drivers on a ring", "",
           f"{x['n']} OVM drivers on the {g(x['lap'], 5)} m ring at the v* = {g(x['v_star'])} m/s equilibrium, "
           f"batch engine, {g(RING_DURATION, 3)} s.", ""]
    rows = [
        ("ring instability (ours), eq. (ring_chareq)", f"{x['n']} string-unstable human drivers on a ring are "
         "unstable: the rightmost root of G(s) = 1 has Re s > 0",
         f"rightmost ring root {g(re_)} ± {g(im_)}i 1/s", re_ > 0),
        ("linear growth (ours)", "a small perturbation grows at the rate Re(s) of the rightmost ring root",
         f"{g(GROWTH_PERTURBATION, 2)} m/s perturbation: rms speed deviation grows at {g(x['rate'])} 1/s over "
         f"t = {g(GROWTH_WINDOW[0], 3)}..{g(GROWTH_WINDOW[1], 3)} s (rms below {g(x['small_rms_max'], 2)} m/s), "
         f"{pct(100 * rel)} % from Re(s); criterion: within 10 %", rel < 0.10),
        ("stop-and-go (ours)", "the perturbation grows into stop-and-go within 300 s",
         f"{g(x['perturbation'], 2)} m/s perturbation: at t = 300 s speeds span {g(x['v300_min'], 3)} to "
         f"{g(x['v300_max'], 3)} m/s, {g(x['v_star'] - x['v300_min'], 3)} m/s below v* at the slowest",
         x["v300_min"] < 0.5 * x["v_star"]),
        ("no collision avoidance (ours)", "left longer, the OVM ring ends in a collision (V = 0 below h_st "
         "does not prevent one)",
         f"collision at t = {g(col['time'], 5)} s: `{col['vehicle']}` into `{col['leader']}`" if col
         else "no collision within the run", col is not None),
    ]
    return out + _claims(rows)


def section_energy(r: dict[str, Any]) -> list[str]:
    e = {**r["energy_map"], **r["savings"]}
    beta, bb = np.array(e["beta"]), np.array(e["beta_b"])
    w = np.array(e["energy"], dtype=float)
    h = np.array(e["min_headway"], dtype=float)
    status = np.array(e["status"], dtype=object)
    ia = (int(np.argmin(np.abs(beta - e["point_a"][0]))), int(np.argmin(np.abs(bb - e["point_a"][1]))))
    ib = (int(np.argmin(np.abs(beta - e["point_b"][0]))), int(np.argmin(np.abs(bb - e["point_b"][1]))))
    wa, wb = w[ia], w[ib]
    row_b = w[ib[0]]
    falls_b = bool(np.all(np.diff(row_b) < 0))
    step_falls = np.all(np.diff(w, axis=1) < 0, axis=1)
    overall = w[:, -1] < w[:, 0]
    beta_step = next((float(beta[k]) for k in range(len(beta)) if step_falls[k:].all()), math.nan)
    beta_overall = next((float(beta[k]) for k in range(len(beta)) if overall[k:].all()), math.nan)
    rising = beta[~overall]
    imax, imin = np.unravel_index(np.nanargmax(w), w.shape), np.unravel_index(np.nanargmin(w), w.shape)
    hmin = np.unravel_index(np.nanargmin(h), h.shape)
    n_coll = int(np.sum(status != "ok"))
    out = ["## 3. Fig. 6: energy map and savings", "",
           f"Batch engine, the `fig5-atc` chain (N = 10): beta in [{g(beta[0], 1)}, {g(beta[-1], 1)}] step "
           f"{g(beta[1] - beta[0], 1)} × beta_B in [{g(bb[0], 1)}, {g(bb[-1], 1)}] step {g(bb[1] - bb[0], 1)} 1/s "
           f"(the Appendix table's contour resolution), {w.size} runs, as `python -m sumo_vring.energy_study --out DIR` "
           f"writes them. Point A = ACC (beta, beta_B) = ({g(e['point_a'][0], 2)}, {g(e['point_a'][1], 1)}), "
           f"point B = ATC ({g(e['point_b'][0], 2)}, {g(e['point_b'][1], 2)}) 1/s.", ""]
    rows = [
        ("points A and B", "ATC (B) uses less energy than ACC (A)",
         f"A {g(wa, 5)}, B {g(wb, 5)} J/kg ({pct(100 * (wa - wb) / wa)} % less); the map spans "
         f"{g(w[imin])} to {g(w[imax])} J/kg", wb < wa),
        ("energy along beta_B at the table's beta", "increasing beta_B leads to a lower energy level",
         f"at beta = {g(beta[ib[0]], 2)} the energy falls at every step of beta_B" if falls_b
         else f"at beta = {g(beta[ib[0]], 2)} the energy does not fall at every step", falls_b),
        ("energy along beta_B, whole map", "increasing beta_B leads to a lower energy level",
         f"falls at every step for beta ≥ {g(beta_step, 2)}, from beta_B = 0 to {g(bb[-1], 1)} for beta ≥ "
         f"{g(beta_overall, 2)} 1/s; rises for beta ≤ {g(rising.max(), 2) if rising.size else '–'}, to "
         f"{g(w[imax])} J/kg at ({g(beta[imax[0]], 2)}, {g(bb[imax[1]], 2)})", not rising.size),
        ("safety on the map", "choose beta_B small enough to maintain a safe headway",
         f"{n_coll} of {w.size} runs collide; CAV minimum headway {g(h[ia], 3)} m at A, {g(h[ib], 3)} m at B, "
         f"smallest {g(h[hmin], 3)} m at ({g(beta[hmin[0]], 2)}, {g(bb[hmin[1]], 2)})", n_coll == 0),
    ]
    out += _claims(rows)

    n = np.array(e["n"])
    ego, chv = np.array(e["ego_pct"], dtype=float), np.array(e["chv_pct"], dtype=float)
    out += ["", "Savings of ATC (B) over ACC (A), 100 (w_ACC - w_ATC) / w_ACC [%], of the ego CAV and of the "
            "CHV N vehicles behind it (`savings.csv`):", ""]
    out += _table(["N"] + [str(k) for k in n],
                  [["ego [%]"] + [pct(x) for x in ego], ["CHV [%]"] + [pct(x) for x in chv]])
    ego5 = (n >= 5) & np.isfinite(ego)
    off_ego = [int(k) for k in n[ego5] if not AROUND_EGO[0] <= ego[n == k][0] <= AROUND_EGO[1]]
    chv14 = (n >= 14) & np.isfinite(chv)
    off_chv = [int(k) for k in n[chv14] if not AROUND_CHV[0] <= chv[n == k][0] <= AROUND_CHV[1]]
    fin = np.isfinite(chv)
    trend = bool(np.all(np.diff(chv[fin]) > 0))
    n20a, n20b = r["presets"]["n20-acc"], r["presets"]["n20-atc"]
    crash = n20a["collisions"][0] if n20a["collisions"] else None
    rows = [
        ("ego CAV", "ATC consistently saves around 2-3 % energy for the ego CAV if N ≥ 5",
         f"{pct(np.nanmin(ego[ego5]))} to {pct(np.nanmax(ego[ego5]))} % for N ≥ 5; "
         f"outside {AROUND_EGO[0]}-{AROUND_EGO[1]} % at N = "
         f"{', '.join(map(str, off_ego)) or 'none'}", not off_ego),
        ("CHV", "the CHV saves around 6-8 % if N ≥ 14",
         f"{pct(np.nanmin(chv[chv14]))} to {pct(np.nanmax(chv[chv14]))} % for N ≥ 14; "
         f"outside {AROUND_CHV[0]}-{AROUND_CHV[1]} % at N = "
         f"{', '.join(map(str, off_chv)) or 'none'}", not off_chv),
        ("CHV trend", "the farther the CHV is from the CAV, the more energy it saves",
         "the CHV saving rises with N at every step" if trend else "the CHV saving does not rise monotonically "
         "with N", trend),
        (f"N = {N_MAX}", f"Fig. 6 (right) shows both savings up to N = {N_MAX}",
         (f"with ACC the {N_MAX}-human chain collides: `{crash['vehicle']}` into `{crash['leader']}` at "
          f"t = {g(crash['time'], 4)} s, so N = {N_MAX} has no ACC energy (`–`, empty cells in `savings.csv`); "
          f"with ATC: {n20b['status']}") if crash
         else f"ACC: {n20a['status']}, ATC: {n20b['status']}", crash is None),
    ]
    out += [""] + _claims(rows)
    out += ["", "Possible sources of the differences: the paper gives neither the road length nor the initial "
            "positions; the quadratic F_H is held at v_max past h_go here (`controllers/policies.py`); the energy "
            "integral uses the realised acceleration with the trapezoid rule per step; the figure's beta_B may not "
            "be exactly the table's 0.2 1/s. The map's shape and the sizes of the savings agree with the paper, "
            "the details for each N do not."]
    return out


def section_charts(r: dict[str, Any]) -> list[str]:
    p = r["points"]
    out = ["## 4. Stability charts: Figs. 7 and 8", "",
           "Linear analysis (`sumo_vring.analysis`), Appendix-table parameters with the chart row's kappa = 0.6, "
           "kappa_H = 0.7 1/s.", "",
           "Fig. 7's points (ACC, N = 0; the paper shows the points but not their coordinates: ours are picked from "
           "the computed classification, each 3 × 3 neighbourhood at ±0.05 1/s in the same regime, as "
           "`python -m sumo_vring.analysis preset fig7` marks them):", ""]
    rows = []
    for q in p["fig7"]:
        re_, im_ = q["root"]
        root = f"{g(re_)} ± {g(im_)}i" if im_ > 0 else g(re_)
        show = q["plant"]
        rows.append([q["letter"], f"({g(q['beta'], 2)}, {g(q['alpha'], 2)})", q["regime"], root,
                     (f"{g(q['max_gain'], 3)} ({g(q['omega_peak'], 3)})" if q["regime"] != "string stable"
                      else "< 1") if show else "", g(q["lf"], 3) if show else "",
                     verdict(q["regime"] == q["expected"])])
    out += _table(["point", "(beta, alpha) [1/s]", "regime", "rightmost root [1/s]",
                   "max |G| (omega_peak [rad/s])", "(ln G)''(0) [s²]", "in the paper's regime"], rows)
    f = p["fig1c"]
    re_, im_ = f["root"]
    out += ["", f"Point A of Fig. 1(c) (ATC, alpha = {g(f['alpha'], 1)}, beta = {g(f['beta'], 1)}, "
            f"beta_B = {g(f['beta_b'], 1)} 1/s, N = 10): plant {'stable' if f['plant'] else 'unstable'} "
            f"(rightmost root {g(re_, 3)} ± {g(im_, 3)}i 1/s), string {'stable' if f['string'] else 'unstable'} "
            f"(max |G| = {g(f['max_gain'], 3)} at {g(f['omega_peak'], 3)} rad/s).", ""]

    c: dict[str, Any] = {}
    for name, part in sorted(r.items()):
        if name.startswith("charts_"):
            c.setdefault(part["key"], {**part, "rows": []})["rows"].extend(part["rows"])
    for entry in c.values():
        entry["rows"].sort(key=lambda row: row["n"])
    first = c["acc"]
    out += [f"String-stable area [1/s²] and its centroid (beta, y) on {CHART_SIZE} × {CHART_SIZE} grids "
            f"(the chart CLI's default is 201 × 201; halving the resolution moves the areas by about 0.002 1/s²), "
            f"beta and alpha in [{g(first['x'][0], 1)}, {g(first['x'][1], 2)}], beta_B in "
            f"[{g(c['tc']['y'][0], 1)}, {g(c['tc']['y'][1], 2)}] 1/s:", ""]

    def cell(row):
        if row["area"] == 0:
            return "0"
        return f"{g(row['area'], 3)} ({g(row['cx'], 3)}, {g(row['cy'], 3)})"

    def by_n(key):
        return {row["n"]: row for row in c[key]["rows"]}

    ns = (0, 1, 2, 3, 4)
    table_rows = []
    for key, label in (("acc", "ACC (beta, alpha)"), ("atc", "ATC (beta, alpha)"),
                       ("atc_bb_0.1", "ATC (beta, beta_B), alpha = 0.1")):
        rows_n = by_n(key)
        table_rows.append([label] + [cell(rows_n[n]) if n in rows_n else "" for n in ns])
    out += _table(["chart"] + [f"N={n}" for n in ns], table_rows)

    acc, atc = by_n("acc"), by_n("atc")
    acc_areas = [acc[n]["area"] for n in ns]
    shrinks = all(x > y for x, y in zip(acc_areas, acc_areas[1:]))
    first_shrink = next(n for n in ns if all(acc[k]["area"] > acc[k + 1]["area"] for k in range(n, 4)))
    moves = all(acc[n]["cx"] < acc[n + 1]["cx"] for n in range(4))
    atc_ns = (1, 2, 3, 4)
    atc_shrinks = all(atc[n]["area"] > atc[n + 1]["area"] for n in (1, 2, 3))
    faster = atc[4]["area"] / atc[1]["area"] < acc[4]["area"] / acc[1]["area"]
    lower = all(atc[n]["cy"] < acc[n]["cy"] for n in atc_ns)
    bb = by_n("atc_bb_0.1")
    gone = bb[4]["area"] == 0 and bb[5]["area"] == 0
    tc = by_n("tc")
    tc_alive = tc[10]["area"] > 0
    tc_larger = all(tc[n]["area"] > bb[n]["area"] for n in (1, 4))
    rows = [
        ("ACC region moves (Fig. 8, row 1)", "it shifts towards large gains as N grows",
         f"centroid beta {', '.join(g(acc[n]['cx'], 3) for n in ns)} for N = 0..4; smallest string-stable beta "
         f"{g(acc[0]['x_min'], 2)} → {g(acc[4]['x_min'], 3)} 1/s", moves),
        ("ACC region shrinks", "the string stable region shrinks as the number of vehicles increases",
         f"area {', '.join(g(a, 3) for a in acc_areas)} for N = 0..4: it shrinks only from N = {first_shrink} on in "
         "this window (part of the later decrease is clipping at beta = 2)", shrinks),
        ("ATC region (row 2)", "it shrinks faster",
         f"area {', '.join(g(atc[n]['area'], 3) for n in atc_ns)} for N = 1..4 (ACC: "
         f"{', '.join(g(acc[n]['area'], 3) for n in atc_ns)}): from N = 1 to 4 it falls by a factor "
         f"{g(atc[1]['area'] / atc[4]['area'], 2) if atc[4]['area'] else 'inf'} (ACC: "
         f"{g(acc[1]['area'] / acc[4]['area'], 2)})" + ("" if atc_shrinks else ", though, like ACC's, it grows "
                                                        "from N = 1 to 2"), faster),
        ("ATC region (row 2)", "but is located at lower alpha gains",
         f"centroid alpha {', '.join(g(atc[n]['cy'], 2) for n in atc_ns)} (ACC: "
         f"{', '.join(g(acc[n]['cy'], 2) for n in atc_ns)}) for N = 1..4", lower),
        ("ATC (beta, beta_B) at fixed small alpha = 0.1 (row 3)", "the string stable region disappears (see N = 4)",
         f"area {', '.join(g(bb[n]['area'], 3) for n in sorted(bb))} for N = {', '.join(map(str, sorted(bb)))}",
         gone),
        ("TC (row 4)", "the region does not vanish even for N = 10 HVs",
         f"area {', '.join(g(tc[n]['area'], 3) for n in sorted(tc))} for N = {', '.join(map(str, sorted(tc)))}; "
         f"centroid ({g(tc[10]['cx'], 2)}, {g(tc[10]['cy'], 2)}) at N = 10", tc_alive),
        ("TC against ATC", "significantly larger than that of ATC",
         "TC area / ATC (alpha = 0.1) area: " + ", ".join(f"{g(tc[n]['area'] / bb[n]['area'], 3)} (N = {n})"
                                                         for n in (1, 4) if bb[n]['area'] > 0)
         + ("; ATC has none at N = 4" if bb[4]["area"] == 0 else ""), tc_larger),
    ]
    out += [""] + _claims(rows)

    out += ["", "Eq. (ATC_plant_stability_decomposition) against the whole chain: the pixels the paper's first "
            "line (ego alone and humans plant stable, then the virtual ring) calls plant unstable but whose whole "
            "chain is plant stable. The chain's characteristic function is D_F D_H^N (1 - T_B Gamma), so the roots "
            "of D(T_B) are not roots of the chain when beta_B ≠ 0: the decomposition is sufficient, not necessary. "
            f"Counted on the {CHART_SIZE} × {CHART_SIZE} grids (area = pixels × cell):", ""]
    rows = []
    for key, label in (("atc", "ATC (beta, alpha)"), ("atc_bb_0.1", "ATC (beta, beta_B), alpha = 0.1")):
        for row in c[key]["rows"]:
            if "decomp_pixels" in row:
                rows.append([label, str(row["n"]), str(row["decomp_pixels"]), g(row["decomp_area"], 3)
                             if row["decomp_pixels"] else "0"])
    out += _table(["chart", "N", "pixels", "area [1/s²]"], rows)
    extra = sum(int(row[2]) for row in rows)
    out += ["", *_claims([("eq. (ATC_plant_stability_decomposition)", "plant stability requires both the plant "
                           "stability of the associated vehicle control setup and of the virtual ring",
                           f"{extra} pixels above are plant stable although the ego alone (D(T_B)) is not: "
                           "necessary only when beta_B = 0" if extra else "no pixel differs", extra == 0)])]
    m = p["mult"]
    out += ["", "For ACC (beta_B = 0) both agree; the human root " + g(m[0]["root"], 5) + " 1/s is a root of "
            "multiplicity N of the chain: " + ", ".join(f"multiplicity {x['mult']} at N = {x['n']}" for x in m) + "."]
    return out


def section_engines(r: dict[str, Any]) -> list[str]:
    out = ["## 5. SUMO, the batch engine and the analysis", ""]
    rows = []
    for name in SUMO_CHECKED:
        su, ba = r["sumo"][name], r["presets"][name]
        ds = float(np.max(np.abs(su["trajectory"]["s"] - ba["trajectory"]["s"])))
        dv = float(np.max(np.abs(su["trajectory"]["v"] - ba["trajectory"]["v"])))
        dw = max(abs(x - y) / y for x, y in zip(su["energy"], ba["energy"]) if y > 0)
        ok = ds < 1e-6 and dv < 1e-9 and dw < 1e-9 and su["status"] == ba["status"]
        steps = len(su["trajectory"]["s"])
        rows.append((f"`{name}` on SUMO and on the batch engine (ours)",
                     "the batch engine is the same model as the SUMO loop",
                     f"{steps} steps: every position within 1e-6 m, every speed within 1e-9 m/s, every energy "
                     "within 1e-9 relative" if ok else
                     f"positions differ by up to {g(ds, 2)} m, speeds {g(dv, 2)} m/s, energies {g(dw, 2)} relative",
                     ok))
    out += _claims(rows)
    amp = [r[f"amplitude_{i}"] for i in range(len(AMPLITUDE_CASES))]
    out += ["", f"A lead speed carrying a small sinusoid ({g(AMPLITUDE, 1)} m/s) on SUMO: in steady state the "
            "tail's speed amplitude over the lead's, against |G(i omega)| of the linearised chain (laws linearised "
            "at v* = 20 m/s, kappa = 0.6, kappa_H = 0.6928 1/s) with the nominal delays and with the effective "
            "delays tau + dt/2, sigma + dt/2 (the zero-order hold of the step delays the command by dt/2 on "
            "average). `tests/test_sim_vs_analysis.py` checks the same for the ATC virtual ring (`fig5-atc`) and "
            "CCC (`ccc`) chains.", ""]
    rows = []
    for a in amp:
        rows.append([a["label"], g(a["omega"], 3), g(a["ratio"], 5), g(a["nominal"], 5),
                     pct(100 * abs(a["ratio"] / a["nominal"] - 1)), g(a["effective"], 5),
                     g(100 * abs(a["ratio"] / a["effective"] - 1), 2)])
    out += _table(["chain", "omega [rad/s]", "SUMO tail/lead", "|G| nominal", "off [%]",
                   "|G| effective", "off [%]"], rows)
    worst = max(abs(a["ratio"] / a["effective"] - 1) for a in amp)
    better = all(abs(a["ratio"] / a["effective"] - 1) < abs(a["ratio"] / a["nominal"] - 1) for a in amp)
    out += ["", *_claims([
        ("string stability, eq. (string_stability)", "|G(i omega)| is the amplification of speed fluctuations "
         "from head to tail", f"SUMO's measured ratio equals |G| with the effective delays within "
         f"{pct(100 * worst)} % (criterion: 3 %)", worst < 0.03),
        ("the zero-order hold (ours)", "(the paper's model is continuous)",
         "the effective delays fit better than the nominal ones in every case" if better
         else "the effective delays do not fit better in every case", better),
    ])]
    v = r["v2x"]
    miss = ", ".join(f"`{k}` {g(s, 3)} s" for k, s in v["missing"].items())
    out += ["", f"`v2x-lossy` (Fig. 5 right over a lossy V2X link, seed 1): time without feedback {miss} of the "
            f"{g(v['duration'], 2)} s run (status {v['status']})."]
    return out


def render(results: dict[str, Any]) -> str:
    head = ["# Reproduction of the paper's claims", "",
            "<!-- Generated by tools/make_reproduction.py from fresh runs. Do not edit: run "
            "`bash dev.sh python tools/make_reproduction.py`. tests/test_docs.py fails when this page is stale. -->",
            "",
            "Every number on this page is recomputed from fresh runs by `tools/make_reproduction.py` (about 40 s of "
            "CPU time on 2 worker processes, see docs/benchmarks.md), with the Appendix table's parameters. Simulations use the batch engine "
            "(`sumo_vring.engines.batch`), which equals the SUMO co-simulation to 1e-6 m (section 5 checks it); "
            "section 5 uses SUMO itself. The paper's statement stands beside our number; a verdict \"does not "
            "hold\" is reported, not tuned away. Rows marked \"(ours)\" check claims of this project's docs, not "
            "of the paper. Smaller grids than the paper's are said where used.", ""]
    parts = [head, section_simulations(results), [""], section_ring(results), [""], section_energy(results), [""],
             section_charts(results), [""], section_engines(results)]
    return "\n".join(line for part in parts for line in part).rstrip() + "\n"


def all_placements(workers: int) -> None:
    places = tuple(itertools.combinations(range(1, FOLLOWERS + 1), 3))
    chunks = [places[i::max(1, workers)] for i in range(max(1, workers))]
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=max(1, workers), mp_context=ctx) as pool:
        rows = [row for f in [pool.submit(task_placements, c) for c in chunks] for row in f.result()["rows"]]
    best = max(rows, key=lambda x: x["tail_min"])
    print(f"{len(rows)} placements: best tail minimum speed {g(best['tail_min'])} m/s with AVs at followers "
          f"{best['places']}; lead {g(best['lead_min'])} m/s")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="where to write the page (default %(default)s)")
    ap.add_argument("--workers", type=int, default=2, help="processes (default %(default)s)")
    ap.add_argument("--timings", action="store_true", help="print each task's time to stderr")
    ap.add_argument("--all-placements", action="store_true",
                    help="run all 165 placements of Fig. 1(b) and print the best (writes nothing)")
    args = ap.parse_args(argv)
    started = time.perf_counter()
    if args.all_placements:
        all_placements(args.workers)
        return 0
    text = render(run_tasks(args.workers, timings=args.timings))
    from sumo_vring.core.atomic import atomic_write

    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(args.out, lambda fh: fh.write(text))
    print(f"wrote {args.out} in {time.perf_counter() - started:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
