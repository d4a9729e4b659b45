"""The open-highway study (issue 11 section 3): CAV penetration x seeds on an open scenario, with a table and
figures.

    python -m sumo_vring.study highway-onramp --penetration 0 0.05 0.1 0.2 --seeds 5 [--scheduler ADDRESS]

Each point (penetration p, seed s) is the open scenario with ``roles.cav = p`` and ``roles.seed = s`` (which
human departures become CAVs) and SUMO's ``--seed s`` (its own randomness: driver imperfection, departure
lanes), run in one worker process (libsumo allows one SUMO per process) of the sweep machinery's executors: a
local process pool (:func:`sumo_vring.sweep.check_workers`, ``worker_init``), in this process with
``--workers 1`` (:class:`sumo_vring.sweep.InlineExecutor`), or a dask cluster with ``--scheduler``
(:func:`sumo_vring.sweep.scheduler_executor`). The worker records the trajectories in memory
(``OpenLoop(record=True)``) and returns only aggregates: the table row, the arrived vehicles' travel times and,
for seed 1, a coarse space-time grid of speeds per lane of the main road (:data:`CELL_M` x :data:`CELL_S`).

Outputs in ``--out DIR`` (see docs/study.md): ``study.csv`` (one row per point), ``study_summary.csv`` (mean
and std over the seeds per penetration), ``study.json`` (what the study is), ``runs/p<P>-s<S>/`` (one folder
per finished point: ``result.json``, ``aggregates.npz``, SUMO's detector output) and the figures
``timespace_p<P>.png``, ``travel_time.png`` and ``energy_per_km.png``. Everything is checked before anything
runs; an interrupted study keeps its finished points (re-run the same command to resume: they are not run
again), and the table and figures are published together at the end under the folder lock
(:func:`sumo_vring.energy_study.write_all`).
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import dataclasses
import json
import math
import os
import shutil
import statistics
import tempfile
import xml.etree.ElementTree as ET
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from sumo_vring.atomic import atomic_write
from sumo_vring.cli_common import OneLineParser, run_command, signals_deferred
from sumo_vring.errors import InputError, OutputError, ScenarioError
from sumo_vring.outputs import OutputRoot, check_out, run_folder
from sumo_vring.sweep import (InlineExecutor, progress_bar, completed, stop_pool, worker_init, canonical,
                              check_workers, scheduler_executor)

__all__ = ["StudyError", "Road", "Point", "Plan", "road_of", "prepare", "run_point", "run_study",
           "summary_rows", "main", "SEEDS_MAX", "CELL_M", "CELL_S"]

PROG = "sumo_vring.study"
DEFAULT_OUT = "out/study"
DEFAULT_PENETRATIONS = ("0", "0.05", "0.1", "0.2")
DEFAULT_SEEDS = 5
#: --seeds N runs the seeds 1..N, N in [1, SEEDS_MAX]
SEEDS_MAX = 1000
#: at most this many --penetration values
PENETRATIONS_MAX = 101
#: the main road of the shipped highway (--road): its edges in driving order
DEFAULT_ROAD = ("up", "acc", "down")
#: the space-time grid of the heatmaps: cells of CELL_M metres x CELL_S seconds
CELL_M = 50.0
CELL_S = 10.0
META_NAME, CSV_NAME, SUMMARY_NAME = "study.json", "study.csv", "study_summary.csv"
RUNS = "runs"
TRAVEL_PNG, ENERGY_PNG = "travel_time.png", "energy_per_km.png"
#: prefix of the temporary SUMO folders the workers make in DIR/runs (removed after each run)
SCRATCH = ".sumo-"
#: the quantities of a row that study_summary.csv averages over the seeds
SUMMARY_METRICS = ("throughput_veh_h", "mean_travel_time_s", "speed_std", "upstream_mean_speed", "energy_per_km",
                   "cav_share", "vehicles", "arrived")


class StudyError(InputError):
    """Bad study input (a flag, the scenario, the road, the --out folder's record): one line, exit 2."""


# ----------------------------------------------------------------------------------------------------------
# the road
@dataclass(frozen=True)
class Road:
    """The main road of the study, read from the SUMO network and additional files.

    ``starts[i]`` is the road coordinate [m] of edge ``edges[i]``'s start: the lengths of the edges before it
    plus the junction lanes between them (so that a vehicle departing at the start of the first edge has its
    route position as road coordinate). ``tracks`` are the road's lanes followed through the connections
    between consecutive edges (``up_0 -> acc_1 -> down_0``; the acceleration lane ``acc_0`` is a track of its
    own); a heatmap panel each. ``upstream``: the edges before the first one another edge joins (the merge),
    where ``speed_std`` is measured. ``detectors``: the induction loops on the last edge, whose counts give the
    throughput; SUMO writes them to ``detector_files`` (base names, in the run folder)."""

    edges: tuple[str, ...]
    starts: tuple[float, ...]
    length: float
    tracks: tuple[tuple[str, ...], ...]
    upstream: tuple[str, ...]
    detectors: tuple[str, ...]
    detector_files: tuple[str, ...]

    def lane_track(self) -> dict[str, int]:
        return {lane: k for k, lanes in enumerate(self.tracks) for lane in lanes}

    def track_label(self, k: int) -> str:
        return " / ".join(self.tracks[k])


def _xml(path: str, what: str) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise StudyError(f"{what} {path!r}: cannot be read: {exc}") from None


def road_of(sc, edges: Sequence[str]) -> Road:
    """The :class:`Road` along ``edges`` of an open scenario's network (StudyError naming --road)."""
    edges = tuple(edges)
    flag = f"--road {','.join(edges)}"
    if not edges or any(not e for e in edges):
        raise StudyError(f"{flag}: must list the main road's edges in driving order, e.g. up,acc,down")
    if len(set(edges)) != len(edges):
        raise StudyError(f"{flag}: an edge is listed twice")
    net = _xml(sc.sumo.net, "sumo net")
    lanes: dict[str, list[tuple[int, str, float]]] = {}
    lane_len: dict[str, float] = {}
    for e in net.iter("edge"):
        for ln in e.iter("lane"):
            lane_len[ln.get("id", "")] = float(ln.get("length", 0.0))
        if e.get("function") != "internal":
            lanes[e.get("id", "")] = [(int(ln.get("index", 0)), ln.get("id", ""), float(ln.get("length", 0.0)))
                                      for ln in e.iter("lane")]
    missing = [e for e in edges if e not in lanes]
    if missing:
        raise StudyError(f"{flag}: the network {Path(sc.sumo.net).name} has no edge {missing[0]!r}")
    conns = [c.attrib for c in net.iter("connection") if not c.get("from", "").startswith(":")]
    starts = [0.0]
    links: list[tuple[str, str]] = []
    for a, b in zip(edges, edges[1:]):
        between = [c for c in conns if c.get("from") == a and c.get("to") == b]
        if not between:
            raise StudyError(f"{flag}: no connection from edge {a!r} to {b!r} in {Path(sc.sumo.net).name}")
        via = [lane_len.get(c.get("via", ""), 0.0) for c in between]
        starts.append(starts[-1] + max(x[2] for x in lanes[a]) + statistics.median(via))
        links += [(f"{a}_{c.get('fromLane')}", f"{b}_{c.get('toLane')}") for c in between]
    length = starts[-1] + max(x[2] for x in lanes[edges[-1]])
    # tracks: lanes joined by connections (union-find), ordered by their lane index on the widest edge
    parent = {ln: ln for e in edges for _, ln, _ in lanes[e]}

    def find(x: str) -> str:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for a, b in links:
        if a in parent and b in parent:
            parent[find(a)] = find(b)
    order = {ln: (i, idx) for i, e in enumerate(edges) for idx, ln, _ in lanes[e]}
    widest = max(range(len(edges)), key=lambda i: (len(lanes[edges[i]]), -i))
    groups: dict[str, list[str]] = {}
    for ln in sorted(parent, key=lambda x: order[x]):
        groups.setdefault(find(ln), []).append(ln)

    def rank(members: list[str]) -> tuple:
        on_widest = [order[m][1] for m in members if order[m][0] == widest]
        return (0, -on_widest[0]) if on_widest else (1, order[members[0]])

    tracks = tuple(tuple(m) for m in sorted(groups.values(), key=rank))   # leftmost lane first
    # upstream: the edges before the first road edge that a non-road edge joins
    joined = next((i for i, e in enumerate(edges) if i > 0 and
                   any(c.get("to") == e and c.get("from") not in edges for c in conns)), len(edges))
    # throughput detectors: induction loops on the last edge
    dets, files = [], []
    for file in sc.sumo.additional:
        for el in _xml(file, "sumo additional file").iter():
            if el.tag in ("inductionLoop", "e1Detector") and el.get("lane", "").rpartition("_")[0] == edges[-1]:
                dets.append(el.get("id", ""))
                if el.get("file"):
                    files.append(Path(el.get("file")).name)
    if not dets:
        raise StudyError(f"{flag}: no induction loop (inductionLoop) on the last edge {edges[-1]!r} in the "
                         f"scenario's additional files: the throughput is counted there")
    if not files:
        raise StudyError(f"{flag}: the induction loops on {edges[-1]!r} write no file (file attribute)")
    return Road(edges=edges, starts=tuple(starts), length=length, tracks=tracks, upstream=edges[:joined],
                detectors=tuple(dets), detector_files=tuple(sorted(set(files))))


# ----------------------------------------------------------------------------------------------------------
# the plan
@dataclass(frozen=True)
class Point:
    penetration: float
    seed: int

    @property
    def name(self) -> str:
        """The run folder name, ``p<penetration>-s<seed>`` (penetration as its shortest repr)."""
        return f"p{canonical(self.penetration)}-s{self.seed}"


@dataclass(frozen=True)
class Plan:
    """A validated study: the scenario, its points (penetration slowest) and each penetration's scenario."""

    scenario: str
    overrides: tuple[str, ...]
    penetrations: tuple[float, ...]
    seeds: int
    road: Road
    warmup: float
    scenarios: Mapping[float, Any]        #: penetration -> OpenScenario with roles.cav set
    vtypes: tuple[str, ...]               #: the vTypes of the scenario's [[types]], as per-type columns
    cav_vtype: str

    @property
    def points(self) -> tuple[Point, ...]:
        return tuple(Point(p, s) for p in self.penetrations for s in range(1, self.seeds + 1))

    @property
    def columns(self) -> tuple[str, ...]:
        per = [f"{q}_{vt}" for vt in self.vtypes for q in ("vehicles", "arrived", "mean_travel_time_s",
                                                            "energy_per_km")]
        return ("penetration", "seed", "status", "collisions", "teleports", "throughput_veh_h",
                "mean_travel_time_s", "speed_std", "upstream_mean_speed", "energy_per_km", "vehicles",
                "arrived", "cav_share", *per)

    def scenario_of(self, point: Point):
        """The point's scenario: its penetration's, with roles.seed = the seed."""
        sc = self.scenarios[point.penetration]
        return dataclasses.replace(sc, roles=dataclasses.replace(sc.roles, seed=point.seed))

    def meta(self) -> dict[str, Any]:
        """What study.json records: a folder holds one study (its points may grow: more seeds, penetrations)."""
        return {"study": "open", "scenario": self.scenario, "overrides": list(self.overrides),
                "road": list(self.road.edges), "warmup": self.warmup, "cell_m": CELL_M, "cell_s": CELL_S}


def parse_penetrations(values: Sequence[str]) -> tuple[float, ...]:
    out: list[float] = []
    if len(values) > PENETRATIONS_MAX:
        raise StudyError(f"--penetration: {len(values)} values, at most {PENETRATIONS_MAX}")
    for text in values:
        try:
            p = float(text)
        except ValueError:
            raise StudyError(f"--penetration {text!r}: not a number: must be in [0, 1]") from None
        if not math.isfinite(p) or not 0.0 <= p <= 1.0:
            raise StudyError(f"--penetration {text}: must be a number in [0, 1] (the share of CAVs)")
        if p in out:
            raise StudyError(f"--penetration {text}: given twice")
        out.append(p + 0.0)        # -0.0 -> 0.0
    return tuple(out)


def _read_scenario(name: str):
    """The open scenario's raw table; a closed scenario or an unknown name is a one-line StudyError."""
    from sumo_vring.open.scenario import is_open, open_preset_names, read_raw
    try:
        raw, _ = read_raw(name)
    except ScenarioError as exc:
        try:
            from sumo_vring.scenario import read_raw as closed_raw
            closed_raw(name)
        except ScenarioError:
            raise StudyError(f"scenario: {exc}") from None
        raw = {}
    if not is_open(raw):
        raise StudyError(f"scenario {name!r} is a closed (chain/ring) scenario: the study runs open scenarios "
                         f"(a TOML file with a [sumo] table, or one of {', '.join(open_preset_names())})")
    return raw


def prepare(scenario: str, penetrations: Sequence[str | float], seeds: int, overrides: Sequence[str] = (), *,
            road: Sequence[str] = DEFAULT_ROAD, warmup: float = 0.0) -> Plan:
    """Validate a study (StudyError / ScenarioError, one line, naming the flag): every penetration's scenario
    is built, the road and its detectors are read."""
    from sumo_vring.open.scenario import load_open
    pens = parse_penetrations([str(p) for p in penetrations])
    if not pens:
        raise StudyError("--penetration: give at least one value in [0, 1]")
    if isinstance(seeds, bool) or not isinstance(seeds, int) or not 1 <= seeds <= SEEDS_MAX:
        raise StudyError(f"--seeds {seeds}: must be an integer in [1, {SEEDS_MAX}] (the seeds 1..N)")
    scenario = str(scenario)
    _read_scenario(scenario)
    if Path(scenario).suffix == ".toml" or Path(scenario).exists():
        scenario = str(Path(scenario).resolve())
    overrides = tuple(overrides)
    for item in overrides:
        key = item.split("=", 1)[0].strip()
        if key in ("roles.cav", "roles.seed"):
            raise StudyError(f"--set {key}: the study sets it per point (--penetration, --seeds)")
    scenarios = {}
    for p in pens:
        try:
            scenarios[p] = load_open(scenario, [*overrides, f"roles.cav={p!r}", "roles.seed=1"])
        except ScenarioError as exc:
            raise StudyError(f"scenario {Path(scenario).name}: {exc}") from None
    sc = scenarios[pens[0]]
    if any(a.startswith(("--seed", "--random")) for a in sc.sumo.args):
        raise StudyError("sumo.args: the study sets SUMO's --seed per seed: remove --seed / --random from it")
    if not math.isfinite(warmup) or not 0.0 <= warmup < sc.duration:
        raise StudyError(f"--warmup {warmup:g}: must be in [0, {sc.duration:g}) s (the scenario's duration)")
    cav = sc.cav_type()
    return Plan(scenario=scenario, overrides=overrides, penetrations=pens, seeds=seeds, road=road_of(sc, road),
                warmup=float(warmup), scenarios=scenarios,
                vtypes=tuple(t.vtype for t in sc.types if t.vtype), cav_vtype=cav.vtype)


# ----------------------------------------------------------------------------------------------------------
# one point (in a worker)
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


# ----------------------------------------------------------------------------------------------------------
# the store: DIR/study.json, DIR/runs/<point>/, DIR/study.csv
@dataclass
class Finished:
    row: dict[str, Any]
    travel_times: np.ndarray
    grid: tuple[np.ndarray, np.ndarray] | None


def _corrupt(path: Path, why: str) -> StudyError:
    return StudyError(f"{str(path)!r} is corrupt ({why}): it was left as it is; move it away or use another "
                      f"--out folder")


def output_files(plan: Plan) -> tuple[str, ...]:
    """The files the study publishes in DIR (besides study.json and runs/)."""
    return (CSV_NAME, SUMMARY_NAME, TRAVEL_PNG, ENERGY_PNG) + tuple(timespace_name(p) for p in plan.penetrations)


def timespace_name(p: float) -> str:
    return f"timespace_p{canonical(p)}.png"


def check_meta(out: Path, meta: Mapping[str, Any]) -> None:
    path = out / META_NAME
    if not path.exists():
        return
    try:
        old = json.loads(path.read_bytes().decode("utf-8"))
    except OSError as exc:
        raise StudyError(f"{str(path)!r}: cannot be read: {exc.strerror}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise _corrupt(path, f"not a JSON study record: {exc}") from None
    if old != dict(meta):
        what = old.get("scenario") if isinstance(old, dict) else None
        raise StudyError(f"--out {str(out)!r}: holds a different study ({what!r}, other --set / --road / "
                         f"--warmup or another kind of folder): use another folder")


def read_finished(out: Path, plan: Plan) -> dict[Point, Finished]:
    """The points of this plan already in ``out/runs`` (StudyError if a run folder is unreadable)."""
    done: dict[Point, Finished] = {}
    for point in plan.points:
        folder = out / RUNS / point.name
        if not folder.is_dir():
            continue
        path = folder / "result.json"
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            row = data["row"]
            if row["penetration"] != point.penetration or row["seed"] != point.seed:
                raise ValueError("it records another point")
            if tuple(row) != plan.columns:
                raise ValueError("its columns are not this study's")
            with np.load(folder / "aggregates.npz") as z:
                times = z["travel_times"]
                grid = (z["speed_sum"], z["count"]) if "speed_sum" in z else None
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise _corrupt(folder, str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__) from None
        if point.seed == 1 and grid is None:
            raise _corrupt(folder, "seed 1 without its space-time grid")
        done[point] = Finished(row, times, grid)
    return done


def _store(root: OutputRoot, point: Point, result: Mapping[str, Any], plan: Plan) -> Finished:
    """Write ``runs/<point>/`` (atomically, :func:`run_folder`) and return the finished point."""
    row = {"penetration": point.penetration, "seed": point.seed, **result["row"]}
    row = {c: row.get(c) for c in plan.columns}
    with run_folder(root, point.name) as folder:
        (folder / "result.json").write_text(json.dumps({"row": row}, indent=1, allow_nan=False) + "\n",
                                            encoding="utf-8")
        arrays = {"travel_times": np.asarray(result["travel_times"], dtype=float)}
        if result["grid"] is not None:
            arrays["speed_sum"], arrays["count"] = result["grid"]
        np.savez(folder / "aggregates.npz", **arrays)
        for name, text in result["detectors"].items():
            (folder / name).write_text(text, encoding="utf-8")
    return Finished(row, arrays["travel_times"], result["grid"])


def _cell(value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return canonical(value)


def write_table(path: Path, plan: Plan, done: Mapping[Point, Finished]) -> None:
    """study.csv: the finished points in plan order (penetration slowest, then seed)."""
    def write(fh) -> None:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(plan.columns)
        for point in plan.points:
            if point in done:
                w.writerow([_cell(done[point].row.get(c)) for c in plan.columns])
    atomic_write(path, write)


def summary_rows(plan: Plan, done: Mapping[Point, Finished]) -> list[dict[str, Any]]:
    """Per penetration: runs, ok_runs, collisions, teleports (totals over its runs) and, over its ok runs,
    <metric>_mean and <metric>_std (sample standard deviation, ddof = 1; None with fewer than 2 values)."""
    out = []
    for p in plan.penetrations:
        rows = [done[pt].row for pt in plan.points if pt.penetration == p and pt in done]
        ok = [r for r in rows if r["status"] == "ok"]
        s: dict[str, Any] = {"penetration": p, "runs": len(rows), "ok_runs": len(ok),
                             "collisions": sum(r["collisions"] for r in rows),
                             "teleports": sum(r["teleports"] for r in rows)}
        for m in SUMMARY_METRICS:
            vals = [float(r[m]) for r in ok if r.get(m) is not None]
            s[f"{m}_mean"] = float(np.mean(vals)) if vals else None
            s[f"{m}_std"] = float(np.std(vals, ddof=1)) if len(vals) > 1 else None
        out.append(s)
    return out


def write_summary(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    def write(fh) -> None:
        w = csv.writer(fh, lineterminator="\n")
        cols = list(rows[0]) if rows else ["penetration"]
        w.writerow(cols)
        for r in rows:
            w.writerow([_cell(r[c]) for c in cols])
    atomic_write(path, write)


def markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    """The summary as a markdown table (mean ± std over the ok seeds)."""
    def pm(r, m, digits):
        mean, std = r[f"{m}_mean"], r[f"{m}_std"]
        if mean is None:
            return "-"
        return f"{mean:.{digits}f}" + ("" if std is None else f" ± {std:.{digits}f}")
    lines = ["| CAV share | runs (ok) | collisions | throughput [veh/h] | travel time [s] | speed std [m/s] | "
             "energy [J/kg/km] |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['penetration']:g} | {r['runs']} ({r['ok_runs']}) | {r['collisions']} | "
                     f"{pm(r, 'throughput_veh_h', 0)} | {pm(r, 'mean_travel_time_s', 1)} | "
                     f"{pm(r, 'speed_std', 2)} | {pm(r, 'energy_per_km', 1)} |")
    return "\n".join(lines)


# ----------------------------------------------------------------------------------------------------------
# running
def _clean_scratch(runs: Path, owner: int) -> None:
    """Remove the temporary SUMO folders this study's workers left in DIR/runs (a stopped worker cannot)."""
    with contextlib.suppress(OSError):
        for entry in runs.iterdir():
            if entry.name.startswith(f"{SCRATCH}{owner}-") and entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry, ignore_errors=True)


@dataclass(frozen=True)
class StudyResult:
    plan: Plan
    done: dict[Point, Finished]
    computed: int
    out: Path


def check_study_out(out: str | Path, plan: Plan) -> Path:
    """``out`` can hold this study (OutputError / StudyError, one line, nothing created)."""
    if isinstance(out, str) and not out.strip():
        raise OutputError(f"--out {out!r}: must name a folder")
    out = check_out(out, folders=(RUNS,), files=(META_NAME,) + output_files(plan))
    if (out / RUNS).is_dir():
        for point in plan.points:
            entry = out / RUNS / point.name
            if entry.is_symlink() or (entry.exists() and not entry.is_dir()):
                raise OutputError(f"--out {str(out)!r}: {str(entry)!r} exists and is not a folder: a run "
                                  f"folder must go there")
    check_meta(out, plan.meta())
    return out


def run_study(plan: Plan, out: str | Path, *, executor: Executor | None = None, workers: int | None = None,
              progress: bool | None = False, state: dict | None = None) -> StudyResult:
    """Run the points of ``plan`` not yet in ``out/runs`` and publish the table and figures (see the module
    docstring). ``state['kept']`` says what stays on disk if this is interrupted."""
    out = check_study_out(out, plan)
    state = state if state is not None else {}
    done = read_finished(out, plan)
    todo = [pt for pt in plan.points if pt not in done]
    owner = os.getpid()
    info = {"scratch": str((out / RUNS).absolute()), "owner": owner, "warmup": plan.warmup,
            "vtypes": plan.vtypes, "cav_vtype": plan.cav_vtype}
    workers = workers or os.cpu_count() or 1
    with OutputRoot(out), OutputRoot(out / RUNS) as runs:
        try:                        # make --out now, so an unusable location fails before the study runs
            runs.ensure()
            tempfile.TemporaryFile(dir=out / RUNS).close()
        except OSError as exc:
            raise OutputError(f"--out {str(out)!r}: cannot write there: {exc.strerror or exc}") from None
        own = executor is None and bool(todo)
        if own:
            executor = (InlineExecutor() if workers == 1 else
                        ProcessPoolExecutor(max_workers=min(workers, len(todo)), initializer=worker_init))
        futures: list[Future] = []

        def kept() -> str:
            n = sum(1 for pt in plan.points if pt in done)
            return (f"{n} finished run{'' if n == 1 else 's'} kept in {out}: re-run the same command to resume"
                    if n else "nothing written")

        state["kept"] = kept
        try:
            with progress_bar(progress, total=len(plan.points), initial=len(plan.points) - len(todo), unit="run",
                      desc=Path(plan.scenario).stem) as bar:
                tasks: dict[Future, Point] = {}

                def submit(pt: Point) -> Future:
                    fut = executor.submit(run_point, plan.scenario_of(pt), pt, plan.road, info)
                    tasks[fut] = pt
                    return fut

                for fut in completed(executor, todo, futures, submit):
                    pt = tasks[fut]
                    result = fut.result()
                    with signals_deferred():     # a point is stored whole, with the table and record
                        if not (out / META_NAME).exists():
                            atomic_write(out / META_NAME, lambda fh: fh.write(json.dumps(plan.meta(), indent=1)
                                                                              + "\n"))
                        done[pt] = _store(runs, pt, result, plan)
                        write_table(out / CSV_NAME, plan, done)
                    bar.update()
        except BaseException:
            if own and isinstance(executor, ProcessPoolExecutor):
                with signals_deferred(deliver=False):
                    stop_pool(executor)
            else:
                for fut in futures:
                    fut.cancel()
            raise
        finally:
            if own:
                executor.shutdown(wait=True, cancel_futures=True)
            _clean_scratch(out / RUNS, owner)
        publish(out, plan, done, on_written=lambda: state.update(
            kept=lambda: f"the complete study was already written to {out}"))
    return StudyResult(plan, done, computed=len(todo), out=out)


def publish(out: Path, plan: Plan, done: Mapping[Point, Finished], *, on_written=lambda: None) -> None:
    """study.csv, study_summary.csv and the figures, all together (:func:`energy_study.write_all`)."""
    from sumo_vring import study_plots
    from sumo_vring.energy_study import write_all

    rows = summary_rows(plan, done)
    stem = Path(plan.scenario).stem
    pooled = {p: np.concatenate([np.zeros(0)] + [done[pt].travel_times for pt in plan.points
                                                 if pt.penetration == p and pt in done]) for p in plan.penetrations}
    dots = {m: [(pt.penetration, done[pt].row[m]) for pt in plan.points if pt in done
                and done[pt].row["status"] == "ok" and done[pt].row.get(m) is not None]
            for m in ("energy_per_km", "throughput_veh_h")}
    labels = [plan.road.track_label(k) for k in range(len(plan.road.tracks))]

    def timespace(p: float):
        finished = done.get(Point(p, 1))
        return lambda path: study_plots.timespace_figure(
            path, None if finished is None else finished.grid, cell_m=CELL_M, cell_s=CELL_S,
            starts=plan.road.starts, labels=labels, title=f"{stem}: CAV share {p:g}, seed 1")

    writers = {CSV_NAME: lambda path: write_table(path, plan, done),
               SUMMARY_NAME: lambda path: write_summary(path, rows),
               ENERGY_PNG: lambda path: study_plots.energy_figure(path, rows, dots, title=f"{stem}: seeds "
                                                                                          f"1..{plan.seeds}"),
               TRAVEL_PNG: lambda path: study_plots.travel_time_figure(
                   path, pooled, title=f"{stem}: travel times (seeds 1..{plan.seeds} pooled)")}
    for p in plan.penetrations:
        writers[timespace_name(p)] = timespace(p)
    check_out(out, folders=(RUNS,), files=output_files(plan))     # still usable after the long computation?
    try:
        write_all(out, writers, on_written=on_written)
    except OSError as exc:
        raise OutputError(f"--out {str(out)!r}: cannot write the study: {exc.strerror or exc}") from None


# ----------------------------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog=f"python -m {PROG}",
                      description="CAV penetration x seeds on an open scenario: a table and figures.")
    p.add_argument("scenario", help="open preset name (e.g. highway-onramp) or TOML file with a [sumo] table")
    p.add_argument("--penetration", nargs="+", default=list(DEFAULT_PENETRATIONS), metavar="P",
                   help=f"CAV shares in [0, 1] (roles.cav; default {' '.join(DEFAULT_PENETRATIONS)})")
    p.add_argument("--seeds", type=int, default=DEFAULT_SEEDS, metavar="N",
                   help=f"run the seeds 1..N (SUMO --seed and roles.seed), N in [1, {SEEDS_MAX}] "
                        f"(default {DEFAULT_SEEDS})")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                   help="an override of the open scenario, as run_scenario.py's (repeatable), e.g. duration=300")
    p.add_argument("--road", default=",".join(DEFAULT_ROAD), metavar="EDGE,EDGE,...",
                   help=f"the main road's edges in driving order (default {','.join(DEFAULT_ROAD)})")
    p.add_argument("--warmup", type=float, default=0.0, metavar="S",
                   help="seconds left out of the throughput and speed_std (default 0)")
    p.add_argument("--out", default=DEFAULT_OUT, metavar="DIR", help=f"output folder (default {DEFAULT_OUT})")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: all cores; 1: in this process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on a dask.distributed scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _body(args: argparse.Namespace, state: dict) -> int:
    check_workers("--workers", args.workers, local=args.scheduler is None)
    pens = parse_penetrations(args.penetration)
    if not 1 <= args.seeds <= SEEDS_MAX:
        raise StudyError(f"--seeds {args.seeds}: must be an integer in [1, {SEEDS_MAX}] (the seeds 1..N)")
    if not str(args.out).strip():
        raise OutputError(f"--out {args.out!r}: must name a folder")
    check_out(args.out)
    plan = prepare(args.scenario, pens, args.seeds, args.overrides, road=args.road.split(","),
                   warmup=args.warmup)
    check_study_out(args.out, plan)
    with scheduler_executor(args.scheduler) as executor:
        result = run_study(plan, args.out, executor=executor, workers=args.workers,
                           progress=False if args.no_progress else None, state=state)
    rows = summary_rows(plan, result.done)
    bad = sum(1 for f in result.done.values() if f.row["status"] != "ok")
    print(markdown(rows))
    print(f"{len(result.done)} runs ({result.computed} computed, {len(result.done) - result.computed} resumed, "
          f"{bad} not ok) -> {result.out}/{CSV_NAME}, {SUMMARY_NAME}, figures")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """The command line: exit 0 done, 2 bad input (one line, nothing written), 130 / 143 interrupted (the
    finished runs are kept in DIR/runs; re-run the same command to resume)."""
    args = build_parser().parse_args(argv)
    state: dict[str, Any] = {}
    return run_command(PROG, lambda: _body(args, state), kept=lambda: state.get("kept", lambda: "nothing written")())


if __name__ == "__main__":
    from sumo_vring.study import main as _main  # run under the importable name (pickling, dask)
    raise SystemExit(_main())
