"""One point of a study, run in a worker: the open run and its aggregates (table row, travel times, the
space-time grid, the detectors' throughput)."""

from __future__ import annotations

import json
import math
import os
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from sumo_vring.study.names import CELL_M, CELL_S, SCRATCH
from sumo_vring.study.plan import Point
from sumo_vring.study.road import Road


def throughput(texts: Sequence[str], detectors: Sequence[str], warmup: float = 0.0) -> float:
    """Vehicles per hour past ``detectors`` (summed over them, i.e. over the lanes): the sum of their
    ``nVehContrib`` over the intervals beginning at or after ``warmup`` [s], divided by the time those
    intervals cover (last end - first begin, from SUMO's detector XML). NaN without such an interval."""
    wanted = set(detectors)
    count, begin, end = 0, math.inf, -math.inf
    for text in texts:
        for el in ET.fromstring(text).iter("interval"):
            if el.get("id") in wanted and float(el.get("begin")) >= warmup - 1e-9:
                count += int(el.get("nVehContrib"))
                begin, end = min(begin, float(el.get("begin"))), max(end, float(el.get("end")))
    return count * 3600.0 / (end - begin) if end > begin else math.nan


def _road_samples(rows: Mapping[str, np.ndarray], road: Road):
    """(road coordinate x [m], track index, road-edge index) per recorded sample (-1: not on the road).

    A vehicle departing on a road edge E: x = start(E) + its route position (measured from the start of its
    departure lane). One joining from elsewhere (the ramp): x = start(E) + position - position at its first
    sample on a road edge E (so x is early by at most one step's travel at the merge)."""
    n = rows["time"].size if rows else 0
    if n == 0:
        z = np.zeros(0)
        return z, z.astype(int), z.astype(int)
    pos = rows["position"].astype(float)
    uniq_e, inv_e = np.unique(rows["edge"].astype(str), return_inverse=True)
    eidx = np.array([road.edges.index(e) if e in road.edges else -1 for e in uniq_e], dtype=int)[inv_e]
    lt = road.lane_track()
    uniq_l, inv_l = np.unique(rows["lane"].astype(str), return_inverse=True)
    track = np.array([lt.get(ln, -1) for ln in uniq_l], dtype=int)[inv_l]
    _, vid = np.unique(rows["id"].astype(str), return_inverse=True)
    n_v = int(vid.max()) + 1
    first = np.full(n_v, -1)
    first[vid[::-1]] = np.arange(n - 1, -1, -1)          # first sample of each vehicle (rows are in time order)
    on = np.flatnonzero(eidx >= 0)
    first_road = np.full(n_v, -1)
    first_road[vid[on][::-1]] = on[::-1]
    starts = np.array(road.starts)
    dep = eidx[first]
    fr = np.where(first_road >= 0, first_road, 0)
    base = np.where(dep >= 0, starts[np.maximum(dep, 0)], starts[np.maximum(eidx[fr], 0)] - pos[fr])
    x = pos + base[vid]
    track = np.where(eidx >= 0, track, -1)
    return x, track, eidx


