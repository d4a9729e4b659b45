"""Outputs of an open run: ``trajectories.csv`` (the closed mode's columns plus ``lane`` and ``edge``) and
``summary.json`` (with ``types``: per SUMO vType its vehicles, mean travel time, mean speed, stops, the paper's
energy per km and, with ``--emissions``, SUMO's emission energy per km), written atomically."""

from __future__ import annotations

import csv
import json
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np

from sumo_vring.atomic import atomic_write
from sumo_vring.export import COLUMNS, versions
from sumo_vring.open.result import OpenResult

OPEN_COLUMNS = COLUMNS + ("lane", "edge")
DIGITS = 13


def _fmt(x: float) -> str:
    return "" if x != x else f"{x:.{DIGITS}g}"


def write_trajectories(res: OpenResult, path: Path) -> Path:
    """One row per listed vehicle per step, in the order SUMO inserted them."""
    r = res.rows

    def write(handle) -> None:
        w = csv.writer(handle, lineterminator="\n")
        w.writerow(OPEN_COLUMNS)
        n = r["time"].size if r else 0
        numeric = {k: [_fmt(x) for x in r[k].tolist()] for k in
                   ("time", "position", "speed", "accel_cmd", "accel", "headway", "energy")} if n else {}
        for i in range(n):
            w.writerow([numeric["time"][i], r["id"][i], r["role"][i], numeric["position"][i], numeric["speed"][i],
                        numeric["accel_cmd"][i], numeric["accel"][i], numeric["headway"][i], numeric["energy"][i],
                        r["mode"][i], r["lane"][i], r["edge"][i]])
    return atomic_write(path, write)


#: lower heating values [J/mg] of the fuels SUMO reports (mg): petrol ~43 MJ/kg, diesel ~43 MJ/kg
FUEL_J_PER_MG = 43.0


def emission_energy(path: Path, masses: dict[str, float], dt: float) -> dict[str, float]:
    """Per vType: SUMO's emission model's energy [J/kg] summed over the run, from emissions.xml (its rates: fuel
    in mg/s at 43 J/mg, electricity in Wh/s at 3600 J/Wh, times the step dt [s]), divided by the vType's mass
    [kg]."""
    totals: dict[str, float] = {}
    for _, el in ET.iterparse(path):
        if el.tag == "vehicle":
            vt = el.get("type", "")
            energy = dt * (float(el.get("fuel", 0.0)) * FUEL_J_PER_MG + float(el.get("electricity", 0.0)) * 3600.0)
            totals[vt] = totals.get(vt, 0.0) + energy / masses[vt]
        elif el.tag == "timestep":
            el.clear()
    return totals


def summary(res: OpenResult, emissions: dict[str, float] | None = None) -> dict[str, Any]:
    sc = res.scenario
    types = {}
    for vt, st in sorted(res.types.items()):
        row = st.as_dict()
        if emissions is not None:
            km = st.distance / 1000.0
            row["emission_energy_per_km"] = emissions.get(vt, 0.0) / km if km > 0 else None
        types[vt] = row
    return {
        "scenario": sc.name, "description": sc.description, "mode": "open", "status": res.status,
        "collisions": res.collisions, "teleports": res.teleports,
        "feedback_missing_s": res.feedback_missing_s, "types": types,
        "settings": {"engine": "sumo", "duration": sc.duration, "step": sc.step, "steps_run": res.steps_run,
                     "sumo_config": sc.sumo.config, "sumo_net": sc.sumo.net, "sumo_args": res.sumo_args,
                     "max_vehicles": res.max_vehicles,
                     "energy": {"a_r": sc.energy.a_r, "c_r": sc.energy.c_r},
                     "roles": None if sc.roles is None else {"seed": sc.roles.seed, "cav": sc.roles.cav},
                     "types": [{"vtype": t.vtype, "ids": list(t.ids), "role": t.role, "law": t.law_name,
                                "safety": t.safety, "lane_change": t.lane_change, "history": t.history,
                                "connected": {"behind": t.connected.behind, "ids": list(t.connected.ids),
                                              "range": t.connected.range if np.isfinite(t.connected.range) else None},
                                "a_min": t.body.a_min, "a_max": t.body.a_max} for t in sc.types]},
        "versions": versions(), "source": sc.source,
    }


def _json_default(obj):
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def write_summary(res: OpenResult, path: Path, emissions: dict[str, float] | None = None) -> Path:
    data = summary(res, emissions)
    text = json.dumps(data, indent=2, default=_json_default, allow_nan=False)
    return atomic_write(path, lambda h: h.write(text + "\n"))
