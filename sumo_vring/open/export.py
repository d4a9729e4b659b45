"""Outputs of an open run: ``trajectories.csv`` (the closed mode's columns plus ``lane``, ``edge`` and ``vtype``) and
``summary.json`` (with ``types``: per SUMO vType its vehicles, mean travel time, mean speed, stops, the paper's
energy per km and, with ``--emissions``, SUMO's emission energy per km), written atomically."""

from __future__ import annotations

import csv
import io
import json
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np

from sumo_vring.io import csvtext
from sumo_vring.core.atomic import atomic_write
from sumo_vring.io.export import COLUMNS, versions
from sumo_vring.open.result import OpenResult
from sumo_vring.open.rows import NUMBERS, TEXTS, Rows

OPEN_COLUMNS = COLUMNS + ("lane", "edge", "vtype")
DIGITS = 13


#: rows formatted at a time
BLOCK_ROWS = 200_000


def _fmt(x: float) -> str:
    return "" if x != x else f"{x:.{DIGITS}g}"


def _csv_fields(values: list[str]) -> list[str]:
    """Text fields as ``csv.writer`` writes them in a row (QUOTE_MINIMAL, "\\n" line ends), each asked of
    csv.writer itself (a lone empty field it would quote stays empty, as within a row)."""
    buffer = io.StringIO()
    w = csv.writer(buffer, lineterminator="\n")
    out = []
    for v in values:
        if v == "":
            out.append("")
            continue
        buffer.seek(0)
        buffer.truncate()
        w.writerow([v])
        out.append(buffer.getvalue()[:-1])
    return out


def _block(r: Rows, lo: int, hi: int, tables: list[list[str]]) -> bytes:
    """Rows lo .. hi - 1 of trajectories.csv: numbers as ``%.13g`` ("" for NaN), the texts' fields ``tables``
    (by column of TEXTS, indexed by the rows' codes), csvtext's writers."""
    numbers = np.stack([np.asarray(r[k][lo:hi], dtype=float) for k in NUMBERS], axis=-1)
    codes = [r.coded(k)[1][lo:hi] for k in TEXTS]
    spec = [0, -1, -2, 1, 2, 3, 4, 5, 6, -3, -4, -5, -6]
    if csvtext.use_compiled(hi - lo):
        first = np.cumsum([0] + [len(t) for t in tables[:-1]])
        texts = np.stack([c + f for c, f in zip(codes, first)], axis=-1)
        return csvtext.rows_compiled(numbers, texts, [x for t in tables for x in t], spec)
    text = [csvtext.strings(t) for t in tables]
    fields = []
    for k in spec:
        if k >= 0:
            fields.append(csvtext.g13(numbers[:, k]))
        else:
            (chars, size), code = text[-1 - k], codes[-1 - k]
            fields.append((chars[code], size[code]))
    return csvtext.rows(fields)


def write_trajectories(res: OpenResult, path: Path) -> Path:
    """One row per listed vehicle per step, in the order SUMO inserted them (the text ``csv.writer`` wrote
    from ``_fmt`` per value, built a block of rows at a time by :mod:`sumo_vring.io.csvtext`)."""
    r = Rows.of(res.rows)
    tables = [_csv_fields(r.coded(k)[0]) for k in TEXTS] if r else []

    def write(handle) -> None:
        handle.write(",".join(OPEN_COLUMNS) + "\n")
        n = r["time"].size if r else 0
        for lo in range(0, n, BLOCK_ROWS):
            handle.write(_block(r, lo, min(n, lo + BLOCK_ROWS), tables).decode())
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
        "collisions": res.collisions, "teleports": res.teleports, "sumo_safety": res.safety,
        "feedback_missing_s": res.feedback_missing_s, "connected_time_s": res.connected_time_s,
        "connected_live": res.connected_live(), "connected_live_share": res.connected_live_share(), "types": types,
        "settings": {"engine": "sumo", "begin": sc.begin, "duration": sc.duration, "step": sc.step,
                     "steps_run": res.steps_run, "changed": list(sc.changes),
                     "step_method": "ballistic" if sc.sumo.ballistic else "euler", "record": sc.record,
                     "derived_cav_vtypes": dict(sc.derived_cav),
                     "sumo_config": sc.sumo.config, "sumo_net": sc.sumo.net, "sumo_args": res.sumo_args,
                     "max_vehicles": res.max_vehicles,
                     "energy": {"a_r": sc.energy.a_r, "c_r": sc.energy.c_r},
                     "roles": None if sc.roles is None else {"seed": sc.roles.seed, "cav": sc.roles.cav},
                     "types": [{"vtype": t.vtype, "ids": list(t.ids), "role": t.role, "law": t.law_name,
                                "members": list(t.members), "safety": t.safety, "lane_change": t.lane_change,
                                "history": t.history, "speed_limit": t.speed_limit,
                                "connected": {"behind": t.connected.behind, "ids": list(t.connected.ids),
                                              "range": t.connected.range if np.isfinite(t.connected.range) else None,
                                              "pick": t.connected.pick, "follow": t.connected.follow,
                                              "at_least": t.connected.at_least},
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