def space_time_grid(rows, road: Road, duration: float, samples=None) -> tuple[np.ndarray, np.ndarray]:
    """Speed sums and sample counts per (track, CELL_M road cell, CELL_S time cell): arrays
    [len(tracks), nx, nt]; the cell's mean speed is sum / count (one sample per vehicle per step).
    ``samples``: :func:`_road_samples` of ``rows`` if already computed."""
    nx, nt = max(1, math.ceil(road.length / CELL_M)), max(1, math.ceil(duration / CELL_S))
    shape = (len(road.tracks), nx, nt)
    x, track, _ = samples if samples is not None else _road_samples(rows, road)
    keep = track >= 0
    if not keep.any():
        return np.zeros(shape), np.zeros(shape, dtype=np.int64)
    ix = np.clip((x[keep] // CELL_M).astype(int), 0, nx - 1)
    it = np.clip((rows["time"][keep] // CELL_S).astype(int), 0, nt - 1)
    flat = (track[keep] * nx + ix) * nt + it
    size = math.prod(shape)
    sums = np.bincount(flat, weights=rows["speed"][keep], minlength=size).reshape(shape)
    counts = np.bincount(flat, minlength=size).astype(np.int64).reshape(shape)
    return sums, counts


def _num(x) -> float | None:
    """A JSON-safe number (None for missing / NaN)."""
    if x is None:
        return None
    x = float(x)
    return None if math.isnan(x) else x


def point_row(plan_like: Mapping[str, Any], res, texts: Sequence[str], road: Road, warmup: float,
              samples=None) -> dict:
    """The study.csv row of a finished run (see docs/study.md for every column); ``plan_like`` has the
    ``vtypes`` and the ``cav_vtype``, ``samples`` is :func:`_road_samples` of the rows if already computed."""
    rows = res.rows
    vtypes, cav_vtype = plan_like["vtypes"], plan_like["cav_vtype"]
    st = res.types
    energy = sum(s.energy for s in st.values())
    km = sum(s.distance for s in st.values()) / 1000.0
    arrived = sum(s.arrived for s in st.values())
    vehicles = sum(s.vehicles for s in st.values())
    tt = sum(s.travel_time for s in st.values())
    _, _, eidx = samples if samples is not None else _road_samples(rows, road)
    up = {road.edges.index(e) for e in road.upstream}
    mask = np.isin(eidx, list(up)) & (rows["time"] >= warmup - 1e-9) if rows else np.zeros(0, bool)
    speeds = rows["speed"][mask] if rows else np.zeros(0)
    row: dict[str, Any] = {
        "status": res.status, "collisions": len(res.collisions), "teleports": int(res.teleports),
        "throughput_veh_h": _num(throughput(texts, road.detectors, warmup)),
        "mean_travel_time_s": _num(tt / arrived) if arrived else None,
        "speed_std": _num(np.std(speeds)) if speeds.size else None,
        "upstream_mean_speed": _num(np.mean(speeds)) if speeds.size else None,
        "energy_per_km": _num(energy / km) if km > 0 else None,
        "vehicles": vehicles, "arrived": arrived,
        "cav_share": _num(st[cav_vtype].vehicles / vehicles) if vehicles and cav_vtype in st else
        (0.0 if vehicles else None),
    }
    for vt in vtypes:
        s = st.get(vt)
        d = s.as_dict() if s is not None else {}
        row[f"vehicles_{vt}"] = s.vehicles if s is not None else 0
        row[f"arrived_{vt}"] = s.arrived if s is not None else 0
        row[f"mean_travel_time_s_{vt}"] = _num(d.get("mean_travel_time_s"))
        row[f"energy_per_km_{vt}"] = _num(d.get("energy_per_km"))
    return row


def run_point(sc, point: Point, road: Road, info: Mapping[str, Any]) -> dict[str, Any]:
    """Run one point in this process (a worker) and return its aggregates only: ``row`` (study.csv),
    ``travel_times`` (of every arrived vehicle [s]), ``grid`` (seed 1: :func:`space_time_grid`) and
    ``detectors`` (the text of SUMO's detector files). SUMO writes into a temporary folder in ``info['scratch']``
    (DIR/runs, when this machine has it; else the system's temporary folder), removed afterwards."""
    from sumo_vring.open.command import sumo_command
    from sumo_vring.open.loop import OpenLoop

    scratch = info.get("scratch")
    where = scratch if scratch and os.path.isdir(scratch) else None
    with tempfile.TemporaryDirectory(prefix=f"{SCRATCH}{info.get('owner', 0)}-{point.name}-", dir=where) as tmp:
        folder = Path(tmp)
        res = OpenLoop(sc, record=True).run(sumo_command(sc, folder, extra=("--seed", str(point.seed))))
        texts = {name: (folder / name).read_text(encoding="utf-8") for name in road.detector_files
                 if (folder / name).is_file()}
    samples = _road_samples(res.rows, road)
    row = point_row(info, res, list(texts.values()), road, float(info.get("warmup", 0.0)), samples)
    times = [t for s in res.types.values() for t in s.travel_times]
    grid = space_time_grid(res.rows, road, sc.duration, samples) if point.seed == 1 else None
    res.rows = {}
    return {"row": json.loads(json.dumps(row)), "travel_times": np.array(times, dtype=float), "grid": grid,
            "detectors": texts}
